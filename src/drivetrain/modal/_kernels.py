"""Compiled kernel: modal analysis and sensitivities of many variants of one network.

One fused loop per variant: assemble ``A = M^-1/2 C M^-1/2`` from the sparse twist map, reduce it to
tridiagonal form by Givens rotations that skip the zeros of the sparse chain, diagonalise it by the
implicit QL method with Wilkinson shifts, accumulating the eigenvectors (EISPACK ``tql2``), and
evaluate the energy fractions from the sparse twist and inertia maps. The algorithms are those of
Wilkinson & Reinsch, *Handbook for Automatic Computation*, Vol. II: Linear Algebra, Springer 1971
(contribution II/3, and Givens' method, Wilkinson, *The Algebraic Eigenvalue Problem*, 1965,
§5.22), written out for numba. For the tiny, sparse matrices of a drivetrain chain (n ~ 10) this
avoids the per-call overhead of LAPACK, every temporary array and most of the reduction work.

The readable reference of the same computation is :func:`drivetrain.modal.solve.eigh_generalized`
with :func:`drivetrain.sensitivity.coefficients.energy_fractions`; the tests compare the two.
Only diagonal inertia matrices are handled here (the paper's chain, eq. (10)).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["modal_batch_diagonal"]


@njit(cache=True)
def _givens_tridiagonal(a: np.ndarray, q: np.ndarray, d: np.ndarray, e: np.ndarray) -> None:
    """Reduce the symmetric ``a`` to tridiagonal form ``T = Q A Q^T`` by Givens rotations
    (Givens' method: column by column, ``a[i, j]`` for ``i >= j + 2`` is annihilated by a
    rotation in the plane ``(j + 1, i)``), skipping entries that are already zero.

    A drivetrain chain is nearly tridiagonal already (each spring couples neighbours; an open
    differential adds one entry), so only a few rotations are needed where Householder's method
    (EISPACK ``tred2``) costs ``~4/3 n^3`` regardless. On return ``d`` holds the diagonal of
    ``T``, ``e[1:]`` its sub-diagonal (``e[0] = 0``) and the rows of ``q`` the rows of ``Q``, so
    that ``A = Q^T T Q``.
    """
    n = a.shape[0]
    for i in range(n):
        for k in range(n):
            q[i, k] = 1.0 if i == k else 0.0
    for j in range(n - 2):
        p = j + 1
        for i in range(j + 2, n):
            y = a[i, j]
            if y == 0.0:
                continue
            x = a[p, j]
            r = math.hypot(x, y)
            c = x / r
            s = y / r
            for k in range(n):  # rows p and i
                ap = a[p, k]
                ai = a[i, k]
                a[p, k] = c * ap + s * ai
                a[i, k] = c * ai - s * ap
            for k in range(n):  # columns p and i
                ap = a[k, p]
                ai = a[k, i]
                a[k, p] = c * ap + s * ai
                a[k, i] = c * ai - s * ap
            for k in range(n):
                qp = q[p, k]
                qi = q[i, k]
                q[p, k] = c * qp + s * qi
                q[i, k] = c * qi - s * qp
            a[i, j] = 0.0
            a[j, i] = 0.0
    for i in range(n):
        d[i] = a[i, i]
    e[0] = 0.0
    for i in range(1, n):
        e[i] = a[i, i - 1]


@njit(cache=True)
def _tql2(w: np.ndarray, d: np.ndarray, e: np.ndarray) -> bool:
    """Implicit QL iteration on the tridiagonal ``(d, e)`` (EISPACK ``tql2``), accumulating into
    ``w``, the transformation ``Q`` of :func:`_givens_tridiagonal` stored by rows (rows, not
    columns, are rotated: the inner loops run over contiguous memory); eigenvalues end up
    ascending in ``d`` and the eigenvectors of ``A`` in the rows of ``w``. False if it failed
    to converge in 60 iterations for some eigenvalue."""
    n = w.shape[0]
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    f = 0.0
    tst1 = 0.0
    eps = 2.0**-52
    for l in range(n):  # noqa: E741 - the classical name
        tst1 = max(tst1, abs(d[l]) + abs(e[l]))
        m = l
        while m < n - 1:
            if abs(e[m]) <= eps * tst1:
                break
            m += 1
        if m > l:
            iterations = 0
            while True:
                iterations += 1
                if iterations > 60:
                    return False
                g = d[l]
                p = (d[l + 1] - g) / (2.0 * e[l])
                r = math.hypot(p, 1.0)
                if p < 0.0:
                    r = -r
                d[l] = e[l] / (p + r)
                d[l + 1] = e[l] * (p + r)
                dl1 = d[l + 1]
                h = g - d[l]
                for i in range(l + 2, n):
                    d[i] -= h
                f += h
                p = d[m]
                c = 1.0
                c2 = c
                c3 = c
                el1 = e[l + 1]
                s = 0.0
                s2 = 0.0
                for i in range(m - 1, l - 1, -1):
                    c3 = c2
                    c2 = c
                    s2 = s
                    g = c * e[i]
                    h = c * p
                    r = math.hypot(p, e[i])
                    e[i + 1] = s * r
                    s = e[i] / r
                    c = p / r
                    p = c * d[i] - s * g
                    d[i + 1] = h + s * (c * g + s * d[i])
                    for k in range(n):
                        h = w[i + 1, k]
                        w[i + 1, k] = s * w[i, k] + c * h
                        w[i, k] = c * w[i, k] - s * h
                p = -s * s2 * c3 * el1 * e[l] / dl1
                e[l] = s * p
                d[l] = c * p
                if abs(e[l]) <= eps * tst1:
                    break
        d[l] += f
        e[l] = 0.0
    # selection sort, ascending
    for i in range(n - 1):
        k = i
        p = d[i]
        for j in range(i + 1, n):
            if d[j] < p:
                k = j
                p = d[j]
        if k != i:
            d[k] = d[i]
            d[i] = p
            for j in range(n):
                p = w[i, j]
                w[i, j] = w[k, j]
                w[k, j] = p
    return True


@njit(cache=True)
def modal_batch_diagonal(
    twist_map: np.ndarray,
    diagonal_map: np.ndarray,
    stiffness: np.ndarray,
    inertia: np.ndarray,
    rigid_modes: int,
    with_sensitivities: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Modal analysis of ``N`` variants of a network with a diagonal inertia matrix.

    Parameters
    ----------
    twist_map
        ``G``, shape ``(n_springs, n)``.
    diagonal_map
        ``H**2``, shape ``(n_inertias, n)``: the mass diagonal is ``inertia @ diagonal_map``, and
        ``kappa_li = j_l H_li^2 v_i^2`` (each inertia moves with one coordinate).
    stiffness, inertia
        Shapes ``(N, n_springs)`` and ``(N, n_inertias)``.
    rigid_modes
        Number of rigid-body modes, from the topology of the network: the ``rigid_modes`` lowest
        eigenvalues (round-off of exact zeros) are set to 0, every other is kept as computed.
    with_sensitivities
        Also compute ``phi`` and ``kappa`` (otherwise they are returned empty).

    Returns
    -------
    omega2, shapes, phi, kappa, converged
        Shapes ``(N, n)``, ``(N, n, n)`` (mass-normalised, largest entry positive),
        ``(N, n_springs, n)``, ``(N, n_inertias, n)``, ``(N,)`` (bool).
    """
    n_var = stiffness.shape[0]
    n_springs, n = twist_map.shape
    n_inertias = diagonal_map.shape[0]
    omega2 = np.empty((n_var, n))
    shapes = np.empty((n_var, n, n))
    n_phi = n_var if with_sensitivities else 0
    phi = np.zeros((n_phi, n_springs, n))
    kappa = np.zeros((n_phi, n_inertias, n))
    converged = np.empty(n_var, dtype=np.bool_)
    # sparse pattern of the twist map: at most a few coordinates per spring
    nnz = np.zeros(n_springs, dtype=np.int64)
    idx = np.zeros((n_springs, n), dtype=np.int64)
    val = np.zeros((n_springs, n))
    for k in range(n_springs):
        for i in range(n):
            if twist_map[k, i] != 0.0:
                idx[k, nnz[k]] = i
                val[k, nnz[k]] = twist_map[k, i]
                nnz[k] += 1
    # sparse pattern of the inertia map: each inertia moves with one coordinate
    inertia_dof = np.zeros(n_inertias, dtype=np.int64)
    inertia_weight = np.zeros(n_inertias)
    for l in range(n_inertias):  # noqa: E741
        for i in range(n):
            if diagonal_map[l, i] != 0.0:
                inertia_dof[l] = i
                inertia_weight[l] = diagonal_map[l, i]
    a = np.empty((n, n))
    vec = np.empty((n, n))
    d = np.empty(n)
    e = np.empty(n)
    mass = np.empty(n)
    scale = np.empty(n)
    phi_buf = np.empty((n_springs, n))
    kappa_buf = np.empty((n_inertias, n))
    for s in range(n_var):
        mass[:] = 0.0
        for l in range(n_inertias):  # noqa: E741
            mass[inertia_dof[l]] += inertia[s, l] * inertia_weight[l]
        for i in range(n):
            scale[i] = 1.0 / math.sqrt(mass[i])
        a[:, :] = 0.0
        for k in range(n_springs):
            ck = stiffness[s, k]
            for p in range(nnz[k]):
                ip = idx[k, p]
                gp = val[k, p] * scale[ip] * ck
                for q in range(nnz[k]):
                    iq = idx[k, q]
                    a[ip, iq] += gp * val[k, q] * scale[iq]
        _givens_tridiagonal(a, vec, d, e)
        converged[s] = _tql2(vec, d, e)  # rows of vec: the eigenvectors of A
        for i in range(n):
            omega2[s, i] = 0.0 if i < rigid_modes else d[i]
        for i in range(n):  # mode i: v = M^-1/2 u into column i of a; largest entry positive
            best = 0.0
            sign = 1.0
            for r in range(n):
                value = vec[i, r] * scale[r]
                a[r, i] = value
                if abs(value) > best:
                    best = abs(value)
                    sign = 1.0 if value >= 0.0 else -1.0
            for r in range(n):
                a[r, i] *= sign
        shapes[s] = a  # a now holds the mode shapes (columns)
        if with_sensitivities:
            for i in range(n):
                strain_total = 0.0
                for k in range(n_springs):
                    twist = 0.0
                    for p in range(nnz[k]):
                        twist += val[k, p] * a[idx[k, p], i]
                    strain = stiffness[s, k] * twist * twist
                    phi_buf[k, i] = strain
                    strain_total += strain
                elastic = omega2[s, i] > 0.0 and strain_total > 0.0
                inv_strain = 1.0 / strain_total if elastic else 0.0
                for k in range(n_springs):
                    phi_buf[k, i] *= inv_strain
                kinetic_total = 0.0
                for l in range(n_inertias):  # noqa: E741
                    kinetic = inertia[s, l] * inertia_weight[l] * a[inertia_dof[l], i] ** 2
                    kappa_buf[l, i] = kinetic
                    kinetic_total += kinetic
                inv_kinetic = 1.0 / kinetic_total
                for l in range(n_inertias):  # noqa: E741
                    kappa_buf[l, i] *= inv_kinetic
            phi[s] = phi_buf
            kappa[s] = kappa_buf
    return omega2, shapes, phi, kappa, converged
