"""Evaluations of a block of samples: modal frequencies (compiled batch kernel), tip-in metrics,
forced-response amplitudes and steady-periodic cyclic-irregularity amplitudes (one model per
sample).

A :class:`Problem` is the spec bound to its vehicle; it is rebuilt from the spec and the
vehicle's content (:class:`~drivetrain.sweep.vehicle_source.VehicleSource`, never its path) in
every worker process (:func:`problem_for`, cached per digest), so a task carries only that
payload and the block of ``u``. :meth:`Problem.evaluate_block` is the one function every
executor runs: the same code, the same numbers, locally or on a cluster."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.sweep.designs import Design
from drivetrain.sweep.parameters import Scatter, bind_parameters
from drivetrain.sweep.spec import (
    QUANTITIES,
    ModalEvaluation,
    ResponseEvaluation,
    SteadyEvaluation,
    SweepSpec,
    TipInEvaluation,
    load_spec,
    positive_finite,
    quantity,
)
from drivetrain.sweep.vehicle_source import VehicleSource

if TYPE_CHECKING:
    from drivetrain.vehicles.embedded import EmbeddedVehicle

__all__ = ["BlockResult", "Output", "Problem", "evaluate_task", "problem_for", "warm_worker",
           "worker_task"]


@dataclass(frozen=True)
class Output:
    """One output variable per sample: ``name`` [``units``], from evaluation ``source``."""

    name: str
    units: str
    source: int
    long_name: str = ""
    band: tuple[float, float] | None = None


@dataclass
class BlockResult:
    """Values of a block: ``values[name]`` shape ``(n,)`` (NaN where failed) and ``errors`` (one
    message or ``""`` per sample)."""

    start: int
    x: np.ndarray
    values: dict[str, np.ndarray]
    errors: list[str]


def _use_case_text(text: str) -> str:
    """``"shuffle=1:1"`` (no objective: irrelevant to scatter) -> ``"shuffle=1:1:raise"``."""
    if "=" in text and text.split("=", 1)[1].count(":") == 1:
        return text + ":raise"
    return text


class Problem:
    """A sweep spec bound to its vehicle: groups, design, evaluations and outputs.

    Parameters
    ----------
    spec
        The sweep.
    embedded
        The vehicle a saved result was computed with (its values; the file is not read).
    vehicle
        The vehicle's content as it travels to a worker; ``None`` (and no ``embedded``): read
        ``spec.vehicle`` now, in this process.
    """

    def __init__(self, spec: SweepSpec, embedded: EmbeddedVehicle | None = None,
                 vehicle: VehicleSource | None = None) -> None:
        from pathlib import Path

        from drivetrain.vehicles.embedded import EmbeddedVehicle

        self.spec = spec
        if embedded is not None:  # a saved result: its own values, whatever the file is now
            self.vehicle_source = vehicle or VehicleSource(spec.vehicle,
                                                           embedded.sha256 or "unknown")
            loaded = embedded.vehicle
        else:
            try:
                self.vehicle_source = vehicle or VehicleSource.read(spec.vehicle)
                loaded = self.vehicle_source.load()
            except ParameterError as exc:
                if exc.key is not None and exc.key != "vehicle":
                    raise  # an entry of the vehicle file: names that file
                raise ParameterError(exc.reason, key="vehicle", value=spec.vehicle,
                                     expected="a built-in vehicle or the path of a TOML file"
                                     ) from None
            source = self.vehicle_source
            path = (str(Path(source.name).absolute()) if source.text is not None
                    else (str(loaded.path) if loaded.path is not None else None))
            embedded = EmbeddedVehicle(loaded, path, source.sha256)
        # the vehicle with the hash of its file, stored in a saved result
        self.embedded = embedded
        self.vehicle = loaded.modify(spec.modify) if spec.modify else loaded
        self.scatters: list[Scatter] = bind_parameters(spec, self.vehicle)
        d = spec.design
        levels: int | list[int] = (
            [len(s.levels) for s in self.scatters] if d.method == "grid" else d.levels)
        self.design = Design(d.method, d.samples, spec.seed, len(self.scatters), levels,
                             second_order=d.second_order)
        self.outputs: list[Output] = []
        self._modal: list[tuple[int, Any]] = []  # (evaluation index, resolved use case)
        self._slopes = False
        self._steady: dict[int, tuple[float, float | None, float]] = {}  # omega, amp, mean
        self._drives: dict[int, Any] = {}  # evaluation index -> periodic TorqueInput
        for k, ev in enumerate(spec.evaluate):
            if isinstance(ev, ModalEvaluation):
                self._bind_modal(k, ev)
            elif isinstance(ev, TipInEvaluation):
                self._check_tipin(k, ev)
                for m in ev.metrics:
                    self.outputs.append(Output(f"{ev.name}_{m}", _METRIC_UNITS.get(m, "1"), k,
                                               f"tip-in shuffle {m}"))
            elif isinstance(ev, SteadyEvaluation):
                self._bind_steady(k, ev)
            else:
                self._check_response(k, ev)
                self.outputs.append(Output(ev.name, "N*m", k,
                                           f"largest torque amplitude of {ev.element}, order "
                                           f"{ev.order:g}, over {ev.rpm} rpm"))
        names = [o.name for o in self.outputs]
        if len(set(names)) != len(names):
            raise ParameterError("two outputs of the same name", key="evaluate", value=names)

    def digest(self) -> str:
        """SHA-256 of the spec and of the vehicle's content (a store refuses to resume another
        sweep, or the same sweep file with an edited vehicle file)."""
        import hashlib

        return hashlib.sha256(f"{self.spec.digest()}:{self.vehicle_source.sha256}".encode()
                              ).hexdigest()

    def payload(self) -> dict[str, Any]:
        """What a worker needs to rebuild this problem: the spec and the vehicle's content."""
        return {"spec": self.spec.model_dump(mode="json"),
                "vehicle": self.vehicle_source.to_json()}

    def _check_gear(self, key: str, gear: int) -> None:
        try:
            self.vehicle.check_gear(gear)
        except ParameterError as exc:
            raise ParameterError(exc.reason, key=key, value=gear,
                                 expected=exc.expected) from None

    def _check_spring(self, key: str, name: str) -> None:
        springs = list(self.vehicle.topology.springs)
        if name not in springs:
            raise ParameterError(f"no such spring; springs: {', '.join(springs)}", key=key,
                                 value=name)

    def _check_tipin(self, k: int, ev: TipInEvaluation) -> None:
        """The tip-in evaluation ``k`` against the vehicle, before any sample: gear, metrics,
        times (pydantic checked their signs), units of the speeds and the torque."""
        import difflib
        from dataclasses import fields

        from drivetrain.analysis.shuffle import ShuffleMetrics

        key = f"evaluate.{k}"
        self._check_gear(f"{key}.gear", ev.gear)
        known = [f.name for f in fields(ShuffleMetrics)]
        for m in ev.metrics:
            if m not in known:
                close = difflib.get_close_matches(m, known, n=1)
                hint = f"did you mean '{close[0]}'? " if close else ""
                raise ParameterError(f"unknown metric; {hint}known: {', '.join(known)}",
                                     key=f"{key}.metrics", value=m)
        if not ev.metrics:
            raise ParameterError("no metric given", key=f"{key}.metrics", value=ev.metrics,
                                 expected=", ".join(known))
        if not ev.t_tip < ev.duration:
            raise ParameterError("the tip-in must happen before the end of the simulation",
                                 key=f"{key}.t_tip", value=ev.t_tip,
                                 expected=f"< duration = {ev.duration:g} s")
        points = ev.duration * ev.sample_rate
        if points > MAX_POINTS:
            raise ParameterError(
                f"duration x sample_rate = {points:.3g} output points per sample: at most "
                f"{MAX_POINTS:.0e}", key=f"{key}.duration", value=ev.duration)
        speeds, torque = self._tipin_quantities(ev, k)  # units checked (and remembered)
        for name, v in speeds.items():
            if not positive_finite(v):
                raise ParameterError("must be positive", key=f"{key}.{name}",
                                     value=getattr(ev, name))
        if not math.isfinite(torque):
            raise ParameterError("must be finite", key=f"{key}.torque", value=ev.torque)

    def _check_response(self, k: int, ev: ResponseEvaluation) -> None:
        """The response evaluation ``k`` against the vehicle, before any sample: gear, element,
        then one forced response of the nominal vehicle, whose input errors (speed grid,
        damping, excitation) are attributed to the keys of the file."""
        key = f"evaluate.{k}"
        self._check_gear(f"{key}.gear", ev.gear)
        self._check_spring(f"{key}.element", ev.element)
        from drivetrain.response import forced_response
        from drivetrain.response.damping import parse_damping
        from drivetrain.response.excitation import parse_excitation

        field = ""
        try:
            for field, parse in (("damping", parse_damping), ("excitation", parse_excitation)):
                parse(getattr(ev, field))
            field = ""
            forced_response(self.vehicle, [ev.gear], orders=[ev.order],
                            excitation=ev.excitation, damping=ev.damping, rpm=ev.rpm,
                            refine=False)
        except ParameterError as exc:
            field = field or {"orders": "order", "gear": "gear", "rpm": "rpm",
                              "damping": "damping", "excitation": "excitation"}.get(
                                  str(exc.key), "")
            if not field:
                raise ParameterError(str(exc), key=key) from None
            raise ParameterError(exc.reason, key=f"{key}.{field}",
                                 value=getattr(ev, field), expected=exc.expected) from None

    @property
    def labels(self) -> list[str]:
        return [s.label for s in self.scatters]

    @property
    def chunk(self) -> int:
        """Samples per task: large for the compiled modal kernel, a few for simulations."""
        if self.spec.design.chunk:
            return self.spec.design.chunk
        return 65_536 if all(isinstance(e, ModalEvaluation) for e in self.spec.evaluate) else 16

    def _bind_modal(self, k: int, ev: ModalEvaluation) -> None:
        from drivetrain.methodology.use_cases import resolve_use_cases, select_use_cases

        texts = [ev.use_case] if isinstance(ev.use_case, str) else list(ev.use_case)
        cases = resolve_use_cases(
            self.vehicle, select_use_cases(self.vehicle, [_use_case_text(t) for t in texts]))
        for case in cases:
            self._modal.append((k, case))
            self.outputs.append(Output(case.name, "Hz", k,
                                       f"gear {case.gear}, mode {case.mode_number} "
                                       f"({case.label})", ev.band_hz))
            if ev.sensitivities:
                self._slopes = True
                for s in self.scatters:
                    self.outputs.append(Output(
                        f"{case.name}_slope_{s.label}", "1", k,
                        f"d ln f / d ln p of {s.label}: phi/2 - kappa/2, eq. (19)"))

    def _bind_steady(self, k: int, ev: SteadyEvaluation) -> None:
        """Check the steady evaluation ``k`` against the vehicle; units to SI."""
        key = f"evaluate.{k}"
        self._check_gear(f"{key}.gear", ev.gear)
        self._check_spring(f"{key}.element", ev.element)
        if ev.engine is not None and (ev.order is not None or ev.amplitude is not None):
            raise ParameterError("give either engine or order and amplitude, not both",
                                 key=f"{key}.engine", value=ev.engine)
        if ev.engine is None and (ev.order is None or ev.amplitude is None):
            missing = "order" if ev.order is None else "amplitude"
            raise ParameterError("a sinusoidal drive needs order and amplitude (or give engine)",
                                 key=f"{key}.{missing}", value=None)
        if not ev.settle < ev.duration:
            raise ParameterError("must be shorter than duration", key=f"{key}.settle",
                                 value=ev.settle, expected=f"< {ev.duration} s")
        omega = quantity(ev.speed, "rad/s", f"{key}.speed")
        if not positive_finite(omega):
            raise ParameterError("must be positive", key=f"{key}.speed", value=ev.speed,
                                 expected="an engine speed such as '1000 rpm'")
        mean = quantity(ev.mean_torque, "N*m", f"{key}.mean_torque")
        amp = None
        if ev.amplitude is not None:
            amp = quantity(ev.amplitude, "N*m", f"{key}.amplitude")
        else:
            from drivetrain.engine import load_engine

            try:
                load_engine(str(ev.engine))
            except ParameterError as exc:
                raise ParameterError(exc.reason, key=f"{key}.engine", value=ev.engine,
                                     expected=exc.expected) from None
        self._steady[k] = (omega, amp, mean)
        drive = (f"order {ev.order:g}, {ev.amplitude}" if ev.engine is None
                 else f"engine '{ev.engine}', pedal {ev.pedal:g}")
        self.outputs.append(Output(ev.name, "N*m", k,
                                   f"steady-periodic torque amplitude of {ev.element} at "
                                   f"{ev.speed}, gear {ev.gear} ({drive})"))

    def _tipin_quantities(self, ev: TipInEvaluation, k: int) -> tuple[dict[str, float], float]:
        """The speeds and the torque of tip-in evaluation ``k`` in SI units."""
        key = f"evaluate.{k}"
        speeds: dict[str, float] = {}
        if ev.vehicle_speed is not None:
            speeds["vehicle_speed"] = quantity(ev.vehicle_speed, "m/s", f"{key}.vehicle_speed")
        if ev.engine_speed is not None:
            speeds["engine_speed"] = quantity(ev.engine_speed, "rad/s", f"{key}.engine_speed")
        if not speeds:
            speeds["vehicle_speed"] = 20.0 / 3.6  # 20 km/h: a first-gear tip-in
        return speeds, quantity(ev.torque, "N*m", f"{key}.torque")

    def steady_drive(self, k: int) -> tuple[float, Any]:
        """``(engine speed [rad/s], periodic TorqueInput)`` of steady evaluation ``k``, built
        once per process: ``T = mean + amplitude cos(order Omega t)``, or the last working cycle
        of the engine model at the steady speed (as :func:`verify_cyclic_irregularity`)."""
        omega, amp, mean = self._steady[k]
        if k not in self._drives:
            from drivetrain.simulation import TorqueInput

            ev = self.spec.evaluate[k]
            assert isinstance(ev, SteadyEvaluation)
            if ev.engine is None:
                assert ev.order is not None and amp is not None
                self._drives[k] = TorqueInput.harmonic(mean, omega, {ev.order: amp})
            else:
                from drivetrain.engine import load_engine
                from drivetrain.methodology.verification import one_cycle

                run = load_engine(ev.engine).steady(speed=omega, pedal=ev.pedal, cycles=3)
                t, torque, period = one_cycle(run)
                self._drives[k] = TorqueInput.table(
                    t, torque, period=period,
                    source=f"engine '{ev.engine}' at {ev.speed}, pedal {ev.pedal:g}")
        return omega, self._drives[k]

    @cached_property
    def chains(self) -> Any:
        from drivetrain.methodology.chains import GearChains

        return GearChains(self.vehicle, {c.gear for _, c in self._modal})

    # -- evaluation -------------------------------------------------------------------------
    def log_factors(self, u: np.ndarray) -> np.ndarray:
        """``x = ln(p / p0)`` per group, shape ``(n, D)``; NaN where not positive."""
        x = np.empty_like(u)
        for g, scatter in enumerate(self.scatters):
            x[:, g] = scatter.log_factor(u[:, g])
        return x

    def evaluate_block(self, start: int, stop: int,
                       hook: Callable[[int], None] | None = None,
                       u: np.ndarray | None = None) -> BlockResult:
        """Evaluate design rows ``start:stop`` (the task of every executor); ``u``: those rows
        of the design if the caller drew them already (the local pool does, so that a worker
        never imports the samplers)."""
        if hook is not None:
            hook(start)
        x = self.log_factors(self.design.block(start, stop) if u is None else u)
        n = len(x)
        values = {o.name: np.full(n, np.nan) for o in self.outputs}
        errors = [""] * n
        bad = ~np.all(np.isfinite(x), axis=1)
        for i in np.flatnonzero(bad):
            errors[i] = "a sampled value is not positive (normal distribution tail)"
        ok = np.flatnonzero(~bad)
        if self._modal and len(ok):
            self._modal_block(x, ok, values, errors)
        for k, ev in enumerate(self.spec.evaluate):
            if isinstance(ev, TipInEvaluation | ResponseEvaluation | SteadyEvaluation):
                for i in ok:
                    if errors[i]:
                        continue
                    try:
                        for name, v in self._simulate(ev, x[i], k).items():
                            values[name][i] = v
                    except Exception as exc:  # a diverging sample is recorded, not fatal
                        errors[i] = f"{type(exc).__name__}: {exc}"[:500]
                        for o in self.outputs:
                            if o.source == k:
                                values[o.name][i] = np.nan
        return BlockResult(int(start), x, values, errors)

    def _modal_block(self, x: np.ndarray, ok: np.ndarray, values: dict[str, np.ndarray],
                     errors: list[str]) -> None:
        from drivetrain.methodology.groups import ParameterGroup

        groups: list[ParameterGroup] = [s.group for s in self.scatters]
        for gear, network in sorted(self.chains.networks.items()):
            cases = [c for _, c in self._modal if c.gear == gear]
            c, j = self.chains.values(gear, groups, x[ok])
            maps = self.chains.membership(gear, groups) if self._slopes else None
            try:
                self._store_modal(cases, ok, _frequencies(network, c, j, maps), values)
            except Exception:  # find the failing samples one by one, keep the others
                for row, i in enumerate(ok):
                    try:
                        solved = _frequencies(network, c[row:row + 1], j[row:row + 1], maps)
                    except Exception as exc:
                        errors[i] = f"{type(exc).__name__}: {exc}"[:500]
                        continue
                    self._store_modal(cases, np.array([i]), solved, values)

    def _store_modal(self, cases: list[Any], rows: np.ndarray,
                     solved: tuple[np.ndarray, Any], values: dict) -> None:
        freq, sens = solved
        for case in cases:
            values[case.name][rows] = freq[:, case.index]
            if sens is not None:
                phi, kappa, (s_map, j_map) = sens
                # d ln f / d ln p_g = sum phi / 2 - sum kappa / 2 over the members, eq. (19)
                slopes = 0.5 * (phi[:, :, case.index] @ s_map.T
                                - kappa[:, :, case.index] @ j_map.T)
                for g, s in enumerate(self.scatters):
                    values[f"{case.name}_slope_{s.label}"][rows] = slopes[:, g]

    def _scaled(self, x: np.ndarray) -> Any:
        from drivetrain.methodology.groups import scaled_vehicle

        return scaled_vehicle(self.vehicle, {s.group: math.exp(float(v))
                                             for s, v in zip(self.scatters, x, strict=True)})

    def _simulate(self, ev: TipInEvaluation | ResponseEvaluation | SteadyEvaluation,
                  x: np.ndarray, k: int) -> dict[str, float]:
        car = self._scaled(x)
        if isinstance(ev, SteadyEvaluation):
            from drivetrain.simulation import SteadyPeriodic, simulate

            omega, drive = self.steady_drive(k)
            result = simulate(car, SteadyPeriodic(gear=ev.gear, engine_speed=omega, torque=drive,
                                                  duration=ev.duration, settle=ev.settle,
                                                  sample_rate=ev.sample_rate))
            out = {ev.name: float(result.amplitude().sel(spring=ev.element))}
        elif isinstance(ev, TipInEvaluation):
            from drivetrain.simulation.manoeuvres import TipIn

            speeds, torque = self._tipin_quantities(ev, k)
            metrics = _tipin_metrics(car, TipIn(gear=ev.gear, torque=torque, t_tip=ev.t_tip,
                                                rise_time=ev.rise_time, duration=ev.duration,
                                                sample_rate=ev.sample_rate, **speeds))
            out = {f"{ev.name}_{m}": float(metrics[m]) for m in ev.metrics}
        else:
            from drivetrain.response import forced_response

            response = forced_response(car, [ev.gear], orders=[ev.order],
                                       excitation=ev.excitation, damping=ev.damping, rpm=ev.rpm,
                                       refine=False)
            amp = response.dataset["torque_amplitude"].sel(spring=ev.element).values
            out = {ev.name: float(np.max(amp))}
        bad = [k for k, v in out.items() if not math.isfinite(v)]
        if bad:
            raise ArithmeticError(f"output {bad[0]} is not finite")
        return out


def _tipin_metrics(car: Any, manoeuvre: Any) -> dict[str, Any]:
    """Shuffle metrics of one tip-in, equal bit for bit to ``simulate(car, manoeuvre).shuffle()``
    without building its xarray Dataset (whose import and construction cost a worker ~0.6 s at
    start and ~15 % of every sample): the same solver, the longitudinal acceleration from the same
    output kernel as :meth:`SimulationResult.from_solution` (the state derivative of the vehicle
    speed) and the same :func:`shuffle_metrics` at the manoeuvre's tip-in time."""
    from drivetrain.simulation.solvers import CompiledSolver

    prepared = manoeuvre.prepare(car)
    model, torque = prepared.model, prepared.torque
    if torque.function is not None or not model.has_vehicle:  # not a tabulated tip-in
        from drivetrain.simulation.simulate import simulate

        return dict(simulate(car, manoeuvre).shuffle().to_dict())
    from drivetrain.analysis.shuffle import shuffle_metrics
    from drivetrain.simulation import _kernels

    out = CompiledSolver().solve(model, prepared.y0, torque, prepared.t_eval)
    t = np.ascontiguousarray(out.t, dtype=float)
    y = np.ascontiguousarray(out.y, dtype=float)
    modes = model.sample_modes(t, y, out.modes)
    dy = _kernels.outputs(t, y, *model.kernel_args(*torque.kernel_table()),  # type: ignore[call-arg]
                          modes)[0]
    t_event = float(prepared.attrs.get("t_tip_s", 0.0))
    return dict(shuffle_metrics(t, dy[:, model.slices()[2]], t_event=t_event).to_dict())


_METRIC_UNITS = {"frequency": "Hz", "frequency_fit": "Hz", "peak_to_peak": "m/s^2",
                 "first_peak": "m/s^2", "damping_ratio": "1", "log_decrement": "1",
                 "rise_time": "s", "initial_jerk": "m/s^3", "relative_peak_to_peak": "1"}


def _frequencies(network: Any, c: np.ndarray, j: np.ndarray,
                 maps: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, Any]:
    """Eigenfrequencies [Hz] of the variants (compiled kernel, :func:`modal_sweep`) and, with
    the group maps ``(G, springs), (G, inertias)``, ``(phi, kappa, maps)``."""
    from drivetrain.modal import modal_sweep

    sweep = modal_sweep(network, c, j, sensitivities=maps is not None).dataset
    freq = sweep["frequency"].values
    if maps is None:
        return freq, None
    return freq, (sweep["phi"].values, sweep["kappa"].values, maps)


MAX_POINTS = 50_000_000
"""Most output points (``duration x sample_rate``) of one simulated sample (400 MB of one
output trace: a sweep evaluates many)."""

_PROBLEMS: dict[str, Problem] = {}


def problem_for(spec: SweepSpec | dict[str, Any]) -> Problem:
    """The bound problem of ``spec`` (or of a :meth:`Problem.payload`: the spec and the
    vehicle's content), built once per process (workers cache it)."""
    vehicle: VehicleSource | None = None
    if isinstance(spec, dict) and set(spec) == {"spec", "vehicle"}:
        vehicle = VehicleSource.from_json(spec["vehicle"])
        spec = spec["spec"]
    spec = load_spec(spec)
    if vehicle is None:
        try:
            vehicle = VehicleSource.read(spec.vehicle)  # the file as it is now
        except ParameterError:
            return Problem(spec)  # raises, naming the key
    key = f"{spec.digest()}:{vehicle.sha256}"
    if key not in _PROBLEMS:
        _PROBLEMS.clear()
        _PROBLEMS[key] = Problem(spec, vehicle=vehicle)
    return _PROBLEMS[key]


def evaluate_task(payload: dict[str, Any], start: int, stop: int,
                  u: np.ndarray | None = None) -> BlockResult:
    """Picklable task of the process pool and of Dask: :meth:`Problem.payload` (the spec as
    JSON data and the vehicle's content), block bounds (and optionally the block's design rows
    ``u``, bit for bit those the worker would draw)."""
    return problem_for(payload).evaluate_block(start, stop, u=u)


_WORKER: list[Problem] = []  # the problem a pool worker was started with (warm_worker)


def warm_worker(payload: dict[str, Any],
                quantities: dict[tuple[str, str], float] | None = None,
                parent: int | None = None) -> None:
    """Pool initializer: die with the sweep's process ``parent``
    (:func:`~drivetrain.sweep.lifeline.tie_to`), take the parent's SI values of the spec's
    quantities (no unit registry to load) and bind the payload once per worker
    (:func:`worker_task` then gets only the block)."""
    if parent is not None:
        from drivetrain.sweep.lifeline import tie_to

        tie_to(parent)
    QUANTITIES.update(quantities or {})
    _WORKER[:] = [problem_for(payload)]


def worker_task(start: int, stop: int, u: np.ndarray) -> BlockResult:
    """Task of a local pool worker: design rows ``start:stop`` (``u``, drawn by the parent) of
    the problem bound by :func:`warm_worker`."""
    return _WORKER[0].evaluate_block(start, stop, u=u)
