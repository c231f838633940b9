"""The compiled eigen-solver of the modal kernel (Givens reduction + QL, ``eigh_batch``) against
``numpy.linalg.eigh`` (LAPACK) and the eigen-equations themselves on random symmetric matrices
and SPD pencils; bit-reproducibility of ``modal_sweep``."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.modal import modal_sweep
from drivetrain.modal._kernels import eigh_batch
from foundation.helpers import paper_chain

EPS = 2.0**-52


def _orthogonal(rng, n):
    q, r = np.linalg.qr(rng.standard_normal((n, n)))
    return q * np.sign(np.diag(r))


@st.composite
def spectra(draw):
    """Eigenvalues over up to 8 decades, some of them repeated or clustered."""
    n = draw(st.integers(1, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    decades = draw(st.floats(0.0, 8.0))
    rng = np.random.default_rng(seed)
    values = 10.0 ** rng.uniform(-decades, 0.0, n) * 10.0 ** draw(st.floats(-6.0, 6.0))
    if n > 1 and draw(st.booleans()):  # a double root, exact or split by a relative 1e-9
        values[1] = values[0] * (1.0 + draw(st.sampled_from([0.0, 1e-9])))
    return rng, values


@given(case=spectra())
@settings(max_examples=150, deadline=None)
def test_eigh_batch_matches_lapack_and_the_eigen_equations(case):
    rng, values = case
    n = values.size
    q = _orthogonal(rng, n)
    a = (q * values) @ q.T
    a = 0.5 * (a + a.T)
    norm = np.max(np.abs(values))
    lam, u, ok = eigh_batch(a[None])
    lam, u = lam[0], u[0]
    assert ok[0]
    ref, ref_u = np.linalg.eigh(a)
    # eigenvalues: both solvers are backward stable, to a few eps * |A|
    np.testing.assert_allclose(lam, ref, rtol=0.0, atol=50 * n * EPS * norm)
    assert np.all(np.diff(lam) >= 0.0)
    # orthonormal eigenvectors with a small residual, whatever the clustering
    np.testing.assert_allclose(u.T @ u, np.eye(n), rtol=0.0, atol=50 * n * EPS)
    residual = np.abs(a @ u - u * lam).max()
    assert residual <= 50 * n * EPS * norm
    # largest entry of each vector positive (ties: the first)
    pivot = u[np.argmax(np.abs(u), axis=0), np.arange(n)]
    assert np.all(pivot > 0.0)
    # well-separated eigenvalues: the same vectors as LAPACK up to sign, to eps |A| / gap
    gaps = np.full(n, np.inf)
    if n > 1:
        d = np.diff(lam)
        gaps[:-1] = np.minimum(gaps[:-1], d)
        gaps[1:] = np.minimum(gaps[1:], d)
    for i in np.flatnonzero(gaps > 1e-6 * norm):
        sign = np.sign(ref_u[:, i] @ u[:, i])
        tol = 100 * n * EPS * norm / gaps[i]
        np.testing.assert_allclose(sign * ref_u[:, i], u[:, i], rtol=0.0, atol=tol)


@given(case=spectra(), mass_decades=st.floats(0.0, 4.0))
@settings(max_examples=100, deadline=None)
def test_eigh_batch_solves_spd_pencils(case, mass_decades):
    """``C v = w^2 M v`` with a full SPD ``M`` through ``A = L^-1 C L^-T``: ``V^T M V = I`` and
    ``C V = M V W`` (the eigen-equations, independent of any solver), ``w^2`` as LAPACK."""
    rng, values = case
    n = values.size
    q = _orthogonal(rng, n)
    stiffness = (q * values) @ q.T
    stiffness = 0.5 * (stiffness + stiffness.T)
    p = _orthogonal(rng, n)
    mass = (p * 10.0 ** rng.uniform(-mass_decades, 0.0, n)) @ p.T
    mass = 0.5 * (mass + mass.T)
    lower = np.linalg.cholesky(mass)
    lower_inv = np.linalg.inv(lower)
    a = lower_inv @ stiffness @ lower_inv.T
    a = 0.5 * (a + a.T)
    lam, u, ok = eigh_batch(a[None])
    assert ok[0]
    v = lower_inv.T @ u[0]
    scale = np.max(np.abs(np.linalg.eigvalsh(a)))
    np.testing.assert_allclose(lam[0], np.linalg.eigvalsh(a), rtol=0.0, atol=50 * n * EPS * scale)
    # M-orthonormal: the error of v grows with the condition of M (through L^-1)
    cond_m = np.linalg.cond(mass)
    np.testing.assert_allclose(v.T @ mass @ v, np.eye(n), rtol=0.0,
                               atol=100 * n * EPS * cond_m)
    residual = stiffness @ v - mass @ v * lam[0]
    bound = 100 * n * EPS * cond_m * scale * np.max(np.abs(mass)) * np.max(np.abs(v))
    assert np.abs(residual).max() <= bound


def test_eigh_batch_of_a_batch_equals_one_by_one():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((9, 7, 7))
    a = a + np.swapaxes(a, 1, 2)
    together = eigh_batch(a)
    for s in range(a.shape[0]):
        alone = eigh_batch(a[s:s + 1].copy())
        assert np.array_equal(alone[0][0], together[0][s])
        assert np.array_equal(alone[1][0], together[1][s])


def test_modal_sweep_is_bit_reproducible_and_independent_of_the_batch():
    net = paper_chain([0.02, 0.12, 0.2, 0.03, 0.04, 0.04, 0.07, 0.07],
                      [3e5, 800.0, 4e4, 3.4e3, 2e4, 1e5, 1.45e4, 1.45e4], 4.055, 3.077)
    rng = np.random.default_rng(11)
    c = net.stiffness * rng.uniform(0.5, 1.5, (37, len(net.springs)))
    j = net.inertia * rng.uniform(0.5, 1.5, (37, len(net.inertias)))
    first = modal_sweep(net, c, j, backend="numba").dataset
    again = modal_sweep(net, c, j, backend="numba").dataset
    part = modal_sweep(net, c[5:12], j[5:12], backend="numba").dataset
    for name in ("frequency", "shape", "phi", "kappa"):
        assert np.array_equal(first[name].values, again[name].values), name
        assert np.array_equal(first[name].values[5:12], part[name].values), name
