"""``drivetrain calibrate``: fit parameters to target (measured) eigenfrequencies."""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    check_gear_flag,
    check_out_dir,
    console,
    flag_quantity,
    print_json,
    user_errors,
    vehicle_from_cli,
)
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.sensitivity.fitting import FitResult, FrequencyTarget

_TARGET = re.compile(r"^\s*gear\s*=\s*(\d+)\s*,\s*mode\s*=\s*([^,]+?)\s*,\s*(?:f|frequency)\s*=\s*"
                     r"([^,]+?)\s*(?:,\s*(?:mod|modification)\s*=\s*(.+?))?\s*$")


def register(app: typer.Typer) -> None:
    app.command("calibrate")(calibrate_command)


def parameter_groups(entries: list[str]) -> list[tuple[str, ...]]:
    """``["c2, c7+c8", "j3"]`` -> ``[("c2",), ("c7", "c8"), ("j3",)]``."""
    return [tuple(p.strip() for p in entry.split("+"))
            for text in entries for entry in text.split(",") if entry.strip()]


def parse_target(text: str) -> FrequencyTarget:
    """``"gear=1, mode=1, f=2.5 Hz[, mod=mod1]"`` -> :class:`FrequencyTarget`."""
    match = _TARGET.match(text)
    if match is None:
        raise ParameterError("cannot read the target; expected "
                             "'gear=<n>, mode=<n or label>, f=<frequency> [, mod=<modification>]'",
                             key="--target", value=text)
    from drivetrain.sensitivity.fitting import FrequencyTarget

    gear, mode, frequency, modification = match.groups()
    return FrequencyTarget(
        gear=int(gear), mode=int(mode) if mode.isdigit() else mode,
        frequency_hz=flag_quantity(frequency, "Hz", "--target", bare="Hz", positive=True),
        modification=modification)


def calibrate_command(
    spec: Annotated[str | None, typer.Option(
        "--spec", help="Calibration spec: a built-in name (reference-6cyl) or a TOML file with "
                       "priors, parameter groups with bounds and targets.")] = None,
    vehicle: Annotated[str, typer.Option(
        "--vehicle", help="Vehicle (built-in name or TOML) when no spec is given.")] =
    DEFAULT_VEHICLE,
    target: Annotated[list[str] | None, typer.Option(
        "--target", "-t", help="Target eigenfrequency 'gear=1, mode=1, f=2.5 Hz[, mod=mod1]' "
                               "(repeatable), when no spec is given.")] = None,
    parameters: Annotated[list[str] | None, typer.Option(
        "--parameters", "-p", help="Parameters to fit (repeatable, or comma separated); tie "
                                   "with '+', e.g. -p c2 -p 'c7+c8' or 'c2, c7+c8, j3'.")] = None,
    measurement: Annotated[Path | None, typer.Option(
        "--measurement", help="Fit in the time domain to this measured tip-in (CSV with "
                              "'name [unit]' headers and a time column, or MDF4).")] = None,
    channel: Annotated[str | None, typer.Option(
        "--channel", help="With --measurement: the measured channel.")] = None,
    gear: Annotated[int, typer.Option("--gear", "-g", help="With --measurement: the gear of the "
                                                           "tip-in.")] = 1,
    step: Annotated[str | None, typer.Option(
        "--step", help="With --measurement: engine torque after the tip-in (a bare number is "
                       "N*m); default 150 N*m.")] = None,
    torque: Annotated[Path | None, typer.Option(
        "--torque", help="With --measurement: the engine torque trace instead of --step.")] =
    None,
    speed: Annotated[str | None, typer.Option(
        "--speed", help="With --measurement: vehicle speed before the tip-in (a bare number is "
                        "km/h); default 18 km/h.")] = None,
    t_tip: Annotated[float, typer.Option(
        "--t-tip", help="With --measurement: tip-in time of the simulation [s] (the "
                        "measurement is aligned to it).")] = 0.5,
    variable: Annotated[str, typer.Option(
        "--variable", help="With --measurement: the simulated variable, e.g. acceleration or "
                           "'spring_torque[c7]'.")] = "acceleration",
    window: Annotated[str | None, typer.Option(
        "--window", help="With --measurement: START:END of the fit in measured time [s] "
                         "(default: the record).")] = None,
    max_factor: Annotated[float, typer.Option(
        "--max-factor", help="With --measurement: bounds, each factor within 1/F..F.")] = 4.0,
    modes: Annotated[Path | None, typer.Option(
        "--modes", help="With --measurement: identified modes (the JSON of 'drivetrain "
                        "identify --json' or its identification.json) whose frequency and "
                        "damping the linearised model should match too.")] = None,
    modes_only: Annotated[bool, typer.Option(
        "--modes-only", help="With --modes: fit the modes alone, not the time signal.")] =
    False,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write fit.csv, fit.json, fitted-values.toml and the figure fit (PNG, SVG, PDF) to "
             "this folder.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Model updating: fit stiffnesses and inertias, within bounds, to target eigenfrequencies.

    Exit code 0 when every target is reached within the tolerance, 1 when the fit ran but
    missed (e.g. a bound stopped it), 2 on bad input.

    Without options it reproduces the fitted values of the built-in reference vehicle from its
    spec (the paper's six published frequencies). With --target and --parameters it fits any
    vehicle to measured frequencies, e.g.:

    \b
    drivetrain calibrate --vehicle my-car.toml -t "gear=1, mode=1, f=3.1 Hz" -p "c7+c8"

    With --measurement it fits the chosen factors (stiffnesses, inertias, dampings, tire and
    chassis values) so that the simulated tip-in matches a measured channel in the time domain,
    with 95 % intervals, correlations and a warning when two cannot be told apart (exit code 1
    when the optimiser fails), e.g.:

    \b
    drivetrain calibrate --measurement tipin.csv --channel acceleration -p c7+c8 --window 0.9:1.6
    """
    if measurement is not None:
        from drivetrain.cli.calibrate_measured import calibrate_measured

        with user_errors():
            if spec is not None or target:
                raise ParameterError("fits either to a measurement or to targets: give "
                                     "--measurement without --spec and --target",
                                     key="--measurement", value=str(measurement))
        calibrate_measured(vehicle=vehicle, measurement=measurement, channel=channel, gear=gear,
                           parameters=parameters, step=step, torque=torque, speed=speed,
                           t_tip=t_tip, variable=variable, window=window,
                           max_factor=max_factor, modes=modes, modes_only=modes_only,
                           out=out, as_json=as_json)
        return
    from drivetrain.sensitivity.fitting import calibrate
    from drivetrain.sensitivity.spec import load_calibration_spec, run_calibration

    with user_errors():
        if spec is None and not target:
            spec = DEFAULT_VEHICLE
        if spec is not None:
            result = run_calibration(load_calibration_spec(spec))
        else:
            if not parameters:
                raise ParameterError("--parameters is needed with --target", key="--parameters")
            groups = parameter_groups(parameters)
            car = vehicle_from_cli(vehicle)
            targets = [parse_target(t) for t in target or []]
            for text, goal in zip(target or [], targets, strict=True):
                check_gear_flag(car, goal.gear, "--target", text)
            result = calibrate(car, targets, groups)
        if out is not None:
            _write(result, out)
    if as_json:
        print_json(result.to_dict())
    else:
        _print(result)
        if out is not None:
            console.print(f"written to [bold]{out}[/]")
    if not result.success:
        raise typer.Exit(code=1)  # the fit ran, but the targets were not reached


def _print(result: FitResult) -> None:
    from rich.table import Table

    d = result.dataset
    status = "[green]converged[/]" if result.success else "[red]not within tolerance[/]"
    console.print(f"{d.attrs['kind']}: {status}, max error {result.max_error_hz:.3g} Hz")
    table = Table(title="targets")
    for column in ("target", "wanted [Hz]", "start [Hz]", "achieved [Hz]"):
        table.add_column(column)
    for n, t, s, a in zip(d["target_name"].values, d["target"].values, d["start"].values,
                          d["achieved"].values, strict=True):
        table.add_row(str(n), f"{t:.3f}", f"{s:.3f}", f"{a:.4f}")
    console.print(table)
    table = Table(title="parameters")
    for column in ("parameter", "start", "fitted", "factor"):
        table.add_column(column)
    for p, o, n, f in zip(d["parameter"].values, d["old"].values, d["new"].values,
                          d["factor"].values, strict=True):
        table.add_row(str(p), f"{o:.5g}", f"{n:.5g}", f"{f:.4f}")
    console.print(table)


def _write(result: FitResult, folder: Path) -> None:
    import json

    units = {"inertia": "kg*m^2", "stiffness": "N*m/rad"}
    lines = ["# fitted values (SI); paste into the vehicle file"]
    for name, value in zip(result.dataset["parameter"].values, result.dataset["new"].values,
                           strict=True):
        kind = result.vehicle.info[str(name).split("[")[0]].kind
        lines.append(f'{name} = "{value:.4g} {units[kind]}"')
    from drivetrain.io import atomic_output_dir

    with atomic_output_dir(folder) as tmp:
        result.to_dataframe().to_csv(tmp / "fit.csv", lineterminator="\n")
        (tmp / "fit.json").write_text(json.dumps(result.to_dict(), indent=2) + "\n")
        (tmp / "fitted-values.toml").write_text("\n".join(lines) + "\n")
        _write_figure(result, tmp)


def _write_figure(result: FitResult, folder: Path) -> None:
    """Targets against start, first-order and fitted frequencies as PNG, SVG and PDF."""
    from drivetrain.plotting.save import save_figure
    from drivetrain.plotting.style import new_figure, style

    with style():
        fig = new_figure(7.0, 4.0)
        result.plot(ax=fig.add_subplot())
    save_figure(fig, folder / "fit")
