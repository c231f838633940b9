"""``drivetrain calibrate --measurement FILE``: model updating in the time domain (the command
layer over :func:`drivetrain.sensitivity.updating.update_model`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer

from drivetrain.cli._common import (
    as_flags,
    check_gear_flag,
    console,
    err_console,
    flag_interval,
    flag_quantity,
    print_json,
    user_errors,
    vehicle_from_cli,
)
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.sensitivity.updating import ModelUpdate

__all__ = ["calibrate_measured"]


def _mode_targets(path: Path) -> list:
    """The dominant identified mode of an ``identify`` JSON file."""
    from drivetrain.sensitivity.updating import ModeTarget

    if not path.is_file():
        raise ParameterError("no such file", key="--modes", value=str(path))
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise ParameterError("is not JSON: expected the output of 'drivetrain identify "
                             "--json'", key="--modes", value=str(path)) from None
    if not isinstance(data, dict):
        raise ParameterError("is not the JSON of 'drivetrain identify'", key="--modes",
                             value=str(path))
    with as_flags({"modes": ("--modes", str(path))}):
        return ModeTarget.from_identification(data)


def calibrate_measured(*, vehicle: str, measurement: Path, channel: str | None, gear: int,
                       parameters: list[str] | None, step: str | None, torque: Path | None,
                       speed: str | None, t_tip: float, variable: str, window: str | None,
                       max_factor: float, modes: Path | None = None, modes_only: bool = False,
                       out: Path | None, as_json: bool) -> None:
    """Run the time-domain fit and print (or write) its result; exit 2 on bad input, 1 when the
    optimiser failed."""
    from drivetrain.cli.calibrate_cmd import parameter_groups
    from drivetrain.io.measurements import load_measurement
    from drivetrain.sensitivity.updating import update_model
    from drivetrain.simulation import TorqueInput

    with user_errors():
        if not parameters:
            raise ParameterError("name the parameters to fit, e.g. -p 'c7+c8' -p c4.damping",
                                 key="-p")
        if step is not None and torque is not None:
            raise ParameterError("give --step or --torque, not both", key="--torque",
                                 value=str(torque))
        if not (math.isfinite(max_factor) and max_factor > 1.0):
            raise ParameterError("must be above 1", key="--max-factor", value=max_factor)
        if not (math.isfinite(t_tip) and t_tip > 0.0):
            raise ParameterError("must be positive", key="--t-tip", value=t_tip, expected="s")
        lohi = flag_interval(window, "--window", "s", "0.4:3")
        if modes_only and modes is None:
            raise ParameterError("needs --modes", key="--modes-only")
        targets = None if modes is None else _mode_targets(modes)
        car = vehicle_from_cli(vehicle)
        check_gear_flag(car, gear)
        groups = parameter_groups(parameters)
        v = None if speed is None else flag_quantity(speed, "m/s", "--speed", bare="km/h",
                                                      positive=True)
        trace: float | TorqueInput = (
            TorqueInput.from_file(torque) if torque is not None
            else flag_quantity(step or "150 N*m", "N*m", "--step", bare="N*m"))
        channels = load_measurement(measurement)
        if channel is None:
            if len(channels) != 1:
                raise ParameterError(f"name the channel: {measurement} has "
                                     f"{', '.join(channels)}", key="--channel")
            channel = next(iter(channels))
        if channel not in channels:
            raise ParameterError(f"no channel '{channel}' in {measurement}; channels are "
                                 f"{', '.join(channels)}", key="--channel", value=channel)
        ch = channels[channel]
        flags = {"parameters": ("-p", None), "window": ("--window", window),
                 "variable": ("--variable", variable), "max_factor": ("--max-factor", None),
                 "align": ("--measurement", str(measurement)),
                 "measured": ("--measurement", str(measurement)),
                 "modes": ("--modes", None if modes is None else str(modes))}
        with as_flags(flags):
            result = update_model(car, ch, groups, gear=gear, torque=trace, vehicle_speed=v,
                                  t_tip=t_tip, variable=variable, window=lohi,
                                  max_factor=max_factor, modes=targets,
                                  time_domain=not modes_only)
        if out is not None:
            _write(result, out)
    if as_json:
        for message in result.warnings:
            err_console.print(f"warning: {message}", markup=False, highlight=False,
                              soft_wrap=True)
        print_json(result.to_dict())
    else:
        _print(result)
        if out is not None:
            console.print(f"written to [bold]{out}[/]")
    if int(result.dataset.attrs["status"]) <= 0:
        raise typer.Exit(code=1)  # the optimiser stopped without converging


def _print(result: ModelUpdate) -> None:
    from rich.table import Table

    a = result.dataset.attrs
    console.print(f"{a['variable']} [{a['unit']}] against '{a['channel']}', gear {a['gear']}: "
                  f"RMS residual {float(a['prior_rms']):.4g} -> {result.residual:.4g} "
                  f"{a['unit']}, shift {float(a['shift_s']):+.5g} s, "
                  f"{int(a['simulations'])} simulations", markup=False, highlight=False)
    table = Table(title="fitted factors (95 % interval)")
    for column in ("parameter", "factor", "low", "high"):
        table.add_column(column)
    for p, f in result.factors.items():
        lo, hi = result.intervals[p]
        table.add_row(p, f"{f:.4f}", f"{lo:.4f}", f"{hi:.4f}")
    console.print(table)
    names = list(result.factors)
    if len(names) > 1:
        table = Table(title="correlations")
        table.add_column("")
        for n in names:
            table.add_column(n)
        for n, row in result.correlations.items():
            table.add_row(n, *(f"{row[m]:+.3f}" for m in names))
        console.print(table)
    for message in result.warnings:
        console.print(f"warning: {message}", markup=False, highlight=False, soft_wrap=True)


def _write(result: ModelUpdate, folder: Path) -> None:
    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.save import save_figure
    from drivetrain.plotting.style import new_figure, style

    with atomic_output_dir(folder) as tmp:
        result.to_netcdf(tmp / "calibration.nc")
        (tmp / "calibration.json").write_text(json.dumps(result.to_dict(), indent=2) + "\n")
        (tmp / "modification.txt").write_text(result.modification() + "\n")
        with style():
            fig = new_figure(8.0, 4.0)
            result.plot(ax=fig.add_subplot())
        save_figure(fig, tmp / "calibration")
