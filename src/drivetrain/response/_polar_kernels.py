"""Amplitude and phase of complex arrays in one vectorised pass (numpy reference:
:func:`numpy.abs` and :func:`numpy.angle`).

``numpy.angle`` calls the C library's ``atan2`` once per element (about 25 ns here); the
forced response stores the phase of every spring torque part and inertia angle (some 10^5
values per gear set), so the phase dominated building the result. :func:`_atan2` evaluates the
arctangent without a library call or a branch: the argument is reduced to ``t = min/max`` of
``|x|, |y|`` in ``[0, 1]``, for ``t > 0.66`` further to ``(t - 1) / (t + 1)`` (``atan t = pi/4 +
atan((t - 1)/(t + 1))``), and ``atan`` of the reduced argument ``u`` (``|u| <= 0.66``) is the
rational approximation ``u + u z P(z) / Q(z)``, ``z = u^2``, with the coefficients of the Cephes
library's double-precision ``atan`` (S. L. Moshier, *Methods and Programs for Mathematical
Functions*, 1989; relative error below 2.2e-16 on that range). The quadrant follows from the
signs (``pi/2 - r`` if ``|y| > |x|``, ``pi - r`` if ``x`` has its sign bit set, the sign of
``y``), so signed zeros give the C library's results (``atan2(+-0, -0) = +-pi``). The phase
is within one unit in the last place of ``numpy.angle``, the amplitude ``max(|x|, |y|)
sqrt(1 + t^2)`` within two of ``numpy.abs`` (tests/response/test_polar.py); every select
compiles to a blend, so the loop runs on SIMD lanes (about 3 ns per value instead of 25).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["polar"]

# Cephes atan.c (double): atan(u) = u + u z P(z) / Q(z), z = u^2, |u| <= 0.66; Q monic
_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)
P0, P1, P2, P3, P4 = _P
Q0, Q1, Q2, Q3, Q4 = _Q
MOREBITS = 6.123233995736765886130e-17
"""``pi/2`` minus its double (Cephes): added where ``pi/4``, ``pi/2``, ``pi`` enter a sum."""


@njit(cache=True, inline="always", fastmath={"contract"})
def _polar(x: float, y: float) -> tuple[float, float]:
    """``hypot(x, y)`` (as ``max sqrt(1 + t^2)``: no overflow or underflow) and ``atan2(y, x)``
    for finite ``x``, ``y`` (see the module docstring)."""
    ay = abs(y)
    ax = abs(x)
    hi = max(ax, ay)
    t = min(ax, ay) / (hi if hi > 0.0 else 1.0)  # in [0, 1]; 0 at the origin
    big = t > 0.66
    u = (t - 1.0) / (t + 1.0) if big else t
    z = u * u
    p = (((P0 * z + P1) * z + P2) * z + P3) * z + P4
    q = ((((z + Q0) * z + Q1) * z + Q2) * z + Q3) * z + Q4
    r = u + u * z * (p / q)
    r = r + (0.25 * math.pi + 0.5 * MOREBITS) if big else r
    r = (0.5 * math.pi + MOREBITS) - r if ay > ax else r
    r = (math.pi + 2.0 * MOREBITS) - r if math.copysign(1.0, x) < 0.0 else r
    return hi * math.sqrt(1.0 + t * t), math.copysign(r, y)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def _polar_flat(z: np.ndarray, amp: np.ndarray, phase: np.ndarray) -> None:
    for i in range(z.size):
        amp[i], phase[i] = _polar(z[i].real, z[i].imag)


def polar(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``|z|`` and ``arg z`` [rad, in ``[-pi, pi]``] of a complex array, same shape.

    Parameters
    ----------
    z
        Complex values (finite).

    Returns
    -------
    tuple of numpy.ndarray
        Amplitude and phase, within two and one units in the last place of :func:`numpy.abs`
        and :func:`numpy.angle`.
    """
    flat = np.ascontiguousarray(z, dtype=np.complex128).reshape(-1)
    amp = np.empty(flat.size)
    phase = np.empty(flat.size)
    _polar_flat(flat, amp, phase)
    return amp.reshape(np.shape(z)), phase.reshape(np.shape(z))
