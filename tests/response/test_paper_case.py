"""Paper §4.5: the forced response of the linearised full model predicts the sideshaft torque
amplitude of the crank-angle resolved time simulation at 1000 rpm in 5th gear.

The reference numbers are the time simulation's (``drivetrain verify``, README table: half
peak-to-peak of the sideshaft after settling, three-cylinder engine at full load): another model
(non-linear tires, integrated in time), not this code."""

from __future__ import annotations

import pytest

from drivetrain.engine import three_cylinder
from drivetrain.response.verification import compare_with_time_simulation
from drivetrain.vehicles import load_vehicle

# the engine kernel (cycle simulation of the three-cylinder): 150 s cold at load 5-8
pytestmark = pytest.mark.slow

TIME_SIMULATION_NM = {"original": 110.0, "mod1": 68.0, "mod2": 100.0}  # README table


@pytest.fixture(scope="module")
def comparison():
    return compare_with_time_simulation(load_vehicle("reference-6cyl"), three_cylinder(),
                                        time_amplitudes=TIME_SIMULATION_NM)


def test_within_15_percent_and_same_ranking(comparison):
    d = comparison.dataset
    assert (abs(d["error_firing"]) < 0.15).all()
    assert (abs(d["error_all"]) < 0.15).all()
    assert comparison.same_ranking("firing_order_nm")
    assert comparison.same_ranking("all_orders_nm")


def test_mod1_moves_the_mode_away_from_the_excitation(comparison):
    d = comparison.dataset
    ratio = d["ratio"].sel(variant="mod1") / d["ratio"].sel(variant="original")
    assert float(ratio) > 1.05  # the 1.5th order (25 Hz) lies above the 17 Hz mode
    # the single-mode amplification explains most of the reduction of the full response
    amp = float(d["amplification"].sel(variant="mod1") / d["amplification"].sel(
        variant="original"))
    full = float(d["firing_order_nm"].sel(variant="mod1") / d["firing_order_nm"].sel(
        variant="original"))
    assert full < amp < 1.0
