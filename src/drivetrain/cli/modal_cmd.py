"""``drivetrain modal``: eigenfrequencies, modal mass and stiffness, labels and sensitivities."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    check_gear_flag,
    console,
    print_json,
    user_errors,
    vehicle_from_cli,
)

if TYPE_CHECKING:
    from drivetrain.modal import ModalResult


def register(app: typer.Typer) -> None:
    app.command("modal")(modal)


def modal(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g", help="Engaged gear (1-based).")] = 1,
    modify: Annotated[str | None, typer.Option(
        "--modify", "-m",
        help="Modification expression applied left to right, e.g. 'c2*=0.5, c7*=2, c8=c7', or "
             "the name of a modification stored in the vehicle file (e.g. mod1).")] = None,
    full: Annotated[bool, typer.Option(
        "--full", help="Analyse the full undamped network (rims free) instead of the simplified "
                       "chain of paper §4.1.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
) -> None:
    """Modal analysis of the simplified drivetrain chain (paper §4.1-4.2, eq. (8)-(21)).

    Prints the eigenfrequencies, modal inertia and stiffness (eq. (11)-(12)), mode labels and the
    sensitivity coefficients phi (stiffnesses, eq. (20)) and kappa (inertias, eq. (21)).
    Examples:

    \b
    drivetrain modal reference-6cyl --gear 5 --modify "c2*=0.5, c7*=2, c8=c7"
    drivetrain modal --gear 1 --json
    """
    from drivetrain.modal import modal_analysis

    with user_errors():
        car = vehicle_from_cli(vehicle, modify)
        check_gear_flag(car, gear)
        result = modal_analysis(car, gear, simplified=not full)
    if as_json:
        print_json(result.to_dict())
        return
    _print_tables(result, car.titles())


def _print_tables(result: ModalResult, titles: dict[str, str]) -> None:
    from rich.table import Table

    attrs = result.dataset.attrs
    mods = f", modified: {attrs['modifications']}" if attrs.get("modifications") else ""
    head = Table(title=f"{attrs.get('vehicle', '')}, gear {attrs.get('gear', '')}: "
                       f"{attrs.get('model', '')}{mods}")
    for column in ("mode", "frequency [Hz]", "modal inertia [kg m^2]",
                   "modal stiffness [N m/rad]", "label"):
        head.add_column(column, justify="right" if column != "label" else "left")
    d = result.dataset
    for i, f in enumerate(result.frequencies_hz):
        head.add_row(str(i + 1), f"{f:.3f}", f"{float(d['modal_mass'][i]):.4g}",
                     f"{float(d['modal_stiffness'][i]):.4g}", result.labels[i])
    console.print(head)
    for name, values, rows in (("phi (stiffness sensitivity, eq. 20)", result.phi,
                                d["spring"].values),
                               ("kappa (inertia sensitivity, eq. 21)", result.kappa,
                                d["inertia"].values)):
        table = Table(title=name)
        table.add_column("element")
        table.add_column("title")
        for i in range(values.shape[1]):
            table.add_column(f"mode {i + 1}", justify="right")
        for row, element in enumerate(rows):
            table.add_row(str(element), titles.get(str(element), ""),
                          *(f"{v:.3f}" for v in values[row]))
        console.print(table)
