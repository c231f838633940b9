"""Gear shift and tip-out manoeuvres built from phases (:mod:`drivetrain.simulation.phases`).

:class:`GearShift`
    Steady driving in ``from_gear``, then (1) the engine torque ramps down to ``torque_off``
    in ``ramp_down``; (2) the clutch opens and the gear is taken out: the *neutral* phase, the
    network without the gearbox stage and the springs it determined (the engine side runs free
    of the gearbox); the engine speed is brought towards the synchronous speed of the new gear
    by the engine (rev-matching: ``T = clip(J_e (w_sync - w_e) / sync_time, T_drag, T_max)``,
    ``w_sync`` the new gear's input speed at the start of neutral, ``J_e`` the engine side's
    inertia); (3) the new stage engages synchronised: the plastic projection of
    :func:`~drivetrain.simulation.phases.switch_state` removes the remaining speed difference
    across the new mesh spring as an impulse (the synchroniser and the closing clutch in one;
    its energy is reported); (4) the torque ramps up to ``torque_after`` in ``ramp_up``.

    With the vehicle's clutch element active (``clutch``, default ``"c3"``: a Jenkins element,
    :meth:`Vehicle.with_nonlinear_elements`), its capacity follows
    :meth:`GearShift.clutch_engagement` times its maximum: it opens at the end of the ramp-down
    (the first phase ends when it is open), the neutral phase runs without it (an open clutch
    carries no torque), and the new gear's phase starts with it open and closes it over the
    ramp-up: the slipping clutch takes the speed difference, no synchronising impulse acts
    across it. The synchroniser itself stays the plastic projection; in the reference vehicle
    it has no inertia to synchronise (the clutch disc and gearbox input are lumped into ``j3``,
    the gearbox input node is massless), so the switch keeps every speed.
:class:`TipOut`
    Steady driving, then a torque step down (a ramp of ``fall_time``) to ``torque``: the load
    reversal whose backlash crossing the clunk metrics measure.

Engine drag torque: a friction mean effective pressure of about 1.5-2 bar (Heywood, *Internal
Combustion Engine Fundamentals*, ch. 13) on a 3.0 l four-stroke gives
``T = p_f V / (4 pi)`` = 36-48 N*m; the default limit is -45 N*m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import Gear, Network, NetworkError
from drivetrain.simulation.initial import SteadyState, steady_state
from drivetrain.simulation.manoeuvres import Prepared, _model_for, _times, check_event_time
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.phases import Phase, PhasedRun, simulate_phases, with_network
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import Solver, System
    from drivetrain.vehicles import Vehicle

__all__ = ["GearShift", "TipOut", "neutral_network"]

DRAG_TORQUE = -45.0
"""Engine drag torque [N*m] of the reference engine (module docstring)."""


def neutral_network(network: Network, stage: str) -> Network:
    """``network`` without the gear ``stage`` and the springs that only it determined.

    A spring is dropped when it joins a node that no inertia, ground, gear or differential fixes
    any more (the mesh spring on the stage's massless input node).

    Parameters
    ----------
    network
        The network with the stage engaged.
    stage
        Name of the gear stage to take out.

    Raises
    ------
    ParameterError
        If ``stage`` is no gear stage of the network.
    """
    try:
        gear = network.element(stage)
    except NetworkError:
        raise ParameterError("names no gear stage of the network", key="stage",
                             value=stage) from None
    if not isinstance(gear, Gear):
        raise ParameterError("is not a gear stage", key="stage", value=stage)
    kept = [e for e in network.elements if e is not gear]
    fixed = {"ground"} | {i.node for i in network.inertias} | {g.node for g in network.grounds}
    for other in network.gears:
        if other is not gear:
            fixed |= {other.input, other.output}
    for diff in network.differentials:
        fixed |= {diff.carrier, diff.left, diff.right}
    kept = [e for e in kept if not (e in network.springs and not {e.a, e.b} <= fixed)]
    return Network(kept)


def _steady(model: DrivetrainModel, vehicle_speed: float, torque: float | None) -> SteadyState:
    """:func:`steady_state` of ``model`` (the model keeps an engine-torque reaction on a mount
    block through ``with_grade``)."""
    return steady_state(model, vehicle_speed=vehicle_speed, torque=torque)


def _engine_side(network: Network, wheel: str) -> float:
    """Inertia [kg*m^2] of the part no chain joins to ``wheel`` (the free engine side)."""
    names = set(network.floating_inertias(wheel))
    return float(sum(i.inertia for i in network.inertias if i.name in names))


@dataclass(frozen=True)
class GearShift:
    """A gear shift ``from_gear`` -> ``to_gear`` (module docstring).

    Parameters
    ----------
    from_gear, to_gear
        The gears.
    vehicle_speed
        Steady speed before the shift [m/s].
    torque
        Engine torque before the shift [N*m]; ``None``: the road load at that speed (the grade
        is solved when given, as in :class:`~drivetrain.simulation.manoeuvres.TipIn`).
    torque_after
        Engine torque after the shift [N*m] (``None``: the torque before).
    torque_off
        Torque at the end of the ramp-down [N*m].
    t_shift, ramp_down, neutral_time, ramp_up, duration
        Start of the ramp-down, the three phase lengths and the simulated time [s].
    stage
        Name of the gearbox stage (default ``"u3"``).
    rev_match
        Drive the engine towards the synchronous speed during neutral; ``False``: hold
        ``torque_off``.
    sync_time, drag_torque, max_torque
        Time constant [s] and limits [N*m] of the rev-matching torque.
    sample_rate
        Output samples per second [Hz].
    clutch
        Spring carrying the clutch element; when it is active in the vehicle, the shift runs
        it along :meth:`clutch_engagement` (module docstring).
    """

    from_gear: int = 1
    to_gear: int = 2
    vehicle_speed: float = 5.0
    torque: float | None = None
    torque_after: float | None = 100.0
    torque_off: float = 0.0
    t_shift: float = 0.5
    ramp_down: float = 0.1
    neutral_time: float = 0.6
    ramp_up: float = 0.2
    duration: float = 3.0
    stage: str = "u3"
    rev_match: bool = True
    sync_time: float = 0.05
    drag_torque: float = DRAG_TORQUE
    max_torque: float = 200.0
    sample_rate: float = 1000.0
    clutch: str = "c3"

    def _check(self) -> None:
        for key in ("ramp_down", "neutral_time", "ramp_up", "sync_time", "sample_rate"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value > 0):
                raise ParameterError("must be positive", key=key, value=value)
        if not self.t_shift >= 0:
            raise ParameterError("must not be negative", key="t_shift", value=self.t_shift,
                                 expected="s")
        end = self.t_shift + self.ramp_down + self.neutral_time + self.ramp_up
        if not self.duration > end:
            raise ParameterError("must be longer than the shift", key="duration",
                                 value=self.duration, expected=f"> {end:g} s")
        if self.from_gear == self.to_gear:
            raise ParameterError("the shift needs two different gears", key="to_gear",
                                 value=self.to_gear)
        if not self.drag_torque < self.max_torque:
            raise ParameterError("the drag torque must lie below the maximum", key="drag_torque",
                                 value=self.drag_torque, expected=f"< {self.max_torque} N*m")

    def clutch_engagement(self) -> tuple[np.ndarray, np.ndarray]:
        """Normalised clutch engagement over the shift, ``(t [s], e [1])``: 1 (closed) until
        the end of the ramp-down, 0 (open) through neutral, closing linearly over the ramp-up,
        1 to the end: the table of the clutch element's capacity ``e(t) * capacity_max`` when
        the vehicle's clutch is active (:meth:`phases`)."""
        t1 = self.t_shift + self.ramp_down
        t2 = t1 + self.neutral_time
        times = np.array([0.0, t1, t1 + 1e-3 * self.ramp_down, t2, t2 + self.ramp_up,
                          self.duration])
        return times, np.array([1.0, 1.0, 0.0, 0.0, 1.0, 1.0])

    def phases(self, vehicle: Vehicle) -> tuple[list[Phase], np.ndarray, dict[str, Any]]:
        """The three phases, the start state and the attributes for ``vehicle``."""
        from drivetrain.simulation.limits import check_output_size

        self._check()
        vehicle.check_gear(self.from_gear)
        vehicle.check_gear(self.to_gear)
        start = DrivetrainModel.from_vehicle(vehicle, self.from_gear)
        check_output_size(self.duration, self.sample_rate, start)  # before any computation
        steady = _steady(start, self.vehicle_speed, self.torque)
        # the steady model carries the solved grade; with_network keeps a mount's reaction
        model_a = with_network(steady.model, steady.model.network)
        grade = steady.grade
        net_b = vehicle.network(self.to_gear)
        model_b = with_network(model_a, net_b, gear=self.to_gear)
        neutral = with_network(model_a, neutral_network(model_a.network, self.stage), gear=0)
        t1 = self.t_shift + self.ramp_down
        t2 = t1 + self.neutral_time
        before = steady.torque
        after = before if self.torque_after is None else float(self.torque_after)
        down = TorqueInput.table([self.t_shift, t1], [before, self.torque_off],
                                 source="<gear shift: ramp-down>")
        up = TorqueInput.table([t2, t2 + self.ramp_up], [self.torque_off, after],
                               source="<gear shift: ramp-up>")
        attrs = {"manoeuvre": "gear-shift", "from_gear": self.from_gear,
                 "to_gear": self.to_gear, "t_shift_s": self.t_shift, "t_neutral_s": t1,
                 "t_engage_s": t2, "base_torque_Nm": before, "final_torque_Nm": after,
                 "initial_vehicle_speed_mps": steady.vehicle_speed, "grade_rad": grade,
                 "rev_match": int(self.rev_match)}
        gear_b = net_b.element(self.stage)
        assert isinstance(gear_b, Gear)  # neutral_network checked the stage
        ratio_b, output = float(gear_b.ratio), gear_b.output
        t_open = t1
        labels = ("ramp-down", "ramp-up")
        if self._clutch_active(model_a.network):
            # the clutch element opens and closes along the engagement table; the neutral
            # phase starts once it is open, the new gear's phase with it open (its slider takes
            # the speed difference, no synchronising impulse across it)
            from drivetrain.simulation.launch import with_capacity

            t_c, e_c = self.clutch_engagement()
            t_open = float(t_c[2])
            cap_a = self._capacity(model_a.network)
            model_a = with_network(model_a, with_capacity(model_a.network, self.clutch, t_c,
                                                          e_c * cap_a))
            model_b = with_network(model_b, with_capacity(net_b, self.clutch, t_c,
                                                          e_c * self._capacity(net_b)))
            labels = ("ramp-down, clutch opening", "ramp-up, clutch closing")
            attrs |= {"clutch": self.clutch, "t_clutch_open_s": t_open}
        attrs["clutch_element"] = int(t_open != t1)

        def sync(y: np.ndarray) -> TorqueInput:
            return self._rev_match(neutral, y, ratio_b, output, t_open)

        hold = TorqueInput.constant(self.torque_off)
        phases = [Phase(model_a, down, t_open, self.from_gear, labels[0]),
                  Phase(neutral, sync if self.rev_match else hold, t2, 0, "neutral"),
                  Phase(model_b, up, self.duration, self.to_gear, labels[1])]
        return phases, steady.y, attrs

    def _clutch_active(self, network: Network) -> bool:
        """The spring ``clutch`` of ``network`` carries an active clutch (series friction)."""
        if self.clutch not in network.spring_names:
            return False
        fr = network.springs[network.spring_names.index(self.clutch)].friction
        return fr is not None and fr.series

    def _capacity(self, network: Network) -> float:
        fr = network.springs[network.spring_names.index(self.clutch)].friction
        assert fr is not None
        return float(max(fr.capacity))

    def _rev_match(self, neutral: DrivetrainModel, y: np.ndarray, target_ratio: float,
                   output: str, t1: float) -> TorqueInput:
        """The rev-matching torque of the neutral phase, from the state ``y`` at its start
        ``t_1``: ``w_sync(t) = i_new (w_out + a_out (t - t_1))``, the output speed extrapolated
        with its deceleration at ``t_1`` (road load, grade: the vehicle coasts in neutral)."""
        k_out = neutral.network.node_map(output)
        w = y[neutral.m:neutral.m + neutral.n]
        dy = neutral.rhs(t1, y, TorqueInput.constant(self.torque_off))
        w_out = float(k_out @ w)
        a_out = float(k_out @ dy[neutral.m:neutral.m + neutral.n])
        anchor = neutral.wheel_nodes[0] if neutral.wheel_nodes else output
        j_e = _engine_side(neutral.network, anchor)
        if not j_e > 0:
            raise ParameterError("no free engine side in neutral: the stage does not separate "
                                 "the engine from the wheels", key="stage", value=self.stage)
        lo, hi, tau = self.drag_torque, self.max_torque, self.sync_time

        def torque(t: float, omega: float) -> float:
            target = target_ratio * (w_out + a_out * (t - t1))
            return min(max(j_e * (target - omega) / tau, lo), hi)

        return TorqueInput.from_callable(torque)

    def run(self, vehicle: Vehicle, solver: Solver | None = None) -> PhasedRun:
        """Simulate the shift: the joined result (``gear`` per sample) and the switches."""
        phases, y0, attrs = self.phases(vehicle)
        return simulate_phases(phases, y0, sample_rate=self.sample_rate, solver=solver,
                               attrs=attrs)


@dataclass(frozen=True)
class TipOut:
    """Tip-out (load reversal): steady driving at ``torque_before``, then the torque falls to
    ``torque`` at ``t_tip`` in ``fall_time``; a :class:`~drivetrain.simulation.manoeuvres.Prepared`
    for :func:`~drivetrain.simulation.simulate` like :class:`TipIn`.

    Parameters
    ----------
    gear, vehicle_speed
        Gear and steady speed [m/s].
    torque_before
        Drive torque before [N*m] (the grade is solved so that it holds the speed).
    torque
        Torque after the step [N*m] (negative: overrun, the drivetrain's torque reverses).
    t_tip, fall_time, duration
        Time of the step, length of its ramp and simulated time [s].
    sample_rate
        Output samples per second [Hz].
    """

    gear: int = 1
    vehicle_speed: float = 5.0
    torque_before: float = 100.0
    torque: float = DRAG_TORQUE
    t_tip: float = 0.5
    fall_time: float = 0.02
    duration: float = 2.0
    sample_rate: float = 1000.0

    def prepare(self, system: System) -> Prepared:
        if isinstance(system, DrivetrainModel):
            model = _model_for(system, self.gear, 0.0)
        else:  # a vehicle: with a mount, the engine torque reacts on the block
            model = DrivetrainModel.from_vehicle(system, self.gear)
        t_eval = _times(self.duration, self.sample_rate, model)
        check_event_time(self.t_tip, self.duration, "t_tip")
        steady = _steady(model, self.vehicle_speed, self.torque_before)
        torque = TorqueInput.step(self.t_tip, steady.torque, float(self.torque), self.fall_time)
        attrs = {"manoeuvre": "tip-out", "t_tip_s": self.t_tip, "base_torque_Nm": steady.torque,
                 "final_torque_Nm": float(self.torque), "fall_time_s": self.fall_time,
                 "initial_vehicle_speed_mps": steady.vehicle_speed, "grade_rad": steady.grade,
                 "torque_source": torque.source}
        return Prepared(steady.model, steady.y, torque, t_eval, steady, attrs)
