"""The banded complex-symmetric solver of the compiled kernels against ``np.linalg.solve``, its
pivoted fallback, and the vectorised peak-to-peak kernel against dense sampling."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.response._kernels import BLOCK, harmonic_batch, harmonic_solve
from drivetrain.response._kernels_peak_to_peak import ROTATION_RANGE, _rotation
from drivetrain.response.batch import _reference, bandwidth
from drivetrain.response.harmonic import peak_to_peak


def _band(rng: np.random.Generator, n: int, bw: int, scale: float) -> np.ndarray:
    """Random symmetric matrix with lower bandwidth exactly ``bw`` (a nonzero outer band)."""
    a = rng.normal(size=(n, n)) * scale
    i, j = np.indices((n, n))
    a[np.abs(i - j) > bw] = 0.0
    if bw > 0:
        a[bw:, :][np.arange(n - bw), np.arange(n - bw)] = scale  # keep the outer band
    return np.tril(a) + np.tril(a, -1).T


def _system(seed: int, n: int, bw: int):
    rng = np.random.default_rng(seed)
    mass = np.diag(rng.uniform(0.5, 2.0, n)) + 0.1 * _band(rng, n, min(bw, 1), 1.0)
    stiff = _band(rng, n, bw, 1.0) + np.diag(rng.uniform(1.0, 3.0, n))
    damp = _band(rng, n, bw, 0.1)
    return mass, stiff, damp, rng.normal(size=n)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 10), st.data())
def test_band_solve_equals_numpy_solve(seed, n, data):
    """Every bandwidth 0..n-1 (tridiagonal: 1; dense: n-1), more speeds than one block."""
    bw = data.draw(st.integers(0, n - 1))
    mass, stiff, damp, force = _system(seed, n, bw)
    assert bandwidth(mass, stiff, damp) == bw
    rng = np.random.default_rng(seed + 1)
    omega = rng.uniform(0.0, 3.0, BLOCK + 37)
    torque = rng.normal(size=omega.size) + 1j * rng.normal(size=omega.size)
    got = harmonic_solve(mass, stiff, damp, force, omega, torque, bw)
    z = stiff - omega[:, None, None] ** 2 * mass + 1j * omega[:, None, None] * damp
    ref = np.linalg.solve(z, (torque[:, None] * force)[..., None])[..., 0]
    cond = np.linalg.cond(z)
    err = np.linalg.norm(got - ref, axis=1) / np.linalg.norm(ref, axis=1)
    # backward stable up to the growth of the unpivoted factorisation; a speed with a small
    # pivot is redone with partial pivoting
    assert np.all(err <= 1e-10 * np.maximum(cond, 1.0))


def test_zero_pivot_falls_back_to_pivoting():
    """``Z[0, 0] = c - w^2 j = 4 - 2^2 * 1 = 0`` exactly: the unpivoted L D L^T breaks down,
    the system is regular (det = -1 for the 2x2 leading block), the pivoted solve takes over."""
    n = 4
    mass = np.eye(n)
    stiff = 4.0 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    damp = np.zeros((n, n))
    force = np.array([1.0, 0.0, 0.0, 2.0])
    omega = np.array([1.0, 2.0, 3.0])
    torque = np.array([1.0 + 0.5j, 2.0 - 1.0j, 0.3j])
    z = stiff - omega[:, None, None] ** 2 * mass
    assert z[1, 0, 0] == 0.0
    ref = np.linalg.solve(z + 0j, (torque[:, None] * force)[..., None])[..., 0]
    got = harmonic_solve(mass, stiff, damp, force, omega, torque, 1)
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-15)
    twist = np.array([[1.0, -1.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]])
    c = np.array([[3.0, 5.0]])
    d = np.array([[0.0, 0.1]])
    amp = harmonic_batch(mass[None], stiff[None], damp[None], force, twist, c, d, omega, torque,
                         1, np.empty((1, omega.size, twist.shape[0])))
    np.testing.assert_allclose(amp, _reference(mass[None], stiff[None], damp[None], force,
                                               twist, c, d, omega, torque), rtol=1e-13)


def test_dense_network_uses_the_full_band():
    """Modal damping couples every coordinate (``D = M V diag V^T M`` is dense): the detected
    bandwidth is ``n - 1`` and the band solve is then a dense L D L^T, still equal to
    ``np.linalg.solve``; with the banded element dampers it is the chain's 2."""
    from drivetrain.response import chain_system
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    for damping, expected in (("elements", 2), ("zeta=0.05", 7)):
        system = chain_system(car, 2, damping)
        assert system.bandwidth == expected
        w = np.linspace(5.0, 900.0, 2 * BLOCK + 3)
        f = 100.0 * np.exp(1j * w / 70.0)
        np.testing.assert_allclose(system.solve(w, f), system.solve(w, f, backend="numpy"),
                                   rtol=1e-9, atol=1e-18)


def test_rotation_series_equals_cos_sin():
    x = np.linspace(-ROTATION_RANGE, ROTATION_RANGE, 2001)
    got = np.array([_rotation(v) for v in x])
    np.testing.assert_allclose(got[:, 0], np.cos(x), rtol=0, atol=4e-16)
    np.testing.assert_allclose(got[:, 1], np.sin(x), rtol=0, atol=4e-16)


def test_peak_to_peak_batch_against_dense_sampling():
    """Many rows at once (more than one block of the kernel), orders 1.5, 3, 4.5 of the
    reference: the exact extremes against 60,001 samples of one period (sampling error of the
    dense grid <= |X| (1 - cos(pi 3 / 60000)) ~ 1e-8 |X|)."""
    rng = np.random.default_rng(7)
    x = rng.normal(size=(3, 300)) + 1j * rng.normal(size=(3, 300))
    x *= np.array([1.0, 0.3, 2.0])[:, None]
    orders = [1.5, 3.0, 4.5]
    theta = np.linspace(0.0, 4.0 * np.pi / 3.0, 60001)
    sig = np.real(np.exp(1j * np.outer(theta, orders)) @ x)
    dense = sig.max(axis=0) - sig.min(axis=0)
    for backend in ("numba", "numpy"):
        np.testing.assert_allclose(peak_to_peak(x, orders, backend=backend), dense, rtol=1e-7)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False),
                min_size=9, max_size=9),
       st.sampled_from([[1.5, 3.0, 4.5], [0.5, 1.5, 2.5], [1.0, 2.0, 6.0]]))
def test_compiled_peak_to_peak_equals_the_reference_to_round_off(values, orders):
    """The kernel's bounded Halley steps closed by a Taylor value against the numpy
    reference's twelve safeguarded Newton steps (complex exponentials, no rotation table):
    the same extremes to a few units of round-off of the signal's scale ``sum |X|``."""
    x = np.array(values).reshape(3, 3)
    scale = np.abs(x).sum(axis=0)
    got = peak_to_peak(x, orders)
    ref = peak_to_peak(x, orders, backend="numpy")
    assert np.all(np.abs(got - ref) <= 1e-14 * scale + 1e-300)
