"""Palliation measures: rank single parameters and pairs that move the use cases the wanted way
(paper §4.3-4.4).

The paper's recipe: "a first parameter is selected [...] which has a high sensitivity for shuffle
and a low sensitivity for cyclic irregularity. Additionally, a second parameter is chosen with low
sensitivity for shuffle and high sensitivity for cyclic irregularity." Its mod1 raises ``c7``
(with ``c8``) and halves ``c2`` (eq. (22)).

Here the recipe is automatic. With ``x_g = ln(p_g,new / p_g)`` the log-change of parameter group
``g`` and ``G[u, g] = sign_u * d ln f_u / d ln p_g`` its gain for use case ``u`` (from ``phi``
and ``kappa``, eq. (19)-(21)), eq. (19) predicts the relative improvement of use case ``u``

.. math::  \\delta_u \\approx \\sum_g G_{ug}\\, x_g .

* A **single** parameter is a *lever* for use case ``u`` when moved in the direction that helps
  ``u``; levers are ranked by their net gain ``sum_u G[u, g] * direction``.
* A **pair** is scored by its balanced gain
  ``t* = max_{|x| = 1} min_u (G x)_u``: the largest improvement that *every* use case gets per
  unit (Euclidean) log-change. ``t* > 0`` means the pair solves the conflict to first order;
  the maximising ``x`` gives the directions and the ratio of the two variations.

Each measure is evaluated at a nominal size (the larger factor equals ``factor``, default 2 as in
mod1) by eq. (19) and by the exact re-solve of the modified chain.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.methodology.chains import GearChains
from drivetrain.methodology.groups import ParameterGroup, Ties, make_groups
from drivetrain.methodology.sensitivities import UseCaseSensitivities, use_case_sensitivities
from drivetrain.results import DatasetResult
from drivetrain.sensitivity.prediction import predict_frequencies
from drivetrain.stored import stored_type
from drivetrain.vehicles import UseCase, Vehicle

__all__ = [
    "Measure",
    "MeasureRanking",
    "balanced_step",
    "gain_matrix",
    "rank_measures",
]


def gain_matrix(sensitivities: UseCaseSensitivities,
                groups: Sequence[ParameterGroup]) -> np.ndarray:
    """``G[u, g]``: gain of use case ``u`` per unit log-increase of group ``g`` (members summed,
    since a common factor changes each member's log by the same amount).

    Parameters
    ----------
    sensitivities
        The use cases' sensitivities.
    groups
        The parameter groups (columns).
    """
    return np.array([[sensitivities.gain(case.name, group.names) for group in groups]
                     for case in sensitivities.use_cases])


def _unit(vector: np.ndarray) -> np.ndarray:
    """``vector / |vector|``, scaled first so that subnormal entries do not lose the norm."""
    scaled = vector / np.max(np.abs(vector))
    return scaled / np.hypot(*scaled)


def balanced_step(gains: np.ndarray) -> tuple[float, np.ndarray]:
    """The unit step ``x`` maximising the smallest improvement ``min_u (G x)_u``.

    Parameters
    ----------
    gains
        ``G``, shape ``(n_use_cases, n)`` with ``n`` = 1 or 2 parameter groups.

    Returns
    -------
    score : float
        ``t* = max_{|x|=1} min_u (G x)_u``; positive if every use case can be improved at once.
    step : numpy.ndarray
        The maximising unit vector ``x`` (log-changes), shape ``(n,)``.

    Notes
    -----
    On the unit circle the minimum of the linear functions ``G_u . x`` is maximal either where
    one of them is maximal (``x = G_u / |G_u|``) or where two are equal (``x`` orthogonal to
    ``G_u - G_v``); the candidates are evaluated exactly. In one dimension ``x = +-1``.
    """
    gains = np.atleast_2d(np.asarray(gains, dtype=float))
    n = gains.shape[1]
    if n == 1:
        candidates = [np.array([1.0]), np.array([-1.0])]
    elif n == 2:
        candidates = []
        for row in gains:
            if np.any(row != 0.0):
                candidates.append(_unit(row))
        for a, b in itertools.combinations(range(gains.shape[0]), 2):
            w = gains[a] - gains[b]
            if np.any(w != 0.0):
                p = _unit(np.array([-w[1], w[0]]))
                candidates += [p, -p]
        if not candidates:
            candidates = [np.array([1.0, 0.0])]
    else:
        raise ValueError(f"balanced_step handles 1 or 2 parameter groups, got {n}")
    values = [float(np.min(gains @ x)) for x in candidates]
    best = int(np.argmax(values))
    return values[best], candidates[best]


@stored_type
@dataclass(frozen=True)
class Measure:
    """A single parameter or a pair, at its nominal size, with the first-order (eq. (19)) and
    the exact frequencies of every use case."""

    groups: tuple[ParameterGroup, ...]
    log_factors: tuple[float, ...]
    """``ln(new / old)`` per group."""
    score: float
    """Balanced first-order gain ``t*`` per unit log-change (pairs), net gain (singles)."""
    original_hz: tuple[float, ...]
    predicted_hz: tuple[float, ...]
    exact_hz: tuple[float, ...]
    signs: tuple[int, ...]
    """Objective signs of the use cases (+1 raise, -1 lower)."""
    stored_as: str = ""
    """Names of stored modifications that vary exactly these groups in these directions."""

    @property
    def label(self) -> str:
        return " & ".join(g.label for g in self.groups)

    @property
    def factors(self) -> tuple[float, ...]:
        return tuple(math.exp(x) for x in self.log_factors)

    @property
    def directions(self) -> tuple[str, ...]:
        return tuple("raise" if x > 0 else "lower" for x in self.log_factors)

    def expression(self, digits: int = 4) -> str:
        """The measure as a modification expression, e.g. ``"c7*=2, c8*=2, c2*=0.53"``."""
        return ", ".join(g.expression(f, digits) for g, f in
                         zip(self.groups, self.factors, strict=True))

    @property
    def predicted_wanted(self) -> tuple[bool, ...]:
        return tuple((p - o) * s > 0 for p, o, s in
                     zip(self.predicted_hz, self.original_hz, self.signs, strict=True))

    @property
    def exact_wanted(self) -> tuple[bool, ...]:
        return tuple((e - o) * s > 0 for e, o, s in
                     zip(self.exact_hz, self.original_hz, self.signs, strict=True))

    @property
    def directions_agree(self) -> bool:
        """Whether eq. (19) and the exact re-solve move every use case the same way."""
        return all(np.sign(p - o) == np.sign(e - o) for p, e, o in
                   zip(self.predicted_hz, self.exact_hz, self.original_hz, strict=True))


class MeasureRanking(DatasetResult):
    """Ranked levers (single parameters) and pairs.

    Attributes
    ----------
    levers
        Use case name -> single-parameter measures helping it, best net gain first.
    pairs
        Pairs with a balanced gain above ``min_score``, best first.
    sensitivities
        The use cases' sensitivity coefficients the ranking was made from.
    groups
        The candidate parameter groups.
    """

    _state_attrs = ("levers", "pairs", "sensitivities", "groups")  # saved as JSON

    def __init__(self, dataset: xr.Dataset, levers: dict[str, list[Measure]],
                 pairs: list[Measure], sensitivities: UseCaseSensitivities,
                 groups: list[ParameterGroup]) -> None:
        super().__init__(dataset)
        self.levers = levers
        self.pairs = pairs
        self.sensitivities = sensitivities
        self.groups = groups

    @property
    def use_case_names(self) -> list[str]:
        return [c.name for c in self.sensitivities.use_cases]

    def find_pair(self, first: str | Iterable[str], second: str | Iterable[str]) -> Measure:
        """The ranked pair of two groups given by label (``"c7+c8"``) or names, either order."""
        want = {_label(first), _label(second)}
        for measure in self.pairs:
            if {g.label for g in measure.groups} == want:
                return measure
        raise KeyError(f"no ranked pair {' & '.join(sorted(want))}")

    def pair_rank(self, first: str | Iterable[str], second: str | Iterable[str]) -> int:
        """1-based rank of a pair (see :meth:`find_pair`)."""
        return self.pairs.index(self.find_pair(first, second)) + 1

    def levers_table(self) -> Any:
        """Levers of every use case as a :class:`pandas.DataFrame`."""
        import pandas as pd

        rows = []
        for case, levers in self.levers.items():
            for rank, m in enumerate(levers, start=1):
                rows.append({"lever_for": case, "rank": rank, **_measure_row(self, m)})
        return pd.DataFrame(rows)

    def pairs_table(self) -> Any:
        """Ranked pairs as a :class:`pandas.DataFrame`."""
        import pandas as pd

        return pd.DataFrame([{"rank": rank, **_measure_row(self, m)}
                             for rank, m in enumerate(self.pairs, start=1)])

    def summary(self) -> list[str]:
        lines = []
        for case, levers in self.levers.items():
            best = ", ".join(f"{m.groups[0].label} {m.directions[0]}" for m in levers[:3])
            lines.append(f"levers for {case}: {best}")
        for rank, m in enumerate(self.pairs[:5], start=1):
            moves = ", ".join(f"{o:.3f}->{e:.3f} Hz" for o, e in
                              zip(m.original_hz, m.exact_hz, strict=True))
            lines.append(f"pair {rank}: {m.expression(3)}  score {m.score:.4f}  exact {moves}"
                         + (f"  (= {m.stored_as})" if m.stored_as else ""))
        return lines

    def to_dict(self, top: int | None = None) -> dict[str, Any]:
        """JSON-ready: the use cases, the best ``top`` (default: all) levers of each and pairs
        (``drivetrain measures --json``)."""
        return {
            "use_cases": [{"name": c.name, "gear": c.gear, "mode": c.mode_number,
                           "objective": c.objective, "frequency_hz": c.frequency_hz}
                          for c in self.sensitivities.use_cases],
            "levers": {case: [self._measure_dict(m) for m in levers[:top]]
                       for case, levers in self.levers.items()},
            "pairs": [self._measure_dict(m) for m in self.pairs[:top]],
        }

    def _measure_dict(self, m: Measure) -> dict[str, Any]:
        names = self.use_case_names
        return {
            "measure": m.label, "expression": m.expression(), "score": m.score,
            "directions": {g.label: d for g, d in zip(m.groups, m.directions, strict=True)},
            "factors": {g.label: f for g, f in zip(m.groups, m.factors, strict=True)},
            "original_hz": dict(zip(names, m.original_hz, strict=True)),
            "first_order_hz": dict(zip(names, m.predicted_hz, strict=True)),
            "exact_hz": dict(zip(names, m.exact_hz, strict=True)),
            "all_wanted_exact": all(m.exact_wanted), "first_order_agrees": m.directions_agree,
            "stored_as": m.stored_as,
        }

    def plot(self, ax: Any = None) -> Any:
        """The conflict map of the candidate groups (see
        :func:`drivetrain.plotting.conflict.conflict_map`)."""
        from drivetrain.plotting.conflict import conflict_map

        return conflict_map(self.sensitivities, self.groups, ax=ax)


def _label(value: str | Iterable[str]) -> str:
    return value if isinstance(value, str) else "+".join(value)


def _measure_row(ranking: MeasureRanking, m: Measure) -> dict[str, Any]:
    row: dict[str, Any] = {
        "measure": m.label,
        "expression": m.expression(),
        "directions": ", ".join(f"{g.label} {d}" for g, d in
                                zip(m.groups, m.directions, strict=True)),
        "score": m.score,
    }
    for i, case in enumerate(ranking.use_case_names):
        row[f"{case} original [Hz]"] = m.original_hz[i]
        row[f"{case} eq.19 [Hz]"] = m.predicted_hz[i]
        row[f"{case} exact [Hz]"] = m.exact_hz[i]
    row["all wanted (exact)"] = all(m.exact_wanted)
    row["eq.19 agrees"] = m.directions_agree
    row["stored as"] = m.stored_as
    return row


def _evaluate_all(sens: UseCaseSensitivities, groups: list[ParameterGroup],
                  candidates: list[tuple[tuple[int, ...], np.ndarray, float]],
                  stored: dict[str, dict[str, float]]) -> list[Measure]:
    """First-order (eq. (19)) and exact frequencies of every use case for every candidate
    ``(group indices, log-factors, score)``; the exact ones solved in one batch per gear."""
    if not candidates:
        return []
    cases = sens.use_cases
    chains = GearChains(sens.vehicle, {c.gear for c in cases})
    x = np.zeros((len(candidates), len(groups)))
    for row, (index, log_factors, _) in enumerate(candidates):
        x[row, list(index)] = log_factors
    exact = np.empty((len(candidates), len(cases)))
    for gear in chains.networks:
        solution = chains.solve(gear, groups, x)
        for u, case in enumerate(cases):
            if case.gear == gear:
                exact[:, u] = solution.frequency[:, case.index]
    out = []
    for row, (index, log_factors, score) in enumerate(candidates):
        chosen = tuple(groups[i] for i in index)
        factors = [math.exp(float(v)) for v in log_factors]
        predicted = []
        for case in cases:
            base = sens.modes[case.gear]
            springs, inertias = base.network.spring_names, base.network.inertia_names
            dc = {n: f - 1.0 for g, f in zip(chosen, factors, strict=True) for n in g.names
                  if n in springs}  # delta c / c of eq. (19)
            dj = {n: f - 1.0 for g, f in zip(chosen, factors, strict=True) for n in g.names
                  if n in inertias}  # delta j / j of eq. (19)
            predicted.append(float(predict_frequencies(base, dc, dj)[case.index]))
        directions = {n: float(np.sign(v)) for g, v in zip(chosen, log_factors, strict=True)
                      for n in g.names}
        matches = [name for name, changes in stored.items()
                   if changes.keys() == directions.keys()
                   and all(np.sign(math.log(changes[n])) == directions[n] for n in changes)]
        out.append(Measure(groups=chosen, log_factors=tuple(float(v) for v in log_factors),
                           score=float(score),
                           original_hz=tuple(c.frequency_hz for c in cases),
                           predicted_hz=tuple(predicted), exact_hz=tuple(exact[row]),
                           signs=tuple(c.sign for c in cases), stored_as=", ".join(matches)))
    return out


def _stored_changes(vehicle: Vehicle, names: Iterable[str]) -> dict[str, dict[str, float]]:
    """Stored modification -> element -> factor (new / old) of the elements it changes."""
    out: dict[str, dict[str, float]] = {}
    for mod in vehicle.modifications:
        modified = vehicle.modify(mod)
        changes: dict[str, float] = {}
        for name in names:
            old, new = vehicle.get(name), modified.get(name)
            old_t = old if isinstance(old, tuple) else (old,)
            new_t = new if isinstance(new, tuple) else (new,)
            if old_t != new_t:
                changes[name] = float(new_t[0] / old_t[0])
        if changes and all(v > 0 for v in changes.values()):
            out[mod] = changes
    return out


def rank_measures(
    vehicle: Vehicle,
    use_cases: Iterable[str | UseCase] | None = None,
    *,
    ties: Ties = "symmetric",
    kinds: Iterable[str] = ("inertia", "stiffness"),
    exclude: Iterable[str] = (),
    factor: float = 2.0,
    min_score: float = 1e-3,
    sensitivities: UseCaseSensitivities | None = None,
) -> MeasureRanking:
    """Rank single parameters (levers) and pairs of parameter groups as palliation measures.

    Parameters
    ----------
    vehicle
        The vehicle; its simplified chain is analysed in each use case's gear.
    use_cases
        Default: the vehicle's use cases (the paper's shuffle and cyclic irregularity).
    ties
        Tied parameters (see :func:`~drivetrain.methodology.groups.make_groups`); by default
        symmetric pairs such as the sideshafts ``c7``/``c8`` vary together.
    kinds
        ``"inertia"`` and/or ``"stiffness"``.
    exclude
        Elements not to vary.
    factor
        Nominal size of a measure: the largest factor (or its inverse) applied, default 2 (as in
        the paper's mod1).
    min_score
        Pairs with a balanced gain ``t*`` at or below this are left out: their first-order
        advantage (``t*`` per unit log-change) is too small to survive the second-order terms
        of any real variation (default 1e-3: doubling gives less than 0.07 %).
    sensitivities
        Precomputed sensitivities of the same vehicle and use cases.

    Returns
    -------
    MeasureRanking

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> ranking = rank_measures(load_vehicle("reference-6cyl"))
    >>> m = ranking.find_pair("c7+c8", "c2")
    >>> dict(zip([g.label for g in m.groups], m.directions))
    {'c2': 'lower', 'c7+c8': 'raise'}
    """
    if not (math.isfinite(factor) and factor > 1.0):
        raise ValueError(f"factor must be above 1, got {factor!r}")
    sens = sensitivities or use_case_sensitivities(vehicle, use_cases)
    gains_all = sens.dataset["gain"].values
    active = [e for j, e in enumerate(sens.elements) if np.any(np.abs(gains_all[:, j]) > 1e-12)]
    groups = make_groups(vehicle, active, ties=ties, kinds=kinds, exclude=exclude)
    gains = gain_matrix(sens, groups)
    size = math.log(factor)
    stored = _stored_changes(vehicle, [n for g in groups for n in g.names])

    lever_candidates: list[tuple[tuple[int, ...], np.ndarray, float]] = []
    lever_case: list[str] = []
    for u, case in enumerate(sens.use_cases):
        for g in range(len(groups)):
            if gains[u, g] == 0.0:
                continue
            direction = 1.0 if gains[u, g] > 0 else -1.0
            net = float(direction * gains[:, g].sum())
            lever_candidates.append(((g,), np.array([direction * size]), net))
            lever_case.append(case.name)
    pair_candidates: list[tuple[tuple[int, ...], np.ndarray, float]] = []
    for a, b in itertools.combinations(range(len(groups)), 2):
        score, step = balanced_step(gains[:, [a, b]])
        if score <= min_score:
            continue
        pair_candidates.append(((a, b), step * (size / float(np.max(np.abs(step)))), score))
    evaluated = _evaluate_all(sens, groups, lever_candidates + pair_candidates, stored)
    levers: dict[str, list[Measure]] = {case.name: [] for case in sens.use_cases}
    for name, measure in zip(lever_case, evaluated[:len(lever_candidates)], strict=True):
        levers[name].append(measure)
    for name in levers:
        levers[name].sort(key=lambda m: (-m.score, m.label))
    pairs = sorted(evaluated[len(lever_candidates):], key=lambda m: (-m.score, m.label))

    dataset = _dataset(sens, groups, gains, pairs, factor)
    return MeasureRanking(dataset, levers, pairs, sens, groups)


def _dataset(sens: UseCaseSensitivities, groups: list[ParameterGroup], gains: np.ndarray,
             pairs: list[Measure], factor: float) -> xr.Dataset:
    n = len(pairs)
    names = [c.name for c in sens.use_cases]
    return xr.Dataset(
        {
            "gain": (("use_case", "group"), gains,
                     {"units": "1", "long_name": "sign(objective) d ln f / d ln p (eq. 19)"}),
            "group_kind": ("group", [g.kind for g in groups]),
            "pair_first": ("pair", [m.groups[0].label for m in pairs]),
            "pair_second": ("pair", [m.groups[1].label for m in pairs]),
            "pair_factor": (("pair", "member"), np.array([m.factors for m in pairs]).reshape(n, 2)),
            "pair_score": ("pair", [m.score for m in pairs],
                           {"long_name": "balanced first-order gain t*"}),
            "pair_original": (("pair", "use_case"),
                              np.array([m.original_hz for m in pairs]).reshape(n, len(names)),
                              {"units": "Hz"}),
            "pair_predicted": (("pair", "use_case"),
                               np.array([m.predicted_hz for m in pairs]).reshape(n, len(names)),
                               {"units": "Hz", "long_name": "first order, eq. (19)"}),
            "pair_exact": (("pair", "use_case"),
                           np.array([m.exact_hz for m in pairs]).reshape(n, len(names)),
                           {"units": "Hz", "long_name": "exact re-solve"}),
        },
        coords={"use_case": names, "group": [g.label for g in groups], "pair": np.arange(1, n + 1),
                "member": [1, 2]},
        attrs={"vehicle": sens.vehicle.name, "nominal_factor": factor},
    )
