"""``drivetrain study``: the whole method of paper §4 on one vehicle, written as a report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    check_out_dir,
    console,
    user_errors,
    vehicle_from_cli,
)
from drivetrain.cli._methodology import (
    USE_CASE_HELP,
    check_use_case_flags,
    parse_formats,
    parse_targets,
)


def register(app: typer.Typer) -> None:
    app.command("study")(study)


def study(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    out: Annotated[Path, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Report folder; an earlier report there is replaced, other files are kept.")] =
    Path("report"),
    use_case: Annotated[list[str] | None, typer.Option("--use-case", "-u", help=USE_CASE_HELP)]
    = None,
    variant: Annotated[list[str] | None, typer.Option(
        "--variant", "-v", help="Extra modification to study beside the stored ones, "
                                "'name: expression' (repeatable).")] = None,
    order: Annotated[list[float] | None, typer.Option(
        "--order", help="Extra engine order for the Campbell diagram (repeatable); the paper's "
                        "vehicle adds 1.5 (its three-cylinder derivative).")] = None,
    target: Annotated[list[str] | None, typer.Option(
        "--target", "-t", help="Target frequency for the 'how much' of the ranked pairs, e.g. "
                               "'shuffle=2.8 Hz' (repeatable; default for the paper's vehicle: "
                               "its mod1 values).")] = None,
    from_rpm: Annotated[float, typer.Option(
        "--from-rpm", help="Start of the Campbell speed range [rpm].")] = 0.0,
    max_factor: Annotated[float, typer.Option(
        "--max-factor", help="Admissible factors 1/F..F for trade-offs and Pareto fronts.")]
    = 4.0,
    formats: Annotated[str, typer.Option("--format", help="Figure formats, comma separated.")]
    = "png,svg,pdf",
    interactive: Annotated[bool, typer.Option(
        "--interactive/--no-interactive", help="Also write interactive.html (plotly, inlined, "
                                               "about 5 MB).")] = True,
    engine: Annotated[str | None, typer.Option(
        "--engine", help="Engine model for the time simulations of §4.5 (built-in name such as "
                         "three-cylinder or six-cylinder, or a TOML file); default for the "
                         "paper's vehicle: three-cylinder.")] = None,
    simulate: Annotated[bool, typer.Option(
        "--simulate/--no-simulate", help="Run the time simulations of §4.5 (tip-in shuffle, "
                                         "cyclic irregularity at 1000 rpm).")] = True,
    force: ForceOpt = False,
) -> None:
    """Run the methodology of the paper (§4) and write one report folder.

    Eigenfrequencies of every gear; sensitivities of the use cases (Figures 7-10 side by side)
    and the conflict map; the stored modifications with the exact re-solve and the first-order
    estimate of eq. (19); ranked palliation measures; how much to change to reach target
    frequencies, the best trade-off and the Pareto front; the Campbell diagram (Figure 11) with
    resonance speeds; the verification by time simulation with the thermodynamic engine (§4.5:
    tip-in shuffle, cyclic irregularity at 1000 rpm); for the reference vehicle the paper's
    values beside ours. Output:
    report.html (self-contained: figures embedded, opens offline), interactive.html, the
    figures as PNG/SVG/PDF, the tables as CSV, summary.md and study.json. Running it twice gives
    the same files. Example:

    \b
    drivetrain study reference-6cyl --out report
    """

    from drivetrain.report.context import StudyConfig
    from drivetrain.report.render import FigureRenderer
    from drivetrain.report.study import run_study

    with user_errors():
        car = vehicle_from_cli(vehicle)
        check_use_case_flags(car, use_case)
        config = StudyConfig(
            use_cases=tuple(use_case or ()), modifications=tuple(variant or ()),
            orders=tuple(order or ()), campbell_from_rpm=from_rpm, max_factor=max_factor,
            targets=parse_targets(target) if target else None,
            formats=parse_formats(formats), interactive=interactive, engine=engine,
            simulate=simulate)
        from drivetrain.progress import progress_display

        with progress_display(console.get()) as display:
            # figures render in a worker process while the next sections compute
            result = run_study(car, progress=display.task(), config=config,
                               renderer=FigureRenderer(config.formats))
            folder = result.write(out, progress=display.task("writing"))
    console.print(f"report written to [bold]{folder}[/] (open {folder / 'report.html'})")
    for note in result.notes:  # plain text: no markup, no highlighting that splits "1.5th"
        console.print(f"  {note}", markup=False, highlight=False)
