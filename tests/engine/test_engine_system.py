"""The engine system: kernel against the numpy reference, determinism, exact energy and mass
accounts, steady-state energy balance, torque against thermodynamic work, plausibility against
the paper (Figures 4 and 12) and the N55, order spectra, divergence reporting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.engine import Engine, load_parameters, prescribed, steady, tip_in
from drivetrain.engine.assembly import initial_state
from drivetrain.engine.reference import ReferenceEngine
from drivetrain.errors import SimulationError

RPM = math.pi / 30


def window(result, name, t0, t1):
    t = result.time
    v = result[name].values[(t >= t0) & (t < t1)]
    return float(v.mean())


# ------------------------------------------------------------------------------------------------
# numerics
# ------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_kernel_equals_numpy_reference(six):
    m = tip_in(speed="2000 rpm", pedal_from=0.25, pedal_to=1.0, t_tip=0.005, duration=0.1,
               settle_time=0.01)
    state = initial_state(six.layout, pedal=0.25, t=-0.01)
    six.run_raw(m, max_steps=400, state=state)  # into a developed, flowing state
    kernel = state.copy()
    six.run_raw(m, max_steps=25, state=kernel)
    ref = ReferenceEngine(six, m).run(state, 25)
    np.testing.assert_allclose(kernel.clock, ref.clock, rtol=1e-13)
    for col in range(4):  # each conserved variable against its own scale
        scale = np.abs(ref.U[:, col]).max()
        np.testing.assert_allclose(kernel.U[:, col], ref.U[:, col], rtol=1e-10,
                                   atol=1e-10 * scale)
    np.testing.assert_allclose(kernel.vol_state, ref.vol_state, rtol=1e-11)
    np.testing.assert_allclose(kernel.cyl_state, ref.cyl_state, rtol=1e-11)
    np.testing.assert_allclose(kernel.tc_state, ref.tc_state, rtol=1e-10)


@pytest.mark.slow
def test_runs_are_bit_for_bit_deterministic(three):
    a = three.steady(speed="1500 rpm", pedal=0.5, cycles=1, settle_time=0.05)
    b = three.steady(speed="1500 rpm", pedal=0.5, cycles=1, settle_time=0.05)
    for name in a.variables:
        assert np.array_equal(a[name].values, b[name].values), name


@pytest.mark.slow
@pytest.mark.parametrize("fixture", ["tip_in_six", "tip_in_three", "steady_six_part_load"])
def test_energy_and_mass_accounts_close_to_round_off(fixture, request):
    result = request.getfixturevalue(fixture)
    balance = result.energy_balance()
    assert abs(balance["residual"]) < 1e-10 * balance["energy_fuel"]
    a = result.dataset.attrs
    mass_change = a["mass_stored_end"] - a["mass_stored_start"]
    assert mass_change == pytest.approx(a["mass_intake"] + a["mass_fuel"] - a["mass_exhaust"],
                                        abs=1e-12 * a["mass_intake"])


@pytest.mark.slow
def test_steady_state_energy_balance(steady_six_part_load):
    # fuel power = indicated work + wall heat (cylinders, pipes) + intercooler heat
    #              + exhaust enthalpy - intake enthalpy + turbocharger friction
    b = steady_six_part_load.energy_balance()
    flows = (b["energy_indicated_work"] + b["energy_cylinder_wall_heat"]
             + b["energy_pipe_wall_heat"] + b["energy_intercooler_heat"]
             + b["energy_exhaust_enthalpy"] - b["energy_intake_enthalpy"]
             + b["energy_turbo_friction"])
    # stated tolerance 0.5 % over four whole cycles at a periodic operating state (observed
    # about 0.01 %, the energy still stored or released by the slowest parts)
    assert flows == pytest.approx(b["energy_fuel"], rel=5e-3)
    assert abs(b["stored_change"]) < 5e-3 * b["energy_fuel"]
    eta_i = b["energy_indicated_work"] / b["energy_fuel"]
    assert 0.25 < eta_i < 0.40  # part-load SI engine, net indicated


@pytest.mark.slow
def test_torque_integral_equals_thermodynamic_work(steady_six_part_load):
    r = steady_six_part_load
    b = r.energy_balance()
    # brake work from the torque channel vs indicated work minus friction from the cylinders
    # over whole cycles the inertia torque and the crankcase term do no work
    assert b["energy_brake_work"] == pytest.approx(
        b["energy_indicated_work"] - b["energy_friction_work"], rel=1e-3)


@pytest.mark.slow
def test_cycle_work_is_the_integral_of_p_dv(steady_six_part_load):
    ds = steady_six_part_load.dataset
    t = ds["time"].values
    ends = ds["cycle_end_time"].values
    for k in range(ds.sizes["cylinder"]):
        t0, t1 = ends[-2, k], ends[-1, k]
        sel = (t >= t0) & (t <= t1)
        p = ds["cylinder_pressure"].values[sel, k]
        v = ds["cylinder_volume"].values[sel, k]
        trapezoid = float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(v)))
        assert trapezoid == pytest.approx(float(ds["indicated_work"].values[-1, k]), rel=0.01)
        theta = ds["crank_angle"].values[sel]
        tg = ds["cylinder_gas_torque"].values[sel, k]
        gas_torque_work = float(np.sum(0.5 * (tg[1:] + tg[:-1]) * np.diff(theta)))
        assert gas_torque_work == pytest.approx(trapezoid, rel=0.01)


# ------------------------------------------------------------------------------------------------
# plausibility: N55-like full load, paper Figures 4 and 12
# ------------------------------------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("rpm", [1500, 3000])
def test_full_load_plateau_about_400_nm(six, rpm):
    r = six.steady(speed=f"{rpm} rpm", pedal=1.0, cycles=3, settle_time=0.7)
    torque = r.mean("torque", last_cycles=3)
    assert 360.0 < torque < 440.0
    assert 1.3e5 < r.mean("intake_manifold_pressure", 3) < 1.8e5
    pmax = float(r["peak_pressure"].values[-1].mean())
    assert 60e5 < pmax < 110e5


@pytest.mark.slow
def test_tip_in_steep_first_rise_then_turbo_delayed_rise(tip_in_six):
    r = tip_in_six
    part = window(r, "torque", 0.1, 0.45)
    early = window(r, "torque", 0.62, 0.70)
    final = window(r, "torque", 2.5, 3.0)
    assert 50.0 < part < 130.0
    assert 340.0 < final < 460.0
    assert early > 2.0 * part  # steep first rise: manifold filling within about 0.15 s
    assert early < 0.7 * final  # ... then the slower turbocharger-delayed rise
    assert window(r, "torque", 1.2, 1.3) > early + 0.1 * (final - early)
    p_man_part = window(r, "intake_manifold_pressure", 0.1, 0.45)
    p_man_early = window(r, "intake_manifold_pressure", 0.62, 0.70)
    assert p_man_part < 0.7e5 and p_man_early > 0.9e5
    assert window(r, "intake_manifold_pressure", 2.5, 3.0) > 1.35e5
    assert window(r, "turbo_speed", 2.5, 3.0) > 2.0 * window(r, "turbo_speed", 0.1, 0.45)


@pytest.mark.slow
def test_three_cylinder_torque_about_half(tip_in_six, tip_in_three):
    final6 = window(tip_in_six, "torque", 2.5, 3.0)
    final3 = window(tip_in_three, "torque", 2.5, 3.0)
    assert final3 / final6 == pytest.approx(0.5, abs=0.08)
    # comparable steepness of the first rise (paper Fig. 12)
    for r in (tip_in_six, tip_in_three):
        part = window(r, "torque", 0.1, 0.45)
        step = window(r, "torque", 0.65, 0.70)
        t = r.time
        tq = r.torque
        smooth = np.convolve(tq, np.ones(720) / 720, mode="same")  # one cycle of 1 deg samples
        reach = t[(t > 0.5) & (smooth > part + 0.8 * (step - part))][0]
        assert reach - 0.5 < 0.2


@pytest.mark.slow
def test_order_spectra_at_1000_rpm(six, three):
    s3 = three.steady(speed="1000 rpm", pedal=1.0, cycles=3, settle_time=0.4).order_spectrum()
    s6 = six.steady(speed="1000 rpm", pedal=1.0, cycles=3, settle_time=0.4).order_spectrum()
    assert s3.dominant() == pytest.approx(1.5)
    assert s6.dominant() == pytest.approx(3.0)
    for spec, main in ((s3, 1.5), (s6, 3.0)):
        others = spec.amplitudes[(spec.orders > 0.2) & ~np.isclose(spec.orders, main)]
        assert spec.amplitude(main) > 1.5 * others.max()


# ------------------------------------------------------------------------------------------------
# manoeuvre inputs and failure reporting
# ------------------------------------------------------------------------------------------------


@pytest.mark.slow
def test_prescribed_speed_time_series(three):
    m = prescribed([0.0, 0.2], [1500 * RPM, 2500 * RPM], [0.0], [0.5], duration=0.2,
                   settle_time=0.05)
    r = three.simulate(m)
    speed = r["engine_speed"].values
    np.testing.assert_allclose(speed, np.interp(r.time, [0.0, 0.2], [1500 * RPM, 2500 * RPM]),
                               rtol=1e-9)
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(r.time))])
    np.testing.assert_allclose(r.crank_angle - r.crank_angle[0], theta, rtol=1e-6, atol=1e-6)
    t, torque = r.torque_series()
    assert t.shape == torque.shape and np.all(np.diff(t) > 0)


@pytest.mark.slow
def test_divergence_is_reported_with_time_and_state(tmp_path):
    from dataclasses import replace

    par = load_parameters("six-cylinder")
    hot = replace(par, gas=replace(par.gas, lower_heating_value=2e9))
    with pytest.raises(SimulationError) as info:
        Engine(hot).simulate(steady(speed="2000 rpm", pedal=1.0, cycles=1, settle_time=0.02))
    message = str(info.value)
    assert "cylinder" in message and "t = " in message and "crank angle" in message


@pytest.mark.slow
def test_non_physical_pipe_state_names_the_cell(three):
    m = steady(speed="2000 rpm", pedal=0.5, cycles=1, settle_time=0.0)
    state = initial_state(three.layout, pedal=0.5)
    sl = three.layout.cells_of("exhaust runner 2")
    state.U[sl.start + 1, 0] = -1.0
    with pytest.raises(SimulationError, match=r"exhaust runner 2 cell 1"):
        three.run_raw(m, state=state)


def test_speed_profile_value_and_slope_kernels():
    from drivetrain.engine import _kernels as K

    rng = np.random.default_rng(3)
    ts = np.cumsum(rng.uniform(1e-4, 2e-3, 5000))
    vs = 150.0 + 20.0 * np.sin(ts * 7.0)
    for t in rng.uniform(ts[0], ts[-1], 200):
        j = int(np.searchsorted(ts, t, side="right")) - 1
        assert K.profile_value(ts, vs, t) == pytest.approx(float(np.interp(t, ts, vs)), rel=1e-12)
        slope = (vs[j + 1] - vs[j]) / (ts[j + 1] - ts[j])
        assert K.profile_slope(ts, vs, t) == pytest.approx(slope, rel=1e-12)
    assert K.profile_slope(ts, vs, ts[0] - 1.0) == 0.0 and K.profile_value(ts, vs, 1e9) == vs[-1]
