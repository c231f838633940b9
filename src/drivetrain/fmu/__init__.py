"""FMI 2.0 co-simulation export of the non-linear drivetrain (pythonfmu).

:func:`build_fmu` writes an FMU whose slave (:class:`drivetrain.fmu.slave.DrivetrainSlave`)
runs the compiled simulation of :mod:`drivetrain.simulation` with its own error-controlled
integrator between the communication points; the interface is
:func:`drivetrain.fmu.interface.interface_of`.

The FMU carries the vehicle file, the build settings and pythonfmu's Python sources, but not
Python: its binary (pythonfmu's) runs the slave in the Python interpreter of the importing
process, which must be able to import ``drivetrain`` (with numpy, scipy, numba) - FMPy in a
Python that has this package installed, or a tool that embeds such a Python. A start without it
fails at instantiation with an ``ImportError`` that names what is missing.

pythonfmu is imported only here, when an FMU is built (and by the slave when one runs).
"""

from __future__ import annotations

import json
import math
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from drivetrain.errors import ParameterError
from drivetrain.fmu.interface import CONFIG_FILE, FmuInterface, interface_of

__all__ = ["ENTRY_SCRIPT", "MODEL_NAME", "build_fmu", "fmu_interface"]

MODEL_NAME = "Drivetrain"
"""``modelName`` and ``modelIdentifier`` of every FMU (the name of its binary)."""

ENTRY_SCRIPT = '''"""Entry point of a drivetrain FMU (written by 'drivetrain export fmu')."""

try:
    import drivetrain.fmu.slave as _slave
except ImportError as _exc:
    raise ImportError(
        "this FMU runs the Python package 'drivetrain' (and numpy, scipy, numba, pythonfmu) in "
        "the importing tool's Python, which cannot import it (" + str(_exc) + "): install "
        "drivetrain into that Python (pip install drivetrain) or run the FMU with FMPy from a "
        "Python that has it") from _exc

# pythonfmu 0.7's binary runs this file a second time in the module's namespace and then
# releases one reference to that namespace it does not own; every run pins one more, so the
# namespace outlives every instantiation
_slave.pin(globals())


class Drivetrain(_slave.DrivetrainSlave):
    """The drivetrain of this FMU (vehicle and gear: resources/drivetrain_fmu.json)."""
'''


def _pythonfmu() -> Any:
    try:
        import pythonfmu
    except ImportError:
        raise ParameterError("building an FMU needs the Python package 'pythonfmu', which "
                             "cannot be imported: install it (pip install pythonfmu)") from None
    return pythonfmu


def fmu_interface(vehicle: Any, gear: int, nonlinear: str | None = None) -> FmuInterface:
    """The interface :func:`build_fmu` gives ``vehicle`` in ``gear`` (see
    :func:`~drivetrain.fmu.interface.interface_of`)."""
    return interface_of(vehicle, gear, nonlinear)


def build_fmu(vehicle: str | Path, gear: int, out: str | Path, *, modify: str | None = None,
              nonlinear: str | None = None, initial_vehicle_speed: float = 10.0,
              engine_torque: float | None = None,
              solver: dict[str, Any] | None = None,
              anti_jerk: dict[str, float] | None = None) -> Path:
    """Write an FMI 2.0 co-simulation FMU of ``vehicle`` in ``gear`` to ``out`` (atomically).

    Parameters
    ----------
    vehicle
        Built-in vehicle name or vehicle TOML file (copied into the FMU).
    gear
        The engaged gear.
    out
        The ``.fmu`` file.
    modify
        Modification expression or stored modification name.
    nonlinear
        Non-linear elements to activate (``"all"`` or names, as ``simulate --nonlinear``).
    initial_vehicle_speed
        Start value of the parameter of the same name [m/s].
    engine_torque
        Start value of the ``engine_torque`` input [N*m]; default the level-road load at
        ``initial_vehicle_speed``.
    solver
        Keyword arguments of the :class:`~drivetrain.simulation.CompiledSolver` inside
        (``rtol``, ``atol_torque``, ``atol_speed``, ``h_max``, ``method``).
    anti_jerk
        Start values of the parameters of the anti-jerk controller inside
        (:class:`~drivetrain.simulation.control.SpeedDifferenceDamper`): ``gain`` (default 0,
        no controller), ``sample_time`` (0.01 s), ``delay`` (1 sample), ``ratio`` (default the
        gear's engine over driven-wheel speed).

    Returns
    -------
    pathlib.Path
        ``out``.
    """
    from drivetrain.io.atomic import atomic_write_bytes
    from drivetrain.simulation import CompiledSolver, DrivetrainModel, steady_state
    from drivetrain.vehicles import load_vehicle

    pythonfmu = _pythonfmu()
    out = Path(out)
    if out.suffix.lower() != ".fmu":
        raise ParameterError("an FMU file ends in .fmu", key="out", value=str(out),
                             expected=".fmu")
    if not (math.isfinite(initial_vehicle_speed) and initial_vehicle_speed > 0.0):
        raise ParameterError("must be positive (the steady state the run starts from)",
                             key="initial_vehicle_speed", value=initial_vehicle_speed,
                             expected="m/s")
    car = load_vehicle(vehicle)
    if modify:
        car = car.modify(modify)
    spec = interface_of(car, gear, nonlinear)
    active = spec.activate(car)
    CompiledSolver(**(solver or {}))._kernel()  # refuse unknown solver settings now
    model = DrivetrainModel.from_vehicle(active, gear)
    if engine_torque is None:
        engine_torque = float(steady_state(model, vehicle_speed=initial_vehicle_speed).torque)
    else:  # the start must be a steady state (the grade is solved)
        steady_state(model, vehicle_speed=initial_vehicle_speed, torque=float(engine_torque))
    steady0 = steady_state(model, vehicle_speed=initial_vehicle_speed)
    ws = model.slices()[1]
    ratio = float(model.engine_speed(steady0.y)) / float(
        sum(model.wheel_map @ steady0.y[ws]) / max(len(model.wheel_nodes), 1))
    controller = {"gain": 0.0, "sample_time": 0.01, "delay": 1.0, "ratio": ratio,
                  **(anti_jerk or {})}
    from drivetrain.simulation.control import SpeedDifferenceDamper

    SpeedDifferenceDamper(controller["gain"], controller["ratio"], controller["sample_time"],
                          int(controller["delay"]))  # refuse bad settings now
    source = Path(str(vehicle))
    from_file = source.suffix.lower() == ".toml" and source.is_file()
    config = {"vehicle": str(vehicle) if not from_file else source.name,
              "vehicle_file": "vehicle.toml" if from_file else None, "gear": int(gear),
              "modify": modify, "nonlinear": nonlinear,
              "initial_vehicle_speed": float(initial_vehicle_speed),
              "engine_torque": float(engine_torque), "solver": dict(solver or {}),
              "anti_jerk": {k: float(v) for k, v in controller.items()}}
    saved_path = list(sys.path)
    with tempfile.TemporaryDirectory(prefix="drivetrain-fmu-") as tmp:
        work = Path(tmp)
        src = work / "src"
        src.mkdir()
        script = src / "drivetrain_fmu.py"
        script.write_text(ENTRY_SCRIPT, encoding="utf-8")
        (src / CONFIG_FILE).write_text(json.dumps(config, indent=2) + "\n", encoding="utf-8")
        files = [src / CONFIG_FILE]
        if from_file:
            shutil.copyfile(source, src / "vehicle.toml")
            files.append(src / "vehicle.toml")
        try:
            built = pythonfmu.FmuBuilder.build_FMU(script, dest=work / "build" / "x.fmu",
                                                   project_files=files)
        finally:
            sys.path[:] = saved_path  # the builder puts its temporary folder on the path
            sys.modules.pop("drivetrain_fmu", None)
        data = _normalised_zip(Path(built))
    return atomic_write_bytes(out, data)


def _normalised_zip(path: Path) -> bytes:
    """The archive with its entries sorted and dated 1980-01-01 (same build, same bytes)."""
    import io
    import zipfile

    buffer = io.BytesIO()
    with zipfile.ZipFile(path) as src, zipfile.ZipFile(buffer, "w") as dst:
        for name in sorted(src.namelist()):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            dst.writestr(info, src.read(name))
    return buffer.getvalue()
