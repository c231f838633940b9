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
    measurement: Annotated[Path | None, typer.Option(
        "--measurement", help="A measured tip-in (CSV with 'name [unit]' headers or MDF4; "
                              "18 km/h, 150 N*m after the tip-in): adds a section with the "
                              "model updated to it and what that changes.")] = None,
    channel: Annotated[str | None, typer.Option(
        "--channel", help="With --measurement: its channel (default: the first).")] = None,
    measurement_gear: Annotated[int, typer.Option(
        "--measurement-gear", help="With --measurement: the gear of the tip-in.")] = 1,
    variable: Annotated[str, typer.Option(
        "--variable", help="With --measurement: the simulated variable it is compared with, "
                           "e.g. acceleration or 'spring_torque[c7]'.")] = "acceleration",
    parameters: Annotated[list[str] | None, typer.Option(
        "--parameters", "-p", help="With --measurement: parameters to update (repeatable; tie "
                                   "with '+'); default the stiffest lever of the shuffle.")] =
    None,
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
        if measurement is not None:
            _check_measurement(car, measurement, channel, measurement_gear, parameters or [])
        config = StudyConfig(
            use_cases=tuple(use_case or ()), modifications=tuple(variant or ()),
            orders=tuple(order or ()), campbell_from_rpm=from_rpm, max_factor=max_factor,
            targets=parse_targets(target) if target else None,
            formats=parse_formats(formats), interactive=interactive, engine=engine,
            simulate=simulate, measurement=None if measurement is None else str(measurement),
            measurement_channel=channel, measurement_gear=measurement_gear,
            measurement_variable=variable,
            measurement_parameters=tuple("+".join(g) for g in _groups(parameters or [])))
        from drivetrain.progress import progress_display

        with progress_display(console.get()) as display:
            # figures render in a worker process while the next sections compute
            result = run_study(car, progress=display.task(), config=config,
                               renderer=FigureRenderer(config.formats))
            folder = result.write(out, progress=display.task("writing"))
    console.print(f"report written to [bold]{folder}[/] (open {folder / 'report.html'})")
    for note in result.notes:  # plain text: no markup, no highlighting that splits "1.5th"
        console.print(f"  {note}", markup=False, highlight=False)


def _groups(entries: list[str]) -> list[tuple[str, ...]]:
    from drivetrain.cli.calibrate_cmd import parameter_groups

    return parameter_groups(entries)


def _check_measurement(car, path: Path, channel: str | None, gear: int,
                       parameters: list[str]) -> None:
    """The measurement's flags, before the study runs (exit 2, one line)."""
    from drivetrain.cli._common import check_gear_flag
    from drivetrain.errors import ParameterError
    from drivetrain.io.measurements import load_measurement

    check_gear_flag(car, gear, "--measurement-gear")
    channels = load_measurement(path)
    if channel is not None and channel not in channels:
        raise ParameterError(f"no channel '{channel}' in {path}; channels are "
                             f"{', '.join(channels)}", key="--channel", value=channel)
    for group in _groups(parameters):
        for name in group:
            if name.split("[")[0] not in car.info:
                raise ParameterError(f"unknown parameter; known: {', '.join(car.parameter_names)}",
                                     key="-p", value=name)
