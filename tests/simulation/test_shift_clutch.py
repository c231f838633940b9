"""A gear shift through the clutch element (:class:`drivetrain.simulation.shifts.GearShift` with
the vehicle's clutch active): the clutch opens and re-engages slipping along
``GearShift.clutch_engagement()``; no energy is created over the whole shift; the engagement of
the new gear takes no impulse (the reference's gearbox input is massless, the clutch slips); the
jerk of the slipping engagement against the plastic projection."""

from __future__ import annotations

import numpy as np
import pytest

from drivetrain.analysis.drivability import shift_of
from drivetrain.simulation.phases import switch_state
from drivetrain.simulation.shifts import GearShift
from drivetrain.vehicles import load_vehicle

SHIFT = dict(from_gear=1, to_gear=2, vehicle_speed=5.0, torque_after=100.0, rev_match=False)


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


@pytest.fixture(scope="module")
def clutch_shift(car):
    shift = GearShift(**SHIFT, sample_rate=4000.0)
    clutched = car.with_nonlinear_elements("c3")
    return shift, clutched, shift.run(clutched)


def test_clutch_opens_and_reengages_slipping(clutch_shift):
    shift, _, run = clutch_shift
    ds = run.result.dataset
    t = run.result.time
    state = ds["friction_state"].sel(friction_spring="c3").values
    assert ds.attrs["clutch_element"] == 1
    t_c, _ = shift.clutch_engagement()
    t_open, t2 = t_c[2], t_c[3]
    assert np.all(state[t < 0.6] == 2)               # locked while driving and ramping down
    assert np.all(state[(t > t_open) & (t <= t_open + 1e-9)] == 0)  # open at the switch
    assert np.all(state[(t > t_open + 1e-9) & (t <= t2)] == -1)  # out with the gear
    after = state[t > t2]
    assert after[0] == 1 and after[-1] == 2           # slips, then locks for good
    lock = t[t > t2][np.flatnonzero(after == 2)[0]]
    assert np.all(after[t[t > t2] >= lock] == 2)
    # the slip taken by the clutch is the speed difference left by the neutral phase
    energy = np.trapezoid(np.nan_to_num(ds["spring_torque"].sel(spring="c3").values
                                        * ds["slip_speed"].sel(friction_spring="c3").values), t)
    assert energy > 1.0
    # no synchronising impulse: every switch keeps the kinetic energy
    assert all(abs(s.kinetic_lost) < 1e-6 for s in run.switches)
    # ends on 2nd gear's total ratio
    nodes = list(ds["node"].values)
    late = t >= 2.5
    rim = np.mean([ds["node_speed"].values[late, nodes.index(w)].mean() for w in ("j9", "j10")])
    assert ds["engine_speed"].values[late].mean() / rim == pytest.approx(
        load_vehicle("reference-6cyl").total_ratio(2), rel=5e-3)


def test_no_energy_created_over_the_whole_shift(clutch_shift):
    # engine work = energy gained + dampers + tires + road + clutch + switch losses, each
    # computed from its own law with the network of each phase; the clutch's series damper
    # while slipping, d (de/dt)^2, from the ledger (de/dt relaxes at k/d = 4e4 1/s: not from
    # samples). No strain is booked at the lock (the exact element's torque is continuous).
    shift, clutched, run = clutch_shift
    phases, _, _ = shift.phases(clutched)
    ds = run.result.dataset
    t = run.result.time
    phase = ds["phase"].values
    speed = ds["speed"].values
    damper = np.zeros(t.size)
    for k, ph in enumerate(phases):
        sel = phase == k
        model = ph.model
        zdot = speed[sel] @ model.network.twist_map.T
        linear = np.array([s.is_linear for s in model.springs])
        damper[sel] = zdot[:, linear] ** 2 @ model.damping[linear]
        if "c3" in model.network.spring_names:
            j = model.network.spring_names.index("c3")
            locked = ds["friction_state"].sel(friction_spring="c3").values[sel] == 2
            damper[sel] += np.where(locked, model.damping[j] * zdot[:, j] ** 2, 0.0)
    model = phases[0].model
    v = ds["vehicle_speed"].values
    nodes = list(ds["node"].values)
    rim = np.stack([ds["node_speed"].values[:, nodes.index(w)] for w in model.wheel_nodes], 1)
    tire = np.sum(ds["tire_force"].values * (model.radius * rim - v[:, None]), axis=1)
    road = (model.vehicle.drag(v) + model.vehicle.rolling(v) + model.vehicle.climbing()) * v
    work = np.trapezoid(ds["engine_torque"].values * ds["engine_speed"].values, t)
    tc = ds["spring_torque"].sel(spring="c3").values
    slip = ds["slip_speed"].sel(friction_spring="c3").values
    clutch = np.trapezoid(np.nan_to_num(tc * slip), t)
    switches = sum(s.energy_lost for s in run.switches)
    series = ds["series_damper_dissipation"].sel(friction_spring="c3").values
    locked_damper = np.zeros(t.size)
    slipping_share = 0.0
    for k, ph in enumerate(phases):
        sel = phase == k
        if "c3" in ph.model.network.spring_names:
            j = ph.model.network.spring_names.index("c3")
            zdot = speed[sel] @ ph.model.network.twist_map.T
            locked = ds["friction_state"].sel(friction_spring="c3").values[sel] == 2
            locked_damper[sel] = np.where(locked, ph.model.damping[j] * zdot[:, j] ** 2, 0.0)
            slipping_share += series[sel][-1]  # the ledger starts at 0 in each phase
    slipping_share -= np.trapezoid(locked_damper, t)
    energy = ds["energy"].values
    losses = sum(np.trapezoid(p, t) for p in (damper, tire, road))
    balance = work - (energy[-1] - energy[0]) - losses - switches - slipping_share
    # tolerance: the trapezoid at 4 kHz over ~3 kJ of engine work and the integrator's rtol
    # 1e-6; the energy gained never exceeds what the engine put in minus the losses
    assert balance == pytest.approx(clutch, abs=0.05)
    assert balance >= -0.05


def test_new_gear_engages_without_impulse_through_the_clutch(car, clutch_shift):
    # the reference lumps the clutch disc and gearbox input into j3: the gearbox input node is
    # massless, so with the clutch free to slip the new stage constrains no inertia and the
    # switch keeps every speed (the momentum of each inertia); the linear chain's plastic
    # engagement instead removes the speed difference across c3 as an impulse
    shift, clutched, _ = clutch_shift
    phases, _, _ = shift.phases(clutched)
    neutral, gear_b = phases[1].model, phases[2].model
    rng = np.random.default_rng(5)
    y = np.zeros(neutral.ny)
    y[neutral.m:neutral.m + neutral.n] = rng.uniform(10.0, 200.0, neutral.n)
    y_b, sw = switch_state(neutral, gear_b, y)
    np.testing.assert_allclose(y_b[gear_b.m:gear_b.m + gear_b.n],
                               y[neutral.m:neutral.m + neutral.n], rtol=1e-12)
    assert sw.kinetic_lost == pytest.approx(0.0, abs=1e-9 * sw.energy_before)
    lin_phases, _, _ = shift.phases(car)
    _, sw_lin = switch_state(lin_phases[1].model, lin_phases[2].model, y)
    assert sw_lin.kinetic_lost > 1.0


def test_slipping_engagement_has_less_jerk_than_the_plastic_projection(car, clutch_shift):
    _, _, run = clutch_shift
    plastic = GearShift(**SHIFT, sample_rate=4000.0).run(car)
    m_clutch = shift_of(run.result, "c5")
    m_plastic = shift_of(plastic.result, "c5")
    # the projection changes the engine side's speed in an instant: an acceleration step
    assert abs(m_clutch.peak_jerk) < 0.2 * abs(m_plastic.peak_jerk)
    assert m_clutch.shift_time == pytest.approx(m_plastic.shift_time, abs=0.1)
