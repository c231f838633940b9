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


@njit(cache=True)
def _solve_banded_symmetric(z: np.ndarray, b: np.ndarray, bw: int, work: np.ndarray) -> bool:
    """Banded ``L D L^T`` of complex-symmetric ``z`` (lower band of width ``bw``), in place.

    Returns False (and leaves ``b`` untouched) if a pivot is small relative to the diagonal.
    """
    n = b.size
    scale = 0.0
    for i in range(n):
        if abs(z[i, i]) > scale:
            scale = abs(z[i, i])
    for i in range(n):
        work[i] = b[i]
    for k in range(n):
        d = z[k, k]
        if abs(d) <= 1e-13 * scale:
            return False
        inv = 1.0 / d
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            f = z[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, i + 1):
                    z[i, j] -= f * z[j, k]  # column k still unscaled here
                work[i] -= f * work[k]
        for i in range(k + 1, hi):
            z[i, k] *= inv
    for k in range(n - 1, -1, -1):
        s = work[k] / z[k, k]
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            s -= z[i, k] * work[i]
        work[k] = s
    for i in range(n):
        b[i] = work[i]
    return True


@njit(cache=True, inline="always")
def _solve_band(zb: np.ndarray, work: np.ndarray, bw: int, pivots: np.ndarray) -> bool:
    """``L D L^T`` solve of a complex-symmetric band matrix in band storage
    (``zb[i, t] = Z[i, i - t]``, ``t = 0..bw``), right-hand side in ``work``, in place.
    Returns False if a pivot is small relative to the largest diagonal entry (squared moduli
    are compared: no square roots in the loop). ``pivots`` holds the reciprocal pivots."""
    n = work.size
    scale2 = 0.0
    for i in range(n):
        a2 = zb[i, 0].real ** 2 + zb[i, 0].imag ** 2
        if a2 > scale2:
            scale2 = a2
    for k in range(n):
        d = zb[k, 0]
        if d.real ** 2 + d.imag ** 2 <= 1e-26 * scale2:
            return False
        inv = 1.0 / d
        pivots[k] = inv
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            f = zb[i, i - k] * inv
            for j in range(k + 1, i + 1):
                zb[i, i - j] -= f * zb[j, j - k]  # column k still unscaled here
            work[i] -= f * work[k]
        for i in range(k + 1, hi):
            zb[i, i - k] *= inv
    for k in range(n - 1, -1, -1):
        x = work[k] * pivots[k]
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            x -= zb[i, i - k] * work[i]
        work[k] = x
    return True


@njit(cache=True)
def harmonic_batch(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                   force: np.ndarray, twist: np.ndarray, c: np.ndarray, d: np.ndarray,
                   omega: np.ndarray, torque: np.ndarray, bandwidth: int) -> np.ndarray:
    """Torque amplitudes of ``V`` variants at ``S`` frequencies.

    Parameters
    ----------
    mass, stiffness, damping
        ``M``, ``C``, ``D`` of every variant, shape ``(V, n, n)``.
    force
        ``k_e``, shape ``(n,)``.
    twist
        ``g_k`` of the requested springs, shape ``(m, n)``.
    c, d
        Their stiffness and damper coefficients per variant, shape ``(V, m)``.
    omega, torque
        Frequencies [rad/s] and excitation phasors [N*m], shape ``(S,)``.
    bandwidth
        Lower bandwidth of ``Z`` (``n - 1`` for a dense matrix).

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
    zb = np.empty((n, bw + 1), dtype=np.complex128)
    z = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    pivots = np.empty(n, dtype=np.complex128)
    for v in range(n_var):
        for i in range(n):
            for t in range(min(i, bw) + 1):
                mb[i, t] = mass[v, i, i - t]
                cb[i, t] = stiffness[v, i, i - t]
                db[i, t] = damping[v, i, i - t]
        for s in range(n_s):
            w = omega[s]
            w2 = w * w
            for i in range(n):
                for t in range(min(i, bw) + 1):
                    zb[i, t] = complex(cb[i, t] - w2 * mb[i, t], w * db[i, t])
                b[i] = force[i] * torque[s]
            if not _solve_band(zb, b, bw, pivots):
                for i in range(n):
                    for j in range(n):
                        z[i, j] = complex(stiffness[v, i, j] - w2 * mass[v, i, j],
                                          w * damping[v, i, j])
                    b[i] = force[i] * torque[s]
                _solve_pivoted(z, b)
            for k in range(m):
                t = 0.0 + 0.0j
                for i in range(n):
                    if twist[k, i] != 0.0:
                        t += twist[k, i] * b[i]
                tt = complex(c[v, k], w * d[v, k]) * t
                out[v, s, k] = np.sqrt(tt.real * tt.real + tt.imag * tt.imag)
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


@njit(cache=True)
def harmonic_solve(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                   force: np.ndarray, omega: np.ndarray, torque: np.ndarray,
                   bandwidth: int) -> np.ndarray:
    """Coordinate phasors ``q`` of one system at ``S`` frequencies, shape ``(S, n)`` (the
    solve of :func:`harmonic_batch` without the output map)."""
    n = mass.shape[0]
    n_s = omega.size
    out = np.empty((n_s, n), dtype=np.complex128)
    z = np.empty((n, n), dtype=np.complex128)
    b = np.empty(n, dtype=np.complex128)
    work = np.empty(n, dtype=np.complex128)
    for s in range(n_s):
        w = omega[s]
        w2 = w * w
        for i in range(n):
            for j in range(n):
                z[i, j] = complex(stiffness[i, j] - w2 * mass[i, j], w * damping[i, j])
            b[i] = force[i] * torque[s]
        if not _solve_banded_symmetric(z, b, bandwidth, work):
            for i in range(n):
                for j in range(n):
                    z[i, j] = complex(stiffness[i, j] - w2 * mass[i, j], w * damping[i, j])
                b[i] = force[i] * torque[s]
            _solve_pivoted(z, b)
        for i in range(n):
            out[s, i] = b[i]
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
