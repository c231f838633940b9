"""Designs of experiments in the unit hypercube ``(0, 1)^D``, drawn block by block.

``montecarlo`` and ``sobol`` are streamed: any block ``[start, stop)`` is computed on its own and
equals the same rows of the whole design bit for bit (the PCG64 stream is advanced by
``start * D`` draws; the scrambled Sobol sequence is fast-forwarded), so memory stays bounded for
any number of samples. ``lhs`` (scipy.stats.qmc), ``saltelli`` (SALib: Saltelli's scheme with
Jansen's estimators, first and total order), ``morris`` (SALib trajectories) and ``grid``
(full factorial) are built whole on first use.
"""

from __future__ import annotations

import math
import warnings
from functools import cached_property
from typing import cast

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["Design"]

MAX_WHOLE = 20_000_000
"""Largest number of rows of a design that is built whole (LHS, Saltelli, Morris, grid)."""

SALTELLI_MIN = 64
"""Fewest base samples ``N`` of a Saltelli design. The estimators' error falls as
``1/sqrt(N)``; measured on the issue's four-parameter shuffle file (three seeds, reference
``N = 8192``): at ``N = 1`` S1 = 13.9, at ``N = 16`` and 32 the bootstrap half-widths reach
0.6 and 0.38 (larger than the indices), from ``N = 64`` every S1 lies within 0.13 of the
reference with half-widths of 0.10-0.23."""


class Design:
    """Rows of ``u`` in ``(0, 1)^D`` for ``method`` with ``samples`` (see :class:`DesignSpec`).

    Parameters
    ----------
    method, samples, seed
        As in the sweep file.
    dims
        Number of parameter groups ``D``.
    levels
        Morris: levels of the grid; grid: number of levels per group.
    second_order
        Saltelli: the rows for second-order indices too (``N (2 D + 2)`` instead of
        ``N (D + 2)``).
    """

    def __init__(self, method: str, samples: int, seed: int, dims: int,
                 levels: int | list[int] = 4, second_order: bool = False) -> None:
        self.method = method
        self.second_order = bool(second_order) and method == "saltelli"
        self.samples = int(samples)
        self.seed = int(seed)
        self.dims = int(dims)
        self.levels = levels
        if method == "grid":
            if not isinstance(levels, list) or len(levels) != dims:
                raise ParameterError("every parameter of a grid needs levels", key="parameters")
            self.n_total = math.prod(levels)
        elif method == "saltelli":
            if self.samples < SALTELLI_MIN:
                raise ParameterError(
                    f"too few base samples for Sobol indices: at least {SALTELLI_MIN} (below, "
                    "the estimates' sampling error is as large as the indices)",
                    key="design.samples", value=samples, expected=f">= {SALTELLI_MIN}")
            self.n_total = self.samples * ((2 * dims if self.second_order else dims) + 2)
        elif method == "morris":
            self.n_total = self.samples * (dims + 1)
        elif method in ("montecarlo", "sobol", "lhs"):
            self.n_total = self.samples
        else:
            raise ParameterError("unknown design", key="design.method", value=method)
        if method in ("lhs", "saltelli", "morris", "grid") and self.n_total > MAX_WHOLE:
            raise ParameterError(f"{self.n_total} samples: too many for a design built whole "
                                 f"(at most {MAX_WHOLE}); use montecarlo or sobol",
                                 key="design.samples", value=samples)

    def problem(self, names: list[str]) -> dict:
        """The SALib problem: the unit hypercube (Morris: the centres of ``levels`` bins)."""
        if self.method == "morris":
            # Morris: levels is one number; levels (k + 1/2) / L: finite inverse CDFs
            half = 0.5 / int(cast(int, self.levels))
            bounds = [[half, 1.0 - half]] * self.dims
        else:
            bounds = [[0.0, 1.0]] * self.dims
        return {"num_vars": self.dims, "names": list(names), "bounds": bounds}

    @cached_property
    def _whole(self) -> np.ndarray:
        if self.method == "lhs":
            from scipy.stats import qmc

            return qmc.LatinHypercube(self.dims, seed=np.random.default_rng(self.seed)).random(
                self.samples)
        if self.method == "saltelli":
            from SALib.sample import sobol as salib_sobol

            with warnings.catch_warnings():  # SALib warns on N that is not a power of 2
                warnings.simplefilter("ignore")
                return salib_sobol.sample(self.problem([f"x{i}" for i in range(self.dims)]),
                                          self.samples, calc_second_order=self.second_order,
                                          seed=self.seed)
        if self.method == "morris":
            from SALib.sample import morris as salib_morris

            return salib_morris.sample(self.problem([f"x{i}" for i in range(self.dims)]),
                                       self.samples, num_levels=int(cast(int, self.levels)),
                                       seed=self.seed)
        assert isinstance(self.levels, list)
        axes = [(np.arange(n) + 0.5) / n for n in self.levels]
        grid = np.meshgrid(*axes, indexing="ij")
        return np.stack([g.ravel() for g in grid], axis=-1)

    def block(self, start: int, stop: int) -> np.ndarray:
        """Rows ``start:stop`` of the design, shape ``(stop - start, D)``."""
        start, stop = int(start), min(int(stop), self.n_total)
        n = max(stop - start, 0)
        if n == 0:
            return np.empty((0, self.dims))
        if self.method == "montecarlo":
            bits = np.random.PCG64(self.seed)
            bits.advance(start * self.dims)  # one 64-bit draw per double
            return np.random.Generator(bits).random((n, self.dims))
        if self.method == "sobol":
            from scipy.stats import qmc

            engine = qmc.Sobol(self.dims, scramble=True, seed=np.random.default_rng(self.seed))
            if start:
                engine.fast_forward(start)
            with warnings.catch_warnings():  # balance warning for n not a power of 2
                warnings.simplefilter("ignore")
                return engine.random(n)
        return self._whole[start:stop]
