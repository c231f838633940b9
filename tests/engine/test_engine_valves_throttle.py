"""Valve lift and effective area, throttle area and pedal map, kernel against numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.engine import _kernels as K
from drivetrain.engine.assembly import build_layout
from drivetrain.engine.parameters import load_parameters

PAR = load_parameters("six-cylinder")
IV, EV = PAR.intake_valves, PAR.exhaust_valves
LAYOUT = build_layout(PAR)


def test_lift_curve_shape():
    phi = np.linspace(0, 720, 14401)
    lift = IV.lift(phi)
    inside = ((phi - IV.opens) % 720) < IV.duration
    assert np.all(lift[~inside] == 0.0)
    assert np.all(lift[inside][1:] > 0.0)
    assert lift.max() == pytest.approx(IV.max_lift, rel=1e-6)
    peak = phi[np.argmax(lift)]
    assert peak == pytest.approx((IV.opens + IV.duration / 2) % 720, abs=0.06)
    # symmetric about the peak
    d = np.linspace(0, IV.duration / 2, 50)
    np.testing.assert_allclose(IV.lift(peak - d), IV.lift(peak + d), atol=1e-12)
    # exhaust opens before BDC, closes after gas-exchange TDC: overlap with the intake
    assert EV.lift(360.0) > 0.0 and IV.lift(360.0) > 0.0


@settings(max_examples=80, deadline=None)
@given(phi=st.floats(0.0, 719.999))
def test_kernel_lift_and_area_equal_numpy(phi):
    c, tb = LAYOUT.cylinder, LAYOUT.tables
    for vs, valve in ((IV, (c.iv_count, c.iv_diameter, c.iv_lift, c.iv_opens, c.iv_closes,
                            c.iv_exponent, tb.iv_table)),
                      (EV, (c.ev_count, c.ev_diameter, c.ev_lift, c.ev_opens, c.ev_closes,
                            c.ev_exponent, tb.ev_table))):
        count, diameter, max_lift, opens, closes, exponent, table = valve
        lift = K.valve_lift(phi, opens, closes, max_lift, exponent)
        assert lift == pytest.approx(float(vs.lift(phi)), rel=1e-12, abs=1e-15)
        for reverse in (False, True):
            cda = K.valve_cda(lift, count, diameter, table, reverse)
            assert cda == pytest.approx(float(vs.effective_area(phi, reverse)), rel=1e-12,
                                        abs=1e-15)


def test_effective_area_at_full_lift():
    # two 32 mm intake valves at L/d = 0.31: Cd about 0.54 (seat area reference)
    area = float(IV.effective_area((IV.opens + IV.duration / 2) % 720))
    assert area == pytest.approx(2 * math.pi / 4 * 0.032**2 * np.interp(9.9 / 32, IV.lift_ratio,
                                                                        IV.cd_forward))
    # smaller than the runner cross-section, as the pipe-end coupling requires
    assert area < PAR.intake_runner.area


def test_throttle_area_and_pedal_map():
    th = PAR.throttle
    assert float(th.geometric_area(0.0)) == pytest.approx(0.0, abs=1e-15)
    assert float(th.geometric_area(1.0)) == pytest.approx(th.bore_area, rel=1e-12)
    openings = np.linspace(0, 1, 101)
    areas = th.effective_area(openings)
    assert np.all(np.diff(areas) > 0.0)
    assert areas[0] == pytest.approx(th.leakage_area)
    assert float(th.opening(1.0)) == 1.0 and float(th.opening(0.0)) == 0.0
    for o in (0.0, 0.13, 0.5, 1.0):
        assert K.throttle_cda(o, LAYOUT.air, LAYOUT.tables.thr_opening,
                              LAYOUT.tables.thr_cd) == pytest.approx(
            float(th.effective_area(o)), rel=1e-12)
