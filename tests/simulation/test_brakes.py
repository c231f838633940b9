"""Wheel brakes (:mod:`drivetrain.vehicles.brakes`, :mod:`drivetrain.simulation.braking`): the
``[brakes]`` section, a braked car on a 20 % grade holds, a brake stop from 10 m/s against the
rigid-body closed form, the linear analyses never see the brakes, bad input."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.simulation import CompiledSolver, DrivetrainModel, simulate
from drivetrain.simulation.braking import BrakeStop, rigid_rim_inertia
from drivetrain.simulation.torque import TorqueInput
from drivetrain.vehicles import load_vehicle
from drivetrain.vehicles.brakes import Brakes, braked_model, parse_brakes

REFERENCE = Path(__file__).parents[2] / "src/drivetrain/vehicles/data/reference-6cyl.toml"

BRAKES = '''
[brakes]
max_torque = "1500 N*m"
pad_stiffness = "200 kN*m/rad"
pad_damping = "632 N*m*s/rad"
static_to_kinetic = 1.2
source = "test values"
'''


@pytest.fixture(scope="module")
def braked_car(tmp_path_factory):
    path = tmp_path_factory.mktemp("brakes") / "braked.toml"
    path.write_text(REFERENCE.read_text(encoding="utf-8") + BRAKES, encoding="utf-8")
    return load_vehicle(path)


def test_brakes_section_is_parsed_with_units(braked_car):
    b = braked_car.brakes
    assert b == Brakes(1500.0, 2e5, 632.0, 1.2, (), "", "test values")
    # never in the network: the linear analyses see the unbraked car
    plain = load_vehicle("reference-6cyl")
    assert braked_car.network(1).spring_names == plain.network(1).spring_names
    np.testing.assert_array_equal(braked_car.simplified(1).stiffness,
                                  plain.simplified(1).stiffness)
    assert parse_brakes({"max_torque": "2 kN*m", "pad_stiffness": "1e5 N*m/rad"}).max_torque \
        == 2000.0


def test_braked_car_on_a_20_percent_grade_holds(braked_car):
    # the file's brakes applied from the start on both rear rims, engine torque zero, the car
    # from rest untwisted: after settling for 2 s it moves less than 1 mm in 10 s
    theta = math.atan(0.2)
    car = braked_car.with_nonlinear_elements("tire")
    model = braked_model(DrivetrainModel.from_vehicle(car, 1, grade=theta), car.brakes,
                         [0.0], [1.0])
    assert model.friction_springs == ("brake_j9", "brake_j10")
    t = np.linspace(0.0, 12.0, 12001)
    out = CompiledSolver().solve(model, np.zeros(model.ny), TorqueInput.constant(0.0), t)
    assert np.all(out.modes == 0)  # stuck throughout
    v = out.y[:, model.m + model.n]
    settled = t >= 2.0
    drift = abs(np.trapezoid(v[settled], t[settled]))
    assert drift < 1e-3
    # the brakes carry the grade: the sum of the brake torques is W sin(theta) r (held car,
    # rolling resistance zero at rest), read from the pad deflections
    e = out.y[-1, [model.state_names.index(f"deflection_{b}") for b in model.friction_springs]]
    weight = model.vehicle.weight
    assert np.sum(car.brakes.pad_stiffness * e) == pytest.approx(
        -weight * math.sin(theta) * model.radius, rel=0.02)


def _no_road_load(car):
    base = DrivetrainModel.from_vehicle(car, 1)
    road = replace(base.vehicle, drag_area=0.0, rolling_resistance=0.0)
    return DrivetrainModel(base.network, base.torque_node, base.wheel_nodes, base.tire, road,
                           wheel_radius=base.radius, slip_speed_floor=base.floor)


def test_brake_stop_from_10_mps_matches_the_rigid_body_closed_form(braked_car):
    model = _no_road_load(braked_car)
    brakes = braked_car.brakes
    t_b, t_r, v0 = 0.2, 1e-3, 10.0
    result = simulate(model, BrakeStop(vehicle_speed=v0, t_brake=t_b, apply_time=t_r,
                                       brakes=brakes, duration=3.5))
    ds = result.dataset
    t = result.time
    v = ds["vehicle_speed"].values
    # rigid body: (m_eq + J_eq / r^2) dv/dt = -n T_b / r, T_b reached after the ramp
    r = model.radius
    j_eq = rigid_rim_inertia(model)
    # J_eq by hand: the engine side (j1..j3) and gearbox (j4..j6) at their ratios, the rest at
    # the rims' speed
    u3, u6 = braked_car.value_in_gear("u3", 1), braked_car.value_in_gear("u6", 1)
    by_hand = ((0.02 + 0.12 + 0.2157) * (u3 * u6) ** 2 + (0.03 + 2 * 0.04269) * u6 ** 2
               + 0.07 * 2 + 2.0 * 2)
    assert j_eq == pytest.approx(by_hand, rel=1e-9)
    a = 2 * brakes.max_torque / r / (model.vehicle.equivalent_mass + j_eq / r**2)
    x_ramp = v0 * t_r - a * t_r**2 / 6.0          # during the linear ramp of the torque
    v1 = v0 - a * t_r / 2.0
    distance = x_ramp + v1**2 / (2.0 * a)         # v^2 / (2 a) after it
    t_stop = t_b + t_r + v1 / a
    # the momentum balance fixes the stop time (the elastic modes exchange no net impulse);
    # the compliant tires and drivetrain let the body lag the rims at the application, which
    # lengthens the distance by the lag (about 20 ms at 10 m/s, measured: 1.9 %)
    stopped = t[np.argmax(np.abs(v) < 1e-2)]
    assert stopped == pytest.approx(t_stop, abs=0.01)
    sel = t >= t_b
    assert np.trapezoid(v[sel], t[sel]) == pytest.approx(distance, rel=0.03)
    state = ds["friction_state"].values
    assert np.all(state[t < t_b] == 0) and np.all(state[(t > t_b + 0.01) & (t < 2.5)] == 1)
    assert np.all(state[-1] == 2)                 # stuck at rest
    assert np.max(np.abs(v[t > t_stop + 0.3])) < 0.02


def test_bad_input(braked_car, tmp_path):
    with pytest.raises(ParameterError, match="max_torque"):
        parse_brakes({"pad_stiffness": "1e5 N*m/rad"}, "x.toml")
    with pytest.raises(ParameterError, match="brakes.torque"):
        parse_brakes({"torque": "1 N*m", "max_torque": "1 N*m", "pad_stiffness": "1 N*m/rad"})
    with pytest.raises(ParameterError, match="rims"):
        parse_brakes({"max_torque": "1 N*m", "pad_stiffness": "1 N*m/rad", "rims": ["jx"]},
                     nodes=["j9"])
    with pytest.raises(ParameterError, match="static_to_kinetic"):
        parse_brakes({"max_torque": "1 N*m", "pad_stiffness": "1 N*m/rad",
                      "static_to_kinetic": 0.5})
    with pytest.raises(ParameterError, match="no brakes"):
        BrakeStop().prepare(load_vehicle("reference-6cyl"))
    with pytest.raises(ParameterError, match="application"):
        braked_car.brakes.springs(["j9"], [0.0, 1.0], [0.0, 2.0])


@pytest.mark.parametrize("rim", ["j2", "j8"])
def test_a_brake_on_a_node_that_is_no_rim_is_refused(tmp_path, rim):
    # a brake acts between a wheel's rim and the body: on the crankshaft (j2) or a sideshaft
    # end (j8) it would be a torque the car does not have
    path = tmp_path / "car.toml"
    path.write_text(REFERENCE.read_text(encoding="utf-8") + BRAKES.replace(
        "[brakes]", f'[brakes]\nrims = ["{rim}"]'), encoding="utf-8")
    with pytest.raises(ParameterError, match=f"key 'brakes.rims' = '{rim}': is no rim.*the "
                                             "rims are j9, j10") as info:
        load_vehicle(path)
    assert str(path) in str(info.value)
    ok = path.read_text(encoding="utf-8").replace(f'rims = ["{rim}"]', 'rims = ["j9"]')
    path.write_text(ok, encoding="utf-8")
    assert load_vehicle(path).brakes.rims == ("j9",)
