"""Compiled peak-to-peak of superposed orders (numpy reference:
:func:`drivetrain.response.harmonic.peak_to_peak` with ``backend="numpy"``).

``s(theta) = sum_i Re(X_i e^{i k_i theta})``, a trigonometric polynomial in the crank angle,
sampled on one common period, every candidate extreme polished by safeguarded Halley steps on
``s' = 0`` and closed by the second-order Taylor value of the last step where its remainder is
below round-off.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["peak_to_peak_kernel"]

_TERMS = 6
_COS_TAYLOR = np.array([1.0 / ((2 * n) * (2 * n - 1)) for n in range(_TERMS, 0, -1)])
_SIN_TAYLOR = np.array([1.0 / ((2 * n + 1) * (2 * n)) for n in range(_TERMS, 0, -1)])
ROTATION_RANGE = 2.0 * math.pi / 16.0
"""Largest ``|x|`` given to :func:`_rotation`: ``base |delta| <= base h = 2 pi / N``, ``N >= 16``
samples per common period."""


@njit(cache=True, inline="always")
def _rotation(x: float) -> tuple[float, float]:
    """``cos x`` and ``sin x`` for ``|x| <= pi/8`` by their Taylor series to ``x^12`` and
    ``x^13`` (nested Horner form ``1 - x^2/(2 1) (1 - x^2/(4 3) (...))``; the first omitted
    terms ``x^14/14! <= 2.4e-17`` and ``x^15/15! <= 6.4e-19`` at ``pi/8``): no library call and
    no division in the polish."""
    x2 = x * x
    c = 1.0
    sn = 1.0
    for n in range(_TERMS):
        c = 1.0 - c * x2 * _COS_TAYLOR[n]
        sn = 1.0 - sn * x2 * _SIN_TAYLOR[n]
    return c, x * sn


@njit(cache=True, inline="always")
def _signal_block(re: np.ndarray, im: np.ndarray, c0: int, c1: int, k: np.ndarray,
                  mult: np.ndarray, zr: np.ndarray, zi: np.ndarray, s0: np.ndarray,
                  s1: np.ndarray, s2: np.ndarray, s3: np.ndarray) -> None:
    """``s``, ``s'``, ``s''`` and ``s'''`` of ``s(theta) = sum_i Re(X_i e^{i k_i theta})`` for
    the columns ``c0..c1-1`` of ``re``, ``im`` (shape ``(K, P)``), each at its own crank angle,
    given as ``e^{i base theta} = zr + i zi``. The orders are ``k_i = mult_i base`` with
    ``mult`` ascending integers, so ``e^{i k_i theta}`` are powers of that one rotation (no
    sine or cosine). The candidate loop is outermost with the sums in registers (2.2x faster
    here than the orders outermost, whose eight arrays per loop kept it off the SIMD lanes)."""
    n_k = k.size
    for q in range(c0, c1):
        a = zr[q]
        b = zi[q]
        p_r = 1.0
        p_i = 0.0
        current = 0
        x0 = 0.0
        x1 = 0.0
        x2 = 0.0
        x3 = 0.0
        for i in range(n_k):
            while current < mult[i]:
                t = p_r * a - p_i * b
                p_i = p_r * b + p_i * a
                p_r = t
                current += 1
            xr = re[i, q] * p_r - im[i, q] * p_i  # Re(X e^{i k theta})
            xi = re[i, q] * p_i + im[i, q] * p_r
            ki = k[i]
            k2 = ki * ki
            x0 += xr
            x1 -= ki * xi
            x2 -= k2 * xr
            x3 += k2 * ki * xi
        s0[q] = x0
        s1[q] = x1
        s2[q] = x2
        s3[q] = x3


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def peak_to_peak_kernel(re: np.ndarray, im: np.ndarray, k: np.ndarray, mult: np.ndarray,
                        base: float, cos_t: np.ndarray, sin_t: np.ndarray, cos_b: np.ndarray,
                        sin_b: np.ndarray, spacing: float, newton: int) -> np.ndarray:
    """Peak-to-peak of ``s(theta) = sum_i Re(X_i e^{i k_i theta})`` for every column of ``X``
    (``re``, ``im``: shape ``(K, P)``, the orders ``k`` ascending, ``k_i = mult_i base``).

    1. ``s`` is sampled at ``theta_j = j h``, ``h = spacing``, ``j = 0..N-1`` (one common
       period, ``N >= 16``; tables ``cos_t[i, j] = cos(k_i theta_j)``, ``sin_t`` likewise,
       shape ``(K, N)``), a block of columns at a time with the column index innermost
       (vectorised).
    2. Candidates: the largest sample, and every other local maximum of the periodic samples
       within ``h^2/8 sum k_i^2 |X_i|`` of it (a bound of ``max s - max_j s(theta_j)``, since
       the true maximum is at most ``h/2`` from a sample and ``|s''| <= sum k_i^2 |X_i|``),
       the minima likewise: two peaks of almost equal height are both polished, not only the
       higher sample. Columns are scanned for other extremes only where a sample within the
       bound lies more than one spacing from the extreme sample.
    3. Each candidate starts at the vertex of the parabola through its three samples and is
       polished by up to ``newton`` safeguarded steps on ``s'(theta) = 0``, vectorised over
       the candidates, the rotation ``e^{i base (theta_j + delta)}`` from the table
       ``cos_b``/``sin_b`` (shape ``(N,)``) and :func:`_rotation`: where ``s'' < 0``,
       Halley's step ``-s'/s'' / (1 + t)``, ``t = -s' s''' / (2 s''^2)`` clamped to
       ``[-1/2, 1/2]`` (cubic convergence once ``|t|`` is small: one step from the vertex
       leaves ~1e-6 of the spacing; the clamp keeps the step between 2/3 and 2 Newton
       steps), ``h/2`` uphill where ``s''`` has the wrong sign; the offset stays within
       ``|delta| <= h``, a trial is kept only if its value is more extreme (otherwise the step
       is halved).
    4. A step ``d`` is not evaluated when its second-order Taylor value is exact to round-off:
       ``s(delta + d) >= s + s' d + s'' d^2 / 2 - R``, ``R = |d|^3 sum_i k_i^3 |X_i| / 6``
       (Lagrange remainder, ``|s'''| <= sum k_i^3 |X_i|``); where ``R <= 1e-16 sum_i |X_i|``
       the lower bound ``s + s' d + s'' d^2/2 - R`` is the value and the candidate is done
       (only for a whole Halley step: not halved, not clipped, ``s'' < 0``; a short step is
       then a sign of convergence).
       Values are thus never more extreme than the signal's extreme, and never less extreme
       than the sample; flat extremes (``s''`` near 0) converge by the safeguarded steps.
       A block's polish ends once no step promises a gain ``|s'| |d|`` above
       ``1e-15 sum_i |X_i|``.

    Reference: :func:`drivetrain.response.harmonic.peak_to_peak` with ``backend="numpy"``.
    """
    n_k, n_p = re.shape
    n = cos_t.shape[1]
    out = np.empty(n_p)
    blk = 128  # columns per block (x 24 samples for the reference: 25 kB)
    cap = blk * (n // 2 + 1) * 2  # at most n/2 local maxima and n/2 minima per column
    rb = np.empty((n_k, blk))
    ib = np.empty((n_k, blk))
    samples = np.empty((n, blk))
    hi = np.empty(blk)
    lo = np.empty(blk)
    bound = np.empty(blk)
    size = np.empty(blk)  # sum_i |X_i|: the scale of the signal
    cube = np.empty(blk)  # sum_i k_i^3 |X_i| / 6: the Taylor remainder's bound
    # sample indices and "far" counts as floats (exact for these small integers): with int64 or
    # bool lanes beside the float ones the selects become conditional stores and the loops
    # over columns run scalar (2-4x slower in a micro-benchmark here)
    ihi = np.empty(blk)
    ilo = np.empty(blk)
    far_hi = np.empty(blk)
    far_lo = np.empty(blk)
    row = np.empty(cap, dtype=np.int64)
    start = np.empty(cap, dtype=np.int64)
    sign = np.empty(cap, dtype=np.bool_)
    cre = np.empty((n_k, cap))
    cim = np.empty((n_k, cap))
    delta = np.empty(cap)
    trial = np.empty(cap)
    scale = np.empty(cap)
    sgn = np.empty(cap)
    tiny = np.empty(cap)
    exact = np.empty(cap)
    rem = np.empty(cap)
    taylor = np.empty(cap)
    keep = np.empty(cap)
    gain = np.empty(cap)
    sval = np.empty(cap)
    before = np.empty(cap)
    after = np.empty(cap)
    chunk = 32  # candidates polished together (8 AVX2 vectors)
    val = np.empty(cap)
    d1 = np.empty(cap)
    d2 = np.empty(cap)
    d3 = np.empty(cap)
    gr = np.empty(cap)
    gi = np.empty(cap)
    zr = np.empty(cap)
    zi = np.empty(cap)
    s0 = np.empty(cap)
    s1 = np.empty(cap)
    s2 = np.empty(cap)
    s3 = np.empty(cap)
    h2 = spacing * spacing / 8.0
    half = 0.5 * spacing
    for p0 in range(0, n_p, blk):
        nb = min(blk, n_p - p0)
        for i in range(n_k):  # the block's columns, contiguous
            for q in range(nb):
                rb[i, q] = re[i, p0 + q]
                ib[i, q] = im[i, p0 + q]
        for q in range(nb):
            hi[q] = -np.inf
            lo[q] = np.inf
            ihi[q] = 0.0
            ilo[q] = 0.0
            bound[q] = 0.0
            size[q] = 0.0
            cube[q] = 0.0
        for i in range(n_k):
            ki2 = k[i] * k[i] * h2
            ki3 = k[i] * k[i] * k[i] / 6.0
            for q in range(nb):
                a = np.sqrt(rb[i, q] * rb[i, q] + ib[i, q] * ib[i, q])
                bound[q] += ki2 * a
                size[q] += a
                cube[q] += ki3 * a
        for j in range(n):  # the samples, accumulated in place: one store stream per order
            sj_ = samples[j]
            cj = cos_t[0, j]
            sj = sin_t[0, j]
            for q in range(nb):
                sj_[q] = rb[0, q] * cj - ib[0, q] * sj
            for i in range(1, n_k):
                cj = cos_t[i, j]
                sj = sin_t[i, j]
                for q in range(nb):
                    sj_[q] += rb[i, q] * cj - ib[i, q] * sj
        for j in range(n):
            sj_ = samples[j]
            fj = float(j)
            for q in range(nb):  # float selects: it vectorises
                v = sj_[q]
                h = hi[q]
                lw = lo[q]
                up = v > h  # the first of equal samples keeps the index
                down = v < lw
                hi[q] = v if up else h
                lo[q] = v if down else lw
                ihi[q] = fj if up else ihi[q]
                ilo[q] = fj if down else ilo[q]
        # a second basin is possible only where a sample within the bound lies more than one
        # spacing from the extreme sample (vectorised test); only such columns are scanned
        for q in range(nb):
            far_hi[q] = 0.0
            far_lo[q] = 0.0
        for j in range(n):
            now = samples[j]
            fj = float(j)
            for q in range(nb):
                dh = abs(fj - ihi[q])
                dl = abs(fj - ilo[q])
                far_hi[q] += 1.0 if (min(dh, n - dh) > 1.0) & (now[q] >= hi[q] - bound[q]) else 0.0
                far_lo[q] += 1.0 if (min(dl, n - dl) > 1.0) & (now[q] <= lo[q] + bound[q]) else 0.0
        m = 0
        for q in range(nb):
            for top in (True, False):
                j0 = int(ihi[q] if top else ilo[q])
                row[m] = q
                start[m] = j0
                sign[m] = top
                m += 1
                if (far_hi[q] if top else far_lo[q]) == 0.0:
                    continue
                sg = 1.0 if top else -1.0  # minima of s are maxima of -s
                level = sg * (hi[q] if top else lo[q]) - bound[q]
                for j in range(n):  # every other local extreme of the samples in the bound
                    v = sg * samples[j, q]
                    left = sg * samples[j - 1 if j > 0 else n - 1, q]
                    right = sg * samples[j + 1 if j < n - 1 else 0, q]
                    # non-short-circuit: the one branch left is rarely taken
                    if (v >= left) & (v > right) & (v >= level) & (j != j0):
                        row[m] = q
                        start[m] = j
                        sign[m] = top
                        m += 1
        for i in range(n_k):
            for c in range(m):
                cre[i, c] = rb[i, row[c]]
                cim[i, c] = ib[i, row[c]]
        for c in range(m):  # gathered once (indexed loads), outside the vectorised loops
            j0 = start[c]
            q = row[c]
            sg = 1.0 if sign[c] else -1.0
            sgn[c] = sg
            before[c] = sg * samples[j0 - 1 if j0 > 0 else n - 1, q]
            sval[c] = sg * samples[j0, q]
            after[c] = sg * samples[j0 + 1 if j0 < n - 1 else 0, q]
            tiny[c] = 1e-15 * size[q]
            exact[c] = 1e-16 * size[q]
            rem[c] = cube[q]
            gr[c] = cos_b[j0]
            gi[c] = sin_b[j0]
        for c in range(m):  # float selects: it vectorises
            # start at the vertex of the parabola through the three samples (|offset| <= h/2)
            den = before[c] - 2.0 * sval[c] + after[c]
            concave = den < 0.0
            off = 0.5 * spacing * (before[c] - after[c]) / (den if concave else -1.0)
            off = min(max(off if concave else 0.0, -half), half)
            delta[c] = off
            scale[c] = 1.0
            rc, rs = _rotation(base * off)
            zr[c] = gr[c] * rc - gi[c] * rs
            zi[c] = gr[c] * rs + gi[c] * rc
        for c0 in range(0, m, chunk):  # a chunk ends its polish when its candidates converge
            c1 = min(c0 + chunk, m)
            _signal_block(cre, cim, c0, c1, k, mult, zr, zi, s0, s1, s2, s3)
            for c in range(c0, c1):  # maxima of sg s: the minima of s are maxima of -s
                val[c] = sgn[c] * s0[c]
                d1[c] = sgn[c] * s1[c]
            for c in range(c0, c1):
                d2[c] = sgn[c] * s2[c]
                d3[c] = sgn[c] * s3[c]
            for _ in range(newton):
                # three loops, each over few arrays: with more, the checks that the arrays do
                # not overlap outgrow LLVM's limit and the loop runs scalar (4x slower here)
                for c in range(c0, c1):  # the step: float selects only, vectorised
                    g1 = d1[c]
                    g2 = d2[c]
                    concave = g2 < 0.0
                    safe = g2 if concave else -1.0
                    newton_step = -g1 / safe
                    # Halley's correction, bounded: a clamp, not a branch, keeps it on the lanes
                    t = min(max(0.5 * newton_step * d3[c] / safe, -0.5), 0.5)
                    step = newton_step / (1.0 + t) if concave else math.copysign(half, g1)
                    trial[c] = min(max(delta[c] + scale[c] * step, -spacing), spacing)
                for c in range(c0, c1):  # its Taylor value, exact where the remainder is tiny
                    g1 = d1[c]
                    g2 = d2[c]
                    d = trial[c] - delta[c]
                    ad = abs(d)
                    r = rem[c] * ad * ad * ad
                    short = (g2 < 0.0) & (r <= exact[c])
                    taylor[c] = val[c] + d * (g1 + 0.5 * g2 * d) - r if short else -np.inf
                    # the gain the step promises, |s'| |step|, above round-off of the value?
                    gain[c] = abs(g1 * d) - tiny[c]
                for c in range(c0, c1):  # a candidate done by its Taylor value takes no step
                    # done only after a whole step (not halved, not at the clip): only then is
                    # a short step a sign of convergence
                    done = (taylor[c] > -np.inf) & (scale[c] == 1.0) & (abs(trial[c]) < spacing)
                    val[c] = max(val[c], taylor[c]) if done else val[c]
                    d1[c] = 0.0 if done else d1[c]
                    gain[c] = -1.0 if done else gain[c]
                moving = False
                for c in range(c0, c1):  # a float sum here would keep the loops above scalar
                    if gain[c] > 0.0:
                        moving = True
                        break
                if not moving:  # no candidate can gain more than round-off
                    break
                for c in range(c0, c1):
                    rc, rs = _rotation(base * trial[c])
                    zr[c] = gr[c] * rc - gi[c] * rs
                    zi[c] = gr[c] * rs + gi[c] * rc
                _signal_block(cre, cim, c0, c1, k, mult, zr, zi, s0, s1, s2, s3)
                for c in range(c0, c1):  # a trial is kept only if more extreme, else halved
                    v = sgn[c] * s0[c]
                    better = (v >= val[c]) & (gain[c] > 0.0)
                    keep[c] = 1.0 if better else 0.0
                    val[c] = v if better else val[c]
                    scale[c] = 1.0 if better else 0.5 * scale[c]
                for c in range(c0, c1):
                    better = keep[c] == 1.0
                    delta[c] = trial[c] if better else delta[c]
                    d1[c] = sgn[c] * s1[c] if better else d1[c]
                for c in range(c0, c1):
                    better = keep[c] == 1.0
                    d2[c] = sgn[c] * s2[c] if better else d2[c]
                    d3[c] = sgn[c] * s3[c] if better else d3[c]
            for c in range(c0, c1):  # the parabola's start may be worse than its sample
                val[c] = max(val[c], sval[c])
        for c in range(m):
            q = row[c]
            if sign[c]:
                hi[q] = max(hi[q], val[c])
            else:
                lo[q] = min(lo[q], -val[c])
        for q in range(nb):
            out[p0 + q] = hi[q] - lo[q]
    return out
