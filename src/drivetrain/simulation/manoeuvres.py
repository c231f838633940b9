"""Manoeuvres: *what* is driven, separate from the model and from the solver (as PyBaMM's
``Experiment``).

A manoeuvre turns a vehicle (or a ready model) into ``(model, start state, torque, output
times)``; :func:`drivetrain.simulation.simulate` then hands these to a solver.

:class:`TipIn` (paper §2.3)
    Constant speed in a gear at a part-load torque - a true steady state
    (:func:`~drivetrain.simulation.initial.steady_state`) - then the torque trace from
    ``t_tip`` = 0.5 s.
:class:`SteadyPeriodic` (paper §4.5, cyclic irregularity)
    Steady operation at a fixed engine speed with a periodic torque around its cycle mean.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.simulation.initial import SteadyState, steady_state
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import System

__all__ = ["Prepared", "SteadyPeriodic", "TipIn"]


@dataclass
class Prepared:
    """A manoeuvre made concrete for one model."""

    model: DrivetrainModel
    y0: np.ndarray
    torque: TorqueInput
    t_eval: np.ndarray
    steady: SteadyState
    attrs: dict[str, Any] = field(default_factory=dict)


def _model_for(system: System, gear: int, grade: float) -> DrivetrainModel:
    if isinstance(system, DrivetrainModel):
        return system if grade == 0.0 or system.vehicle is None else system.with_grade(grade)
    return DrivetrainModel.from_vehicle(system, gear, grade=grade)


def _times(duration: float, sample_rate: float, model: DrivetrainModel) -> np.ndarray:
    """The output times, refused before any computation when the result would not fit
    (:func:`drivetrain.simulation.limits.output_times`)."""
    from drivetrain.simulation.limits import output_times

    return output_times(duration, sample_rate, model)


def check_event_time(t_event: float, duration: float, key: str) -> None:
    """The event (tip-in, tip-out) at ``t_event`` [s] lies in ``[0, duration)``: a run that ends
    before its event shows nothing of it."""
    if not (math.isfinite(t_event) and 0.0 <= t_event < duration):
        why = ("must not be negative" if math.isfinite(t_event) and t_event < 0.0 else
               f"lies after the end of the simulated time ({duration:g} s): nothing of the "
               "event would be simulated")
        raise ParameterError(why, key=key, value=t_event, expected=f"0 <= time < {duration:g} s")


@dataclass(frozen=True)
class TipIn:
    """Tip-in: steady driving, then the engine torque rises at ``t_tip``.

    Parameters
    ----------
    gear
        Engaged gear (paper §2.3: first).
    vehicle_speed, engine_speed
        The constant speed before the tip-in, [m/s] or [rad/s]: give one.
    torque
        The torque after the tip-in [N*m] (a ramp of ``rise_time`` from the part-load torque at
        ``t_tip``), or a whole :class:`TorqueInput` trace in simulation time (its value at
        ``t = 0`` is then the part-load torque, e.g. a measured ECU torque, paper Figure 4).
    base_torque
        Part-load torque [N*m] before the tip-in. ``None``: the torque that holds the speed on the
        level road (or on ``grade``). Given: the road grade is solved so that it holds the speed.
    t_tip, rise_time, duration, sample_rate
        Tip-in time [s], ramp time [s], simulated time [s], output rate [Hz].
    grade
        Road grade angle [rad] (with ``base_torque=None``).
    """

    gear: int = 1
    vehicle_speed: float | None = None
    engine_speed: float | None = None
    torque: float | TorqueInput = 150.0
    base_torque: float | None = None
    t_tip: float = 0.5
    rise_time: float = 0.02
    duration: float = 3.0
    sample_rate: float = 1000.0
    grade: float = 0.0

    def prepare(self, system: System) -> Prepared:
        model = _model_for(system, self.gear, self.grade)
        # a run that ends before t_tip is steady driving (a check of the steady state, a warm-up):
        # allowed here; the tip-in command, whose output is the shuffle after it, refuses it
        t_eval = _times(self.duration, self.sample_rate, model)
        trace = self.torque if isinstance(self.torque, TorqueInput) else None
        base = self.base_torque
        if trace is not None and base is None and trace.is_table:
            base = float(trace(0.0))
        if trace is not None and not trace.is_table and base is None:
            base = _callable_base(model, trace, self.vehicle_speed, self.engine_speed)
        steady = steady_state(model, vehicle_speed=self.vehicle_speed,
                              engine_speed=self.engine_speed, torque=base)
        if trace is None:
            # trace is None: self.torque is a number, not a TorqueInput
            torque = TorqueInput.step(self.t_tip, steady.torque, float(cast(float, self.torque)),
                                      self.rise_time)
        else:
            torque = trace
        attrs = {"manoeuvre": "tip-in", "t_tip_s": self.t_tip, "base_torque_Nm": steady.torque,
                 "initial_vehicle_speed_mps": steady.vehicle_speed,
                 "initial_engine_speed_rpm": steady.engine_speed * 30.0 / math.pi,
                 "grade_rad": steady.grade, "torque_source": torque.source}
        if trace is None:
            attrs |= {"final_torque_Nm": float(cast(float, self.torque)),
                      "rise_time_s": self.rise_time}
        return Prepared(steady.model, steady.y, torque, t_eval, steady, attrs)


def _callable_base(model: DrivetrainModel, trace: TorqueInput, v: float | None,
                   om: float | None) -> float:
    """Part-load torque of a callable ``T(t, omega)`` at ``t = 0``: fixed point in the engine
    speed of the steady state (exact when the torque does not depend on the speed)."""
    function = trace.function
    assert function is not None  # the caller passes a callable torque (not is_table)
    guess = steady_state(model, vehicle_speed=v, engine_speed=om)
    base = float(function(0.0, guess.engine_speed))
    for _ in range(20):
        s = steady_state(model, vehicle_speed=v, engine_speed=om, torque=base)
        new = float(function(0.0, s.engine_speed))
        if abs(new - base) <= 1e-10 * (1.0 + abs(base)):
            break
        base = new
    return base


@dataclass(frozen=True)
class SteadyPeriodic:
    """Steady operation at ``engine_speed`` [rad/s] with a periodic torque.

    The start is the steady state under the cycle-mean torque (road grade solved so that it holds
    the speed); the periodic part acts from ``t = 0``. Evaluate after the response has settled
    (``settle`` [s], used by :meth:`SimulationResult.amplitude`).

    Parameters
    ----------
    torque
        A periodic :class:`TorqueInput` (e.g. :meth:`TorqueInput.harmonic`, or the engine's
        one-cycle trace with ``period``).
    """

    gear: int
    engine_speed: float
    torque: TorqueInput
    duration: float = 2.0
    settle: float = 1.0
    sample_rate: float = 5000.0

    def prepare(self, system: System) -> Prepared:
        if not self.torque.is_table or not self.torque.period > 0.0:
            raise ParameterError("needs a periodic torque table (TorqueInput with a period)",
                                 key="torque", value=self.torque)
        model = _model_for(system, self.gear, 0.0)
        t_eval = _times(self.duration, self.sample_rate, model)
        tt, tv, period = self.torque.kernel_table()
        mean = float(np.trapezoid(tv, tt) / period)
        steady = steady_state(model, engine_speed=self.engine_speed, torque=mean)
        attrs = {"manoeuvre": "steady-periodic", "mean_torque_Nm": mean, "period_s": period,
                 "engine_speed_rpm": self.engine_speed * 30.0 / math.pi, "settle_s": self.settle,
                 "grade_rad": steady.grade, "torque_source": self.torque.source}
        return Prepared(steady.model, steady.y, self.torque, t_eval, steady, attrs)
