"""``drivetrain response --compare FILE``: a measured run-up's order cut over the predicted forced
response of the same spring, gear and order (:mod:`drivetrain.response.order_comparison`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivetrain.cli._common import as_flags, check_gear_flag, console, print_json
from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.response.order_comparison import OrderComparison


@dataclass(frozen=True)
class CompareFlags:
    """The flags of ``response`` that a comparison reads, as typed."""

    file: Path
    speed_channel: str | None
    channel: str | None
    revs: float
    pulses_per_rev: int | None
    top: int
    rank_by: str = "gap"


def refuse_stray_flags(speed_channel: str | None, channel: str | None, revs: float | None,
                       pulses_per_rev: int | None, top: int | None,
                       rank_by: str | None = None) -> None:
    """The measurement flags without ``--compare`` do nothing: refuse them (exit 2)."""
    for flag, value in (("--speed-channel", speed_channel), ("--channel", channel),
                        ("--revs", revs), ("--pulses-per-rev", pulses_per_rev), ("--top", top),
                        ("--rank-by", rank_by)):
        if value is not None:
            raise ParameterError("only applies with --compare FILE (a measured run-up)",
                                 key=flag, value=value)


def compare_run(flags: CompareFlags, car: Any, gears: list[int], order: list[float] | None,
            element: list[str] | None, excitation: str, damping: Any, rpm: str | None,
            boundary: str, api_flags: dict[str, tuple[str, object]]) -> OrderComparison:
    """Check the flags (before any computation), analyse the run-up, compare.

    Raises
    ------
    ParameterError
        Naming the flag as typed.
    """
    from drivetrain.cli.orders_cmd import _analyse
    from drivetrain.response.order_comparison import order_comparison

    for flag, value, what in (("--speed-channel", flags.speed_channel, "the engine speed "
                               "channel of the run-up"),
                              ("--channel", flags.channel, "the measured torque channel")):
        if value is None:
            raise ParameterError(f"is needed with --compare: {what}", key=flag,
                                 expected=f"{flag} NAME, a channel of {flags.file}")
    if len(gears) != 1:
        raise ParameterError("compare one gear at a time (the run-up was driven in one)",
                             key="--gear", value=gears, expected="one --gear")
    check_gear_flag(car, gears[0])
    if not order or len(order) != 1:
        raise ParameterError("compare one order at a time: name the order of the measured cut"
                             if order else "is needed with --compare: the order to compare",
                             key="--order", value=order or None,
                             expected="one --order, e.g. --order 1.5")
    if not element or len(element) != 1:
        raise ParameterError("compare one spring at a time: the one whose torque was measured"
                             if element else "is needed with --compare: the spring whose "
                             "torque was measured", key="--element", value=element or None,
                             expected="one --element, e.g. --element c7")
    springs = list(car.network(gears[0]).spring_names)
    if element[0] not in springs:
        raise ParameterError(f"no such spring; springs: {', '.join(springs)}", key="--element",
                             value=element[0])
    if flags.top < 1:
        raise ParameterError("must be at least 1", key="--top", value=flags.top)
    if flags.rank_by not in ("gap", "amplitude", "speed"):
        raise ParameterError("unknown ranking", key="--rank-by", value=flags.rank_by,
                             expected="'gap', 'amplitude' or 'speed'")
    k = float(order[0])
    if not (math.isfinite(k) and k > 0):
        raise ParameterError("must be a positive order", key="--order", value=order[0],
                             expected="an engine order [1/rev], e.g. 1.5")
    label = f"{k:g}"
    assert flags.speed_channel is not None and flags.channel is not None
    # the orders command's own reading of a run-up (units, pulses, channel names as typed)
    measured = _analyse(flags.file, flags.speed_channel, flags.channel, [label], flags.revs,
                        flags.pulses_per_rev, None, None)
    if rpm is not None:
        _check_rpm(rpm, measured.dataset["rpm"].values, flags)
    with as_flags({**api_flags, "element": ("--element", element[0]),
                   "channel": ("--channel", flags.channel)}):
        return order_comparison(measured, car, gears[0], element=element[0], order=label,
                                excitation=excitation, damping=damping, boundary=boundary,
                                rpm=rpm, rank_by=flags.rank_by)


def _check_rpm(rpm: str, windows: Any, flags: CompareFlags) -> None:
    from drivetrain.response.api import _grid

    with as_flags({"rpm": ("--rpm", rpm)}):
        grid = _grid(rpm)
    lo, hi = float(windows.min()), float(windows.max())
    if grid[0] < lo - 1e-6 * hi or grid[-1] > hi + 1e-6 * hi:
        raise ParameterError(
            f"{grid[0]:.6g}..{grid[-1]:.6g} rpm lies outside the measurement: {flags.file} covers "
            f"{lo:.0f}..{hi:.0f} rpm (the centres of the windows of {flags.revs:g} revs)",
            key="--rpm", value=rpm, expected=f"START:STOP[:STEP] within {lo:.0f}..{hi:.0f} rpm")


def report(result: OrderComparison, out: Path | None, as_json: bool, top: int) -> None:
    """Write ``-o DIR`` (atomically), then print ``--json`` or the tables."""
    data = result.to_dict(top)
    if out is not None:
        _write(result, data, out)
    if as_json:
        print_json(data)
        return
    _print(result, data)
    if out is not None:
        console.print(f"wrote {out}")


def _write(result: OrderComparison, data: dict[str, Any], out: Path) -> None:
    from drivetrain.cli._methodology import json_text, write_figure
    from drivetrain.io import atomic_output_dir

    with atomic_output_dir(out) as tmp:
        (tmp / "comparison.json").write_text(json_text(data), encoding="utf-8")
        result.to_netcdf(tmp / "comparison.nc")
        write_figure(result.plot(), tmp, "comparison", ("png",))


def _fmt(value: float | None, spec: str, suffix: str = "") -> str:
    return "-" if value is None else f"{value:{spec}}{suffix}"


def _print(result: OrderComparison, data: dict[str, Any]) -> None:
    from rich.table import Table

    console.print("\n".join(result.summary()[:1]), highlight=False)
    table = Table(title="peaks: measured against predicted, the prediction through the same "
                        "windows (differences measured - predicted; the model's own peaks in "
                        "--json)")
    for col in ("mode", "measured rpm", "predicted rpm", "speed diff", "measured N m",
                "predicted N m", "amplitude diff"):
        table.add_column(col, justify="left" if col == "mode" else "right")
    for p in data["peaks"]:
        table.add_row(p["mode_label"], _fmt(p["measured_rpm"], ".0f"),
                      _fmt(p["predicted_tracked_rpm"], ".0f"),
                      f"{_fmt(p['speed_difference_rpm'], '+.0f')} rpm "
                      f"({_fmt(p['speed_difference_pct'], '+.1f')} %)",
                      _fmt(p["measured_amplitude_nm"], ".4g"),
                      _fmt(p["predicted_tracked_amplitude_nm"], ".4g"),
                      f"{_fmt(p['amplitude_difference_nm'], '+.4g')} N m "
                      f"({_fmt(p['amplitude_difference_pct'], '+.1f')} %)")
    console.print(table)
    for p in data["peaks"]:
        if not p["parameters"] or p["predicted_rpm"] is None:
            continue
        t = Table(title=f"{p['mode_label']} peak at {p['predicted_rpm']:.0f} rpm: parameters "
                        "that would close the gap (first order)")
        for col in ("parameter", "dA/dln p [N m]", "dn/dln p [rpm]", "factor for amplitude",
                    "factor for speed", "factor for both", "residual"):
            t.add_column(col, justify="left" if col == "parameter" else "right")
        for q in p["parameters"]:
            t.add_row(q["name"], _fmt(q["d_amplitude_nm"], "+.4g"), _fmt(q["d_speed_rpm"], "+.4g"),
                      _fmt(q["amplitude_factor"], ".3g"), _fmt(q["speed_factor"], ".3g"),
                      _fmt(q["fit_factor"], ".3g"), _fmt(q["fit_residual"], ".2g"))
        console.print(t)
    if data["parameters"]:
        console.print("all peaks together (first order; residual in units of the measurement "
                      "accuracy, below 1: explains the differences): " + ", ".join(
                          f"{q['name']} x{_fmt(q['factor'], '.3g')} (residual "
                          f"{_fmt(q['residual'], '.2g')})" for q in data["parameters"]),
                      highlight=False)
