"""Numba kernels of the manoeuvre profiles (speed and pedal against time: value and slope) and of
the crank-angle crossing test of the cylinder events."""

from __future__ import annotations

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import bracket, njit, table_interp, wrap720

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# manoeuvre profiles
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def profile_value(ts, vs, t):
    """Value of the piecewise linear profile at ``t`` (constant beyond its ends)."""
    return table_interp(t, ts, vs)


@njit(cache=True, inline="always")
def profile_slope(ts, vs, t):
    """Slope of the piecewise linear profile at ``t`` (binary search: long series from a
    drivetrain run stay cheap); zero outside the table."""
    n = ts.shape[0]
    if n < 2 or t <= ts[0] or t >= ts[n - 1]:
        return 0.0
    lo = bracket(t, ts)
    return (vs[lo + 1] - vs[lo]) / (ts[lo + 1] - ts[lo])


@njit(cache=True, inline="always")
def crossed(angle, phi_old, dphi):
    """True when ``angle`` lies in ``(phi_old, phi_old + dphi]`` modulo 720 deg (both angles in
    ``[0, 720)``)."""
    d = wrap720(angle - phi_old)
    return d > 0.0 and d <= dphi
