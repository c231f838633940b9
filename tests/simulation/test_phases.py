"""Phased simulation and the gear shift: the plastic projection against the hand formula of a
geared impact, momentum and energy bookkeeping over random networks, the reference 1st -> 2nd
shift, bit-identical repeats, the tip-out load reversal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.analysis.drivability import clunk_of, shift_of
from drivetrain.errors import ParameterError
from drivetrain.network import Gear, Inertia, Network, Spring
from drivetrain.simulation import simulate
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.phases import project_speeds, switch_state
from drivetrain.simulation.shifts import GearShift, TipOut, neutral_network
from drivetrain.vehicles import load_vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


# -- the projection -----------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(j1=st.floats(0.01, 5.0), j2=st.floats(0.01, 5.0), ratio=st.floats(0.2, 8.0),
       w1=st.floats(-300.0, 300.0), w2=st.floats(-300.0, 300.0))
def test_geared_plastic_impact_is_the_hand_formula(j1, j2, ratio, w1, w2):
    # impulse P through the gear: j1 (w1' - w1) = -P, j2 (w2' - w2) = ratio P, w1' = ratio w2'
    # => w2' = (ratio j1 w1 + j2 w2) / (ratio^2 j1 + j2), loss = 1/2 j1 j2 (w1 - ratio w2)^2 /
    # (ratio^2 j1 + j2)
    a = Network([Inertia("e", j1), Inertia("o", j2)])
    b = Network([Inertia("e", j1), Inertia("o", j2), Spring("c", "e", "x", 1e4),
                 Gear("u", "x", "o", ratio)])
    w = project_speeds(a, b, np.array([w1, w2]), engaged=["c"])
    w2_after = (ratio * j1 * w1 + j2 * w2) / (ratio**2 * j1 + j2)
    scale = 1.0 + abs(w1) + abs(w2)
    assert w[1] == pytest.approx(w2_after, abs=1e-12 * scale)
    assert w[0] == pytest.approx(ratio * w2_after, abs=1e-12 * scale * ratio)
    ma, mb = DrivetrainModel(a, "e"), DrivetrainModel(b, "e")
    _, switch = switch_state(ma, mb, np.array([w1, w2, 0.0]))
    loss = 0.5 * j1 * j2 * (w1 - ratio * w2) ** 2 / (ratio**2 * j1 + j2)
    tol = 1e-9 * (1 + switch.energy_before)
    assert switch.energy_lost == pytest.approx(loss, rel=1e-9, abs=tol)


@st.composite
def chains(draw):
    """A chain of inertias on springs (the first one sprung to ground or not), and a second
    network that adds a geared spring between two of its inertias."""
    n = draw(st.integers(2, 6))
    j = draw(st.lists(st.floats(0.01, 3.0), min_size=n, max_size=n))
    c = draw(st.lists(st.floats(10.0, 1e5), min_size=n, max_size=n))
    grounded = draw(st.booleans())
    p, q = draw(st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True))
    ratio = draw(st.floats(0.2, 6.0))
    elements = [Inertia(f"j{i}", j[i]) for i in range(n)]
    elements += [Spring(f"c{i}", f"j{i - 1}", f"j{i}", c[i]) for i in range(1, n)]
    if grounded:
        elements.append(Spring("c0", "j0", "ground", c[0]))
    extra = [Spring("cx", f"j{p}", "x", draw(st.floats(10.0, 1e5))),
             Gear("ux", "x", f"j{q}", ratio)]
    a = Network(elements)
    b = Network([*elements, *extra])
    w = np.array(draw(st.lists(st.floats(-500.0, 500.0), min_size=a.n_dofs,
                               max_size=a.n_dofs)))
    z = np.array(draw(st.lists(st.floats(-0.01, 0.01), min_size=len(a.springs),
                               max_size=len(a.springs))))
    return a, b, w, z


@settings(max_examples=60, deadline=None)
@given(chains())
def test_switches_conserve_momentum_and_never_create_energy(case):
    a, b, w_a, z_a = case
    ma, mb = DrivetrainModel(a, "j0"), DrivetrainModel(b, "j0")
    y_a = np.concatenate([z_a, w_a, [0.0]])
    # engagement: the new spring starts untwisted and at zero twist rate
    y_b, on = switch_state(ma, mb, y_a)
    e_scale = 1e-10 * (1.0 + on.energy_before)
    assert on.energy_lost >= -e_scale and on.kinetic_lost >= -e_scale
    assert on.engaged == ("cx",) and y_b[b.spring_names.index("cx")] == 0.0
    w_b = y_b[mb.m:mb.m + mb.n]
    assert abs(b.twist_map[b.spring_names.index("cx")] @ w_b) <= 1e-9 * (1 + np.abs(w_a).max())
    # momentum: the impulse does no work on any motion b allows with cx untwisted, so the
    # momentum sum_l j_l v_l (h_l . delta) is unchanged for every such motion delta of b
    v_before = np.array([a.node_map(i.node) @ w_a for i in b.inertias])
    v_after = b.inertia_map @ w_b
    g = b.twist_map[b.spring_names.index("cx")]
    for k in range(b.n_dofs):
        delta = np.eye(b.n_dofs)[k] - g * (g[k] / (g @ g))  # a motion with g . delta = 0
        h = b.inertia_map @ delta
        p_before = float(np.sum(b.inertia * v_before * h))
        p_after = float(np.sum(b.inertia * v_after * h))
        assert p_after == pytest.approx(p_before, abs=1e-9 * (1 + np.abs(b.inertia * v_before
                                                                         ).sum()))
    # release again: speeds unchanged (no constraint is added), the strain energy of cx is lost
    y_back, off = switch_state(mb, ma, y_b)
    np.testing.assert_allclose(y_back[ma.m:ma.m + ma.n], w_b, rtol=1e-12, atol=1e-9)
    assert off.strain_lost == pytest.approx(0.0)
    assert off.energy_lost == pytest.approx(0.0, abs=1e-9 * (1 + off.energy_before))


def test_switch_refuses_changed_stiffness_and_unknown_nodes():
    a = DrivetrainModel(Network([Inertia("j", 1.0), Spring("c", "j", "ground", 1.0)]), "j")
    b = DrivetrainModel(Network([Inertia("j", 1.0), Spring("c", "j", "ground", 2.0)]), "j")
    with pytest.raises(ParameterError, match="changes its stiffness"):
        switch_state(a, b, np.zeros(3))
    c = DrivetrainModel(Network([Inertia("k", 1.0), Spring("c", "k", "ground", 1.0)]), "k")
    with pytest.raises(ParameterError, match="inertia nodes the old one lacks"):
        switch_state(a, c, np.zeros(3))


# -- neutral --------------------------------------------------------------------------------------
def test_neutral_network_drops_the_stage_and_its_spring(car):
    net = car.network(1)
    neutral = neutral_network(net, "u3")
    assert set(net.spring_names) - set(neutral.spring_names) == {"c3"}
    assert "u3" not in {g.name for g in neutral.gears}
    assert neutral.dofs == net.dofs  # the gearbox input node was massless
    assert neutral.rigid_body_modes == net.rigid_body_modes + 1  # the free engine side
    with pytest.raises(ParameterError, match="names no gear stage"):
        neutral_network(net, "u9")
    with pytest.raises(ParameterError, match="is not a gear stage"):
        neutral_network(net, "c2")


def test_engagement_momentum_of_the_reference_by_hand(car):
    # engaging 2nd gear ties j3 to j4 through c3 (rigid at the instant): only these two
    # inertias take the impulse, i j3 w3 + j4 w4 is conserved and every other speed stays
    neutral = DrivetrainModel(neutral_network(car.network(2), "u3"), "j2")
    gear2 = DrivetrainModel(car.network(2), "j2")
    rng = np.random.default_rng(7)
    y = np.concatenate([rng.normal(0, 1e-3, neutral.m), rng.uniform(50, 200, neutral.n),
                        [0.0]])
    y_b, switch = switch_state(neutral, gear2, y)
    dofs = list(car.network(2).dofs)
    w0, w1 = y[neutral.m:neutral.m + neutral.n], y_b[gear2.m:gear2.m + gear2.n]
    i = car.value_in_gear("u3", 2)
    j3, j4 = car["j3"], car["j4"]
    k3, k4 = dofs.index("j3"), dofs.index("j4")
    assert i * j3 * w1[k3] + j4 * w1[k4] == pytest.approx(i * j3 * w0[k3] + j4 * w0[k4],
                                                          rel=1e-12)
    assert w1[k3] == pytest.approx(i * w1[k4], rel=1e-12)
    others = [k for k in range(len(dofs)) if k not in (k3, k4)]
    np.testing.assert_allclose(w1[others], w0[others], rtol=1e-12)
    # plastic impact of the geared pair: loss 1/2 j3 j4 (w3 - i w4)^2 / (i^2 j3 + j4)
    mu = j3 * j4 / (i**2 * j3 + j4)
    assert switch.kinetic_lost == pytest.approx(0.5 * mu * (w0[k3] - i * w0[k4]) ** 2, rel=1e-9)


# -- the reference shift ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def shift(car):
    return GearShift(from_gear=1, to_gear=2, vehicle_speed=5.0, torque_after=100.0).run(car)


def test_shift_1_to_2_completes_at_the_new_ratio(car, shift):
    ds = shift.result.dataset
    t = ds["time"].values
    assert np.all(np.diff(t) > 0) and t[-1] == pytest.approx(3.0)
    gears = ds["gear"].values
    assert gears[0] == 1 and gears[-1] == 2
    changes = gears[np.r_[True, np.diff(gears) != 0]]
    assert changes.tolist() == [1, 0, 2]
    late = t >= 2.5
    rim = 0.5 * (ds["node_speed"].sel(node="j9").values + ds["node_speed"].sel(node="j10").values)
    ratio = ds["engine_speed"].values[late] / rim[late]
    assert np.mean(ratio) == pytest.approx(car.total_ratio(2), rel=5e-3)
    assert [s.after for s in shift.switches] == ["neutral", "ramp-up"]
    for s in shift.switches:
        assert s.energy_lost >= -1e-9 * s.energy_before
        assert s.kinetic_lost >= -1e-9 * s.energy_before and s.strain_lost >= 0.0
    assert shift.switches[0].released == ("c3",) and shift.switches[1].engaged == ("c3",)
    # in neutral nothing drives the wheels: c3 carries no torque, the car coasts
    neutral = gears == 0
    assert np.all(np.isnan(ds["spring_torque"].sel(spring="c3").values[neutral]))
    assert np.all(ds["acceleration"].values[neutral] < 0.0)


def test_shift_metrics_of_the_reference_shift(shift):
    m = shift_of(shift.result, "c5")
    a = shift.result.dataset.attrs
    # the torque is interrupted at the end of the ramp-down (the propshaft lags a few ms behind
    # the engine through the compliant chain) and comes back after the engagement; the largest
    # jerk follows the synchronising impulse
    assert a["t_shift_s"] < m.t_interruption <= a["t_neutral_s"] + 0.02
    assert a["t_engage_s"] < m.t_engagement < a["t_engage_s"] + 0.5
    assert m.torque_after > 0 and math.isfinite(m.peak_jerk)
    assert a["t_engage_s"] <= m.peak_jerk_time < a["t_engage_s"] + 0.1


def test_shift_repeats_bit_for_bit(car, shift):
    again = GearShift(from_gear=1, to_gear=2, vehicle_speed=5.0, torque_after=100.0).run(car)
    a, b = shift.result.dataset, again.result.dataset
    assert list(a.data_vars) == list(b.data_vars)
    for name in a.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert [s.to_dict() for s in shift.switches] == [s.to_dict() for s in again.switches]


def test_gear_shift_checks_its_inputs(car):
    with pytest.raises(ParameterError, match="two different gears"):
        GearShift(from_gear=2, to_gear=2).run(car)
    with pytest.raises(ParameterError, match="longer than the shift"):
        GearShift(duration=1.0).run(car)
    with pytest.raises(ParameterError, match="does not exist"):
        GearShift(to_gear=7).run(car)


# -- tip-out --------------------------------------------------------------------------------------
def test_tip_out_reverses_the_propshaft_torque(car):
    result = simulate(car, TipOut(gear=1, vehicle_speed=5.0, torque_before=100.0,
                                  duration=1.5))
    tau = result.spring_torque("c5")
    t = result.time
    assert tau[t < 0.5].min() > 0 and tau[(t > 0.6) & (t < 1.5)].min() < 0
    m = clunk_of(result, "c5", window=0.2)
    assert 0.5 < m.t_reversal < 0.7 and m.t_closing >= m.t_reversal
    assert m.peak_torque < 0 and m.peak_jerk != 0.0


# -- with the engine mount ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def mounted_car(car):
    from drivetrain.vehicles.mount import REFERENCE_MOUNT, with_mount

    return with_mount(car, REFERENCE_MOUNT)


def test_mounted_steady_driving_holds_the_block_at_the_stage_reaction(mounted_car):
    # steady driving: the block is at rest and the mount carries -u3 T (the engine's reaction
    # -T plus the housed gearbox's (1 - u3) T); the compiled right-hand side agrees (nothing
    # moves before the step)
    result = simulate(mounted_car, TipOut(gear=1, vehicle_speed=5.0, torque_before=100.0,
                                          duration=0.6))
    t = result.time
    before = t < 0.5
    mount = result.spring_torque("mount")[before]
    engine = result.dataset["engine_torque"].values[before]
    ratio = mounted_car.value_in_gear("u3", 1)
    np.testing.assert_allclose(mount, -ratio * engine, rtol=1e-9)
    assert np.abs(result.dataset["speed"].sel(dof="block").values[before]).max() < 1e-9


def test_mounted_shift_completes(mounted_car):
    run = GearShift(from_gear=1, to_gear=2, vehicle_speed=5.0, torque_after=100.0).run(
        mounted_car)
    ds = run.result.dataset
    late = ds["time"].values >= 2.5
    rim = ds["node_speed"].sel(node="j9").values[late]
    ratio = ds["engine_speed"].values[late] / rim  # crank relative to the block
    assert np.mean(ratio) == pytest.approx(mounted_car.total_ratio(2), rel=5e-3)
    assert all(s.energy_lost >= -1e-9 * s.energy_before for s in run.switches)


def test_clutch_engagement_table_follows_the_phases():
    shift = GearShift(t_shift=0.5, ramp_down=0.1, neutral_time=0.6, ramp_up=0.2, duration=3.0)
    t, e = shift.clutch_engagement()
    assert np.all(np.diff(t) > 0) and t[0] == 0.0 and t[-1] == 3.0
    at = np.interp([0.55, 0.61, 1.0, 1.3, 1.4, 2.0], t, e)
    np.testing.assert_allclose(at, [1.0, 0.0, 0.0, 0.5, 1.0, 1.0], atol=1e-12)
