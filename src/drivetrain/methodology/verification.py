"""Simulative verification of palliation measures with the detailed models (paper §4.5).

"Due to the performed simplifications it is finally required that the results also persist for the
detailed model." Two manoeuvres, each run for the original vehicle and its modifications with the
same engine excitation, so that the difference is the drivetrain's:

* **Shuffle** (Figures 12, 13, 15): a tip-in in 1st gear driven by the thermodynamic engine's torque
  (:func:`verify_shuffle`). The engine's crank speed is an input of the engine model and an output
  of the drivetrain, so the two are coupled by a fixed-point iteration: the engine runs at the
  crank speed of the previous drivetrain run until the speed trace no longer changes.
* **Cyclic irregularity** (Figures 14, 16): steady operation at 1000 rpm in 5th gear driven by the
  crank-angle resolved torque of the engine (:func:`verify_cyclic_irregularity`); the result is the
  torque oscillation amplitude of every drivetrain shaft.

With ``nonlinear`` the shuffle tip-in runs with the vehicle's non-linear elements
(:meth:`Vehicle.with_nonlinear_elements`: backlash, DMF curve and arc-spring friction, clutch,
tire relaxation), the engine coupled to the non-linear original; every variant is run twice
under the converged torque, with the elements and linear (``"<variant> (linear)"``), and gets
the drivability metrics and a computed explanation (:mod:`drivetrain.methodology.
shuffle_drivability`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult
from drivetrain.simulation import SteadyPeriodic, TipIn, TorqueInput, simulate

if TYPE_CHECKING:
    from drivetrain.engine import Engine, EngineResult
    from drivetrain.vehicles import Vehicle

__all__ = [
    "CyclicIrregularityVerification",
    "ShuffleVerification",
    "cycle_mean_torque",
    "one_cycle",
    "verify_cyclic_irregularity",
    "verify_shuffle",
]

RPM = math.pi / 30.0


def cycle_mean_torque(crank_angle: np.ndarray, torque: np.ndarray,
                      cycle_angle: float = 4.0 * math.pi) -> np.ndarray:
    """The torque averaged over the working cycle that ends at every sample.

    .. math::  \\bar T(\\theta) = \\frac{1}{\\Delta\\theta}
               \\int_{\\theta - \\Delta\\theta}^{\\theta} T\\, d\\theta

    with ``Delta theta = 4 pi`` for a four-stroke engine (trapezoidal integral over the crank
    angle). The window trails the sample, so the mean torque cannot move before the cause (a
    centred window would let the vehicle react half a cycle before a tip-in); within the first
    cycle of the record the window keeps its length and starts at the record's start, so a record
    that starts in steady operation starts with the exact cycle mean. This is the torque that
    drives the vehicle without the firing pulses - what an engine control unit reports (paper
    Figure 4) and what excites shuffle.
    """
    theta = np.asarray(crank_angle, dtype=float)
    values = np.asarray(torque, dtype=float)
    if theta.ndim != 1 or theta.shape != values.shape or theta.size < 2:
        raise ParameterError("crank angle and torque must be 1-D arrays of one length >= 2",
                             key="torque")
    if np.any(np.diff(theta) <= 0.0):
        raise ParameterError("the crank angle must increase", key="crank_angle")
    if theta[-1] - theta[0] < cycle_angle:
        raise ParameterError("the record is shorter than one working cycle", key="crank_angle",
                             value=float(theta[-1] - theta[0]), expected=f">= {cycle_angle} rad")
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (values[1:] + values[:-1])
                                                * np.diff(theta))])
    lower = np.maximum(theta - cycle_angle, theta[0])
    upper = lower + cycle_angle
    return (np.interp(upper, theta, integral) - np.interp(lower, theta, integral)) / cycle_angle


def one_cycle(result: EngineResult, cycle_angle: float = 4.0 * math.pi
              ) -> tuple[np.ndarray, np.ndarray, float]:
    """The last whole working cycle of a steady engine run: ``(t, torque, period)``.

    The cycle ends at the last sample; its start is where the crank angle was one cycle earlier
    (interpolated in time). ``t`` counts from that start, the end point (the start of the next
    cycle) is left out, so the samples form a periodic table of period ``period``.
    """
    theta = np.asarray(result.crank_angle, dtype=float)
    time = np.asarray(result.time, dtype=float)
    if theta[-1] - theta[0] < cycle_angle * (1.0 - 1e-9):
        raise ParameterError("the engine record holds less than one working cycle",
                             key="engine_result")
    start = theta[-1] - cycle_angle
    t_start = float(np.interp(start, theta, time))
    mask = (theta >= start) & (np.arange(theta.size) < theta.size - 1)
    return time[mask] - t_start, np.asarray(result.torque, dtype=float)[mask], \
        float(time[-1] - t_start)


def _variants(vehicle: Vehicle, variants: Mapping[str, Vehicle] | None) -> dict[str, Vehicle]:
    if variants is not None:
        return dict(variants)
    out = {"original": vehicle}
    for name in vehicle.modifications:
        out[name] = vehicle.modify(name)
    return out


class ShuffleVerification(DatasetResult):
    """Tip-in of every variant under one engine torque (paper Figures 12, 13, 15).

    Variables: ``acceleration``, ``engine_speed``, ``vehicle_speed`` (variant, time), the engine
    torque that drove them, ``engine_torque`` (time), and the shuffle metrics per variant
    (``frequency`` [Hz], ``peak_to_peak_relative`` [1], ``damping_ratio``, ``rise_time`` [s],
    ``initial_jerk`` [m/s^3]); attribute ``coupling_passes`` and ``coupling_residual`` (largest
    change of the crank speed in the last pass, relative).

    With ``verify_shuffle(nonlinear=...)`` the variants are the runs with the elements and
    their linear references (``"<variant> (linear)"``; coordinates ``vehicle`` and
    ``elements`` along ``variant``), with the drivability metrics
    (:data:`~drivetrain.methodology.shuffle_drivability.METRIC_UNITS`, per variant),
    ``lash_torque``, ``lash_contact`` (NaN for linear runs) and ``dmf_twist`` (variant, time),
    ``alone_first_peak_to_peak`` and ``alone_frequency`` (``element``: the original with that
    element alone active) and the attribute ``explanation`` (:meth:`explanation`).
    """

    @property
    def nonlinear(self) -> bool:
        """Whether the run had non-linear elements active (``verify_shuffle(nonlinear=...)``)."""
        return bool(self.dataset.attrs.get("nonlinear_elements", ""))

    def drivability(self) -> Any:
        """The drivability metrics (non-linear runs only) as a :class:`pandas.DataFrame`, one
        row per run: ``variant``, ``vehicle``, ``elements`` and
        :data:`~drivetrain.methodology.shuffle_drivability.METRIC_UNITS`."""
        from drivetrain.methodology.shuffle_drivability import METRIC_UNITS

        if not self.nonlinear:
            raise ParameterError("the drivability metrics need verify_shuffle(nonlinear=...)",
                                 key="nonlinear")
        d = self.dataset
        return d[["vehicle", "elements", *METRIC_UNITS]].to_dataframe().reset_index()

    def explanation(self) -> list[str]:
        """Where the variants differ and why, computed from the runs (non-linear only)."""
        import json

        return list(json.loads(self.dataset.attrs.get("explanation", "[]")))

    def metrics(self) -> Any:
        """The shuffle metrics as a :class:`pandas.DataFrame`, one row per variant."""
        names = ["frequency", "peak_to_peak", "peak_to_peak_relative", "mean_acceleration",
                 "damping_ratio", "rise_time", "initial_jerk"]
        return self.dataset[names].to_dataframe().reset_index()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the shuffle metrics per variant and the coupling's passes and residual
        (``drivetrain verify --json``)."""
        from drivetrain.results import json_ready

        a = self.dataset.attrs
        out = {"shuffle": self.metrics().to_dict(orient="records"),
               "coupling": {"passes": a["coupling_passes"],
                            "residual": a["coupling_residual"]}}
        if self.nonlinear:
            out |= {"drivability": self.drivability().to_dict(orient="records"),
                    "explanation": self.explanation()}
        return json_ready(out)

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"tip-in in gear {d.attrs['gear']} from {d.attrs['engine_speed_rpm']:.0f} rpm, "
                 f"engine '{d.attrs['engine']}', coupling passes {d.attrs['coupling_passes']}"]
        for i, name in enumerate(d["variant"].values):
            lines.append(f"{name}: {float(d['frequency'][i]):.2f} Hz, first peak-to-peak "
                         f"{100 * float(d['peak_to_peak_relative'][i]):.0f} % of the mean, "
                         f"damping ratio {float(d['damping_ratio'][i]):.3f}")
        return lines

    def plot(self, ax: Any = None) -> Any:
        """Vehicle acceleration of every variant over time (paper Figures 13, 15)."""
        from drivetrain.plotting.verification import shuffle_figure

        return shuffle_figure(self, ax=ax)


class CyclicIrregularityVerification(DatasetResult):
    """Steady operation at a low engine speed in a high gear (paper Figures 14, 16).

    Variables: ``amplitude`` (variant, spring) [N*m] - half the peak-to-peak torque of every shaft
    after settling; ``shaft_torque`` (variant, time) of the chosen shaft over the last cycles;
    ``engine_torque`` (cycle_time) the excitation of one working cycle.
    """

    @property
    def shaft(self) -> str:
        return str(self.dataset.attrs["shaft"])

    def amplitudes(self) -> Any:
        """Torque amplitudes [N*m] as a :class:`pandas.DataFrame` (rows: variants)."""
        return self.dataset["amplitude"].to_pandas()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the shaft and the torque amplitudes [N*m] of every variant and shaft
        (``cyclic_irregularity`` of ``drivetrain verify --json``)."""
        from drivetrain.results import json_ready

        return json_ready({"shaft": self.shaft,
                           "amplitude_Nm": self.amplitudes().to_dict(orient="index")})

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"{d.attrs['engine_speed_rpm']:.0f} rpm in gear {d.attrs['gear']}, engine "
                 f"'{d.attrs['engine']}', shaft {self.shaft}"]
        for name in d["variant"].values:
            amp = float(d["amplitude"].sel(variant=name, spring=self.shaft))
            lines.append(f"{name}: torque amplitude {amp:.1f} N*m")
        return lines

    def plot(self, ax: Any = None) -> Any:
        """Torque of the chosen shaft over the last cycles, every variant (Figures 14, 16)."""
        from drivetrain.plotting.verification import cyclic_irregularity_figure

        return cyclic_irregularity_figure(self, ax=ax)


def verify_shuffle(
    vehicle: Vehicle,
    engine: Engine,
    *,
    variants: Mapping[str, Vehicle] | None = None,
    gear: int = 1,
    engine_speed_rpm: float = 1500.0,
    pedal_from: float = 0.25,
    pedal_to: float = 1.0,
    t_tip: float = 0.5,
    duration: float = 3.0,
    resolve_cycles: bool = False,
    max_passes: int = 8,
    tolerance: float = 2e-3,
    nonlinear: bool | Sequence[str] = False,
) -> ShuffleVerification:
    """Tip-in of the original and the modified drivetrains under one engine torque (§4.5).

    Parameters
    ----------
    vehicle
        The original vehicle.
    engine
        The thermodynamic engine (e.g. :func:`drivetrain.engine.three_cylinder`).
    variants
        Name -> vehicle; default: the original and the vehicle's stored modifications.
    gear, engine_speed_rpm
        Gear and the constant engine speed before the tip-in (paper §2.3: 1st gear).
    pedal_from, pedal_to, t_tip
        Pedal before and after the tip-in at ``t_tip`` [s] (paper: at 0.5 s, to full throttle).
    duration
        Simulated time [s].
    resolve_cycles
        Drive the drivetrain with the crank-angle resolved torque (firing pulses included)
        instead of its cycle mean (:func:`cycle_mean_torque`, the default: shuffle is the
        response to the mean torque).
    max_passes, tolerance
        Fixed-point coupling of engine and drivetrain: the engine is re-run at the crank speed
        of the original vehicle's last drivetrain run until that speed changes by less than
        ``tolerance`` (relative, largest over time), at most ``max_passes`` times. All variants
        are then driven by the same converged torque (as in the paper, so that the comparison
        shows the drivetrain's effect alone).
    nonlinear
        ``False`` (default): every spring linear, the paper's comparison. ``True``: all the
        non-linear elements of the vehicle file active, or the names of those to activate
        (:meth:`Vehicle.with_nonlinear_elements`); the coupling then runs with the non-linear
        original, every variant is run with the elements and as a linear reference
        (``"<variant> (linear)"``, same torque), and the result carries the drivability metrics
        (:meth:`ShuffleVerification.drivability`) and the computed explanation
        (:meth:`ShuffleVerification.explanation`). A modification keeps the active laws; one of
        the DMF stiffness scales its whole curve. For a lash crossing start from overrun
        (``pedal_from=0``: the engine's drag torque, the road grade solved so that it holds the
        speed), so that the final-drive torque reverses.
    """
    from drivetrain.engine import prescribed

    vehicle.check_gear(gear)
    cars = _variants(vehicle, variants)
    names: tuple[str, ...] | None = None
    if nonlinear is not False:
        names = () if nonlinear is True else tuple(nonlinear)
        original_name = next((n for n, c in cars.items() if c is vehicle), next(iter(cars)))
        linear_cars = cars
        cars = {n: c.with_nonlinear_elements(*names) for n, c in cars.items()}
        vehicle = cars[original_name]
    omega0 = engine_speed_rpm * RPM
    if not omega0 > 0.0:
        raise ParameterError("must be positive", key="engine_speed_rpm", value=engine_speed_rpm,
                             expected="rpm > 0")
    run = engine.tip_in(speed=omega0, pedal_from=pedal_from, pedal_to=pedal_to, t_tip=t_tip,
                        duration=duration)
    pedal_times = (t_tip, t_tip + 0.05)
    pedals = (pedal_from, pedal_to)
    speed = None
    residual = float("nan")
    passes = 1
    while True:
        torque = _torque_input(run, resolve_cycles)
        original = simulate(vehicle, TipIn(gear=gear, engine_speed=omega0, torque=torque,
                                           t_tip=t_tip, duration=duration))
        new_speed = original["engine_speed"].values
        if speed is not None:
            residual = float(np.max(np.abs(new_speed - speed)) / omega0)
        speed = new_speed
        if passes >= max_passes or (passes > 1 and residual <= tolerance):
            break
        run = engine.simulate(prescribed(original.time, speed, pedal_times, pedals, duration,
                                         name="crank speed of the drivetrain"))
        passes += 1
    results = {name: (original if car is vehicle else
                      simulate(car, TipIn(gear=gear, engine_speed=omega0, torque=torque,
                                          t_tip=t_tip, duration=duration)))
               for name, car in cars.items()}
    if names is None:
        return _shuffle_result(results, run, torque, gear, engine_speed_rpm, passes, residual,
                               engine.name, resolve_cycles)
    linear = {name: f"{name} (linear)" for name in cars}
    for name, car in linear_cars.items():
        results[linear[name]] = simulate(car.linear_elements(), TipIn(
            gear=gear, engine_speed=omega0, torque=torque, t_tip=t_tip, duration=duration))
    out = _shuffle_result(results, run, torque, gear, engine_speed_rpm, passes, residual,
                          engine.name, resolve_cycles)
    base = linear_cars[original_name]
    alone = {name: simulate(base.with_nonlinear_elements(name), TipIn(
        gear=gear, engine_speed=omega0, torque=torque, t_tip=t_tip, duration=duration))
        for name in sorted(vehicle.nonlinear)}
    return _with_drivability(out, results, cars, linear, t_tip, pedal_from, alone)


def _with_drivability(out: ShuffleVerification, results: dict[str, Any],
                      cars: dict[str, Vehicle], linear: dict[str, str], t_tip: float,
                      pedal_from: float, alone: dict[str, Any]) -> ShuffleVerification:
    """Add the drivability metrics, the traces of the lashed and curved springs and the
    explanation to a non-linear verification; ``alone``: element -> the original's run with
    that element alone active (the attribution of the difference to the linear run)."""
    import json

    from drivetrain.methodology.shuffle_drivability import (
        METRIC_UNITS,
        explain,
        run_metrics,
        springs_of,
    )

    first = next(iter(cars.values()))
    springs = springs_of(first)
    runs = list(results)
    owner = {run: name for name in cars for run in (name, linear[name])}
    metrics = {run: run_metrics(results[run], cars[owner[run]], t_tip, springs)
               for run in runs}
    original = next(iter(cars))
    single = {name: run_metrics(r, cars[original], t_tip, springs) for name, r in alone.items()}
    d = out.dataset
    d = d.assign_coords(vehicle=("variant", [owner[r] for r in runs]),
                        elements=("variant", ["linear" if r in linear.values() else
                                              "non-linear" for r in runs]))
    for key, unit in METRIC_UNITS.items():
        d[key] = ("variant", [float(metrics[r][key]) for r in runs], {"units": unit})
    for role, var, long in (("lash", "lash_torque", "torque of the lashed spring"),
                            ("curve", "dmf_twist", "twist of the DMF")):
        spring = springs[role]
        if not spring:
            continue
        get = ((lambda r, s=spring: results[r].spring_torque(s)) if role == "lash" else
               (lambda r, s=spring: results[r].dataset["twist"].sel(spring=s).values))
        d[var] = (("variant", "time"), np.array([get(r) for r in runs]),
                  {"units": "N*m" if role == "lash" else "rad", "long_name": f"{long} {spring}"})
    if springs["lash"]:
        contact = np.full((len(runs), d.sizes["time"]), np.nan)
        for i, r in enumerate(runs):
            rd = results[r].dataset
            if "lash_contact" in rd and springs["lash"] in rd["lash_spring"].values:
                contact[i] = rd["lash_contact"].sel(lash_spring=springs["lash"]).values
        d["lash_contact"] = (("variant", "time"), contact,
                             {"units": "1", "long_name": "backlash contact -1 / 0 / +1 "
                              "(NaN: no backlash)"})
    d.attrs |= {"nonlinear_elements": ", ".join(sorted(first.nonlinear)),
                "lash_spring": springs["lash"], "curve_spring": springs["curve"],
                "clutch_spring": springs["clutch"], "t_tip_s": t_tip, "pedal_from": pedal_from,
                "explanation": json.dumps(explain(metrics, cars, linear, springs, single))}
    d["alone_first_peak_to_peak"] = ("element", [single[n]["first_peak_to_peak"]
                                                 for n in single], {"units": "m/s^2"})
    d["alone_frequency"] = ("element", [single[n]["frequency"] for n in single],
                            {"units": "Hz"})
    d = d.assign_coords(element=list(single))
    return ShuffleVerification(d)


def _torque_input(run: EngineResult, resolve_cycles: bool) -> TorqueInput:
    t, torque = run.torque_series()
    if not resolve_cycles:
        torque = cycle_mean_torque(run.crank_angle, torque)
    return TorqueInput.table(t, torque, source=f"engine '{run.dataset.attrs.get('engine', '')}'")


def _shuffle_result(results: dict[str, Any], run: EngineResult, torque: TorqueInput, gear: int,
                    rpm: float, passes: int, residual: float, engine: str,
                    resolved: bool) -> ShuffleVerification:
    names = list(results)
    time = next(iter(results.values())).time
    metrics = {name: r.shuffle() for name, r in results.items()}
    fields = {"frequency": ("frequency", "Hz"), "peak_to_peak": ("peak_to_peak", "m/s^2"),
              "peak_to_peak_relative": ("relative_peak_to_peak", "1"),
              "mean_acceleration": ("mean_acceleration", "m/s^2"),
              "damping_ratio": ("damping_ratio", "1"), "rise_time": ("rise_time", "s"),
              "initial_jerk": ("initial_jerk", "m/s^3")}
    data: dict[str, Any] = {
        name: ("variant", [float(getattr(metrics[v], attr)) for v in names], {"units": unit})
        for name, (attr, unit) in fields.items()}
    for var, unit in (("acceleration", "m/s^2"), ("engine_speed", "rad/s"),
                      ("vehicle_speed", "m/s")):
        data[var] = (("variant", "time"), np.array([results[v][var].values for v in names]),
                     {"units": unit})
    data["engine_torque"] = ("time", np.asarray(torque(time), dtype=float),
                             {"units": "N*m", "long_name": "engine torque driving the drivetrain"})
    rt, rtorque = run.torque_series()
    data["engine_torque_resolved"] = ("engine_time", rtorque,
                                      {"units": "N*m", "long_name": "crank-angle resolved"})
    coords = {"variant": names, "time": time, "engine_time": rt}
    attrs = {"gear": gear, "engine_speed_rpm": rpm, "engine": engine,
             "coupling_passes": passes,
             "coupling_residual": residual if math.isfinite(residual) else -1.0,
             "torque": "crank-angle resolved" if resolved else "cycle mean",
             "reference": "paper §4.5, Figures 12, 13, 15"}
    return ShuffleVerification(xr.Dataset(data, coords=coords, attrs=attrs))


def verify_cyclic_irregularity(
    vehicle: Vehicle,
    engine: Engine,
    *,
    variants: Mapping[str, Vehicle] | None = None,
    gear: int = 5,
    engine_speed_rpm: float = 1000.0,
    pedal: float = 1.0,
    shaft: str | None = None,
    duration: float = 3.0,
    settle: float = 2.0,
) -> CyclicIrregularityVerification:
    """Torque oscillations of every shaft at a steady low engine speed (§4.5, Figures 14, 16).

    Parameters
    ----------
    vehicle, engine, variants
        As in :func:`verify_shuffle`.
    gear, engine_speed_rpm, pedal
        Operating point (paper: 5th gear, "n = 1,000 rpm is used as excitation"; full load).
    shaft
        The spring whose torque is plotted (paper: "a distinct drivetrain shaft, which is
        relevant for cyclic irregularity"); default: the first sideshaft (the spring on a rim
        node), through which the oscillation reaches the body.
    duration, settle
        Simulated time and the time after which amplitudes are read [s] (the transient of the
        start decays with the damping of the lowest mode).
    """
    vehicle.check_gear(gear)
    cars = _variants(vehicle, variants)
    omega = engine_speed_rpm * RPM
    run = engine.steady(speed=omega, pedal=pedal, cycles=3)
    t, torque, period = one_cycle(run)
    excitation = TorqueInput.table(t, torque, period=period,
                                   source=f"engine '{engine.name}' at {engine_speed_rpm:g} rpm")
    results = {name: simulate(car, SteadyPeriodic(gear=gear, engine_speed=omega,
                                                  torque=excitation, duration=duration,
                                                  settle=settle))
               for name, car in cars.items()}
    first = next(iter(results.values()))
    springs = [str(s) for s in first.dataset["spring"].values]
    if shaft is None:
        wheels = set(vehicle.wheel_nodes)
        shaft = next((name for name, (a, b) in vehicle.topology.springs.items()
                      if a in wheels or b in wheels), springs[-1])
    if shaft not in springs:
        raise ParameterError(f"no such spring; springs: {', '.join(springs)}", key="shaft",
                             value=shaft)
    names = list(results)
    amplitude = np.array([results[v].amplitude().values for v in names])
    late = first.time >= duration - 2.0 * period
    data = {
        "amplitude": (("variant", "spring"), amplitude,
                      {"units": "N*m", "long_name": "half peak-to-peak torque after settling"}),
        "shaft_torque": (("variant", "time"),
                         np.array([results[v].spring_torque(shaft)[late] for v in names]),
                         {"units": "N*m"}),
        "engine_torque": ("cycle_time", torque, {"units": "N*m"}),
        "mean_torque": ((), float(np.mean(torque)), {"units": "N*m"}),
    }
    coords = {"variant": names, "spring": springs, "time": first.time[late],
              "cycle_time": t}
    attrs = {"gear": gear, "engine_speed_rpm": engine_speed_rpm, "engine": engine.name,
             "pedal": pedal, "shaft": shaft, "settle_s": settle, "period_s": period,
             "reference": "paper §4.5, Figures 14, 16"}
    return CyclicIrregularityVerification(xr.Dataset(data, coords=coords, attrs=attrs))
