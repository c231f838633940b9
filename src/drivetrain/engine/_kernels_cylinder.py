"""Numba kernels of the cylinder sub-models (references: :mod:`.crank_drive`, :mod:`.valves`,
:mod:`.combustion`, :mod:`.heat_transfer`): slider-crank kinematics, valve lift and flow area,
the Wiebe burn fraction and the Woschni heat-transfer coefficient."""

from __future__ import annotations

import math

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import njit, table_interp, wrap720
from drivetrain.engine.constants import (
    WOSCHNI_EXP_BORE,
    WOSCHNI_EXP_PRESSURE_VELOCITY,
    WOSCHNI_EXP_TEMPERATURE,
    WOSCHNI_SCALE,
)

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# cylinder sub-models (references: crank_drive.py, valves.py, combustion.py, heat_transfer.py)
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def crank_kinematics(theta, r, rod):
    """Slider crank without pin offset: ``s, s', s''`` (see crank_drive.py)."""
    st = math.sin(theta)
    ct = math.cos(theta)
    q = rod * rod - r * r * st * st
    root = math.sqrt(q)
    s = r * (1.0 - ct) + rod - root
    ds = r * st * (1.0 + r * ct / root)
    d2s = r * ct + r * r * (rod * rod * (ct * ct - st * st) + r * r * st ** 4) / (q * root)
    return s, ds, d2s


@njit(cache=True, inline="always")
def valve_lift(phi, opens, closes, max_lift, exponent):
    """Lift [m] at cycle angle ``phi`` in ``[0, 720)`` deg (sin^k profile, see valves.py)."""
    duration = wrap720(closes - opens)
    xi = wrap720(phi - opens) / duration
    if xi >= 1.0:
        return 0.0
    sn = math.sin(math.pi * xi)
    if sn <= 0.0:
        return 0.0
    if exponent == 1.5:
        return max_lift * sn * math.sqrt(sn)
    if exponent == 2.0:
        return max_lift * sn * sn
    return max_lift * math.exp(exponent * math.log(sn))


@njit(cache=True, inline="always")
def valve_cda(lift, count, diameter, table, reverse):
    """Effective area ``n Cd(L/d) pi d^2/4`` [m^2]; ``table`` rows: L/d, Cd forward, Cd reverse."""
    if lift <= 0.0:
        return 0.0
    cd = table_interp(lift / diameter, table[0], table[2 if reverse else 1])
    return count * cd * math.pi * diameter * diameter / 4.0


@njit(cache=True, inline="always")
def wiebe_fraction(psi, duration, a, m):
    """Normalised Wiebe burned fraction at ``psi`` deg after the start (see combustion.py)."""
    if psi <= 0.0:
        return 0.0
    if psi >= duration:
        return 1.0
    xi = psi / duration
    return (1.0 - math.exp(-a * xi ** (m + 1.0))) / (1.0 - math.exp(-a))


@njit(cache=True, inline="always")
def woschni_h(bore, p, t, mean_speed, c1, c2, vd, t_ref, p_ref, v_ref, p_mot):
    """Woschni heat transfer coefficient [W/(m^2 K)] (see heat_transfer.py)."""
    w = c1 * mean_speed + c2 * vd * t_ref / (p_ref * v_ref) * (p - p_mot)
    wmin = c1 * mean_speed
    if w < wmin:
        w = wmin
    if w <= 0.0:
        return 0.0
    return WOSCHNI_SCALE * math.exp(WOSCHNI_EXP_BORE * math.log(bore)
                                    + WOSCHNI_EXP_PRESSURE_VELOCITY * math.log(p / 1000.0 * w)
                                    + WOSCHNI_EXP_TEMPERATURE * math.log(t))
