"""Numba kernels of the gas properties (reference: :mod:`.gas`): the two-component mixture's
``R``, ``cp``, ``h`` and ``s0`` and the temperature from internal energy or enthalpy (packed
coefficients: see :mod:`drivetrain.engine._kernels`, "Array conventions")."""

from __future__ import annotations

import math

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import njit

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# gas properties (reference: gas.py)
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def gas_r(b, rgas):
    """Gas constant of a mixture with burned fraction ``b``."""
    return rgas[0] + b * (rgas[1] - rgas[0])


@njit(cache=True, inline="always")
def gas_cp_h(t, b, gas, tmid):
    """``cp(T, b)`` [J/(kg K)] and sensible ``h(T, b)`` [J/kg] of the two-component mixture."""
    rng = 1 if t >= tmid else 0
    c0 = gas[0, rng, 0] + b * (gas[1, rng, 0] - gas[0, rng, 0])
    c1 = gas[0, rng, 1] + b * (gas[1, rng, 1] - gas[0, rng, 1])
    c2 = gas[0, rng, 2] + b * (gas[1, rng, 2] - gas[0, rng, 2])
    c3 = gas[0, rng, 3] + b * (gas[1, rng, 3] - gas[0, rng, 3])
    c4 = gas[0, rng, 4] + b * (gas[1, rng, 4] - gas[0, rng, 4])
    h0 = gas[0, rng, 5] + b * (gas[1, rng, 5] - gas[0, rng, 5])
    h1 = gas[0, rng, 6] + b * (gas[1, rng, 6] - gas[0, rng, 6])
    h2 = gas[0, rng, 7] + b * (gas[1, rng, 7] - gas[0, rng, 7])
    h3 = gas[0, rng, 8] + b * (gas[1, rng, 8] - gas[0, rng, 8])
    h4 = gas[0, rng, 9] + b * (gas[1, rng, 9] - gas[0, rng, 9])
    h5 = gas[0, rng, 10] + b * (gas[1, rng, 10] - gas[0, rng, 10])
    cp = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4)))
    h = t * (h0 + t * (h1 + t * (h2 + t * (h3 + t * h4)))) + h5
    return cp, h


@njit(cache=True)
def gas_s0(t, b, gas, tmid):
    """Standard-state entropy ``s0(T, b)`` [J/(kg K)] (mixing entropy excluded)."""
    rng = 1 if t >= tmid else 0
    c0 = gas[0, rng, 0] + b * (gas[1, rng, 0] - gas[0, rng, 0])
    c1 = gas[0, rng, 1] + b * (gas[1, rng, 1] - gas[0, rng, 1])
    c2 = gas[0, rng, 2] + b * (gas[1, rng, 2] - gas[0, rng, 2])
    c3 = gas[0, rng, 3] + b * (gas[1, rng, 3] - gas[0, rng, 3])
    c4 = gas[0, rng, 4] + b * (gas[1, rng, 4] - gas[0, rng, 4])
    c6 = gas[0, rng, 11] + b * (gas[1, rng, 11] - gas[0, rng, 11])
    return c0 * math.log(t) + t * (c1 + t * (c2 / 2.0 + t * (c3 / 3.0 + t * c4 / 4.0))) + c6


@njit(cache=True, inline="always")
def gas_temperature_from_e(e, b, t_guess, gas, rgas, tmid):
    """Temperature with sensible internal energy ``e`` (Newton on ``h - R T = e``)."""
    r = gas_r(b, rgas)
    t = t_guess
    for _ in range(40):
        cp, h = gas_cp_h(t, b, gas, tmid)
        step = (h - r * t - e) / (cp - r)
        t -= step
        if abs(step) <= 1e-10 * t:
            break
    return t


@njit(cache=True, inline="always")
def gas_temperature_newton_step(e, b, t_guess, gas, rgas, tmid):
    """One Newton step towards ``e(T) = e`` (the Heun predictor needs no more: its error
    ``cv' dT^2/(2 cv)`` is of the order of the predictor's own error)."""
    r = gas_r(b, rgas)
    cp, h = gas_cp_h(t_guess, b, gas, tmid)
    return t_guess - (h - r * t_guess - e) / (cp - r)


@njit(cache=True)
def gas_temperature_from_h(hval, b, t_guess, gas, tmid):
    """Temperature with sensible enthalpy ``h`` (Newton on ``h(T) = h``)."""
    t = t_guess
    for _ in range(40):
        cp, h = gas_cp_h(t, b, gas, tmid)
        step = (h - hval) / cp
        t -= step
        if abs(step) <= 1e-10 * t:
            break
    return t
