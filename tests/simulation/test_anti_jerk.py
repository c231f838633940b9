"""The controller hook of the time simulation and the anti-jerk design on the state-space model.

* the hook: with a controller that passes the request through, ``simulate_controlled`` takes
  exactly the kernel steps of ``simulate`` with that request sampled and held every ``T_s``; the
  torque delay shifts the applied torque by whole samples; the speed-difference damper leaves
  steady driving steady (``omega_e = u omega_w``);
* the design: the closed-loop shuffle damping ratio of the discrete linear design equals the
  damping identified (matrix pencil, ``drivetrain.analysis.identification``) from the non-linear
  simulation of a small tip-in with that controller.
"""

from __future__ import annotations

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.response.antijerk import design_speed_damper
from drivetrain.simulation import CompiledSolver, TipIn, TorqueInput, simulate
from drivetrain.simulation.control import (
    SpeedDifferenceDamper,
    response_metrics,
    simulate_controlled,
)
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")
TIP = TipIn(gear=1, vehicle_speed=5.0, torque=60.0, duration=1.2)


def test_pass_through_controller_equals_the_sampled_request():
    ts = 0.01
    ctl = SpeedDifferenceDamper(gain=0.0, ratio=1.0, sample_time=ts, delay=0)
    run = simulate_controlled(CAR, TIP, ctl)
    request = TIP.prepare(CAR).torque
    ref = simulate(CAR, TipIn(gear=1, vehicle_speed=5.0, duration=1.2,
                              torque=TorqueInput.from_callable(lambda t, w: float(request(t)))),
                   CompiledSolver(coupling_step=ts))
    for name in ("engine_speed", "acceleration", "vehicle_speed"):
        np.testing.assert_allclose(run.dataset[name].values, ref.dataset[name].values,
                                   rtol=0, atol=1e-9 * np.max(np.abs(ref.dataset[name].values)))
    # the torque that acted: the request at the last sample instant, held
    t = run.time
    held = np.array([float(request(np.floor(x / ts + 1e-9) * ts)) for x in t[:-1]])
    np.testing.assert_allclose(run.dataset["engine_torque"].values[:-1], held, atol=1e-9)


def test_the_torque_delay_shifts_the_applied_torque_by_whole_samples():
    ts, delay = 0.01, 3
    run = simulate_controlled(CAR, TIP, SpeedDifferenceDamper(0.0, 1.0, ts, delay))
    request = TIP.prepare(CAR).torque
    t = run.time
    k = np.floor(t[:-1] / ts + 1e-9)
    held = np.array([float(request(max(kk - delay, 0) * ts)) for kk in k])
    np.testing.assert_allclose(run.dataset["engine_torque"].values[:-1], held, atol=1e-9)


def test_the_damper_leaves_steady_driving_steady():
    design = design_speed_damper(CAR, 1, vehicle_speed=5.0)
    steady = TipIn(gear=1, vehicle_speed=5.0, torque=TIP.prepare(CAR).steady.torque,
                   duration=0.5)
    run = simulate_controlled(CAR, steady, design.controller())
    assert np.max(np.abs(run.dataset["acceleration"].values)) < 1e-6


@pytest.mark.parametrize("kwargs", [{"sample_time": 0.0}, {"delay": -1}])
def test_bad_controller_settings_are_refused(kwargs):
    with pytest.raises(ParameterError):
        SpeedDifferenceDamper(gain=1.0, ratio=12.0, **kwargs)


@pytest.mark.slow
@pytest.mark.parametrize("gain", [1.0, 2.0])
def test_closed_loop_damping_matches_the_identified_one(gain):
    """Design (discrete, zero-order hold, one sample of delay) against the damping identified
    from a 20 N*m tip-in on the non-linear full model with the controller: within 8 %."""
    from drivetrain.analysis.identification import identify_modes

    design = design_speed_damper(CAR, 1, vehicle_speed=5.0, gains=[gain])
    tip = TipIn(gear=1, vehicle_speed=5.0, torque=25.0, duration=3.0)
    run = simulate_controlled(CAR, tip, SpeedDifferenceDamper(gain, design.ratio))
    ident = identify_modes(run.time, run.dataset["acceleration"].values, start=0.6,
                           band=(1.0, 10.0), bootstrap=0)
    freq = ident.dataset["frequency"].values
    zeta = ident.dataset["damping_ratio"].values
    i = int(np.argmin(np.abs(freq - design.shuffle_hz)))
    assert abs(freq[i] - design.shuffle_hz) < 0.05 * design.shuffle_hz
    assert zeta[i] == pytest.approx(design.closed_loop_zeta, rel=0.08)


def test_response_metrics_of_a_known_signal():
    """A unit step reached along a ramp of 0.1 s, then a damped swing: t90 = 0.09 s, the
    first peak-to-peak is the swing's first peak less its first trough."""
    t = np.linspace(0.0, 3.0, 30001)
    rise = np.clip(t / 0.1, 0.0, 1.0)
    wd, sigma, amp = 2 * np.pi * 3.0, 3.0, 0.4
    swing = np.where(t > 0.1, amp * np.exp(-sigma * (t - 0.1)) * np.sin(wd * (t - 0.1)), 0.0)
    m = response_metrics(t, rise + swing, 0.0)
    assert m["t90"] == pytest.approx(0.09, abs=2e-4)
    tp = np.arctan(wd / sigma) / wd  # the first maximum of exp(-sigma s) sin(wd s)
    expected = amp * np.exp(-sigma * tp) * np.sin(wd * tp) * (1 + np.exp(-sigma * np.pi / wd))
    assert m["peak_to_peak"] == pytest.approx(expected, rel=1e-3)
