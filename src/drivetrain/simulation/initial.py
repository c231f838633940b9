"""True steady states: the start of a manoeuvre, with nothing oscillating.

Steady driving in a gear at vehicle speed ``v`` (or engine speed ``Omega``) under a constant engine
torque ``T``: every speed is constant and kinematically consistent, so the drivetrain turns as a
rigid body, ``w = omega_rim * w_1`` with ``G w_1 = 0`` and ``h_i . w_1 = 1`` for every rim. Then

* the tires carry the road load, ``sum F_i = F_drag(v) + F_roll(v) + W sin(theta)`` (``dv/dt = 0``),
  shared equally, each at the load of eq. (5) (which depends on that force);
* each tire's slip solves ``F_MF(s, F_load / n) = F_i`` on the rising branch of the curve, and the
  rim speed follows from eq. (4) (regularised): ``r omega = v / (1 - s)`` above the floor speed
  (with tire relaxation ``r omega = v (1 + s)``, the tread deflection ``u = sigma s``);
* power balance fixes the torque, ``T = r sum F_i / rho`` with ``rho = k_e . w_1`` the total ratio;
* the spring preloads solve the static balance ``G^T tau = k_e T - r sum_i h_i F_i`` (exact: the
  right side is orthogonal to the rigid motions), ``z = tau / c`` (non-linear springs:
  :meth:`DrivetrainModel.twists_from_torques`, backlash in contact on the loaded flank, clutch
  locked, a parallel friction branch unloaded).

If the torque is prescribed instead (a part-load torque above the level-road load), the road grade
``theta`` is solved so that the vehicle holds its speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from drivetrain.errors import ParameterError, SimulationError
from drivetrain.simulation.model import DrivetrainModel

__all__ = ["SteadyState", "rigid_motion", "steady_state"]


@dataclass(frozen=True)
class SteadyState:
    """A steady operating point: the state ``y`` and the figures that define it."""

    model: DrivetrainModel
    """The model (with the solved road grade, when the torque was prescribed)."""
    y: np.ndarray
    torque: float
    """Engine torque [N*m]."""
    vehicle_speed: float
    engine_speed: float
    grade: float
    slip: float
    tire_force: float
    """Force per driven tire [N]."""
    axle_load: float
    """Driven-axle load [N]."""


def rigid_motion(model: DrivetrainModel) -> np.ndarray:
    """``w_1``: the generalised speeds of a rigid rotation with every rim at 1 rad/s."""
    g = model.G
    _, sv, vt = np.linalg.svd(g)
    rank = int(np.sum(sv > 1e-12 * max(sv.max(initial=0.0), 1.0)))
    null = vt[rank:].T
    if null.shape[1] == 0 or not model.wheel_nodes:
        raise ParameterError("the network has no rigid rotation through the rims (rims fixed?)",
                             key="wheel_nodes", value=model.wheel_nodes)
    a, *_ = np.linalg.lstsq(model.wheel_map @ null, np.ones(len(model.wheel_nodes)), rcond=None)
    w1 = null @ a
    if not np.allclose(model.wheel_map @ w1, 1.0, atol=1e-10):
        raise ParameterError("the rims cannot turn at one speed as a rigid body",
                             key="wheel_nodes", value=model.wheel_nodes)
    return w1


def _preloads(model: DrivetrainModel, torque: float, forces: np.ndarray) -> np.ndarray:
    rhs = model.k_eng * torque
    if model.wheel_nodes:
        rhs = rhs - model.radius * (model.wheel_map.T @ forces)
    tau, *_ = np.linalg.lstsq(model.G.T, rhs, rcond=None)
    residual = np.max(np.abs(model.G.T @ tau - rhs))
    if residual > 1e-8 * max(1.0, np.max(np.abs(rhs))):
        raise SimulationError(f"no static balance of the springs (residual {residual:.3g} N*m)")
    return tau


def _road_state(model: DrivetrainModel, v: float) -> tuple[float, float, float, float]:
    """Force per tire, load, slip and rim speed for steady driving at ``v`` on ``model``'s road."""
    veh, tire = model.vehicle, model.tire
    # only called for models with wheel nodes: DrivetrainModel.__init__ requires both then
    assert veh is not None and tire is not None
    n_w = len(model.wheel_nodes)
    total = float(veh.road_load(v))
    a_load, b_load = veh.load_coefficients(v)
    load = a_load + b_load * total
    if load <= 0.0:
        raise ParameterError(f"the driven axle would lift off (load {load:.1f} N)",
                             key="torque", value=total)
    per = total / n_w
    try:
        s = tire.slip_at_force(per, load / veh.n_driven)
    except ValueError as exc:
        raise ParameterError(str(exc), key="torque") from None
    r = model.radius
    if model.nu:  # relaxation: the steady slip (r omega - v) / |v|, du/dt = 0
        return per, load, s, v * (1.0 + s) / r
    rw = v / (1.0 - s) if s < 1.0 else math.inf
    if not abs(rw) > model.floor:
        rw = v + s * model.floor
    return per, load, s, rw / r


def steady_state(
    model: DrivetrainModel,
    *,
    vehicle_speed: float | None = None,
    engine_speed: float | None = None,
    torque: float | None = None,
) -> SteadyState:
    """Steady driving at ``vehicle_speed`` [m/s] or ``engine_speed`` [rad/s].

    Parameters
    ----------
    model
        The model. Without tires (rims fixed) the steady state is the static twist under
        ``torque`` at rest.
    vehicle_speed, engine_speed
        Exactly one of them (for a model with tires).
    torque
        Engine torque [N*m]. ``None``: the torque that holds the speed on the model's road.
        Given: the road grade is solved so that this torque holds the speed.

    Raises
    ------
    ParameterError
        For a speed that is zero or negative (the slip of eq. (4) is undefined at standstill and
        there is no steady rolling), both or no speed given, a torque the tires cannot transmit.
    """
    if not model.wheel_nodes:
        t0 = 0.0 if torque is None else float(torque)
        tau = _preloads(model, t0, np.zeros(0))
        z, e = model.twists_from_torques(tau)
        y = np.concatenate([z, np.zeros(model.n), [0.0], e, np.zeros(model.n_led)])
        return SteadyState(model, y, t0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if (vehicle_speed is None) == (engine_speed is None):
        raise ParameterError("give exactly one of vehicle_speed and engine_speed",
                             key="vehicle_speed", value=(vehicle_speed, engine_speed))
    given = vehicle_speed if vehicle_speed is not None else engine_speed
    key = "vehicle_speed" if vehicle_speed is not None else "engine_speed"
    assert given is not None  # exactly one of the two speeds is given (checked above)
    if not (math.isfinite(given) and given > 0.0):
        raise ParameterError(
            "must be positive: at standstill the wheel slip of eq. (4) is undefined and there is "
            "no steady rolling state", key=key, value=given,
            expected="m/s > 0" if key == "vehicle_speed" else "rad/s > 0")
    w1 = rigid_motion(model)
    rho = float(model.k_eng @ w1)
    r = model.radius

    def solve_grade(v: float) -> DrivetrainModel:
        if torque is None:
            return model
        need = float(torque) * rho / r  # sum of tire forces, power balance
        veh = model.vehicle
        if veh is None:  # with_grade says why
            return model.with_grade(0.0)

        def excess(theta: float) -> float:
            # the vehicle alone on the trial grade (the road load needs nothing else; a whole
            # model per trial was 0.3 ms each, most of a steady state)
            return float(replace(veh, grade=float(theta)).road_load(v)) - need

        lo, hi = -0.5 * math.pi + 1e-6, 0.5 * math.pi - 1e-6
        if excess(lo) * excess(hi) > 0.0:
            raise ParameterError(f"no road grade balances {torque} N*m at {v:.3f} m/s",
                                 key="torque", value=torque)
        theta = brentq(excess, lo, hi, xtol=1e-15, rtol=1e-15)
        return model.with_grade(theta)

    if vehicle_speed is not None:
        v = float(vehicle_speed)
        road = solve_grade(v)
        per, load, s, om = _road_state(road, v)
    else:
        target = float(given) / rho  # given is engine_speed here

        def mismatch(v: float) -> float:
            return _road_state(solve_grade(v), v)[3] - target

        v = brentq(mismatch, 1e-6, r * target * 1.5 + 1.0, xtol=1e-14, rtol=1e-15)
        road = solve_grade(v)
        per, load, s, om = _road_state(road, v)
    forces = np.full(len(road.wheel_nodes), per)
    t_eng = r * float(np.sum(forces)) / rho
    tau = _preloads(road, t_eng, forces)
    z, e = road.twists_from_torques(tau)
    u = np.full(road.nu, road.relaxation[0] * s)  # the tread deflection sigma kappa'
    y = np.concatenate([z, om * w1, [v], u, e, np.zeros(road.n_led)])
    assert road.vehicle is not None  # the model has wheel nodes (above), hence a vehicle
    return SteadyState(road, y, t_eng, v, om * rho, road.vehicle.grade, s, per, load)
