"""Manoeuvres: what is done with the engine, separate from the engine model.

A manoeuvre prescribes the crankshaft speed (the engine speed is an *input*: constant, or a time
series, e.g. from a drivetrain simulation) and the pedal position against time, the recorded
duration and a settling phase before ``t = 0`` that carries the start state to the periodic
operating state. During settling the turbocharger inertia is scaled down (``settle_inertia``) so
that the slow turbo speed equilibrates in a fraction of the time; nothing of it is recorded, and
from ``t = 0`` on the true inertia acts.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from drivetrain.errors import ParameterError

RPM = math.pi / 30.0


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError("must be positive and finite", key=name, value=value)
    return float(value)


def from_speed_rpm(speed: object, speed_rpm: float | None, *, stacklevel: int = 3) -> object:
    """``speed``, or the deprecated ``speed_rpm`` [rpm] converted to rad/s with a
    :class:`DeprecationWarning` pointing ``stacklevel`` frames up (the caller's line)."""
    if speed_rpm is None:
        return speed
    if speed is not None:
        raise ParameterError("give either speed or speed_rpm, not both", key="speed",
                             value=speed)
    import warnings

    warnings.warn("speed_rpm is deprecated: give speed in rad/s or with units, e.g. "
                  f"speed=\"{speed_rpm:g} rpm\"", DeprecationWarning, stacklevel=stacklevel)
    return _positive("speed_rpm", speed_rpm) * RPM


def engine_speed(speed: object = None, speed_rpm: float | None = None, *,
                 default_rpm: float) -> float:
    """Engine speed [rad/s] from ``speed``: rad/s as a number, or a quantity with units as a
    person types it (``"2000 rpm"``, ``"209.4 rad/s"``, a pint quantity); ``default_rpm`` when
    it is not given.

    ``speed_rpm`` [rpm] is the older spelling, still accepted with a :class:`DeprecationWarning`
    (``speed_rpm=2000`` is ``speed="2000 rpm"``).
    """
    speed = from_speed_rpm(speed, speed_rpm, stacklevel=4)
    if speed is None:
        return default_rpm * RPM
    if isinstance(speed, numbers.Real) and not isinstance(speed, bool):
        return _positive("speed", float(speed))
    from drivetrain.units import parse_quantity

    return parse_quantity(speed, "rad/s", key="speed", positive=True)


def _pedal(name: str, value: float) -> float:
    if not (math.isfinite(value) and 0.0 <= value <= 1.0):
        raise ParameterError("must lie in [0, 1]", key=name, value=value, expected="0..1")
    return float(value)


@dataclass(frozen=True)
class Manoeuvre:
    """Prescribed engine speed and pedal position.

    Attributes
    ----------
    name
        Short description.
    speed_times, speeds
        Engine speed table [s], [rad/s] (linear interpolation, constant outside).
    pedal_times, pedals
        Pedal table [s], [0..1].
    duration
        Recorded time from ``t = 0`` [s].
    settle_time
        Simulated but unrecorded time before ``t = 0`` [s].
    settle_inertia
        Factor on the turbocharger inertia during settling [1] (a light rotor settles fast).
    """

    name: str
    speed_times: tuple[float, ...]
    speeds: tuple[float, ...]
    pedal_times: tuple[float, ...]
    pedals: tuple[float, ...]
    duration: float
    settle_time: float
    settle_inertia: float = 0.05

    def __post_init__(self) -> None:
        _positive("duration", self.duration)
        if not (math.isfinite(self.settle_time) and self.settle_time >= 0.0):
            raise ParameterError("must be >= 0", key="settle_time", value=self.settle_time)
        _positive("settle_inertia", self.settle_inertia)
        for times, values, label in ((self.speed_times, self.speeds, "speed"),
                                     (self.pedal_times, self.pedals, "pedal")):
            if len(times) != len(values) or len(times) < 1:
                raise ParameterError("times and values must have the same length >= 1",
                                     key=label)
            if any(b < a for a, b in zip(times, times[1:], strict=False)):
                raise ParameterError("times must not decrease", key=f"{label}_times")
        for s in self.speeds:
            _positive("speed", s)
        for p in self.pedals:
            _pedal("pedal", p)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(speed_times, speeds, pedal_times, pedals)`` as float arrays."""
        return (np.array(self.speed_times, dtype=float), np.array(self.speeds, dtype=float),
                np.array(self.pedal_times, dtype=float), np.array(self.pedals, dtype=float))

    def speed_at(self, t: float) -> float:
        return float(np.interp(t, self.speed_times, self.speeds))

    def pedal_at(self, t: float) -> float:
        return float(np.interp(t, self.pedal_times, self.pedals))

    @property
    def max_speed(self) -> float:
        return max(self.speeds)


def tip_in(speed_rpm: float | None = None, pedal_from: float = 0.25, pedal_to: float = 1.0,
           t_tip: float = 0.5, duration: float = 3.0, *, pedal_rise: float = 0.05,
           settle_time: float | None = None, speed: object = None) -> Manoeuvre:
    """Tip-in at constant engine speed: pedal from a part-load position to ``pedal_to`` at
    ``t_tip`` within ``pedal_rise`` seconds (paper §2.3: measured with the pedal acted at 0.5 s).

    Parameters
    ----------
    speed_rpm
        Deprecated: the engine speed [rpm]; use ``speed`` (see :func:`engine_speed`).
    pedal_from, pedal_to
        Pedal position before and after the tip [0..1].
    t_tip
        Time of the tip [s], within the duration.
    duration
        Recorded time [s].
    pedal_rise
        Time the pedal takes from ``pedal_from`` to ``pedal_to`` [s].
    settle_time
        Unrecorded settling before ``t = 0`` [s]; default six cycles, at least 0.3 s.
    speed
        Engine speed [rad/s], or a quantity such as ``"2000 rpm"``; default 2000 rpm.
    """
    omega = engine_speed(speed, speed_rpm, default_rpm=2000.0)
    _pedal("pedal_from", pedal_from)
    _pedal("pedal_to", pedal_to)
    if not (0.0 <= t_tip < duration):
        raise ParameterError("must lie within the duration", key="t_tip", value=t_tip)
    # the start state (assembly.initial_state) is near the part-load operating point, so six
    # cycles of settling leave a drift of well below 1 % before the tip
    settle = settle_time if settle_time is not None else max(0.3, 6 * 4.0 * math.pi / omega)
    return Manoeuvre(name=f"tip-in at {omega / RPM:g} rpm, pedal {pedal_from:g} -> {pedal_to:g} "
                          f"at {t_tip:g} s",
                     speed_times=(0.0,), speeds=(omega,),
                     pedal_times=(t_tip, t_tip + max(pedal_rise, 1e-6)),
                     pedals=(pedal_from, pedal_to), duration=duration, settle_time=settle)


def steady(speed_rpm: float | None = None, pedal: float = 1.0, cycles: int = 6, *,
           settle_time: float | None = None, speed: object = None) -> Manoeuvre:
    """Steady operation at constant speed and pedal for ``cycles`` recorded cycles (the record is
    longer by 1e-6 so that the last crank-angle sample closes the last cycle).

    Parameters
    ----------
    speed_rpm
        Deprecated: the engine speed [rpm]; use ``speed`` (see :func:`engine_speed`).
    pedal
        Pedal position [0..1].
    cycles
        Recorded four-stroke cycles.
    settle_time
        Unrecorded settling before ``t = 0`` [s]; default ten cycles, at least 0.4 s.
    speed
        Engine speed [rad/s], or a quantity such as ``"1000 rpm"``; default 1000 rpm.
    """
    omega = engine_speed(speed, speed_rpm, default_rpm=1000.0)
    if int(cycles) < 1:
        raise ParameterError("must be at least 1", key="cycles", value=cycles)
    period = 4.0 * math.pi / omega
    settle = settle_time if settle_time is not None else max(0.4, 10 * period)
    return Manoeuvre(name=f"steady at {omega / RPM:g} rpm, pedal {pedal:g}",
                     speed_times=(0.0,), speeds=(omega,), pedal_times=(0.0,),
                     pedals=(_pedal("pedal", pedal),), duration=(1.0 + 1e-6) * int(cycles) * period,
                     settle_time=settle)


def speed_series(speed: object) -> tuple[float, ...]:
    """A speed time series in rad/s: numbers [rad/s], a pint quantity array, or a sequence of
    quantities with units (``["1500 rpm", "2500 rpm"]``)."""
    if hasattr(speed, "units") and hasattr(speed, "magnitude"):  # a pint quantity (array)
        from drivetrain.units import parse_quantity

        unit = f"{speed.units}"
        factor = parse_quantity(f"1 {unit}", "rad/s", key="speed")
        return tuple(float(v) * factor for v in np.atleast_1d(speed.magnitude))
    return tuple(engine_speed(v, default_rpm=0.0) if isinstance(v, str) else float(v)
                 # not a quantity: the documented remaining case, a sequence
                 for v in cast("Iterable[Any]", speed))


def prescribed(times, speed, pedal_times, pedals, duration: float, *,
               settle_time: float = 0.5, name: str = "prescribed speed") -> Manoeuvre:
    """Engine speed from a time series (e.g. a drivetrain simulation) and a pedal table.

    Parameters
    ----------
    times
        Times of the speed samples [s].
    speed
        Engine speed at those times [rad/s], or with units (see :func:`speed_series`).
    pedal_times, pedals
        Pedal table: times [s] and positions [0..1] (linear interpolation).
    duration
        Recorded time from ``t = 0`` [s].
    settle_time
        Unrecorded settling before ``t = 0`` [s].
    name
        Short description.
    """
    return Manoeuvre(name=name, speed_times=tuple(float(v) for v in times),
                     speeds=speed_series(speed),
                     pedal_times=tuple(float(v) for v in pedal_times),
                     pedals=tuple(float(v) for v in pedals), duration=duration,
                     settle_time=settle_time)
