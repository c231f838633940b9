"""Scattered parameters bound to a vehicle: tied groups, distributions and the map from the unit
hypercube of the design to log-factors ``x = ln(p / p0)``.

Every design draws ``u`` in ``(0, 1)^D`` (one column per group); the distribution's inverse CDF
turns it into the factor (inverse-transform sampling), so that Sobol, LHS and Saltelli keep their
space-filling property in the parameters' own distributions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.methodology.groups import ParameterGroup, group_of
from drivetrain.sweep.spec import ParameterSpec, SweepSpec, quantity
from drivetrain.vehicles import Vehicle

__all__ = ["Scatter", "bind_parameters"]

U_EPS = 1e-12
"""``u`` is clipped to ``[U_EPS, 1 - U_EPS]`` before the inverse CDF (+-7 standard deviations)."""

LOGNORMAL_MAX_SD = 1.0
"""Largest ``rel_sd`` (standard deviation of ``ln p``) of a log-normal parameter. At 1 the central
90 % of the factors span ``exp(+-1.645)`` = 0.19..5.2 and the clipped tails ``exp(+-7)``
= 1/1100..1100: far beyond production scatter. Above, the 5 % quantile of a frequency becomes
meaningless (``rel_sd = 10``: factors down to ``exp(-16)`` and a 5 % shuffle quantile of
0.005 Hz), and ``rel_sd = 1e6`` overflows. Wider design ranges are ``loguniform`` with ``low``
and ``high``."""

NORMAL_MAX_REL_SD = 1.0 / 3.0
"""Largest relative standard deviation of a ``normal`` parameter: the value must stay positive,
and a normal with ``rel_sd`` above 1/3 puts more than ``Phi(-3)`` = 0.13 % of the samples at
non-positive values (recorded as failed; one failed sample makes Sobol and Morris indices
undefined). Larger scatter is ``lognormal``."""


@dataclass(frozen=True)
class Scatter:
    """One group and its distribution of the factor ``p / p0``.

    ``kind``: lognormal / normal (``scale`` = relative sd), uniform / loguniform (``low``,
    ``high`` factors), grid (``levels`` factors).
    """

    group: ParameterGroup
    dist: str
    scale: float = 0.0
    low: float = 1.0
    high: float = 1.0
    levels: tuple[float, ...] = ()

    @property
    def label(self) -> str:
        return self.group.label

    def log_factor(self, u: np.ndarray) -> np.ndarray:
        """``x = ln(p / p0)`` of ``u`` in (0, 1); NaN where the value would not be positive."""
        from scipy.special import ndtri

        u = np.clip(np.asarray(u, dtype=float), U_EPS, 1.0 - U_EPS)
        if self.dist == "lognormal":
            return self.scale * ndtri(u)
        if self.dist == "normal":
            factor = 1.0 + self.scale * ndtri(u)
        elif self.dist == "uniform":
            factor = self.low + (self.high - self.low) * u
        elif self.dist == "loguniform":
            lo, hi = math.log(self.low), math.log(self.high)
            return lo + (hi - lo) * u
        else:  # grid: u indexes the levels
            index = np.minimum((u * len(self.levels)).astype(np.int64), len(self.levels) - 1)
            factor = np.asarray(self.levels)[index]
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(factor > 0, np.log(np.where(factor > 0, factor, 1.0)), np.nan)


def _value(vehicle: Vehicle, name: str) -> float:
    value = vehicle.get(name)
    if isinstance(value, tuple):
        raise ParameterError("a per-gear value takes factors, not an absolute quantity",
                             key=f"parameters.{name}")
    return float(value)


def _factor(vehicle: Vehicle, name: str, value: object, key: str) -> float:
    """A factor (plain number) or an absolute quantity with unit, as a factor on the nominal."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        factor = float(value)
    else:
        unit = vehicle.info[name].unit
        factor = quantity(value, unit, key) / _value(vehicle, name)
    if not (math.isfinite(factor) and factor > 0):
        raise ParameterError("must be positive (a factor on the nominal value or a quantity)",
                             key=key, value=value)
    return factor


def _scatter(vehicle: Vehicle, name: str, spec: ParameterSpec, method: str) -> Scatter:
    key = f"parameters.{name}"
    group = group_of(vehicle, (name, *spec.tie))
    if method == "grid":
        if not spec.levels:
            raise ParameterError("the grid design needs levels", key=f"{key}.levels",
                                 expected="a list of factors or quantities")
        levels = tuple(_factor(vehicle, name, v, f"{key}.levels") for v in spec.levels)
        return Scatter(group, "grid", levels=levels)
    if spec.dist is None:
        raise ParameterError("no distribution", key=f"{key}.dist",
                             expected="normal, uniform, lognormal or loguniform")
    if spec.dist in ("lognormal", "normal"):
        if spec.sd is not None and spec.dist == "normal":
            scale = _factor(vehicle, name, spec.sd, f"{key}.sd")
            written, value = f"{key}.sd", spec.sd
        elif spec.rel_sd is not None:
            scale = spec.rel_sd
            written, value = f"{key}.rel_sd", spec.rel_sd
        else:
            raise ParameterError("needs rel_sd" + (" or sd" if spec.dist == "normal" else ""),
                                 key=key, expected="a positive number")
        if spec.dist == "lognormal" and scale > LOGNORMAL_MAX_SD:
            raise ParameterError(
                f"too wide: the standard deviation of ln p is at most {LOGNORMAL_MAX_SD:g} "
                f"(factors exp(+-1.645 rel_sd) at 5/95 %); for a wider range use loguniform "
                f"with low and high", key=written, value=value,
                expected=f"0 < rel_sd <= {LOGNORMAL_MAX_SD:g}")
        if spec.dist == "normal" and scale > NORMAL_MAX_REL_SD:
            raise ParameterError(
                "too wide for a normal distribution: above 1/3 of the nominal value more than "
                "0.13 % of the samples are not positive; use lognormal", key=written,
                value=value, expected="at most 1/3 of the nominal value")
        return Scatter(group, spec.dist, scale=scale)
    if spec.low is None or spec.high is None:
        raise ParameterError(f"{spec.dist} needs low and high", key=key,
                             expected="factors on the nominal value or quantities")
    low = _factor(vehicle, name, spec.low, f"{key}.low")
    high = _factor(vehicle, name, spec.high, f"{key}.high")
    if not high > low:
        raise ParameterError("high must exceed low", key=f"{key}.high", value=spec.high)
    return Scatter(group, spec.dist, low=low, high=high)


def bind_parameters(spec: SweepSpec, vehicle: Vehicle) -> list[Scatter]:
    """The scattered groups of ``spec`` on ``vehicle``, in file order; no element twice."""
    out: list[Scatter] = []
    seen: set[str] = set()
    for name, entry in spec.parameters.items():
        if name not in vehicle.info:
            raise ParameterError(f"unknown parameter; known: {', '.join(vehicle.parameter_names)}",
                                 key=f"parameters.{name}")
        scatter = _scatter(vehicle, name, entry, spec.design.method)
        for member in scatter.group.names:
            if member in seen:
                raise ParameterError("named twice (directly or tied)", key=f"parameters.{name}",
                                     value=member)
            seen.add(member)
        out.append(scatter)
    return out
