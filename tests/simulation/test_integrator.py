"""The compiled DOPRI5 against scipy, its error control, knots, determinism and callables."""

from __future__ import annotations

import numpy as np
import pytest

from drivetrain.simulation import (
    CompiledSolver,
    DrivetrainModel,
    ScipySolver,
    TipIn,
    TorqueInput,
    simulate,
)


@pytest.fixture(scope="module")
def short_tip(vehicle):
    return TipIn(gear=1, vehicle_speed=5.0, torque=150.0, t_tip=0.1, duration=0.4,
                 sample_rate=2000.0)


@pytest.fixture(scope="module")
def reference(vehicle, short_tip):
    """A tight scipy DOP853 run on the numpy right-hand side."""
    return simulate(vehicle, short_tip, ScipySolver(method="DOP853", rtol=1e-11,
                                                    atol_torque=1e-8, atol_speed=1e-11))


def _error(a, b) -> float:
    """Largest deviation of the speeds [rad/s]."""
    return float(np.max(np.abs(a["speed"].values - b["speed"].values)))


@pytest.mark.parametrize("method", ["rk43", "dopri5"])
def test_agrees_with_scipy_and_the_error_follows_the_tolerance(vehicle, short_tip, reference,
                                                               method):
    errors = []
    for rtol in (1e-5, 1e-7, 1e-9):
        res = simulate(vehicle, short_tip, CompiledSolver(rtol=rtol, atol_torque=rtol * 1e3,
                                                          atol_speed=rtol, method=method))
        errors.append(_error(res, reference))
    speed_scale = float(np.max(np.abs(reference["speed"].values)))
    assert errors[0] < 1e-3 * speed_scale
    assert errors[2] < 1e-7 * speed_scale
    assert errors[0] > errors[1] > errors[2]


def test_same_input_gives_bitwise_the_same_output(vehicle, short_tip):
    a = simulate(vehicle, short_tip)
    b = simulate(vehicle, short_tip)
    for name in a.variables:
        assert np.array_equal(a[name].values, b[name].values), name


def test_fast_periodic_table_steps_end_on_knots(vehicle):
    """A 1-degree crank-angle table at 2000 rpm (knots every 83 us): the steps may not jump
    over the knots, so the run takes at least one step per knot and matches scipy with the
    maximum step set to the knot spacing."""
    omega = 2000 * np.pi / 30
    torque = TorqueInput.harmonic(60.0, omega, {3.0: 40.0, 1.5: 15.0})
    model = DrivetrainModel.from_vehicle(vehicle, 3)
    from drivetrain.simulation.initial import steady_state

    steady = steady_state(model, engine_speed=omega, torque=60.0)
    t = np.linspace(0.0, 0.02, 41)
    out = CompiledSolver(rtol=1e-8, atol_torque=1e-5, atol_speed=1e-8).solve(
        steady.model, steady.y, torque, t)
    spacing = torque.fastest_spacing()
    assert out.stats["n_steps"] >= int(0.02 / spacing) - 1
    ref = ScipySolver(method="DOP853", rtol=1e-10, atol_torque=1e-7, atol_speed=1e-10,
                      h_max=spacing / 2).solve(steady.model, steady.y, torque, t)
    m = steady.model.m
    c = steady.model.stiffness
    assert np.max(np.abs(c * (out.y[:, :m] - ref.y[:, :m]))) < 1e-3  # spring torques, N*m
    speeds = np.max(np.abs(ref.y[:, m:]))
    assert np.max(np.abs(out.y[:, m:] - ref.y[:, m:])) < 1e-7 * speeds  # 10 x rtol


@pytest.mark.slow
def test_callable_torque_is_coupled_consistently(vehicle):
    """T(t, omega) with a speed-dependent part: the compiled co-simulation agrees with scipy,
    which evaluates the callable exactly at every stage."""

    def torque(t: float, omega: float) -> float:
        return 40.0 + (120.0 if t > 0.05 else 0.0) - 0.2 * (omega - 150.0)

    tip = TipIn(gear=2, vehicle_speed=8.0, torque=TorqueInput.from_callable(torque),
                t_tip=0.05, duration=0.25, sample_rate=2000.0)
    fast = simulate(vehicle, tip, CompiledSolver(coupling_step=2e-5))
    exact = simulate(vehicle, tip, ScipySolver(method="DOP853", rtol=1e-9, atol_torque=1e-6,
                                               atol_speed=1e-9, h_max=1e-4))
    # both start in the same steady state, then agree to the coupling error
    assert fast["engine_torque"].values[0] == pytest.approx(exact["engine_torque"].values[0])
    assert np.max(np.abs(fast["acceleration"].values - exact["acceleration"].values)) < 2e-2
