"""Option parsing and output helpers shared by the methodology commands (sensitivity, measures,
campbell, study)."""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivetrain.cli._common import check_gear_flag, flag_errors, flag_quantity
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = [
    "MODIFY_HELP",
    "USE_CASE_HELP",
    "base_vehicle",
    "check_use_case_flags",
    "json_text",
    "parse_formats",
    "parse_gears",
    "parse_groups",
    "parse_targets",
    "write_figure",
]

USE_CASE_HELP = ("Use case 'name=gear:mode:objective' (mode by number or by a label that only "
                 "one mode of that gear has, objective raise or lower), e.g. "
                 "'shuffle=1:1:raise', 'boom=6:2:lower', or the name of a stored one; "
                 "repeatable. Default: the vehicle file's use cases.")

MODIFY_HELP = ("Analyse the vehicle with this modification applied: an expression such as "
               "'c2*=0.5, c7*=2, c8=c7', a named one 'mod3: c2*=0.6' or a stored name (mod1).")


def base_vehicle(name: str, modify: str | None) -> Vehicle:
    """Load a vehicle and apply an optional (possibly named) modification."""
    from drivetrain.methodology.variants import parse_named_modification
    from drivetrain.vehicles import load_vehicle

    vehicle = load_vehicle(name)
    if modify:
        vehicle = vehicle.modify(parse_named_modification(vehicle, modify)[1])
    return vehicle


def check_use_case_flags(vehicle: Vehicle, texts: Sequence[str] | None) -> None:
    """The gears of ``--use-case`` specs exist (an error names the flag, not the vehicle file).

    Stored names (no ``=``) are resolved by the analysis itself.
    """
    from drivetrain.methodology.use_cases import parse_use_case

    for text in texts or ():
        if "=" not in text:
            continue
        with flag_errors("--use-case", text):
            case = parse_use_case(text)
        check_gear_flag(vehicle, case.gear, flag=f"--use-case {case.name}")


_TARGET = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.+?)\s*$")


def parse_targets(texts: Sequence[str] | None) -> dict[str, float]:
    """``["shuffle=2.8 Hz", "cyclic_irregularity=15.5Hz"]`` -> use case -> frequency [Hz]."""
    out: dict[str, float] = {}
    for text in texts or []:
        match = _TARGET.match(text)
        if match is None:
            raise ParameterError("cannot read the target; expected '<use case>=<frequency>', "
                                 "e.g. 'shuffle=2.8 Hz'", key="--target", value=text)
        name, value = match.groups()
        out[name] = flag_quantity(value, "Hz", f"--target {name}", bare="Hz", positive=True)
    return out


def parse_groups(text: str | None) -> list[str] | None:
    """``"c7+c8, c2"`` -> ``["c7+c8", "c2"]`` (tied members joined by '+')."""
    if text is None:
        return None
    groups = [part.strip() for part in text.split(",") if part.strip()]
    if not groups:
        raise ParameterError("no parameters given", key="--pair", value=text,
                             expected="e.g. 'c7+c8, c2'")
    return groups


def parse_gears(texts: Sequence[str] | None, vehicle: Vehicle,
                default: Sequence[int]) -> list[int]:
    """Gear options: numbers or ``all``; checked against the vehicle."""
    if not texts:
        return list(default)
    gears: list[int] = []
    for text in texts:
        for part in str(text).split(","):
            part = part.strip().lower()
            if part == "all":
                gears += [g for g in range(1, vehicle.n_gears + 1) if g not in gears]
                continue
            if not part.isdigit():
                raise ParameterError("a gear is a number or 'all'", key="--gear", value=part)
            gear = check_gear_flag(vehicle, int(part), "--gear")
            if gear not in gears:
                gears.append(gear)
    return gears


def parse_formats(text: str) -> tuple[str, ...]:
    """``"png,svg,pdf"`` -> the figure formats (checked)."""
    from drivetrain.plotting.save import FORMATS

    formats = tuple(f.strip().lower() for f in text.split(",") if f.strip())
    for fmt in formats:
        if fmt not in FORMATS:
            raise ParameterError("unknown figure format", key="--format", value=fmt,
                                 expected=", ".join(FORMATS))
    return formats


def write_figure(fig: Any, folder: Path, stem: str, formats: Sequence[str]) -> None:
    """Write a matplotlib figure in every format (deterministic bytes)."""
    from drivetrain.plotting.save import save_figure

    save_figure(fig, folder / stem, formats)


def json_text(data: Any) -> str:
    """Deterministic JSON text (numpy values converted)."""

    def default(value: Any) -> Any:
        if hasattr(value, "tolist"):
            return value.tolist()
        return str(value)

    return json.dumps(data, indent=2, default=default) + "\n"
