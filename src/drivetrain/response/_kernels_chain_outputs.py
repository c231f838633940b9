"""The chain's forced response in one compiled pass: solve, every output, amplitude and phase.

For each block of speeds the banded complex-symmetric solve of
:func:`~drivetrain.response._kernels.harmonic_solve` leaves ``q = br + i bi`` with the speeds
innermost; from there, without leaving the block, the pass forms

* the twist of every spring ``g_k^T q`` (the twist map in sparse rows: a spring joins at most
  two coordinates, through a gear ratio), its stiffness part ``c_k g_k^T q``, its damper part
  ``i Omega d_k g_k^T q`` and the spring torque, their sum;
* the angle of every inertia ``h_b^T q`` (inertia map, sparse rows), its speed ``Omega |.|``
  and acceleration ``Omega^2 |.|``;
* amplitude and phase of each (:func:`~drivetrain.response._polar_kernels._polar`, within two
  and one units in the last place of ``numpy.abs`` and ``numpy.angle``),

and writes them straight into the result's arrays (gear, order, rpm, ...), the spring torques
also into the order-major layout that :func:`~drivetrain.response.harmonic.peak_to_peak`
reads. The readable reference is :func:`drivetrain.response.harmonic.evaluate` (stacked
products of the maps) followed by :func:`~drivetrain.response._polar_kernels.polar`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.response._kernels import BLOCK, _band_workspace, _factor_block
from drivetrain.response._polar_kernels import _polar

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["SPRING_FIELDS", "BODY_FIELDS", "chain_outputs", "sparse_rows"]

SPRING_FIELDS = ("torque_amplitude", "torque_phase", "stiffness_torque_amplitude",
                 "stiffness_torque_phase", "damper_torque_amplitude", "damper_torque_phase")
"""Order of the first axis of the spring output array."""
BODY_FIELDS = ("angle_amplitude", "angle_phase", "speed_amplitude", "acceleration_amplitude")
"""Order of the first axis of the inertia output array."""


def sparse_rows(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Compressed rows (``indptr``, ``indices``, ``data``) of a dense map."""
    matrix = np.asarray(matrix, dtype=float)
    rows, cols = np.nonzero(matrix)
    indptr = np.searchsorted(rows, np.arange(matrix.shape[0] + 1)).astype(np.int64)
    return indptr, cols.astype(np.int64), np.ascontiguousarray(matrix[rows, cols])


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _sparse_row(k, ptr, idx, val, br, bi, nb, xr, xi):
    """``xr + i xi = row k of the sparse map (ptr, idx, val) times br + i bi``, speeds
    innermost, over the block's first ``nb`` speeds."""
    for s in range(nb):
        xr[s] = 0.0
        xi[s] = 0.0
    for p in range(ptr[k], ptr[k + 1]):
        j = idx[p]
        v = val[p]
        for s in range(nb):
            xr[s] += v * br[j, s]
            xi[s] += v * bi[j, s]


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def chain_outputs(mass: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                  force: np.ndarray, omega: np.ndarray, torque: np.ndarray, bandwidth: int,
                  t_ptr: np.ndarray, t_idx: np.ndarray, t_val: np.ndarray,
                  b_ptr: np.ndarray, b_idx: np.ndarray, b_val: np.ndarray,
                  c: np.ndarray, d: np.ndarray, gear: int, spring_out: np.ndarray,
                  body_out: np.ndarray, total_re: np.ndarray, total_im: np.ndarray) -> None:
    """Solve ``(C - Omega^2 M + i Omega D) q = k_e T`` at every order and speed of one gear
    and write every output of that gear.

    Parameters
    ----------
    mass, stiffness, damping, force, bandwidth
        ``M``, ``C``, ``D``, ``k_e`` and the lower bandwidth of the chain.
    omega, torque
        Shape ``(K, R)``: excitation frequency [rad/s] and torque phasor of each order and
        speed.
    t_ptr, t_idx, t_val, b_ptr, b_idx, b_val
        Twist map and inertia map in compressed rows (:func:`sparse_rows`).
    c, d
        Stiffness and parallel damper of every spring (the damper part of the torque).
    gear
        Index of the gear in the output arrays.
    spring_out
        Shape ``(6, G, m, K, R)``, the fields of :data:`SPRING_FIELDS` (speeds innermost, so
        that every store is contiguous).
    body_out
        Shape ``(4, G, b, K, R)``, the fields of :data:`BODY_FIELDS`.
    total_re, total_im
        Shape ``(K, G, m, R)``: the spring torque phasors for the peak-to-peak.
    """
    n_orders, n_rpm = omega.shape
    m = c.size
    n_b = b_ptr.size - 1
    ws = _band_workspace(mass, stiffness, damping, bandwidth)
    br = ws[5]
    bi = ws[6]
    xr = np.empty(BLOCK)
    xi = np.empty(BLOCK)
    for o in range(n_orders):
        for r0 in range(0, n_rpm, BLOCK):
            nb = min(BLOCK, n_rpm - r0)
            w = omega[o, r0:r0 + nb]
            _factor_block(mass, stiffness, damping, force, w, torque[o, r0:r0 + nb],
                          bandwidth, nb, ws)
            for k in range(m):
                _sparse_row(k, t_ptr, t_idx, t_val, br, bi, nb, xr, xi)
                ck = c[k]
                dk = d[k]
                ta = spring_out[0, gear, k, o, r0:r0 + nb]
                tp = spring_out[1, gear, k, o, r0:r0 + nb]
                sa = spring_out[2, gear, k, o, r0:r0 + nb]
                sp = spring_out[3, gear, k, o, r0:r0 + nb]
                da = spring_out[4, gear, k, o, r0:r0 + nb]
                dp = spring_out[5, gear, k, o, r0:r0 + nb]
                t_r = total_re[o, gear, k, r0:r0 + nb]
                t_i = total_im[o, gear, k, r0:r0 + nb]
                for s in range(nb):
                    sr = ck * xr[s]
                    si = ck * xi[s]
                    dr = -(w[s] * xi[s]) * dk  # i Omega d (xr + i xi), rounded as the reference
                    di = (w[s] * xr[s]) * dk
                    tr = sr + dr
                    ti = si + di
                    ta[s], tp[s] = _polar(tr, ti)
                    sa[s], sp[s] = _polar(sr, si)
                    da[s], dp[s] = _polar(dr, di)
                    t_r[s] = tr
                    t_i[s] = ti
            for k in range(n_b):
                _sparse_row(k, b_ptr, b_idx, b_val, br, bi, nb, xr, xi)
                aa = body_out[0, gear, k, o, r0:r0 + nb]
                ap = body_out[1, gear, k, o, r0:r0 + nb]
                va = body_out[2, gear, k, o, r0:r0 + nb]
                ac = body_out[3, gear, k, o, r0:r0 + nb]
                for s in range(nb):
                    a, ph = _polar(xr[s], xi[s])
                    aa[s] = a
                    ap[s] = ph
                    va[s] = a * w[s]
                    ac[s] = a * (w[s] * w[s])
