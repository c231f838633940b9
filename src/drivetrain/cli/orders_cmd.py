"""``drivetrain orders``: amplitude and phase of engine orders over engine speed from a measured
run-up (computed order tracking, :mod:`drivetrain.analysis.orders`)."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from drivetrain.cli._common import ForceOpt, check_out_dir, console, print_json, user_errors
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.analysis.orders import OrderAnalysis
    from drivetrain.io.measurements import Channel

_RPM = {"rpm", "1/min", "min^-1", "/min", "u/min", "r/min", "rev/min", "revolutions/min"}
_RAD_S = {"rad/s", "1/s", "s^-1"}
_REV_S = {"rev/s", "rps", "hz"}


def register(app: typer.Typer) -> None:
    app.command("orders")(orders_command)


def speed_factor(unit: str, source: str, name: str, flag: str) -> float:
    """Factor from the speed channel's unit to rad/s (rpm, rad/s or rev/s; ``1/s`` is rad/s).

    Parameters
    ----------
    unit
        The unit the file states.
    source, name, flag
        For the error message.

    Returns
    -------
    float
        Multiply the samples by it to get rad/s.

    Raises
    ------
    ParameterError
        If the unit is missing or not an angular speed.
    """
    u = unit.strip().lower().replace(" ", "")
    if u in _RPM:
        return math.pi / 30.0
    if u in _RAD_S:
        return 1.0
    if u in _REV_S:
        return 2.0 * math.pi
    what = "states no unit" if not u else f"is in '{unit}', not an engine speed"
    raise ParameterError(what, source=source, key=flag, value=name,
                         expected="rpm or rad/s (or a pulse channel with --pulses-per-rev)")


def _order(text: str) -> float:
    if not re.fullmatch(r"\s*(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?\s*", text) or float(text) <= 0:
        raise ParameterError("is not a positive number", key="--order", value=text,
                             expected="an engine order, e.g. 1.5 or 3")
    return float(text)


def _pick(channels: dict[str, Channel], name: str, flag: str, source: Path) -> Channel:
    if name not in channels:
        raise ParameterError(f"no channel '{name}'; channels are {', '.join(channels)}",
                             source=source, key=flag, value=name)
    return channels[name]


def orders_command(
    file: Annotated[Path, typer.Argument(help="Measurement: CSV with 'name [unit]' headers or "
                                              "MDF4 (.mf4).")],
    speed_channel: Annotated[str, typer.Option(
        "--speed-channel", help="Engine speed channel (rpm or rad/s), or a pulse channel with "
                                "--pulses-per-rev.")],
    channel: Annotated[str, typer.Option("--channel", help="Torsional channel to analyse.")],
    order: Annotated[list[str], typer.Option(
        "--order", help="Engine order to track (repeatable), e.g. --order 1.5 --order 3.")],
    revs: Annotated[float, typer.Option(
        "--revs", help="Window length in revolutions (Hann window, 75 % overlap): order "
                       "resolution 1/revs, bandwidth 1.5/revs orders.")] = 8.0,
    pulses_per_rev: Annotated[int | None, typer.Option(
        "--pulses-per-rev", help="The speed channel is a pulse train with this many pulses "
                                 "per revolution.")] = None,
    vehicle: Annotated[str | None, typer.Option(
        "--vehicle", help="Draw this model's eigenfrequencies over the order map (built-in name "
                          "or TOML file; needs --gear).")] = None,
    gear: Annotated[int | None, typer.Option("--gear", "-g", help="Gear of --vehicle.")] = None,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write orders.json, orders.nc, order-map.png and order-cuts.png to this folder.")]
    = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Order analysis of a run-up: amplitude and phase of engine orders over engine speed
    (computed order tracking: the crank angle integrated from the speed, resampling to equal
    angle increments, Hann windows of --revs revolutions). Orders closer than about 2/revs are
    not separated. Example:

    \b
    drivetrain orders runup.csv --speed-channel engine_speed --channel torque --order 1.5 -o orders
    """
    with user_errors():
        result = _analyse(file, speed_channel, channel, order, revs, pulses_per_rev,
                          vehicle, gear)
        if out is not None:
            _write(result, out, vehicle, gear)
    if as_json:
        print_json({"orders": result.to_dict()["orders"]})
        return
    _print(result)
    if out is not None:
        console.print(f"written to [bold]{out}[/]")


def _analyse(file: Path, speed_channel: str, channel: str, order: list[str], revs: float,
             pulses_per_rev: int | None, vehicle: str | None, gear: int | None
             ) -> OrderAnalysis:
    from drivetrain.analysis.orders import crank_phase, order_analysis, pulse_phase
    from drivetrain.cli._common import as_flags
    from drivetrain.io.measurements import load_measurement

    orders = [_order(o) for o in order]
    if len(set(orders)) != len(orders):
        raise ParameterError("names an order twice", key="--order", value=order)
    if not (math.isfinite(revs) and revs >= 1.0):
        raise ParameterError("must be at least one revolution", key="--revs", value=revs,
                             expected="revolutions per window >= 1")
    if pulses_per_rev is not None and pulses_per_rev < 1:
        raise ParameterError("must be at least 1", key="--pulses-per-rev",
                             value=pulses_per_rev)
    if vehicle is not None and gear is None:
        raise ParameterError("is needed with --vehicle: the gear of the Campbell lines",
                             key="--gear", expected="a gear number, e.g. --gear 2")
    if gear is not None and vehicle is None:
        raise ParameterError("needs --vehicle: the model whose eigenfrequencies are drawn",
                             key="--gear", value=gear)
    car = None
    if vehicle is not None and gear is not None:
        from drivetrain.cli._common import check_gear_flag, vehicle_from_cli

        car = vehicle_from_cli(vehicle)
        check_gear_flag(car, gear)
    channels = load_measurement(file)
    speed = _pick(channels, speed_channel, "--speed-channel", file)
    signal = _pick(channels, channel, "--channel", file)
    t = signal.time
    if pulses_per_rev is None:
        factor = speed_factor(speed.unit, str(file), speed_channel, "--speed-channel")
        theta = crank_phase(t, speed.time, speed.values * factor, source=str(file),
                            key="--speed-channel")
    else:
        theta = pulse_phase(t, speed.time, speed.values, pulses_per_rev, source=str(file),
                            key="--speed-channel")
    with as_flags({"revs": ("--revs", revs), "orders": ("--order", None),
                   "speed channel": ("--speed-channel", speed_channel)}):
        result = order_analysis(t, signal.values, theta, orders, revs=revs,
                                unit=_unit(signal.unit), labels=order, channel=channel,
                                speed_channel=speed_channel)
    if car is not None:
        result.dataset.attrs["vehicle"] = car.name
        result.dataset.attrs["gear"] = int(gear or 0)
    return result


def _unit(unit: str) -> str:
    return {"Nm": "N*m", "kNm": "kN*m"}.get(unit.strip(), unit.strip())


def _print(result: OrderAnalysis) -> None:
    from rich.table import Table

    a = result.dataset.attrs
    table = Table(title=f"{a['channel']}: orders over {a['speed_channel']} ({a['window']}, "
                        f"{a['revs']:g} revs, resolution {a['order_resolution']:.3g}, "
                        f"bandwidth {a['enbw_orders']:.3g} orders)")
    for column in ("order", "peak", "at (rpm)", "min", "mean"):
        table.add_column(column, justify="right")
    for label in result.labels:
        rpm, amp, _ = result.cut(label)
        k = int(amp.argmax())
        table.add_row(label, f"{amp[k]:.4g} {a['unit']}", f"{rpm[k]:.0f}", f"{amp.min():.4g}",
                      f"{amp.mean():.4g}")
    console.print(table)


def _write(result: OrderAnalysis, out: Path, vehicle: str | None, gear: int | None) -> None:
    from drivetrain.cli._methodology import json_text, write_figure
    from drivetrain.io import atomic_output_dir

    car = None
    if vehicle is not None and gear is not None:
        from drivetrain.cli._common import vehicle_from_cli

        car = vehicle_from_cli(vehicle)
    with atomic_output_dir(out) as tmp:
        (tmp / "orders.json").write_text(json_text({"orders": result.to_dict()["orders"]}),
                                         encoding="utf-8")
        result.to_netcdf(tmp / "orders.nc")
        write_figure(result.plot("map", vehicle=car, gear=gear), tmp, "order-map", ("png",))
        write_figure(result.plot("cuts"), tmp, "order-cuts", ("png",))
