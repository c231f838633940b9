"""``drivetrain engine``: the thermodynamic engine model (paper §2.1) from the command line.

``drivetrain engine tip-in ENGINE --speed 2000 -o DIR`` runs the tip-in of the paper's
Figures 3, 4 and 12; ``drivetrain engine steady ENGINE --speed 1000 -o DIR`` a steady operating
point with the crank-angle-resolved torque and its order spectrum; ``drivetrain engine info
ENGINE`` prints the engine. ENGINE is ``six-cylinder``, ``three-cylinder`` or a TOML file; a bare
speed is in rpm.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    ForceOpt,
    check_out_dir,
    console,
    flag_quantity,
    print_json,
    user_errors,
)

DEFAULT_ENGINE = "six-cylinder"

engine_app = typer.Typer(help="Thermodynamic engine model: tip-in, steady operation, info.",
                         no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(engine_app, name="engine")


SPEED_HELP = "Engine speed, e.g. '{0} rpm' or '{0}' (a bare number is rpm)."


def _speed(text: str, key: str) -> float:
    """The engine speed typed on the command line, in rad/s: a bare number is rpm (documented in
    the help), ``"209 rad/s"`` or ``"2000 rpm"`` carry their unit."""
    return flag_quantity(text, "rad/s", key, bare="rpm", positive=True)


def _write_outputs(result, out: Path, plots: tuple[str, ...], extra: dict) -> dict:
    import numpy as np

    from drivetrain.io import atomic_output_dir

    t, torque = result.torque_series()
    summary = {**result.to_dict(), **extra}
    with atomic_output_dir(out) as tmp:
        result.to_netcdf(tmp / "engine.nc")
        np.savetxt(tmp / "torque.csv", np.column_stack([t, torque]), delimiter=",",
                   header="time_s,torque_N_m", comments="", fmt="%.9g")
        for kind in plots:
            fig = result.plot(kind)
            fig.savefig(tmp / f"{kind}.png", dpi=110)
        if "spectrum" in extra:
            spec = result.order_spectrum()
            keep = spec.orders <= 12.0
            np.savetxt(tmp / "spectrum.csv", np.column_stack([spec.orders[keep],
                                                              spec.amplitudes[keep]]),
                       delimiter=",", header="order,amplitude_N_m", comments="", fmt="%.9g")
        (tmp / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _report(summary: dict, out: Path, as_json: bool) -> None:
    if as_json:
        print_json(summary)
        return
    from rich.table import Table

    table = Table(title=f"{summary['engine']}: {summary['manoeuvre']}")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    for key, value in summary.items():
        if key in ("engine", "manoeuvre"):
            continue
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value))
    console.print(table)
    console.print(f"written to {out}")


@engine_app.command("tip-in")
def tip_in_cmd(
    engine: Annotated[str, typer.Argument(help="Built-in engine name or TOML file.")] =
    DEFAULT_ENGINE,
    speed: Annotated[str, typer.Option("--speed", help=SPEED_HELP.format(2000))] = "2000 rpm",
    pedal_from: Annotated[float, typer.Option("--pedal-from", help="Part-load pedal 0..1.")] =
    0.25,
    pedal_to: Annotated[float, typer.Option("--pedal-to", help="Final pedal 0..1.")] = 1.0,
    t_tip: Annotated[float, typer.Option("--t-tip", help="Pedal step time in s.")] = 0.5,
    duration: Annotated[float, typer.Option("--duration", help="Recorded time in s.")] = 3.0,
    out: Annotated[Path, typer.Option("--out", "-o", callback=check_out_dir,
                                      help="Output folder.")] = Path("engine-tip-in"),
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Tip-in at constant speed: engine torque and manifold pressure (paper Fig. 3, 4, 12).

    Writes engine.nc, torque.csv (t, torque for the drivetrain), summary.json and plots.
    Example:

    \b
    drivetrain engine tip-in three-cylinder --speed 2000 -o engine
    """
    from drivetrain.engine import load_engine

    with user_errors():
        eng = load_engine(engine)
        result = eng.tip_in(speed=_speed(speed, "--speed"), pedal_from=pedal_from,
                            pedal_to=pedal_to, t_tip=t_tip, duration=duration)
        t = result.time
        final = result.torque[t >= t[-1] - 0.25 * duration].mean()
        summary = _write_outputs(result, out, ("torque", "manifold", "turbo"),
                                 {"torque_final_N_m": float(final)})
    _report(summary, out, as_json)


@engine_app.command("steady")
def steady_cmd(
    engine: Annotated[str, typer.Argument(help="Built-in engine name or TOML file.")] =
    DEFAULT_ENGINE,
    speed: Annotated[str, typer.Option("--speed", help=SPEED_HELP.format(1000))] = "1000 rpm",
    pedal: Annotated[float, typer.Option("--pedal", help="Pedal 0..1.")] = 1.0,
    cycles: Annotated[int, typer.Option("--cycles", help="Recorded cycles.")] = 6,
    out: Annotated[Path, typer.Option("--out", "-o", callback=check_out_dir,
                                      help="Output folder.")] = Path("engine-steady"),
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Steady operation: crank-angle-resolved torque, p-V diagram and order spectrum.

    The 1.5th order dominates a three-cylinder, the 3rd a six. Writes engine.nc, torque.csv,
    spectrum.csv, summary.json and plots. Example:

    \b
    drivetrain engine steady three-cylinder --speed 1000 -o engine-steady
    """
    from drivetrain.engine import load_engine

    with user_errors():
        eng = load_engine(engine)
        result = eng.steady(speed=_speed(speed, "--speed"), pedal=pedal, cycles=cycles)
        spec = result.order_spectrum()
        summary = _write_outputs(result, out, ("torque", "pressure", "pv", "spectrum"), {
            "spectrum": True, "dominant_order": spec.dominant(),
            "dominant_amplitude_N_m": spec.amplitude(spec.dominant()),
            "imep_bar": float(result["imep"].values[-1].mean() / 1e5)})
        summary.pop("spectrum")
    _report(summary, out, as_json)


@engine_app.command("info")
def info_cmd(
    engine: Annotated[str, typer.Argument(help="Built-in engine name or TOML file.")] =
    DEFAULT_ENGINE,
) -> None:
    """Print the engine: geometry, grid and sources.

    Example:

    \b
    drivetrain engine info three-cylinder
    """
    from drivetrain.engine import load_engine
    from drivetrain.engine.assembly import cell_count_summary

    with user_errors():
        eng = load_engine(engine)
    p = eng.parameters
    console.print(repr(eng))
    console.print(f"bore x stroke {p.crank.bore * 1e3:.1f} x {p.crank.stroke * 1e3:.1f} mm, "
                  f"compression ratio {p.crank.compression_ratio:g}, firing order "
                  f"{'-'.join(map(str, p.firing_order))}")
    console.print(cell_count_summary(eng.layout))
    for source in p.sources:
        console.print(f"source: {source}", highlight=False)
