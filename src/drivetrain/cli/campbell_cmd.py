"""``drivetrain campbell``: eigenfrequencies against engine speed with engine orders and the
resonance speeds (paper Figure 11)."""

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
    base_vehicle,
    json_text,
    parse_formats,
    parse_gears,
    write_figure,
)

if TYPE_CHECKING:
    from drivetrain.methodology.campbell import CampbellResult


def register(app: typer.Typer) -> None:
    app.command("campbell")(campbell_command)


def campbell_command(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    gear: Annotated[list[str] | None, typer.Option(
        "--gear", "-g", help="Gear(s) to analyse, e.g. -g 1 -g 5, '1,5' or 'all'. Default: the "
                             "gears of the vehicle's use cases.")] = None,
    order: Annotated[list[float] | None, typer.Option(
        "--order", help="Extra engine order beside the firing order z/2 (repeatable), e.g. "
                        "1.5 for a three-cylinder.")] = None,
    no_firing_order: Annotated[bool, typer.Option(
        "--no-firing-order", help="Leave out the engine's firing order.")] = False,
    modify: Annotated[str | None, typer.Option("--modify", "-m", help=MODIFY_HELP)] = None,
    variant: Annotated[list[str] | None, typer.Option(
        "--variant", "-v", help="Extra variant to overlay, 'name: expression' (e.g. "
                                "'soft: c2*=0.6') or a stored name (repeatable).")] = None,
    no_stored: Annotated[bool, typer.Option(
        "--no-stored", help="Do not overlay the modifications stored in the vehicle file.")]
    = False,
    from_rpm: Annotated[float | None, typer.Option(
        "--from-rpm", help="Start of the speed range (default: idle of the vehicle file; 0 shows "
                           "the resonances passed below idle).")] = None,
    points: Annotated[int, typer.Option("--points", help="Speeds of the grid.")] = 121,
    max_frequency: Annotated[float | None, typer.Option(
        "--max-frequency", help="Upper limit of the plot [Hz] (the data keep every mode).")]
    = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write the diagram (PNG, SVG, PDF, one interactive HTML page), the crossings (CSV) "
             "and the curves (JSON) to this folder.")]
    = None,
    formats: Annotated[str, typer.Option("--format", help="Figure formats, comma separated.")]
    = "png,svg,pdf",
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Campbell diagram (paper Figure 11): eigenfrequencies of chosen gears against engine speed
    with the engine orders, the original and the modifications overlaid.

    The firing order of a four-stroke engine with z cylinders is z/2 (3 for six cylinders, 1.5
    for three). A resonance is where an order line crosses a mode, at n = 60 f / order; every
    mode is kept, the lowest (shuffle) included. Example:

    \b
    drivetrain campbell -g 1 -g 5 --order 1.5 --from-rpm 0 -o campbell
    """
    from drivetrain.methodology.campbell import campbell, engine_orders
    from drivetrain.methodology.use_cases import default_use_cases
    from drivetrain.methodology.variants import variants as make_variants

    with user_errors():
        car = base_vehicle(vehicle, modify)
        fig_formats = parse_formats(formats)
        default_gears = sorted({c.gear for c in default_use_cases(car).values()})
        gears = parse_gears(gear, car, default_gears)
        orders = engine_orders(car, order or (), firing=not no_firing_order)
        named = make_variants(car, variant, stored=not no_stored)
        result = campbell(car, gears, variants=named, orders=orders, from_rpm=from_rpm,
                          points=points)
        if out is not None:
            _write(result, out, fig_formats, max_frequency)
    if as_json:
        print_json(result.to_dict())
        return
    _print(result)
    if out is not None:
        console.print(f"written to [bold]{out}[/]")


def _print(result: CampbellResult) -> None:
    from rich.table import Table

    from drivetrain.methodology.campbell import order_name

    d = result.dataset
    speeds = result.speeds_rpm
    console.print(f"[bold]{d.attrs['vehicle']}[/]: orders "
                  f"{', '.join(order_name(o) for o in result.orders)}, "
                  f"{speeds[0]:.0f}-{speeds[-1]:.0f} rpm, {d.sizes['mode']} modes per gear",
                  highlight=False)  # highlighting numbers would split "1.5th"
    table = Table(title="resonance speeds (order x mode crossings)")
    for column in ("variant", "gear", "mode", "label", "order", "speed [rpm]", "f [Hz]",
                   "idle..max"):
        table.add_column(column, justify="left" if column in ("variant", "label") else "right")
    for row in result.crossings().itertuples():
        table.add_row(row.variant, str(row.gear), str(row.mode), row.label,
                      f"{row.order:g}", f"{row.speed_rpm:.0f}", f"{row.frequency_hz:.2f}",
                      "yes" if row.operating else "no")
    console.print(table)


def _write(result: CampbellResult, out: Path, formats: tuple[str, ...],
           max_frequency: float | None) -> None:
    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.campbell import campbell_figure
    from drivetrain.plotting.interactive import campbell_interactive
    from drivetrain.plotting.save import plotly_html

    with atomic_output_dir(out) as tmp:
        write_figure(campbell_figure(result, max_frequency=max_frequency), tmp, "campbell",
                     formats)
        pages = [plotly_html(campbell_interactive(result, gear, max_frequency),
                             f"campbell-gear{gear}", include_plotlyjs=i == 0, full_html=False)
                 for i, gear in enumerate(result.gears)]
        (tmp / "campbell.html").write_text(
            "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\">"
            "<title>Campbell diagram</title></head>\n<body>\n" + "\n".join(pages)
            + "\n</body>\n</html>\n", encoding="utf-8")
        result.crossings().to_csv(tmp / "crossings.csv", index=False, float_format="%.6g",
                                  lineterminator="\n")
        (tmp / "campbell.json").write_text(json_text(result.to_dict()), encoding="utf-8")
