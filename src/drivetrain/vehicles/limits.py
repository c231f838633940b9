"""Sensible ranges of the torsional values of a vehicle drivetrain, and their check.

A value far outside these ranges is almost always a typo or a unit slip (``1e300``, ``"5 kg*m^2"``
meant as ``g*m^2``), and values many decades apart exhaust double precision in the modal analysis
(the eigenvalues ``w^2 ~ c/j`` span the ratio of the extremes). The table is in the docstring of
:mod:`drivetrain.vehicles.schema` and in the README; a file widens a range with ``[limits]``.

The bounds, with the physical objects that motivate them:

* inertia ``1e-9 .. 1e6 kg*m^2``: a 5 mm steel sensor wheel (``~1e-9``) up to a ship's propeller
  shaft line (``~1e5``);
* stiffness ``1e-6 .. 1e12 N*m/rad``: a watch balance spring (``~1e-6``) up to a solid steel shaft
  of 1 m diameter and 0.1 m length (``G J / L ~ 8e10``), with margin;
* damping ``0 .. 1e9 N*m*s/rad``;
* gear ratio, magnitude ``1e-3 .. 1e3`` (worm gears reach ``1e2``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from drivetrain.errors import ParameterError, plain

__all__ = ["SENSIBLE_RANGES", "check_range"]

SENSIBLE_RANGES: dict[str, tuple[float, float, str, str]] = {
    "inertia": (1e-9, 1e6, "kg*m^2", "a rotational inertia"),
    "stiffness": (1e-6, 1e12, "N*m/rad", "a torsional stiffness"),
    "damping": (0.0, 1e9, "N*m*s/rad", "a torsional damping"),
    "ratio": (1e-3, 1e3, "", "a gear ratio (magnitude)"),
}
"""kind -> (lowest, highest, SI unit, what it is). A damping of 0 is always allowed."""


def check_range(
    kind: str,
    value: float,
    limits: Mapping[str, tuple[float, float]] | None = None,
    *,
    source: str | Path | None = None,
    key: str | None = None,
    given: object = None,
) -> None:
    """Raise :class:`ParameterError` if ``value`` (SI) is outside the range of ``kind``.

    ``limits`` are the file's overrides (kind -> (lowest, highest)); ``given`` is the value as
    the user wrote it (default: ``value`` with its unit). Kinds without a range pass.
    """
    if kind not in SENSIBLE_RANGES:
        return
    low, high, unit, what = SENSIBLE_RANGES[kind]
    if limits and kind in limits:
        low, high = limits[kind]
    magnitude = abs(float(value)) if kind == "ratio" else float(value)
    if kind == "damping" and magnitude == 0.0:
        return
    if low <= magnitude <= high:
        return
    shown = given if given is not None else (f"{plain(value)!r} {unit}".strip())
    unit_text = f" {unit}" if unit else ""
    bounds = f"'{low:g}{unit_text}', '{high:g}{unit_text}'" if unit else f"{low:g}, {high:g}"
    raise ParameterError(
        f"outside the sensible range of {what}, {low:g} .. {high:g}{unit_text}: most likely a "
        "typo or a unit slip, and values this far out exhaust double precision in the modal "
        f"analysis; if it is meant, widen the range in the file: [limits] {kind} = [{bounds}]",
        source=source, key=key, value=shown,
        expected=f"{unit or 'a number'} within {low:g} .. {high:g}")
