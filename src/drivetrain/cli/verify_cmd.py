"""``drivetrain verify``: the palliation measures checked by time simulation (paper §4.5)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    check_gear_flag,
    check_out_dir,
    console,
    print_json,
    user_errors,
    vehicle_from_cli,
)


def register(app: typer.Typer) -> None:
    app.command("verify")(verify)


def verify(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    engine: Annotated[str, typer.Option(
        "--engine", help="Engine model: built-in name (three-cylinder, six-cylinder) or a TOML "
                         "file.")] = "three-cylinder",
    modify: Annotated[list[str] | None, typer.Option(
        "--variant", "-v", help="Extra variant 'name: expression' beside the stored "
                                "modifications (repeatable).")] = None,
    tip_in_rpm: Annotated[float, typer.Option(
        "--tip-in-rpm", help="Engine speed before the tip-in [rpm].")] = 1500.0,
    ci_rpm: Annotated[float, typer.Option(
        "--ci-rpm", help="Engine speed of the cyclic irregularity run [rpm].")] = 1000.0,
    shuffle_gear: Annotated[int, typer.Option("--shuffle-gear", help="Gear of the tip-in.")] = 1,
    ci_gear: Annotated[int, typer.Option("--ci-gear", help="Gear of the steady run.")] = 5,
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Write the results (netCDF), tables (CSV) and figures to this folder.")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Verify the measures with the detailed models (paper §4.5).

    Tip-in in 1st gear driven by the thermodynamic engine, coupled to the drivetrain by a
    fixed-point iteration on the crank speed (shuffle metrics of every variant, Figures 12, 13,
    15), and steady operation at 1000 rpm in 5th gear under the crank-angle resolved engine
    torque (torque amplitude of every shaft, Figures 14, 16). Every variant sees the same
    engine excitation. Example:

    \b
    drivetrain verify -o verification
    """
    from rich.table import Table

    from drivetrain.engine import load_engine
    from drivetrain.io import atomic_output_dir
    from drivetrain.methodology.variants import variants as make_variants
    from drivetrain.methodology.verification import verify_cyclic_irregularity, verify_shuffle
    from drivetrain.plotting.save import save_figure
    from drivetrain.plotting.verification import (
        amplitude_bars,
        cyclic_irregularity_figure,
        engine_torque_figure,
        shuffle_figure,
    )

    with user_errors():
        car = vehicle_from_cli(vehicle)
        check_gear_flag(car, shuffle_gear, "--shuffle-gear")
        check_gear_flag(car, ci_gear, "--ci-gear")
        variants = make_variants(car, tuple(modify or ()))
        model = load_engine(engine)
        with console.status("tip-in: engine and drivetrain coupled ..."):
            shuffle = verify_shuffle(car, model, variants=variants, gear=shuffle_gear,
                                     engine_speed_rpm=tip_in_rpm)
        with console.status(f"steady operation at {ci_rpm:g} rpm ..."):
            ci = verify_cyclic_irregularity(car, model, variants=variants, gear=ci_gear,
                                            engine_speed_rpm=ci_rpm)
        if out is not None:
            with atomic_output_dir(out) as tmp:
                shuffle.to_netcdf(tmp / "shuffle.nc")
                ci.to_netcdf(tmp / "cyclic_irregularity.nc")
                shuffle.metrics().to_csv(tmp / "shuffle_metrics.csv", index=False,
                                         lineterminator="\n")
                ci.amplitudes().to_csv(tmp / "torque_amplitudes.csv", lineterminator="\n")
                for name, fig in (("tip-in-torque", engine_torque_figure(shuffle)),
                                  ("shuffle", shuffle_figure(shuffle)),
                                  ("cyclic-irregularity", cyclic_irregularity_figure(ci)),
                                  ("torque-amplitudes", amplitude_bars(ci))):
                    save_figure(fig, tmp / f"fig-{name}")
    metrics = shuffle.metrics()
    amplitudes = ci.amplitudes()
    if as_json:
        print_json({**shuffle.to_dict(), "cyclic_irregularity": ci.to_dict()})
        return
    table = Table(title=f"tip-in, gear {shuffle_gear}, {tip_in_rpm:g} rpm, engine {model.name}")
    for column in ("variant", "shuffle [Hz]", "first p2p / mean", "damping ratio",
                   "rise time [ms]"):
        table.add_column(column)
    for row in metrics.itertuples():
        table.add_row(row.variant, f"{row.frequency:.2f}", f"{row.peak_to_peak_relative:.0%}",
                      f"{row.damping_ratio:.3f}", f"{1000 * row.rise_time:.0f}")
    console.print(table)
    table = Table(title=f"torque amplitude [N m] at {ci_rpm:g} rpm, gear {ci_gear} "
                        f"(shaft of the figure: {ci.shaft})")
    table.add_column("variant")
    for spring in amplitudes.columns:
        table.add_column(str(spring), justify="right")
    for name, row in amplitudes.iterrows():
        table.add_row(str(name), *(f"{v:.1f}" for v in row.values))
    console.print(table)
    if out is not None:
        console.print(f"written to [bold]{out}[/]")
