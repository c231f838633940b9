"""How much to change: exact parameter variations that reach target eigenfrequencies.

The paper's stated weakness (§4.4): the sensitivities say *which* parameter to change in which
direction, "but not how high the parameter variation should be". The sensitivity coefficients are
the exact logarithmic derivatives of the eigenvalues,

.. math::  \\frac{\\partial \\ln \\omega_i}{\\partial \\ln c_k} = \\frac{\\varphi_{ki}}{2}, \\qquad
           \\frac{\\partial \\ln \\omega_i}{\\partial \\ln j_l} = -\\frac{\\kappa_{li}}{2},

so they are the Jacobian of a Newton (Gauss-Newton) iteration that re-solves the exact eigenproblem
at every step until the targets are met. One solver serves two uses:

* :func:`required_variation` - the variation of chosen parameters that moves one or several
  eigenfrequencies (possibly in different gears, of modified variants) to target values;
* :func:`calibrate` - model updating: fit chosen parameters, within bounds, to measured
  eigenfrequencies.

The unknowns are the logarithms of scale factors, one per parameter *group* (a group of tied
parameters, e.g. ``("c7", "c8")`` for symmetric sideshafts, shares one factor). With more unknowns
than targets the problem is completed by a small penalty on the logarithmic change (the smallest
relative change wins); with fewer it is solved in the least-squares sense.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import xarray as xr
from scipy.optimize import least_squares

from drivetrain.errors import ParameterError
from drivetrain.modal.analysis import ModalResult, modal_analysis
from drivetrain.results import DatasetResult

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["FitResult", "FrequencyTarget", "calibrate", "required_variation"]


@dataclass(frozen=True)
class FrequencyTarget:
    """A wanted eigenfrequency of the simplified chain.

    Parameters
    ----------
    gear
        Gear of the simplified chain (1-based).
    mode
        Elastic mode, 1-based number or a label (``"shuffle"``).
    frequency_hz
        Wanted eigenfrequency [Hz].
    modification
        Modification applied to the vehicle first (``"mod1"``, ``"c2*=0.5"``); ``None``: the
        vehicle itself.
    weight
        Weight of this target's residual in the least-squares fit [1].
    name
        Title in tables (default ``"gear G mode M[, modification]"``).
    """

    gear: int
    mode: int | str
    frequency_hz: float
    modification: str | None = None
    weight: float = 1.0
    name: str = ""

    @property
    def title(self) -> str:
        mod = f", {self.modification}" if self.modification else ""
        return self.name or f"gear {self.gear} mode {self.mode}{mod}"


class FitResult(DatasetResult):
    """Result of :func:`required_variation` or :func:`calibrate`.

    Parameters
    ----------
    dataset
        The variables below and the attributes ``kind``, ``success``, ``message``,
        ``at_bound``, ``evaluations``, ``vehicle``.
    vehicle, original, scale
        As the attributes.

    Attributes
    ----------
    vehicle
        The vehicle with the fitted values.
    original
        The starting vehicle.
    scale
        Parameter group -> factor applied to it (new / old).

    Dataset variables: per target ``target``, ``start``, ``achieved``, ``first_order`` (the exact
    frequencies after one linear step from the start, i.e. where the variation the sensitivities
    alone suggest really lands) [Hz]; per parameter ``old``, ``new``, ``factor`` and
    ``first_order_factor``.
    """

    _state_attrs: ClassVar[tuple[str, ...]] = ("vehicle", "original", "scale")  # saved, as JSON

    def __init__(self, dataset: xr.Dataset, vehicle: Vehicle, original: Vehicle,
                 scale: dict[str, float]) -> None:
        super().__init__(dataset)
        self.vehicle = vehicle
        self.original = original
        self.scale = scale

    @property
    def success(self) -> bool:
        return bool(self.dataset.attrs["success"])

    @property
    def max_error_hz(self) -> float:
        d = self.dataset
        return float(np.max(np.abs(d["achieved"].values - d["target"].values)))

    def modification(self, digits: int = 6) -> str:
        """The variation as a modification expression, e.g. ``"c2*=0.62, c7*=1.8, c8*=1.8"``."""
        parts = []
        for name, old, new in zip(self.dataset["parameter"].values, self.dataset["old"].values,
                                  self.dataset["new"].values, strict=True):
            parts.append(f"{name}*={new / old:.{digits}g}")
        return ", ".join(parts)

    def summary(self) -> list[str]:
        d = self.dataset
        at_bound = str(d.attrs.get("at_bound", ""))
        if self.success:
            status = "targets reached"
        elif at_bound:
            status = f"targets not reachable within the bounds: limited by {at_bound}"
        else:
            status = "targets not reached"
        lines = [f"{d.attrs['kind']}: {status} (optimiser: {d.attrs['message']}), max error "
                 f"{self.max_error_hz:.2e} Hz"]
        for i, title in enumerate(d["target_name"].values):
            lines.append(f"{title}: target {float(d['target'][i]):.3f} Hz, achieved "
                         f"{float(d['achieved'][i]):.4f} Hz (start {float(d['start'][i]):.3f}, "
                         f"first order {float(d['first_order'][i]):.3f})")
        for i, name in enumerate(d["parameter"].values):
            lines.append(f"{name}: x{float(d['factor'][i]):.4f} (first order "
                         f"x{float(d['first_order_factor'][i]):.4f})")
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: success, largest error, message, targets and parameters
        (``drivetrain calibrate --json``)."""
        d = self.dataset
        return {
            "success": self.success, "max_error_hz": self.max_error_hz,
            "message": d.attrs["message"], "at_bound": str(d.attrs.get("at_bound", "")),
            "targets": [{"name": str(n), "target_hz": float(t), "achieved_hz": float(a),
                         "start_hz": float(s)} for n, t, a, s in
                        zip(d["target_name"].values, d["target"].values, d["achieved"].values,
                            d["start"].values, strict=True)],
            "parameters": {str(p): {"old": float(o), "new": float(n), "factor": float(f)}
                           for p, o, n, f in zip(d["parameter"].values, d["old"].values,
                                                 d["new"].values, d["factor"].values, strict=True)},
        }

    def plot(self, ax: Any = None) -> Any:
        """Targets against the start, first-order and exact frequencies."""
        from drivetrain.plotting.style import figure_axes

        fig, ax = figure_axes(ax)
        names = [str(n) for n in self.dataset["target_name"].values]
        x = np.arange(len(names))
        for offset, key in ((-0.3, "start"), (-0.1, "first_order"), (0.1, "achieved"),
                            (0.3, "target")):
            ax.bar(x + offset, self.dataset[key].values, width=0.2, label=key.replace("_", " "))
        ax.set_xticks(x, names, rotation=20, ha="right")
        ax.set_ylabel("frequency [Hz]")
        ax.legend()
        return fig


Groups = Sequence[str | Sequence[str]]


def _normalise_groups(vehicle: Vehicle, parameters: Groups) -> list[tuple[str, ...]]:
    groups: list[tuple[str, ...]] = []
    seen: set[str] = set()
    for entry in parameters:
        group = (entry,) if isinstance(entry, str) else tuple(entry)
        if not group:
            raise ParameterError("an empty parameter group", key="parameters")
        for name in group:
            vehicle.get(name)  # raises a ParameterError naming the unknown parameter
            kind = vehicle.info[name.split("[")[0]].kind
            if kind not in ("inertia", "stiffness"):
                raise ParameterError(
                    "only inertias and stiffnesses can be fitted to eigenfrequencies",
                    key=name, expected="an inertia (j...) or a stiffness (c...)")
            if name in seen:
                raise ParameterError("named twice", key=name)
            seen.add(name)
        groups.append(group)
    if not groups:
        raise ParameterError("no parameters to vary", key="parameters")
    return groups


def scale_groups(vehicle: Vehicle, groups: Sequence[tuple[str, ...]], x: np.ndarray) -> Vehicle:
    """``vehicle`` with every parameter of group ``g`` multiplied by ``exp(x[g])`` (a per-gear
    tuple entry by entry): the parametrisation of the calibrations, in log factors."""
    values: dict[str, Any] = {}
    for group, log_factor in zip(groups, x, strict=True):
        factor = math.exp(float(log_factor))
        for name in group:
            value = vehicle.get(name)
            values[name] = (tuple(v * factor for v in value) if isinstance(value, tuple)
                            else value * factor)
    return vehicle.with_values(values)


def _element_values(vehicle: Vehicle, gear: int, names: Sequence[str]) -> np.ndarray:
    return np.array([vehicle.value_in_gear(n, gear) for n in names])


class _Problem:
    """Residuals ``ln f(x) - ln f_target`` and their exact Jacobian from the energy fractions."""

    def __init__(self, vehicle: Vehicle, targets: Sequence[FrequencyTarget],
                 groups: list[tuple[str, ...]]) -> None:
        self.vehicle = vehicle
        self.targets = list(targets)
        self.groups = groups
        for target in self.targets:
            vehicle.check_gear(target.gear)
            if not (math.isfinite(target.frequency_hz) and target.frequency_hz > 0):
                raise ParameterError("a target frequency must be positive", key=target.title,
                                     value=target.frequency_hz, expected="Hz > 0")
        self.weights = np.sqrt(np.array([t.weight for t in self.targets]))
        self._cache: tuple[bytes, np.ndarray, np.ndarray] | None = None

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = np.asarray(x, dtype=float).tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1], self._cache[2]
        base = scale_groups(self.vehicle, self.groups, x)
        freqs = np.empty(len(self.targets))
        jac = np.zeros((len(self.targets), len(self.groups)))
        for t, target in enumerate(self.targets):
            variant = base.modify(target.modification) if target.modification else base
            modes = modal_analysis(variant, target.gear)
            i = modes.mode_index(target.mode)
            freqs[t] = modes.frequencies_hz[i]
            jac[t] = self._jacobian_row(base, variant, target, modes, i, x)
        self._cache = (key, freqs, jac)
        return freqs, jac

    def _jacobian_row(self, base: Vehicle, variant: Vehicle, target: FrequencyTarget,
                      modes: ModalResult, i: int, x: np.ndarray) -> np.ndarray:
        network = modes.network
        # d ln f / d ln (element value of the variant): phi/2 for springs, -kappa/2 for inertias
        names = [*network.spring_names, *network.inertia_names]
        dlnf = np.concatenate([modes.phi[:, i], -modes.kappa[:, i]]) / 2.0
        element = np.log(_element_values(variant, target.gear, names))
        row = np.zeros(len(self.groups))
        step = 1e-6
        for g in range(len(self.groups)):
            # d ln(element of the variant) / d x_g through the modification; exact for the
            # multiplicative and copying assignments of modification expressions
            shifted = x.copy()
            shifted[g] += step
            other = scale_groups(self.vehicle, self.groups, shifted)
            if target.modification:
                other = other.modify(target.modification)
            chain = (np.log(_element_values(other, target.gear, names)) - element) / step
            row[g] = dlnf @ chain
        return row

    def residuals(self, x: np.ndarray) -> np.ndarray:
        freqs, _ = self.evaluate(x)
        target = np.array([t.frequency_hz for t in self.targets])
        return self.weights * np.log(freqs / target)

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        _, jac = self.evaluate(x)
        return self.weights[:, None] * jac


def _solve(vehicle: Vehicle, targets: Sequence[FrequencyTarget], groups: list[tuple[str, ...]],
           lower: np.ndarray, upper: np.ndarray, x0: np.ndarray, prior_weight: float,
           kind: str, tolerance: float) -> FitResult:
    problem = _Problem(vehicle, targets, groups)
    reg = math.sqrt(prior_weight)

    def fun(x: np.ndarray) -> np.ndarray:
        return np.concatenate([problem.residuals(x), reg * x])

    def jac(x: np.ndarray) -> np.ndarray:
        return np.vstack([problem.jacobian(x), reg * np.eye(len(x))])

    start_freqs, start_jac = problem.evaluate(np.zeros(len(groups)))
    # what the sensitivities alone say: one linear (minimum-norm) step from the start
    target_hz = np.array([t.frequency_hz for t in targets])
    first_x = np.linalg.lstsq(start_jac, np.log(target_hz / start_freqs), rcond=None)[0]
    first_x = np.clip(first_x, lower, upper)
    first_freqs, _ = problem.evaluate(first_x)  # exact re-solve after that step
    solution = least_squares(fun, np.clip(x0, lower, upper), jac=jac, bounds=(lower, upper),
                             method="trf", x_scale=1.0, ftol=1e-14, xtol=1e-14, gtol=1e-14,
                             max_nfev=200)
    x = solution.x
    achieved, _ = problem.evaluate(x)
    fitted = scale_groups(vehicle, groups, x)
    errors = np.abs(achieved - target_hz)
    success = bool(np.all(errors <= tolerance * target_hz))
    # a group whose factor sits on a bound is what stops a fit short of its targets
    span = upper - lower
    at_bound = ", ".join(
        f"{'+'.join(group)} at its {'lower' if x[g] <= lower[g] + 1e-9 * span[g] else 'upper'} "
        f"bound x{math.exp(x[g]):.4g}"
        for g, group in enumerate(groups)
        if x[g] <= lower[g] + 1e-9 * span[g] or x[g] >= upper[g] - 1e-9 * span[g])
    names = [name for group in groups for name in group]
    factors = {name: math.exp(x[g]) for g, group in enumerate(groups) for name in group}
    first_factors = {name: math.exp(first_x[g]) for g, group in enumerate(groups)
                     for name in group}
    old = [_as_float(vehicle.get(n)) for n in names]
    new = [_as_float(fitted.get(n)) for n in names]
    dataset = xr.Dataset(
        {
            "target": ("target_index", target_hz, {"units": "Hz"}),
            "start": ("target_index", start_freqs, {"units": "Hz"}),
            "achieved": ("target_index", achieved, {"units": "Hz"}),
            "first_order": ("target_index", first_freqs,
                            {"units": "Hz",
                             "long_name": "exact frequency after one linear (eq. (19)) step"}),
            "target_name": ("target_index", np.array([t.title for t in targets], dtype=object)),
            "old": ("parameter", old),
            "new": ("parameter", new),
            "factor": ("parameter", [factors[n] for n in names]),
            "first_order_factor": ("parameter", [first_factors[n] for n in names]),
        },
        coords={"target_index": np.arange(len(targets)), "parameter": names},
        attrs={"kind": kind, "success": int(success), "message": solution.message,
               "at_bound": at_bound,
               "evaluations": int(solution.nfev), "vehicle": vehicle.name},
    )
    scale = {"+".join(group): math.exp(x[g]) for g, group in enumerate(groups)}
    return FitResult(dataset, fitted, vehicle, scale)


def _as_float(value: float | tuple[float, ...]) -> float:
    return float(value[0]) if isinstance(value, tuple) else float(value)


def required_variation(
    vehicle: Vehicle,
    targets: FrequencyTarget | Sequence[FrequencyTarget],
    parameters: Groups,
    *,
    max_factor: float = 10.0,
    tolerance: float = 1e-9,
) -> FitResult:
    """The exact variation of ``parameters`` that moves eigenfrequencies to ``targets``.

    Parameters
    ----------
    vehicle
        The starting vehicle.
    targets
        One or several :class:`FrequencyTarget`.
    parameters
        Names (``"c7"``, ``"j3"``, ``"c3[5]"``) or tied groups (``("c7", "c8")``) whose scale
        factors are the unknowns.
    max_factor
        Each factor stays within ``[1/max_factor, max_factor]``.
    tolerance
        Relative frequency error below which a target counts as reached.

    Examples
    --------
    Raise the shuffle frequency in first gear to 2.8 Hz with stiffer sideshafts:

    >>> from drivetrain.vehicles import load_vehicle
    >>> car = load_vehicle("reference-6cyl")
    >>> fit = required_variation(car, FrequencyTarget(gear=1, mode=1, frequency_hz=2.8),
    ...                          [("c7", "c8")])
    >>> fit.success, round(fit.max_error_hz, 9)
    (True, 0.0)
    """
    targets = [targets] if isinstance(targets, FrequencyTarget) else list(targets)
    groups = _normalise_groups(vehicle, parameters)
    bound = math.log(max_factor)
    n = len(groups)
    prior_weight = 1e-10 if n > len(targets) else 0.0
    return _solve(vehicle, targets, groups, np.full(n, -bound), np.full(n, bound), np.zeros(n),
                  prior_weight, "required variation", tolerance)


def calibrate(
    vehicle: Vehicle,
    targets: Sequence[FrequencyTarget],
    parameters: Groups,
    *,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    prior_weight: float | None = None,
    tolerance: float = 0.01,
) -> FitResult:
    """Model updating: fit ``parameters`` within ``bounds`` to target (measured) eigenfrequencies.

    Minimises ``sum_t w_t ln(f_t / f_t,target)^2 + prior_weight * sum_g ln(factor_g)^2``: the
    frequencies in the log (relative) sense, with a small pull towards the starting values
    (the prior) that makes the fit unique when there are more parameters than targets.

    Parameters
    ----------
    vehicle
        The prior: the starting values.
    targets
        Target eigenfrequencies (:class:`FrequencyTarget`), e.g. measured ones.
    parameters
        Names or tied groups, as in :func:`required_variation`.
    bounds
        Parameter (or first name of a group) -> ``(lower, upper)`` in SI units; default: a factor
        of 10 either way.
    prior_weight
        Weight of the pull towards the prior; default ``1e-6`` when there are more parameter
        groups than targets (to make the fit unique), else 0.
    tolerance
        Relative frequency error below which the fit counts as successful (default 1 %: an
        over-determined fit to measured values is not expected to be exact).
    """
    groups = _normalise_groups(vehicle, parameters)
    if prior_weight is None:
        prior_weight = 1e-6 if len(groups) > len(targets) else 0.0
    lower = np.full(len(groups), -math.log(10.0))
    upper = -lower.copy()
    for name, (lo, hi) in (bounds or {}).items():
        g = next((k for k, group in enumerate(groups) if name in group), None)
        if g is None:
            raise ParameterError("has bounds but is not a fitted parameter", key=name)
        start = _as_float(vehicle.get(name))
        if not (0 < lo <= start <= hi):
            raise ParameterError(f"bounds ({lo:g}, {hi:g}) must be positive and contain the "
                                 f"starting value {start:g}", key=name, value=(lo, hi))
        lower[g], upper[g] = math.log(lo / start), math.log(hi / start)
    return _solve(vehicle, targets, groups, lower, upper, np.zeros(len(groups)), prior_weight,
                  "calibration", tolerance)
