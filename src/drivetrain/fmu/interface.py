"""The interface of a drivetrain FMU: its inputs, outputs and parameters, names as written and
SI units (no pythonfmu needed: the builder, the slave and the docs share it)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["CONFIG_FILE", "UNIT_BASES", "FmuInterface", "Signal", "clutch_springs", "interface_of"]

CONFIG_FILE = "drivetrain_fmu.json"
"""The FMU's resource that says what to build: vehicle, gear, modification, non-linear
elements, start values and solver settings."""

UNIT_BASES: dict[str, dict[str, int]] = {
    "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "m/s": {"m": 1, "s": -1},
    "m/s^2": {"m": 1, "s": -2}, "1": {}, "N*m": {"kg": 1, "m": 2, "s": -2},
    "kg*m^2": {"kg": 1, "m": 2}, "N*m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "N*m*s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "s": {"s": 1},
}
"""SI base-unit exponents of every unit the interface declares (FMI 2.0 ``BaseUnit``)."""


@dataclass(frozen=True)
class Signal:
    """One FMU variable."""

    name: str
    unit: str
    description: str
    start: float = 0.0
    key: str = ""
    """The vehicle parameter it sets (parameters only; ``c3[2]`` for a per-gear one)."""


@dataclass(frozen=True)
class FmuInterface:
    """Inputs, outputs and parameters of the FMU of one vehicle in one gear."""

    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    parameters: tuple[Signal, ...]
    nonlinear: str | None = None

    def vehicle_values(self, values: dict[str, float]) -> dict[str, float]:
        """The vehicle parameters (file keys) of the FMU parameter ``values``."""
        return {p.key: float(values[p.name]) for p in self.parameters}

    def activate(self, vehicle: Vehicle) -> Vehicle:
        """``vehicle`` with the non-linear elements of the build active."""
        if self.nonlinear is None:
            return vehicle
        spec = self.nonlinear.strip()
        names = [] if spec == "all" else [n.strip() for n in spec.split(",") if n.strip()]
        return vehicle.with_nonlinear_elements(*names)

    def names(self) -> list[str]:
        return [s.name for s in (*self.inputs, *self.outputs, *self.parameters)]


_KIND_UNITS = {"inertia": "kg*m^2", "stiffness": "N*m/rad", "damping": "N*m*s/rad"}


def interface_of(vehicle: Vehicle, gear: int, nonlinear: str | None = None) -> FmuInterface:
    """The FMU interface of ``vehicle`` in ``gear``.

    Inputs ``engine_torque`` [N*m], ``grade`` [rad], with ``[brakes]`` ``brake_torque``
    [N*m] (kinetic, per braked rim) and, with an active clutch element, ``clutch_engagement``
    [1] (its capacity times this factor); outputs ``engine_speed``,
    ``wheel_speed`` (mean of the driven rims) [rad/s], ``vehicle_speed`` [m/s],
    ``vehicle_acceleration`` [m/s^2], ``NAME.torque`` [N*m] and ``NAME.twist`` [rad] of every
    spring; parameters: every inertia, stiffness and damping of the file under its key (a
    per-gear value: that of ``gear``).
    """
    vehicle.check_gear(gear)
    inputs = [
        Signal("engine_torque", "N*m", "engine torque on the crankshaft node"),
        Signal("grade", "rad", "road grade added to the grade that holds "
                               "initial_vehicle_speed under the engine torque at the start"),
    ]
    if getattr(vehicle, "brakes", None) is not None:
        inputs.append(Signal("brake_torque", "N*m", "kinetic brake torque on every braked "
                                                    "rim (the [brakes] of the vehicle file)"))
    probe = FmuInterface((), (), (), nonlinear)
    if clutch_springs(probe.activate(vehicle), gear):
        inputs.append(Signal("clutch_engagement", "1", "engagement of the clutch: its "
                                                       "capacity times this factor", 1.0))
    outputs = [
        Signal("engine_speed", "rad/s", f"speed of {vehicle.engine.torque_node}"),
        Signal("wheel_speed", "rad/s", "mean speed of the driven rims"),
        Signal("vehicle_speed", "m/s", "longitudinal vehicle speed"),
        Signal("vehicle_acceleration", "m/s^2", "longitudinal vehicle acceleration"),
    ]
    for name in vehicle.network(gear).spring_names:
        outputs.append(Signal(f"{name}.torque", "N*m", f"torque through {name}"))
        outputs.append(Signal(f"{name}.twist", "rad", f"twist of {name}"))
    parameters = []
    for key, info in vehicle.info.items():
        unit = _KIND_UNITS.get(info.kind)
        if unit is None:
            continue
        value: Any = vehicle.values[key]
        target = key
        if info.per_gear:
            value = value[gear - 1]
            target = f"{key}[{gear}]"
        parameters.append(Signal(key, unit, f"{info.title} ({info.kind})", float(value),
                                 target))
    return FmuInterface(tuple(inputs), tuple(outputs), tuple(parameters), nonlinear)


def clutch_springs(vehicle: Vehicle, gear: int) -> list[str]:
    """The springs of ``vehicle`` in ``gear`` whose law is an active clutch (a series
    friction element)."""
    return [s.name for s in vehicle.network(gear).springs
            if s.friction is not None and s.friction.series]
