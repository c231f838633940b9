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
def _mixed(gas, rng, b, k):
    """Coefficient ``k`` of range ``rng`` of the mixture with burned fraction ``b`` (linear in
    ``b`` between air and burned gas)."""
    return gas[0, rng, k] + b * (gas[1, rng, k] - gas[0, rng, k])


@njit(cache=True, inline="always")
def gas_cp_h(t, b, gas, tmid):
    """``cp(T, b)`` [J/(kg K)] and sensible ``h(T, b)`` [J/kg] of the two-component mixture."""
    rng = 1 if t >= tmid else 0
    c0 = _mixed(gas, rng, b, 0)
    c1 = _mixed(gas, rng, b, 1)
    c2 = _mixed(gas, rng, b, 2)
    c3 = _mixed(gas, rng, b, 3)
    c4 = _mixed(gas, rng, b, 4)
    h0 = _mixed(gas, rng, b, 5)
    h1 = _mixed(gas, rng, b, 6)
    h2 = _mixed(gas, rng, b, 7)
    h3 = _mixed(gas, rng, b, 8)
    h4 = _mixed(gas, rng, b, 9)
    h5 = _mixed(gas, rng, b, 10)
    cp = c0 + t * (c1 + t * (c2 + t * (c3 + t * c4)))
    h = t * (h0 + t * (h1 + t * (h2 + t * (h3 + t * h4)))) + h5
    return cp, h


@njit(cache=True)
def gas_s0(t, b, gas, tmid):
    """Standard-state entropy ``s0(T, b)`` [J/(kg K)] (mixing entropy excluded)."""
    rng = 1 if t >= tmid else 0
    c0 = _mixed(gas, rng, b, 0)
    c1 = _mixed(gas, rng, b, 1)
    c2 = _mixed(gas, rng, b, 2)
    c3 = _mixed(gas, rng, b, 3)
    c4 = _mixed(gas, rng, b, 4)
    c6 = _mixed(gas, rng, b, 11)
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
