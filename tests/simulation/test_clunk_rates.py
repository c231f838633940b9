"""The clunk of a backlash crossing from the model's right-hand side (issue 21, metrics): the free
flight, the torque rate at the closing and the contact-torque peak of a two-inertia chain against
their closed forms, the default lashed element, and the independence of the output sample rate
on the reference tip-out (the sample-difference rates moved from -1.06e5 to -2.35e5 N*m/s
between 1 and 50 kHz)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drivetrain.analysis.drivability import clunk_of, clunk_spring
from drivetrain.errors import ParameterError
from drivetrain.network import Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel, TipOut, simulate
from drivetrain.simulation.result import SimulationResult
from drivetrain.simulation.torque import TorqueInput

J1, J2, K, LASH, X0, T_DRIVE, W0 = 0.2, 0.5, 5000.0, 0.02, 0.004, -20.0, 10.0


def _two_inertias(damping: float, rate: float) -> SimulationResult:
    """``a`` (torque ``T``) -- backlash spring -- ``b``, both at ``W0``, the spring in contact
    on the positive flank with overlap ``X0`` (twist ``z = q_a - q_b``)."""
    net = Network([Inertia("a", J1), Inertia("b", J2),
                   Spring("k", "a", "b", K, damping, lash=LASH)])
    model = DrivetrainModel(net, "a")
    torque = TorqueInput.constant(T_DRIVE)
    t = np.arange(0.0, 0.06 + 0.5 / rate, 1.0 / rate)
    y0 = model.state(twist={"k": 0.5 * LASH + X0}, speed={"a": W0, "b": W0})
    solver = CompiledSolver(rtol=1e-11, atol_torque=1e-9, atol_speed=1e-11)
    out = solver.solve(model, y0, torque, t)
    return SimulationResult.from_solution(model, out.t, out.y, torque, {}, out.modes)


def _closed_form(d: float) -> dict[str, float]:
    """Contact phase ``x'' + (d / J) x' + (k / J) x = T / J1`` (``x = z - b``, ``1/J = 1/J1 +
    1/J2``) from ``x = X0, x' = 0`` until the contact torque ``k x + d x'`` reaches zero; free
    flight ``z'' = T / J1`` across the gap ``2 b``; closing torque rate ``k z' + d z''`` with
    ``z'' = T / J1 - d z' / J`` just after it; the contact-torque extreme of the undamped
    oscillator after the closing."""
    jr = 1.0 / (1.0 / J1 + 1.0 / J2)
    om = math.sqrt(K / jr)
    sig = d / (2.0 * jr)
    wd = math.sqrt(om * om - sig * sig)
    xp = T_DRIVE / (J1 * om * om)
    a_, b_ = X0 - xp, sig * (X0 - xp) / wd

    def x(t: float) -> tuple[float, float]:
        e = math.exp(-sig * t)
        c, s = math.cos(wd * t), math.sin(wd * t)
        return (xp + e * (a_ * c + b_ * s),
                e * ((-sig * a_ + wd * b_) * c + (-sig * b_ - wd * a_) * s))

    t_open = brentq(lambda t: K * x(t)[0] + d * x(t)[1], 1e-9, math.pi / wd, xtol=1e-15)
    x_o, v_o = x(t_open)
    z_o = 0.5 * LASH + x_o  # x_o = -(d / k) v_o: the torque, not the overlap, is zero
    acc = T_DRIVE / J1
    # z_o + v s + acc s^2 / 2 = -b
    c0 = z_o + 0.5 * LASH
    s = (-v_o - math.sqrt(v_o * v_o - 2.0 * acc * c0)) / acc
    v_c = v_o + acc * s
    out = {"t_reversal": t_open, "t_closing": t_open + s, "gap_time": s,
           "torque_rate": K * v_c + d * (acc - d * v_c / jr)}
    if d == 0.0:
        out["peak_torque"] = K * (xp - math.hypot(xp, v_c / om))
    return out


@pytest.mark.parametrize("damping", [0.0, 2.0])
@pytest.mark.parametrize("rate", [1000.0, 20000.0])
def test_free_flight_and_torque_rate_match_the_two_inertia_closed_form(damping, rate):
    result = _two_inertias(damping, rate)
    expected = _closed_form(damping)
    m = clunk_of(result, "k", t_event=0.0, window=0.015)
    for key, value in expected.items():
        assert getattr(m, key) == pytest.approx(value, rel=1e-6, abs=1e-10), key
    assert math.isnan(m.peak_jerk)  # no vehicle, no acceleration


def test_the_default_element_is_the_lashed_spring_whose_gap_closes():
    result = _two_inertias(0.0, 1000.0)
    assert clunk_spring(result, 0.0) == "k"
    linear = Network([Inertia("a", J1), Inertia("b", J2), Spring("k", "a", "b", K, 0.0)])
    model = DrivetrainModel(linear, "a")
    torque = TorqueInput.constant(T_DRIVE)
    t = np.linspace(0.0, 0.01, 11)
    out = CompiledSolver().solve(model, model.state(speed={"a": W0, "b": W0}), torque, t)
    plain = SimulationResult.from_solution(model, out.t, out.y, torque, {}, out.modes)
    with pytest.raises(ParameterError, match="no element of this run has backlash"):
        clunk_spring(plain, 0.0)


# -- the reference tip-out ------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tip_outs():
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl").with_nonlinear_elements("c6")
    return {rate: simulate(car, TipOut(gear=1, vehicle_speed=5.0, torque_before=100.0,
                                       torque=-45.0, duration=0.7, sample_rate=rate))
            for rate in (1000.0, 10000.0, 50000.0)}


@pytest.mark.slow
def test_reference_tip_out_metrics_do_not_depend_on_the_sample_rate(tip_outs):
    metrics = {rate: clunk_of(result) for rate, result in tip_outs.items()}
    ref = metrics[50000.0]
    assert clunk_spring(tip_outs[1000.0]) == "c6"
    # the final-drive lash: a free flight of a few ms, then the negative flank closes
    assert 2e-3 < ref.gap_time < 5e-3 and ref.peak_torque < 0 and ref.torque_rate < 0
    for rate, m in metrics.items():
        for key in ("t_reversal", "t_closing", "gap_time", "torque_rate", "peak_torque",
                    "peak_jerk"):
            assert getattr(m, key) == pytest.approx(getattr(ref, key), rel=1e-3), (rate, key)


@pytest.mark.slow
def test_rhs_jerk_matches_finite_differences_of_dense_output(tip_outs):
    # away from the events the jerk along the flow equals the central difference of the
    # acceleration sampled at 50 kHz (its error (2 pi f h)^2 / 6 < 1e-4 of the peak for f below
    # 500 Hz), and the contact modes are the same at the three samples
    result = tip_outs[50000.0]
    t = result.time
    a = result["acceleration"].values
    flow = result.flow()
    contact = result.dataset["lash_contact"].values[:, 0]
    same = (contact[:-2] == contact[1:-1]) & (contact[1:-1] == contact[2:])
    idx = 1 + np.flatnonzero(same & (t[1:-1] > 0.45) & (t[1:-1] < 0.65))
    _, jerk = flow.sample_rates(idx)
    fd = (a[idx + 1] - a[idx - 1]) / (t[idx + 1] - t[idx - 1])
    np.testing.assert_allclose(jerk, fd, atol=2e-3 * np.max(np.abs(jerk)))


@pytest.mark.slow
def test_a_saved_result_gives_the_same_clunk(tip_outs, tmp_path):
    # the saved dataset holds every state of this model (no tread or friction states); the
    # engine torque between the samples is then the sampled one (the step's knots are samples)
    import drivetrain

    result = tip_outs[1000.0]
    loaded = drivetrain.load_result(result.to_netcdf(tmp_path / "tip-out.nc"))
    a, b = clunk_of(result), clunk_of(loaded)
    for key, value in a.to_dict().items():
        assert getattr(b, key) == pytest.approx(value, rel=1e-9, abs=1e-12), key
