"""``order_cut``: one spring at one order, against the full ``forced_response`` of the same case.

Truth used: ``forced_response(...).amplitude(spring, order, gear)`` and its ``rpm`` (the refined
grid), which ``order_cut`` must reproduce exactly for any gear, order, spring and damping model;
the harmonic solve itself is checked against a direct ``np.linalg.solve`` of the damped chain in
``tests/explore/test_state.py::test_order_cut_matches_a_direct_harmonic_solve``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import DrivetrainError, ParameterError
from drivetrain.response import forced_response, order_cut
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")
SPRINGS = list(CAR.simplified(1).spring_names)
RPM = np.linspace(CAR.engine.idle_rpm, CAR.engine.max_rpm, 60)


@settings(max_examples=12, deadline=None)
@given(gear=st.integers(1, CAR.n_gears), order=st.floats(0.5, 6.0),
       spring=st.sampled_from(SPRINGS),
       damping=st.sampled_from(["elements", "zeta=0.02", "elements, zeta=0.05"]),
       refine=st.booleans())
def test_order_cut_is_the_forced_response_amplitude(gear, order, spring, damping, refine):
    speeds, amplitude = order_cut(CAR, gear, order, spring, damping=damping, rpm=RPM,
                                  refine=refine)
    full = forced_response(CAR, gear, orders=[order], damping=damping, rpm=RPM, refine=refine,
                           superpose=False)
    np.testing.assert_array_equal(speeds, full.rpm)
    np.testing.assert_array_equal(amplitude, full.amplitude(spring, order, gear))
    if not refine:
        np.testing.assert_array_equal(speeds, RPM)


def test_order_cut_refuses_bad_input():
    with pytest.raises(ParameterError, match="spring"):
        order_cut(CAR, 1, 3.0, "c99", rpm=RPM)
    with pytest.raises(ParameterError, match="positive"):
        order_cut(CAR, 1, -3.0, "c2", rpm=RPM)
    with pytest.raises(ParameterError, match="gear"):
        order_cut(CAR, None, 3.0, "c2", rpm=RPM)
    with pytest.raises(DrivetrainError):
        order_cut(CAR, CAR.n_gears + 1, 3.0, "c2", rpm=RPM)
