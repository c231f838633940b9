"""Shared fixtures of the engine tests: engines and the few longer runs several tests look at.

Runs are short (a few cycles, coarse outputs) to keep the engine tests within a few minutes
including numba compilation.
"""

from __future__ import annotations

import pytest

from drivetrain.engine import six_cylinder, three_cylinder


@pytest.fixture(scope="session")
def six():
    return six_cylinder()


@pytest.fixture(scope="session")
def three():
    return three_cylinder()


@pytest.fixture(scope="session")
def tip_in_six(six):
    return six.tip_in(speed="2000 rpm", pedal_from=0.25, pedal_to=1.0, t_tip=0.5, duration=3.0)


@pytest.fixture(scope="session")
def tip_in_three(three):
    return three.tip_in(speed="2000 rpm", pedal_from=0.25, pedal_to=1.0, t_tip=0.5, duration=3.0)


@pytest.fixture(scope="session")
def steady_six_part_load(six):
    """Six-cylinder at 2000 rpm, part load, after settling: a periodic operating state."""
    return six.steady(speed="2000 rpm", pedal=0.25, cycles=4, settle_time=0.5)
