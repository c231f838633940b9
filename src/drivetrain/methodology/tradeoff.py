"""How much: the sizes of a measure's variations (beyond the paper, §4.4).

The paper closes §4.4 with the method's weakness: it "helps to identify, which parameters should
be modified in which direction, but not how high the parameter variation should be". Two answers:

* :func:`variation_for_targets` - the exact factors of chosen parameter groups that put the use
  cases on target frequencies (e.g. the paper's mod1 values 2.8 Hz and 15.5 Hz), by the Newton
  solver on the exact eigenproblem of :func:`drivetrain.sensitivity.required_variation`. Where
  the targets lie outside what the bounds allow, the result (:class:`TargetVariation`) says so
  and names the bound that limits it, with the best frequencies reached, instead of offering
  the clipped factors as an answer;
* :func:`best_tradeoff` - without targets, the variation within bounds that maximises the
  smallest relative improvement of all use cases, ``max min_u sign_u ln(f_u / f_u,0)``, on the
  exact eigenproblem (SLSQP with the exact gradient ``phi/2``, ``-kappa/2``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr
from scipy.optimize import minimize

from drivetrain.errors import ParameterError
from drivetrain.methodology.chains import GearChains
from drivetrain.methodology.groups import ParameterGroup, groups_from, scaled_vehicle
from drivetrain.methodology.use_cases import (
    ResolvedUseCase,
    resolve_use_cases,
    select_use_cases,
)
from drivetrain.results import DatasetResult
from drivetrain.sensitivity.fitting import FitResult, FrequencyTarget, required_variation
from drivetrain.vehicles import UseCase, Vehicle

__all__ = ["TargetVariation", "TradeOff", "best_tradeoff", "variation_for_targets"]

Parameters = Iterable[str | Sequence[str] | ParameterGroup]


class TargetVariation(FitResult):
    """The variation for target frequencies (:func:`variation_for_targets`), which says when the
    targets are out of reach.

    A :class:`~drivetrain.sensitivity.fitting.FitResult` (same dataset) with the bounds and the
    parameter groups. When the targets are not reached, the factors are the least-squares
    compromise within the bounds, not an answer: :meth:`answer`, :meth:`summary` and ``repr``
    then say "not reachable within bounds", give the frequencies reached and name the groups
    held at a bound (:attr:`limits`).
    """

    _state_attrs = ("vehicle", "original", "scale", "groups", "max_factor")  # saved as JSON

    def __init__(self, fit: FitResult, groups: list[ParameterGroup], max_factor: float) -> None:
        super().__init__(fit.dataset, fit.vehicle, fit.original, fit.scale)
        self.groups = groups
        self.max_factor = float(max_factor)

    @property
    def group_factors(self) -> dict[str, float]:
        """Group label -> factor."""
        return {g.label: float(self.scale["+".join(g.names)]) for g in self.groups}

    @property
    def limits(self) -> list[tuple[str, str, float]]:
        """Groups held at a bound: ``(label, "upper" | "lower", factor)``."""
        bound = math.log(self.max_factor)
        out = []
        for label, factor in self.group_factors.items():
            x = math.log(factor)
            if abs(abs(x) - bound) <= 1e-4 * bound:  # the solver may stop just inside
                out.append((label, "upper" if x > 0 else "lower", factor))
        return out

    def _reached_text(self) -> str:
        d = self.dataset
        return ", ".join(f"{str(n).replace('_', ' ')} {float(a):.4g} Hz (target {float(t):g})"
                         for n, a, t in zip(d["target_name"].values, d["achieved"].values,
                                            d["target"].values, strict=True))

    def limit_text(self) -> str:
        """What stops the targets: the bounds met, or too few parameter groups; ``""`` when
        the targets are reached."""
        if self.success:
            return ""
        if self.limits:
            return "limited by " + ", ".join(
                f"{label} at its {side} bound x{factor:.4g}"
                for label, side, factor in self.limits)
        n_targets, n_groups = self.dataset.sizes["target_index"], len(self.groups)
        return (f"no factor at a bound: {n_targets} targets conflict for {n_groups} "
                f"parameter group{'s' if n_groups != 1 else ''}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: reached, expression, answer, limiting groups, factors (exact and first
        order), target and achieved frequencies (``how_much`` of ``drivetrain measures --json``)."""
        d = self.dataset
        names, params = d["target_name"].values, d["parameter"].values
        return {
            "reached": self.success, "expression": self.modification(6),
            "answer": self.answer(6), "limited_by": self.limit_text().removeprefix("limited by "),
            "factors": {str(p): float(f) for p, f in zip(params, d["factor"].values,
                                                         strict=True)},
            "first_order_factors": {str(p): float(f) for p, f in
                                    zip(params, d["first_order_factor"].values, strict=True)},
            "targets_hz": {str(n): float(t) for n, t in zip(names, d["target"].values,
                                                            strict=True)},
            "achieved_hz": {str(n): float(a) for n, a in zip(names, d["achieved"].values,
                                                             strict=True)},
        }

    def answer(self, digits: int = 4) -> str:
        """The modification that reaches the targets, or why there is none.

        Reached: ``"c7*=1.946, c8*=1.946, c2*=0.51"``. Not reached: ``"not reachable within
        bounds x/10: closest shuffle 2.728 Hz (target 2.8), ... at c4*=10, ...; limited by c4
        at its upper bound x10"`` (or ``"not reachable with c2: ..."`` when no factor is at a
        bound: more targets than the groups can meet) - the clipped factors are the closest
        compromise (least squares in ln f), never the answer.
        """
        if self.success:
            return self.modification(digits)
        where = (f"within bounds x/{self.max_factor:g}" if self.limits else
                 f"with {' & '.join(g.label for g in self.groups)}")
        return (f"not reachable {where}: closest {self._reached_text()} at "
                f"{self.modification(digits)}; {self.limit_text()}")

    def summary(self) -> list[str]:
        d = self.dataset
        if self.success:
            head = (f"targets reached: {self.modification()} (max error "
                    f"{self.max_error_hz:.2e} Hz)")
        else:
            head = self.answer(4)
        lines = [head]
        for i, title in enumerate(d["target_name"].values):
            lines.append(f"{title}: target {float(d['target'][i]):.3f} Hz, achieved "
                         f"{float(d['achieved'][i]):.4f} Hz (start {float(d['start'][i]):.3f}, "
                         f"first order {float(d['first_order'][i]):.3f})")
        at_bound = {label for label, _, _ in self.limits}
        for group in self.groups:
            factor = self.group_factors[group.label]
            k = list(d["parameter"].values).index(group.names[0])
            lines.append(f"{group.label}: x{factor:.4f} (first order "
                         f"x{float(d['first_order_factor'][k]):.4f})"
                         + (" at the bound" if group.label in at_bound else ""))
        return lines


def variation_for_targets(
    vehicle: Vehicle,
    targets: Mapping[str, float],
    parameters: Parameters,
    *,
    use_cases: Iterable[str | UseCase] | None = None,
    max_factor: float = 10.0,
) -> TargetVariation:
    """The exact factors of ``parameters`` that move use cases to target frequencies.

    Parameters
    ----------
    vehicle
        The starting vehicle.
    targets
        Use case name -> target frequency [Hz], e.g. ``{"shuffle": 2.8,
        "cyclic_irregularity": 15.5}``.
    parameters
        Groups to vary: ``"c2"``, ``"c7+c8"``, ``("c7", "c8")``.
    use_cases
        Where the use case names are defined (default: the vehicle's).
    max_factor
        Every factor stays within ``[1/max_factor, max_factor]``; if the targets cannot be
        reached there the result is the least-squares compromise and ``success`` is False.

    Returns
    -------
    TargetVariation
        ``factor`` per parameter, ``achieved`` per target, and ``first_order_factor`` (what
        one linear step of eq. (19) would suggest) for comparison; when the targets are out of
        reach it says so (:meth:`TargetVariation.answer`) and names the limiting bounds.
    """
    cases = {c.name: c for c in resolve_use_cases(vehicle, select_use_cases(vehicle, use_cases))}
    frequency_targets = []
    for name, frequency in targets.items():
        if name not in cases:
            raise ParameterError(f"no such use case; use cases: {', '.join(cases)}",
                                 key="target", value=name)
        case = cases[name]
        frequency_targets.append(FrequencyTarget(gear=case.gear, mode=case.mode_number,
                                                 frequency_hz=float(frequency), name=name))
    if not frequency_targets:
        raise ParameterError("no target frequencies", key="targets")
    groups = groups_from(vehicle, parameters)
    fit = required_variation(vehicle, frequency_targets, [g.names for g in groups],
                             max_factor=max_factor)
    return TargetVariation(fit, groups, max_factor)


class TradeOff(DatasetResult):
    """The best balanced trade-off of a variation within bounds (:func:`best_tradeoff`).

    Dataset: ``factor`` and ``log_factor`` (group); ``original``, ``achieved`` [Hz] and
    ``improvement`` (``sign ln(f / f0)``) per use case; attributes ``max_factor``,
    ``balanced_improvement`` (the smallest improvement), ``improvement_accuracy`` (how far the
    smallest improvement can be off through the solvers, see :func:`improvement_accuracy`),
    ``at_bound``.
    """

    _state_attrs = ("vehicle", "groups")  # saved with the dataset, as JSON

    def __init__(self, dataset: xr.Dataset, vehicle: Vehicle,
                 groups: list[ParameterGroup]) -> None:
        super().__init__(dataset)
        self.vehicle = vehicle
        self.groups = groups

    @property
    def factors(self) -> dict[str, float]:
        return {g.label: float(f) for g, f in zip(self.groups, self.dataset["factor"].values,
                                                    strict=True)}

    def expression(self, digits: int = 4) -> str:
        return ", ".join(g.expression(f, digits) for g, f in
                         zip(self.groups, self.dataset["factor"].values, strict=True))

    @property
    def limits(self) -> list[tuple[str, str, float]]:
        """Groups held at a bound: ``(label, "upper" | "lower", factor)``."""
        bound = math.log(self.dataset.attrs["max_factor"])
        return [(g.label, "upper" if x > 0 else "lower", float(f)) for g, x, f in
                zip(self.groups, self.dataset["log_factor"].values,
                    self.dataset["factor"].values, strict=True)
                if abs(abs(float(x)) - bound) <= 1e-4 * bound]

    def summary(self) -> list[str]:
        d = self.dataset
        t, bound = d.attrs["balanced_improvement"], d.attrs["max_factor"]
        labels = " & ".join(g.label for g in self.groups)
        # a smallest improvement within the solvers' accuracy is no improvement (nor a loss):
        # an optimum at x = 1 comes back as +-1e-11 of eigenvalue round-off
        accuracy = float(d.attrs.get("improvement_accuracy", SLSQP_FTOL))
        t = t if abs(t) > accuracy else 0.0
        if t > 0.0:
            head = (f"{self.expression()}: every use case moves the wanted way by at least a "
                    f"factor {math.exp(t):.4f} in frequency (smallest sign ln(f/f0) "
                    f"{t:+.4f}) within x/{bound:g}")
        else:
            head = (f"no variation of {labels} within x/{bound:g} improves every use case "
                    f"(best: {self.expression()}, smallest sign ln(f/f0) {t:+.4f})")
        if self.limits:
            head += "; held at " + ", ".join(f"the {side} bound by {label}"
                                             for label, side, _ in self.limits)
        lines = [head]
        for i, name in enumerate(d["use_case"].values):
            lines.append(f"{name}: {float(d['original'][i]):.3f} -> "
                         f"{float(d['achieved'][i]):.3f} Hz")
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: expression, factors, achieved frequencies, the smallest improvement and
        the bound (``best_tradeoff`` of ``drivetrain measures --json``)."""
        td = self.dataset
        return {
            "expression": self.expression(6), "factors": self.factors,
            "achieved_hz": {str(n): float(a) for n, a in zip(td["use_case"].values,
                                                             td["achieved"].values, strict=True)},
            "smallest_improvement": float(td.attrs["balanced_improvement"]),
            "max_factor": float(td.attrs["max_factor"])}

    def plot(self, ax: Any = None) -> Any:
        """Original and achieved frequency of every use case (legend under the figure)."""
        from drivetrain.plotting.style import figure_axes, legend_outside, style

        with style():
            fig, ax = figure_axes(ax, 6.0, 3.5)
            names = [str(n) for n in self.dataset["use_case"].values]
            x = np.arange(len(names))
            ax.bar(x - 0.2, self.dataset["original"].values, 0.4, label="original")
            ax.bar(x + 0.2, self.dataset["achieved"].values, 0.4, label=self.expression(3))
            ax.set_xticks(x, [n.replace("_", " ") for n in names])
            ax.set_ylabel("frequency [Hz]")
            legend_outside(ax, "below", ncol=2)
        return fig


SLSQP_FTOL = 1e-12
"""SLSQP's ``ftol`` in :func:`best_tradeoff`: the precision goal on the smallest improvement ``t``
(the objective) at which the optimiser stops."""


def improvement_accuracy(omega2_max: np.ndarray, omega2: np.ndarray, dofs: int) -> float:
    """How far a computed smallest improvement ``min_u sign_u ln(f_u / f_u,0)`` can be off.

    LAPACK's bound for the symmetric eigenproblem (LAPACK Users' Guide, 3rd ed., §4.7.1):
    every computed eigenvalue is within ``p(n) eps ||A||_2`` of the exact one, with ``p(n)`` a
    modestly growing function of the size, taken here as ``n`` (``dofs``); ``||A||_2`` of the
    mass-normalised stiffness is the largest ``w^2`` of the chain. The relative error of
    ``w_u^2`` is then ``n eps w^2_max / w_u^2``, that of ``ln f_u`` half of it, and the
    improvement is the difference of two such logarithms (the variant and the original):
    ``n eps w^2_max / w_u^2``. To it comes the optimiser's stopping tolerance on ``t``
    (:data:`SLSQP_FTOL`). For the reference vehicle in 1st gear (``w^2_max / w^2_1`` about
    ``1.1e5``, 8 elastic modes) this is about ``2e-10``.

    Parameters
    ----------
    omega2_max
        Largest ``w^2`` of the chain of each use case [rad^2/s^2, or any unit common to both].
    omega2
        ``w_u^2`` of each use case [same unit].
    dofs
        Largest number of degrees of freedom of the chains.

    Returns
    -------
    float
        The accuracy of the smallest improvement (dimensionless, as ``ln(f/f0)``).
    """
    eps = float(np.finfo(float).eps)
    ratio = np.asarray(omega2_max, dtype=float) / np.asarray(omega2, dtype=float)
    return float(dofs * eps * np.max(ratio)) + SLSQP_FTOL


class _Objective:
    """``sign_u ln(f_u(x) / f_u,0)`` and its exact gradient for log-factors ``x``.

    The gradient is exact: ``d ln f / d ln p`` is ``phi/2`` for a stiffness and ``-kappa/2`` for
    an inertia (eq. (19)-(21)), evaluated at the variant.
    """

    def __init__(self, vehicle: Vehicle, cases: list[ResolvedUseCase],
                 groups: list[ParameterGroup]) -> None:
        self.cases, self.groups = cases, groups
        self.chains = GearChains(vehicle, {c.gear for c in cases})
        self.maps = {gear: self.chains.membership(gear, groups) for gear in self.chains.networks}
        self.signs = np.array([c.sign for c in cases], dtype=float)
        self.f0 = np.array([c.frequency_hz for c in cases])
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def accuracy(self, x: np.ndarray) -> float:
        """:func:`improvement_accuracy` of the use cases at log-factors ``x``."""
        top, own = np.empty(len(self.cases)), np.empty(len(self.cases))
        for gear in self.chains.networks:
            frequency = self.chains.solve(gear, self.groups, x[None, :]).frequency[0]
            for u, case in enumerate(self.cases):
                if case.gear == gear:
                    top[u], own[u] = frequency[-1] ** 2, frequency[case.index] ** 2
        dofs = max(len(network.inertia_names) for network in self.chains.networks.values())
        return improvement_accuracy(top, own, dofs)

    def __call__(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = np.asarray(x, dtype=float).tobytes()
        if key in self._cache:
            return self._cache[key]
        f = np.empty(len(self.cases))
        jac = np.zeros((len(self.cases), len(self.groups)))
        for gear in self.chains.networks:
            solution = self.chains.solve(gear, self.groups, x[None, :], sensitivities=True)
            # GearChains.solve fills phi and kappa when sensitivities=True
            assert solution.phi is not None and solution.kappa is not None
            s_map, j_map = self.maps[gear]
            for u, case in enumerate(self.cases):
                if case.gear != gear:
                    continue
                f[u] = solution.frequency[0, case.index]
                phi = solution.phi[0, :, case.index]
                kappa = solution.kappa[0, :, case.index]
                jac[u] = (s_map @ phi - j_map @ kappa) / 2.0  # eq. (19)-(21)
        value = self.signs * np.log(f / self.f0)
        self._cache[key] = (value, self.signs[:, None] * jac)
        return self._cache[key]


def best_tradeoff(
    vehicle: Vehicle,
    parameters: Parameters,
    *,
    use_cases: Iterable[str | UseCase] | None = None,
    max_factor: float = 4.0,
    starts: Sequence[Sequence[float]] | None = None,
) -> TradeOff:
    """The variation of ``parameters`` within ``[1/max_factor, max_factor]`` that maximises the
    smallest relative improvement of all use cases, on the exact eigenproblem.

    Solved as ``max t`` subject to ``sign_u ln(f_u(x)/f_u,0) >= t`` and the bounds (SLSQP, exact
    gradients from ``phi`` and ``kappa``), from several starting points: the origin, every corner
    of the box and ``starts`` (log-factors, e.g. the best point of a Pareto grid).
    """
    if not (math.isfinite(max_factor) and max_factor > 1.0):
        raise ParameterError("max_factor must be above 1", key="max_factor", value=max_factor)
    cases = resolve_use_cases(vehicle, select_use_cases(vehicle, use_cases))
    groups = groups_from(vehicle, parameters)
    objective = _Objective(vehicle, cases, groups)
    n = len(groups)
    bound = math.log(max_factor)
    corners = np.array(np.meshgrid(*[[-bound, bound]] * n)).reshape(n, -1).T
    candidates = [np.zeros(n), *(0.5 * c for c in corners), *(np.asarray(s, float)
                                                            for s in (starts or []))]

    def fun(z: np.ndarray) -> float:
        return -float(z[-1])

    def fun_grad(z: np.ndarray) -> np.ndarray:
        g = np.zeros_like(z)
        g[-1] = -1.0
        return g

    def cons(z: np.ndarray) -> np.ndarray:
        return objective(z[:-1])[0] - z[-1]

    def cons_jac(z: np.ndarray) -> np.ndarray:
        return np.hstack([objective(z[:-1])[1], -np.ones((len(cases), 1))])

    best_x, best_t = np.zeros(n), float(np.min(objective(np.zeros(n))[0]))
    for start in candidates:
        x0 = np.clip(start, -bound, bound)
        z0 = np.append(x0, float(np.min(objective(x0)[0])))
        solution = minimize(fun, z0, jac=fun_grad, method="SLSQP",
                            bounds=[(-bound, bound)] * n + [(None, None)],
                            constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                            options={"ftol": SLSQP_FTOL, "maxiter": 200})
        x = np.clip(solution.x[:-1], -bound, bound)
        t = float(np.min(objective(x)[0]))
        if t > best_t + 1e-12:
            best_x, best_t = x, t
    value, _ = objective(best_x)
    factors = np.exp(best_x)
    variant = scaled_vehicle(vehicle, dict(zip(groups, factors, strict=True)))
    achieved = objective.f0 * np.exp(value * objective.signs)
    dataset = xr.Dataset(
        {
            "factor": ("group", factors),
            "log_factor": ("group", best_x),
            "original": ("use_case", objective.f0, {"units": "Hz"}),
            "achieved": ("use_case", achieved, {"units": "Hz"}),
            "improvement": ("use_case", value, {"units": "1", "long_name": "sign ln(f/f0)"}),
        },
        coords={"group": [g.label for g in groups], "use_case": [c.name for c in cases]},
        attrs={"vehicle": vehicle.name, "max_factor": float(max_factor),
               "balanced_improvement": best_t,
               "improvement_accuracy": objective.accuracy(best_x),
               "at_bound": int(np.any(np.isclose(np.abs(best_x), bound, rtol=0, atol=1e-9)))},
    )
    return TradeOff(dataset, variant, groups)
