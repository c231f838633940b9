"""Engine friction: friction mean effective pressure after Chen & Flynn (1965).

Chen & Flynn (1965), SAE 650733, correlate the friction mean effective pressure with the peak
cylinder pressure and the mean piston speed:

.. math::  \\mathrm{fmep} = C_0 + C_p\\, p_\\max + C_s\\, \\bar S_p + C_{ss}\\, \\bar S_p^2 .

Pumping work is *not* part of it here: the gas-exchange loops are computed by the cylinder model.
The friction torque is the cycle mean ``T_f = fmep V_D / (4 pi)`` (four-stroke, total displacement
``V_D``), applied as a constant torque against the rotation -- the crank-angle variation of friction
is not resolved.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type


@stored_type
@dataclass(frozen=True)
class ChenFlynnFriction:
    """Coefficients: ``constant`` [Pa], ``peak_pressure_factor`` [-], ``speed_factor`` [Pa s/m],
    ``speed_squared_factor`` [Pa s^2/m^2]."""

    constant: float
    peak_pressure_factor: float
    speed_factor: float
    speed_squared_factor: float

    def fmep(self, peak_pressure, mean_piston_speed) -> np.ndarray:
        """Friction mean effective pressure [Pa]."""
        sp = np.asarray(mean_piston_speed, dtype=float)
        return (self.constant + self.peak_pressure_factor * np.asarray(peak_pressure)
                + self.speed_factor * sp + self.speed_squared_factor * sp * sp)

    def torque(self, peak_pressure, mean_piston_speed, total_displacement: float):
        """Mean friction torque ``fmep V_D / (4 pi)`` [N m] (positive, acts against rotation)."""
        return self.fmep(peak_pressure, mean_piston_speed) * total_displacement / (4.0 * np.pi)
