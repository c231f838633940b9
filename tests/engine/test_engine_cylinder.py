"""Cylinder and crank drive: slider-crank kinematics and torque identities, firing-order
cancellation of inertia harmonics, motored adiabatic compression against the exact isentropic
end state with variable cp, energy bookkeeping, cycle work = integral of p dV, Wiebe integrals,
Woschni kernel vs numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.optimize import brentq

from drivetrain.engine import _kernels as K
from drivetrain.engine.assembly import build_layout
from drivetrain.engine.combustion import Wiebe
from drivetrain.engine.crank_drive import firing_offsets
from drivetrain.engine.heat_transfer import (
    motored_pressure,
    woschni_coefficient,
    woschni_constants,
    woschni_velocity,
)
from drivetrain.engine.parameters import load_parameters

PAR = load_parameters("six-cylinder")
CRANK = PAR.crank
GAS = PAR.gas


def test_volume_at_dead_centres():
    assert float(CRANK.volume(0.0)) == pytest.approx(CRANK.clearance_volume, rel=1e-14)
    assert float(CRANK.volume(np.pi)) == pytest.approx(CRANK.clearance_volume
                                                       + CRANK.displacement, rel=1e-14)
    # N55B30 displacement 2979 cm^3 (research note §3)
    assert 6 * CRANK.displacement == pytest.approx(2.979e-3, rel=1e-3)
    assert (CRANK.displacement + CRANK.clearance_volume) / CRANK.clearance_volume == \
        pytest.approx(10.2, rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(theta=st.floats(-2 * np.pi, 2 * np.pi))
def test_kinematic_derivatives_and_kernel(theta):
    h = 1e-5
    s = CRANK.piston_position
    assert float(CRANK.ds_dtheta(theta)) == pytest.approx(
        (float(s(theta + h)) - float(s(theta - h))) / (2 * h), rel=1e-6, abs=1e-9)
    assert float(CRANK.d2s_dtheta2(theta)) == pytest.approx(
        (float(CRANK.ds_dtheta(theta + h)) - float(CRANK.ds_dtheta(theta - h))) / (2 * h),
        rel=1e-6, abs=1e-8)
    ks, kds, kd2s = K.crank_kinematics(theta, CRANK.crank_radius, CRANK.rod_length)
    assert ks == pytest.approx(float(s(theta)), rel=1e-12, abs=1e-15)
    assert kds == pytest.approx(float(CRANK.ds_dtheta(theta)), rel=1e-12, abs=1e-15)
    assert kd2s == pytest.approx(float(CRANK.d2s_dtheta2(theta)), rel=1e-10, abs=1e-13)


@settings(max_examples=50, deadline=None)
@given(theta=st.floats(-np.pi, np.pi), p=st.floats(0.2e5, 120e5))
def test_rod_lever_form_equals_virtual_work_form(theta, p):
    # F r sin(theta + beta) / cos(beta)  ==  F ds/dtheta  == (p - p_cc) dV/dtheta
    lever = float(CRANK.gas_torque(theta, p, 1e5))
    virtual = (p - 1e5) * float(CRANK.dvolume_dtheta(theta))
    assert lever == pytest.approx(virtual, rel=1e-10, abs=1e-8)


def _harmonics(values, revolutions):
    spec = np.fft.rfft(values) / values.size * 2
    return np.abs(spec), np.arange(spec.size) / revolutions


@pytest.mark.parametrize("order, surviving", [((1, 5, 3, 6, 2, 4), 3), ((1, 3, 2), 3)])
def test_oscillating_mass_orders_cancel_by_firing_order(order, surviving):
    n = len(order)
    offsets = firing_offsets(order, n)
    theta = np.linspace(0, 4 * np.pi, 4096, endpoint=False)
    omega = 2000 * np.pi / 30
    total = sum(CRANK.inertia_torque(theta - off, omega) for off in offsets)
    single = CRANK.inertia_torque(theta, omega)
    amp_total, orders = _harmonics(total, 2.0)
    amp_single, _ = _harmonics(single, 2.0)
    assert abs(np.mean(single)) < 1e-9 * np.max(np.abs(single))  # no mean work at constant speed
    for o in (0.5, 1.0, 1.5, 2.0, 2.5):
        assert amp_total[np.isclose(orders, o)][0] < 1e-9 * amp_single.max()
    assert amp_single[np.isclose(orders, 2.0)][0] > 0.3 * amp_single.max()
    assert amp_total[np.isclose(orders, surviving)][0] > 1e-3 * amp_single.max()


def test_firing_offsets_of_the_inline_six():
    off = np.degrees(firing_offsets((1, 5, 3, 6, 2, 4), 6))
    np.testing.assert_allclose(off, [0, 480, 240, 600, 120, 360])


# ------------------------------------------------------------------------------------------------
# closed cylinder with the engine's Heun step
# ------------------------------------------------------------------------------------------------

LAYOUT = build_layout(PAR)


def closed_cylinder(theta0, theta1, steps, *, b0=0.0, t0=300.0, p0=1e5, fuel=0.0, soc=-15.0,
                    heat=False, rpm=2000.0):
    v0 = float(CRANK.volume(theta0))
    m = p0 * v0 / (float(GAS.gas_constant(b0)) * t0)
    out = np.zeros((steps + 1, 5))
    work, q, qw = K.run_closed_cylinder(m, b0, t0, theta0, theta1, rpm * np.pi / 30, steps,
                                        LAYOUT.cylinder, LAYOUT.gas, soc, fuel, heat, p0, v0, t0,
                                        out)
    return out, work, q, qw, m


def isentropic_end_temperature(t1, v1, v2, b):
    """s0(T2) - s0(T1) = R ln(p2/p1) with p2/p1 = (V1/V2)(T2/T1), solved with brentq."""
    r = float(GAS.gas_constant(b))

    def residual(t2):
        return float(GAS.s0(t2, b) - GAS.s0(t1, b)) - r * math.log(v1 * t2 / (v2 * t1))
    return brentq(residual, t1, 4 * t1, xtol=1e-12)


@pytest.mark.parametrize("b0", [0.0, 0.6])
def test_motored_adiabatic_compression_is_isentropic_with_variable_cp(b0):
    exact = isentropic_end_temperature(300.0, float(CRANK.volume(-np.pi)),
                                       float(CRANK.volume(0.0)), b0)
    assert exact > 680.0  # variable cp: below the constant-gamma value 300 * 10.2^0.4 = 753 K
    errors = []
    for steps in (90, 180, 360):
        out, work, _, _, m = closed_cylinder(-np.pi, 0.0, steps, b0=b0)
        errors.append(abs(out[-1, 3] - exact))
        # first law of the closed adiabatic system: dU = -p dV, exactly in the bookkeeping
        assert out[-1, 4] - out[0, 4] == pytest.approx(-work, rel=1e-12)
    assert errors[-1] / exact < 2e-5
    assert errors[0] / errors[1] == pytest.approx(4.0, rel=0.15)  # Heun: second order
    assert errors[1] / errors[2] == pytest.approx(4.0, rel=0.15)


def test_closed_cycle_energy_bookkeeping_and_work_integral():
    out, work, q, qw, m = closed_cylinder(-np.pi, np.pi, 1440, b0=0.05, t0=330.0, p0=1.4e5,
                                          fuel=4.0e-5, soc=-15.0, heat=True)
    # U_end - U_start = Q_combustion - W - Q_wall (paper eq. (1)) to round-off
    assert out[-1, 4] - out[0, 4] == pytest.approx(q - work - qw, rel=1e-12, abs=1e-9)
    assert q == pytest.approx(4.0e-5 * GAS.lower_heating_value, rel=1e-12)
    assert 0.02 * q < qw < 0.3 * q  # Woschni takes a plausible share
    # cycle work equals the trapezoid of p dV of the recorded trace
    p, v = out[:, 2], out[:, 1]
    trapezoid = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)))
    assert work == pytest.approx(trapezoid, rel=2e-5)
    assert 0.25 * q < work < 0.5 * q  # indicated efficiency of an SI high-pressure cycle


def test_closed_cylinder_wall_heat_is_woschni_with_the_engine_switch():
    # the harness' wall heat against a trapezoid of the numpy Woschni coefficient on its own
    # recorded trace, phases from the reference switch (combustion term from SOC to EVO)
    soc, rpm, steps = -15.0, 2000.0, 1440
    out, _, _, qw, _ = closed_cylinder(-np.pi, np.pi, steps, b0=0.05, t0=330.0, p0=1.4e5,
                                       fuel=4.0e-5, soc=soc, heat=True, rpm=rpm)
    wh, omega = PAR.wall_heat, rpm * np.pi / 30
    dt = 2 * np.pi / steps / omega
    p_ref, v_ref, t_ref = 1.4e5, out[0, 1], 330.0
    evo_after_soc = (PAR.exhaust_valves.opens - soc) % 720.0
    h = np.empty(steps + 1)
    for i, (theta, v, p, t, _) in enumerate(out):
        c1, c2 = woschni_constants(False, (np.degrees(theta) - soc) % 720.0, evo_after_soc)
        p_mot = float(motored_pressure(p_ref, v_ref, v, wh.polytropic_exponent)) if c2 else p
        w = woschni_velocity(CRANK.stroke * omega / np.pi, c1, c2, CRANK.displacement, t_ref,
                             p_ref, v_ref, p, p_mot)
        h[i] = wh.multiplier * float(woschni_coefficient(CRANK.bore, p, t, w))
    ap = CRANK.piston_area
    s_pos = (out[:, 1] - CRANK.clearance_volume) / ap
    area_t = (wh.head_area_factor * ap * (out[:, 3] - wh.head_temperature)
              + wh.piston_area_factor * ap * (out[:, 3] - wh.piston_temperature)
              + np.pi * CRANK.bore * (s_pos + CRANK.clearance_volume / ap)
              * (out[:, 3] - wh.liner_temperature))
    # Heun: coefficient frozen at the step start, trapezoid of the two end states
    trapezoid = float(np.sum(0.5 * dt * h[:-1] * (area_t[:-1] + area_t[1:])))
    assert qw == pytest.approx(trapezoid, rel=1e-3)


@pytest.mark.parametrize("valve_open", [False, True])
def test_woschni_switch_kernel_equals_reference(valve_open):
    for psi in np.linspace(0.0, 719.9, 73):
        for evo in (120.0, 145.0, 160.0):
            assert K.woschni_constants(valve_open, psi, evo) == woschni_constants(valve_open, psi,
                                                                                 evo)


def test_wiebe_burned_fraction_is_the_integral_of_the_rate():
    wiebe = Wiebe(start=-15.0, duration=55.0, a=6.908, m=2.0)
    for phi in (-10.0, 0.0, 12.0, 40.0):
        integral, _ = quad(lambda x: float(wiebe.burn_rate(x)), -15.0, phi, epsabs=1e-13)
        assert integral == pytest.approx(float(wiebe.burned_fraction(phi)), abs=1e-10)
    total, _ = quad(lambda x: float(wiebe.burn_rate(x)), -15.0, 40.0, epsabs=1e-13)
    assert total == pytest.approx(1.0, abs=1e-10)
    # unnormalised: a = 6.908 burns 99.9 % within the duration (research note §2)
    assert 1.0 - math.exp(-6.908) == pytest.approx(0.999, abs=1e-5)
    # 50 % point in closed form
    xi50 = (-math.log(1 - 0.5 * (1 - math.exp(-6.908))) / 6.908) ** (1 / 3)
    assert float(wiebe.burned_fraction(-15.0 + 55.0 * xi50)) == pytest.approx(0.5, abs=1e-12)
    for phi in np.linspace(-20, 45, 27):
        assert K.wiebe_fraction(phi + 15.0, 55.0, 6.908, 2.0) == pytest.approx(
            float(wiebe.burned_fraction(phi)), abs=1e-14)


@settings(max_examples=50, deadline=None)
@given(p=st.floats(0.5e5, 100e5), t=st.floats(300.0, 2800.0), c2=st.sampled_from([0.0, 3.24e-3]),
       speed=st.floats(2.0, 20.0))
def test_woschni_kernel_equals_numpy(p, t, c2, speed):
    vd = CRANK.displacement
    p_ref, v_ref, t_ref = 1.3e5, 5e-4, 330.0
    p_mot = 0.8 * p
    w = float(woschni_velocity(speed, 2.28, c2, vd, t_ref, p_ref, v_ref, p, p_mot))
    ref = float(woschni_coefficient(CRANK.bore, p, t, w))
    got = K.woschni_h(CRANK.bore, p, t, speed, 2.28, c2, vd, t_ref, p_ref, v_ref, p_mot)
    assert got == pytest.approx(ref, rel=1e-12)


def test_woschni_plausible_magnitude():
    # Heywood (1988), ch. 12: instantaneous coefficients of order 100-1000s W/(m^2 K), highest
    # near peak pressure. Full-load combustion state of this engine: about 80 bar, 2500 K.
    w = float(woschni_velocity(6.0, 2.28, 3.24e-3, CRANK.displacement, 330.0, 1.5e5, 5.4e-4,
                               80e5, 40e5))
    h = float(woschni_coefficient(CRANK.bore, 80e5, 2500.0, w))
    assert 1000.0 < h < 6000.0
    h_intake = float(woschni_coefficient(CRANK.bore, 1e5, 320.0,
                                         float(woschni_velocity(6.0, 6.18, 0.0, 1, 1, 1, 1,
                                                                1e5, 1e5))))
    assert 100.0 < h_intake < 600.0
