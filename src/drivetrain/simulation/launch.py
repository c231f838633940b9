"""Launch from standstill through the compiled Jenkins clutch, with an idle-speed governor.

:class:`Launch`
    The vehicle stands (every speed behind the clutch zero, brakes released), the engine side
    turns at idle, the clutch is open. From ``t_engage`` the clutch closes along a normalised
    engagement table ``e(t)`` (0 open .. 1 closed), its kinetic capacity ``e(t) T_max`` with
    ``T_max`` the clutch element's capacity in the vehicle file (the Jenkins element of
    :mod:`drivetrain.simulation._kernels`: open / slipping / locked, exact stick-slip events);
    the driver's torque demand ramps from 0 to ``pedal_torque`` over ``[t_pedal, t_pedal +
    pedal_ramp]``; the idle-speed governor adds a PI correction on the engine speed, only
    upwards (a minimum-speed governor: below idle it adds torque, above idle the driver's
    demand rules; its integral is kept non-negative):

    .. math::  T_e = \\operatorname{clip}\\big(T_p(t) + \\max(K_p e + K_i I, 0),
               \\;T_\\text{drag},\\; T_\\text{max}\\big),
               \\qquad e = \\omega_\\text{idle} - \\omega_e,
               \\quad I = \\max\\big(\\textstyle\\int e\\,dt, 0\\big) .

    The run ends locked and driving. The result reports per sample the clutch state
    (``friction_state``: 0 open, 1 slipping, 2 locked), its ``slip_speed`` and the transmitted
    ``spring_torque``; the metrics are the clutch energy ``int T_c w_slip dt``, the judder
    amplitude (5-20 Hz band of the vehicle acceleration after lock-up,
    :func:`drivetrain.analysis.drivability.launch_metrics`) and the time to lock.

Governor gains (derived, not tuned): with the engine side of inertia ``J_e`` (everything the
open clutch separates from the wheels) the loop ``J_e de/dt = -(K_p e + K_i int e)`` has the
characteristic polynomial ``J_e s^2 + K_p s + K_i``; a chosen natural frequency ``w_n = 2 pi
f_b`` and damping ratio ``zeta`` give ``K_p = 2 zeta w_n J_e`` and ``K_i = w_n^2 J_e``. The
default ``f_b = 2 Hz``, ``zeta = 1`` stays well below the crossover a real engine allows: the
torque of a four-stroke follows the throttle after the induction-to-power delay of about one
cycle, ``2 rev / 750 rpm = 0.16 s`` at idle (Hrovat and Sun, *Models and control methodologies
for IC engine idle speed control design*, Control Engineering Practice 5 (1997) 1093), and a
loop with a delay ``tau_d`` keeps its phase margin for crossovers below about ``1 / (4 tau_d)``;
the delay itself is not modelled (the torque is the controller output). The governor is a
discrete controller: its output is sampled and held over each coupling step of the
:class:`~drivetrain.simulation.solvers.CompiledSolver` (``control_period``), as an engine control
unit's torque request is; the integral is the forward-Euler sum of the errors, not integrated
while the output is saturated in the direction of the error (conditional-integration
anti-windup).

The maximum torque is a constant (default 400 N*m, the reference N55's full load,
``[engine]`` of the vehicle file); the drag limit is the engine's friction torque of
:data:`drivetrain.simulation.shifts.DRAG_TORQUE`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import Network, NetworkError, Spring
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.shifts import DRAG_TORQUE
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.analysis.drivability import LaunchMetrics
    from drivetrain.simulation.protocols import System
    from drivetrain.simulation.result import SimulationResult
    from drivetrain.simulation.solvers import CompiledSolver

__all__ = ["IdleGovernor", "Launch", "LaunchRun", "engine_side_inertia", "with_capacity"]

FULL_LOAD_TORQUE = 400.0
"""Constant maximum engine torque [N*m]: the reference engine's (BMW N55) full load."""


def with_capacity(network: Network, clutch: str, times: Sequence[float] | np.ndarray,
                  capacity: Sequence[float] | np.ndarray) -> Network:
    """``network`` with the capacity table of the friction element on spring ``clutch``
    replaced by ``capacity`` [N*m] at ``times`` [s] (static ratio and compliance kept).

    Raises
    ------
    ParameterError
        If ``clutch`` is no spring of the network or has no series friction element.
    """
    try:
        spring = network.element(clutch)
    except NetworkError:
        raise ParameterError("names no spring of the network", key="clutch",
                             value=clutch) from None
    if not isinstance(spring, Spring) or spring.friction is None or not spring.friction.series:
        raise ParameterError("has no clutch (series friction element): activate it with "
                             "Vehicle.with_nonlinear_elements", key="clutch", value=clutch)
    friction = replace(spring.friction, times=tuple(float(t) for t in times),
                       capacity=tuple(float(c) for c in capacity))
    new = replace(spring, friction=friction)
    return Network([new if e is spring else e for e in network.elements])


def engine_side_inertia(network: Network, clutch: str, anchor: str) -> tuple[float, list[str]]:
    """Inertia [kg*m^2] and names of the inertias the open ``clutch`` separates from node
    ``anchor`` (a rim): the engine side."""
    kept = [e for e in network.elements if getattr(e, "name", None) != clutch]
    names = set(Network(kept).floating_inertias(anchor))
    side = [i.name for i in network.inertias if i.name in names]
    return float(sum(i.inertia for i in network.inertias if i.name in names)), side


@dataclass
class IdleGovernor:
    """Discrete PI idle-speed governor with a driver demand (module docstring).

    Called once per control period, in time order, with ``(t, omega_e)`` (the sampled engine
    speed); returns the torque held until the next call, and records ``(t, T)``.

    Parameters
    ----------
    idle_speed
        Set point ``w_idle`` [rad/s].
    kp, ki
        Gains [N*m*s/rad], [N*m/rad].
    pedal
        Driver demand ``T_p(t)`` [N*m] (a function of time).
    lo, hi
        Torque limits [N*m].
    """

    idle_speed: float
    kp: float
    ki: float
    pedal: Callable[[float], float]
    lo: float
    hi: float

    def __post_init__(self) -> None:
        self.integral = 0.0
        self.times: list[float] = []
        self.torques: list[float] = []
        self._last: tuple[float, float, bool] | None = None

    def __call__(self, t: float, omega: float) -> float:
        error = self.idle_speed - float(omega)
        if self._last is not None:
            t_prev, e_prev, blocked = self._last
            if not blocked:
                self.integral = max(self.integral + e_prev * (t - t_prev), 0.0)
        correction = max(self.kp * error + self.ki * self.integral, 0.0)
        raw = float(self.pedal(t)) + correction
        torque = min(max(raw, self.lo), self.hi)
        # anti-windup: hold the integral while saturated and the error pushes further out
        blocked = raw > self.hi and error > 0.0
        self._last = (float(t), error, blocked)
        self.times.append(float(t))
        self.torques.append(torque)
        return torque

    def held(self, t_end: float) -> TorqueInput:
        """The recorded output as a staircase table (held value up to the next call), for the
        derived quantities of the result."""
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.torques, dtype=float)
        if t.size == 1:
            return TorqueInput.constant(float(v[0]))
        eps = 1e-9 * float(np.min(np.diff(t)))
        knots = np.empty(2 * t.size)
        knots[0::2] = t
        knots[1::2] = np.append(t[1:] - eps, max(t_end, t[-1] + eps))
        return TorqueInput.table(knots, np.repeat(v, 2), source="<idle governor>")


@dataclass
class LaunchRun:
    """A simulated launch.

    Attributes
    ----------
    result
        The simulation result (``friction_state``, ``slip_speed``, ``spring_torque`` of the
        clutch per sample; the engine torque is the governor's held output).
    clutch
        Name of the clutch spring.
    governor
        The governor (its recorded output ``times``, ``torques``); None when off.
    """

    result: SimulationResult
    clutch: str
    governor: IdleGovernor | None

    @property
    def time_to_lock(self) -> float:
        """First time [s] from which the clutch stays locked to the end (NaN: never)."""
        state = self.result.dataset["friction_state"].sel(friction_spring=self.clutch).values
        t = self.result.time
        if state[-1] != 2:
            return math.nan
        open_ = np.flatnonzero(state != 2)
        return float(t[open_[-1] + 1]) if open_.size else float(t[0])

    @property
    def clutch_torque(self) -> np.ndarray:
        """Transmitted clutch torque [N*m] per sample."""
        return self.result.dataset["spring_torque"].sel(spring=self.clutch).values

    @property
    def slip_speed(self) -> np.ndarray:
        """Clutch slip speed [rad/s] per sample (0 locked)."""
        return self.result.dataset["slip_speed"].sel(friction_spring=self.clutch).values

    def metrics(self, **kwargs: Any) -> LaunchMetrics:
        """:func:`~drivetrain.analysis.drivability.launch_metrics` of the clutch (judder from
        the vehicle acceleration when there is a vehicle)."""
        from drivetrain.analysis.drivability import launch_metrics

        ds = self.result.dataset
        acc = ds["acceleration"].values if "acceleration" in ds else None
        return launch_metrics(self.result.time, self.clutch_torque, self.slip_speed, acc,
                              **kwargs)


@dataclass(frozen=True)
class Launch:
    """Launch from standstill with clutch engagement (module docstring).

    Parameters
    ----------
    gear
        Engaged gear.
    clutch
        Name of the clutch spring (its friction element must be in the vehicle file; it is
        activated when it is not).
    idle_speed
        Engine speed at the start and governor set point [rpm] (None: the vehicle file's).
    t_engage, engage_time
        Start and length [s] of the default engagement, a linear ramp 0 -> 1.
    engagement
        ``(times [s], e [1])``: the normalised engagement table instead of the ramp.
    capacity
        Maximum kinetic capacity ``T_max`` [N*m] (None: the clutch element's, the largest
        entry of its table).
    pedal_torque, t_pedal, pedal_ramp
        Driver torque demand [N*m] reached after a linear ramp of ``pedal_ramp`` [s] (0: a
        step) from ``t_pedal`` [s].
    governor
        Use the idle-speed governor; False: the engine torque is the pedal demand alone.
    bandwidth, damping_ratio
        ``f_b`` [Hz] and ``zeta`` of the governor loop (module docstring).
    max_torque, drag_torque
        Torque limits [N*m].
    duration, sample_rate
        Simulated time [s] and output samples per second [Hz].
    control_period
        Sample-and-hold period of the governor [s] (the solver's coupling step).
    """

    gear: int = 1
    clutch: str = "c3"
    idle_speed: float | None = None
    t_engage: float = 0.2
    engage_time: float = 1.0
    engagement: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    capacity: float | None = None
    pedal_torque: float = 80.0
    t_pedal: float = 0.2
    pedal_ramp: float = 0.5
    governor: bool = True
    bandwidth: float = 2.0
    damping_ratio: float = 1.0
    max_torque: float = FULL_LOAD_TORQUE
    drag_torque: float = DRAG_TORQUE
    duration: float = 3.0
    sample_rate: float = 1000.0
    control_period: float = 1e-3

    def _check(self) -> None:
        for key in ("engage_time", "bandwidth", "damping_ratio", "duration",
                    "sample_rate", "control_period"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError("must be positive", key=key, value=value)
        for key in ("t_engage", "t_pedal", "pedal_ramp"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0):
                raise ParameterError("must not be negative", key=key, value=value,
                                     expected="s")
        if not self.drag_torque < self.max_torque:
            raise ParameterError("the drag torque must lie below the maximum", key="drag_torque",
                                 value=self.drag_torque, expected=f"< {self.max_torque} N*m")
        if not (math.isfinite(self.pedal_torque) and 0.0 <= self.pedal_torque):
            raise ParameterError("must not be negative: the driver's demand is a drive torque "
                                 "(the engine's drag is the lower limit)", key="pedal_torque",
                                 value=self.pedal_torque, expected=f"0 .. {self.max_torque:g} N*m")
        if self.pedal_torque > self.max_torque:
            raise ParameterError(f"exceeds the engine's full-load torque of {self.max_torque:g} "
                                 "N*m: the engine cannot deliver it", key="pedal_torque",
                                 value=self.pedal_torque, expected=f"0 .. {self.max_torque:g} N*m")
        if self.engagement is None and not self.t_engage < self.duration:
            raise ParameterError(f"the engagement starts at {self.t_engage:g} s, after the end of "
                                 "the simulated time: nothing of the launch would be simulated",
                                 key="duration", value=self.duration,
                                 expected=f"> {self.t_engage:g} s")

    def pedal(self, t: float) -> float:
        """Driver demand [N*m]: 0 before ``t_pedal``, a linear ramp of ``pedal_ramp`` (0: a step
        at ``t_pedal``) to ``pedal_torque``."""
        if self.pedal_ramp == 0.0:
            return float(self.pedal_torque) if t >= self.t_pedal else 0.0
        return float(self.pedal_torque) * min(max((t - self.t_pedal) / self.pedal_ramp, 0.0),
                                              1.0)

    def engagement_table(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t [s], e [1])``: the normalised engagement (held beyond its ends)."""
        if self.engagement is None:
            return (np.array([0.0, self.t_engage, self.t_engage + self.engage_time]),
                    np.array([0.0, 0.0, 1.0]))
        t = np.asarray(self.engagement[0], dtype=float)
        e = np.asarray(self.engagement[1], dtype=float)
        if (t.ndim != 1 or t.shape != e.shape or t.size == 0 or np.any(np.diff(t) <= 0)
                or not np.all(np.isfinite(e)) or np.any((e < 0) | (e > 1))):
            raise ParameterError("the engagement table needs ascending times and as many "
                                 "values in [0, 1]", key="engagement", value=self.engagement,
                                 expected="s, 1")
        return t, e

    def model(self, system: System) -> DrivetrainModel:
        """The model of ``system`` (a vehicle, or a model with the clutch spring) with the
        clutch's capacity table ``e(t) T_max``."""
        self._check()
        if isinstance(system, DrivetrainModel):
            base = system
        else:
            vehicle = system
            if self.clutch not in vehicle.nonlinear:
                if self.clutch not in vehicle.available_nonlinear:
                    raise ParameterError("the vehicle file has no clutch on this spring",
                                         source=vehicle.path, key="clutch", value=self.clutch,
                                         expected="one of " + ", ".join(
                                             vehicle.available_nonlinear))
                vehicle = vehicle.with_nonlinear_elements(*vehicle.nonlinear, self.clutch)
            base = DrivetrainModel.from_vehicle(vehicle, self.gear)
        try:
            spring = base.network.element(self.clutch)
        except NetworkError:
            raise ParameterError("names no spring of the network", key="clutch",
                                 value=self.clutch) from None
        fr = getattr(spring, "friction", None)
        if fr is None or not fr.series:
            raise ParameterError("has no clutch (series friction element)", key="clutch",
                                 value=self.clutch)
        t_max = float(max(fr.capacity)) if self.capacity is None else float(self.capacity)
        if not (math.isfinite(t_max) and t_max > 0):
            raise ParameterError("must be positive", key="capacity", value=t_max,
                                 expected="N*m")
        t, e = self.engagement_table()
        network = with_capacity(base.network, self.clutch, t, e * t_max)
        return base.with_network(network, manoeuvre="launch")

    def start_state(self, model: DrivetrainModel, idle: float) -> np.ndarray:
        """At rest behind the clutch, the engine side at ``idle`` [rad/s], no twist."""
        anchor = model.wheel_nodes[0] if model.wheel_nodes else model.network.springs[-1].b
        _, side = engine_side_inertia(model.network, self.clutch, anchor)
        if not side:
            raise ParameterError("the clutch does not separate an engine side", key="clutch",
                                 value=self.clutch)
        net = model.network
        h = np.array([net.node_map(i.node) for i in net.inertias])
        target = np.array([idle if i.name in side else 0.0 for i in net.inertias])
        w, *_ = np.linalg.lstsq(h, target, rcond=None)
        y0 = np.zeros(model.ny)
        y0[model.m:model.m + model.n] = w
        return y0

    def idle_rad_s(self, system: System) -> float:
        """The idle speed [rad/s]."""
        if self.idle_speed is not None:
            rpm = float(self.idle_speed)
        elif isinstance(system, DrivetrainModel):
            raise ParameterError("a model has no engine data: give idle_speed",
                                 key="idle_speed")
        else:
            rpm = float(system.engine.idle_rpm)
        if not (math.isfinite(rpm) and rpm > 0):
            raise ParameterError("must be positive", key="idle_speed", value=rpm,
                                 expected="rpm")
        return rpm * math.pi / 30.0

    def gains(self, inertia: float) -> tuple[float, float]:
        """``(K_p, K_i)`` for the engine-side inertia [kg*m^2] (module docstring)."""
        wn = 2.0 * math.pi * self.bandwidth
        return 2.0 * self.damping_ratio * wn * inertia, wn * wn * inertia

    def run(self, system: System, solver: CompiledSolver | None = None) -> LaunchRun:
        """Simulate the launch of ``system`` (a vehicle or a model with the clutch spring)."""
        from drivetrain.simulation.limits import output_times
        from drivetrain.simulation.result import SimulationResult
        from drivetrain.simulation.solvers import CompiledSolver

        model = self.model(system)
        t_eval = output_times(self.duration, self.sample_rate, model)
        idle = self.idle_rad_s(system)
        y0 = self.start_state(model, idle)
        anchor = model.wheel_nodes[0] if model.wheel_nodes else model.network.springs[-1].b
        j_e, _ = engine_side_inertia(model.network, self.clutch, anchor)
        kp, ki = self.gains(j_e) if self.governor else (0.0, 0.0)
        gov = IdleGovernor(idle, kp, ki, self.pedal, float(self.drag_torque),
                           float(self.max_torque))
        solver = replace(solver or CompiledSolver(), coupling_step=float(self.control_period))
        out = solver.solve(model, y0, TorqueInput.from_callable(gov), t_eval)
        t_c, e_c = self.engagement_table()
        attrs = {"manoeuvre": "launch", "gear": int(self.gear), "clutch": self.clutch,
                 "idle_speed_rad_s": idle, "engine_side_inertia_kg_m2": j_e,
                 "governor_kp": kp, "governor_ki": ki, "pedal_torque_Nm": self.pedal_torque,
                 "engagement_times_s": str(t_c.tolist()),
                 "engagement": str(e_c.tolist()), "control_period_s": self.control_period,
                 **{k: v for k, v in out.stats.items() if isinstance(v, int | float | str)}}
        result = SimulationResult.from_output(model, out, gov.held(t_eval[-1]), attrs)
        return LaunchRun(result, self.clutch, gov if self.governor else None)
