"""Drivability metrics (clunk, first peak-to-peak, decay, launch, shift) on signals whose answers
are known in closed form: a damped sinusoid, an analytic contact pulse, a linear slip ramp, a
band-limited sine and piecewise-linear torque ramps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.analysis.drivability import (
    clunk_metrics,
    damping_ratio_from_decrement,
    decay_metrics,
    first_peak_to_peak,
    judder_amplitude,
    launch_metrics,
    shift_metrics,
)
from drivetrain.errors import ParameterError


def damped(t, amp, f_d, zeta, phase=0.0):
    """``amp exp(-sigma t) cos(w_d t + phase)``, ``sigma = zeta w_n``, ``w_d = w_n sqrt(1-z^2)``."""
    wd = 2 * math.pi * f_d
    sigma = zeta * wd / math.sqrt(1 - zeta**2)
    return amp * np.exp(-sigma * t) * np.cos(wd * t + phase)


# -- decay ------------------------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(zeta=st.floats(0.005, 0.3), f_d=st.floats(1.0, 20.0), phase=st.floats(-3.0, 3.0),
       amp=st.floats(0.1, 10.0))
def test_decay_of_a_damped_sinusoid_is_the_closed_form(zeta, f_d, phase, amp):
    # successive maxima of exp(-sigma t) cos(w_d t + phase) are exactly T_d apart, their ratio
    # is exp(-sigma T_d) = exp(-2 pi zeta / sqrt(1 - zeta^2))
    n_periods = 4
    t = np.linspace(0.0, n_periods / f_d, 4000 * n_periods + 1)
    m = decay_metrics(t, damped(t, amp, f_d, zeta, phase), level=0.0, min_prominence=1e-4)
    delta = 2 * math.pi * zeta / math.sqrt(1 - zeta**2)
    assert m.log_decrement == pytest.approx(delta, rel=1e-4, abs=1e-6)
    assert m.decay_ratio == pytest.approx(math.exp(-delta), rel=1e-5)
    assert m.mean_decay_ratio == pytest.approx(math.exp(-delta), rel=1e-5)
    assert m.damping_ratio == pytest.approx(zeta, rel=1e-4, abs=1e-6)
    assert m.period == pytest.approx(1.0 / f_d, rel=1e-5)


def test_decay_about_a_level_and_peak_limit():
    t = np.linspace(0.0, 2.0, 40001)
    base = damped(t, 1.0, 5.0, 0.05)
    a = decay_metrics(t, base, level=0.0)
    b = decay_metrics(t, base + 3.7, level=3.7, max_peaks=3)
    assert b.n_peaks == 3
    assert b.log_decrement == pytest.approx(a.log_decrement, rel=1e-9)


@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.2, 0.7])
def test_damping_ratio_inverts_the_decrement(zeta):
    delta = 2 * math.pi * zeta / math.sqrt(1 - zeta**2)
    assert damping_ratio_from_decrement(delta) == pytest.approx(zeta, abs=1e-15)


def test_decay_needs_two_maxima():
    t = np.linspace(0.0, 1.0, 1001)
    with pytest.raises(ParameterError, match="fewer than two maxima"):
        decay_metrics(t, np.exp(-t), level=0.0)


# -- first peak-to-peak -----------------------------------------------------------------------
@pytest.mark.parametrize("given_period", [True, False])
def test_first_peak_to_peak_of_a_step_response(given_period):
    # a = m (1 - e^{-s tau}(cos w tau + s/w sin w tau)): minimum 0 at tau = 0, maximum
    # m (1 + e^{-s pi / w}) at tau = pi / w within the first period 2 pi / w
    mean, f_d, zeta, t0 = 2.0, 2.5, 0.1, 0.5
    wd = 2 * math.pi * f_d
    s = zeta * wd / math.sqrt(1 - zeta**2)
    t = np.arange(0.0, 4.0, 1e-4)
    tau = np.clip(t - t0, 0.0, None)
    a = mean * (1 - np.exp(-s * tau) * (np.cos(wd * tau) + s / wd * np.sin(wd * tau)))
    p2p = first_peak_to_peak(t, a, t0, period=1 / f_d if given_period else None)
    assert p2p == pytest.approx(mean * (1 + math.exp(-s * math.pi / wd)), rel=1e-7)


# -- clunk ------------------------------------------------------------------------------------
def reversal(t, t_rev=0.3, t_c=0.32, t0=150.0, tp=400.0, fc=40.0, amp=2.0, fa=8.0):
    """A tip-out: torque +t0 ramps to 0 at ``t_rev`` (10 ms), free flight to ``t_c``, then a
    contact pulse ``-tp sin(w_c (t - t_c))``; acceleration ``-amp (1 - cos w_a (t - t_c))`` after
    the closing (jerk ``-amp w_a sin(w_a (t - t_c))``, peak ``amp w_a`` a quarter period later)."""
    wc, wa = 2 * math.pi * fc, 2 * math.pi * fa
    tau = np.where(t < t_rev - 0.01, t0, np.where(t < t_rev, t0 * (t_rev - t) / 0.01, 0.0))
    pulse = (t >= t_c) & (t <= t_c + math.pi / wc)
    tau = np.where(pulse, -tp * np.sin(wc * (t - t_c)), tau)
    tau = np.where(t > t_c + math.pi / wc, 0.0, tau)
    acc = np.where(t >= t_c, -amp * (1 - np.cos(wa * (t - t_c))), 0.0)
    return tau, acc


def test_clunk_of_an_analytic_contact_pulse():
    t = np.arange(0.0, 0.6, 1e-5)
    tau, acc = reversal(t)
    thr = 1.0
    m = clunk_metrics(t, acc, tau, t_event=0.1, window=0.06, contact_threshold=thr)
    wc, wa = 2 * math.pi * 40.0, 2 * math.pi * 8.0
    tau_c = math.asin(thr / 400.0) / wc
    assert m.t_reversal == pytest.approx(0.3, abs=1e-9)
    assert m.t_closing == pytest.approx(0.32 + tau_c, abs=2e-8)
    assert m.gap_time == pytest.approx(0.02 + tau_c, abs=2e-8)
    assert m.peak_jerk == pytest.approx(-2.0 * wa, rel=1e-6)
    assert m.peak_jerk_time == pytest.approx(0.32 + 0.25 / 8.0, abs=2e-5)
    assert m.peak_torque == pytest.approx(-400.0, rel=1e-8)
    assert m.peak_torque_time == pytest.approx(0.32 + math.pi / (2 * wc), abs=1e-7)
    assert m.torque_rate == pytest.approx(-400.0 * wc * math.cos(wc * tau_c), rel=1e-3)
    assert set(m.to_dict()) >= {"peak_jerk", "t_closing"} and "clunk" in str(m)


def test_clunk_with_a_given_closing_time():
    t = np.arange(0.0, 0.6, 1e-5)
    _, acc = reversal(t)
    m = clunk_metrics(t, acc, t_closing=0.32, window=0.06)
    assert m.peak_jerk == pytest.approx(-2.0 * 2 * math.pi * 8.0, rel=1e-6)
    assert math.isnan(m.peak_torque)


@settings(max_examples=20, deadline=None)
@given(k=st.floats(0.1, 10.0), shift=st.floats(-0.2, 2.0))
def test_clunk_scales_with_the_signal_and_moves_with_time(k, shift):
    t = np.arange(0.0, 0.6, 1e-5)
    tau, acc = reversal(t)
    ref = clunk_metrics(t, acc, tau, t_event=0.1, window=0.06)
    m = clunk_metrics(t + shift, k * acc, k * tau, t_event=0.1 + shift, window=0.06,
                      contact_threshold=k * 1.0)
    assert m.peak_jerk == pytest.approx(k * ref.peak_jerk, rel=1e-6)
    assert m.peak_torque == pytest.approx(k * ref.peak_torque, rel=1e-9)
    assert m.t_closing == pytest.approx(ref.t_closing + shift, abs=1e-8)
    assert m.peak_jerk_time == pytest.approx(ref.peak_jerk_time + shift, abs=2e-5)


def test_clunk_errors():
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(ParameterError, match="does not change sign"):
        clunk_metrics(t, np.zeros_like(t), 1.0 + t)
    with pytest.raises(ParameterError, match="closing time"):
        clunk_metrics(t, np.zeros_like(t))
    with pytest.raises(ParameterError, match="does not close"):
        clunk_metrics(t, np.zeros_like(t), np.where(t < 0.5, 1.0, 0.0))


@settings(max_examples=20, deadline=None)
@given(k=st.floats(0.1, 10.0), shift=st.floats(-1.0, 5.0), zeta=st.floats(0.02, 0.2))
def test_decay_and_first_peak_invariants(k, shift, zeta):
    t = np.linspace(0.0, 2.0, 20001)
    a = damped(t, 1.0, 3.0, zeta)
    ref_d = decay_metrics(t, a, level=0.0)
    d = decay_metrics(t + shift, k * a, level=0.0)
    assert d.decay_ratio == pytest.approx(ref_d.decay_ratio, rel=1e-9)
    assert d.first_peak_time == pytest.approx(ref_d.first_peak_time + shift, abs=1e-9)
    p = first_peak_to_peak(t + shift, k * a, 0.1 + shift, period=1 / 3.0)
    assert p == pytest.approx(k * first_peak_to_peak(t, a, 0.1, period=1 / 3.0), rel=1e-9)


# -- launch -----------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None)
@given(torque=st.floats(10.0, 500.0), dw=st.floats(1.0, 200.0), t_slip=st.floats(0.2, 3.0))
def test_clutch_energy_of_a_linear_slip_ramp(torque, dw, t_slip):
    # constant torque T, slip falling linearly from dw to 0 in t_slip: E = T dw t_slip / 2
    t = np.linspace(0.0, t_slip + 1.0, 2001)
    slip = np.clip(dw * (1 - t / t_slip), 0.0, None)
    # sample the lock-up instant exactly so the trapezoid rule is exact
    t = np.union1d(t, [t_slip])
    slip = np.clip(dw * (1 - t / t_slip), 0.0, None)
    m = launch_metrics(t, np.full_like(t, torque), slip)
    assert m.clutch_energy == pytest.approx(torque * dw * t_slip / 2, rel=1e-12)
    assert m.peak_slip_power == pytest.approx(torque * dw, rel=1e-12)
    assert m.slip_end_time < t_slip and math.isnan(m.judder_amplitude)


@pytest.mark.parametrize("amp", [0.01, 0.3])
def test_judder_amplitude_of_a_band_centre_sine(amp):
    # the 5-20 Hz Butterworth band-pass has unit gain at the geometric centre 10 Hz and passes
    # < 1e-3 of a slow trend, a 1 Hz shuffle and a 60 Hz mode
    t = np.arange(0.0, 4.0, 1e-3)
    a = (0.8 + 0.1 * t + 0.5 * np.sin(2 * math.pi * 1.0 * t) + 0.2 * np.sin(2 * math.pi * 60 * t)
         + amp * np.sin(2 * math.pi * 10.0 * t + 0.3))
    got = judder_amplitude(t, a, 1.0, t_end=3.0)
    assert got == pytest.approx(amp, rel=2e-3, abs=2e-4)


def test_launch_judder_window_defaults_to_the_end_of_slip():
    t = np.arange(0.0, 4.0, 1e-3)
    slip = np.clip(50.0 * (1 - t / 1.0), 0.0, None)
    # a 7 Hz launch transient that dies out before lock-up is outside the window
    transient = np.where(t < 0.8, 1.0 * np.sin(2 * math.pi * 7 * t) * (0.8 - t), 0.0)
    acc = 2.0 + transient + 0.05 * np.sin(2 * math.pi * 10 * t)
    m = launch_metrics(t, np.full_like(t, 200.0), slip, acc)
    assert m.judder_amplitude == pytest.approx(0.05, rel=0.02)


# -- shift ------------------------------------------------------------------------------------
def test_shift_time_and_jerk_of_piecewise_linear_torque():
    # 200 N*m ramps to 0 in [1.0, 1.1], zero until 1.4, ramps to 120 N*m in [1.4, 1.5]:
    # 10 % of 200 reached at 1.09, 90 % of 120 at 1.49; a = 0.5 tanh((t - 1.45)/0.02) has the
    # peak jerk 0.5 / 0.02 = 25 m/s^3 at 1.45 s
    t = np.arange(0.0, 2.5, 1e-4)
    tau = np.interp(t, [0.0, 1.0, 1.1, 1.4, 1.5, 2.5], [200, 200, 0, 0, 120, 120])
    acc = 0.5 * np.tanh((t - 1.45) / 0.02)
    m = shift_metrics(t, tau, acc, t_start=0.8)
    assert m.torque_before == pytest.approx(200.0)
    assert m.torque_after == pytest.approx(120.0)
    assert m.t_interruption == pytest.approx(1.09, abs=1e-9)
    assert m.t_engagement == pytest.approx(1.49, abs=1e-9)
    assert m.shift_time == pytest.approx(0.4, abs=1e-9)
    assert m.peak_jerk == pytest.approx(25.0, rel=1e-5)
    assert m.peak_jerk_time == pytest.approx(1.45, abs=1e-4)
    assert "shift time 400 ms" in str(m)


def test_shift_errors():
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(ParameterError, match="never interrupted"):
        shift_metrics(t, np.full_like(t, 100.0), np.zeros_like(t), 0.2)
    with pytest.raises(ParameterError, match="strictly between"):
        shift_metrics(t, np.full_like(t, 100.0), np.zeros_like(t), 0.2, engagement_fraction=1.5)


def test_every_metric_field_has_a_unit():
    from dataclasses import fields

    from drivetrain.analysis.drivability import (
        ClunkMetrics,
        DecayMetrics,
        LaunchMetrics,
        ShiftMetrics,
    )

    for cls in (ClunkMetrics, DecayMetrics, LaunchMetrics, ShiftMetrics):
        assert set(cls.UNITS) == {f.name for f in fields(cls)}, cls.__name__
        assert all(cls.UNITS.values()), cls.__name__
