"""Common ground of the engine kernels: the numba options, the constants check, the table lookups.

Every engine kernel module (``engine/_kernels*.py``) compiles with :func:`njit` of this module
(``error_model="numpy"`` and :data:`FASTMATH`) and so imports it first: the check of
:data:`_STAMP` against :data:`.constants.KERNEL_STAMP` runs before any engine kernel compiles or
loads, whichever module a caller imports. :func:`bracket`, :func:`table_interp` (the one table
lookup of all kernels) and :func:`wrap720` serve several subsystems: valves, turbocharger maps,
manoeuvre profiles, controllers and the cylinder events.
"""

from __future__ import annotations

from numba import njit as _numba_njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine import constants as _C

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

_STAMP = (3.26, -0.2, 0.8, -0.55, 6.18, 2.28, 3.24e-3, 0.7, 2300.0, 1.716e-5, 273.15, 110.4,
          6000.0)
if _C.KERNEL_STAMP != _STAMP:  # numba would load machine code with the old values frozen in
    raise ImportError("drivetrain.engine.constants changed: update _STAMP in _kernels_base.py "
                      "(this also invalidates the numba cache of the kernels)")

FASTMATH = {"nsz", "arcp", "contract", "afn"}
"""LLVM fast-math flags of the kernels. ``nnan`` and ``ninf`` are deliberately absent so that
NaN and infinity stay detectable (the divergence checks rely on it); the others allow
reciprocal multiplication, fused multiply-add and approximate library functions. The results
differ from the numpy reference by rounding, and are the same bits whether the kernel was
compiled in this process or loaded from the cache. ``reassoc`` is absent for that reason: with
it (numba 0.68, llvmlite 0.50), the freshly compiled kernel and the same kernel loaded from the
cache gave results some 1e-12 apart (a three-cylinder steady run), so the first run after an
install differed from every later one and from pool workers; it was worth about 4 % of the
engine's speed (`benchmarks/bench_engine.py`, 3 alternating runs at load 0.1-0.4: median 7.69x
real time with it, 7.37x without)."""


def njit(*args, **kwargs):
    """``numba.njit`` with ``error_model="numpy"`` (no ZeroDivisionError branches; a division by
    zero gives inf/nan, which the state checks catch) and :data:`FASTMATH`."""
    kwargs.setdefault("error_model", "numpy")
    kwargs.setdefault("fastmath", FASTMATH)
    if args and callable(args[0]):
        return _numba_njit(**kwargs)(args[0])
    return _numba_njit(*args, **kwargs)


# ------------------------------------------------------------------------------------------------
# table lookups and crank angles (shared by the subsystems)
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def bracket(x, xs):
    """Index ``lo`` of the interval ``xs[lo] <= x < xs[lo + 1]`` of increasing ``xs`` (binary
    search; ``x`` strictly inside ``(xs[0], xs[-1])``)."""
    lo = 0
    hi = xs.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if xs[mid] <= x:
            lo = mid
        else:
            hi = mid
    return lo


@njit(cache=True, inline="always")
def table_interp(x, xs, ys):
    """Piecewise linear interpolation, constant beyond the ends (like ``np.interp``); the one
    table lookup of all kernels (rows of 2-D tables are passed as views ``xs[j, :n]``)."""
    n = xs.shape[0]
    if x <= xs[0]:
        return ys[0]
    if x >= xs[n - 1]:
        return ys[n - 1]
    lo = bracket(x, xs)
    w = (x - xs[lo]) / (xs[lo + 1] - xs[lo])
    return ys[lo] + w * (ys[lo + 1] - ys[lo])


@njit(cache=True, inline="always")
def wrap720(angle):
    """``angle`` modulo 720 deg for ``angle`` in ``[-720, 1440)`` (no fmod call)."""
    if angle < 0.0:
        return angle + 720.0
    if angle >= 720.0:
        return angle - 720.0
    return angle
