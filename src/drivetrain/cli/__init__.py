"""Command-line interface: a thin layer over the Python API.

Each command group lives in its own module with a ``register(app)`` function; the modules are
listed in :data:`COMMAND_MODULES`. Commands parse arguments, call the API and render the result;
they hold no numerics.
"""

from __future__ import annotations

import importlib

import typer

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
)

app = typer.Typer(
    name="drivetrain",
    help="Vehicle drivetrain oscillation analysis: shuffle versus cyclic irregularity.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts are plain: "[s]" is a unit, not markup
)

for _name in COMMAND_MODULES:
    importlib.import_module(_name).register(app)


def main() -> None:
    """Entry point of the ``drivetrain`` console script."""
    app()
