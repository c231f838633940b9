"""Compiled kernels of the forced response over many variants (numpy reference:
:mod:`drivetrain.response.batch`).

``harmonic_batch`` solves ``(C - Omega^2 M + i Omega D) q = k_e F`` for every variant and speed
with a banded complex-symmetric ``L D L^T`` factorisation (no pivoting; ``Z`` is complex
symmetric and, with the chain's tree topology, banded: the reference has bandwidth 2), falling
back to Gaussian elimination with partial pivoting when a pivot is small. ``harmonic_batch_modal``
sums the modal receptances of classically (modally) damped variants,
``q = sum_i v_i v_i^T k_e F / (omega_i^2 - Omega^2 + 2 i zeta_i omega_i Omega)``.
Both return the torque amplitudes ``|(c_k + i Omega d_k) g_k^T q|`` of the requested springs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["harmonic_batch", "harmonic_batch_modal", "harmonic_solve", "peak_to_peak_kernel"]


@njit(cache=True)
def _solve_pivoted(a: np.ndarray, b: np.ndarray) -> None:
    """Gaussian elimination with partial pivoting, in place; the solution is left in ``b``."""
    n = b.size
    for k in range(n):
        p = k
        best = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > best:
                best = abs(a[i, k])
                p = i
        if p != k:
            for j in range(n):
                t = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = t
            t = b[k]
            b[k] = b[p]
            b[p] = t
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            f = a[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
                b[i] -= f * b[k]
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


BLOCK = 128
"""Speeds factorised together by :func:`_band_block`: the innermost loops run over this many
independent systems (SIMD across speeds, no dependency chain through the pivots); the
work arrays, ``2 (n (bw + 1) + n) BLOCK`` floats, stay in the L1 cache for the reference."""


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _band_block(cb: np.ndarray, mb: np.ndarray, db: np.ndarray, w: np.ndarray, bw: int,
                nb: int, zr: np.ndarray, zi: np.ndarray, br: np.ndarray, bi: np.ndarray,
                pr: np.ndarray, pi: np.ndarray, fr: np.ndarray, fi: np.ndarray,
                tol: np.ndarray, ok: np.ndarray) -> None:
    """Banded ``L D L^T`` solves of ``nb`` complex-symmetric systems at once, in place.

    ``Z_s = C - w_s^2 M + i w_s D`` from band storage (``cb[i, t] = C[i, i - t]``,
    ``t = 0..bw``, likewise ``mb``, ``db``); right-hand sides ``br + i bi`` (shape
    ``(n, BLOCK)``, the speed index last) are overwritten by the solutions. Real and imaginary
    parts are separate float arrays and every innermost loop runs over the speeds, so the loops
    vectorise and the pivot divisions of different speeds overlap. ``pr + i pi`` receive the
    reciprocal pivots; ``fr``, ``fi``, ``tol`` are work arrays of length ``BLOCK``. ``ok[s]`` is
    False where a pivot fell below ``1e-13`` of the largest diagonal entry (squared moduli
    compared); that solution is invalid and must be redone with pivoting
    (:func:`_pivoted_at`). Cost per system: ``n (bw + 1) (bw + 2) / 2`` complex multiply-adds
    (``~4 n`` for a tridiagonal ``Z``).
    """
    n = cb.shape[0]
    for i in range(n):
        for t in range(min(i, bw) + 1):
            c0 = cb[i, t]
            m0 = mb[i, t]
            d0 = db[i, t]
            for s in range(nb):
                zr[i, t, s] = c0 - w[s] * w[s] * m0
                zi[i, t, s] = w[s] * d0
    for s in range(nb):
        ok[s] = True
        tol[s] = 0.0
    for i in range(n):
        for s in range(nb):
            tol[s] = max(tol[s], zr[i, 0, s] * zr[i, 0, s] + zi[i, 0, s] * zi[i, 0, s])
    for s in range(nb):
        tol[s] *= 1e-26
    for k in range(n):
        for s in range(nb):
            dr = zr[k, 0, s]
            di = zi[k, 0, s]
            a2 = dr * dr + di * di
            if a2 <= tol[s]:
                ok[s] = False
                a2 = 1.0
            inv = 1.0 / a2  # 1 / d = conj(d) / |d|^2
            pr[k, s] = dr * inv
            pi[k, s] = -di * inv
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            # f = Z[i, k] / d; column k stays unscaled until every row is updated
            for s in range(nb):
                ar = zr[i, i - k, s]
                ai = zi[i, i - k, s]
                fr[s] = ar * pr[k, s] - ai * pi[k, s]
                fi[s] = ar * pi[k, s] + ai * pr[k, s]
            for j in range(k + 1, i + 1):
                for s in range(nb):
                    gr = zr[j, j - k, s]
                    gi = zi[j, j - k, s]
                    zr[i, i - j, s] -= fr[s] * gr - fi[s] * gi
                    zi[i, i - j, s] -= fr[s] * gi + fi[s] * gr
            for s in range(nb):
                xr = br[k, s]
                xi = bi[k, s]
                br[i, s] -= fr[s] * xr - fi[s] * xi
                bi[i, s] -= fr[s] * xi + fi[s] * xr
        for i in range(k + 1, hi):
            for s in range(nb):
                ar = zr[i, i - k, s]
                ai = zi[i, i - k, s]
                zr[i, i - k, s] = ar * pr[k, s] - ai * pi[k, s]
                zi[i, i - k, s] = ar * pi[k, s] + ai * pr[k, s]
    for k in range(n - 1, -1, -1):
        hi = min(n, k + bw + 1)
        for s in range(nb):
            xr = br[k, s] * pr[k, s] - bi[k, s] * pi[k, s]
            xi = br[k, s] * pi[k, s] + bi[k, s] * pr[k, s]
            br[k, s] = xr
            bi[k, s] = xi
        for i in range(k + 1, hi):
            for s in range(nb):
                lr = zr[i, i - k, s]
                li = zi[i, i - k, s]
                br[k, s] -= lr * br[i, s] - li * bi[i, s]
                bi[k, s] -= lr * bi[i, s] + li * br[i, s]


@njit(cache=True)
def _pivoted_at(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                force: np.ndarray, w: float, f: complex, z: np.ndarray, b: np.ndarray) -> None:
    """Dense ``Z q = k_e f`` at one frequency with partial pivoting; ``q`` left in ``b``."""
    n = b.size
    w2 = w * w
    for i in range(n):
        for j in range(n):
            z[i, j] = complex(stiffness[i, j] - w2 * mass[i, j], w * damping[i, j])
        b[i] = force[i] * f
    _solve_pivoted(z, b)


@njit(cache=True)
def _to_band(a: np.ndarray, bw: int, out: np.ndarray) -> None:
    """``out[i, t] = a[i, i - t]`` for ``t = 0..min(i, bw)`` (lower band storage)."""
    n = a.shape[0]
    for i in range(n):
        for t in range(min(i, bw) + 1):
            out[i, t] = a[i, i - t]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def harmonic_batch(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                   force: np.ndarray, twist: np.ndarray, c: np.ndarray, d: np.ndarray,
                   omega: np.ndarray, torque: np.ndarray, bandwidth: int) -> np.ndarray:
    """Torque amplitudes of ``V`` variants at ``S`` frequencies.

    Parameters
    ----------
    mass, stiffness, damping
        ``M``, ``C``, ``D`` of every variant, shape ``(V, n, n)``, symmetric.
    force
        ``k_e``, shape ``(n,)``.
    twist
        ``g_k`` of the requested springs, shape ``(m, n)``.
    c, d
        Their stiffness and damper coefficients per variant, shape ``(V, m)``.
    omega, torque
        Frequencies [rad/s] and excitation phasors [N*m], shape ``(S,)``.
    bandwidth
        Lower bandwidth of ``Z`` (``n - 1`` for a dense matrix: then the band solve is a dense
        ``L D L^T``).

    Returns
    -------
    numpy.ndarray
        ``|T|``, shape ``(V, S, m)``.
    """
    n_var = mass.shape[0]
    n = mass.shape[1]
    m = twist.shape[0]
    n_s = omega.size
    bw = bandwidth
    out = np.empty((n_var, n_s, m))
    mb = np.zeros((n, bw + 1))
    cb = np.zeros((n, bw + 1))
    db = np.zeros((n, bw + 1))
    zr = np.empty((n, bw + 1, BLOCK))
    zi = np.empty((n, bw + 1, BLOCK))
    br = np.empty((n, BLOCK))
    bi = np.empty((n, BLOCK))
    pr = np.empty((n, BLOCK))
    pi = np.empty((n, BLOCK))
    ok = np.empty(BLOCK, dtype=np.bool_)
    fr = np.empty(BLOCK)
    fi = np.empty(BLOCK)
    gr = np.empty(BLOCK)
    gi = np.empty(BLOCK)
    tol = np.empty(BLOCK)
    tr = np.empty(m)
    ti = np.empty(m)
    z = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    for v in range(n_var):
        _to_band(mass[v], bw, mb)
        _to_band(stiffness[v], bw, cb)
        _to_band(damping[v], bw, db)
        for s0 in range(0, n_s, BLOCK):
            nb = min(BLOCK, n_s - s0)
            w = omega[s0:s0 + nb]
            for s in range(nb):
                fr[s] = torque[s0 + s].real
                fi[s] = torque[s0 + s].imag
            for i in range(n):
                fe = force[i]
                for s in range(nb):
                    br[i, s] = fe * fr[s]
                    bi[i, s] = fe * fi[s]
            _band_block(cb, mb, db, w, bw, nb, zr, zi, br, bi, pr, pi, gr, gi, tol, ok)
            for s in range(nb):
                if not ok[s]:
                    _pivoted_at(mass[v], stiffness[v], damping[v], force, w[s],
                                torque[s0 + s], z, b)
                    for i in range(n):
                        br[i, s] = b[i].real
                        bi[i, s] = b[i].imag
            for s in range(nb):
                ws = w[s]
                for k in range(m):
                    tr[k] = 0.0
                    ti[k] = 0.0
                for i in range(n):
                    qr = br[i, s]
                    qi = bi[i, s]
                    for k in range(m):
                        g = twist[k, i]
                        tr[k] += g * qr
                        ti[k] += g * qi
                for k in range(m):
                    # T = (c + i w d) g^T q
                    xr = c[v, k] * tr[k] - ws * d[v, k] * ti[k]
                    xi = c[v, k] * ti[k] + ws * d[v, k] * tr[k]
                    out[v, s0 + s, k] = np.sqrt(xr * xr + xi * xi)
    return out


@njit(cache=True)
def harmonic_batch_modal(omega2: np.ndarray, shapes: np.ndarray, zetas: np.ndarray,
                         force: np.ndarray, twist: np.ndarray, c: np.ndarray,
                         omega: np.ndarray, torque: np.ndarray) -> np.ndarray:
    """Torque amplitudes of modally damped variants by modal superposition.

    Parameters
    ----------
    omega2, shapes
        Undamped eigenvalues ``(V, n)`` and mass-normalised modes ``(V, n, n)`` (columns).
    zetas
        Modal damping ratios, shape ``(V, n)``.
    force, twist, c, omega, torque
        As in :func:`harmonic_batch` (no element dampers: the spring torque is ``c_k g_k^T q``).
    """
    n_var, n = omega2.shape
    m = twist.shape[0]
    n_s = omega.size
    out = np.empty((n_var, n_s, m))
    part = np.empty((m, n))
    wn = np.empty(n)
    h = np.empty(n)
    r = np.empty(n, dtype=np.complex128)
    for v in range(n_var):
        for i in range(n):
            vf = 0.0
            for j in range(n):
                vf += shapes[v, j, i] * force[j]
            for k in range(m):
                gv = 0.0
                for j in range(n):
                    gv += twist[k, j] * shapes[v, j, i]
                part[k, i] = c[v, k] * gv * vf
            wn[i] = np.sqrt(max(omega2[v, i], 0.0))
            h[i] = 2.0 * zetas[v, i] * wn[i]
        for s in range(n_s):
            w = omega[s]
            w2 = w * w
            for i in range(n):
                re = omega2[v, i] - w2
                im = h[i] * w
                den = re * re + im * im
                r[i] = complex(re / den, -im / den)
            f = torque[s]
            for k in range(m):
                t = 0.0 + 0.0j
                for i in range(n):
                    t += part[k, i] * r[i]
                out[v, s, k] = abs(t * f)
    return out


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def harmonic_solve(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                   force: np.ndarray, omega: np.ndarray, torque: np.ndarray,
                   bandwidth: int) -> np.ndarray:
    """Coordinate phasors ``q`` of one system at ``S`` frequencies, shape ``(S, n)`` (the
    solve of :func:`harmonic_batch` without the output map)."""
    n = mass.shape[0]
    n_s = omega.size
    bw = bandwidth
    out = np.empty((n_s, n), dtype=np.complex128)
    mb = np.zeros((n, bw + 1))
    cb = np.zeros((n, bw + 1))
    db = np.zeros((n, bw + 1))
    _to_band(mass, bw, mb)
    _to_band(stiffness, bw, cb)
    _to_band(damping, bw, db)
    zr = np.empty((n, bw + 1, BLOCK))
    zi = np.empty((n, bw + 1, BLOCK))
    br = np.empty((n, BLOCK))
    bi = np.empty((n, BLOCK))
    pr = np.empty((n, BLOCK))
    pi = np.empty((n, BLOCK))
    ok = np.empty(BLOCK, dtype=np.bool_)
    fr = np.empty(BLOCK)
    fi = np.empty(BLOCK)
    gr = np.empty(BLOCK)
    gi = np.empty(BLOCK)
    tol = np.empty(BLOCK)
    z = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    for s0 in range(0, n_s, BLOCK):
        nb = min(BLOCK, n_s - s0)
        w = omega[s0:s0 + nb]
        for s in range(nb):
            fr[s] = torque[s0 + s].real
            fi[s] = torque[s0 + s].imag
        for i in range(n):
            fe = force[i]
            for s in range(nb):
                br[i, s] = fe * fr[s]
                bi[i, s] = fe * fi[s]
        _band_block(cb, mb, db, w, bw, nb, zr, zi, br, bi, pr, pi, gr, gi, tol, ok)
        for s in range(nb):
            if ok[s]:
                for i in range(n):
                    out[s0 + s, i] = complex(br[i, s], bi[i, s])
            else:
                _pivoted_at(mass, stiffness, damping, force, w[s], torque[s0 + s], z, b)
                for i in range(n):
                    out[s0 + s, i] = b[i]
    return out


@njit(cache=True, inline="always")
def _signal(re: np.ndarray, im: np.ndarray, p: int, k: np.ndarray, mult: np.ndarray,
            base: float, th: float) -> tuple[float, float, float]:
    """``s``, ``s'`` and ``s''`` of ``sum Re(X e^{i k th})`` for row ``p``; the orders are
    ``k = mult * base`` with ``mult`` ascending integers, so ``e^{i k th}`` are powers of one
    ``e^{i base th}`` (one sine and cosine per call)."""
    z = complex(np.cos(base * th), np.sin(base * th))
    power = 1.0 + 0.0j
    current = 0
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for i in range(k.size):
        while current < mult[i]:
            power *= z
            current += 1
        x = complex(re[p, i], im[p, i]) * power
        s0 += x.real
        s1 -= k[i] * x.imag
        s2 -= k[i] * k[i] * x.real
    return s0, s1, s2


@njit(cache=True)
def peak_to_peak_kernel(re: np.ndarray, im: np.ndarray, k: np.ndarray, mult: np.ndarray,
                        base: float, cos_t: np.ndarray, sin_t: np.ndarray, theta: np.ndarray,
                        spacing: float, newton: int) -> np.ndarray:
    """Peak-to-peak of ``s(theta) = sum_k Re(X_k e^{i k theta})`` for every row of ``X``
    (``re``, ``im``: shape ``(P, K)``): sampled at ``theta`` (tables ``cos(k theta)``,
    ``sin(k theta)`` of shape ``(K, N)``), the extreme samples polished by Newton steps on
    ``s' = 0`` no longer than ``spacing`` (reference: :func:`drivetrain.response.harmonic.
    peak_to_peak` with ``backend="numpy"``)."""
    n_p = re.shape[0]
    n_k, n = cos_t.shape
    out = np.empty(n_p)
    for p in range(n_p):
        hi = -np.inf
        lo = np.inf
        ihi = 0
        ilo = 0
        for j in range(n):
            v = 0.0
            for i in range(n_k):
                v += re[p, i] * cos_t[i, j] - im[p, i] * sin_t[i, j]
            if v > hi:
                hi = v
                ihi = j
            if v < lo:
                lo = v
                ilo = j
        for start, sign in ((ihi, 1.0), (ilo, -1.0)):
            th = theta[start]
            for _ in range(newton):
                s0, s1, s2 = _signal(re, im, p, k, mult, base, th)
                if s2 == 0.0:
                    break
                step = s1 / s2
                if abs(step) >= spacing:
                    break
                th -= step
            s0, s1, s2 = _signal(re, im, p, k, mult, base, th)
            if sign > 0.0 and s0 > hi:
                hi = s0
            if sign < 0.0 and s0 < lo:
                lo = s0
        out[p] = hi - lo
    return out
