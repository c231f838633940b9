"""Launch from standstill through the Jenkins clutch (:mod:`drivetrain.simulation.launch`):
the energy bookkeeping of the whole run, the locked end state on the gear ratio, the slip phase of
two rigid inertias through a constant Coulomb torque in closed form, a bit-identical repeat."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.network import Friction, Inertia, Network, Spring
from drivetrain.simulation import DrivetrainModel
from drivetrain.simulation.launch import IdleGovernor, Launch
from drivetrain.vehicles import load_vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


@pytest.fixture(scope="module")
def launch_run(car):
    return Launch(duration=1.5, sample_rate=4000.0).run(car)


def _engine_work(run) -> float:
    """``sum_k T_k int w_e dt`` over each hold interval of the governor (its output is held
    between its calls; the samples at 4 kHz lie on the 1 ms control grid)."""
    t = run.result.time
    we = run.result.dataset["engine_speed"].values
    calls = np.asarray(run.governor.times)
    held = np.asarray(run.governor.torques)
    edges = np.searchsorted(t, np.append(calls, t[-1]) - 1e-12)
    return float(sum(held[k] * np.trapezoid(we[edges[k]:edges[k + 1] + 1],
                                            t[edges[k]:edges[k + 1] + 1])
                     for k in range(calls.size)))


def test_clutch_energy_closes_the_energy_balance(launch_run):
    # E_clutch = int T_c ds/dt dt (the slider's rate) must equal the engine work minus the
    # energy gained minus every other loss, each computed here from its own law: dampers
    # d zdot^2 (linear springs, and the clutch's series damper while locked), tire slip
    # F (r w - v), road load (drag + rolling) v; while slipping the clutch's series damper
    # dissipates d (de/dt)^2 (its share from the ledger: the sampled de/dt is a fast
    # relaxation, k/d = 4.9e4 1/s). No strain is booked at the lock: the exact element's
    # torque is continuous there and its spring keeps its load as stored energy.
    run = launch_run
    ds = run.result.dataset
    model = run.result.model
    t = run.result.time
    zdot = ds["speed"].values @ model.network.twist_map.T
    k = model.network.spring_names.index("c3")
    locked = ds["friction_state"].sel(friction_spring="c3").values == 2
    linear = np.array([s.is_linear for s in model.springs])
    damper = (zdot[:, linear] ** 2 @ model.damping[linear]
              + np.where(locked, model.damping[k] * zdot[:, k] ** 2, 0.0))
    v = ds["vehicle_speed"].values
    nodes = list(ds["node"].values)
    rim = np.stack([ds["node_speed"].values[:, nodes.index(w)] for w in model.wheel_nodes], 1)
    tire = np.sum(ds["tire_force"].values * (model.radius * rim - v[:, None]), axis=1)
    road = (model.vehicle.drag(v) + model.vehicle.rolling(v)) * v
    losses = sum(np.trapezoid(p, t) for p in (damper, tire, road))
    energy = ds["energy"].values
    work = _engine_work(run)
    clutch = run.metrics().clutch_energy
    assert clutch > 1000.0  # J: a real slip phase
    series = ds["series_damper_dissipation"].sel(friction_spring="c3").values
    slipping_share = series[-1] - np.trapezoid(
        np.where(locked, model.damping[k] * zdot[:, k] ** 2, 0.0), t)
    balance = work - (energy[-1] - energy[0]) - losses - slipping_share
    # tolerance: the quadratures change by < 3e-3 J between 1 and 8 kHz sampling (measured);
    # the integrator's rtol 1e-6 on 14 kJ of throughput is 1e-2 J. (The rigid-lock
    # substitution of the former element loaded 0.77 J into the spring at the lock, booked
    # as clutch energy: outside this tolerance.)
    assert balance == pytest.approx(clutch, abs=0.05)


def test_launch_ends_locked_and_driving_on_the_gear_ratio(car):
    run = Launch(duration=3.0).run(car)
    ds = run.result.dataset
    state = ds["friction_state"].sel(friction_spring="c3").values
    t = run.result.time
    t_lock = run.time_to_lock
    assert 0.2 < t_lock < 1.2  # after the engagement starts, before it ends
    assert np.all(state[t >= t_lock] == 2) and np.all(state[t < 0.2] == 0)
    assert np.all(state[(t > 0.21) & (t < t_lock)] == 1)
    # locked: the engine turns with the rims at the total ratio, up to the wind-up of the
    # chain's springs while the drive torque grows over the last 0.5 s (the referred twist
    # rates, 0.22 rad/s of 193 rad/s: 1.2e-3); a slipping clutch would add its slip speed
    late = t >= 2.5
    nodes = list(ds["node"].values)
    rim = np.mean([ds["node_speed"].values[late, nodes.index(w)].mean()
                   for w in car.wheel_nodes])
    assert ds["engine_speed"].values[late].mean() / rim == pytest.approx(car.total_ratio(1),
                                                                        rel=2e-3)
    # and the twist of the clutch spring grows only by its elastic part (torque / stiffness):
    # no slip angle accumulates
    i0, i1 = np.flatnonzero(late)[[0, -1]]
    k = run.result.model.network.spring_names.index("c3")
    c, d = run.result.model.stiffness[k], run.result.model.damping[k]
    zdot = ds["speed"].values[[i0, i1]] @ run.result.model.network.twist_map[k]
    elastic = (run.clutch_torque[i1] - run.clutch_torque[i0] - d * (zdot[1] - zdot[0])) / c
    twist = ds["twist"].sel(spring="c3").values
    assert twist[i1] - twist[i0] == pytest.approx(elastic, rel=1e-6, abs=1e-9)
    # driving: above idle and accelerating
    assert ds["engine_speed"].values[-1] > car.engine.idle_speed
    assert np.mean(ds["acceleration"].values[late]) > 0.5
    # the slip speed reported is zero locked, the clutch torque below the static capacity
    assert np.all(run.slip_speed[state == 2] == 0.0)
    assert np.all(np.abs(run.clutch_torque[state == 2]) <= 1.2 * 600.0)
    metrics = run.metrics()
    assert metrics.slip_end_time == pytest.approx(t_lock - 1e-3, abs=1e-9)
    assert np.isfinite(metrics.judder_amplitude) and metrics.judder_amplitude > 0.0


def _two_inertias(j_e: float, j_v: float, cap: float) -> DrivetrainModel:
    clutch = Spring("k", "e", "v", 1e6, 10.0, friction=Friction(capacity=(cap,),
                                                                 static_ratio=1.2))
    return DrivetrainModel(Network([Inertia("e", j_e), Inertia("v", j_v), clutch]), "e")


@settings(max_examples=12, deadline=None)
@given(j_e=st.floats(0.1, 1.0), j_v=st.floats(0.5, 20.0), cap=st.floats(100.0, 400.0),
       share=st.floats(0.0, 0.8), idle=st.floats(600.0, 1200.0))
def test_slip_phase_of_two_inertias_matches_the_closed_form(j_e, j_v, cap, share, idle):
    # rigid engine and load through a constant Coulomb torque T_c, constant engine torque T_e:
    # dw_slip/dt = -(T_c (1/J_e + 1/J_v) - T_e/J_e), so the slip speed falls linearly from
    # w_idle to 0 in t* = w_idle / rate (T_e = share * T_c J_e/(J_e + J_v) keeps it locked)
    torque = share * cap * j_e / (j_e + j_v)
    rate = cap * (1.0 / j_e + 1.0 / j_v) - torque / j_e
    w0 = idle * math.pi / 30.0
    t_star = w0 / rate
    sample_rate = 2000.0
    launch = Launch(clutch="k", idle_speed=idle, engagement=((0.0, 1e-12), (0.0, 1.0)),
                    capacity=cap, pedal_torque=torque, t_pedal=0.0, pedal_ramp=0.0,
                    governor=False, duration=t_star + 0.05, sample_rate=sample_rate)
    run = launch.run(_two_inertias(j_e, j_v, cap))
    t = run.result.time
    slipping = t < t_star - 1e-9
    expected = w0 - rate * t[slipping]
    # to the integrator's rtol 1e-6 (the engagement's kink at 1e-12 s lies inside the first
    # step, whose first stage sees no capacity: an offset of ~1e-7 w0); the slider's rate
    # dz/dt - de/dt carries the series spring's deflection error amplified by k/d:
    # (k/d) atol_e = (1e6/10) (1e-3 N*m / 1e6) = 1e-4 rad/s
    np.testing.assert_allclose(run.slip_speed[slipping], expected, rtol=1e-6,
                               atol=1e-6 * w0 + 2e-4)
    np.testing.assert_allclose(run.clutch_torque[slipping][1:], cap, rtol=1e-12)
    assert t_star < run.time_to_lock <= t_star + 1.0 / sample_rate + 1e-12
    assert np.all(np.isfinite(run.slip_speed))  # every sample, the last one too
    # the clutch energy in closed form: int T_c (w0 - rate t) dt = T_c w0^2 / (2 rate), to the
    # trapezoid's resolution of the capacity jump in the first sample interval (T_c w0 dt / 2)
    assert run.metrics().clutch_energy == pytest.approx(cap * w0**2 / (2.0 * rate),
                                                        abs=cap * w0 / sample_rate)


def test_repeat_is_bit_identical(car):
    a = Launch(duration=1.0).run(car).result.dataset
    b = Launch(duration=1.0).run(car).result.dataset
    for name in a.data_vars:
        assert np.array_equal(a[name].values, b[name].values), name


def test_governor_gains_from_the_engine_side_inertia(car):
    # J_e s^2 + K_p s + K_i with w_n = 2 pi f_b, zeta: the closed-loop poles are at -zeta w_n
    launch = Launch(bandwidth=2.0, damping_ratio=1.0)
    model = launch.model(car)
    from drivetrain.simulation.launch import engine_side_inertia

    j_e, side = engine_side_inertia(model.network, "c3", car.wheel_nodes[0])
    assert sorted(side) == ["j1", "j2", "j3"]
    assert j_e == pytest.approx(0.02 + 0.12 + 0.2157)
    kp, ki = launch.gains(j_e)
    poles = np.roots([j_e, kp, ki])
    np.testing.assert_allclose(poles.real, -2.0 * math.pi * 2.0, rtol=1e-6)


def test_governor_is_a_minimum_speed_governor_with_anti_windup():
    gov = IdleGovernor(idle_speed=100.0, kp=2.0, ki=10.0, pedal=lambda t: 5.0, lo=-45.0,
                       hi=50.0)
    assert gov(0.0, 120.0) == 5.0  # above idle: the pedal alone
    assert gov(0.1, 90.0) == pytest.approx(5.0 + 20.0)  # integral stays 0 (it was negative)
    assert gov(0.2, 90.0) == pytest.approx(5.0 + 20.0 + 10.0 * 10.0 * 0.1)
    assert gov(0.3, 0.0) == 50.0  # saturated: the integral is frozen
    frozen = gov.integral
    assert gov(0.4, 0.0) == 50.0 and gov.integral == frozen


def test_bad_input(car):
    with pytest.raises(ParameterError, match="engagement"):
        Launch(engagement=((0.0, 1.0), (0.0, 1.5))).model(car)
    with pytest.raises(ParameterError, match="clutch"):
        Launch(clutch="c4").model(car)
    with pytest.raises(ParameterError, match="idle_speed"):
        Launch(clutch="k").run(_two_inertias(0.3, 1.0, 100.0))
    with pytest.raises(ParameterError, match="drag_torque"):
        Launch(drag_torque=500.0).model(car)
