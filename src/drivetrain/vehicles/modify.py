"""Modification expressions: declarative parameter changes such as ``"c2*=0.5, c7*=2, c8=c7"``.

Grammar (parsed by hand; nothing is ever passed to ``eval``)::

    expression := assignment ("," assignment)*
    assignment := target operator value
    target     := name ["[" gear "]"]              e.g. c7, c3[5], chassis.mass
    operator   := "=" | "*=" | "/=" | "+=" | "-="
    value      := quantity | product
    quantity   := number unit                      e.g. 12 kN*m/rad, 1.2 t
    product    := factor (("*" | "/") factor)*
    factor     := number | name ["[" gear "]"]

Assignments are applied left to right, so ``c8=c7`` after ``c7*=2`` takes the new ``c7``.
``*=`` and ``/=`` take a dimensionless factor; ``=``, ``+=`` and ``-=`` take a value in the unit
of the target, or a parameter of the same unit. A bare number is accepted for a dimensionless
target or as a factor, never as a dimensional value.
"""

from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

from drivetrain.errors import ModificationError, ParameterError, plain
from drivetrain.units import registry

if TYPE_CHECKING:
    import pint

    from drivetrain.vehicles.vehicle import Value, Vehicle

__all__ = ["Assignment", "apply_modification", "parse_modification"]

_NAME = r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*(?:\[\s*\d+\s*\])?"
_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_ASSIGNMENT = re.compile(rf"^\s*(?P<target>{_NAME})\s*(?P<op>\*=|/=|\+=|-=|=)\s*(?P<value>.+?)\s*$")
_FACTOR = re.compile(rf"^(?:(?P<number>{_NUMBER})|(?P<name>{_NAME}))$")
_OPERATORS = ("=", "*=", "/=", "+=", "-=")


@dataclass(frozen=True)
class Assignment:
    """One parsed assignment ``target op value``.

    ``factors`` is a list of ``(operator, token)`` with operator ``"*"`` or ``"/"`` and token a
    number (float) or a parameter name (str); ``quantity`` is set instead for a value with a unit.
    """

    text: str
    target: str
    operator: str
    factors: tuple[tuple[str, float | str], ...] = ()
    quantity: pint.Quantity | None = None


def parse_modification(expression: str) -> list[Assignment]:
    """Parse a modification expression into assignments (syntax only, no names resolved).

    Parameters
    ----------
    expression
        Comma-separated assignments, e.g. ``"c2*=0.5, c7*=2, c8=c7"``.

    Raises
    ------
    ModificationError
        If an assignment is malformed; the message quotes it.
    """
    if not expression or not expression.strip():
        raise ModificationError("empty modification expression")
    assignments: list[Assignment] = []
    for number, text in enumerate(expression.split(","), start=1):
        if not text.strip():
            raise ModificationError(
                f"empty assignment #{number} in {expression!r} (a stray comma?)")
        match = _ASSIGNMENT.match(text)
        if match is None:
            raise ModificationError(
                f"cannot read assignment #{number} {text.strip()!r}: expected "
                "'<parameter> <op> <value>' with op one of " + ", ".join(_OPERATORS)
                + " (e.g. 'c7*=2', 'c8=c7', 'c2=450 N*m/rad')")
        target = re.sub(r"\s+", "", match["target"])
        operator = match["op"]
        value = match["value"]
        assignments.append(_parse_value(text.strip(), target, operator, value))
    return assignments


_NON_FINITE = re.compile(r"^[+-]?(nan|inf|infinity)$", re.IGNORECASE)


def _non_finite(token: str, text: str) -> ModificationError:
    return ModificationError(f"non-finite value {token.strip()!r} in {text!r}: values must be "
                             "finite numbers")


def _parse_value(text: str, target: str, operator: str, value: str) -> Assignment:
    # A number followed by letters is a quantity with a unit ("12 kN*m/rad"), unless what follows
    # is a product of names and numbers ("2*c7").
    for token in re.split(r"[*/\s]+", value.strip()):
        if _NON_FINITE.match(token):
            raise _non_finite(token, text)
    product = _parse_product(value)
    if product is not None:
        for _, factor in product:
            if isinstance(factor, float) and not math.isfinite(factor):
                raise _non_finite(value, text)
        return Assignment(text, target, operator, factors=product)
    import pint

    try:
        quantity = registry().Quantity(value)
    except Exception:
        quantity = None
    if isinstance(quantity, pint.Quantity):
        if not math.isfinite(float(quantity.magnitude)):
            raise _non_finite(value, text)
        return Assignment(text, target, operator, quantity=quantity)
    raise ModificationError(
        f"cannot read the value {value!r} of {text!r}: expected a number, a parameter name, a "
        "product such as '0.5*c7', or a quantity with a unit such as '12 kN*m/rad'")


def _parse_product(value: str) -> tuple[tuple[str, float | str], ...] | None:
    tokens = re.split(r"\s*([*/])\s*", value.strip())
    factors: list[tuple[str, float | str]] = []
    operator = "*"
    for i, token in enumerate(tokens):
        if i % 2 == 1:
            operator = token
            continue
        match = _FACTOR.match(token)
        if match is None:
            return None
        if match["number"] is not None:
            factors.append((operator, float(match["number"])))
        else:
            factors.append((operator, re.sub(r"\s+", "", match["name"])))
    return tuple(factors)


def _unknown(vehicle: Vehicle, name: str, text: str) -> ModificationError:
    base = name.split("[")[0]
    close = difflib.get_close_matches(base, vehicle.parameter_names, n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    return ModificationError(
        f"unknown parameter '{base}' in {text!r}{hint} Known parameters: "
        + ", ".join(vehicle.parameter_names))


def _lookup(vehicle: Vehicle, name: str, text: str) -> Value:
    try:
        return vehicle.get(name)
    except ParameterError as exc:
        if "unknown parameter" in exc.reason:
            raise _unknown(vehicle, name, text) from None
        raise ModificationError(f"{exc.reason} in {text!r}") from None


def _combine(a: Value, b: Value, op: str, text: str) -> Value:
    if isinstance(a, tuple) or isinstance(b, tuple):
        at = a if isinstance(a, tuple) else (a,) * len(b)  # type: ignore[arg-type]
        bt = b if isinstance(b, tuple) else (b,) * len(at)
        if len(at) != len(bt):
            raise ModificationError(f"per-gear values of different length in {text!r}")
        return tuple(_combine(x, y, op, text)  # type: ignore[misc]
                     for x, y in zip(at, bt, strict=True))
    if op == "*":
        return a * b
    if op == "/":
        if b == 0:
            raise ModificationError(f"division by zero in {text!r}")
        return a / b
    return a + b if op == "+" else a - b


def _evaluate(vehicle: Vehicle, assignment: Assignment, target_unit: str) -> tuple[Value, str]:
    """Value of the right-hand side and its unit: ``""`` for a pure number, else ``target_unit``."""
    text = assignment.text
    if assignment.quantity is not None:
        import pint

        ureg = registry()
        unit = ureg.Unit(target_unit) if target_unit else ureg.dimensionless
        try:
            return float(assignment.quantity.to(unit).magnitude), target_unit
        except pint.DimensionalityError:
            raise ModificationError(
                f"wrong unit in {text!r}: {assignment.quantity.units:~} is not "
                f"{target_unit or 'dimensionless'}") from None
    result: Value = 1.0
    dimension = 0  # net count of dimensional factors (name with unit): 0 or 1 is meaningful
    for op, token in assignment.factors:
        if isinstance(token, float):
            value: Value = token
        else:
            value = _lookup(vehicle, token, text)
            base = token.split("[")[0]
            unit = vehicle.info[base].unit
            if unit:
                if unit != target_unit:
                    raise ModificationError(
                        f"'{token}' [{unit}] does not match the unit of "
                        f"'{assignment.target}' [{target_unit or 'dimensionless'}] in {text!r}")
                dimension += 1 if op == "*" else -1
        result = _combine(result, value, op, text)
    if dimension not in (0, 1):
        raise ModificationError(f"the value of {text!r} has the wrong unit")
    return result, (target_unit if dimension == 1 else "")


def apply_modification(vehicle: Vehicle, expression: str) -> Vehicle:
    """Apply ``expression`` to ``vehicle`` left to right and return the modified vehicle.

    Parameters
    ----------
    vehicle
        The vehicle to start from (not changed).
    expression
        Comma-separated assignments, e.g. ``"c2*=0.5, c7*=2, c8=c7"`` (paper eq. (22)).

    Raises
    ------
    ModificationError
        For a malformed assignment, an unknown parameter, a wrong unit or an invalid result
        (e.g. a stiffness that becomes negative).
    """
    for assignment in parse_modification(expression):
        target = assignment.target
        base = target.split("[")[0]
        if base not in vehicle.info:
            raise _unknown(vehicle, target, assignment.text)
        unit = vehicle.info[base].unit
        current = _lookup(vehicle, target, assignment.text)
        value, value_unit = _evaluate(vehicle, assignment, unit)
        op = assignment.operator
        if op in ("*=", "/="):
            if value_unit:
                raise ModificationError(
                    f"'{op}' needs a dimensionless factor in {assignment.text!r}")
            new = _combine(current, value, op[0], assignment.text)
        elif op in ("+=", "-="):
            if unit and not value_unit:
                raise ModificationError(
                    f"'{op}' needs a value in {unit} in {assignment.text!r}, e.g. "
                    f"'{target}{op}100 {unit}'")
            new = _combine(current, value, op[0], assignment.text)
        else:
            if unit and not value_unit:
                raise ModificationError(
                    f"a bare number is ambiguous for '{target}' [{unit}] in "
                    f"{assignment.text!r}: write the unit (e.g. '{target}=12 {unit}') or use "
                    "'*=' for a factor")
            new = value
        if isinstance(new, tuple) and "[" in target:
            raise ModificationError(f"a per-gear value cannot go into one gear in "
                                    f"{assignment.text!r}")
        try:
            vehicle = vehicle.with_values({target: new})
        except ParameterError as exc:
            expected = f" (expected {exc.expected})" if exc.expected else ""
            raise ModificationError(
                f"{assignment.text!r} gives an invalid value, {exc.key} = {plain(exc.value)!r}: "
                f"{exc.reason}{expected}") from None
    return vehicle
