"""Units: one pint registry for the whole package and the parsing of quantities with units.

All numerics inside the package work in SI base units (kg, m, s, rad, N). Units exist at the
boundary only: parameter files and API arguments given as strings or pint quantities are
converted here, once, with a clear error when the dimension is wrong.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from drivetrain.errors import ParameterError

__all__ = ["SI_UNITS", "format_quantity", "parse_quantity", "registry"]  # and ureg, Q_ (lazy)

_REGISTRY: Any = None


def registry() -> Any:
    """The package's unit registry (pint), built on first use.

    ``rad`` is dimensionless in pint, as in SI. Building pint's registry from its definition
    file takes about 0.3 s, so it is built once, lazily, and pint's own on-disk cache of the
    parsed definitions (``cache_folder=":auto:"``, the user cache folder) is used when it works.
    ``ureg`` and ``Q_`` of this module are the registry and its Quantity (PEP 562 attributes).
    """
    global _REGISTRY
    if _REGISTRY is None:
        import pint

        reg: pint.UnitRegistry
        try:
            reg = pint.UnitRegistry(cache_folder=":auto:")
        except Exception:  # an unwritable or broken cache must not stop the program
            reg = pint.UnitRegistry()
        if "rev" not in reg:
            reg.define("rev = revolution")  # "rev/s", as people write it
        _REGISTRY = reg
    return _REGISTRY


_ANGLES = ("radian", "degree", "revolution", "turn", "cycle", "arcminute", "arcsecond", "rev")


def _hertz_meets_angle(given: Any, target: Any) -> bool:
    """True if one unit holds ``hertz`` and the other an angle unit.

    pint (like SI) treats the radian as dimensionless and the hertz as 1/s, so it converts
    "33 Hz" to 33 rad/s and "10 rad/s" to 10 Hz without complaint. For a rotation 1 Hz means
    1 rev/s = 2 pi rad/s: the conversion is ambiguous and is refused instead of guessed.
    """
    def names(unit: Any) -> set[str]:
        return {str(name) for name in getattr(unit, "_units", {})}

    def hertz(units: set[str]) -> bool:
        return any(name.endswith("hertz") for name in units)  # kHz is "kilohertz"

    def angle(units: set[str]) -> bool:
        # "milliradian", "revolutions_per_minute" (rpm) too
        return any(angle_name in name for name in units for angle_name in _ANGLES)

    a, b = names(given), names(target)
    return (hertz(a) and angle(b)) or (hertz(b) and angle(a))


def __getattr__(name: str) -> Any:
    if name == "ureg":
        return registry()
    if name == "Q_":
        return registry().Quantity
    raise AttributeError(f"module 'drivetrain.units' has no attribute {name!r}")

# Canonical SI units of the quantities that appear in parameter files.
SI_UNITS: dict[str, str] = {
    "inertia": "kg*m^2",
    "torsional_stiffness": "N*m/rad",
    "torsional_damping": "N*m*s/rad",
    "mass": "kg",
    "length": "m",
    "area": "m^2",
    "speed": "m/s",
    "angular_speed": "rad/s",
    "torque": "N*m",
    "force": "N",
    "pressure": "Pa",
    "temperature": "K",
    "time": "s",
    "frequency": "Hz",
    "volume": "m^3",
    "dimensionless": "",
}


def parse_quantity(
    value: object,
    unit: str,
    *,
    source: str | Path | None = None,
    key: str | None = None,
    positive: bool = False,
    nonnegative: bool = False,
) -> float:
    """Convert ``value`` to a float in the SI unit ``unit``.

    Parameters
    ----------
    value
        A string with a unit (``"12 kN*m/rad"``), a pint quantity, or a plain number. A plain
        number is accepted only for a dimensionless ``unit``: a bare number for a dimensional
        quantity is ambiguous and rejected.
    unit
        The expected unit, e.g. ``"N*m/rad"``; the result is a magnitude in this unit.
    source, key
        Where the value came from, for the error message.
    positive, nonnegative
        Range checks, applied after conversion.

    Returns
    -------
    float
        The magnitude in ``unit``.

    Raises
    ------
    ParameterError
        On a malformed string, a wrong dimension, a missing unit, a non-finite value or a value
        outside the requested range.
    """
    import pint

    ureg = registry()
    Q_ = ureg.Quantity
    expected = unit or "a dimensionless number"
    target = ureg.Unit(unit) if unit else ureg.dimensionless
    if isinstance(value, bool):
        raise ParameterError("a boolean is not a quantity", source=source, key=key, value=value,
                             expected=expected)
    if isinstance(value, int | float):
        if target.dimensionality:
            raise ParameterError("a number without unit is ambiguous; write the unit",
                                 source=source, key=key, value=value, expected=expected)
        quantity = Q_(float(value), "")
    elif isinstance(value, str):
        try:
            quantity = Q_(value.strip())
        except Exception as exc:  # pint raises several unrelated exception types
            raise ParameterError(f"cannot read a quantity from it ({exc.__class__.__name__})",
                                 source=source, key=key, value=value, expected=expected) from None
        if not isinstance(quantity, pint.Quantity):
            quantity = Q_(float(quantity), "")
    elif isinstance(value, pint.Quantity):
        quantity = value
    else:
        raise ParameterError(f"a {type(value).__name__} is not a quantity", source=source,
                             key=key, value=value, expected=expected)
    if _hertz_meets_angle(quantity.units, target):
        raise ParameterError(
            f"'{quantity.units:~}' is ambiguous for '{unit}': 1 Hz is 1 rev/s = 2 pi rad/s "
            "for a rotation but 1 rad/s to pint; write rev/s, rpm or rad/s (or Hz for a "
            "frequency)", source=source, key=key, value=value, expected=expected)
    try:
        magnitude = float(quantity.to(target).magnitude)
    except pint.DimensionalityError:
        raise ParameterError(
            f"wrong dimension: '{quantity.units:~}' cannot be converted to "
            f"'{unit or 'dimensionless'}'",
            source=source, key=key, value=value, expected=expected) from None
    except (TypeError, ValueError) as exc:
        raise ParameterError(f"not a number ({exc})", source=source, key=key, value=value,
                             expected=expected) from None
    if not math.isfinite(magnitude):
        raise ParameterError("must be finite", source=source, key=key, value=value,
                             expected=expected)
    if positive and magnitude <= 0.0:
        raise ParameterError("must be positive", source=source, key=key, value=value,
                             expected=f"{expected}, > 0")
    if nonnegative and magnitude < 0.0:
        raise ParameterError("must not be negative", source=source, key=key, value=value,
                             expected=f"{expected}, >= 0")
    return magnitude


def format_quantity(magnitude: float, unit: str, *, digits: int = 6) -> str:
    """Format an SI magnitude as ``"<value> <unit>"`` that :func:`parse_quantity` reads back.

    Parameters
    ----------
    magnitude
        The value in ``unit``.
    unit
        A unit pint knows (``"N*m/rad"``); empty for a pure number.
    digits
        Significant digits.
    """
    text = f"{magnitude:.{digits}g}"
    return f"{text} {unit}" if unit else text
