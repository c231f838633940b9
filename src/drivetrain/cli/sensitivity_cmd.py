"""``drivetrain sensitivity``: the sensitivity coefficients of the use cases side by side
(paper Figures 7-10) and the conflict map."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    check_out_dir,
    console,
    print_json,
    user_errors,
)
from drivetrain.cli._methodology import (
    MODIFY_HELP,
    USE_CASE_HELP,
    base_vehicle,
    check_use_case_flags,
    json_text,
    parse_formats,
    write_figure,
)

if TYPE_CHECKING:
    from drivetrain.methodology.sensitivities import UseCaseSensitivities


def register(app: typer.Typer) -> None:
    app.command("sensitivity")(sensitivity)


def sensitivity(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    use_case: Annotated[list[str] | None, typer.Option("--use-case", "-u", help=USE_CASE_HELP)]
    = None,
    modify: Annotated[str | None, typer.Option("--modify", "-m", help=MODIFY_HELP)] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write the figures (bars of kappa and phi, conflict map; PNG, SVG, PDF and one "
             "interactive HTML page) and the data (CSV, JSON) to this folder.")] = None,
    formats: Annotated[str, typer.Option("--format", help="Figure formats, comma separated.")]
    = "png,svg,pdf",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Sensitivity coefficients of the use cases (paper §4.2-4.3, Figures 7-10).

    For each use case (gear, mode, objective; by default shuffle = 1st gear, mode 1, raise and
    cyclic irregularity = 5th gear, mode 2, lower) the inertia coefficients kappa (eq. 21) and
    the stiffness coefficients phi (eq. 20) of every element, side by side, so that a parameter
    high for one use case and low for the other stands out. gain = sign(objective) d ln f/d ln p
    is the relative improvement per relative increase. Example:

    \b
    drivetrain sensitivity -u "shuffle=1:1:raise" -u "boom=6:2:lower" -o figures
    """
    from drivetrain.methodology.sensitivities import use_case_sensitivities

    with user_errors():
        car = base_vehicle(vehicle, modify)
        check_use_case_flags(car, use_case)
        fig_formats = parse_formats(formats)
        sens = use_case_sensitivities(car, use_case)
        if out is not None:
            _write(sens, out, fig_formats)
    if as_json:
        print_json(sens.to_dict())
        return
    _print(sens)
    if out is not None:
        console.print(f"written to [bold]{out}[/]")


def _print(sens: UseCaseSensitivities) -> None:
    from rich.table import Table

    for case in sens.use_cases:
        console.print(f"[bold]{case.describe()}[/]")
    d = sens.dataset
    for kind, title in (("inertia", "kappa (inertias, eq. 21)"),
                        ("stiffness", "phi (stiffnesses, eq. 20)")):
        table = Table(title=title)
        table.add_column("element")
        table.add_column("title")
        for case in sens.use_cases:
            table.add_column(case.name, justify="right")
        for name in sens.elements_of(kind):
            j = sens.elements.index(name)
            table.add_row(name, str(d["title"].values[j]),
                          *(f"{float(d['coefficient'].values[i, j]):.3f}"
                            for i in range(len(sens.use_cases))))
        console.print(table)


def _write(sens: UseCaseSensitivities, out: Path, formats: tuple[str, ...]) -> None:
    from drivetrain.io import atomic_output_dir
    from drivetrain.methodology.groups import make_groups
    from drivetrain.plotting.conflict import conflict_map
    from drivetrain.plotting.interactive import (
        conflict_map_interactive,
        sensitivity_bars_interactive,
    )
    from drivetrain.plotting.save import plotly_html
    from drivetrain.plotting.sensitivity import sensitivity_bars

    groups = make_groups(sens.vehicle, sens.elements)
    with atomic_output_dir(out) as tmp:
        pages: list[str] = []
        for kind in ("inertia", "stiffness"):
            write_figure(sensitivity_bars(sens, kind), tmp, f"sensitivity-{kind}", formats)
            pages.append(plotly_html(sensitivity_bars_interactive(sens, kind),
                                     f"sensitivity-{kind}", include_plotlyjs=not pages,
                                     full_html=False))
        if len(sens.use_cases) >= 2:
            write_figure(conflict_map(sens, groups), tmp, "conflict-map", formats)
            pages.append(plotly_html(conflict_map_interactive(sens, groups), "conflict-map",
                                     include_plotlyjs=False, full_html=False))
        (tmp / "sensitivity.html").write_text(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\">"
            "<title>Sensitivities</title></head>\n<body>\n" + "\n".join(pages)
            + "\n</body>\n</html>\n", encoding="utf-8")
        sens.table().to_csv(tmp / "sensitivities.csv", index=False, float_format="%.6g",
                            lineterminator="\n")
        (tmp / "sensitivities.json").write_text(json_text(sens.to_dict()), encoding="utf-8")
