"""Analytical slider-crank drive: piston kinematics, cylinder volume, gas and inertia torque.

Zero piston-pin offset. With crank radius ``r = S/2``, connecting rod length ``l``, ``lambda = r/l``
and crank angle ``theta`` after the cylinder's firing TDC (Heywood 1988, §2.2; Krieg, Förg & Ulbrich
2011 for the analytical crank drive cited by the paper §2.2):

.. math::

    s(\\theta) = r(1-\\cos\\theta) + l - \\sqrt{l^2 - r^2\\sin^2\\theta},\\qquad
    V(\\theta) = V_c + A_p\\, s(\\theta),\\qquad V_c = V_d/(\\varepsilon-1),

    s'(\\theta) = r\\sin\\theta\\left(1 + \\frac{r\\cos\\theta}
                 {\\sqrt{l^2 - r^2\\sin^2\\theta}}\\right),
    \\qquad
    s''(\\theta) = r\\cos\\theta + r^2\\frac{l^2\\cos 2\\theta + r^2\\sin^4\\theta}
                   {(l^2 - r^2\\sin^2\\theta)^{3/2}}.

Torque on the crankshaft from one cylinder: the piston force ``F = (p - p_cc) A_p - m_osc x''``
acts through the rod, ``T = F r sin(theta + beta) / cos(beta)`` with the rod angle
``sin(beta) = lambda sin(theta)`` -- identical to ``T = F s'(theta)`` (virtual work). The piston
acceleration is ``x'' = s'' omega^2 + s' omega_dot``. The oscillating mass is the piston group plus
the share of the connecting rod that moves with the pin (about one third of the rod mass, as in
OpenWAM ``TCilindro``); the rotating share belongs to the crankshaft inertia of the drivetrain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type


@stored_type
@dataclass(frozen=True)
class CrankDrive:
    """Geometry of one cylinder's slider crank.

    Parameters
    ----------
    bore, stroke, rod_length
        [m]
    compression_ratio
        Geometric compression ratio ``(V_d + V_c) / V_c``.
    oscillating_mass
        Mass moving with the piston per cylinder [kg].
    """

    bore: float
    stroke: float
    rod_length: float
    compression_ratio: float
    oscillating_mass: float

    @property
    def crank_radius(self) -> float:
        return 0.5 * self.stroke

    @property
    def rod_ratio(self) -> float:
        """``lambda = r / l``."""
        return self.crank_radius / self.rod_length

    @property
    def piston_area(self) -> float:
        return np.pi * self.bore**2 / 4.0

    @property
    def displacement(self) -> float:
        """Swept volume of one cylinder [m^3]."""
        return self.piston_area * self.stroke

    @property
    def clearance_volume(self) -> float:
        return self.displacement / (self.compression_ratio - 1.0)

    def piston_position(self, theta) -> np.ndarray:
        """Distance of the piston from TDC ``s(theta)`` [m]."""
        r, rod, th = self.crank_radius, self.rod_length, np.asarray(theta, dtype=float)
        return r * (1.0 - np.cos(th)) + rod - np.sqrt(rod * rod - (r * np.sin(th)) ** 2)

    def ds_dtheta(self, theta) -> np.ndarray:
        """``s'(theta)`` [m/rad]."""
        r, rod, th = self.crank_radius, self.rod_length, np.asarray(theta, dtype=float)
        root = np.sqrt(rod * rod - (r * np.sin(th)) ** 2)
        return r * np.sin(th) * (1.0 + r * np.cos(th) / root)

    def d2s_dtheta2(self, theta) -> np.ndarray:
        """``s''(theta)`` [m/rad^2]."""
        r, rod, th = self.crank_radius, self.rod_length, np.asarray(theta, dtype=float)
        q = rod * rod - (r * np.sin(th)) ** 2
        return r * np.cos(th) + r * r * (rod * rod * np.cos(2 * th)
                                         + r * r * np.sin(th) ** 4) / q**1.5

    def volume(self, theta) -> np.ndarray:
        """Cylinder volume [m^3]."""
        return self.clearance_volume + self.piston_area * self.piston_position(theta)

    def dvolume_dtheta(self, theta) -> np.ndarray:
        """``dV/dtheta`` [m^3/rad]."""
        return self.piston_area * self.ds_dtheta(theta)

    def gas_torque(self, theta, pressure, crankcase_pressure: float = 1.0e5) -> np.ndarray:
        """Gas torque ``(p - p_cc) A_p r sin(theta + beta) / cos(beta)`` [N m]."""
        th = np.asarray(theta, dtype=float)
        beta = np.arcsin(self.rod_ratio * np.sin(th))
        lever = self.crank_radius * np.sin(th + beta) / np.cos(beta)
        return (np.asarray(pressure) - crankcase_pressure) * self.piston_area * lever

    def inertia_torque(self, theta, omega, omega_dot=0.0) -> np.ndarray:
        """Torque of the oscillating mass ``-m_osc (s'' omega^2 + s' omega_dot) s'`` [N m]."""
        th = np.asarray(theta, dtype=float)
        ds = self.ds_dtheta(th)
        return -self.oscillating_mass * (self.d2s_dtheta2(th) * np.asarray(omega) ** 2
                                         + ds * omega_dot) * ds


def firing_offsets(firing_order: tuple[int, ...] | list[int], cylinders: int) -> np.ndarray:
    """Crank angle of each cylinder's firing TDC [rad], cylinder numbers 1..n.

    The k-th cylinder of the firing order fires at ``k * 4 pi / n`` (even firing intervals of a
    four-stroke engine), e.g. 1-5-3-6-2-4 for the in-line six: cylinder 5 at 120 deg.
    """
    order = list(firing_order)
    if sorted(order) != list(range(1, cylinders + 1)):
        raise ValueError(f"firing order {order} is not a permutation of 1..{cylinders}")
    offsets = np.zeros(cylinders)
    for k, cyl in enumerate(order):
        offsets[cyl - 1] = k * 4.0 * np.pi / cylinders
    return offsets
