"""Model updating in the time domain: fit parameter factors so a simulated tip-in matches a
measured one.

The unknowns are the logarithms ``x_g = ln(factor_g)`` of scale factors, one per parameter group
(a tied group such as ``("c7", "c8")`` shares one factor, as in
:func:`drivetrain.sensitivity.fitting.calibrate`), and the time shift ``s`` that aligns the
measurement (added to the measured time, as ``drivetrain simulate compare`` applies it; started at
its cross-correlation estimate, :func:`drivetrain.analysis.alignment.estimate_shift`, unless it is
given and held). The residual at the measured samples ``t_k`` of the window is

.. math::  r_k(x, s) = y_{sim}(t_k + s; x) - y_{meas}(t_k),

``y_sim`` the compiled non-linear simulation of the tip-in (linearly interpolated between its
output samples), and ``sum r_k^2`` is minimised within bounds on ``x`` by
:func:`scipy.optimize.least_squares` (trust-region reflective). The Jacobian columns of ``x`` are
central differences of the simulation (step ``h`` in ``ln(factor)``; truncation error
``O(h^2)``), the column of ``s`` is the time derivative of the simulated signal.

Uncertainty (Gauss-Newton linearisation at the optimum, e.g. Seber & Wild, *Nonlinear
Regression*, 1989, §2.1): with ``J`` the Jacobian, ``m`` samples and ``q`` unknowns, the
residual variance is ``s^2 = sum r_k^2 / (m - q)`` and

.. math::  \\mathrm{Cov}(\\hat x) = s^2 (J^T J)^{-1}, \\qquad
           \\rho_{ij} = C_{ij} / \\sqrt{C_{ii} C_{jj}},

the 95 % interval of a factor is ``exp(x_i +- t_{0.975, m-q} sqrt(C_ii))`` (Student t). These
intervals assume white residuals (measurement noise, not model error): a lag-one autocorrelation
of the residual above 0.5 is warned about, since the intervals are then too narrow.

Two parameters cannot be told apart from the record when ``|rho_ij| > 0.95``, or when ``J^T J``
(scaled to a unit diagonal) is near singular (condition number above ``1e8``): the eigenvector of
its smallest eigenvalue names the pair that trades off. Both are reported as warnings, with the
pair named.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult
from drivetrain.sensitivity.fitting import scale_groups

if TYPE_CHECKING:
    from drivetrain.io.measurements import Channel
    from drivetrain.simulation.torque import TorqueInput
    from drivetrain.vehicles import Vehicle

__all__ = ["ModeTarget", "ModelUpdate", "update_model"]

FITTABLE = ("inertia", "stiffness", "damping", "chassis", "tire")
"""Kinds of vehicle parameter a time-domain fit may scale."""
CORRELATION_LIMIT = 0.95
"""``|rho|`` above which two parameters are said not to be told apart."""
CONDITION_LIMIT = 1e8
"""Condition number of the unit-diagonal ``J^T J`` above which the fit is near singular."""
WHITE_LIMIT = 0.5
"""Lag-one autocorrelation of the residual above which the intervals are warned optimistic."""
LEVEL = 0.95


def _label(group: tuple[str, ...]) -> str:
    return "+".join(group)


def _groups(vehicle: Vehicle, parameters: Sequence[str | Sequence[str]]
            ) -> list[tuple[str, ...]]:
    groups: list[tuple[str, ...]] = []
    seen: set[str] = set()
    for entry in parameters:
        group = tuple(p.strip() for p in (entry.split("+") if isinstance(entry, str)
                                          else entry))
        if not group or any(not p for p in group):
            raise ParameterError("an empty parameter name", key="parameters", value=entry)
        for name in group:
            base = name.split("[")[0]
            if base not in vehicle.info:
                raise ParameterError(
                    f"unknown parameter; known: {', '.join(vehicle.parameter_names)}",
                    key="parameters", value=name)
            kind = vehicle.info[base].kind
            if kind not in FITTABLE:
                raise ParameterError(f"is a {kind}, which a fit does not change",
                                     key="parameters", value=name,
                                     expected="a stiffness, inertia, damping, tire or chassis "
                                              "value")
            value = vehicle.get(name)
            if np.all(np.asarray(value, dtype=float) == 0.0):
                raise ParameterError("is zero: a scale factor cannot change it",
                                     key="parameters", value=name)
            if name in seen:
                raise ParameterError("named twice", key="parameters", value=name)
            seen.add(name)
        groups.append(group)
    if not groups:
        raise ParameterError("no parameters to fit", key="parameters")
    return groups


def _select(ds: xr.Dataset, variable: str) -> tuple[np.ndarray, str]:
    """``name`` (over time only) or ``name[label]`` (one element, e.g. ``spring_torque[c7]``)."""
    name, _, label = variable.partition("[")
    label = label.rstrip("]")
    ok = [str(v) for v in ds.data_vars if ds[v].dims and ds[v].dims[0] == "time"]
    if name not in ds.data_vars or name not in ok:
        raise ParameterError(f"the simulation has no variable '{name}'; variables are "
                             f"{', '.join(ok)}", key="variable", value=variable)
    data = ds[name]
    if label:
        if data.ndim != 2:
            raise ParameterError(f"'{name}' has no elements to pick", key="variable",
                                 value=variable, expected=name)
        dim = data.dims[1]
        labels = [str(v) for v in ds[dim].values]
        if label not in labels:
            raise ParameterError(f"'{name}' has no element '{label}'; elements are "
                                 f"{', '.join(labels)}", key="variable", value=variable)
        data = data.isel({dim: labels.index(label)})
    elif data.ndim != 1:
        dim = data.dims[1]
        raise ParameterError(f"'{name}' is one signal per {dim}: pick one, e.g. "
                             f"'{name}[{ds[dim].values[0]}]'", key="variable", value=variable)
    return np.asarray(data.values, dtype=float), str(ds[name].attrs.get("units", ""))


@dataclass
class _Tip:
    """The tip-in manoeuvre and how a vehicle's run of it is read."""

    gear: int
    torque: float | TorqueInput
    vehicle_speed: float | None
    engine_speed: float | None
    t_tip: float
    rise_time: float
    duration: float
    variable: str
    rtol: float
    sample_rate: float = 1000.0
    runs: int = 0

    unit: str = ""

    def run(self, vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray, Any]:
        from drivetrain.simulation import CompiledSolver, TipIn, simulate

        man = TipIn(gear=self.gear, vehicle_speed=self.vehicle_speed,
                    engine_speed=self.engine_speed, torque=self.torque, t_tip=self.t_tip,
                    rise_time=self.rise_time, duration=self.duration,
                    sample_rate=self.sample_rate)
        result = simulate(vehicle, man, CompiledSolver(rtol=self.rtol))
        self.runs += 1
        y, self.unit = _select(result.dataset, self.variable)
        return np.asarray(result.dataset["time"].values, dtype=float), y, result


@dataclass(frozen=True)
class ModeTarget:
    """An identified mode for the modal residuals of :func:`update_model`.

    Parameters
    ----------
    frequency_hz
        Damped frequency [Hz].
    damping_ratio
        Damping ratio [1].
    frequency_std_hz
        Its standard deviation [Hz] (a 95 % interval is 3.92 of them).
    damping_std
        Standard deviation of the damping ratio [1].
    time_s
        Measured time [s] at which the model is linearised (default: the middle of the fit
        window; for a tip-in, the middle of the identified record).
    record
        ``(start, end, band_low, band_high)`` of the identification [s, s, Hz, Hz], or
        ``None``. Given, the same identification is run on the prior's simulated signal over
        the same record, and its difference from the prior's linearised mode (the estimator's
        own bias on this manoeuvre: a tip-in's damping grows as the car speeds up, which no
        single linearisation holds) is taken off the target.
    """

    frequency_hz: float
    damping_ratio: float
    frequency_std_hz: float
    damping_std: float
    time_s: float | None = None
    record: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        for key in ("frequency_hz", "damping_ratio", "frequency_std_hz", "damping_std"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError(f"{key} must be positive and finite", key="modes",
                                     value=value)

    @classmethod
    def from_identification(cls, identified: Any, *, dominant_only: bool = True
                            ) -> list[ModeTarget]:
        """Targets from ``drivetrain identify``: a
        :class:`~drivetrain.analysis.identification.ModalIdentification` or its JSON
        (``to_dict()``), standard deviations from the 95 % bootstrap intervals (width / 3.92).

        Parameters
        ----------
        identified
            The identification or its dictionary.
        dominant_only
            Only the mode of the largest amplitude (default), else every mode.

        Raises
        ------
        ParameterError
            If no mode was identified or the intervals are missing (no bootstrap).
        """
        data = identified if isinstance(identified, Mapping) else identified.to_dict()
        found = list(data.get("modes", []))
        if not found:
            raise ParameterError("holds no identified mode", key="modes")
        if dominant_only:
            found = [max(found, key=lambda m: abs(float(m.get("amplitude", 0.0))))]
        start, end = data.get("start_s"), data.get("end_s")
        time = None if start is None or end is None else 0.5 * (float(start) + float(end))
        band = data.get("band_hz") or [None, None]
        record = None
        if start is not None and end is not None and None not in band:
            record = (float(start), float(end), float(band[0]), float(band[1]))
        out = []
        for mode in found:
            f_ci, z_ci = mode.get("frequency_ci_hz"), mode.get("damping_ci")
            if not f_ci or not z_ci or None in (*f_ci, *z_ci):
                raise ParameterError("a mode has no interval: identify with a bootstrap",
                                     key="modes", value=mode.get("frequency_hz"))
            z95 = 2 * 1.959964
            out.append(cls(float(mode["frequency_hz"]), float(mode["damping_ratio"]),
                           (float(f_ci[1]) - float(f_ci[0])) / z95,
                           (float(z_ci[1]) - float(z_ci[0])) / z95, time, record))
        return out


class ModelUpdate(DatasetResult):
    """Result of :func:`update_model`.

    Dataset: over ``time`` (the measured samples of the window, measured time base) the
    ``measured``, ``prior`` and ``fitted`` signals; over ``parameter`` (group labels such as
    ``"c7+c8"``) ``factor``, ``ci_low``, ``ci_high`` (95 %) and ``std_log`` (standard deviation
    of ``ln factor``); ``correlation`` over ``(parameter, parameter_other)``. Attributes: the
    variable, unit, channel and file, gear, the shift and its standard deviation, the RMS
    residual of the prior and of the fit, the noise estimate ``s``, the condition number, the
    evaluations and the warnings (one per line).

    Parameters
    ----------
    dataset
        The dataset described above (as :func:`update_model` builds it).
    """

    @property
    def factors(self) -> dict[str, float]:
        """Group label -> fitted factor."""
        return {str(p): float(f) for p, f in zip(self.dataset["parameter"].values,
                                                 self.dataset["factor"].values, strict=True)}

    @property
    def intervals(self) -> dict[str, tuple[float, float]]:
        """Group label -> 95 % confidence interval of the factor."""
        d = self.dataset
        return {str(p): (float(lo), float(hi)) for p, lo, hi in
                zip(d["parameter"].values, d["ci_low"].values, d["ci_high"].values, strict=True)}

    @property
    def correlations(self) -> dict[str, dict[str, float]]:
        """Correlation between the estimates of every two groups."""
        d = self.dataset
        names = [str(p) for p in d["parameter"].values]
        c = d["correlation"].values
        return {a: {b: float(c[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)}

    @property
    def warnings(self) -> list[str]:
        return [w for w in str(self.dataset.attrs.get("warnings", "")).split("\n") if w]

    @property
    def residual(self) -> float:
        """RMS residual of the fit, in the unit of the signal."""
        return float(self.dataset.attrs["residual_rms"])

    def to_dataset(self) -> xr.Dataset:
        """The underlying dataset (signals, factors, intervals, correlations; not a copy)."""
        return self.dataset

    def modification(self, digits: int = 6) -> str:
        """The fitted factors as a modification expression (``"c7*=1.3, c8*=1.3"``)."""
        return ", ".join(f"{name}*={factor:.{digits}g}"
                         for label, factor in self.factors.items() for name in label.split("+"))

    def apply(self, vehicle: Vehicle) -> Vehicle:
        """``vehicle`` (the prior) with the fitted factors applied."""
        groups = [tuple(label.split("+")) for label in self.factors]
        return scale_groups(vehicle, groups, np.log(list(self.factors.values())))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (``drivetrain calibrate --measurement ... --json``)."""
        a = self.dataset.attrs
        std = self.dataset["std_log"].values
        return {
            "parameters": {p: {"factor": f, "ci": [_finite(v) for v in self.intervals[p]],
                               "std_log": _finite(s)}
                           for (p, f), s in zip(self.factors.items(), std, strict=True)},
            "residual": self.residual, "residual_prior": float(a["prior_rms"]),
            "unit": str(a["unit"]), "variable": str(a["variable"]),
            "channel": str(a["channel"]), "gear": int(a["gear"]),
            "shift_s": float(a["shift_s"]), "shift_source": str(a["shift_source"]),
            "window_s": [float(a["window_start_s"]), float(a["window_end_s"])],
            "correlations": {k: {b: _finite(r) for b, r in v.items()}
                             for k, v in self.correlations.items()},
            "condition": _finite(float(a["condition"])),
            "simulations": int(a["simulations"]), "message": str(a["message"]),
            "modes": self.modes(),
            "warnings": self.warnings,
        }

    def modes(self) -> list[dict[str, float]]:
        """Identified against the prior and the fitted model's modes (empty without modes)."""
        d = self.dataset
        if "mode_frequency" not in d:
            return []
        keys = {"identified_hz": "mode_frequency", "identified_damping": "mode_damping",
                "prior_hz": "prior_mode_frequency", "prior_damping": "prior_mode_damping",
                "fitted_hz": "fitted_mode_frequency", "fitted_damping": "fitted_mode_damping",
                "time_s": "mode_time"}
        return [{k: float(d[v].values[i]) for k, v in keys.items()}
                for i in range(d.sizes["mode"])]

    def summary(self) -> list[str]:
        a = self.dataset.attrs
        unit = a["unit"]
        lines = [f"{a['variable']} against '{a['channel']}' of {a['measurement']}, gear "
                 f"{a['gear']}, window {float(a['window_start_s']):.4g}.."
                 f"{float(a['window_end_s']):.4g} s, shift {float(a['shift_s']):+.5g} s "
                 f"({a['shift_source']})",
                 f"RMS residual {float(a['prior_rms']):.4g} -> {self.residual:.4g} {unit} "
                 f"({int(a['simulations'])} simulations)"]
        for p, f in self.factors.items():
            lo, hi = self.intervals[p]
            lines.append(f"{p}: x{f:.4f} (95 % interval {lo:.4f}..{hi:.4f})")
        for mode in self.modes():
            lines.append(f"mode {mode['identified_hz']:.4g} Hz / {mode['identified_damping']:.4g}"
                         f" identified: model {mode['prior_hz']:.4g} Hz / "
                         f"{mode['prior_damping']:.4g} -> {mode['fitted_hz']:.4g} Hz / "
                         f"{mode['fitted_damping']:.4g}")
        lines += [f"warning: {w}" for w in self.warnings]
        return lines

    def plot(self, ax: Any = None) -> Any:
        """Measured, prior and fitted signal over the window."""
        from drivetrain.plotting.style import figure_axes

        fig, ax = figure_axes(ax)
        d = self.dataset
        ax.plot(d["time"], d["measured"], color="0.55", lw=0.8, label="measured")
        ax.plot(d["time"], d["prior"], color="C1", ls="--", label="prior model")
        ax.plot(d["time"], d["fitted"], color="C0", label="fitted model")
        ax.set_xlabel("measured time [s]")
        ax.set_ylabel(f"{d.attrs['variable']} [{d.attrs['unit']}]")
        ax.set_title(", ".join(f"{p} x{f:.3g}" for p, f in self.factors.items()),
                     fontsize="small")
        ax.legend(fontsize="small")
        return fig


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def _window(t: np.ndarray, window: tuple[float, float] | None) -> tuple[float, float]:
    if window is None:
        return float(t[0]), float(t[-1])
    lo, hi = (float(w) for w in window)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ParameterError("needs START < END", key="window", value=window, expected="s")
    if lo < t[0] - 1e-12 or hi > t[-1] + 1e-12:
        raise ParameterError(f"lies outside the record ({t[0]:.6g}..{t[-1]:.6g} s)",
                             key="window", value=window, expected="s within the record")
    return lo, hi


def _measured(measured: Channel | tuple[Any, Any], unit: str
              ) -> tuple[np.ndarray, np.ndarray, str, str]:
    from drivetrain.io.measurements import Channel

    if isinstance(measured, Channel):
        ch = measured.to(unit) if unit else measured
        t, y, name, source = ch.time, ch.values, ch.name, ch.source
    else:
        t, y = (np.asarray(a, dtype=float) for a in measured)
        name, source = "measured", "<array>"
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.shape != y.shape or t.ndim != 1:
        raise ParameterError("time and values differ in shape", key="measured")
    bad = np.flatnonzero(~(np.isfinite(t) & np.isfinite(y)))
    if bad.size:
        raise ParameterError(f"sample {int(bad[0])} is not finite (a gap in the record)",
                             key="measured", value=float(y[bad[0]]))
    if np.any(np.diff(t) <= 0):
        raise ParameterError("time is not strictly increasing", key="measured")
    return t, y, name, source


def update_model(
    vehicle: Vehicle,
    measured: Channel | tuple[Any, Any],
    parameters: Sequence[str | Sequence[str]],
    *,
    gear: int = 1,
    torque: float | TorqueInput = 150.0,
    vehicle_speed: float | None = None,
    engine_speed: float | None = None,
    t_tip: float = 0.5,
    rise_time: float = 0.02,
    variable: str = "acceleration",
    window: tuple[float, float] | None = None,
    shift: float | None = None,
    max_factor: float = 4.0,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    modes: Sequence[ModeTarget] | None = None,
    time_domain: bool = True,
    rtol: float = 1e-8,
    step: float = 1e-3,
) -> ModelUpdate:
    """Fit parameter factors so that the simulated tip-in matches a measured channel.

    Parameters
    ----------
    vehicle
        The prior model.
    measured
        A :class:`~drivetrain.io.measurements.Channel` (converted to the unit of ``variable``)
        or ``(t, values)`` in that unit.
    parameters
        Names or tied groups (``"c7+c8"``, ``("c7", "c8")``, ``"c2.damping"``, ``"tire.b3"``).
    gear, torque, vehicle_speed, engine_speed, t_tip, rise_time
        The simulated tip-in (:class:`~drivetrain.simulation.TipIn`): torque after it [N*m] or
        a trace, speed before it [m/s or rad/s; default 18 km/h], its time and ramp [s].
    variable
        Simulated variable over time, or one element of it (``"spring_torque[c7]"``).
    window
        ``(start, end)`` of the fit in measured time [s]; default: the whole record (its start
        moved, if needed, to ``t_tip`` before the measured tip-in, where the simulation starts).
    shift
        Hold the time shift at this value [s] instead of fitting it.
    max_factor
        Default bounds: each factor within ``[1/max_factor, max_factor]``.
    bounds
        Group label -> ``(lower, upper)`` factor bounds (they must contain 1).
    modes
        Identified modes (:class:`ModeTarget`, e.g. :meth:`ModeTarget.from_identification`)
        whose damped frequency and damping ratio the linearised model
        (:func:`~drivetrain.simulation.linearise.linearise` of the simulated state at the
        mode's time) should match; residuals ``(model - identified) / std``.
    time_domain
        Fit the time signal (default); ``False``: the modes alone.
    rtol
        Relative tolerance of the simulation (small, so that the differences are clean).
    step
        Central-difference step in ``ln(factor)``.

    Returns
    -------
    ModelUpdate
        Factors, 95 % intervals, correlations, signals and warnings (module docstring).

    Raises
    ------
    ParameterError
        Bad input (an unknown parameter or gear, a window outside the record, a gap), before
        any simulation where it can be told.
    """
    from scipy.optimize import least_squares
    from scipy.stats import norm
    from scipy.stats import t as student

    from drivetrain.analysis.alignment import estimate_shift

    vehicle.check_gear(gear)
    groups = _groups(vehicle, parameters)
    labels = [_label(g) for g in groups]
    if not (math.isfinite(max_factor) and max_factor > 1.0):
        raise ParameterError("must be above 1", key="max_factor", value=max_factor)
    p = len(groups)
    lower, upper = np.full(p, -math.log(max_factor)), np.full(p, math.log(max_factor))
    for key, (lo, hi) in (bounds or {}).items():
        if key not in labels:
            raise ParameterError("has bounds but is not fitted", key="bounds", value=key)
        if not (0 < lo <= 1.0 <= hi):
            raise ParameterError("factor bounds must be positive and contain 1",
                                 key="bounds", value=(lo, hi))
        lower[labels.index(key)], upper[labels.index(key)] = math.log(lo), math.log(hi)
    if isinstance(measured, tuple):
        t_all, y_all, channel, source = _measured(measured, "")
    else:
        t_all, y_all = measured.time, measured.values  # converted below, once the unit is known
        channel, source = measured.name, measured.source
    start, end = _window(np.asarray(t_all, dtype=float), window)
    if vehicle_speed is None and engine_speed is None:
        vehicle_speed = 5.0  # 18 km/h, the tip-in command's default
    tip = _Tip(gear, torque, vehicle_speed, engine_speed, t_tip, rise_time,
               duration=t_tip + (float(t_all[-1]) - float(t_all[0])) + 0.5, variable=variable,
               rtol=rtol, sample_rate=min(max(1000.0, 2.0 / float(np.median(np.diff(t_all)))),
                                          20000.0))
    t_sim, y_prior_sim, _ = tip.run(vehicle)
    unit = tip.unit
    if not isinstance(measured, tuple):
        t_all, y_all, channel, source = _measured(measured, unit)
    if shift is None:
        est = estimate_shift(t_sim, y_prior_sim, t_all, y_all)
        shift0, source_shift = est.shift, "fitted from the cross-correlation estimate"
    else:
        shift0, source_shift = float(shift), "given"
    if window is None:  # where the simulation starts: t_tip before its tip-in
        start = max(start, float(t_sim[0]) - shift0)
    inside = (t_all >= start - 1e-12) & (t_all <= end + 1e-12)
    tk, yk = t_all[inside], y_all[inside]
    if tk.size < p + 11:
        raise ParameterError(f"holds {tk.size} samples, too few to fit {p + 1} unknowns",
                             key="window", value=(start, end), expected=f">= {p + 11} samples")
    lead = float(t_sim[0]) - (tk[0] + shift0)
    if lead > 1e-9:
        raise ParameterError(
            f"starts {lead:.4g} s before the simulated record (it holds {t_tip:g} s of steady "
            "driving before the tip-in): start the window later or simulate longer before the "
            "tip-in (--t-tip)",
            key="window", value=(start, end))
    if tk[-1] + shift0 > t_sim[-1]:
        raise ParameterError("ends after the simulated record", key="window",
                             value=(start, end))

    cache: dict[bytes, tuple[np.ndarray, np.ndarray, Any]] = {}

    def signal(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, Any]:
        key = np.asarray(x, dtype=float).tobytes()
        if key not in cache:
            cache[key] = tip.run(scale_groups(vehicle, groups, x))
        return cache[key]

    targets = list(modes or [])
    if not time_domain and not targets:
        raise ParameterError("a fit without the time domain needs identified modes",
                             key="modes")
    fit_shift = shift is None and time_domain
    q = p + fit_shift
    mode_index, mode_times = _match_modes(targets, signal(np.zeros(p))[2], shift0, tk)
    warnings: list[str] = []
    bias = _estimator_bias(targets, signal(np.zeros(p)), mode_index, mode_times, shift0,
                           warnings)
    goal = np.array([v for t in targets for v in (t.frequency_hz, t.damping_ratio)]) - bias
    sigma = np.array([v for t in targets for v in (t.frequency_std_hz, t.damping_std)])

    def modal(x: np.ndarray) -> np.ndarray:
        values = _model_modes(signal(x)[2], mode_index, mode_times)
        return (values - goal) / sigma if targets else np.zeros(0)

    def split(z: np.ndarray) -> tuple[np.ndarray, float]:
        return z[:p], (float(z[p]) if fit_shift else shift0)

    def time_rows(z: np.ndarray) -> np.ndarray:
        x, s = split(z)
        ts, ys, _ = signal(x)
        return np.interp(tk + s, ts, ys) - yk

    def fun(z: np.ndarray, weight: float, with_modes: bool) -> np.ndarray:
        rows = [weight * time_rows(z)] if time_domain else []
        if with_modes:
            rows.append(modal(z[:p]))
        return np.concatenate(rows)

    def jac(z: np.ndarray, weight: float, with_modes: bool) -> np.ndarray:
        x, s = split(z)
        blocks = []
        if time_domain:
            columns = []
            for g in range(p):
                e = np.zeros(p)
                e[g] = step
                plus, minus = signal(x + e), signal(x - e)
                columns.append((np.interp(tk + s, *plus[:2]) - np.interp(tk + s, *minus[:2]))
                               / (2 * step))
            if fit_shift:
                ts, ys, _ = signal(x)
                columns.append(np.interp(tk + s, ts, np.gradient(ys, ts)))
            blocks.append(weight * np.column_stack(columns))
        if with_modes:
            columns = []
            for g in range(p):
                e = np.zeros(p)
                e[g] = step
                columns.append((modal(x + e) - modal(x - e)) / (2 * step))
            if fit_shift:
                columns.append(np.zeros(len(goal)))
            blocks.append(np.column_stack(columns))
        return np.vstack(blocks)

    z = np.concatenate([np.zeros(p), [shift0] if fit_shift else []])
    span = float(t_sim[-1] - t_sim[0])
    lo_z = np.concatenate([lower, [shift0 - 0.25 * span] if fit_shift else []])
    hi_z = np.concatenate([upper, [shift0 + 0.25 * span] if fit_shift else []])

    def solve(z0: np.ndarray, weight: float, with_modes: bool) -> Any:
        return least_squares(fun, z0, jac=jac, bounds=(lo_z, hi_z), method="trf",
                             x_scale="jac", xtol=1e-10, ftol=1e-12, gtol=1e-10, max_nfev=100,
                             args=(weight, with_modes))

    weight, s2 = 1.0, 1.0
    if time_domain:  # the time domain alone first: its residual variance weighs it below
        solution = solve(z, 1.0, False)
        z = solution.x
        r = time_rows(z)
        s2 = float(r @ r) / (r.size - q)
    if targets:  # jointly, the time rows scaled by 1/s: every row then has unit variance
        weight = 1.0 / math.sqrt(s2) if time_domain else 1.0
        solution = solve(z, weight, True)
        z = solution.x
    x, s_fit = split(z)
    J = jac(z, weight, bool(targets))
    rows = J.shape[0]
    dof = rows - q
    # known unit variance with modes (their stated intervals); else estimated, s^2
    scale = 1.0 if targets else s2
    cov, condition = _covariance(J, scale, [*labels, "shift"][:q], variable, warnings)
    std_all = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std_all, std_all)
    for i in range(p):
        for j in range(i + 1, p):
            if math.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATION_LIMIT:
                warnings.append(
                    f"{labels[i]} and {labels[j]} cannot be told apart from this record: their "
                    f"estimates correlate {corr[i, j]:+.3f} (|r| > {CORRELATION_LIMIT}), the "
                    "fit can trade one for the other and their intervals do not hold; tie "
                    "them or fix one")
    width = float(student.ppf(0.5 + LEVEL / 2, max(dof, 1)) if not targets
                  else norm.ppf(0.5 + LEVEL / 2))
    std = std_all[:p]
    with np.errstate(over="ignore"):  # an unidentified factor: interval 0..inf
        ci_low = np.where(np.isfinite(std), np.exp(x - width * std), np.nan)
        ci_high = np.where(np.isfinite(std), np.exp(x + width * std), np.nan)
    for g in range(p):
        if x[g] <= lower[g] + 1e-6 or x[g] >= upper[g] - 1e-6:
            side = "lower" if x[g] <= lower[g] + 1e-6 else "upper"
            warnings.append(f"{labels[g]} ends at its {side} bound x{math.exp(x[g]):.4g}: the "
                            "interval assumes a free optimum")
    r = time_rows(z)
    rc = r - r.mean()
    lag1 = float(rc[1:] @ rc[:-1] / (rc @ rc)) if rc @ rc > 0 else 0.0
    if time_domain and lag1 > WHITE_LIMIT:
        warnings.append(f"the residual is not white (lag-one autocorrelation {lag1:.2f}): "
                        "model error, not noise, dominates and the intervals are too narrow")
    ts0, ys0, _ = signal(np.zeros(p))
    prior = np.interp(tk + shift0, ts0, ys0)
    shift_std = float(std_all[p]) if fit_shift else 0.0
    data: dict[str, Any] = {
        "measured": ("time", yk, {"units": unit}),
        "prior": ("time", prior, {"units": unit, "long_name": "prior model, initial shift"}),
        "fitted": ("time", r + yk, {"units": unit}),
        "factor": ("parameter", np.exp(x)),
        "ci_low": ("parameter", ci_low, {"long_name": f"{LEVEL:.0%} interval, lower"}),
        "ci_high": ("parameter", ci_high, {"long_name": f"{LEVEL:.0%} interval, upper"}),
        "std_log": ("parameter", std, {"long_name": "standard deviation of ln factor"}),
        "correlation": (("parameter", "parameter_other"), corr[:p, :p])}
    if targets:
        before = _model_modes(signal(np.zeros(p))[2], mode_index, mode_times).reshape(-1, 2)
        after = _model_modes(signal(x)[2], mode_index, mode_times).reshape(-1, 2)
        data |= {
            "mode_frequency": ("mode", goal[0::2] + bias[0::2],
                               {"units": "Hz", "long_name": "identified"}),
            "mode_frequency_bias": ("mode", bias[0::2], {
                "units": "Hz", "long_name": "identification of the prior's simulation minus "
                                            "its linearised mode (taken off the target)"}),
            "mode_damping_bias": ("mode", bias[1::2], {"units": "1"}),
            "mode_frequency_std": ("mode", sigma[0::2], {"units": "Hz"}),
            "mode_damping": ("mode", goal[1::2] + bias[1::2],
                             {"units": "1", "long_name": "identified"}),
            "mode_damping_std": ("mode", sigma[1::2], {"units": "1"}),
            "prior_mode_frequency": ("mode", before[:, 0], {"units": "Hz"}),
            "prior_mode_damping": ("mode", before[:, 1], {"units": "1"}),
            "fitted_mode_frequency": ("mode", after[:, 0], {"units": "Hz"}),
            "fitted_mode_damping": ("mode", after[:, 1], {"units": "1"}),
            "mode_time": ("mode", mode_times - shift0, {"units": "s",
                                               "long_name": "measured time linearised at"})}
    ds = xr.Dataset(
        data,
        coords={"time": ("time", tk, {"units": "s", "long_name": "measured time"}),
                "parameter": labels, "parameter_other": labels},
        attrs={"variable": variable, "unit": unit, "channel": channel, "measurement": source,
               "vehicle": vehicle.name, "gear": int(gear), "t_tip_s": float(t_tip),
               "shift_s": float(s_fit), "shift_std_s": _nan(shift_std),
               "shift_source": source_shift if fit_shift or shift is not None
               else "cross-correlation estimate, held", "window_start_s": float(tk[0]),
               "window_end_s": float(tk[-1]),
               "prior_rms": float(np.sqrt(np.mean((prior - yk) ** 2))),
               "residual_rms": float(np.sqrt(np.mean(r**2))),
               "noise_std": math.sqrt(float(r @ r) / max(r.size - q, 1)),
               "time_domain": int(time_domain), "modes": len(targets),
               "dof": int(dof), "condition": float(condition), "simulations": int(tip.runs),
               "message": str(solution.message), "status": int(solution.status),
               "warnings": "\n".join(warnings)})
    return ModelUpdate(ds)


def _covariance(J: np.ndarray, scale: float, names: list[str], variable: str,
                warnings: list[str]) -> tuple[np.ndarray, float]:
    """``scale (J^T J)^-1`` through the unit-diagonal ``J^T J``; the near-singular pair and the
    parameters without effect are added to ``warnings``."""
    q = J.shape[1]
    norms = np.linalg.norm(J, axis=0)
    cov = np.full((q, q), np.nan)
    condition = math.inf
    live = norms > 1e-12 * max(float(norms.max()), 1e-300)
    for dead in np.flatnonzero(~live):
        warnings.append(f"{names[dead]} has no visible effect on {variable} in this record: it "
                        "cannot be fitted")
    if not np.any(live):
        return cov, condition
    Js = J[:, live] / norms[live]
    eig, vec = np.linalg.eigh(Js.T @ Js)
    condition = float(eig[-1] / eig[0]) if eig[0] > 0 else math.inf
    # a (near) null direction gets the variance its floored eigenvalue implies: huge, so that
    # its parameters' intervals open up and their correlation goes to -+1
    lam = np.maximum(eig, float(eig[-1]) * 1e-15)
    idx = np.flatnonzero(live)
    cov[np.ix_(idx, idx)] = scale * ((vec / lam) @ vec.T) / np.outer(norms[live], norms[live])
    if condition > CONDITION_LIMIT and idx.size > 1:
        order = np.argsort(-np.abs(vec[:, 0]))
        pair = [names[idx[i]] for i in order[:2]]
        warnings.append(
            f"the fit is near singular (condition number {condition:.3g} of J^T J): "
            f"{' and '.join(pair)} cannot be told apart from this record; tie them or fix one")
    return cov, condition


def _state_at(result: Any, time: float) -> np.ndarray:
    ds = result.dataset.sel(time=time, method="nearest")
    return np.asarray(result.model.state(
        twist={str(k): float(ds["twist"].sel(spring=k)) for k in ds["spring"].values},
        speed={str(k): float(ds["speed"].sel(dof=k)) for k in ds["dof"].values},
        vehicle_speed=float(ds["vehicle_speed"])))


def _linearised(result: Any, time: float) -> Any:
    from drivetrain.simulation.linearise import linearise

    return linearise(result.model, _state_at(result, time))


def _match_modes(targets: Sequence[ModeTarget], result: Any, shift: float, tk: np.ndarray
                 ) -> tuple[list[int], np.ndarray]:
    """For each target the prior's linearised mode nearest in frequency, at the target's time
    (measured, default the window's middle) converted to simulation time."""
    index: list[int] = []
    times = []
    for target in targets:
        t_meas = 0.5 * (tk[0] + tk[-1]) if target.time_s is None else float(target.time_s)
        times.append(t_meas)
        freqs = _linearised(result, t_meas + shift).frequencies_hz
        if not freqs.size:
            raise ParameterError("the linearised model has no oscillating mode", key="modes")
        k = int(np.argmin(np.abs(np.log(freqs / target.frequency_hz))))
        if abs(math.log(freqs[k] / target.frequency_hz)) > math.log(1.5):
            raise ParameterError(
                f"no mode of the model near {target.frequency_hz:.4g} Hz (nearest "
                f"{freqs[k]:.4g} Hz)", key="modes", value=target.frequency_hz)
        index.append(k)
    return index, np.asarray(times, dtype=float) + shift


def _estimator_bias(targets: Sequence[ModeTarget], run: tuple[np.ndarray, np.ndarray, Any],
                    index: list[int], times: np.ndarray, shift: float, warnings: list[str]
                    ) -> np.ndarray:
    """``[df_1, dzeta_1, ...]``: the identification of the prior's own simulated signal over
    each target's record minus the prior's linearised mode (0 for a target without a
    record)."""
    from drivetrain.analysis.identification import identify_modes

    ts, ys, result = run
    linear = _model_modes(result, index, times)
    out = np.zeros(2 * len(targets))
    for i, target in enumerate(targets):
        if target.record is None:
            continue
        start, end, lo, hi = target.record
        try:
            found = identify_modes(ts, ys, start=start + shift, end=end + shift, band=(lo, hi),
                                   bootstrap=0)
        except (ParameterError, ValueError):
            continue  # the simulated record does not cover it: no correction
        if not found.frequencies_hz.size:
            continue
        near = np.flatnonzero(np.abs(found.frequencies_hz / linear[2 * i] - 1) < 0.15)
        if near.size > 1:
            warnings.append(
                f"the identification splits the simulated ringing near "
                f"{linear[2 * i]:.3g} Hz into {near.size} modes over "
                f"{start:.4g}..{end:.4g} s (its frequency and damping change through the "
                "record): the modal residual is unreliable; identify over a shorter record "
                "right after the tip-in")
        k = int(np.argmin(np.abs(found.frequencies_hz - linear[2 * i])))
        out[2 * i] = float(found.frequencies_hz[k]) - linear[2 * i]
        out[2 * i + 1] = float(found.damping_ratios[k]) - linear[2 * i + 1]
    return out


def _model_modes(result: Any, index: list[int], times: np.ndarray) -> np.ndarray:
    """``[f_1, zeta_1, f_2, ...]``: damped frequency and damping ratio of the matched modes."""
    out = []
    for k, time in zip(index, times, strict=True):
        lin = _linearised(result, float(time))
        out += [float(lin.frequencies_hz[k]), float(lin.damping_ratios[k])]
    return np.asarray(out, dtype=float)


def _nan(value: float) -> float:
    return float(value) if math.isfinite(value) else float("nan")
