"""Forced-response input that used to give a traceback, exhaust the memory or print a zero
response (issue 17): refused by the API before anything is built."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.response import api, forced_response
from drivetrain.response.api import MAX_SPEEDS, _grid
from drivetrain.vehicles import load_vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


@pytest.fixture
def no_computation(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("computation started before the input was checked")

    monkeypatch.setattr(api, "build_system", refuse)
    monkeypatch.setattr(api, "output_fields", refuse)


@pytest.mark.parametrize("rpm", ["nan:6000:10", "600:inf:10", "600:6000:nan", "-inf:0:1",
                                 "600:6000:0", "6000:600:10", "0:600:10"])
def test_a_grid_that_is_not_finite_and_positive_is_refused(rpm):
    with pytest.raises(ParameterError, match=f"key 'rpm' = '{rpm}'"):
        _grid(rpm)


def test_the_grid_limit_is_checked_before_the_grid_is_built(monkeypatch):
    def no_arange(*args, **kwargs):
        raise AssertionError("the grid was built")

    monkeypatch.setattr(np, "arange", no_arange)
    with pytest.raises(ParameterError, match=r"999,999,401 speeds, above the limit of 100000 "
                                             r"speeds: use a STEP of at least 1e\+04 rpm"):
        _grid("600:1e9:1")


def test_the_largest_grid_is_accepted_and_one_more_speed_is_not():
    # 600 + k * 0.5 rpm, k = 0 .. MAX_SPEEDS - 1: exactly MAX_SPEEDS speeds
    stop = 600.0 + 0.5 * (MAX_SPEEDS - 1)
    assert _grid(f"600:{stop!r}:0.5").size == MAX_SPEEDS
    with pytest.raises(ParameterError, match=f"{MAX_SPEEDS + 1:,} speeds"):
        _grid(f"600:{stop + 0.5!r}:0.5")
    with pytest.raises(ParameterError, match="limit"):
        _grid(np.linspace(600.0, 7000.0, MAX_SPEEDS + 1))


@pytest.mark.parametrize("excitation", ["0 N*m", 0.0, "0 kN*m", -1.0, math.nan])
def test_a_zero_excitation_is_refused(car, excitation, no_computation):
    with pytest.raises(ParameterError, match="key 'excitation'"):
        forced_response(car, 5, excitation=excitation, rpm="600:700:50")


def test_a_repeated_order_is_refused(car, no_computation):
    with pytest.raises(ParameterError, match=r"key 'orders' = \[1.5, 3.0, 1.5\]: order 1.5 is "
                                             r"given twice"):
        forced_response(car, 5, orders=[1.5, 3.0, 1.5], rpm="600:700:50")


def test_an_unknown_boundary_is_refused_before_computing(car, no_computation):
    with pytest.raises(ParameterError, match="key 'boundary' = 'rims'"):
        forced_response(car, 5, boundary="rims", rpm="600:700:50")


def test_the_default_orders_are_each_computed_once(car):
    # the vehicle's extra orders may repeat the firing order: that is no user error
    res = forced_response(car, 5, rpm="1000:1100:50", refine=False, superpose=False)
    orders = [float(o) for o in res.dataset["order"].values]
    assert orders == sorted(set(orders))
