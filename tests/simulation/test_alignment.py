"""Time offset by cross-correlation, zero-phase low-pass, and the comparison of a delayed
measurement: against synthetic signals whose delay, amplitude, frequency and decay are known in
closed form (signals.py)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.analysis.alignment import estimate_shift
from drivetrain.analysis.comparison import ComparisonWarning, compare_to_measurement
from drivetrain.analysis.filtering import lowpass
from drivetrain.errors import ParameterError
from drivetrain.io.measurements import load_measurement
from simulation import signals as sig


def test_closed_forms_of_the_synthetic_signal():
    """The figures the other tests compare against, checked on the signal itself."""
    sim = sig.simulation_result()
    m = sim.shuffle()
    assert m.frequency == pytest.approx(sig.FREQ, rel=1e-4)
    assert m.peak_to_peak == pytest.approx(sig.PEAK_TO_PEAK, rel=1e-5)
    assert m.damping_ratio == pytest.approx(sig.DAMPING_RATIO, rel=1e-3)


def test_delay_of_0_12_s_is_found_and_the_amplitude_agrees(tmp_path):
    """The issue's case: a measurement in g with a ms time axis, 0.12 s late, sampled at 500 Hz.
    The estimate is within one measured sample (2 ms) of 0.12 s; after alignment the
    peak-to-peak, frequency and decay agree with the closed forms to < 1 %."""
    sim = sig.simulation_result()
    dt_meas, delay = 2e-3, 0.12
    tm = np.arange(0.0, 3.0, dt_meas)
    path = tmp_path / "run.csv"
    sig.write_csv(path, tm, sig.acceleration(tm, delay), "t [ms];acc [g]", time_scale=1e3,
                  value_scale=1 / sig.G_N, sep=";")
    ch = load_measurement(path)["acc"]
    comp = compare_to_measurement(sim, ch)
    assert abs(comp.shift - (-delay)) < dt_meas
    assert comp.dataset.attrs["shift_source"] == "cross-correlation"
    f = comp.figures
    assert abs(f["amplitude_error"]) < 0.01
    assert f["amplitude_meas"] == pytest.approx(sig.PEAK_TO_PEAK, rel=0.01)
    assert f["frequency_meas"] == pytest.approx(sig.FREQ, rel=0.01)
    assert f["damping_meas"] == pytest.approx(sig.DAMPING_RATIO, rel=0.01)
    assert comp.warnings == []
    assert comp.dataset.attrs["measured_unit"] == "g" and comp.dataset.attrs["unit"] == "m/s^2"
    # the error that remains is interpolation only: far below the signal
    assert f["rms_error"] < 1e-3 * sig.A_MEAN
    text = repr(comp)
    assert "-0.12" in text and "cross-correlation" in text and "standard gravity" in text


def test_an_unapplied_delay_is_not_silent():
    sim = sig.simulation_result()
    tm = np.arange(0.0, 3.0, 2e-3)
    with pytest.warns(ComparisonWarning, match="different instants"):
        comp = compare_to_measurement(sim, (tm, sig.acceleration(tm, 0.12)), align=False)
    assert comp.shift == 0.0
    assert comp.dataset.attrs["shift_estimated_s"] == pytest.approx(-0.12, abs=2e-3)
    # without the shift the samples disagree by a large part of the signal
    assert comp.figures["rms_error"] > 0.2 * sig.A_MEAN


def test_given_shift_overrides_the_estimate():
    sim = sig.simulation_result()
    tm = np.arange(0.0, 3.0, 2e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the given shift is right: no warning
        comp = compare_to_measurement(sim, (tm, sig.acceleration(tm, 0.12)), shift=-0.12)
    assert comp.shift == -0.12 and comp.dataset.attrs["shift_source"] == "given"
    assert abs(comp.figures["amplitude_error"]) < 1e-3


def test_an_offset_beyond_one_shuffle_period_is_warned():
    sim = sig.simulation_result(duration=4.0)
    tm = np.arange(0.0, 4.0, 2e-3)
    delay = 0.5  # one period is 1 / 2.9 Hz = 0.345 s
    with pytest.warns(ComparisonWarning, match="exceeds one shuffle period"):
        comp = compare_to_measurement(sim, (tm, sig.acceleration(tm, delay)))
    assert comp.shift == pytest.approx(-delay, abs=2e-3)
    assert abs(comp.figures["amplitude_error"]) < 0.01


@settings(max_examples=25, deadline=None)
@given(delay=st.floats(-0.3, 0.3), dt_meas=st.floats(5e-4, 5e-3), start=st.floats(0.0, 0.05),
       scale=st.floats(0.2, 5.0), offset=st.floats(-3.0, 3.0))
def test_estimate_within_one_sample_for_any_delay_rate_scale_and_level(delay, dt_meas, start,
                                                                        scale, offset):
    """The Pearson correlation ignores scale and level; the delay is found to one sample."""
    ts = np.arange(0.0, 3.0005, 1e-3)
    tm = np.arange(start, 3.0, dt_meas)
    est = estimate_shift(ts, sig.acceleration(ts), tm,
                         offset + scale * sig.acceleration(tm, delay))
    assert abs(est.delay - delay) < min(dt_meas, 1e-3)
    assert est.correlation > 0.99


def test_estimate_refuses_a_constant_signal():
    t = np.linspace(0.0, 1.0, 101)
    with pytest.raises(ParameterError, match="constant"):
        estimate_shift(t, np.sin(7 * t), t, np.full_like(t, 2.0))


@pytest.mark.parametrize("ratio", [0.2, 1.0, 2.0])
def test_lowpass_is_a_squared_butterworth_with_zero_phase(ratio):
    """A sine at f passes with the amplitude 1 / (1 + r^8) (4th-order Butterworth run forward
    and backward; digital by the bilinear transform, r = tan(pi f / f_s) / tan(pi f_c / f_s))
    and no phase shift; measured by projection on sin and cos over whole periods away from the
    record's ends."""
    fc, fs = 20.0, 1000.0
    f = ratio * fc
    t = np.arange(0.0, 4.0, 1 / fs)
    out = lowpass(t, np.sin(2 * np.pi * f * t), fc)
    mid = (t >= 1.0) & (t < 3.0)  # 2 s: whole periods of every f tested
    s = 2 * np.mean(out[mid] * np.sin(2 * np.pi * f * t[mid]))
    c = 2 * np.mean(out[mid] * np.cos(2 * np.pi * f * t[mid]))
    r = math.tan(math.pi * f / fs) / math.tan(math.pi * fc / fs)
    assert math.hypot(s, c) == pytest.approx(1 / (1 + r**8), rel=1e-3)
    assert abs(math.atan2(c, s)) < 1e-3


def test_lowpass_on_jittered_samples_keeps_the_slow_part_and_drops_the_fast():
    """Logger time stamps jitter by up to 30 % of the 1 ms step: 3 Hz passes (1 - 1e-5), 60 Hz
    goes (1 / (1 + 4^8) = 1.5e-5); what remains is the 3 Hz sine to the interpolation error."""
    rng = np.random.default_rng(0)
    t = 1e-3 * (np.arange(2001) + rng.uniform(-0.3, 0.3, 2001))
    y = np.sin(2 * np.pi * 3 * t) + 0.5 * np.sin(2 * np.pi * 60 * t)
    out = lowpass(t, y, 15.0)
    mid = (t > 0.3) & (t < 1.7)
    assert np.max(np.abs(out[mid] - np.sin(2 * np.pi * 3 * t[mid]))) < 2e-3


def test_lowpass_cutoff_must_be_below_nyquist():
    t = np.arange(0.0, 1.0, 1e-2)
    with pytest.raises(ParameterError, match="Nyquist frequency 50 Hz"):
        lowpass(t, np.sin(t), 60.0)
    with pytest.raises(ParameterError, match="positive"):
        lowpass(t, np.sin(t), -1.0)


def test_lowpass_removes_a_higher_mode_from_the_comparison():
    """A 35 Hz ripple (a higher drivetrain mode) on the measurement spoils the peak-to-peak; a
    12 Hz low-pass on both signals removes it (35 Hz passes with 1 / (1 + (35/12)^8) = 2e-4)."""
    sim = sig.simulation_result()
    tm = np.arange(0.0, 3.0, 1e-3)
    ripple = 0.3 * np.sin(2 * np.pi * 35.0 * tm)
    meas = (tm, sig.acceleration(tm, 0.12) + ripple)
    raw = compare_to_measurement(sim, meas)
    filtered = compare_to_measurement(sim, meas, lowpass_hz=12.0)
    assert abs(raw.figures["amplitude_error"]) > 0.05
    assert abs(filtered.figures["amplitude_error"]) < 0.01
    assert filtered.shift == pytest.approx(-0.12, abs=1e-3)
    assert filtered.dataset.attrs["lowpass_hz"] == 12.0


def test_time_in_ms_without_unit_is_flagged(tmp_path):
    """A time column in ms without a unit is read as seconds (the documented default): the
    'measurement' then steps 2 s per sample, and the warning says what probably happened."""
    sim = sig.simulation_result()
    tm = np.arange(0.0, 3.0, 2e-3)
    path = tmp_path / "run.csv"
    sig.write_csv(path, tm, sig.acceleration(tm, 0.12), "time,acc [m/s^2]", time_scale=1e3)
    ch = load_measurement(path)["acc"]
    assert ch.notes == ("'time' states no unit: taken as s (SI)",)
    with pytest.warns(ComparisonWarning) as record:
        comp = compare_to_measurement(sim, ch)
    messages = [str(w.message) for w in record]
    assert messages == comp.warnings
    assert any("cannot resolve the oscillation" in m for m in messages)
    assert all(m.endswith("name it 'time [ms]')") for m in messages[:2])
