"""The harmonic solution against a time integration: the simplified chain with modal damping,
driven by a sinusoidal torque, integrated (scipy Radau) until steady; the amplitude of the last
periods agrees with the forced response within 1 %."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from drivetrain.response import chain_system, forced_response
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")


@pytest.mark.slow
@pytest.mark.parametrize("rpm", [690.0, 1000.0])
def test_modal_chain_against_time_integration(rpm):
    order, amp, zeta = 1.5, 100.0, 0.05
    system = chain_system(CAR, 5, f"zeta={zeta}")
    m, c, d, f = system.mass, system.stiffness, system.damping_matrix, system.force
    n = m.shape[0]
    minv = np.linalg.inv(m)
    w = order * rpm * math.pi / 30
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ c, -minv @ d]])
    b = np.concatenate([np.zeros(n), minv @ f])

    def rhs(t, y):
        return a @ y + b * amp * math.sin(w * t)

    # the slowest mode decays as exp(-zeta w_1 t): after 4 s by exp(-10)
    period = 2 * math.pi / w
    t_end = 4.0
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(2 * n), method="Radau", jac=lambda t, y: a,
                    rtol=1e-7, atol=1e-10, dense_output=True)
    assert sol.success
    t = np.linspace(t_end - 3 * period, t_end, 3001)
    q = sol.sol(t)[:n]
    twist = system.network.twist_map @ q
    torque = system.network.stiffness[:, None] * twist
    time_amp = 0.5 * (torque.max(axis=1) - torque.min(axis=1))
    res = forced_response(CAR, 5, orders=[order], excitation=amp, damping=f"zeta={zeta}",
                          rpm=[rpm], refine=False)
    freq_amp = res.dataset["torque_amplitude"].isel(gear=0, order=0, rpm=0).values
    np.testing.assert_allclose(time_amp, freq_amp, rtol=0.01)


@pytest.mark.parametrize("rpm, mean", [(1000.0, 150.0), (2000.0, 100.0)])
def test_linearised_full_model_against_steady_periodic(rpm, mean):
    """The full non-linear model (tires, vehicle) integrated in time with a small sinusoidal
    torque on the mean: every shaft's half peak-to-peak agrees with the linearised forced
    response within 2 %."""
    from drivetrain.simulation import SteadyPeriodic, TorqueInput, simulate

    omega = rpm * math.pi / 30
    torque = TorqueInput.harmonic(mean, omega, {1.5: 5.0})
    sim = simulate(CAR, SteadyPeriodic(gear=5, engine_speed=omega, torque=torque,
                                       duration=4.0, settle=3.0))
    time_amp = sim.amplitude().values
    res = forced_response(CAR, 5, orders=[1.5], excitation=5.0, rpm=[rpm],
                          boundary="linearised", operating_torque=mean, refine=False)
    freq_amp = res.dataset["torque_amplitude"].isel(gear=0, order=0, rpm=0).values
    np.testing.assert_allclose(freq_amp, time_amp, rtol=0.02)
