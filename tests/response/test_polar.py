"""The vectorised amplitude and phase of the forced response's result against numpy's
``abs`` (``hypot``) and ``angle`` (the C library's ``atan2``): one unit in the last place for the
phase, two for the amplitude, the
quadrants and the signed zeros as the C library has them, and the defining identities of the
arctangent checked without numpy's own ``atan2``."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.response._polar_kernels import polar

finite = st.floats(min_value=-1e150, max_value=1e150, allow_nan=False, allow_infinity=False)


def _ulps(got: np.ndarray, want: np.ndarray) -> np.ndarray:
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), np.finfo(float).tiny))


def test_one_ulp_of_numpy_over_every_quadrant_and_scale():
    rng = np.random.default_rng(7)
    n = 200_000
    z = (rng.standard_normal(n) * 10.0 ** rng.uniform(-12, 12, n)
         + 1j * rng.standard_normal(n) * 10.0 ** rng.uniform(-12, 12, n))
    # near the reduction points t = |y|/|x| = 0.66 and 1, and on the axes and diagonals
    t = np.concatenate([np.linspace(0.65, 0.67, 2001), np.linspace(0.999, 1.001, 2001)])
    edges = np.concatenate([t + 1j, -t + 1j, t - 1j, -t - 1j, 1 + 1j * t, -1 - 1j * t,
                            [1, -1, 1j, -1j, 1 + 1j, -1 - 1j]])
    z = np.concatenate([z, edges, 3.7 * edges])
    amp, phase = polar(z)
    assert np.max(_ulps(phase, np.angle(z))) <= 1.0
    assert np.max(_ulps(amp, np.abs(z))) <= 2.0
    assert amp.shape == phase.shape == z.shape


def test_signed_zeros_as_the_c_library():
    z = np.array([complex(0.0, 0.0), complex(-0.0, 0.0), complex(0.0, -0.0),
                  complex(-0.0, -0.0), complex(-2.0, 0.0), complex(-2.0, -0.0)])
    amp, phase = polar(z)
    want = np.array([math.atan2(v.imag, v.real) for v in z])
    np.testing.assert_array_equal(phase, want)  # 0, pi, -0, -pi, pi, -pi
    np.testing.assert_array_equal(np.signbit(phase), np.signbit(want))
    np.testing.assert_array_equal(amp, [0, 0, 0, 0, 2, 2])


@settings(max_examples=300, deadline=None)
@given(finite, finite)
def test_the_polar_form_reproduces_the_number(x, y):
    """``r (cos p, sin p) = (x, y)``, ``r = |z|`` and ``p`` in ``[-pi, pi]``: the identities
    that define the polar form, independent of numpy's ``angle``."""
    amp, phase = polar(np.array([complex(x, y)]))
    r, p = float(amp[0]), float(phase[0])
    assert -math.pi <= p <= math.pi
    assert r == 0.0 if x == y == 0.0 else r > 0.0
    scale = max(abs(x), abs(y))
    assert abs(r * math.cos(p) - x) <= 1e-15 * scale  # a few roundings of r, p, cos
    assert abs(r * math.sin(p) - y) <= 1e-15 * scale
    assert abs(r - math.hypot(x, y)) <= 2 * math.ulp(math.hypot(x, y))  # two ulps


def test_shapes_are_kept():
    z = (np.arange(24.0) - 11.5).reshape(2, 3, 4) * (1 - 2j)
    amp, phase = polar(z)
    assert amp.shape == phase.shape == (2, 3, 4)
    np.testing.assert_allclose(amp, np.abs(z), rtol=1e-15)
