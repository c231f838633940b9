"""Magic formula (paper eq. (3)) and the regularised slip (eq. (4))."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from drivetrain.simulation import _kernels
from drivetrain.tires import MagicFormula, regularised_slip, slip_derivatives


@pytest.fixture(scope="module")
def mf(vehicle):
    return MagicFormula(vehicle.tire.b)


@pytest.mark.parametrize(("load_kn", "mu_peak", "stiffness_kn", "e"),
                         [(2.0, 1.101, 56.7, 0.574), (4.0, 1.059, 128.8, 0.614),
                          (6.0, 1.016, 207.7, 0.606)])
def test_coefficient_set_reproduces_the_published_table(mf, load_kn, mu_peak, stiffness_kn, e):
    """Research note §4 table (computed by an independent script): peak friction, slip stiffness
    and curvature of the Bakker/Nyborg/Pacejka passenger set."""
    load = load_kn * 1000.0
    slips = np.linspace(0.0, 0.5, 200001)
    assert np.max(mf.force(slips, load)) / load == pytest.approx(mu_peak, abs=6e-4)
    assert mf.slip_stiffness(load) / 1000.0 == pytest.approx(stiffness_kn, abs=0.06)
    assert mf.coefficients(load)["E"] == pytest.approx(e, abs=6e-4)


def test_small_slip_is_linear_with_the_slip_stiffness(mf):
    s = 1e-7
    assert mf.force(s, 4000.0) / s == pytest.approx(mf.slip_stiffness(4000.0), rel=1e-6)
    assert mf.beta(0.0, 4000.0) == pytest.approx(mf.slip_stiffness(4000.0))
    assert mf.force(0.05, 0.0) == 0.0  # no load, no force


@settings(max_examples=60, deadline=None)
@given(s=st.floats(-0.6, 0.6), load=st.floats(500.0, 9000.0))
@example(s=0.080078125, load=8219.0)  # near the force peak, found by hypothesis
def test_analytic_derivatives_match_central_differences(mf, s, load):
    f, fs, fz = mf.force_and_derivatives(s, load)
    hs, hz = 1e-6, 1e-3
    fs_num = (mf.force(s + hs, load) - mf.force(s - hs, load)) / (2 * hs)
    fz_num = (mf.force(s, load + hz) - mf.force(s, load - hz)) / (2 * hz)
    assert fs == pytest.approx(fs_num, rel=1e-5, abs=1e-3)
    assert fz == pytest.approx(fz_num, rel=1e-5, abs=1e-6)
    # the compiled copy is the same function. It takes cos(psi) as sqrt(1 - sin^2), whose
    # round-off grows as 1/cos near the force peak where dF/ds -> 0, so dF/ds is compared on the
    # scale of the slope, the slip stiffness (s = 0.080078125, 8219 N: 2.3e-9 N apart at 82.5 N
    # against a slip stiffness of 3.0e5 N).
    cf, cfs, cfz = _kernels.magic_formula(s, load, np.array(mf.b))
    assert cf == pytest.approx(float(f), rel=1e-12, abs=1e-9)
    assert cfs == pytest.approx(float(fs), rel=1e-12, abs=1e-12 * mf.slip_stiffness(load))
    assert cfz == pytest.approx(float(fz), rel=1e-12, abs=1e-9)


def test_slip_is_eq4_above_the_floor_and_finite_at_standstill():
    r, floor = 0.3, 0.5
    omega, v = 40.0, 11.0
    assert regularised_slip(omega, v, r, floor) == pytest.approx((r * omega - v) / (r * omega))
    assert np.isfinite(regularised_slip(0.0, 0.0, r, floor))
    assert regularised_slip(0.0, 0.2, r, floor) == pytest.approx(-0.2 / floor)
    for om in (40.0, 0.5):  # above and below the floor
        dw, dv = slip_derivatives(om, v, r, floor)
        h = 1e-6
        assert dw == pytest.approx((regularised_slip(om + h, v, r, floor)
                                    - regularised_slip(om - h, v, r, floor)) / (2 * h), rel=1e-6)
        assert dv == pytest.approx((regularised_slip(om, v + h, r, floor)
                                    - regularised_slip(om, v - h, r, floor)) / (2 * h), rel=1e-6)


def test_slip_at_force_inverts_the_curve_and_refuses_wheelspin(mf):
    s = mf.slip_at_force(2500.0, 4000.0)
    assert mf.force(s, 4000.0) == pytest.approx(2500.0, rel=1e-12)
    assert 0.0 < s < 0.1
    with pytest.raises(ValueError, match="spin"):
        mf.slip_at_force(6000.0, 4000.0)
