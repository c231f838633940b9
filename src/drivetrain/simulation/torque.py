"""The engine torque acting on the crankshaft node (paper §2.2: ``T_eng`` on ``j2``).

A :class:`TorqueInput` is either a *table* ``(t, T)`` - interpolated piecewise linearly inside the
compiled integrator, whose steps end on the table's knots so that fast, crank-angle resolved
content (the gas torque at ~1 degree resolution) is never stepped over - or a Python *callable*
``T(t, omega_crank)`` for torque that depends on the crankshaft speed.

The thermodynamic engine plugs in through the table: its result offers ``torque_series()`` ->
``(t, T)``; :meth:`TorqueInput.from_engine` takes it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, cast

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["TorqueInput"]


def _as_table(time: Any, values: Any, source: str) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.ndim != 1 or v.ndim != 1:
        raise ParameterError("time and torque must be one-dimensional arrays", source=source,
                             key="time", value=t.shape, expected="shape (N,)")
    if t.shape != v.shape:
        raise ParameterError(f"time has {t.size} samples but torque has {v.size}",
                             source=source, key="torque", value=v.size, expected=f"{t.size}")
    if t.size == 0:
        raise ParameterError("the torque table is empty", source=source, key="time")
    if not np.all(np.isfinite(t)):
        bad = int(np.flatnonzero(~np.isfinite(t))[0])
        raise ParameterError(f"time sample {bad} is not finite", source=source,
                             key=f"time[{bad}]", value=float(t[bad]))
    if not np.all(np.isfinite(v)):
        bad = int(np.flatnonzero(~np.isfinite(v))[0])
        raise ParameterError(f"torque sample {bad} is not finite", source=source,
                             key=f"torque[{bad}]", value=float(v[bad]), expected="N*m")
    if t.size > 1:
        dt = np.diff(t)
        if np.any(dt <= 0.0):
            bad = int(np.flatnonzero(dt <= 0.0)[0])
            raise ParameterError(
                f"time is not strictly increasing: sample {bad + 1} (t = {t[bad + 1]!r} s) "
                f"follows t = {t[bad]!r} s", source=source, key=f"time[{bad + 1}]",
                value=float(t[bad + 1]), expected=f"> {t[bad]!r} s")
    return t, v


@dataclass(frozen=True)
class TorqueInput:
    """Engine torque [N*m] as a function of time (and optionally crank speed).

    Build one with the class methods; ``TorqueInput(...)`` directly is for internal use.
    """

    time: np.ndarray | None = None
    values: np.ndarray | None = None
    period: float = 0.0
    """> 0: the table covers one period and repeats."""
    function: Callable[[float, float], float] | None = field(default=None, compare=False)
    source: str = ""

    # -- constructors ---------------------------------------------------------------------------
    @classmethod
    def table(cls, time: Any, torque: Any, *, period: float | None = None,
              source: str = "<array>") -> TorqueInput:
        """A time series ``torque(time)`` [s, N*m]; with ``period`` it repeats.

        Raises
        ------
        ParameterError
            For mismatched lengths, non-finite samples or a time that is not strictly increasing.
        """
        t, v = _as_table(time, torque, source)
        if period is not None:
            period = float(period)
            if not period > 0.0:
                raise ParameterError("must be positive", source=source, key="period",
                                     value=period, expected="s")
            if t[-1] - t[0] >= period:
                raise ParameterError(
                    f"a periodic table must lie within one period: it spans {t[-1] - t[0]!r} s",
                    source=source, key="period", value=period, expected=f"> {t[-1] - t[0]!r} s")
        return cls(t, v, float(period or 0.0), None, source)

    @classmethod
    def constant(cls, torque: float) -> TorqueInput:
        """A constant torque [N*m]."""
        return cls.table([0.0], [float(torque)], source="<constant>")

    @classmethod
    def step(cls, t_step: float, before: float, after: float, rise_time: float = 0.02,
             ) -> TorqueInput:
        """``before`` until ``t_step``, then a linear ramp of ``rise_time`` [s] to ``after``.

        A true jump is not representable by a continuous table; ``rise_time`` is the time of the
        paper's "very steep" first rise (Figure 4) and must be positive.
        """
        if not rise_time > 0.0:
            raise ParameterError("must be positive (a ramp, not a jump)", key="rise_time",
                                 value=rise_time, expected="s")
        return cls.table([t_step, t_step + rise_time], [before, after], source="<step>")

    @classmethod
    def harmonic(cls, mean: float, engine_speed: float,
                 orders: Mapping[float, float | tuple[float, float]],
                 *, cycle_revolutions: float = 2.0, resolution_deg: float = 1.0) -> TorqueInput:
        """A periodic torque ``mean + sum_k A_k cos(k * Omega t + phi_k)`` at the steady engine
        speed ``Omega`` [rad/s], tabulated every ``resolution_deg`` crank degrees over one cycle.

        ``orders`` maps the engine order ``k`` (e.g. 1.5 for the firing order of a three-cylinder
        four-stroke, 3 for a six) to an amplitude [N*m] or to ``(amplitude, phase [rad])``.
        Every order times ``cycle_revolutions`` must be an integer so that the cycle repeats.
        """
        if not engine_speed > 0.0:
            raise ParameterError("must be positive", key="engine_speed", value=engine_speed,
                                 expected="rad/s")
        period = cycle_revolutions * 2.0 * math.pi / engine_speed
        n = int(round(360.0 * cycle_revolutions / resolution_deg))
        t = np.arange(n) * (period / n)
        torque = np.full(n, float(mean))
        for order, spec in orders.items():
            # np.isscalar does not narrow the union for the type checker
            amp, phase = ((cast(float, spec), 0.0) if np.isscalar(spec)
                          else cast("tuple[float, float]", spec))
            if abs(order * cycle_revolutions - round(order * cycle_revolutions)) > 1e-9:
                raise ParameterError(
                    f"order {order} does not repeat over {cycle_revolutions} revolutions",
                    key="orders", value=order)
            torque += float(amp) * np.cos(order * engine_speed * t + float(phase))
        return cls.table(t, torque, period=period, source="<harmonic>")

    @classmethod
    def from_callable(cls, function: Callable[[float, float], float]) -> TorqueInput:
        """``T = function(t, omega_crank)`` [s, rad/s -> N*m]."""
        if not callable(function):
            raise ParameterError("is not callable", key="torque", value=function)
        return cls(None, None, 0.0, function, getattr(function, "__name__", "<callable>"))

    @classmethod
    def from_file(cls, path: str | Path, channel: str | None = None, *,
                  time_column: str | None = None, period: float | None = None) -> TorqueInput:
        """A torque trace from a CSV file (with a time column) or an MDF4 channel.

        The torque must state its unit (``torque [N*m]`` in a CSV header, the channel unit in
        MDF4): a bare column is refused, since N*m and kN*m differ by a factor of 1000. A time
        column without a unit is in seconds (see :mod:`drivetrain.io.measurements`).
        """
        from drivetrain.io.measurements import load_channel

        t, v, _unit = load_channel(path, channel, time_column=time_column, unit="N*m",
                                   default_names=("torque", "engine_torque", "T_eng", "Teng"),
                                   require_unit=True)
        return cls.table(t, v, period=period, source=str(path))

    @classmethod
    def from_engine(cls, engine_result: Any, *, period: float | None = None) -> TorqueInput:
        """From the thermodynamic engine's result: ``engine_result.torque_series() -> (t, T)``."""
        t, v = engine_result.torque_series()
        return cls.table(t, v, period=period, source=type(engine_result).__name__)

    # -- use ------------------------------------------------------------------------------------
    @property
    def is_table(self) -> bool:
        return self.function is None

    def shifted(self, offset: float) -> TorqueInput:
        """The same trace delayed by ``offset`` [s]."""
        if self.function is not None:  # not is_table
            f = self.function
            return TorqueInput.from_callable(lambda t, w: f(t - offset, w))
        return TorqueInput(self._knots()[0] + offset, self.values, self.period, None, self.source)

    def _knots(self) -> tuple[np.ndarray, np.ndarray]:
        """``(time, values)`` of a table; only a hand-built instance can lack them."""
        if self.time is None or self.values is None:
            raise TypeError("a torque table needs both time and values")
        return self.time, self.values

    def __call__(self, t: Any, omega: Any = 0.0) -> np.ndarray:
        """Torque [N*m] at time(s) ``t`` (and crank speed ``omega`` for a callable)."""
        if self.function is not None:
            return np.asarray(self.function(t, omega), dtype=float)
        tt, tv, period = self._table
        if np.ndim(t) == 0 and period == 0.0:
            return np.interp(float(t), tt, tv)
        x = np.asarray(t, dtype=float)
        if period > 0.0:
            x = tt[0] + np.mod(x - tt[0], period)
        return np.interp(x, tt, tv)

    @cached_property
    def _table(self) -> tuple[np.ndarray, np.ndarray, float]:
        return self.kernel_table()

    def kernel_table(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(tt, tv, period)`` for :func:`drivetrain.simulation._kernels.torque_at`; a periodic
        table gets its first sample appended one period later."""
        if self.function is not None:
            raise TypeError("a callable torque has no table")
        tt = np.asarray(self.time, dtype=float)
        tv = np.asarray(self.values, dtype=float)
        if self.period > 0.0:
            tt = np.append(tt, tt[0] + self.period)
            tv = np.append(tv, tv[0])
        return np.ascontiguousarray(tt), np.ascontiguousarray(tv), float(self.period)

    def fastest_spacing(self) -> float:
        """Smallest time between table knots [s] (``inf`` for a constant or a callable)."""
        if self.function is not None or self._knots()[0].size < 2:
            return math.inf
        return float(np.min(np.diff(self.kernel_table()[0])))

    def __repr__(self) -> str:
        if self.function is not None:
            return f"<TorqueInput callable {self.source}>"
        kind = f"periodic {self.period:.6g} s, " if self.period else ""
        time, values = self._knots()
        return (f"<TorqueInput {kind}{time.size} samples, "
                f"{values.min():.1f}..{values.max():.1f} N*m from {self.source}>")
