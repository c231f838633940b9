"""Jenkins friction elements (a spring in series with a Coulomb slider: clutch, brake; or in
parallel with a torque-angle curve: DMF arc springs), against closed forms: the stick-slip
cycle of a mass pulled through a spring (Wangen, *Physical Principles of Sedimentary Basin
Analysis*, §8.4), exact transmission when locked, the Jenkins hysteresis loop area
``4 T_f (A - T_f / k_f)`` (Pust, Pesek, Radolfova, Eng. Mech. 18 (2011) 203) and the static
characteristic."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.network import Friction, Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel
from drivetrain.simulation.reference import ReferenceRHS
from drivetrain.simulation.result import SimulationResult
from drivetrain.simulation.torque import TorqueInput

METHODS = ("rk43", "dopri5")


def _tight(method: str, **kw) -> CompiledSolver:
    return CompiledSolver(method=method, rtol=1e-10, atol_torque=1e-9, atol_speed=1e-10, **kw)


def _wangen(k_f: float = 1e7):
    """Mass m = 1 on a spring k = 100 whose far end ``drive`` moves at V = 0.05; the mass
    rubs on ground through a very stiff friction element (Fs = 10, Fk = 8; its locked compliance
    damped at zeta = 0.5 so that it does not ring). The driven end is a
    heavy inertia (1e9) moving at V: its speed stays V to 1e-9."""
    net = Network([Inertia("mass", 1.0), Inertia("drive", 1e9),
                   Spring("pull", "drive", "mass", 100.0),
                   Spring("rub", "mass", "ground", k_f, math.sqrt(k_f),
                          friction=Friction(capacity=(8.0,), static_ratio=10.0 / 8.0))])
    return DrivetrainModel(net, "drive")


@pytest.mark.parametrize("method", METHODS)
def test_stick_slip_phases_match_the_closed_form(method):
    k, m, v, fs, fk = 100.0, 1.0, 0.05, 10.0, 8.0
    om = math.sqrt(k / m)
    t_slip = 2.0 / om * (math.pi - math.atan(om * (fs - fk) / (k * v)))
    t_stick = 2.0 * (fs - fk) / (k * v)
    assert t_slip == pytest.approx(0.36315, abs=1e-5) and t_stick == pytest.approx(0.8)
    k_f = 1e7
    model = _wangen(k_f)
    # start stuck with the spring at the static capacity minus a little: first slip at
    # t0 = (Fs - F(0)) / (k V). While stuck the locked compliance is in series with the pull
    # spring: the force rises at V k k_f / (k + k_f). The exact element sticks carrying Fk
    # (its torque is continuous through the lock), then settles on the pull force
    # F_0 = 2 Fk - Fs: the mass x = s + F / k_f with F = k (X_d - x) gives the next breakaway
    # after t_stick = ((Fs - F_0) + k (Fs - Fk) / k_f) / (k V) (8e-6 - 4e-6 s beyond the rigid
    # contact's 0.8 s).
    f_0 = 2 * fk - fs
    t_stick = ((fs - f_0) + k * (fs - fk) / k_f) / (k * v)
    f0 = 9.0
    y0 = model.state(twist={"pull": f0 / k, "rub": f0 / k_f}, speed={"drive": v},
                     slider={"rub": 0.0})  # the stuck friction spring carries F(0)
    t1 = (fs - f0) / (k * v) * (k + k_f) / k_f
    starts = t1 + np.arange(3) * (t_slip + t_stick)
    t_eval = np.sort(np.concatenate([[0.0], starts - 3e-6, starts + 3e-6,
                                     starts + t_slip - 3e-6, starts + t_slip + 3e-6]))
    out = _tight(method).solve(model, y0, TorqueInput.constant(0.0), t_eval)
    stuck = out.modes[:, 0] == 0
    expected = np.array([True] + [True, False, False, True] * 3)
    np.testing.assert_array_equal(stuck, expected)
    # the spring force swings from Fs to 2 Fk - Fs
    pull = k * out.y[:, model.network.spring_names.index("pull")]
    at_stick = pull[4::4]
    np.testing.assert_allclose(at_stick, 2 * fk - fs, atol=2e-4)


@pytest.mark.parametrize("method", METHODS)
def test_a_locked_clutch_transmits_a_torque_below_capacity_exactly(method):
    # engine inertia, clutch (locked compliance 20 kN*m/rad), a load inertia on a shaft to
    # ground; the static torque 100 N*m < 150 N*m capacity: locked, the clutch carries 100.
    net = Network([Inertia("e", 0.2), Inertia("g", 0.1),
                   Spring("clutch", "e", "g", 2e4, 5.0,
                          friction=Friction(capacity=(150.0,), static_ratio=1.2)),
                   Spring("shaft", "g", "ground", 5e3, 10.0)])
    model = DrivetrainModel(net, "e")
    from drivetrain.simulation.initial import steady_state

    y0 = steady_state(model, torque=100.0).y
    t = np.linspace(0.0, 0.5, 501)
    solver = _tight(method)
    out = solver.solve(model, y0, TorqueInput.constant(100.0), t)
    res = SimulationResult.from_solution(model, out.t, out.y, TorqueInput.constant(100.0), {},
                                         modes=out.modes)
    np.testing.assert_allclose(res.spring_torque("clutch"), 100.0, rtol=1e-9)
    assert np.all(res["friction_state"].values == 2)
    # above capacity: it slips and transmits the kinetic capacity
    t2 = np.linspace(0.0, 0.2, 201)
    over = TorqueInput.step(0.05, 100.0, 400.0, 0.01)
    out2 = solver.solve(model, y0, over, t2)
    res2 = SimulationResult.from_solution(model, out2.t, out2.y, over, {}, modes=out2.modes)
    slipping = res2["friction_state"].values[:, 0] == 1
    assert slipping[-50:].all()
    np.testing.assert_allclose(res2.spring_torque("clutch")[slipping], 150.0, rtol=1e-12)
    assert np.all(res2["slip_speed"].values[slipping, 0] > 0.0)


def test_open_clutch_is_reported_open_and_transmits_nothing():
    net = Network([Inertia("e", 0.2), Inertia("g", 0.1),
                   Spring("clutch", "e", "g", 2e4, 5.0,
                          friction=Friction(capacity=(0.0, 0.0, 200.0), times=(0.0, 0.1, 0.3),
                                            static_ratio=1.2)),
                   Spring("shaft", "g", "ground", 5e3, 10.0)])
    model = DrivetrainModel(net, "e")
    y0 = np.zeros(model.ny)
    y0[model.m] = 50.0  # engine spinning
    t = np.linspace(0.0, 0.6, 601)
    torque = TorqueInput.constant(0.0)
    out = CompiledSolver().solve(model, y0, torque, t)
    res = SimulationResult.from_solution(model, out.t, out.y, torque, {}, modes=out.modes)
    state = res["friction_state"].values[:, 0]
    assert np.all(state[t < 0.1] == 0)
    np.testing.assert_array_equal(res.spring_torque("clutch")[t < 0.1], 0.0)
    assert np.all(state[(t > 0.11) & (t < 0.15)] == 1)
    assert state[-1] == 2  # engaged: the engine and the load turn together
    # momentum: the torque impulse through the clutch equals the engine's loss of momentum
    dt = t[1] - t[0]
    impulse = np.sum(0.5 * (res.spring_torque("clutch")[1:] + res.spring_torque("clutch")[:-1]))
    assert 0.2 * (50.0 - out.y[-1, model.m]) == pytest.approx(impulse * dt, rel=2e-3)


def _dmf(t_f: float = 20.0, k_f: float = 4000.0, kappa: float = 0.0):
    angle = (-0.6, -0.5, -0.2, 0.0, 0.2, 0.5, 0.6)
    torque = (-2000.0, -480.0, -168.88, 0.0, 168.88, 480.0, 2000.0)
    net = Network([Inertia("p", 0.1), Inertia("s", 0.2),
                   Spring("c2", "p", "s", 844.4, 0.0, curve_angle=angle, curve_torque=torque,
                          friction=Friction(capacity=(t_f,), series=False, stiffness=k_f,
                                            kappa=kappa, speed_node="p")),
                   Spring("drive", "s", "ground", 1e3)])
    return DrivetrainModel(net, "p"), angle, torque


def test_the_static_characteristic_is_reproduced_point_by_point():
    model, angle, torque = _dmf(t_f=0.0)
    tt = TorqueInput.constant(0.0)
    for z, tq in zip(angle, torque, strict=True):
        for dz in (0.0, 0.003):
            # the curve is linear between points: the torque at z + dz by hand
            i = min(angle.index(z), len(angle) - 2)
            slope = (torque[i + 1] - torque[i]) / (angle[i + 1] - angle[i])
            y = np.zeros(model.ny)
            y[0] = z + dz
            modes = model.start_modes(y)  # the stage of the twist
            modes[0] = 1  # slipping, zero capacity: no friction
            dy = model.rhs(0.0, y, tt, modes)
            # M dw = -G^T tau: the primary node alone carries -tau
            assert -dy[model.m] * 0.1 == pytest.approx(tq + slope * dz, rel=1e-12, abs=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_hysteresis_loop_area_equals_the_jenkins_friction_work(method):
    # the DMF element on a bench: its primary side turned with the imposed angle
    # A sin(2 pi f t) (a prescribed-motion driver), the secondary held. The loop of the
    # element torque over the twist encloses the friction work 4 T_f (A - T_f / k_f) (the
    # curve is conservative); the driver's work per period is that area.
    from drivetrain.simulation.driver import PrescribedMotion

    t_f, k_f, c, a, f = 20.0, 4000.0, 844.4, 0.05, 0.5
    angle = (-0.6, 0.6)
    net = Network([Inertia("x", 1.0), Spring("s", "x", "ground", 100.0), Inertia("d", 1.0),
                   Spring("c2", "d", "ground", c, 0.0, curve_angle=angle,
                          curve_torque=(-c * 0.6, c * 0.6),
                          friction=Friction(capacity=(t_f,), series=False, stiffness=k_f))])
    model = DrivetrainModel(net, "x", driver=PrescribedMotion.sinusoid("d", a, f,
                                                                      points=20001))
    period = 1.0 / f
    t = np.linspace(0.0, 2 * period, 40001)
    out = _tight(method).solve(model, model.state(), TorqueInput.constant(0.0), t)
    res = SimulationResult.from_output(model, out, TorqueInput.constant(0.0))
    k = model.network.spring_names.index("c2")
    z = out.y[:, k]
    e = out.y[:, model.state_names.index("deflection_c2")]
    fm = out.modes[:, 0]
    tau_f = np.where(fm == 0, k_f * e, fm * t_f)
    # the element torque minus the curve is the friction branch; the driver reacts it
    np.testing.assert_allclose(res.spring_torque("c2") - c * z, tau_f, atol=1e-6)
    np.testing.assert_allclose(res["driver_reaction"].values, res.spring_torque("c2"),
                               rtol=1e-12, atol=1e-12)
    assert set(np.unique(fm)) == {-1, 0, 1}
    work = res["input_work"].values
    area = 4 * t_f * (a - t_f / k_f)
    assert work[-1] - work[20000] == pytest.approx(area, rel=1e-6)
    # the same from the sampled loop (trapezoid over 20000 samples per period)
    second = t >= period
    zz, tf = z[second], tau_f[second]
    assert abs(np.sum(0.5 * (tf[1:] + tf[:-1]) * np.diff(zz))) == pytest.approx(area, rel=1e-4)


def test_centrifugal_friction_grows_with_the_primary_speed_squared():
    model, *_ = _dmf(t_f=20.0, kappa=1e-3)
    y = np.zeros(model.ny)
    y[model.m] = 300.0  # primary speed
    from drivetrain.simulation import _kernels

    ip, fp = model.packed
    assert _kernels.capacity(0, 0.0, y, ip, fp) == pytest.approx(20.0 + 1e-3 * 300.0**2)


def test_kernel_and_numpy_reference_agree_for_friction_elements():
    rng = np.random.default_rng(7)
    model, *_ = _dmf(t_f=20.0, kappa=1e-4)
    net = Network([*model.network.elements, Inertia("q", 0.3),
                   Spring("clutch", "s", "q", 2e4, 3.0,
                          friction=Friction(capacity=(0.0, 300.0), times=(0.0, 1.0),
                                            static_ratio=1.3))])
    model = DrivetrainModel(net, "p")
    torque = TorqueInput.constant(50.0)
    for _ in range(30):
        y = rng.standard_normal(model.ny) * np.r_[[0.3] * model.m, [50.0] * model.n, [0.0],
                                                   [1e-3] * model.n_fric, [1.0] * model.n_led]
        # friction modes -1, 0, 1; the curve's stage any of its 6 segments
        modes = np.r_[rng.integers(-1, 2, model.n_fric), rng.integers(0, 6, model.n_curve)]
        t = float(rng.uniform(0.0, 1.5))
        fast = model.rhs(t, y, torque, modes)
        slow = ReferenceRHS(model, torque, modes)(t, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-9)


def test_strain_energy_of_the_curve_is_its_integral():
    from scipy.integrate import quad

    model, angle, torque = _dmf(t_f=0.0)
    c2 = model.springs[0]

    def curve(x: float) -> float:  # the curve with its end slopes, by hand
        a, t = angle, torque
        if x < a[0]:
            return t[0] + (x - a[0]) * (t[1] - t[0]) / (a[1] - a[0])
        if x > a[-1]:
            return t[-1] + (x - a[-1]) * (t[-1] - t[-2]) / (a[-1] - a[-2])
        return float(np.interp(x, a, t))

    for z in (-0.7, -0.3, 0.1, 0.55, 0.8):
        y = np.zeros(model.ny)
        y[0] = z
        pts = [p for p in angle if min(0.0, z) < p < max(0.0, z)]
        expected = quad(curve, 0.0, z, points=pts or None)[0]
        assert model.nonlinear_strain_energy(y) == pytest.approx(expected, rel=1e-12)
    assert c2.curve_angle == angle
