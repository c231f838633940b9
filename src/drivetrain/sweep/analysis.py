"""Statistics of sweep outputs: quantiles, share outside a band, Sobol indices (SALib, Saltelli's
design with bootstrap confidence intervals), Morris elementary effects, and the local
prediction of the first-order indices from the paper's sensitivity coefficients.

Local prediction (paper eq. (19) linearised): ``d ln f = sum_k s_k d ln p_k`` with
``s_k = phi_k / 2`` for a stiffness and ``-kappa_k / 2`` for an inertia (summed over the members
of a tied group). For independent scatter ``sd(ln p_k) = sigma_k`` the variance of ``ln f`` is
``sum_k (s_k sigma_k)^2`` and the first-order Sobol index of group ``k`` tends to
``(s_k sigma_k)^2 / sum_j (s_j sigma_j)^2`` as ``sigma -> 0``. Where the global indices differ,
the response is non-linear over the scatter (S1 below the prediction) or parameters interact
(ST above S1).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "QUANTILES",
    "clipped_sobol",
    "local_first_order",
    "local_slopes",
    "morris_indices",
    "quantiles",
    "share_outside",
    "sobol_indices",
]

QUANTILES: tuple[float, ...] = (0.05, 0.5, 0.95)


def quantiles(values: np.ndarray, qs: Sequence[float] = QUANTILES) -> dict[str, float]:
    """Quantiles of the finite values (failed samples left out), keyed ``"0.05"``..."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {f"{q:g}": math.nan for q in qs}
    return {f"{q:g}": float(x) for q, x in zip(qs, np.quantile(v, list(qs)), strict=True)}


def share_outside(values: np.ndarray, low: float, high: float) -> float:
    """Share of the finite values outside ``[low, high]``."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    return float(np.mean((v < low) | (v > high))) if len(v) else math.nan


def sobol_indices(problem: dict, values: np.ndarray, *, conf_level: float = 0.95,
                  resamples: int = 200, seed: int = 0,
                  second_order: bool = False) -> dict[str, dict[str, Any]]:
    """First-order and total Sobol indices (SALib ``sobol.analyze``, Saltelli 2010 / Jansen
    estimators) with bootstrap confidence half-widths ``S1_conf``, ``ST_conf``.

    ``values`` are the outputs of the Saltelli design in design order; failed samples (NaN) make
    the indices NaN (the estimator needs every row of a block). ``second_order`` (the design
    built with it): also ``S2`` and ``S2_conf``, ``{other parameter: index}`` per parameter,
    the share of the variance due to the interaction of the pair alone,
    ``S_ij = V_ij / V`` with ``V_ij = V[E(Y | X_i, X_j)] - V_i - V_j`` (Saltelli 2002).
    """
    y = np.asarray(values, dtype=float)
    names = problem["names"]
    keys = ("S1", "ST", "S1_conf", "ST_conf")
    if not np.all(np.isfinite(y)):
        out: dict[str, dict[str, Any]] = {n: dict.fromkeys(keys, math.nan) for n in names}
        if second_order:
            for n in names:
                out[n] |= {k: {m: math.nan for m in names if m != n} for k in ("S2", "S2_conf")}
        return out
    from SALib.analyze import sobol

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        si = sobol.analyze(problem, y, calc_second_order=second_order, num_resamples=resamples,
                           conf_level=conf_level, seed=seed)
    out = {n: {k: float(si[k][i]) for k in keys} for i, n in enumerate(names)}
    if second_order:
        for k in ("S2", "S2_conf"):
            s2 = np.asarray(si[k], dtype=float)  # upper triangle filled, i < j
            full = np.where(np.isnan(s2), s2.T, s2)
            for i, n in enumerate(names):
                out[n][k] = {m: float(full[i, j]) for j, m in enumerate(names) if j != i}
    return out


def clipped_sobol(indices: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The first and total indices cut to what they can be: ``0 <= S1 <= ST <= 1``.

    The estimators (SALib's Saltelli / Jansen) return small negative ``S1`` and ``ST`` a bit
    below ``S1`` for parameters that hardly matter; that is sampling noise, not data. Each entry
    gets ``S1`` and ``ST`` clipped (``S1`` to ``[0, 1]``, then ``ST`` to ``[S1, 1]``), the
    confidence half-widths kept, and ``clipped``: the raw estimates that were moved, e.g.
    ``"S1 -0.0013 (+- 0.0041)"``, or ``""``; ``noise``: whether every moved estimate lay
    within its confidence half-width of the bound it was moved to.
    """
    out: dict[str, dict[str, Any]] = {}
    for name, v in indices.items():
        s1, st = float(v["S1"]), float(v["ST"])
        c1, ct = float(v.get("S1_conf", math.nan)), float(v.get("ST_conf", math.nan))
        new1 = min(max(s1, 0.0), 1.0) if math.isfinite(s1) else s1
        newt = min(max(st, new1), 1.0) if math.isfinite(st) and math.isfinite(new1) else st
        moved, noise = [], True
        for key, raw, new, conf in (("S1", s1, new1, c1), ("ST", st, newt, ct)):
            if raw != new:
                moved.append(f"{key} {raw:.2g} (+- {conf:.2g})")
                noise = noise and abs(raw - new) <= (conf if math.isfinite(conf) else 0.0)
        out[name] = {**v, "S1": new1, "ST": newt, "clipped": "; ".join(moved),
                     "noise": noise}
    return out


def morris_indices(problem: dict, u: np.ndarray, values: np.ndarray, *, levels: int,
                   conf_level: float = 0.95, resamples: int = 200,
                   seed: int = 0) -> dict[str, dict[str, float]]:
    """Morris screening (SALib): ``mu_star`` (mean absolute elementary effect per unit of the
    quantile scale), ``sigma`` (its spread: non-linearity or interaction), ``mu_star_conf``."""
    y = np.asarray(values, dtype=float)
    names = problem["names"]
    if not np.all(np.isfinite(y)):
        return {n: dict.fromkeys(("mu_star", "sigma", "mu_star_conf"), math.nan) for n in names}
    from SALib.analyze import morris

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        si = morris.analyze(problem, u, y, num_resamples=resamples, conf_level=conf_level,
                            num_levels=levels, seed=seed)
    return {n: {"mu_star": float(si["mu_star"][k]), "sigma": float(si["sigma"][k]),
                "mu_star_conf": float(si["mu_star_conf"][k])} for k, n in enumerate(names)}


def local_slopes(modes: Any, groups: Sequence[Any], mode_index: int) -> np.ndarray:
    """``s_k = d ln f / d ln p_k`` of each group from a :class:`~drivetrain.modal.ModalResult`:
    ``phi / 2`` of its springs plus ``-kappa / 2`` of its inertias (paper eq. (19))."""
    phi = dict(zip(modes.network.spring_names, modes.phi[:, mode_index], strict=True))
    kappa = dict(zip(modes.network.inertia_names, modes.kappa[:, mode_index], strict=True))
    out = np.zeros(len(groups))
    for g, group in enumerate(groups):
        for name in group.names:
            out[g] += 0.5 * phi.get(name, 0.0) - 0.5 * kappa.get(name, 0.0)
    return out


def local_first_order(slopes: np.ndarray, sigmas: np.ndarray) -> np.ndarray:
    """``(s_k sigma_k)^2 / sum_j (s_j sigma_j)^2``: first-order indices of ``ln f`` predicted by
    the linearisation for independent scatter ``sd(ln p_k) = sigma_k``."""
    w = (np.asarray(slopes) * np.asarray(sigmas)) ** 2
    return w / np.sum(w)
