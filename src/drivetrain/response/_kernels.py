"""Compiled kernels of the forced response over many variants (numpy reference:
:mod:`drivetrain.response.batch`).

``harmonic_batch`` and ``harmonic_solve`` solve ``(C - Omega^2 M + i Omega D) q = k_e F`` for
every variant and speed with a banded complex-symmetric ``L D L^T`` factorisation (no pivoting;
``Z`` is complex symmetric and, with the chain's tree topology, banded: the reference has
bandwidth 2, the differential joining two sideshafts to one node; a dense ``Z``, e.g. with modal
damping, is the band ``n - 1``). :func:`_band_block` factorises ``BLOCK`` speeds at once, real and
imaginary parts in separate float arrays and the speed index innermost, so the loops vectorise;
a speed whose pivot is small is redone by Gaussian elimination with partial pivoting.
``harmonic_batch_modal`` sums the modal receptances of classically (modally) damped variants,
``q = sum_i v_i v_i^T k_e F / (omega_i^2 - Omega^2 + 2 i zeta_i omega_i Omega)``.
Both batch kernels return the torque amplitudes ``|(c_k + i Omega d_k) g_k^T q|`` of the
requested springs. The peak-to-peak of superposed orders is in
:mod:`drivetrain.response._kernels_peak_to_peak`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["harmonic_batch", "harmonic_batch_modal", "harmonic_solve", "harmonic_solve_slope",
           "refine_chain"]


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
def _band_back(bw: int, nb: int, zr: np.ndarray, zi: np.ndarray, br: np.ndarray,
               bi: np.ndarray, pr: np.ndarray, pi: np.ndarray) -> None:
    """The back substitution of the band solver, in place: ``y`` in ``br + i bi`` (after
    ``L y = b``) becomes ``x = D^-1 y - L^T x``, from the last row up (``L`` below the diagonal
    of ``zr``, ``zi``; reciprocal pivots ``pr + i pi``). Shared by the factorisation
    (:func:`_band_block`, whose elimination carries the forward substitution along) and the
    re-solve with its factors (:func:`_band_resolve`)."""
    n = br.shape[0]
    for k in range(n - 1, -1, -1):
        ur = pr[k]
        ui = pi[k]
        xr = br[k]
        xi = bi[k]
        for s in range(nb):
            t = xr[s] * ur[s] - xi[s] * ui[s]
            xi[s] = xr[s] * ui[s] + xi[s] * ur[s]
            xr[s] = t
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            lr = zr[i, i - k]
            li = zi[i, i - k]
            yr = br[i]
            yi = bi[i]
            for s in range(nb):
                xr[s] -= lr[s] * yr[s] - li[s] * yi[s]
                xi[s] -= lr[s] * yi[s] + li[s] * yr[s]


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
    (``~4 n`` for a tridiagonal ``Z``). The forward substitution ``L y = b`` runs inside the
    elimination (each multiplier is applied to ``b`` as soon as it is formed), the back
    substitution is :func:`_band_back`.
    """
    # 1-D row views are taken outside the loops over speeds: there every index is the loop
    # variable itself (no negative-index wraparound test), so the loops vectorise
    n = cb.shape[0]
    for i in range(n):
        for t in range(min(i, bw) + 1):
            c0 = cb[i, t]
            m0 = mb[i, t]
            d0 = db[i, t]
            ar = zr[i, t]
            ai = zi[i, t]
            for s in range(nb):
                ar[s] = c0 - w[s] * w[s] * m0
                ai[s] = w[s] * d0
    for s in range(nb):
        ok[s] = True
        tol[s] = 0.0
    for i in range(n):
        ar = zr[i, 0]
        ai = zi[i, 0]
        for s in range(nb):
            tol[s] = max(tol[s], ar[s] * ar[s] + ai[s] * ai[s])
    for s in range(nb):
        tol[s] *= 1e-26
    for k in range(n):
        dr = zr[k, 0]
        di = zi[k, 0]
        ur = pr[k]
        ui = pi[k]
        for s in range(nb):
            a2 = dr[s] * dr[s] + di[s] * di[s]
            small = a2 <= tol[s]
            ok[s] = ok[s] and not small
            inv = 1.0 / (1.0 if small else a2)  # 1 / d = conj(d) / |d|^2
            ur[s] = dr[s] * inv
            ui[s] = -di[s] * inv
        xr = br[k]
        xi = bi[k]
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            # f = Z[i, k] / d; column k stays unscaled until every row is updated
            ar = zr[i, i - k]
            ai = zi[i, i - k]
            for s in range(nb):
                fr[s] = ar[s] * ur[s] - ai[s] * ui[s]
                fi[s] = ar[s] * ui[s] + ai[s] * ur[s]
            for j in range(k + 1, i + 1):
                gr = zr[j, j - k]
                gi = zi[j, j - k]
                yr = zr[i, i - j]
                yi = zi[i, i - j]
                for s in range(nb):
                    yr[s] -= fr[s] * gr[s] - fi[s] * gi[s]
                    yi[s] -= fr[s] * gi[s] + fi[s] * gr[s]
            yr = br[i]
            yi = bi[i]
            for s in range(nb):
                yr[s] -= fr[s] * xr[s] - fi[s] * xi[s]
                yi[s] -= fr[s] * xi[s] + fi[s] * xr[s]
        for i in range(k + 1, hi):
            ar = zr[i, i - k]
            ai = zi[i, i - k]
            for s in range(nb):
                t = ar[s] * ur[s] - ai[s] * ui[s]
                ai[s] = ar[s] * ui[s] + ai[s] * ur[s]
                ar[s] = t
    _band_back(bw, nb, zr, zi, br, bi, pr, pi)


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
                   omega: np.ndarray, torque: np.ndarray, bandwidth: int,
                   out: np.ndarray) -> np.ndarray:
    """Torque amplitudes of ``V`` variants at ``S`` frequencies, into ``out``.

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

    out
        ``|T|``, shape ``(V, S, m)``, filled and returned (allocated by the caller with numpy,
        which asks for huge pages from 4 MiB on: see
        :func:`drivetrain.modal._kernels.allocate_outputs`).
    """
    n_var = mass.shape[0]
    n = mass.shape[1]
    m = twist.shape[0]
    n_s = omega.size
    bw = bandwidth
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
    tr = np.empty(BLOCK)
    ti = np.empty(BLOCK)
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
            for k in range(m):
                for s in range(nb):
                    tr[s] = 0.0
                    ti[s] = 0.0
                for i in range(n):
                    g = twist[k, i]
                    if g != 0.0:
                        yr = br[i]
                        yi = bi[i]
                        for s in range(nb):
                            tr[s] += g * yr[s]
                            ti[s] += g * yi[s]
                ck = c[v, k]
                dk = d[v, k]
                for s in range(nb):
                    # T = (c + i w d) g^T q
                    xr = ck * tr[s] - w[s] * dk * ti[s]
                    xi = ck * ti[s] + w[s] * dk * tr[s]
                    tr[s] = np.sqrt(xr * xr + xi * xi)
                for s in range(nb):
                    out[v, s0 + s, k] = tr[s]
    return out


@njit(cache=True)
def harmonic_batch_modal(omega2: np.ndarray, shapes: np.ndarray, zetas: np.ndarray,
                         force: np.ndarray, twist: np.ndarray, c: np.ndarray,
                         omega: np.ndarray, torque: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Torque amplitudes of modally damped variants by modal superposition, into ``out``.

    Parameters
    ----------
    omega2, shapes
        Undamped eigenvalues ``(V, n)`` and mass-normalised modes ``(V, n, n)`` (columns).
    zetas
        Modal damping ratios, shape ``(V, n)``.
    force, twist, c, omega, torque
        As in :func:`harmonic_batch` (no element dampers: the spring torque is ``c_k g_k^T q``).
    out
        ``|T|``, shape ``(V, S, m)``, filled and returned.
    """
    n_var, n = omega2.shape
    m = twist.shape[0]
    n_s = omega.size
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
def _band_workspace(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray, bw: int):
    """The band matrices and the work arrays of :func:`_factor_block` for one system."""
    n = mass.shape[0]
    mb = np.zeros((n, bw + 1))
    cb = np.zeros((n, bw + 1))
    db = np.zeros((n, bw + 1))
    _to_band(mass, bw, mb)
    _to_band(stiffness, bw, cb)
    _to_band(damping, bw, db)
    lanes = (np.empty(BLOCK), np.empty(BLOCK), np.empty(BLOCK), np.empty(BLOCK),
             np.empty(BLOCK))  # fr, fi, gr, gi, tol
    return (mb, cb, db, np.empty((n, bw + 1, BLOCK)), np.empty((n, bw + 1, BLOCK)),
            np.empty((n, BLOCK)), np.empty((n, BLOCK)), np.empty((n, BLOCK)),
            np.empty((n, BLOCK)), np.empty(BLOCK, dtype=np.bool_), lanes,
            np.empty((n, n), dtype=np.complex128), np.empty(n, dtype=np.complex128))


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _factor_block(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                  force: np.ndarray, w: np.ndarray, torque: np.ndarray, bw: int, nb: int,
                  ws) -> None:
    """Factor ``Z = C - Omega^2 M + i Omega D`` at the ``nb`` speeds ``w`` of a block and
    solve ``Z q = k_e f``: ``q`` left in ``br + i bi`` of the workspace ``ws``
    (:func:`_band_workspace`), the factors in ``zr, zi, pr, pi``; a speed whose band
    elimination is not safe (``ok`` false) is solved densely with pivoting instead."""
    mb, cb, db, zr, zi, br, bi, pr, pi, ok, lanes, z, b = ws
    fr, fi, gr, gi, tol = lanes
    n = mass.shape[0]
    for s in range(nb):
        fr[s] = torque[s].real
        fi[s] = torque[s].imag
    for i in range(n):
        fe = force[i]
        for s in range(nb):
            br[i, s] = fe * fr[s]
            bi[i, s] = fe * fi[s]
    _band_block(cb, mb, db, w, bw, nb, zr, zi, br, bi, pr, pi, gr, gi, tol, ok)
    for s in range(nb):
        if not ok[s]:
            _pivoted_at(mass, stiffness, damping, force, w[s], torque[s], z, b)
            for i in range(n):
                br[i, s] = b[i].real
                bi[i, s] = b[i].imag


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def harmonic_solve(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                   force: np.ndarray, omega: np.ndarray, torque: np.ndarray,
                   bandwidth: int) -> np.ndarray:
    """Coordinate phasors ``q`` of one system at ``S`` frequencies, shape ``(S, n)`` (the
    solve of :func:`harmonic_batch` without the output map)."""
    n = mass.shape[0]
    n_s = omega.size
    out = np.empty((n_s, n), dtype=np.complex128)
    ws = _band_workspace(mass, stiffness, damping, bandwidth)
    br = ws[5]
    bi = ws[6]
    for s0 in range(0, n_s, BLOCK):
        nb = min(BLOCK, n_s - s0)
        _factor_block(mass, stiffness, damping, force, omega[s0:s0 + nb],
                      torque[s0:s0 + nb], bandwidth, nb, ws)
        for s in range(nb):
            for i in range(n):
                out[s0 + s, i] = complex(br[i, s], bi[i, s])
    return out


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _band_resolve(bw: int, nb: int, zr: np.ndarray, zi: np.ndarray, br: np.ndarray,
                  bi: np.ndarray, pr: np.ndarray, pi: np.ndarray) -> None:
    """Solve with the factors :func:`_band_block` left (``L`` below the diagonal of ``zr``,
    ``zi``; reciprocal pivots ``pr``, ``pi``) for new right-hand sides ``br + i bi``, in place:
    ``L y = b``, then ``x = D^-1 y - L^T x`` from the last row up (:func:`_band_back`)."""
    n = br.shape[0]
    for k in range(n):
        xr = br[k]
        xi = bi[k]
        hi = min(n, k + bw + 1)
        for i in range(k + 1, hi):
            lr = zr[i, i - k]
            li = zi[i, i - k]
            yr = br[i]
            yi = bi[i]
            for s in range(nb):
                yr[s] -= lr[s] * xr[s] - li[s] * xi[s]
                yi[s] -= lr[s] * xi[s] + li[s] * xr[s]
    _band_back(bw, nb, zr, zi, br, bi, pr, pi)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def harmonic_solve_slope(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                         force: np.ndarray, omega: np.ndarray, domega: np.ndarray,
                         torque: np.ndarray, dtorque: np.ndarray, bandwidth: int
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Phasors ``q`` and their engine-speed derivatives ``dq/dn``, each shape ``(S, n)``.

    ``Z q = k_e F`` as :func:`harmonic_solve`; differentiating in the engine speed ``n``
    (``Omega' = dOmega/dn``, ``F' = dF/dn``), ``Z q' = k_e F' - Omega' (-2 Omega M + i D) q``,
    solved with the same factors (one extra forward and back substitution per speed).
    """
    n = mass.shape[0]
    n_s = omega.size
    bw = bandwidth
    out = np.empty((n_s, n), dtype=np.complex128)
    dout = np.empty((n_s, n), dtype=np.complex128)
    ws = _band_workspace(mass, stiffness, damping, bw)
    zr, zi, br, bi, pr, pi, ok, z, b = ws[3], ws[4], ws[5], ws[6], ws[7], ws[8], ws[9], \
        ws[11], ws[12]
    cr = np.empty((n, BLOCK))
    ci = np.empty((n, BLOCK))
    for s0 in range(0, n_s, BLOCK):
        nb = min(BLOCK, n_s - s0)
        w = omega[s0:s0 + nb]
        _factor_block(mass, stiffness, damping, force, w, torque[s0:s0 + nb], bw, nb, ws)
        # right-hand side of the derivative: k_e F' - Omega' (-2 Omega M + i D) q, the speeds
        # innermost (vectorised) and only the band's entries (the others add exact zeros)
        for i in range(n):
            fe = force[i]
            ar = cr[i]
            ai = ci[i]
            for s in range(nb):
                ar[s] = 0.0
                ai[s] = 0.0
            for j in range(max(0, i - bw), min(n, i + bw + 1)):
                m0 = mass[i, j]
                dij = damping[i, j]
                xr = br[j]
                xi = bi[j]
                for s in range(nb):
                    mij = -2.0 * w[s] * m0
                    ar[s] += mij * xr[s] - dij * xi[s]
                    ai[s] += mij * xi[s] + dij * xr[s]
            for s in range(nb):
                dw = domega[s0 + s]
                ar[s] = fe * dtorque[s0 + s].real - dw * ar[s]
                ai[s] = fe * dtorque[s0 + s].imag - dw * ai[s]
        _band_resolve(bw, nb, zr, zi, cr, ci, pr, pi)
        for s in range(nb):
            if ok[s]:
                for i in range(n):
                    out[s0 + s, i] = complex(br[i, s], bi[i, s])
                    dout[s0 + s, i] = complex(cr[i, s], ci[i, s])
            else:
                w2 = w[s] * w[s]
                for i in range(n):
                    out[s0 + s, i] = complex(br[i, s], bi[i, s])
                # the factors are invalid here: rebuild b = rhs and solve densely
                for i in range(n):
                    acc = complex(force[i] * dtorque[s0 + s].real,
                                  force[i] * dtorque[s0 + s].imag)
                    for j in range(n):
                        acc -= domega[s0 + s] * complex(-2.0 * w[s] * mass[i, j],
                                                        damping[i, j]) * out[s0 + s, j]
                    b[i] = acc
                    for j in range(n):
                        z[i, j] = complex(stiffness[i, j] - w2 * mass[i, j],
                                          w[s] * damping[i, j])
                _solve_pivoted(z, b)
                for i in range(n):
                    dout[s0 + s, i] = b[i]
    return out, dout


@njit(cache=True)
def _slopes(q: np.ndarray, dq: np.ndarray, twist: np.ndarray, c: np.ndarray, d: np.ndarray,
            w: np.ndarray, dw: np.ndarray, spring: int, out: np.ndarray,
            scaled: bool) -> None:
    """``d|T_k|/dn`` from ``q``, ``q'`` (see :func:`drivetrain.response.harmonic.amplitude_slope`)
    of every spring (``spring < 0``, ``out`` shape ``(S, m)``) or of one (``out`` ``(S, 1)``).
    ``scaled=False``: only its numerator ``Re(conj(T) T')``, of the same sign (``|T| > 0``;
    ``T = 0`` gives 0 either way), without the modulus ``|T|`` (a ``hypot`` call) and the
    division, two thirds of the cost: enough where only the sign is tested."""
    n_s, n = q.shape
    m = twist.shape[0]
    for s in range(n_s):
        for k in range(m):
            if spring >= 0 and k != spring:
                continue
            tw = 0.0 + 0.0j
            dtw = 0.0 + 0.0j
            for i in range(n):
                g = twist[k, i]
                if g != 0.0:
                    tw += g * q[s, i]
                    dtw += g * dq[s, i]
            coef = complex(c[k], w[s] * d[k])
            t = coef * tw
            dt = complex(0.0, dw[s] * d[k]) * tw + coef * dtw
            num = t.real * dt.real + t.imag * dt.imag
            if scaled:
                a = abs(t)
                num = num / a if a > 0.0 else 0.0
            out[s, 0 if spring >= 0 else k] = num


@njit(cache=True)
def refine_chain(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                 force: np.ndarray, twist: np.ndarray, c: np.ndarray, d: np.ndarray,
                 order: np.ndarray, rpm: np.ndarray, torque: np.ndarray, bandwidth: int,
                 rtol: float, iterations: int) -> np.ndarray:
    """Peak speeds of every spring torque of the chain under an excitation constant in speed
    (the compiled :func:`drivetrain.response.harmonic.refine_peaks`).

    Parameters
    ----------
    order, rpm, torque
        Per point: the order [1/rev], the engine speed [rpm] (ascending within each order, the
        points of one order contiguous) and the excitation phasor of that order [N*m].
    c, d
        Stiffness and damper across every spring (``d_k + beta c_k``).

    Returns
    -------
    numpy.ndarray
        The root of ``d|T_k|/dn`` in every interval between neighbouring points of one order
        where it turns from positive to negative (Illinois regula falsi to ``rtol``).
    """
    n_p = rpm.size
    m = twist.shape[0]
    k30 = np.pi / 30.0
    w = order * rpm * k30
    dw = order * k30
    zero = np.zeros(n_p, dtype=np.complex128)
    q, dq = harmonic_solve_slope(mass, stiffness, damping, force, w, dw, torque, zero,
                                 bandwidth)
    slope = np.empty((n_p, m))  # the sign of d|T|/dn (its numerator) at every point
    _slopes(q, dq, twist, c, d, w, dw, -1, slope, False)
    count = 0
    for p in range(n_p - 1):
        if order[p + 1] == order[p]:
            for k in range(m):
                if slope[p, k] > 0.0 and slope[p + 1, k] < 0.0:
                    count += 1
    lo = np.empty(count)
    hi = np.empty(count)
    s_lo = np.empty(count)
    s_hi = np.empty(count)
    spring = np.empty(count, dtype=np.int64)
    point = np.empty(count, dtype=np.int64)
    one_row = np.empty((1, 1))
    j = 0
    for p in range(n_p - 1):
        if order[p + 1] == order[p]:
            for k in range(m):
                if slope[p, k] > 0.0 and slope[p + 1, k] < 0.0:
                    lo[j] = rpm[p]
                    hi[j] = rpm[p + 1]
                    for e in range(2):  # the slopes themselves at the bracket's ends
                        _slopes(q[p + e:p + e + 1], dq[p + e:p + e + 1], twist, c, d,
                                w[p + e:p + e + 1], dw[p + e:p + e + 1], k, one_row, True)
                        if e == 0:
                            s_lo[j] = one_row[0, 0]
                        else:
                            s_hi[j] = one_row[0, 0]
                    spring[j] = k
                    point[j] = p
                    j += 1
    x = 0.5 * (lo + hi)
    side = np.zeros(count, dtype=np.int8)
    active = np.ones(count, dtype=np.bool_)
    sel = np.empty(count, dtype=np.int64)
    wq = np.empty(count)
    dwq = np.empty(count)
    tq = np.empty(count, dtype=np.complex128)
    xq = np.empty(count)
    for _ in range(iterations):
        n_a = 0
        for b in range(count):  # the active brackets, solved together
            if active[b]:
                p = point[b]
                xn = lo[b] - s_lo[b] * (hi[b] - lo[b]) / (s_hi[b] - s_lo[b])
                xn = min(max(xn, lo[b]), hi[b])
                sel[n_a] = b
                xq[n_a] = xn
                wq[n_a] = order[p] * xn * k30
                dwq[n_a] = dw[p]
                tq[n_a] = torque[p]
                n_a += 1
        if n_a == 0:
            break
        qb, dqb = harmonic_solve_slope(mass, stiffness, damping, force, wq[:n_a], dwq[:n_a],
                                       tq[:n_a], zero[:n_a], bandwidth)
        for a in range(n_a):
            b = sel[a]
            xn = xq[a]
            _slopes(qb[a:a + 1], dqb[a:a + 1], twist, c, d, wq[a:a + 1], dwq[a:a + 1],
                    spring[b], one_row, True)
            sn = one_row[0, 0]
            if sn > 0.0:
                if side[b] == -1:
                    s_hi[b] *= 0.5  # Illinois: the same end moved twice
                lo[b] = xn
                s_lo[b] = sn
                side[b] = -1
            else:
                if side[b] == 1:
                    s_lo[b] *= 0.5
                hi[b] = xn
                s_hi[b] = sn
                side[b] = 1
            if abs(xn - x[b]) <= rtol * xn or sn == 0.0 or hi[b] - lo[b] <= rtol * xn:
                active[b] = False
            x[b] = xn
    return x
