"""In-cylinder wall heat transfer: the Woschni correlation.

Woschni (1967), SAE 670931, in the SI form given by Heywood (1988, ch. 12):

.. math::

    h = 3.26\\, B^{-0.2}\\, p^{0.8}\\, T^{-0.55}\\, w^{0.8}

(h in W/(m^2 K), bore B in m, p in kPa, T in K, w in m/s), with

.. math::


    w = C_1 \\bar S_p + C_2 \\frac{V_d T_r}{p_r V_r}(p - p_m),

with the mean piston speed ``S_p = 2 S n``, the state ``r`` at intake valve closing, the motored
pressure ``p_m = p_r (V_r / V)^{n_p}`` (polytropic), and the constants

* gas exchange (a valve open): ``C1 = 6.18``, ``C2 = 0``;
* compression: ``C1 = 2.28``, ``C2 = 0``;
* combustion and expansion (start of combustion to exhaust valve opening): ``C1 = 2.28``,
  ``C2 = 3.24e-3 m/(s K)``

(values in :mod:`.constants`, shared with the compiled kernel).

The heat flow to the walls is ``Q_w = h sum_k A_k (T - T_k)`` over head, piston and liner (the liner
area grows with the piston position).
"""

from __future__ import annotations

import numpy as np

from drivetrain.engine.constants import (
    WOSCHNI_C1_GAS_EXCHANGE,
    WOSCHNI_C1_HIGH_PRESSURE,
    WOSCHNI_C2_COMBUSTION,
    WOSCHNI_EXP_BORE,
    WOSCHNI_EXP_PRESSURE_VELOCITY,
    WOSCHNI_EXP_TEMPERATURE,
    WOSCHNI_SCALE,
)


def woschni_constants(valve_open: bool, psi: float, evo_after_soc: float) -> tuple[float, float]:
    """``(C1, C2)`` of the phase: gas exchange while a valve is open; otherwise the
    high-pressure ``C1`` with ``C2`` from the start of combustion (``psi`` deg after it, in
    ``[0, 720)``) until exhaust valve opening (``evo_after_soc`` deg after it)."""
    if valve_open:
        return WOSCHNI_C1_GAS_EXCHANGE, 0.0
    return WOSCHNI_C1_HIGH_PRESSURE, (WOSCHNI_C2_COMBUSTION if psi < evo_after_soc else 0.0)


def motored_pressure(p_ref: float, v_ref: float, volume, polytropic_exponent: float = 1.32):
    """``p_m = p_r (V_r / V)^n`` [Pa]."""
    return p_ref * (v_ref / np.asarray(volume, dtype=float)) ** polytropic_exponent


def woschni_velocity(mean_piston_speed: float, c1: float, c2: float, displacement: float,
                     t_ref: float, p_ref: float, v_ref: float, pressure, p_motored):
    """Characteristic gas velocity ``w`` [m/s] (never below ``C1 S_p``)."""
    w = c1 * mean_piston_speed + c2 * displacement * t_ref / (p_ref * v_ref) * (
        np.asarray(pressure) - np.asarray(p_motored))
    return np.maximum(w, c1 * mean_piston_speed)


def woschni_coefficient(bore: float, pressure, temperature, velocity):
    """Heat transfer coefficient ``h = 3.26 B^-0.2 p[kPa]^0.8 T^-0.55 w^0.8`` [W/(m^2 K)]."""
    return (WOSCHNI_SCALE * bore ** WOSCHNI_EXP_BORE
            * (np.asarray(pressure) / 1000.0) ** WOSCHNI_EXP_PRESSURE_VELOCITY
            * np.asarray(temperature) ** WOSCHNI_EXP_TEMPERATURE
            * np.asarray(velocity) ** WOSCHNI_EXP_PRESSURE_VELOCITY)
