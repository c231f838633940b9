"""Shared helpers of the command-line interface: inputs, flags, output paths and errors.

This module is imported at start-up, so it imports only typer and the standard library (and the
package's own light modules): rich, numpy and everything heavier are imported when a command
runs (``drivetrain --help`` must stay fast).
"""

from __future__ import annotations

import contextlib
import json
import math
import re
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from drivetrain.errors import DrivetrainError, ParameterError

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

DEFAULT_VEHICLE = "reference-6cyl"


class _LazyConsole:
    """A :class:`rich.console.Console` created on first use (rich is not imported at start)."""

    def __init__(self, stderr: bool = False) -> None:
        self._stderr = stderr
        self._console: Any = None

    def get(self) -> Any:
        """The real console (for rich objects that take one, e.g. ``Progress``)."""
        if self._console is None:
            from rich.console import Console

            self._console = Console(stderr=self._stderr)
        return self._console

    def __getattr__(self, name: str) -> Any:
        return getattr(self.get(), name)


console: Any = _LazyConsole()
err_console: Any = _LazyConsole(stderr=True)


def print_error(text: str) -> None:
    """One line ``error: ...`` on standard error (plain text: brackets stay brackets)."""
    from rich.text import Text

    message = Text("error: ", style="bold red")
    message.append(text)
    err_console.print(message, highlight=False, soft_wrap=True)


@contextlib.contextmanager
def user_errors() -> Iterator[None]:
    """Turn the package's input errors into a one-line message and exit code 2."""
    try:
        yield
    except DrivetrainError as exc:
        print_error(str(exc))
        raise typer.Exit(code=2) from None


# -- flags -----------------------------------------------------------------------------------

_NUMBER = re.compile(r"^\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*$")


def flag_quantity(text: str, unit: str, flag: str, *, bare: str | None = None,
                  positive: bool = False) -> float:
    """A quantity typed on the command line, in SI ``unit``.

    ``bare`` is the documented unit of a bare number (``--step 150`` means 150 N*m); without it a
    bare number is refused for a dimensional quantity. Errors name the flag.
    """
    from drivetrain.units import parse_quantity

    if bare is not None and _NUMBER.match(text):
        text = f"{text.strip()} {bare}"
    return parse_quantity(text, unit, key=flag, positive=positive)


def flag_interval(text: str | None, flag: str, unit: str, example: str, *,
                  names: tuple[str, str] = ("START", "END"),
                  nonnegative: bool = False) -> tuple[float, float] | None:
    """``"LO:HI"`` of ``flag`` as two finite floats with ``LO < HI`` (and ``LO >= 0`` when
    ``nonnegative``); ``None`` for no flag. A malformed text or order is a
    :class:`~drivetrain.errors.ParameterError` naming the flag."""
    if text is None:
        return None
    lo_name, hi_name = names
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise ParameterError(f"write it as {lo_name}:{hi_name}", key=flag, value=text,
                             expected=f"{unit}, e.g. {example}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi or (nonnegative and lo < 0):
        rule = f"0 <= {lo_name} < {hi_name}" if nonnegative else f"{lo_name} < {hi_name}"
        raise ParameterError(f"needs {rule}", key=flag, value=text, expected=unit)
    return lo, hi


@contextlib.contextmanager
def flag_errors(flag: str, value: object) -> Iterator[None]:
    """Attribute an input error raised while using a flag's value to the flag.

    The API names its own argument (``key 'gear'``) and the vehicle file it checked against; on
    the command line the user typed a flag, so the message names the flag and its value instead
    (the file was not wrong).
    """
    try:
        yield
    except ParameterError as exc:
        reason = exc.reason
        if exc.key not in (None, "gear", flag) and not str(exc.key).startswith("use case"):
            reason = f"'{exc.key}': {reason}"
        raise ParameterError(reason, key=flag, value=value, expected=exc.expected) from None


@contextlib.contextmanager
def as_flags(flags: Mapping[str, tuple[str, object]]) -> Iterator[None]:
    """Name the flags the user typed, not the API's arguments.

    An input error the API raises about its argument ``key`` (without a file: an error in a
    file the flag named keeps the file and its key) is re-raised naming ``flags[key] = (flag,
    value as typed)``; a typed value of ``None`` keeps the API's value.
    """
    try:
        yield
    except ParameterError as exc:
        hit = flags.get(str(exc.key)) if exc.source is None else None
        if hit is None:
            raise
        flag, value = hit
        raise ParameterError(exc.reason, key=flag, value=exc.value if value is None else value,
                             expected=exc.expected) from None


def check_gear_flag(vehicle: Vehicle, gear: int, flag: str = "--gear",
                    value: object = None) -> int:
    """``gear`` exists in ``vehicle``, else an error naming the flag (and its ``value``)."""
    if not 1 <= gear <= vehicle.n_gears:
        raise ParameterError(f"gear {gear} does not exist: {vehicle.name} has gears "
                             f"1..{vehicle.n_gears}", key=flag,
                             value=gear if value is None else value)
    return gear


# -- output paths ----------------------------------------------------------------------------

FORCE_HELP = ("Write into an existing folder that drivetrain did not make (or replace an "
              "existing file): only the files this command writes are replaced, all others "
              "are kept.")

ForceOpt = Annotated[bool, typer.Option("--force", is_eager=True, help=FORCE_HELP)]


def _command_name(ctx: typer.Context) -> str:
    return ctx.command_path.removeprefix(ctx.find_root().info_name or "").strip() or "drivetrain"


def check_out_dir(ctx: typer.Context, value: Path | None) -> Path | None:
    """Option callback of every ``--out DIR``: checks the folder before any computation.

    Refuses (exit 2, one line) a file, a non-empty folder that drivetrain did not write (unless
    ``--force``), the current, home or root folder, a parent of the current folder or of a git
    checkout, unwritable places and ``/proc``, and a folder another run is writing (its lock);
    records the decision for the write at the end.
    """
    if value is None or ctx.resilient_parsing:
        return value
    from drivetrain.io.atomic import grant_output
    from drivetrain.io.outputs import check_output_dir, lock_output_dir, remove_stale_temporaries

    force = bool(ctx.params.get("force", False))
    with user_errors():
        check_output_dir(value, force=force)
        lock_output_dir(value, command=_command_name(ctx))  # until this process ends
    remove_stale_temporaries(value)  # leftovers of a killed run into the same place
    grant_output(value, force=force, command=_command_name(ctx))
    return value


def check_out_file(ctx: typer.Context, value: Path | None) -> Path | None:
    """Option callback of an ``--out FILE``: refuses folders, existing files (unless
    ``--force``) and the places :func:`check_out_dir` refuses."""
    if value is None or ctx.resilient_parsing:
        return value
    from drivetrain.io.outputs import check_output_file

    with user_errors():
        check_output_file(value, force=bool(ctx.params.get("force", False)))
    return value


# -- inputs ----------------------------------------------------------------------------------

def vehicle_from_cli(name: str, modify: str | None = None) -> Vehicle:
    """Load a built-in vehicle or a TOML file and apply an optional modification."""
    from drivetrain.vehicles import load_vehicle

    vehicle = load_vehicle(name)
    if modify:
        vehicle = vehicle.modify(modify)
    return vehicle


def print_json(data: Any) -> None:
    """Print one JSON object on standard output (no rich markup, no wrapping)."""
    sys.stdout.write(json.dumps(data, indent=2, sort_keys=False, default=_default) + "\n")


def _default(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)
