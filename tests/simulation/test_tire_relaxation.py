"""Tire relaxation length: the slip lags with the time constant ``sigma / |v|`` (Pacejka,
*Tyre and Vehicle Dynamics*, ch. 7/8), the tire is a damped spring at standstill, and a car on a
20 % grade held by its brakes does not creep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.chassis import LongitudinalVehicle
from drivetrain.network import Friction, Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel
from drivetrain.simulation.initial import steady_state
from drivetrain.simulation.reference import ReferenceRHS
from drivetrain.simulation.torque import TorqueInput
from drivetrain.tires import MagicFormula
from drivetrain.vehicles import load_vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


def _heavy_wheel(sigma: float, heavy: float = 1e13):
    """One driven rim of huge inertia on a vehicle of huge equivalent mass (huge free front
    wheels; the weight, hence the tire load, stays the car's): the speeds stay constant while
    the slip relaxes. The rim is joined to an engine node through a soft shaft."""
    vehicle = load_vehicle("reference-6cyl")
    chassis = vehicle.chassis
    from dataclasses import replace

    road = LongitudinalVehicle.from_chassis(
        replace(chassis, front_wheel_inertia=heavy, rolling_resistance=0.0, drag_area=0.0),
        n_driven=1)
    rim = heavy
    net = Network([Inertia("e", 1.0), Inertia("rim", rim), Spring("shaft", "e", "rim", 100.0)])
    return DrivetrainModel(net, "e", ["rim"], MagicFormula(vehicle.tire.b), road,
                           wheel_radius=chassis.wheel_radius, relaxation_length=sigma,
                           low_speed_damping=0.04, low_speed=1.0)


@pytest.mark.parametrize("method", ["rk43", "dopri5"])
@pytest.mark.parametrize("v", [2.0, 10.0])
def test_slip_step_response_is_first_order_with_sigma_over_v(method, v):
    sigma = 0.3
    model = _heavy_wheel(sigma)
    s_target = 0.02
    r = model.radius
    y0 = np.zeros(model.ny)
    y0[model.m] = y0[model.m + 1] = v * (1.0 + s_target) / r  # engine and rim turn together
    y0[model.m + model.n] = v
    tau = sigma / v
    t = np.linspace(0.0, 4.0 * tau, 81)
    out = CompiledSolver(method=method, rtol=1e-10).solve(model, y0, TorqueInput.constant(0.0),
                                                         t)
    kappa = out.y[:, model.m + model.n + 1] / sigma
    # the speeds stay put (huge inertias), the slip u / sigma rises as 1 - exp(-t v / sigma)
    np.testing.assert_allclose(out.y[:, model.m + model.n], v, rtol=1e-6)
    np.testing.assert_allclose(kappa, s_target * (1.0 - np.exp(-t / tau)), rtol=1e-6,
                               atol=1e-9)


def test_kernel_and_numpy_reference_agree_with_relaxation(car):
    rng = np.random.default_rng(3)
    model = DrivetrainModel.from_vehicle(car.with_nonlinear_elements("tire"), 1)
    assert model.nu == 2 and model.ny == 21
    torque = TorqueInput.constant(100.0)
    steady = steady_state(model, vehicle_speed=5.0)
    for v in (0.0, 0.3, 0.9, 5.0):
        y = steady.y.copy()
        y[model.m + model.n] = v
        y[model.m:model.m + model.n] *= 1.0 + 0.05 * rng.standard_normal(model.n)
        y[model.m + model.n + 1:] = 1e-3 * rng.standard_normal(2)
        fast = model.rhs(0.0, y, torque)
        slow = ReferenceRHS(model, torque)(0.0, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-6)


def test_steady_state_with_relaxation_is_at_rest(car):
    model = DrivetrainModel.from_vehicle(car.with_nonlinear_elements("tire"), 1)
    steady = steady_state(model, vehicle_speed=8.0)
    dy = model.rhs(0.0, steady.y, TorqueInput.constant(steady.torque))
    assert np.max(np.abs(dy)) < 1e-6


def test_car_on_a_20_percent_grade_held_by_its_brakes_does_not_creep(car):
    # the reference car in 1st gear, engine torque zero, brake pads (Jenkins elements, locked)
    # on both rear rims; start at rest with everything unloaded and let it settle for 2 s,
    # then measure the drift of the car over the next 10 s
    theta = math.atan(0.2)
    car = car.with_nonlinear_elements("tire")
    base = DrivetrainModel.from_vehicle(car, 1, grade=theta)
    pad = 2e5  # N*m/rad: pad and caliper compliance at the rim [estimate]
    brakes = [Spring(f"brake_{w}", w, "ground", pad, 2.0 * 0.5 * math.sqrt(pad * 2.0),
                     friction=Friction(capacity=(3000.0,), static_ratio=1.2))
              for w in car.wheel_nodes]
    net = Network([*base.network.elements, *brakes])
    model = DrivetrainModel(net, base.torque_node, base.wheel_nodes, base.tire, base.vehicle,
                            wheel_radius=base.radius, relaxation_length=base.relaxation[0],
                            low_speed_damping=base.relaxation[1], low_speed=base.relaxation[2])
    t = np.linspace(0.0, 12.0, 12001)
    out = CompiledSolver().solve(model, np.zeros(model.ny), TorqueInput.constant(0.0), t)
    assert np.all(out.modes == 0)  # the brakes stay locked
    v = out.y[:, model.m + model.n]
    settled = t >= 2.0
    drift = abs(np.sum(0.5 * (v[settled][1:] + v[settled][:-1]) * np.diff(t[settled])))
    assert drift < 1e-3  # m in 10 s
    # the tires carry the grade: sum F = W sin(theta) (rolling resistance is zero at rest)
    u = out.y[-1, model.m + model.n + 1:model.m + model.n + 3]
    assert np.all(u > 0.0)
    # without relaxation the same car creeps (the instantaneous slip has no static friction)
    slip_model = DrivetrainModel(net, base.torque_node, base.wheel_nodes, base.tire,
                                 base.vehicle, wheel_radius=base.radius)
    out2 = CompiledSolver().solve(slip_model, np.zeros(slip_model.ny),
                                  TorqueInput.constant(0.0), t)
    v2 = out2.y[:, slip_model.m + slip_model.n]
    assert abs(np.sum(0.5 * (v2[settled][1:] + v2[settled][:-1]) * np.diff(t[settled]))) > 1e-2
