"""Compiled kernel: modal analysis and sensitivities of many variants of one network.

One fused pass per variant, with no temporary arrays:

1. assemble ``A = M^-1/2 C M^-1/2`` (paper eq. (8) with the diagonal inertia matrix of eq. (10))
   from the sparse twist map and scale it by a power of two (exact) to a largest entry near 1;
2. reduce ``A`` to tridiagonal form by Givens rotations that skip the zeros of the sparse chain
   (Givens' method, Wilkinson, *The Algebraic Eigenvalue Problem*, 1965, §5.22);
3. diagonalise it by the implicit QL method with Wilkinson shifts, accumulating the eigenvectors
   (EISPACK ``tql2``; Wilkinson & Reinsch, *Handbook for Automatic Computation*, Vol. II: Linear
   Algebra, Springer 1971, contribution II/3);
4. order the modes, normalise them to ``v^T M v = 1`` with the largest entry positive and
   evaluate the energy fractions ``phi`` and ``kappa`` (paper eq. (20), (21)) of all modes at
   once, the mode innermost as in the output arrays.

For the tiny, sparse matrices of a drivetrain chain (n ~ 10) this avoids the per-call overhead
of LAPACK and most of the reduction work. The scaling of step 1 lets every plane rotation of QL
take ``sqrt(p^2 + e^2)`` and one division instead of ``hypot`` and two: the rotations are the
work of the kernel. The kernels compile with ``error_model="numpy"`` (no ZeroDivisionError
branches in the loops). Each variant is computed on its own by a fixed sequence of operations,
so its result does not depend on the batch it comes in and repeats bit for bit.

The readable reference of the same computation is :func:`drivetrain.modal.solve.eigh_generalized`
(LAPACK) with :func:`drivetrain.modal.energy.energy_fractions`; the tests compare the two, and
the eigen-solver alone (:func:`eigh_batch`) with ``numpy.linalg.eigh``. Only diagonal inertia
matrices are handled here.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["allocate_outputs", "eigh_batch", "modal_batch_diagonal"]

_EPS = 2.0**-52
_MAX_ITERATIONS = 60  # QL iterations per eigenvalue before the variant is reported as failed


_kernel = njit(cache=True, error_model="numpy")  # no ZeroDivisionError branches


@_kernel
def _hypot_large(x: float) -> float:
    """``sqrt(x^2 + 1)`` without overflow (``|x|`` where the 1 no longer counts)."""
    ax = abs(x)
    return ax if ax > 1e150 else math.sqrt(x * x + 1.0)


@_kernel
def _scale_to_unit(a: np.ndarray) -> int:
    """Scale ``a`` by a power of two, ``2^-exponent``, to a largest entry in [0.5, 1) (short of
    it beyond ``2^+-1000``) and return the exponent: exact, and it keeps ``sqrt(x^2 + y^2)``
    of any two entries, and of the quantities QL forms from them, far from overflow."""
    n = a.shape[0]
    biggest = 0.0
    for i in range(n):
        for k in range(n):
            biggest = max(biggest, abs(a[i, k]))
    power = math.frexp(biggest)[1] if 0.0 < biggest < math.inf else 0
    exponent = min(max(power, -1000), 1000)  # 2^-exponent and 2^exponent are normal numbers
    factor = math.ldexp(1.0, -exponent)
    for i in range(n):
        for k in range(n):
            a[i, k] *= factor
    return exponent


@_kernel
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


@_kernel
def _tql2(w: np.ndarray, d: np.ndarray, e: np.ndarray) -> bool:
    """Implicit QL iteration on the tridiagonal ``(d, e)`` (EISPACK ``tql2``), accumulating into
    ``w``, the transformation ``Q`` of :func:`_givens_tridiagonal` stored by rows (rows, not
    columns, are rotated: the inner loops run over contiguous memory). On return ``d`` holds
    the eigenvalues (unordered) and row ``i`` of ``w`` the eigenvector of ``d[i]``. False if
    some eigenvalue did not converge in :data:`_MAX_ITERATIONS` iterations.

    Every entry of the matrix is below 1 (:func:`_scale_to_unit`), every eigenvalue below
    ``n``, so the rotations take ``sqrt(p^2 + e^2)`` without the overflow guard of ``hypot``,
    and one division.
    """
    n = w.shape[0]
    for i in range(1, n):
        e[i - 1] = e[i]
    e[n - 1] = 0.0
    f = 0.0
    tst1 = 0.0
    for l in range(n):  # noqa: E741 - the classical name
        tst1 = max(tst1, abs(d[l]) + abs(e[l]))
        m = l
        while m < n - 1:
            if abs(e[m]) <= _EPS * tst1:
                break
            m += 1
        if m > l:
            iterations = 0
            while True:
                iterations += 1
                if iterations > _MAX_ITERATIONS:
                    return False
                g = d[l]  # Wilkinson shift from the leading 2 x 2 of the block
                p = (d[l + 1] - g) / (2.0 * e[l])
                r = _hypot_large(p)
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
                    ei = e[i]
                    di = d[i]
                    g = c * ei
                    h = c * p
                    r = math.sqrt(p * p + ei * ei)
                    e[i + 1] = s * r
                    inv = 1.0 / r
                    s = ei * inv
                    c = p * inv
                    p = c * di - s * g
                    d[i + 1] = h + s * (c * g + s * di)
                    for k in range(n):
                        y = w[i + 1, k]
                        x = w[i, k]
                        w[i + 1, k] = s * x + c * y
                        w[i, k] = c * x - s * y
                p = -s * s2 * c3 * el1 * e[l] / dl1
                e[l] = s * p
                d[l] = c * p
                if abs(e[l]) <= _EPS * tst1:
                    break
        d[l] += f
        e[l] = 0.0
    return True


@_kernel
def _ascending(values: np.ndarray, order: np.ndarray) -> None:
    """Sort ``values`` ascending in place (selection sort; of equal values the first stays
    first) and record in ``order`` where each sorted value came from."""
    n = values.shape[0]
    for i in range(n):
        order[i] = i
    for i in range(n - 1):
        k = i
        p = values[i]
        for j in range(i + 1, n):
            if values[j] < p:
                k = j
                p = values[j]
        if k != i:
            values[k] = values[i]
            values[i] = p
            t = order[i]
            order[i] = order[k]
            order[k] = t


@_kernel
def _eigh_symmetric(a: np.ndarray, w: np.ndarray, d: np.ndarray, e: np.ndarray,
                    order: np.ndarray) -> bool:
    """Eigenvalues (``d``, ascending) of the symmetric ``a`` (overwritten) and eigenvectors
    (row ``order[i]`` of ``w`` belongs to ``d[i]``); False if QL did not converge."""
    exponent = _scale_to_unit(a)
    _givens_tridiagonal(a, w, d, e)
    ok = _tql2(w, d, e)
    factor = math.ldexp(1.0, exponent)
    for i in range(d.shape[0]):
        d[i] *= factor
    _ascending(d, order)
    return ok


@_kernel
def eigh_batch(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of a batch of real symmetric matrices by the solver of
    :func:`modal_batch_diagonal` (steps 1-3 of the module docstring), for tests and reuse.

    Parameters
    ----------
    a
        Shape ``(N, n, n)``, symmetric.

    Returns
    -------
    values, vectors, converged
        Shapes ``(N, n)`` (ascending), ``(N, n, n)`` (orthonormal columns, the largest entry of
        each positive) and ``(N,)``.
    """
    n_var, n, _ = a.shape
    values = np.empty((n_var, n))
    vectors = np.empty((n_var, n, n))
    converged = np.empty(n_var, dtype=np.bool_)
    work = np.empty((n, n))
    w = np.empty((n, n))
    d = np.empty(n)
    e = np.empty(n)
    order = np.empty(n, dtype=np.int64)
    for s in range(n_var):
        for i in range(n):
            for k in range(n):
                work[i, k] = a[s, i, k]
        converged[s] = _eigh_symmetric(work, w, d, e, order)
        for i in range(n):
            values[s, i] = d[i]
            row = order[i]
            best = 0.0
            sign = 1.0
            for r in range(n):
                value = w[row, r]
                if abs(value) > best:
                    best = abs(value)
                    sign = 1.0 if value >= 0.0 else -1.0
            for r in range(n):
                vectors[s, r, i] = sign * w[row, r]
    return values, vectors, converged


@_kernel
def modal_batch_diagonal(
    twist_map: np.ndarray,
    diagonal_map: np.ndarray,
    stiffness: np.ndarray,
    inertia: np.ndarray,
    rigid_modes: int,
    omega2: np.ndarray,
    shapes: np.ndarray,
    phi: np.ndarray,
    kappa: np.ndarray,
    converged: np.ndarray,
) -> None:
    """Modal analysis of ``N`` variants of a network with a diagonal inertia matrix, into the
    output arrays the caller allocates (:func:`allocate_outputs`).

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
    omega2, shapes, phi, kappa, converged
        Outputs, shapes ``(N, n)``, ``(N, n, n)`` (mass-normalised, largest entry positive),
        ``(N, n_springs, n)``, ``(N, n_inertias, n)``, ``(N,)`` (bool); ``phi`` and ``kappa``
        of length 0 leave out the sensitivities.
    """
    n_var = stiffness.shape[0]
    n_springs, n = twist_map.shape
    n_inertias = diagonal_map.shape[0]
    with_sensitivities = phi.shape[0] > 0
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
    w = np.empty((n, n))
    d = np.empty(n)
    e = np.empty(n)
    scale = np.empty(n)
    order = np.empty(n, dtype=np.int64)
    twist = np.empty(n)
    total = np.empty(n)
    for s in range(n_var):
        # A = M^-1/2 C M^-1/2 (paper eq. (8), M diagonal: eq. (10))
        for i in range(n):
            d[i] = 0.0  # the mass diagonal
        for l in range(n_inertias):  # noqa: E741
            d[inertia_dof[l]] += inertia[s, l] * inertia_weight[l]
        for i in range(n):
            scale[i] = 1.0 / math.sqrt(d[i])
        for i in range(n):
            for k in range(n):
                a[i, k] = 0.0
        for k in range(n_springs):
            ck = stiffness[s, k]
            for p in range(nnz[k]):
                ip = idx[k, p]
                gp = val[k, p] * scale[ip] * ck
                for q in range(nnz[k]):
                    iq = idx[k, q]
                    a[ip, iq] += gp * val[k, q] * scale[iq]
        converged[s] = _eigh_symmetric(a, w, d, e, order)
        for i in range(n):
            omega2[s, i] = 0.0 if i < rigid_modes else d[i]
        for i in range(n):  # mode i: v = M^-1/2 u, the largest entry positive
            row = order[i]
            best = 0.0
            sign = 1.0
            for r in range(n):
                value = w[row, r] * scale[r]
                if abs(value) > best:
                    best = abs(value)
                    sign = 1.0 if value >= 0.0 else -1.0
            for r in range(n):
                shapes[s, r, i] = sign * (w[row, r] * scale[r])
        if not with_sensitivities:
            continue
        # phi: the spring's share of the strain energy of the mode (paper eq. (20))
        for i in range(n):
            total[i] = 0.0
        for k in range(n_springs):
            for i in range(n):
                twist[i] = 0.0
            for p in range(nnz[k]):
                g = val[k, p]
                ip = idx[k, p]
                for i in range(n):
                    twist[i] += g * shapes[s, ip, i]
            ck = stiffness[s, k]
            for i in range(n):
                strain = ck * twist[i] * twist[i]
                phi[s, k, i] = strain
                total[i] += strain
        for i in range(n):
            elastic = omega2[s, i] > 0.0 and total[i] > 0.0
            total[i] = 1.0 / total[i] if elastic else 0.0
        for k in range(n_springs):
            for i in range(n):
                phi[s, k, i] *= total[i]
        # kappa: the inertia's share of the kinetic energy (paper eq. (21))
        for i in range(n):
            total[i] = 0.0
        for l in range(n_inertias):  # noqa: E741
            jw = inertia[s, l] * inertia_weight[l]
            dof = inertia_dof[l]
            for i in range(n):
                x = shapes[s, dof, i]
                kinetic = jw * (x * x)
                kappa[s, l, i] = kinetic
                total[i] += kinetic
        for i in range(n):
            total[i] = 1.0 / total[i]
        for l in range(n_inertias):  # noqa: E741
            for i in range(n):
                kappa[s, l, i] *= total[i]


def allocate_outputs(n_variants: int, n_springs: int, n_inertias: int, n_dofs: int,
                     sensitivities: bool) -> tuple[np.ndarray, ...]:
    """The output arrays of :func:`modal_batch_diagonal`, ``(omega2, shapes, phi, kappa,
    converged)``.

    Allocated by numpy rather than inside the kernel: numpy asks the kernel for transparent
    huge pages for arrays of 4 MiB and more (``madvise(MADV_HUGEPAGE)``), so that the first
    write to the ~1.6 kB of outputs per variant takes one page fault per 2 MiB instead of one
    per 4 kiB (100,000 variants: 227 faults instead of 39,000, about 0.8 us per variant less
    on the development machine, ``benchmarks/bench_modal.py``).
    """
    m = n_variants if sensitivities else 0
    return (np.empty((n_variants, n_dofs)), np.empty((n_variants, n_dofs, n_dofs)),
            np.empty((m, n_springs, n_dofs)), np.empty((m, n_inertias, n_dofs)),
            np.empty(n_variants, dtype=np.bool_))
