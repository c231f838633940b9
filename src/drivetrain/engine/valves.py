"""Poppet valves: lift against crank angle and effective flow area against lift.

Lift profile: between opening angle ``phi_o`` and closing angle ``phi_c`` (crank angles after the
cylinder's firing TDC, modulo 720 deg; duration ``D = phi_c - phi_o``)

.. math::  L(\\phi) = L_\\max \\sin^k(\\pi \\xi),\\qquad \\xi = (\\phi - \\phi_o)/D \\in [0, 1],

zero outside; ``k`` shapes the flanks (``k = 2`` is the harmonic cam). The effective area of
``n`` valves of diameter ``d_v`` refers to the inner seat area (OpenWAM ``TValvula4T`` uses Cd
tables against lift with a reference diameter in the same way):

.. math::  (C_d A)(\\phi) = n\\, C_d(L/d_v)\\, \\pi d_v^2 / 4,

with separate forward (into the cylinder for intake, out of it for exhaust) and reverse tables,
linearly interpolated in ``L/d_v`` and held constant beyond the last point. Typical flow-bench
discharge coefficients referred to the seat area rise roughly like ``4 C_c L/d`` at small lift
(curtain area ``pi d L`` with ``C_c`` about 0.65) and level off near 0.55 at ``L/d`` about 0.3
(Heywood 1988, §6.3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type

TWO_CYCLES_DEG = 720.0


@stored_type
@dataclass(frozen=True)
class ValveSet:
    """The intake (or exhaust) valves of one cylinder.

    Parameters
    ----------
    count, diameter, max_lift
        Number of valves, inner seat diameter [m], maximum lift [m].
    opens, closes
        Crank angles after the firing TDC [deg] (modulo 720).
    profile_exponent
        ``k`` of the lift profile.
    lift_ratio, cd_forward, cd_reverse
        ``L/d_v`` break points and discharge coefficients (seat-area reference).
    """

    count: int
    diameter: float
    max_lift: float
    opens: float
    closes: float
    profile_exponent: float
    lift_ratio: tuple[float, ...]
    cd_forward: tuple[float, ...]
    cd_reverse: tuple[float, ...]

    @property
    def duration(self) -> float:
        """Opening duration [deg]."""
        return (self.closes - self.opens) % TWO_CYCLES_DEG

    @property
    def reference_area(self) -> float:
        """Seat area of all valves [m^2]."""
        return self.count * np.pi * self.diameter**2 / 4.0

    def lift(self, phi_deg) -> np.ndarray:
        """Valve lift [m] at cycle angle ``phi_deg`` [deg after firing TDC]."""
        xi = ((np.asarray(phi_deg, dtype=float) - self.opens) % TWO_CYCLES_DEG) / self.duration
        inside = xi < 1.0
        shape = np.abs(np.sin(np.pi * np.where(inside, xi, 0.0))) ** self.profile_exponent
        return np.where(inside, self.max_lift * shape, 0.0)

    def discharge_coefficient(self, lift, reverse: bool = False) -> np.ndarray:
        """``C_d(L/d)`` referred to the seat area."""
        table = self.cd_reverse if reverse else self.cd_forward
        return np.interp(np.asarray(lift) / self.diameter, self.lift_ratio, table)

    def effective_area(self, phi_deg, reverse: bool = False) -> np.ndarray:
        """``C_d A`` of all valves [m^2]."""
        lift = self.lift(phi_deg)
        return np.where(lift > 0.0, self.reference_area
                        * self.discharge_coefficient(lift, reverse), 0.0)
