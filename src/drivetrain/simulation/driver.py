"""A prescribed-motion driver: a node whose speed (and so angle) is imposed as a function of time.

A component rig (a clutch twisted sinusoidally, a DMF on a test bench, a gearbox rattle rig)
drives one node with a given motion instead of a torque. The node is fixed in the network (it
is no degree of freedom) and the twist of every spring on it moves with the imposed angle
``phi_p(t)``: ``dz_k/dt = (G w)_k + d_k omega_p(t)``, ``d_k = +1`` (``-1``) for a spring whose
node ``a`` (``b``) is the driven one. The driver supplies the reaction torque ``R = sum_k d_k
tau_k`` (the torque that keeps the node on its motion; an infinitely heavy motor) and the work
``int R omega_p dt`` (the ledger's ``work_input``). The speed is a piecewise-linear table (held
beyond its ends, or periodic) plus harmonics of the angle, ``phi_p(t) = sum_h A_h sin(Omega_h t
+ phi_h)``, which the compiled kernel evaluates in closed form (a rattle rig's speed
fluctuation, a bench's sinusoidal twist: no table, no interpolation error); the twists integrate
the speed exactly as the states integrate everything else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["PrescribedMotion"]


@dataclass(frozen=True)
class PrescribedMotion:
    """The speed ``omega_p(t)`` [rad/s] of ``node``: a piecewise-linear table plus harmonics.

    ``omega_p(t) = table(t) + sum_h A_h Omega_h cos(Omega_h t + phi_h)``, ``Omega_h = 2 pi
    f_h``: the derivative of the angle ``int table dt + sum_h A_h sin(Omega_h t + phi_h)``.

    Parameters
    ----------
    node
        The driven node (joined to the rest of the network by springs only; fixed in the
        model's network, an inertia on it is dropped: the motion is imposed).
    times, speeds
        The table [s], [rad/s] (ascending times; one entry: constant).
    period
        Period [s] of the table (0: not periodic; the table then covers exactly one period,
        its last speed equal to its first).
    harmonics
        ``(A_h [rad], f_h [Hz], phi_h [rad])`` of the angle's harmonics (none: the table alone).

    Examples
    --------
    >>> rig = PrescribedMotion.sinusoid("drive", amplitude=0.03, frequency=1.0)
    >>> round(float(rig.speed(0.0)), 6), rig.period
    (0.188496, 1.0)
    >>> rattle = PrescribedMotion.harmonic("drive", mean_speed=100.0,
    ...                                    harmonics=[(0.002, 50.0, 0.0)])
    >>> round(float(rattle.speed(0.0)), 6)  # 100 + 0.002 * 2 pi 50
    100.628319
    """

    node: str
    times: tuple[float, ...]
    speeds: tuple[float, ...]
    period: float = 0.0
    harmonics: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        t = np.asarray(self.times, dtype=float)
        v = np.asarray(self.speeds, dtype=float)
        if (t.ndim != 1 or t.shape != v.shape or t.size == 0 or not np.all(np.isfinite(t))
                or not np.all(np.isfinite(v)) or np.any(np.diff(t) <= 0.0)):
            raise ParameterError("the speed table needs ascending times and as many finite "
                                 "speeds", key="driver", value=(self.times, self.speeds),
                                 expected="s, rad/s")
        if not (math.isfinite(self.period) and self.period >= 0.0):
            raise ParameterError("must not be negative", key="driver.period",
                                 value=self.period, expected="s")
        for h in self.harmonics:
            if (len(h) != 3 or not all(math.isfinite(float(x)) for x in h)
                    or not float(h[1]) > 0.0):
                raise ParameterError("a harmonic is (amplitude, frequency, phase), finite, "
                                     "with a positive frequency", key="driver.harmonics",
                                     value=h, expected="rad, Hz, rad")

    @classmethod
    def speed_table(cls, node: str, times: Any, speeds: Any,
                    period: float = 0.0) -> PrescribedMotion:
        """The speed table as given."""
        return cls(node, tuple(float(x) for x in np.ravel(times)),
                   tuple(float(x) for x in np.ravel(speeds)), float(period))

    @classmethod
    def sinusoid(cls, node: str, amplitude: float, frequency: float,
                 points: int = 4001) -> PrescribedMotion:
        """The angle ``A sin(2 pi f t)`` [rad]: the speed ``A Omega cos(Omega t)`` on ``points``
        knots over one period, periodic. The angle, the integral of the piecewise-linear speed,
        differs from the sine by at most ``A (Omega dt)^2 / 8`` (the trapezoid's error)."""
        if not (amplitude > 0 and frequency > 0 and points >= 3):
            raise ParameterError("needs a positive amplitude and frequency, at least 3 points",
                                 key="driver", value=(amplitude, frequency, points))
        period = 1.0 / float(frequency)
        t = np.linspace(0.0, period, int(points))
        om = 2.0 * math.pi * float(frequency)
        return cls.speed_table(node, t, amplitude * om * np.cos(om * t), period)

    @classmethod
    def harmonic(cls, node: str, mean_speed: float,
                 harmonics: Any) -> PrescribedMotion:
        """A constant speed ``mean_speed`` [rad/s] plus the angle's harmonics
        ``(A_h [rad], f_h [Hz], phi_h [rad])``, exact in the kernel (a gearbox rattle rig: the
        input shaft at its mean speed with the firing order's fluctuation)."""
        if not math.isfinite(float(mean_speed)):
            raise ParameterError("must be finite", key="driver.mean_speed", value=mean_speed,
                                 expected="rad/s")
        rows = tuple(tuple(float(x) for x in h) for h in harmonics)
        return cls(node, (0.0,), (float(mean_speed),), 0.0, rows)  # type: ignore[arg-type]

    def speed(self, t: Any) -> np.ndarray:
        """``omega_p(t)`` [rad/s] (as the kernel evaluates it)."""
        tt = np.asarray(self.times, dtype=float)
        x = np.asarray(t, dtype=float)
        if self.period > 0.0:
            x = tt[0] + np.mod(x - tt[0], self.period)
        w = np.interp(x, tt, np.asarray(self.speeds, dtype=float))
        t_abs = np.asarray(t, dtype=float)
        for amplitude, frequency, phase in self.harmonics:
            om = 2.0 * math.pi * frequency
            w = w + amplitude * om * np.cos(om * t_abs + phase)
        return w

    def check(self, network: Any) -> np.ndarray:
        """``d``: ``dz_k / dphi_p`` of every spring of ``network`` (the driven node must be in
        it and joined by springs only)."""
        from drivetrain.network import Differential, Gear

        if self.node not in network.nodes:
            raise ParameterError("not a node of the network", key="driver.node",
                                 value=self.node)
        for e in network.elements:
            touches = ((isinstance(e, Gear) and self.node in (e.input, e.output, e.housing))
                       or (isinstance(e, Differential)
                           and self.node in (e.carrier, e.left, e.right)))
            if touches:
                raise ParameterError("the driven node may carry only springs (no gear or "
                                     "differential)", key="driver.node", value=self.node)
        return np.array([(1.0 if s.a == self.node else 0.0) - (1.0 if s.b == self.node else 0.0)
                         for s in network.springs])
