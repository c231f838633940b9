"""The modified vehicle as a vehicle TOML file: the loaded file with the changed values written in.

The text of the loaded file is parsed, every parameter the modification changed is written back
at its key (SI values with their unit, written with ``repr`` so that they read back exactly), the
curve of a spring with a torque-angle characteristic is scaled with its stiffness (the loader
stores the curve per unit of stiffness, so a modified vehicle scales it the same way), and the
file's own ``[modifications]`` are left out: they were written for the original values. The
result is checked by loading it again before it is handed back.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["dumps_toml", "modified_vehicle_toml"]

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else json.dumps(key, ensure_ascii=False)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a TOML basic string
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dumps_toml(data: Mapping[str, Any]) -> str:
    """TOML text of nested mappings of strings, numbers, booleans and lists.

    Parameters
    ----------
    data
        As :func:`tomllib.loads` returns it (dates are not supported).

    Examples
    --------
    >>> import tomllib
    >>> data = {"name": "car", "springs": {"c1": {"stiffness": "1 N*m/rad"}}}
    >>> tomllib.loads(dumps_toml(data)) == data
    True
    """
    lines: list[str] = []

    def table(prefix: tuple[str, ...], body: Mapping[str, Any]) -> None:
        scalars = {k: v for k, v in body.items() if not isinstance(v, Mapping)}
        tables = {k: v for k, v in body.items() if isinstance(v, Mapping)}
        if prefix and (scalars or not tables):
            lines.append("")
            lines.append("[" + ".".join(_key(p) for p in prefix) + "]")
        for k, v in scalars.items():
            lines.append(f"{_key(k)} = {_value(v)}")
        for k, v in tables.items():
            table((*prefix, k), v)

    table((), data)
    return "\n".join(lines).lstrip("\n") + "\n"


def _with_unit(value: float, unit: str) -> str | float:
    return f"{float(value)!r} {unit}" if unit else float(value)


def _scaled_curve(torques: list[Any], factor: float) -> list[str]:
    from drivetrain.units import parse_quantity

    return [f"{parse_quantity(t, 'N*m', key='torque') * factor!r} N*m" for t in torques]


def modified_vehicle_toml(original: Vehicle, modified: Vehicle, expression: str) -> str:
    """The vehicle file of ``modified``, a modification of ``original``.

    Parameters
    ----------
    original
        The vehicle as loaded (its file is the template).
    modified
        ``original`` with ``expression`` applied.
    expression
        Recorded in the header and the description.

    Raises
    ------
    ParameterError
        If the original has no file, or a changed parameter has no key of its own in the file
        (e.g. of a ``[mount]`` block).
    """
    from drivetrain.vehicles import vehicle_from_dict

    if original.path is None:
        raise ParameterError("the vehicle has no file to start from", key="vehicle",
                             value=original.name)
    data = tomllib.loads(original.path.read_text(encoding="utf-8"))
    for name, new in modified.values.items():
        old = original.values[name]
        if new == old:
            continue
        info = original.info[name]
        if info.kind == "inertia":
            data["inertias"][name]["value"] = _with_unit(float(new), info.unit)  # type: ignore[arg-type]
        elif info.kind == "stiffness":
            spring = data["springs"][name]
            if isinstance(new, tuple):
                spring["stiffness"] = [_with_unit(v, info.unit) for v in new]
            else:
                spring["stiffness"] = _with_unit(new, info.unit)
                curve = spring.get("characteristic")
                if curve is not None and "torque" in curve:
                    curve["torque"] = _scaled_curve(curve["torque"], new / old)  # type: ignore[operator]
        elif info.kind == "damping" and name.endswith(".damping"):
            data["springs"][name.removesuffix(".damping")]["damping"] = _with_unit(
                float(new), info.unit)  # type: ignore[arg-type]
        elif info.kind == "ratio":
            data["gears"][name]["ratio"] = list(new) if isinstance(new, tuple) else new
        elif info.kind in ("chassis", "tire"):
            section, key = name.split(".", 1)
            data.setdefault(section, {})[key] = _with_unit(float(new), info.unit)  # type: ignore[arg-type]
        else:
            raise ParameterError("has no key of its own in a vehicle file, so the modified "
                                 "vehicle cannot be written as one (the expression can)",
                                 key=name)
    data.pop("modifications", None)
    data["name"] = f"{original.name}-explored"
    data["title"] = f"{data.get('title', original.name)} (modified: {expression or 'none'})"
    data["description"] = (f"{str(data.get('description', '')).strip()}\n\nWritten by drivetrain "
                           f"explore: {original.name} with the modification {expression!r}.")
    text = (f"# written by drivetrain explore from {original.path.name}\n"
            f"# modification: {expression or '(none)'}\n"
            "# the file's [modifications] are left out: they were written for its original "
            "values\n" + dumps_toml(data))
    check = vehicle_from_dict(tomllib.loads(text), source="the written vehicle file")
    differs = [n for n, v in modified.values.items() if check.values.get(n) != v]
    if differs:  # a value that does not read back exactly: never write such a file
        raise ParameterError("does not read back exactly from the written file", key=differs[0])
    return text
