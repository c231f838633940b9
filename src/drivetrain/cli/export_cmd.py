"""``drivetrain export``: the drivetrain for other tools (a state-space model, an FMU)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    DEFAULT_VEHICLE,
    ForceOpt,
    as_flags,
    check_gear_flag,
    check_out_file,
    console,
    user_errors,
    vehicle_from_cli,
)
from drivetrain.errors import ParameterError

export_app = typer.Typer(help="Export the drivetrain for other tools: a state-space model "
                              "(.npz, .mat, .json) or an FMI 2.0 co-simulation FMU.",
                         no_args_is_help=True)


def register(app: typer.Typer) -> None:
    app.add_typer(export_app, name="export")


def _suffix(out: Path, allowed: tuple[str, ...]) -> None:
    if out.suffix.lower() not in allowed:
        raise ParameterError("unknown file type", key="--out", value=str(out),
                             expected=" or ".join(allowed))


@export_app.command("statespace")
def statespace(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g", help="Engaged gear.")] = 1,
    out: Annotated[Path, typer.Option(
        "--out", "-o", callback=check_out_file,
        help="The file: .npz (NumPy), .mat (MATLAB: A, B, C, D and the names) or .json.")] =
    Path("statespace.npz"),
    boundary: Annotated[str, typer.Option(
        "--boundary", help="'chain' (simplified chain of paper §4.1, rims fixed) or "
                           "'linearised' (full model with tires about steady driving).")] =
    "chain",
    damping: Annotated[str, typer.Option(
        "--damping", "-d", help="Damping that acts, as for 'drivetrain response': "
                                "'elements', 'zeta=0.05', 'rayleigh=ALPHA,BETA', ...")] =
    "elements",
    input_: Annotated[list[str] | None, typer.Option(
        "--input", help="Input (repeatable): engine_torque or NODE.torque [N*m]; default "
                        "engine_torque.")] = None,
    output: Annotated[list[str] | None, typer.Option(
        "--output", help="Output (repeatable): SPRING (its torque [N*m]), SPRING.twist [rad], "
                         "NODE.speed [rad/s], engine_speed; chain: NODE.angle [rad]; "
                         "linearised: wheel_speed, vehicle_speed [m/s], vehicle_acceleration "
                         "[m/s^2]. Default every spring torque.")] = None,
    rpm: Annotated[float, typer.Option(
        "--rpm", help="Linearised boundary: engine speed of the operating point [rpm].")] =
    2000.0,
    torque: Annotated[float | None, typer.Option(
        "--torque", help="Linearised boundary: engine torque of the operating point [N*m] "
                         "(default: the level-road load).")] = None,
    modify: Annotated[str | None, typer.Option(
        "--modify", "-m", help="Modification expression or stored modification name.")] = None,
    force: ForceOpt = False,
) -> None:
    """A linear state-space model dx/dt = A x + B u, y = C x + D u of the drivetrain.

    The same matrices as 'drivetrain response' (the network's M, C, D; for the linearised
    boundary the analytic Jacobian of the full model), with named inputs, outputs and states
    and their SI units. Examples:

    \b
    drivetrain export statespace --gear 1 --output c7 --output j2.speed -o sys.npz
    drivetrain export statespace -g 3 --boundary linearised --output vehicle_acceleration -o sys.mat
    """
    from drivetrain.response.statespace import linear_model, save_state_space

    flags = {"inputs": ("--input", None), "outputs": ("--output", None),
             "boundary": ("--boundary", boundary), "damping": ("--damping", damping),
             "operating_rpm": ("--rpm", rpm), "gear": ("--gear", gear)}
    with user_errors():
        _suffix(out, (".npz", ".mat", ".json"))
        car = vehicle_from_cli(vehicle, modify)
        check_gear_flag(car, gear)
        with as_flags(flags):
            model = linear_model(car, gear, boundary=boundary, damping=damping,
                                 inputs=input_, outputs=output, operating_rpm=rpm,
                                 operating_torque=torque)
        save_state_space(model, out)
    console.print(f"wrote {out}: {len(model.states)} states, inputs "
                  f"{', '.join(model.inputs)}; outputs {', '.join(model.outputs)}",
                  highlight=False, soft_wrap=True)


@export_app.command("fmu")
def fmu(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    gear: Annotated[int, typer.Option("--gear", "-g", help="Engaged gear.")] = 1,
    out: Annotated[Path, typer.Option(
        "--out", "-o", callback=check_out_file, help="The FMU file (.fmu).")] =
    Path("drivetrain.fmu"),
    nonlinear: Annotated[str | None, typer.Option(
        "--nonlinear", help="Activate the vehicle file's non-linear elements (backlash, "
                            "clutch, DMF curve, tire relaxation): 'all', or a comma-separated "
                            "subset, e.g. '--nonlinear c6,tire'.")] = None,
    speed: Annotated[float, typer.Option(
        "--speed", help="Start value of the parameter initial_vehicle_speed [m/s].")] = 10.0,
    modify: Annotated[str | None, typer.Option(
        "--modify", "-m", help="Modification expression or stored modification name.")] = None,
    force: ForceOpt = False,
) -> None:
    """An FMI 2.0 co-simulation FMU of the non-linear drivetrain, tires and vehicle.

    The compiled simulation steps with its own error-controlled integrator between the
    communication points. Inputs engine_torque [N*m], grade [rad], brake_torque [N*m] (with
    [brakes]) and clutch_engagement [1] (with an active clutch); outputs engine_speed,
    wheel_speed [rad/s], vehicle_speed [m/s], vehicle_acceleration [m/s^2], NAME.torque [N*m]
    and NAME.twist [rad] of every spring; parameters: every inertia, stiffness and damping and
    initial_vehicle_speed [m/s]. The FMU runs in the importing tool's Python, which needs the
    package installed (FMPy from such a Python works). Example:

    \b
    drivetrain export fmu --gear 1 --nonlinear c6 -o car.fmu
    """
    from drivetrain.fmu import build_fmu

    flags = {"out": ("--out", str(out)), "initial_vehicle_speed": ("--speed", speed),
             "gear": ("--gear", gear)}
    with user_errors():
        _suffix(out, (".fmu",))
        car = vehicle_from_cli(vehicle, modify)
        check_gear_flag(car, gear)
        if nonlinear is not None:
            from drivetrain.cli.simulate_cmd import _nonlinear

            _nonlinear(car, nonlinear)  # a bad name: one line naming --nonlinear
        with as_flags(flags):
            build_fmu(vehicle, gear, out, modify=modify, nonlinear=nonlinear,
                      initial_vehicle_speed=speed)
    console.print(f"wrote {out}: FMI 2.0 co-simulation, {car.name} in gear {gear}"
                  + (f", non-linear {nonlinear}" if nonlinear else ""), highlight=False)
