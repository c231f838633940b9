"""Throttle: butterfly valve as an orifice, and the pedal-to-throttle map.

Geometric open area of a butterfly plate of diameter ``D`` in a round bore, plate angle ``psi``
measured from the fully closed position ``psi_0`` towards 90 deg (projected annulus, shaft
neglected; e.g. Heywood 1988, §7.6):

.. math::  A(\\psi) = \\frac{\\pi D^2}{4}\\left(1 - \\frac{\\cos\\psi}{\\cos\\psi_0}\\right),

plus a leakage area; the effective area is ``C_d(opening) A``. The pedal position (0..1) maps to the
throttle opening ``(psi - psi_0)/(90 deg - psi_0)`` (0..1) by a table (the drive-by-wire
characteristic); an actuator lag ``tau`` smooths the response.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type


@stored_type
@dataclass(frozen=True)
class Throttle:
    """Butterfly throttle.

    Parameters
    ----------
    diameter, closed_angle, leakage_area
        [m], [rad], [m^2].
    opening_points, discharge_coefficients
        Table ``C_d(opening)``, opening 0..1.
    pedal_points, opening_for_pedal
        Pedal-to-opening table.
    time_constant
        Actuator lag [s].
    """

    diameter: float
    closed_angle: float
    leakage_area: float
    opening_points: tuple[float, ...]
    discharge_coefficients: tuple[float, ...]
    pedal_points: tuple[float, ...]
    opening_for_pedal: tuple[float, ...]
    time_constant: float

    @property
    def bore_area(self) -> float:
        return np.pi * self.diameter**2 / 4.0

    def plate_angle(self, opening) -> np.ndarray:
        """Plate angle [rad] for opening 0..1."""
        o = np.clip(np.asarray(opening, dtype=float), 0.0, 1.0)
        return self.closed_angle + o * (0.5 * np.pi - self.closed_angle)

    def geometric_area(self, opening) -> np.ndarray:
        """Open area [m^2]."""
        psi = self.plate_angle(opening)
        return self.bore_area * (1.0 - np.cos(psi) / np.cos(self.closed_angle))

    def effective_area(self, opening) -> np.ndarray:
        """``C_d A + A_leak`` [m^2]."""
        cd = np.interp(opening, self.opening_points, self.discharge_coefficients)
        return cd * self.geometric_area(opening) + self.leakage_area

    def opening(self, pedal) -> np.ndarray:
        """Throttle opening demanded by the pedal position."""
        return np.interp(pedal, self.pedal_points, self.opening_for_pedal)
