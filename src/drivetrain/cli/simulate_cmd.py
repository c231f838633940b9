"""``drivetrain simulate``: tip-in, steady periodic operation, measurement comparison and the
detailed-versus-simplified frequency table (thin over :mod:`drivetrain.simulation`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    as_flags,
    check_gear_flag,
    check_out_dir,
    check_out_file,
    console,
    flag_quantity,
    print_json,
    user_errors,
    vehicle_from_cli,
)
from drivetrain.errors import ParameterError

simulate_app = typer.Typer(help="Non-linear time simulation (paper §2.2-2.3, §3, §4.5).",
                           no_args_is_help=True)

VehicleArg = Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")]
ModifyOpt = Annotated[str | None, typer.Option("--modify", "-m", help=(
    "Modification expression, e.g. 'c2*=0.5, c7*=2, c8=c7', or a stored one (mod1)."))]
OutOpt = Annotated[Path | None, typer.Option("--out", "-o", callback=check_out_dir, help=(
    "Results folder (written atomically): result.nc, metrics.json, overview.png."))]
NonlinearOpt = Annotated[str | None, typer.Option(
    "--nonlinear", help=(
        "Activate the vehicle file's non-linear elements (backlash, clutch, DMF curve, tire "
        "relaxation): 'all', or a comma-separated subset, e.g. '--nonlinear c6,tire'."))]


DURATION_HELP = ("Simulated time [s]; refused when the result would exceed 1 GiB (about 1600 s "
                 "of the reference vehicle at the 1 kHz output rate).")


def register(app: typer.Typer) -> None:
    app.add_typer(simulate_app, name="simulate")


def _nonlinear(car, spec: str | None):
    """``car`` with the non-linear elements ``--nonlinear`` names active."""
    if spec is None:
        return car
    names = [] if spec.strip() == "all" else [n.strip() for n in spec.split(",")
                                                    if n.strip()]
    try:
        return car.with_nonlinear_elements(*names)
    except ParameterError as exc:
        raise ParameterError(exc.reason, key="--nonlinear", value=spec,
                             expected="all, or some of " + ", ".join(car.available_nonlinear)
                             ) from None


def _check_spring(car, gear: int, spring: str) -> None:
    """``--spring`` names a spring of ``car`` in ``gear``, else one line listing them."""
    names = list(car.network(gear).spring_names)
    if spring not in names:
        raise ParameterError(f"no such spring; springs: {', '.join(names)}", key="--spring",
                             value=spring)


def _metrics_table(title: str, metrics: dict, units: dict[str, str]) -> None:
    from rich.table import Table

    table = Table(title=title)
    table.add_column("metric")
    table.add_column("value", justify="right")
    table.add_column("unit")
    for k, val in metrics.items():
        table.add_row(k, f"{val:.6g}" if isinstance(val, float) else str(val), units.get(k, ""))
    console.print(table)


def _speed(text: str | None, unit: str, key: str, bare: str) -> float | None:
    return None if text is None else flag_quantity(text, unit, key, bare=bare, positive=True)


def _write(out: Path, result, metrics: dict | None, plot: bool) -> None:
    from drivetrain.io import atomic_output_dir

    with atomic_output_dir(out) as tmp:
        result.to_netcdf(tmp / "result.nc")
        if metrics is not None:
            (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        if plot:
            import matplotlib.pyplot as plt

            fig = result.plot()
            fig.savefig(tmp / "overview.png", dpi=110)
            plt.close(fig)
    console.print(f"wrote {out}")


@simulate_app.command("tip-in")
def tip_in(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g")] = 1,
    speed: Annotated[str | None, typer.Option(
        "--speed", help="Vehicle speed before the tip-in, e.g. '18 km/h' (a bare number is "
                        "km/h); default 18 km/h.")] = None,
    engine_speed: Annotated[str | None, typer.Option(
        "--engine-speed", help="Or the engine speed, e.g. '1500 rpm' (a bare number is rpm)."
    )] = None,
    torque: Annotated[Path | None, typer.Option(
        "--torque", help="Torque trace: CSV with a time column, or MDF4 (with --channel).")] = None,
    channel: Annotated[str | None, typer.Option("--channel")] = None,
    step: Annotated[str, typer.Option(
        "--step", help="Without --torque: the engine torque after the tip-in, e.g. '150 N*m' "
                       "(a bare number is N*m).")] = "150 N*m",
    base_torque: Annotated[str | None, typer.Option(
        "--base-torque", help="Part-load torque before the tip-in (road grade solved; a bare "
                              "number is N*m); default: the level-road load.")] = None,
    t_tip: Annotated[float, typer.Option("--t-tip", help="Tip-in time [s].")] = 0.5,
    rise_time: Annotated[float, typer.Option("--rise-time", help="Ramp time [s].")] = 0.02,
    duration: Annotated[float, typer.Option("--duration", help=DURATION_HELP)] = 3.0,
    rtol: Annotated[float, typer.Option("--rtol")] = 1e-6,
    modify: ModifyOpt = None,
    nonlinear: NonlinearOpt = None,
    out: OutOpt = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot")] = True,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    force: ForceOpt = False,
) -> None:
    """Tip-in from steady driving (paper §2.3) and its shuffle metrics (paper §3).

    Examples:

    \b
    drivetrain simulate tip-in --gear 1 --step 150 -o tip-in
    drivetrain simulate tip-in --gear 2 --speed "30 km/h" --step "200 N*m" --json
    drivetrain simulate tip-in --gear 1 --nonlinear c6,tire --duration 1.5
    """
    from rich.table import Table

    from drivetrain.simulation import CompiledSolver, TipIn, TorqueInput, simulate
    from drivetrain.simulation.manoeuvres import check_event_time

    with user_errors():
        car = _nonlinear(vehicle_from_cli(vehicle, modify), nonlinear)
        check_gear_flag(car, gear)
        v = _speed(speed, "m/s", "--speed", "km/h")
        om = _speed(engine_speed, "rad/s", "--engine-speed", "rpm")
        if v is None and om is None:
            v = 5.0  # 18 km/h
        trace = (TorqueInput.from_file(torque, channel) if torque is not None
                 else flag_quantity(step, "N*m", "--step", bare="N*m"))
        base = None if base_torque is None else flag_quantity(base_torque, "N*m",
                                                              "--base-torque", bare="N*m")
        if duration > 0:  # (a duration <= 0 is refused by TipIn itself)
            with as_flags({"t_tip": ("--t-tip", t_tip)}):
                check_event_time(t_tip, duration, "t_tip")  # the shuffle follows the tip-in
        man = TipIn(gear=gear, vehicle_speed=v, engine_speed=om, torque=trace, base_torque=base,
                    t_tip=t_tip, rise_time=rise_time, duration=duration)
        with as_flags({"t_tip": ("--t-tip", t_tip), "rise_time": ("--rise-time", rise_time),
                       "duration": ("--duration", duration), "rtol": ("--rtol", rtol)}):
            result = simulate(car, man, CompiledSolver(rtol=rtol))
        try:
            metrics = result.shuffle().to_dict()
        except ParameterError as exc:
            metrics = {"note": str(exc)}
        if out is not None:
            _write(out, result, metrics, plot)
    if as_json:
        print_json(result.to_dict())
        return
    console.print(result)
    table = Table(title="shuffle metrics")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for k, val in metrics.items():
        table.add_row(k, f"{val:.6g}" if isinstance(val, float) else str(val))
    console.print(table)


@simulate_app.command("steady")
def steady(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g")] = 5,
    engine_speed: Annotated[str, typer.Option(
        "--engine-speed", help="Engine speed (a bare number is rpm).")] = "1000 rpm",
    mean_torque: Annotated[str, typer.Option(
        "--mean-torque", help="Mean engine torque (a bare number is N*m).")] = "100 N*m",
    order: Annotated[list[str] | None, typer.Option(
        "--order", help="ORDER=AMPLITUDE, e.g. '1.5=120 N*m' (repeatable; a bare amplitude is "
                        "N*m).")] = None,
    torque: Annotated[Path | None, typer.Option(
        "--torque", help="One engine cycle of torque (CSV/MDF4) instead of --order.")] = None,
    channel: Annotated[str | None, typer.Option("--channel")] = None,
    duration: Annotated[float, typer.Option("--duration")] = 2.0,
    settle: Annotated[float, typer.Option("--settle")] = 1.0,
    modify: ModifyOpt = None,
    nonlinear: NonlinearOpt = None,
    out: OutOpt = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot")] = True,
    force: ForceOpt = False,
) -> None:
    """Steady operation at a fixed engine speed with a periodic torque (paper §4.5, Fig. 14).

    Example:

    \b
    drivetrain simulate steady --gear 5 --engine-speed 1000 --order "1.5=120 N*m"
    """
    from rich.table import Table

    from drivetrain.simulation import SteadyPeriodic, TorqueInput, simulate

    with user_errors():
        car = _nonlinear(vehicle_from_cli(vehicle, modify), nonlinear)
        check_gear_flag(car, gear)
        om = flag_quantity(engine_speed, "rad/s", "--engine-speed", bare="rpm", positive=True)
        mean = flag_quantity(mean_torque, "N*m", "--mean-torque", bare="N*m")
        if torque is not None:
            period = 2.0 * 2 * math.pi / om * car.engine.strokes / 4
            tq = TorqueInput.from_file(torque, channel, period=period)
        else:
            orders = {}
            for spec in order or [f"{car.engine.firing_order}=100 N*m"]:
                key, _, amp = spec.partition("=")
                try:
                    orders[float(key)] = flag_quantity(amp, "N*m", "--order", bare="N*m")
                except ValueError:
                    raise ParameterError("expected ORDER=AMPLITUDE", key="--order",
                                         value=spec) from None
            tq = TorqueInput.harmonic(mean, om, orders)
        with as_flags({"duration": ("--duration", duration), "settle": ("--settle", settle)}):
            result = simulate(car, SteadyPeriodic(gear=gear, engine_speed=om, torque=tq,
                                                  duration=duration, settle=settle))
        amp = result.amplitude("spring_torque")
        metrics = {f"amplitude_{s}": float(amp.sel(spring=s)) for s in amp["spring"].values}
        if out is not None:
            _write(out, result, metrics, plot)
    console.print(result)
    table = Table(title=f"spring torque amplitude after {settle} s [N m]")
    table.add_column("spring")
    table.add_column("amplitude", justify="right")
    for k, val in metrics.items():
        table.add_row(k.removeprefix("amplitude_"), f"{val:.3f}")
    console.print(table)


@simulate_app.command("launch")
def launch_cmd(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g")] = 1,
    engage_time: Annotated[float, typer.Option(
        "--engage-time", help="Clutch engagement ramp 0 -> 1 [s].")] = 1.0,
    t_engage: Annotated[float, typer.Option("--t-engage", help="Start of the engagement [s].")
                        ] = 0.2,
    pedal: Annotated[str, typer.Option(
        "--pedal", help="Driver torque demand after its ramp (a bare number is N*m).")] =
    "80 N*m",
    governor: Annotated[bool, typer.Option(
        "--governor/--no-governor", help="Idle-speed governor (PI on the engine speed).")] =
    True,
    duration: Annotated[float, typer.Option("--duration", help=DURATION_HELP)] = 3.0,
    modify: ModifyOpt = None,
    nonlinear: NonlinearOpt = None,
    out: OutOpt = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot")] = True,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    force: ForceOpt = False,
) -> None:
    """Launch from standstill through the clutch element: clutch energy, judder, time to lock.

    The clutch of the vehicle file is active (with the elements --nonlinear names).

    Example:

    \b
    drivetrain simulate launch --gear 1 --engage-time 0.8 --duration 2
    """
    from drivetrain.analysis.drivability import JUDDER_BAND_HZ, LaunchMetrics
    from drivetrain.simulation import Launch

    with user_errors():
        car = _nonlinear(vehicle_from_cli(vehicle, modify), nonlinear)
        check_gear_flag(car, gear)
        torque = flag_quantity(pedal, "N*m", "--pedal", bare="N*m", positive=True)
        window = 2.0 / JUDDER_BAND_HZ[0]  # the judder window ends this long before the end
        if not duration > t_engage + window:
            raise ParameterError(
                f"too short for the launch metrics: the judder window ends {window:g} s before "
                f"the end and starts after the engagement at {t_engage:g} s", key="--duration",
                value=duration, expected=f"> {t_engage + window:g} s")
        flags = {"pedal_torque": ("--pedal", pedal), "duration": ("--duration", duration),
                 "t_engage": ("--t-engage", t_engage),
                 "engage_time": ("--engage-time", engage_time),
                 "t_settle": ("--duration", duration)}
        with as_flags(flags):
            run = Launch(gear=gear, engage_time=engage_time, t_engage=t_engage,
                         pedal_torque=torque, governor=governor, duration=duration).run(car)
            metrics = {**run.metrics().to_dict(), "time_to_lock": run.time_to_lock}
        if out is not None:
            _write(out, run.result, metrics, plot)
    if as_json:
        print_json({**metrics, "events": run.result.events()})
        return
    console.print(run.result)
    _metrics_table("launch metrics", metrics, {**LaunchMetrics.UNITS, "time_to_lock": "s"})


@simulate_app.command("shift")
def shift_cmd(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    from_gear: Annotated[int, typer.Option("--from-gear")] = 1,
    to_gear: Annotated[int, typer.Option("--to-gear")] = 2,
    speed: Annotated[str, typer.Option(
        "--speed", help="Vehicle speed before the shift (a bare number is km/h).")] = "18 km/h",
    torque_after: Annotated[str, typer.Option(
        "--torque-after", help="Engine torque after the shift (a bare number is N*m).")] =
    "100 N*m",
    rev_match: Annotated[bool, typer.Option(
        "--rev-match/--no-rev-match", help="Bring the engine to the synchronous speed in "
                                           "neutral.")] = True,
    duration: Annotated[float, typer.Option("--duration", help=DURATION_HELP)] = 3.0,
    spring: Annotated[str, typer.Option(
        "--spring", help="Spring whose torque gives the shift time (the propshaft).")] = "c5",
    modify: ModifyOpt = None,
    nonlinear: NonlinearOpt = None,
    out: OutOpt = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot")] = True,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    force: ForceOpt = False,
) -> None:
    """Gear shift (ramp-down, clutch open, synchronisation, clutch close, ramp-up): shift time
    and jerk. With the clutch element active (--nonlinear) the clutch slips in and out.

    Example:

    \b
    drivetrain simulate shift --from-gear 1 --to-gear 2 --nonlinear c3 --duration 2
    """
    from drivetrain.analysis.drivability import ShiftMetrics, shift_of
    from drivetrain.simulation import GearShift

    with user_errors():
        car = _nonlinear(vehicle_from_cli(vehicle, modify), nonlinear)
        check_gear_flag(car, from_gear, "--from-gear", str(from_gear))
        check_gear_flag(car, to_gear, "--to-gear", str(to_gear))
        v = flag_quantity(speed, "m/s", "--speed", bare="km/h", positive=True)
        after = flag_quantity(torque_after, "N*m", "--torque-after", bare="N*m")
        _check_spring(car, from_gear, spring)
        with as_flags({"duration": ("--duration", duration), "to_gear": ("--to-gear", to_gear)}):
            run = GearShift(from_gear=from_gear, to_gear=to_gear, vehicle_speed=v,
                            torque_after=after, rev_match=rev_match, duration=duration).run(car)
        metrics = {**shift_of(run.result, spring).to_dict(),
                   "engagement_energy_lost_J": float(sum(s.energy_lost for s in run.switches))}
        if out is not None:
            _write(out, run.result, metrics, plot)
    if as_json:
        print_json({**metrics, "events": run.result.events()})
        return
    console.print(run.result)
    _metrics_table("shift metrics", metrics,
                   {**ShiftMetrics.UNITS, "engagement_energy_lost_J": "J"})


@simulate_app.command("tip-out")
def tip_out_cmd(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g")] = 1,
    speed: Annotated[str, typer.Option(
        "--speed", help="Vehicle speed (a bare number is km/h).")] = "18 km/h",
    torque_before: Annotated[str, typer.Option(
        "--torque-before", help="Drive torque before (a bare number is N*m).")] = "100 N*m",
    torque: Annotated[str, typer.Option(
        "--torque", help="Torque after the tip-out (a bare number is N*m).")] = "-45 N*m",
    duration: Annotated[float, typer.Option("--duration", help=DURATION_HELP)] = 2.0,
    spring: Annotated[str | None, typer.Option(
        "--spring", help="Lashed spring whose clunk is measured (default: of the springs with "
        "backlash, the one whose gap is crossed and closes last).")] = None,
    modify: ModifyOpt = None,
    nonlinear: NonlinearOpt = None,
    out: OutOpt = None,
    plot: Annotated[bool, typer.Option("--plot/--no-plot")] = True,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    force: ForceOpt = False,
) -> None:
    """Tip-out (load reversal): the clunk of the backlash crossing. The free flight, the torque
    rate at the closing and the jerk come from the model's right-hand side (independent of the
    output sample rate); without an active backlash element (--nonlinear) the metrics say so.

    Example:

    \b
    drivetrain simulate tip-out --gear 1 --nonlinear c6 --duration 1.5
    """
    from drivetrain.analysis.drivability import ClunkMetrics, clunk_of, clunk_spring
    from drivetrain.simulation import TipOut, simulate

    with user_errors():
        car = _nonlinear(vehicle_from_cli(vehicle, modify), nonlinear)
        check_gear_flag(car, gear)
        v = flag_quantity(speed, "m/s", "--speed", bare="km/h", positive=True)
        before = flag_quantity(torque_before, "N*m", "--torque-before", bare="N*m")
        after = flag_quantity(torque, "N*m", "--torque", bare="N*m")
        if spring is not None:
            _check_spring(car, gear, spring)
        t_tip = TipOut.t_tip  # the command's tip-out time (the dataclass default)
        if math.isfinite(duration) and 0.0 < duration <= t_tip:
            raise ParameterError(f"ends before the tip-out at {t_tip:g} s", key="--duration",
                                 value=duration, expected=f"> {t_tip:g} s")
        with as_flags({"duration": ("--duration", duration)}):
            result = simulate(car, TipOut(gear=gear, vehicle_speed=v, torque_before=before,
                                          torque=after, duration=duration))
        metrics: dict[str, float | str]
        try:
            metrics = {"spring": spring or clunk_spring(result)}
            metrics |= clunk_of(result, str(metrics["spring"])).to_dict()
        except ParameterError as exc:
            lashed = [n for n, law in car.available_nonlinear.items() if law.get("lash")]
            hint = (f" (activate the backlash with --nonlinear {','.join(lashed)})"
                    if lashed and result.model is not None
                    and not result.model.lash_springs else "")
            metrics = {"note": exc.reason + hint}
        if out is not None:
            _write(out, result, metrics, plot)
    if as_json:
        print_json({**metrics, "events": result.events()})
        return
    console.print(result)
    _metrics_table("clunk metrics", metrics, ClunkMetrics.UNITS)


@simulate_app.command("compare")
def compare(
    simulation: Annotated[Path, typer.Argument(
        help="result.nc of a simulation, or the folder that holds it.")],
    measurement: Annotated[Path, typer.Argument(
        help="CSV (a time column; units in brackets, 'acc [g]') or MDF4 file.")],
    channel: Annotated[str | None, typer.Option(
        "--channel", help="Measured channel or column (default: the only one).")] = None,
    variable: Annotated[str, typer.Option(
        "--variable", help="Simulated variable over time, e.g. engine_torque.")] =
    "acceleration",
    align: Annotated[bool, typer.Option(
        "--align/--no-align", help="Shift the measurement by the cross-correlation estimate "
                                   "of the time offset (always reported).")] = True,
    shift: Annotated[str | None, typer.Option(
        "--shift", help="Added to the measured time instead of the estimate, e.g. '-0.12' "
                        "(a bare number is seconds) or '-120 ms'.")] = None,
    lowpass: Annotated[str | None, typer.Option(
        "--lowpass", help="Zero-phase low-pass on both signals (Butterworth order 4, forward "
                          "and backward), e.g. '20' (a bare number is Hz) or '20 Hz'.")] =
    None,
    time_column: Annotated[str | None, typer.Option(
        "--time-column", help="CSV time column (default: time, t, time_ms, ...).")] = None,
    decimal: Annotated[str, typer.Option(
        "--decimal", help="Decimal separator of the CSV file ('.' or ',').")] = ".",
    out: Annotated[Path | None, typer.Option("--out", "-o", callback=check_out_file,
                                             help="Figure file (png/pdf).")] = None,
    as_json: Annotated[bool, typer.Option("--json")] = False,
    force: ForceOpt = False,
) -> None:
    """Overlay a measured channel on a simulated variable, converted to its unit and aligned in
    time; offset, frequency, peak-to-peak, decay and RMS errors."""
    import warnings

    from drivetrain.analysis.comparison import ComparisonWarning, compare_to_measurement
    from drivetrain.cli._common import err_console
    from drivetrain.io.measurements import load_measurement

    with user_errors():
        result = _load_simulation(simulation)
        shift_s = None if shift is None else flag_quantity(shift, "s", "--shift", bare="s")
        cutoff = (None if lowpass is None
                  else flag_quantity(lowpass, "Hz", "--lowpass", bare="Hz", positive=True))
        if decimal not in (".", ","):
            raise ParameterError("the decimal separator is '.' or ','", key="--decimal",
                                 value=decimal)
        channels = load_measurement(measurement, [channel] if channel else None,
                                    time_column=time_column, decimal=decimal)
        if channel is None and len(channels) != 1:
            raise ParameterError(f"name the channel: the file has {', '.join(channels)}",
                                 source=measurement, key="--channel")
        ch = channels[channel] if channel else next(iter(channels.values()))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ComparisonWarning)  # printed from comp.warnings
            comp = compare_to_measurement(result, ch, variable=variable, shift=shift_s,
                                          align=align, lowpass_hz=cutoff)
        if out is not None:
            import io

            from drivetrain.io import atomic_write_bytes

            fig = comp.plot()
            buf = io.BytesIO()
            fig.savefig(buf, format=out.suffix.lstrip(".") or "png", dpi=110)
            atomic_write_bytes(out, buf.getvalue())
    if as_json:
        for message in comp.warnings:
            err_console.print(f"warning: {message}", markup=False, highlight=False,
                              soft_wrap=True)
        print_json(comp.to_dict())
        return
    console.print(comp, markup=False, highlight=False, soft_wrap=True)  # warnings included


def _load_simulation(path: Path):
    """The :class:`SimulationResult` in a netCDF file (or in ``result.nc`` of a folder)."""
    import xarray as xr

    from drivetrain.simulation import SimulationResult

    if path.is_dir() and (path / "result.nc").is_file():
        path = path / "result.nc"
    if not path.exists():
        raise ParameterError("no such file", source=path)
    if not path.is_file():
        raise ParameterError("is not a file (a folder without result.nc)", source=path)
    try:
        with xr.open_dataset(path) as ds:
            data = ds.load()
    except Exception as exc:  # noqa: BLE001 - each backend raises its own types
        raise ParameterError(f"is not a netCDF file ({exc.__class__.__name__}); expected the "
                             "result.nc written by 'drivetrain simulate tip-in -o DIR'",
                             source=path) from None
    if "time" not in data.coords:
        raise ParameterError("is not a simulation result: it has no 'time' coordinate",
                             source=path)
    return SimulationResult(data)


@simulate_app.command("linearise")
def linearise_cmd(
    vehicle: VehicleArg = DEFAULT_VEHICLE,
    gears: Annotated[str, typer.Option("--gears", help="Comma-separated, default all.")] = "",
    engine_speed: Annotated[str, typer.Option(
        "--engine-speed", help="Engine speed of the operating point (a bare number is rpm).")] =
    "2000 rpm",
    torque: Annotated[str | None, typer.Option(
        "--torque", help="Engine torque at the operating point (a bare number is N*m; default: "
                         "level-road load).")] = None,
    modify: ModifyOpt = None,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Damped modes of the linearised full model beside the simplified chain (paper §4.1).

    Example:

    \b
    drivetrain simulate linearise --gears 1,5 --engine-speed 1500
    """
    from rich.table import Table

    from drivetrain.simulation.linearise import compare_with_simplified

    with user_errors():
        car = vehicle_from_cli(vehicle, modify)
        try:
            gear_list = [int(g) for g in gears.split(",") if g.strip()] or None
        except ValueError:
            raise ParameterError("expected comma-separated gear numbers", key="--gears",
                                 value=gears) from None
        for g in gear_list or ():
            check_gear_flag(car, g, "--gears", gears)
        om = flag_quantity(engine_speed, "rad/s", "--engine-speed", bare="rpm", positive=True)
        tq = None if torque is None else flag_quantity(torque, "N*m", "--torque", bare="N*m")
        comp = compare_with_simplified(car, gear_list, engine_speed=om, torque=tq)
    frame = comp.table()
    if as_json:
        print_json(comp.to_dict()["modes"])
        return
    table = Table(title=f"{car.name}: simplified chain vs linearised full model at "
                        f"{engine_speed}")
    for col in ("gear", "mode", "f_simplified", "f_detailed", "damping_ratio", "shift", "mac",
                "label"):
        table.add_column(col, justify="left" if col == "label" else "right")
    for row in frame.itertuples():
        table.add_row(str(row.gear), str(row.mode), f"{row.f_simplified:.3f}",
                      f"{row.f_detailed:.3f}", f"{row.damping_ratio:.4f}",
                      f"{row.shift * 100:+.1f} %", f"{row.mac:.3f}", str(row.label))
    console.print(table)
