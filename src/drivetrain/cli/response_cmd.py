"""``drivetrain response``: steady forced response to engine orders over engine speed."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    as_flags,
    check_gear_flag,
    check_out_dir,
    console,
    print_json,
    user_errors,
    vehicle_from_cli,
)


def register(app: typer.Typer) -> None:
    app.command("response")(response)


def response(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    gear: Annotated[list[int] | None, typer.Option(
        "--gear", "-g", help="Engaged gear (repeatable); default 5.")] = None,
    order: Annotated[list[float] | None, typer.Option(
        "--order", help="Engine order [1/rev] (repeatable); default the firing order and the "
                        "vehicle's extra orders.")] = None,
    excitation: Annotated[str, typer.Option(
        "--excitation", "-e", help="Torque amplitude on the engine node for every order, e.g. "
                                   "'100 N*m', a table file (.csv/.toml) of amplitude and "
                                   "phase over engine speed, or 'engine:three-cylinder[:PEDAL]' "
                                   "(the engine model's order spectrum, cached).")] = "100 N*m",
    damping: Annotated[str, typer.Option(
        "--damping", "-d", help="Damping that acts, comma-separated: 'elements' (dampers of "
                                "the vehicle file), 'zeta=0.05' or 'shuffle=0.1, DMF=0.08, "
                                "rest=0.02' (modal; labels match exactly: the whole label, "
                                "the name after ' / ' or the leading group), "
                                "'rayleigh=ALPHA,BETA'.")] = "elements",
    rpm: Annotated[str | None, typer.Option(
        "--rpm", help="Engine speeds START:STOP:STEP [rpm], at most 100000 speeds; peaks are "
                      "refined. Default 600:7000:12.8; with --compare 1500 speeds over the "
                      "measured range (a given range must lie inside it).")] = None,
    element: Annotated[list[str] | None, typer.Option(
        "--element", help="Springs to report (repeatable); default all.")] = None,
    modify: Annotated[str | None, typer.Option(
        "--modify", "-m", help="Modification expression or stored modification name.")] = None,
    boundary: Annotated[str, typer.Option(
        "--boundary", help="'chain' (simplified chain of paper §4.1, rims fixed) or "
                           "'linearised' (full model about steady driving).")] = "chain",
    no_refine: Annotated[bool, typer.Option(
        "--no-refine", help="Keep the grid as given (no peak refinement).")] = False,
    compare: Annotated[Path | None, typer.Option(
        "--compare", help="Measured run-up (CSV with 'name [unit]' headers or MDF4): draw its "
                          "order cut over the prediction of one --element, --gear and --order, "
                          "state the difference at each peak and name the parameters that "
                          "would close it (needs --speed-channel and --channel).")] = None,
    speed_channel: Annotated[str | None, typer.Option(
        "--speed-channel", help="With --compare: the engine speed channel (rpm or rad/s, or "
                                "a pulse channel with --pulses-per-rev).")] = None,
    channel: Annotated[str | None, typer.Option(
        "--channel", help="With --compare: the measured torque channel of --element.")] = None,
    revs: Annotated[float | None, typer.Option(
        "--revs", help="With --compare: order-tracking window in revolutions (default 8).")]
    = None,
    pulses_per_rev: Annotated[int | None, typer.Option(
        "--pulses-per-rev", help="With --compare: the speed channel is a pulse train with "
                                 "this many pulses per revolution.")] = None,
    top: Annotated[int | None, typer.Option(
        "--top", help="With --compare: parameters named per peak (default 3).")] = None,
    rank_by: Annotated[str | None, typer.Option(
        "--rank-by", help="With --compare: rank the parameters by 'gap' (how well one factor "
                          "closes both the speed and the amplitude difference, default), "
                          "'amplitude' (|d ln A/d ln p| at the peak) or 'speed' "
                          "(|d ln n/d ln p|).")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Results folder (atomic): response.nc, response.json, order_cuts.png, "
             "map_<element>.png; with --compare comparison.json, comparison.nc, "
             "comparison.png.")] = None,
    force: ForceOpt = False,
) -> None:
    """Forced response: torque amplitude of every shaft over engine speed, per order and gear.

    Solves (C - Omega^2 M + i Omega D) x = F for every order and speed, Omega = order 2 pi n/60,
    with the excitation on the engine node. Prints the peaks (speed, amplitude, mode; a maximum
    at the first or last speed is marked "edge"). --json nests the amplitudes and phases by gear
    and order. --compare draws a measured run-up's order cut over the prediction and names, from
    the exact amplitude sensitivities, the parameters that would close the difference (first
    order). Examples:

    \b
    drivetrain response --gear 5 --order 1.5 --damping "shuffle=0.1, DMF=0.08, rest=0.02"
    drivetrain response --gear 1 --gear 5 --order 1.5 --order 3 --element c7 --json
    drivetrain response --compare runup-model.csv --speed-channel engine_speed --channel torque --element c7 --gear 5 --order 1.5
    """  # noqa: E501 - an example is one command line
    from drivetrain.response import forced_response, parse_damping

    if compare is not None:
        _compare(vehicle, gear, order, excitation, damping, rpm, element, modify, boundary,
                 as_json, out, compare, speed_channel, channel, revs, pulses_per_rev, top,
                 rank_by)
        return
    rpm = "600:7000:12.8" if rpm is None else rpm
    flags = {"rpm": ("--rpm", rpm), "orders": ("--order", None),
             "excitation": ("--excitation", excitation), "damping": ("--damping", damping),
             "boundary": ("--boundary", boundary)}
    with user_errors():
        from drivetrain.cli.response_compare import refuse_stray_flags

        refuse_stray_flags(speed_channel, channel, revs, pulses_per_rev, top, rank_by)
        with as_flags(flags):
            model = parse_damping(damping)
        car = vehicle_from_cli(vehicle, modify)
        gears = list(gear) if gear else [5]
        for g in gears:
            check_gear_flag(car, g)
        if len(set(gears)) < len(gears):
            from drivetrain.errors import ParameterError

            twice = next(g for g in gears if gears.count(g) > 1)
            raise ParameterError(f"gear {twice} is given twice", key="--gear", value=gears)
        with as_flags(flags):  # a label no mode has, modes left undamped: named as --damping
            result = forced_response(car, gears, orders=order, excitation=excitation,
                                     damping=model, rpm=rpm, boundary=boundary,
                                     refine=not no_refine)
        springs = list(element) if element else None
        if springs:
            known = [str(s) for s in result.dataset["spring"].values]
            bad = [s for s in springs if s not in known]
            if bad:
                from drivetrain.errors import ParameterError

                raise ParameterError(f"no such spring; springs: {', '.join(known)}",
                                     key="--element", value=bad[0])
    data = result.to_dict(springs)
    if out is not None:
        _write(out, result, data, springs)
    if as_json:
        print_json(data)
        return
    _print(result, data)


def _compare(vehicle: str, gear: list[int] | None, order: list[float] | None, excitation: str,
             damping: str, rpm: str | None, element: list[str] | None, modify: str | None,
             boundary: str, as_json: bool, out: Path | None, compare: Path,
             speed_channel: str | None, channel: str | None, revs: float | None,
             pulses_per_rev: int | None, top: int | None, rank_by: str | None) -> None:
    from drivetrain.cli.response_compare import CompareFlags, compare_run, report
    from drivetrain.response import parse_damping

    flags: dict[str, tuple[str, object]] = {
        "rpm": ("--rpm", rpm), "orders": ("--order", None),
        "excitation": ("--excitation", excitation), "damping": ("--damping", damping),
        "boundary": ("--boundary", boundary)}
    cflags = CompareFlags(compare, speed_channel, channel, 8.0 if revs is None else revs,
                          pulses_per_rev, 3 if top is None else top,
                          "gap" if rank_by is None else rank_by)
    with user_errors():
        with as_flags(flags):
            model = parse_damping(damping)
        car = vehicle_from_cli(vehicle, modify)
        result = compare_run(cflags, car, list(gear) if gear else [5], order, element,
                             excitation, model, rpm, boundary, flags)
    report(result, out, as_json, cflags.top)


def _write(out: Path, result, data: dict, springs: list[str] | None) -> None:
    import json

    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.save import save_figure

    with atomic_output_dir(out) as tmp:
        result.to_netcdf(tmp / "response.nc")
        (tmp / "response.json").write_text(json.dumps(data, indent=2) + "\n")
        save_figure(result.plot(springs=springs), tmp / "order_cuts", ["png"], dpi=110)
        for s in springs or [str(result.dataset["spring"].values[-2])]:
            save_figure(result.plot_map(s), tmp / f"map_{s}", ["png"], dpi=110)
    if not data:
        return
    console.print(f"wrote {out}")


def _print(result, data: dict) -> None:
    from rich.table import Table

    console.print("\n".join(result.summary()), highlight=False)
    table = Table(title="resonance peaks")
    for col in ("gear", "order", "element", "rpm", "amplitude [N m]", "mode"):
        table.add_column(col, justify="left" if col in ("element", "mode") else "right")
    for p in data["peaks"]:
        where = f"{p['rpm']:.0f}" + (" (edge)" if p.get("edge") else "")
        table.add_row(str(p["gear"]), f"{p['order']:g}", p["element"], where,
                      f"{p['amplitude_nm']:.4g}", p["mode_label"])
    console.print(table)
