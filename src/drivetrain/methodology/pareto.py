"""Pareto front of the use-case frequencies over admissible variations (beyond the paper).

For chosen parameter groups (e.g. the mod1 pair ``c7+c8`` and ``c2``) every combination of
factors within ``[1/max_factor, max_factor]`` is solved exactly on a grid of log-factors, in one
batch (:class:`~drivetrain.methodology.chains.GearChains`; the compiled kernel of
:func:`drivetrain.modal.modal_sweep` for large grids). Each variant scores
``sign_u ln(f_u / f_u,0)`` per use case (larger is better); the Pareto front is the set of
variants that no other variant beats in every use case at once. It shows what the pair can do at
best: how much shuffle frequency must be paid for each hertz of cyclic irregularity.

The use case's mode is taken by its number (the n-th lowest frequency, as in the paper); ``mac``
holds the shape similarity of that mode with the original one, so a change of mode order across
the grid is visible.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.methodology.chains import GearChains
from drivetrain.methodology.groups import ParameterGroup, groups_from
from drivetrain.methodology.use_cases import resolve_use_cases, select_use_cases
from drivetrain.modal import ModalResult
from drivetrain.results import DatasetResult
from drivetrain.vehicles import UseCase, Vehicle

__all__ = ["ParetoFront", "non_dominated", "pareto_front"]

MAX_VARIANTS = 1_000_000


def non_dominated(objectives: np.ndarray) -> np.ndarray:
    """Mask of the points no other point dominates (all objectives maximised).

    ``q`` dominates ``p`` if ``q >= p`` in every objective and ``q > p`` in at least one; equal
    points do not dominate each other.

    Parameters
    ----------
    objectives
        Shape ``(N, K)``.

    Returns
    -------
    numpy.ndarray
        Boolean, shape ``(N,)``.
    """
    values = np.asarray(objectives, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"objectives must have shape (N, K), got {values.shape}")
    n, k = values.shape
    keep = np.ones(n, dtype=bool)
    if n == 0:
        return keep
    if k == 2:
        # sort by the first objective descending (ties: second descending) and sweep
        order = np.lexsort((-values[:, 1], -values[:, 0]))
        best_before = -np.inf  # largest 2nd objective among points with a larger 1st one
        i = 0
        while i < n:
            j = i
            first = values[order[i], 0]
            while j < n and values[order[j], 0] == first:
                j += 1
            block = order[i:j]
            top = values[block[0], 1]  # the block's largest 2nd objective
            for p in block:
                keep[p] = values[p, 1] == top and values[p, 1] > best_before
            best_before = max(best_before, top)
            i = j
        return keep
    for start in range(0, n, 256):
        chunk = values[start:start + 256]
        geq = np.all(values[None, :, :] >= chunk[:, None, :], axis=2)
        gt = np.any(values[None, :, :] > chunk[:, None, :], axis=2)
        keep[start:start + len(chunk)] = ~np.any(geq & gt, axis=1)
    return keep


class ParetoFront(DatasetResult):
    """Exact use-case frequencies over a grid of admissible variations and their Pareto front.

    Dataset (coordinate ``variant``): ``log_factor`` and ``factor`` (variant, group),
    ``frequency`` [Hz], ``objective`` (``sign ln(f / f0)``) and ``mac`` (variant, use_case),
    ``pareto`` (variant, bool); ``original`` [Hz] and ``sign`` (use_case).
    """

    _state_attrs = ("groups",)  # saved with the dataset, as JSON

    def __init__(self, dataset: xr.Dataset, groups: list[ParameterGroup]) -> None:
        super().__init__(dataset)
        self.groups = groups

    @property
    def use_case_names(self) -> list[str]:
        return [str(u) for u in self.dataset["use_case"].values]

    @property
    def front_indices(self) -> np.ndarray:
        """Variants on the front, ordered along the first use case's objective."""
        index = np.flatnonzero(self.dataset["pareto"].values)
        objective = self.dataset["objective"].values[index, 0]
        return index[np.argsort(objective, kind="stable")]

    def front(self) -> Any:
        """The front as a :class:`pandas.DataFrame`, ordered along the first use case:
        ``"<group> factor"``, ``"<use case> [Hz]"``, ``"<use case> improvement"``
        (``sign ln(f / f0)``)."""
        import pandas as pd

        d = self.dataset
        rows = []
        for v in self.front_indices:
            row: dict[str, Any] = {f"{g.label} factor": float(d["factor"].values[v, i])
                                   for i, g in enumerate(self.groups)}
            for u, name in enumerate(self.use_case_names):
                row[f"{name} [Hz]"] = float(d["frequency"].values[v, u])
                row[f"{name} improvement"] = float(d["objective"].values[v, u])
            rows.append(row)
        return pd.DataFrame(rows)

    def balanced(self) -> int:
        """Index of the front variant with the largest smallest improvement."""
        index = self.front_indices
        worst = np.min(self.dataset["objective"].values[index], axis=1)
        return int(index[int(np.argmax(worst))])

    def summary(self) -> list[str]:
        d = self.dataset
        best = self.balanced()
        factors = ", ".join(f"{g.label} x{float(d['factor'].values[best, i]):.3g}"
                            for i, g in enumerate(self.groups))
        freqs = ", ".join(f"{n} {float(d['frequency'].values[best, u]):.3f} Hz"
                          for u, n in enumerate(self.use_case_names))
        return [f"{d.sizes['variant']} variants ({d.attrs['points']} per group within "
                f"x/{d.attrs['max_factor']:g}), {int(d['pareto'].sum())} on the front",
                f"most balanced point of the front: {factors} -> {freqs}"]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the groups and the Pareto-optimal variants (one record each, as
        :meth:`front`)."""
        return {"groups": [g.label for g in self.groups],
                "front": self.front().to_dict(orient="records")}

    def plot(self, ax: Any = None, **kwargs: Any) -> Any:
        """Frequencies of all variants, the front highlighted
        (:func:`drivetrain.plotting.pareto.pareto_figure`)."""
        from drivetrain.plotting.pareto import pareto_figure

        return pareto_figure(self, ax=ax, **kwargs)


def pareto_front(
    vehicle: Vehicle,
    parameters: Iterable[str | Sequence[str] | ParameterGroup],
    *,
    use_cases: Iterable[str | UseCase] | None = None,
    max_factor: float = 4.0,
    points: int = 61,
) -> ParetoFront:
    """Solve every variation on a grid and find the Pareto front of the use cases.

    Parameters
    ----------
    vehicle
        The original vehicle.
    parameters
        Parameter groups to vary (e.g. ``["c7+c8", "c2"]``); the grid has ``points ** n``
        variants.
    use_cases
        Default: the vehicle's use cases.
    max_factor
        Admissible factors ``[1/max_factor, max_factor]`` per group (log-spaced grid that contains
        factor 1).
    points
        Grid points per group (odd numbers include the original exactly).
    """
    if not (math.isfinite(max_factor) and max_factor > 1.0):
        raise ParameterError("max_factor must be above 1", key="max_factor", value=max_factor)
    if points < 2:
        raise ParameterError("need at least 2 points per group", key="points", value=points)
    groups = groups_from(vehicle, parameters)
    if points ** len(groups) > MAX_VARIANTS:
        raise ParameterError(f"{points}^{len(groups)} variants is too many (at most "
                             f"{MAX_VARIANTS})", key="points", value=points)
    modes: dict[int, ModalResult] = {}
    cases = resolve_use_cases(vehicle, select_use_cases(vehicle, use_cases), modes)
    axis = np.linspace(-math.log(max_factor), math.log(max_factor), points)
    grid = np.stack(np.meshgrid(*[axis] * len(groups), indexing="ij"), axis=-1)
    x = grid.reshape(-1, len(groups))
    frequency = np.empty((len(x), len(cases)))
    mac = np.empty_like(frequency)
    chains = GearChains(vehicle, {c.gear for c in cases})
    for gear in sorted(chains.networks):
        solution = chains.solve(gear, groups, x)
        mass = solution.mass
        for u, case in enumerate(cases):
            if case.gear != gear:
                continue
            frequency[:, u] = solution.frequency[:, case.index]
            v0 = modes[gear].dataset["shape"].values[:, case.index]
            v = solution.shapes[:, :, case.index]
            if mass.ndim == 2:
                cross = np.einsum("d,nd,nd->n", v0, mass, v)
                norm0 = np.einsum("d,nd,d->n", v0, mass, v0)
                norm = np.einsum("nd,nd,nd->n", v, mass, v)
            else:
                cross = np.einsum("d,nde,ne->n", v0, mass, v)
                norm0 = np.einsum("d,nde,e->n", v0, mass, v0)
                norm = np.einsum("nd,nde,ne->n", v, mass, v)
            mac[:, u] = cross**2 / (norm0 * norm)
    signs = np.array([c.sign for c in cases], dtype=float)
    original = np.array([c.frequency_hz for c in cases])
    objective = signs * np.log(frequency / original)
    dataset = xr.Dataset(
        {
            "log_factor": (("variant", "group"), x),
            "factor": (("variant", "group"), np.exp(x)),
            "frequency": (("variant", "use_case"), frequency, {"units": "Hz"}),
            "objective": (("variant", "use_case"), objective,
                          {"units": "1", "long_name": "sign ln(f / f0), larger is better"}),
            "mac": (("variant", "use_case"), mac,
                    {"units": "1", "long_name": "MAC of the mode with the original mode"}),
            "pareto": ("variant", non_dominated(objective)),
            "original": ("use_case", original, {"units": "Hz"}),
            "sign": ("use_case", signs),
        },
        coords={"variant": np.arange(len(x)), "group": [g.label for g in groups],
                "use_case": [c.name for c in cases]},
        attrs={"vehicle": vehicle.name, "max_factor": float(max_factor), "points": int(points)},
    )
    return ParetoFront(dataset, groups)
