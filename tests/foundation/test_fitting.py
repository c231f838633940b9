"""The "how much" solver and calibration against closed forms and exact re-solves."""

import math

import pytest

from drivetrain.errors import ParameterError
from drivetrain.modal import modal_analysis
from drivetrain.network import Inertia, Spring
from drivetrain.sensitivity import FrequencyTarget, calibrate, required_variation
from drivetrain.vehicles import load_vehicle, vehicle_from_dict

CAR = load_vehicle("reference-6cyl")
# required_variation's default stopping tolerance: every achieved frequency within 1e-9 of its
# target (relative), the most a successful fit promises; a re-solve with modal_analysis adds
# the eigensolver's round-off, n eps w^2_max / (2 w^2) <~ 1e-10 relative for the reference
# chains (LAPACK Users' Guide §4.7.1). A fitted stiffness c = w^2 j is then within twice that.
FIT_REL = 1e-9 + 1e-10


def _one_mass_vehicle(j=0.5, c=2000.0):
    return vehicle_from_dict({
        "name": "one-mass",
        "engine": {"cylinders": 3, "idle_speed": "800 rpm", "max_speed": "6000 rpm",
                   "torque_node": "j1"},
        "inertias": {"j1": {"value": f"{j} kg*m^2"}},
        "springs": {"c1": {"between": ["j1", "ground"], "stiffness": f"{c} N*m/rad"}},
    })


def test_one_parameter_against_closed_form():
    car = _one_mass_vehicle()
    fit = required_variation(car, FrequencyTarget(gear=1, mode=1, frequency_hz=6.0), ["c1"])
    expected = (2 * math.pi * 6.0) ** 2 * 0.5  # c = w^2 j
    assert fit.success
    assert fit.vehicle["c1"] == pytest.approx(expected, rel=2 * FIT_REL)
    fit = required_variation(car, FrequencyTarget(gear=1, mode=1, frequency_hz=6.0), ["j1"])
    assert fit.vehicle["j1"] == pytest.approx(2000.0 / (2 * math.pi * 6.0) ** 2,
                                              rel=2 * FIT_REL)
    # 3 Hz would need c1 x 0.089, outside the default factor range 1/10..10: not reached
    fit = required_variation(car, FrequencyTarget(gear=1, mode=1, frequency_hz=3.0), ["c1"])
    assert not fit.success and fit.scale["c1"] == pytest.approx(0.1)
    # an unreached target is reported as limited by the bound, not as a solver failure
    head = fit.summary()[0]
    assert "not reachable within the bounds: limited by c1 at its lower bound x0.1" in head
    assert "NOT converged" not in head and fit.to_dict()["at_bound"].startswith("c1 at its lower")


def test_how_much_for_the_reference_shuffle_is_exact_on_re_solve():
    target = FrequencyTarget(gear=1, mode=1, frequency_hz=2.8)
    fit = required_variation(CAR, target, [("c7", "c8")])
    assert fit.success
    check = modal_analysis(fit.vehicle, 1).frequencies_hz[0]
    assert check == pytest.approx(2.8, rel=FIT_REL)
    assert fit.vehicle["c7"] == fit.vehicle["c8"]
    # the first-order step alone (what eq. (19) suggests) misses; the exact solve does not
    assert abs(float(fit.dataset["first_order"][0]) - 2.8) > 1e-3


def test_two_targets_two_parameters_solves_the_conflict():
    """Shuffle up to 2.8 Hz and cyclic irregularity down to 15.0 Hz with c2 and c7 = c8."""
    targets = [FrequencyTarget(1, 1, 2.8), FrequencyTarget(5, 2, 15.0)]
    fit = required_variation(CAR, targets, ["c2", ("c7", "c8")])
    assert fit.success
    assert modal_analysis(fit.vehicle, 1).frequencies_hz[0] == pytest.approx(2.8, rel=FIT_REL)
    assert modal_analysis(fit.vehicle, 5).frequencies_hz[1] == pytest.approx(15.0, rel=FIT_REL)
    assert fit.scale["c2"] < 1 < fit.scale["c7+c8"]


def test_targets_of_modified_variants_use_the_chain_rule_through_the_modification():
    # mod1 doubles c7 and ties c8 to it: fitting c7 of the base vehicle moves both
    target = FrequencyTarget(1, 1, 2.9, modification="mod1")
    fit = required_variation(CAR, target, ["c7"])
    assert fit.success
    assert modal_analysis(fit.vehicle.modify("mod1"), 1).frequencies_hz[0] == pytest.approx(
        2.9, rel=FIT_REL)


def test_calibration_respects_bounds():
    car = _one_mass_vehicle()
    fit = calibrate(car, [FrequencyTarget(1, 1, 30.0)], ["c1"], bounds={"c1": (1000.0, 5000.0)})
    assert fit.vehicle["c1"] == pytest.approx(5000.0)
    assert not fit.success


def test_bad_fitting_input():
    with pytest.raises(ParameterError, match="unknown parameter"):
        required_variation(CAR, FrequencyTarget(1, 1, 2.8), ["c77"])
    with pytest.raises(ParameterError, match="only inertias and stiffnesses"):
        required_variation(CAR, FrequencyTarget(1, 1, 2.8), ["u3"])
    with pytest.raises(ParameterError, match="gear 8 does not exist"):
        required_variation(CAR, FrequencyTarget(8, 1, 2.8), ["c2"])
    with pytest.raises(ParameterError, match="contain the starting value"):
        calibrate(CAR, [FrequencyTarget(1, 1, 2.8)], ["c2"], bounds={"c2": (1.0, 2.0)})


def test_inertia_and_spring_elements_exported():
    assert Inertia and Spring  # the network classes are part of the public API
