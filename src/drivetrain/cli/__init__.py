"""Command-line interface: a thin layer over the Python API.

Each command group lives in its own module with a ``register(app)`` function; the modules are
listed in :data:`COMMAND_MODULES`. Commands parse arguments, call the API and render the result;
they hold no numerics. Start-up imports typer and the standard library only: a command imports
what it uses (numpy, xarray, rich, the pint registry) when it runs, so ``drivetrain --help``
answers at once.
"""

from __future__ import annotations

import importlib
import signal
import sys
from typing import Any

import typer
from typer.core import TyperGroup

COMMAND_MODULES: tuple[str, ...] = (
    "drivetrain.cli.modal_cmd",
    "drivetrain.cli.study_cmd",
    "drivetrain.cli.calibrate_cmd",
    "drivetrain.cli.sensitivity_cmd",
    "drivetrain.cli.measures_cmd",
    "drivetrain.cli.campbell_cmd",
    "drivetrain.cli.simulate_cmd",
    "drivetrain.cli.engine_cmd",
    "drivetrain.cli.verify_cmd",
    "drivetrain.cli.response_cmd",
    "drivetrain.cli.sweep_cmd",
    "drivetrain.cli.orders_cmd",
    "drivetrain.cli.identify_cmd",
    "drivetrain.cli.export_cmd",
    "drivetrain.cli.explore_cmd",
)


# click's UsageError and NoArgsIsHelpError as typer raises them: typer >= 0.25 carries its own copy
# of click (typer._click), older versions use click; typer.BadParameter derives from either
UsageError: type[Exception] = next(c for c in typer.BadParameter.__mro__
                                   if c.__name__ == "UsageError")
_NoArgsIsHelp: tuple[type, ...] = tuple(
    c for c in [getattr(sys.modules[UsageError.__module__], "NoArgsIsHelpError", None)]
    if c is not None)


class OneLineUsageError(UsageError):  # type: ignore[misc,valid-type]
    """A usage error (unknown option or command, missing argument, bad choice) shown as one
    line, ``error: COMMAND: MESSAGE; see 'COMMAND --help'``, exit code 2, like every other
    input error (click prints the usage, a hint and the message on three lines)."""

    def show(self, file: Any = None) -> None:
        from drivetrain.cli._common import print_error

        where = self.ctx.command_path if self.ctx is not None else "drivetrain"
        message = " ".join(self.format_message().split()).rstrip(".")
        print_error(f"{where}: {message}; see '{where} --help'")


def _one_line(exc: Any) -> Any:
    if isinstance(exc, (OneLineUsageError, *_NoArgsIsHelp)):
        return exc  # the help text of a bare group stays the help text
    return OneLineUsageError(exc.format_message(), exc.ctx)


class OneLineGroup(TyperGroup):
    """The root group: every usage error below it becomes a :class:`OneLineUsageError`."""

    def make_context(self, info_name: str | None, args: list[str], parent: Any = None,
                     **extra: Any) -> Any:
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except UsageError as exc:
            raise _one_line(exc) from None

    def invoke(self, ctx: Any) -> Any:
        try:
            return super().invoke(ctx)
        except UsageError as exc:
            raise _one_line(exc) from None


__all__ = ["app", "main"]

app = typer.Typer(
    name="drivetrain",
    cls=OneLineGroup,
    help="Vehicle drivetrain oscillation analysis: shuffle versus cyclic irregularity.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[s]" is a unit, not markup
)

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(app)


class Interrupted(BaseException):
    """Ctrl-C: raised by the SIGINT handler of :func:`main` (click would swallow a
    KeyboardInterrupt into "Aborted!" and exit code 1)."""


def _on_sigint(signum: int, frame: Any) -> None:
    raise Interrupted


def main() -> None:
    """Entry point of the ``drivetrain`` console script (and ``python -m drivetrain``).

    Ctrl-C ends with one line and exit code 130; output folders are assembled in temporary
    folders, so an interrupted run leaves nothing half-written.
    """
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        app(prog_name="drivetrain")
    except Interrupted:
        from drivetrain.io.atomic import written_paths

        done = written_paths()
        what = ("nothing written" if not done else
                "written before: " + ", ".join(str(p) for p in done))
        sys.stderr.write(f"interrupted, {what}\n")
        sys.exit(130)
    finally:
        signal.signal(signal.SIGINT, previous)
