"""Named variants of a vehicle: the original and its modifications (paper §4.4).

A modification is declarative and named: stored in the vehicle file (``[modifications.mod1]``,
the paper's eq. (22) and (23) ship with the reference vehicle) or given as text,
``"mod3: c2*=0.6, c7*=1.8, c8=c7"``. Text without a name (``"c4*=2"``) is named after itself.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from drivetrain.errors import ModificationError
from drivetrain.vehicles import Vehicle

__all__ = ["ORIGINAL", "parse_named_modification", "variants"]

ORIGINAL = "original"
"""Name of the unmodified vehicle among the variants."""

_NAMED = re.compile(r"^\s*(?P<name>[A-Za-z_][A-Za-z0-9_.-]*)\s*:\s*(?P<expression>.+)$", re.S)


def parse_named_modification(vehicle: Vehicle, text: str) -> tuple[str, str]:
    """``(name, expression)`` of a stored modification name, ``"name: expression"`` or a bare
    expression (named after itself). The expression is checked by applying it.

    Parameters
    ----------
    vehicle
        The vehicle whose stored modifications are looked up.
    text
        A stored name, ``"name: expression"`` or an expression.

    Raises
    ------
    ModificationError
        If the text is empty or the expression is malformed or names unknown parameters.
    """
    text = text.strip()
    if not text:
        raise ModificationError("empty modification")
    if text in vehicle.modifications:
        return text, vehicle.modifications[text][0]
    match = _NAMED.match(text)
    name, expression = (match["name"], match["expression"].strip()) if match else (text, text)
    if name == ORIGINAL:
        raise ModificationError(f"'{ORIGINAL}' is reserved for the unmodified vehicle")
    vehicle.modify(expression)  # raises a ModificationError that quotes the expression
    return name, expression


def variants(
    vehicle: Vehicle,
    modifications: Iterable[str] | None = None,
    *,
    stored: bool = True,
) -> dict[str, Vehicle]:
    """The original vehicle and its modified variants, by name.

    Parameters
    ----------
    vehicle
        The original.
    modifications
        Extra modifications: stored names or ``"name: expression"`` or bare expressions.
    stored
        Include every modification stored in the vehicle file (default).

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> list(variants(load_vehicle("reference-6cyl"), ["soft: c2*=0.8"]))
    ['original', 'mod1', 'mod2', 'soft']
    """
    out = {ORIGINAL: vehicle}
    names = list(vehicle.modifications) if stored else []
    names += list(modifications or [])
    for text in names:
        name, expression = parse_named_modification(vehicle, text)
        if name in out:
            if out[name].applied[-1:] == (expression,):
                continue
            raise ModificationError(f"modification name '{name}' is used twice")
        out[name] = vehicle.modify(expression)
    return out
