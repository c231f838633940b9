"""Computed order tracking against synthetic run-ups whose order amplitudes and phases are known
in closed form (issue 18): constant orders, a resonance passage (single-degree-of-freedom
magnification), two orders through one mode, noise and speed jitter, a pulse channel, units;
invariants with hypothesis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.analysis.orders import OrderAnalysis, crank_phase, order_analysis, pulse_phase
from drivetrain.errors import ParameterError
from drivetrain.results import load_result

F0, ZETA = 60.0, 0.05  # Hz, damping ratio of the synthetic mode


class RunUp:
    """Linear run-up ``rpm(t) = n0 + (n1 - n0) t / T`` sampled at ``fs``; angle in closed form
    ``theta = w0 t + alpha t^2 / 2`` plus an optional jitter ``sum a_i sin(2 pi f_i t + p_i)``."""

    def __init__(self, n0: float, n1: float, duration: float, fs: float,
                 jitter: tuple[tuple[float, float, float], ...] = ()) -> None:
        self.t = np.arange(0.0, duration, 1.0 / fs)
        self.w0 = n0 * math.pi / 30.0
        self.alpha = (n1 - n0) * math.pi / 30.0 / duration
        self.jitter = jitter

    def theta(self, t: np.ndarray) -> np.ndarray:
        th = self.w0 * t + 0.5 * self.alpha * t**2
        for a, f, p in self.jitter:
            th = th + a * np.sin(2 * math.pi * f * t + p) - a * math.sin(p)
        return th

    def omega(self, t: np.ndarray) -> np.ndarray:
        w = self.w0 + self.alpha * t
        for a, f, p in self.jitter:
            w = w + a * 2 * math.pi * f * np.cos(2 * math.pi * f * t + p)
        return w

    def time_at(self, theta: np.ndarray) -> np.ndarray:
        """Inverse of the angle without jitter (quadratic formula)."""
        return (-self.w0 + np.sqrt(self.w0**2 + 2 * self.alpha * theta)) / self.alpha


def sdof(order: float, rpm: np.ndarray, zeta: float = ZETA) -> np.ndarray:
    """Complex single-DOF magnification 1 / (1 - r^2 + 2 i zeta r), r = f / F0."""
    r = order * rpm / 60.0 / F0
    return 1.0 / (1.0 - r**2 + 2j * zeta * r)


def signal(run: RunUp, terms: list[tuple[float, float, float | None]],
           zeta: float = ZETA) -> np.ndarray:
    """Sum of ``A |H| cos(k theta + phi + arg H)`` over ``(k, A, phi)`` terms (H = 1 if None)."""
    th = run.theta(run.t)
    rpm = run.omega(run.t) * 30 / math.pi
    x = np.zeros_like(th)
    for k, amp, phi in terms:
        h = sdof(k, rpm, zeta) if phi is None else np.ones_like(rpm) * np.exp(1j * phi)
        x += amp * np.abs(h) * np.cos(k * th + np.angle(h))
    return x


def analyse(run: RunUp, x: np.ndarray, orders, **kw) -> OrderAnalysis:
    theta = crank_phase(run.t, run.t, run.omega(run.t))
    return order_analysis(run.t, x, theta, orders, unit="N*m", **kw)


def wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def test_constant_orders_read_their_amplitude_and_phase():
    run = RunUp(1000, 5000, 10.0, 4000.0)
    x = 50.0 + signal(run, [(1.5, 2.0, 0.3), (3.0, 0.7, -1.0), (4.5, 0.2, 2.5)])
    res = analyse(run, x, [1.5, 3.0, 4.5])
    for j, (amp, phi) in enumerate([(2.0, 0.3), (0.7, -1.0), (0.2, 2.5)]):
        assert np.max(np.abs(res["amplitude"].values[j] / amp - 1)) < 1e-3
        assert np.max(np.abs(wrap(res["phase"].values[j] - phi))) < 1e-3
    a = res.dataset.attrs
    assert a["order_resolution"] == 1 / 8 and a["window"] == "hann" and a["overlap"] == 0.75
    assert a["enbw_orders"] == pytest.approx(1.5 / 8)
    # the window's speed is the mean speed over its revolutions: the closed form at its centre
    rpm_true = run.omega(res["time"].values) * 30 / math.pi
    assert np.max(np.abs(res["rpm"].values / rpm_true - 1)) < 2e-3


def _window_truth(run: RunUp, res: OrderAnalysis, order: float, zeta: float):
    """Per window: the true amplitude at the window's speed, the max/min ratio of the true
    amplitude over the window's revolutions, and the Hann-weighted mean of the true complex
    amplitude over the window (what an ideal windowed transform of the envelope gives)."""
    revs = res.dataset.attrs["revs"]
    centre = run.theta(res["time"].values)
    u = np.linspace(-0.5, 0.5, 513)[:-1]
    w = 0.5 + 0.5 * np.cos(2 * math.pi * u)
    th = centre[:, None] + 2 * math.pi * revs * u[None, :]
    rpm = run.omega(run.time_at(th)) * 30 / math.pi
    h = sdof(order, rpm, zeta)
    ratio = np.abs(h).max(axis=1) / np.abs(h).min(axis=1)
    mean = (w * h).sum(axis=1) / w.sum()
    return sdof(order, res["rpm"].values, zeta), ratio, mean


@pytest.mark.parametrize(("orders", "zeta", "calm_share"),
                         [((1.5,), 0.05, 0.99), ((1.5, 3.0), 0.05, 0.9), ((1.5,), 0.01, 0.85)],
                         ids=["one order", "two orders", "light damping"])
def test_resonance_passage_follows_the_single_dof_magnification(orders, zeta, calm_share):
    """Orders through a mode at 60 Hz: 1.5 at 2400 rpm, 3 at 1200 rpm; a run-up of 187.5 rpm/s,
    windows of 8 revolutions (about 37 rpm at 2400 rpm; the half-power band of the mode is
    2 zeta 2400 = 240 rpm at zeta 0.05, 48 rpm at zeta 0.01).

    Within 2 % amplitude and 0.02 rad of the magnification curve at the window's speed at every
    window over whose revolutions the true amplitude changes by at most 20 % (max/min <= 1.2;
    at zeta 0.05 that is every window of order 1.5 and 9 of 10 of order 3 (whose crossing at
    1200 rpm lies at the start, where the window spans more rpm); at zeta 0.01 the peak and its
    steep flanks, about 1 in 8 windows, are excluded), and within 1 % of the Hann-weighted mean
    of the true complex amplitude over the window (an ideal windowed transform of the envelope)
    at every window, peak included."""
    run = RunUp(1000, 4000, 16.0, 4000.0)
    x = signal(run, [(k, 10.0, None) for k in orders], zeta)
    res = analyse(run, x, list(orders))
    for j, k in enumerate(orders):
        h, ratio, mean = _window_truth(run, res, k, zeta)
        z = res["amplitude"].values[j] * np.exp(1j * res["phase"].values[j])
        calm = ratio <= 1.2
        assert calm.mean() >= calm_share
        assert np.max(np.abs(np.abs(z[calm]) / (10 * np.abs(h[calm])) - 1)) < 0.02
        assert np.max(np.abs(wrap(np.angle(z[calm]) - np.angle(h[calm])))) < 0.02
        assert np.max(np.abs(z / (10 * mean) - 1)) < 0.01
        peak = res["rpm"].values[np.argmax(np.abs(z))]
        assert peak == pytest.approx(60 * F0 / k, rel=0.02)


def test_noise_and_speed_jitter():
    """White noise of 5 % of the smaller order's amplitude on the torsional channel (per-sample
    SNR 23 dB for that order; the noise error of a window is about 0.3 % of it), a true speed
    fluctuation (the angle jitters by 0.05 rad at 3 and 7 Hz; the speed channel follows it) and
    white noise of 0.1 rpm on the speed channel: within 2 % amplitude, 0.02 rad phase. (The crank
    phase integrated from a noisy speed drifts as a random walk, sigma_theta = sigma_omega
    sqrt(T dt) = 5e-4 rad after these 10 s, times the order; 1 rpm of noise would cost 0.03 rad
    on order 3 at the end of the run.)"""
    rng = np.random.default_rng(18)
    run = RunUp(1000, 5000, 10.0, 4000.0, jitter=((0.05, 3.0, 0.4), (0.05, 7.0, 1.9)))
    x = signal(run, [(1.5, 2.0, 0.3), (3.0, 1.0, -1.0)]) + rng.normal(0, 0.05, run.t.size)
    speed = run.omega(run.t) + rng.normal(0, 0.1 * math.pi / 30, run.t.size)
    res = order_analysis(run.t, x, crank_phase(run.t, run.t, speed), [1.5, 3.0])
    for j, (amp, phi) in enumerate([(2.0, 0.3), (1.0, -1.0)]):
        assert np.max(np.abs(res["amplitude"].values[j] / amp - 1)) < 0.02
        assert np.max(np.abs(wrap(res["phase"].values[j] - phi))) < 0.02


def test_a_pulse_channel_gives_the_speed_channel_result():
    """A sinusoidal pick-up of 24 teeth (rising zero crossings at theta = 2 pi k / 24), its
    own 20 kHz time base; the same orders within 0.2 % and 2e-3 rad."""
    run = RunUp(1000, 3000, 6.0, 4000.0, jitter=((0.03, 5.0, 0.1),))
    x = signal(run, [(1.5, 2.0, 0.3), (3.0, 1.0, -1.0)])
    tp = np.arange(0.0, 6.0 + 1e-3, 1.0 / 20000.0)
    pulses = 2.5 + 2.5 * np.sin(24 * run.theta(tp))
    th_p = pulse_phase(run.t, tp, pulses, 24)
    th_s = crank_phase(run.t, run.t, run.omega(run.t))
    assert np.max(np.abs(th_p - th_s)) < 2e-3
    a = order_analysis(run.t, x, th_p, [1.5, 3.0])
    b = order_analysis(run.t, x, th_s, [1.5, 3.0])
    assert np.max(np.abs(a["amplitude"].values / b["amplitude"].values - 1)) < 2e-3
    assert np.max(np.abs(wrap(a["phase"].values - b["phase"].values))) < 2e-3


def test_a_lost_pulse_is_named_with_its_time():
    run = RunUp(1000, 1200, 2.0, 4000.0)
    tp = np.arange(0.0, 2.0, 1 / 20000.0)
    pulses = np.sin(12 * run.theta(tp))
    pulses[(tp > 1.0) & (tp < 1.05)] = -1.0
    with pytest.raises(ParameterError, match=r"lost at t = 1(\.0\d*)? s"):
        pulse_phase(run.t, tp, pulses, 12)


def test_non_positive_speed_is_named_with_its_time():
    t = np.linspace(0, 2, 2001)
    w = 100.0 - 80.0 * t  # crosses zero at 1.25 s
    with pytest.raises(ParameterError, match=r"not positive at t = 1\.25 s"):
        crank_phase(t, t, w)


def test_too_short_a_record_names_the_minimum():
    run = RunUp(1200, 1200, 0.2, 4000.0)  # 4 revolutions
    x = signal(run, [(1.5, 1.0, 0.0)])
    with pytest.raises(ParameterError, match=r"covers 4 revolutions.*at least 8 revolutions, "
                                             r"0\.4 s"):
        analyse(run, x, [1.5])


@settings(max_examples=12, deadline=None)
@given(amp=st.floats(0.01, 1e3), phi=st.floats(-3.1, 3.1), tau=st.floats(0.0, 2e-3),
       order=st.sampled_from([1.0, 1.5, 2.0, 3.0]), scale=st.floats(-5.0, 5.0))
def test_linearity_and_delay(amp, phi, tau, order, scale):
    """Linear in the signal (scaling scales the amplitude, a sign flips the phase by pi) and a
    time delay tau shifts the phase by -k omega tau at each window's speed."""
    run = RunUp(1500, 3000, 3.0, 2000.0)
    th = run.theta(run.t - tau)
    x = amp * np.cos(order * th + phi)
    res = analyse(run, x, [order])
    omega = res["rpm"].values * math.pi / 30
    expected = phi - order * omega * tau
    assert np.max(np.abs(res["amplitude"].values[0] / amp - 1)) < 2e-3
    assert np.max(np.abs(wrap(res["phase"].values[0] - expected))) < 2e-3
    if abs(scale) > 1e-3:
        scaled = analyse(run, scale * x, [order])
        assert np.allclose(scaled["amplitude"].values, abs(scale) * res["amplitude"].values,
                           rtol=1e-9)
        flip = 0.0 if scale > 0 else math.pi
        assert np.max(np.abs(wrap(scaled["phase"].values - res["phase"].values - flip))) < 1e-9


def test_result_round_trip_plots_and_repr(tmp_path):
    run = RunUp(1000, 3000, 4.0, 2000.0)
    res = analyse(run, signal(run, [(1.5, 2.0, 0.3)]), [1.5], labels=["1.50"], channel="torque",
                  speed_channel="n")
    path = res.to_netcdf(tmp_path / "orders.nc")
    back = load_result(path)
    assert isinstance(back, OrderAnalysis) and back == res
    assert back.labels == ["1.50"] and "order 1.50: peak 2" in repr(back)
    assert res["amplitude"].attrs["units"] == "N*m" and res["phase"].attrs["units"] == "rad"
    d = back.to_dict()["orders"]["1.50"]
    assert d["unit"] == "N*m" and len(d["rpm"]) == len(d["amplitude"]) == len(d["phase_rad"])
    assert len(res.to_dataframe("amplitude")) == res.dataset.sizes["window"]
    from drivetrain.vehicles import load_vehicle

    fig = res.plot(vehicle=load_vehicle("reference-6cyl"), gear=2)
    assert any("mode 1" in t.get_text() for t in fig.legends[0].get_texts())
    assert len(res.plot("cuts").axes) == 2


def test_close_orders_leak_in_windows_and_the_vold_kalman_filter_separates_them():
    """Orders 1.5 (2) and 1.6 (1), 0.1 apart: closer than 2/revs = 0.25, the windowed transform
    shows their beat (more than 10 % ripple on the weaker order), as documented; the joint
    Vold-Kalman filter (bandwidth 1 Hz) reads both within 2 % and 0.02 rad away from its end
    transients (the middle 80 % of the record)."""
    from drivetrain.analysis.orders import vold_kalman

    run = RunUp(1000, 3000, 10.0, 2000.0)
    x = signal(run, [(1.5, 2.0, 0.3), (1.6, 1.0, -1.0)])
    windowed = analyse(run, x, [1.5, 1.6])
    assert np.max(np.abs(windowed["amplitude"].values[1] - 1.0)) > 0.1
    theta = crank_phase(run.t, run.t, run.omega(run.t))
    amp, phase = vold_kalman(run.t, x, theta, [1.5, 1.6], bandwidth_hz=1.0)
    mid = slice(run.t.size // 10, 9 * run.t.size // 10)
    for j, (a, phi) in enumerate([(2.0, 0.3), (1.0, -1.0)]):
        assert np.max(np.abs(amp[j, mid] / a - 1)) < 0.02
        assert np.max(np.abs(wrap(phase[j, mid] - phi))) < 0.02
