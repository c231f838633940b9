"""Brake manoeuvres with the wheel brakes of :mod:`drivetrain.vehicles.brakes`.

:class:`BrakeStop`
    Steady driving at ``vehicle_speed`` in ``gear`` (the road-load torque), then the engine
    torque falls to ``engine_torque`` and the brakes are applied along a normalised table
    ``f(t)`` (default a ramp 0 -> ``application`` over ``apply_time`` from ``t_brake``); the
    brakes slip (Jenkins elements, kinetic torque ``f T_max`` per rim) until the rims stop,
    then stick and hold. For a constant brake torque ``T_b`` per rim on ``n`` rims and no
    road load the car decelerates as one rigid body,
    ``a = (n T_b / r) / (m_eq + J_eq / r^2)``, ``J_eq`` the drivetrain's inertia referred to
    the rims, and stops within ``v^2 / (2 a)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.simulation.initial import steady_state
from drivetrain.simulation.manoeuvres import Prepared, _times
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import System
    from drivetrain.vehicles.brakes import Brakes

__all__ = ["BrakeStop", "rigid_rim_inertia"]


def rigid_rim_inertia(model: DrivetrainModel) -> float:
    """``J_eq`` [kg*m^2]: the kinetic energy ``2 E / omega^2`` of the untwisted drivetrain
    turning with every rim at ``omega`` (the rigid-body motion with equal rims)."""
    net = model.network
    rows = [net.node_map(w) for w in model.wheel_nodes]
    g = net.twist_map
    a = np.vstack([g, *rows])
    b = np.concatenate([np.zeros(g.shape[0]), np.ones(len(rows))])
    w, *_ = np.linalg.lstsq(a, b, rcond=None)
    if not np.allclose(a @ w, b, atol=1e-9):
        raise ParameterError("the drivetrain has no rigid motion with equal rims",
                             key="wheel_nodes", value=model.wheel_nodes)
    return float(w @ model.M @ w)


@dataclass(frozen=True)
class BrakeStop:
    """Brake stop from ``vehicle_speed`` (module docstring); a
    :class:`~drivetrain.simulation.manoeuvres.Prepared` for :func:`~drivetrain.simulation.simulate`.

    Parameters
    ----------
    gear, vehicle_speed
        Gear and initial speed [m/s].
    engine_torque
        Engine torque during the stop [N*m] (0: declutched engine without drag).
    t_brake, apply_time
        Start [s] and length [s] of the brake application ramp.
    application
        Final normalised application [1] (of ``max_torque``).
    table
        ``(times [s], f [1])``: the normalised application instead of the ramp.
    brakes
        The brakes (None: the vehicle file's ``[brakes]``).
    duration, sample_rate
        Simulated time [s] and output samples per second [Hz].
    """

    gear: int = 1
    vehicle_speed: float = 10.0
    engine_torque: float = 0.0
    t_brake: float = 0.2
    apply_time: float = 0.05
    application: float = 1.0
    table: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    brakes: Brakes | None = None
    duration: float = 3.0
    sample_rate: float = 1000.0

    def application_table(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t [s], f [1])``."""
        if self.table is not None:
            return np.asarray(self.table[0], dtype=float), np.asarray(self.table[1], dtype=float)
        if not (self.apply_time > 0 and self.t_brake >= 0 and 0 <= self.application <= 1):
            raise ParameterError("the ramp needs apply_time > 0, t_brake >= 0 and an "
                                 "application in [0, 1]", key="application",
                                 value=(self.t_brake, self.apply_time, self.application))
        return (np.array([0.0, self.t_brake, self.t_brake + self.apply_time]),
                np.array([0.0, 0.0, float(self.application)]))

    def prepare(self, system: System) -> Prepared:
        from drivetrain.vehicles.brakes import braked_model

        if isinstance(system, DrivetrainModel):
            model, brakes = system, self.brakes
        else:
            model = DrivetrainModel.from_vehicle(system, self.gear)
            brakes = self.brakes or system.brakes
        if brakes is None:
            raise ParameterError("the vehicle has no brakes: add a [brakes] section",
                                 source=getattr(system, "path", None), key="brakes")
        if not (math.isfinite(self.vehicle_speed) and self.vehicle_speed > 0):
            raise ParameterError("must be positive", key="vehicle_speed",
                                 value=self.vehicle_speed, expected="m/s")
        _times(self.duration, self.sample_rate, model)  # refused before the steady state
        steady = steady_state(model, vehicle_speed=self.vehicle_speed)
        t_f, f = self.application_table()
        braked = braked_model(steady.model, brakes, t_f, f)
        # the state by name; the released brakes start untwisted and unloaded
        names = steady.model.state_names
        y0 = np.array([steady.y[names.index(n)] if n in names else 0.0
                       for n in braked.state_names])
        t_tip = self.t_brake
        torque = TorqueInput.table([t_tip, t_tip + max(self.apply_time, 1e-6)],
                                   [steady.torque, float(self.engine_torque)],
                                   source="<brake stop>")
        attrs = {"manoeuvre": "brake-stop", "initial_vehicle_speed_mps": self.vehicle_speed,
                 "brake_max_torque_Nm": brakes.max_torque, "t_brake_s": self.t_brake,
                 "base_torque_Nm": steady.torque}
        return Prepared(braked, y0, torque, _times(self.duration, self.sample_rate, braked),
                        steady,
                        attrs)
