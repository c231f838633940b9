"""The simulative verification of §4.5: cycle means, the engine-drivetrain coupling, the
paper's findings with the detailed models."""

import math

import numpy as np
import pytest
import xarray as xr
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.methodology.verification import (
    cycle_mean_torque,
    one_cycle,
    verify_cyclic_irregularity,
    verify_shuffle,
)
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")


@given(mean=st.floats(-200, 400), a15=st.floats(0, 300), a3=st.floats(0, 300),
       phase=st.floats(0, 2 * math.pi))
@settings(max_examples=40, deadline=None)
def test_cycle_mean_of_engine_orders_is_the_mean(mean, a15, a3, phase):
    """Orders k with 2k integer repeat over a 4 pi cycle, so their cycle mean vanishes."""
    theta = np.radians(np.arange(0.0, 6 * 720.0 + 0.5, 1.0))
    torque = mean + a15 * np.cos(1.5 * theta + phase) + a3 * np.sin(3.0 * theta)
    out = cycle_mean_torque(theta, torque)
    # the trapezoidal rule is exact for these trigonometric polynomials on a uniform grid
    np.testing.assert_allclose(out, mean, atol=1e-9 * (1 + abs(mean) + a15 + a3))


def test_cycle_mean_of_a_ramp_lags_half_a_cycle_and_starts_with_the_first_cycle():
    theta = np.linspace(0.0, 40.0, 4001)
    torque = 3.0 * theta + 7.0
    out = cycle_mean_torque(theta, torque)
    later = theta >= 4 * math.pi
    # the mean of a ramp over the trailing cycle is the ramp half a cycle earlier (to the
    # accuracy of interpolating the integral between samples, h^2/8 * T')
    np.testing.assert_allclose(out[later], 3.0 * (theta[later] - 2 * math.pi) + 7.0, rtol=1e-6)
    np.testing.assert_allclose(out[~later], 3.0 * 2 * math.pi + 7.0, rtol=1e-6)


def test_cycle_mean_is_causal():
    theta = np.radians(np.arange(0.0, 4 * 720.0, 1.0))
    torque = np.where(theta < 8 * math.pi, 50.0, 150.0)  # a step after two cycles
    out = cycle_mean_torque(theta, torque)
    np.testing.assert_allclose(out[theta <= 8 * math.pi - 1e-9], 50.0, atol=1e-9)


def test_cycle_mean_rejects_bad_records():
    with pytest.raises(ParameterError, match="increase"):
        cycle_mean_torque(np.array([0.0, 2.0, 1.0] * 10), np.ones(30))
    with pytest.raises(ParameterError, match="shorter than one working cycle"):
        cycle_mean_torque(np.linspace(0, 1, 10), np.ones(10))


class FakeRun:
    """What the verification needs of an engine result: time, crank angle, torque."""

    def __init__(self, time, omega, torque):
        self.time = np.asarray(time, dtype=float)
        self.torque = np.asarray(torque, dtype=float)
        dt = np.diff(self.time, prepend=self.time[0])
        self.crank_angle = np.cumsum(np.asarray(omega) * dt) + 1e-9 * np.arange(self.time.size)
        self.dataset = xr.Dataset(attrs={"engine": "fake"})

    def torque_series(self):
        return self.time.copy(), self.torque.copy()


class FakeEngine:
    """A speed-dependent engine: T = before + (gain + slope * (omega - omega0)) after the tip-in
    (turbo-like: more torque at higher speed), plus a 1.5th-order pulsation in steady runs."""

    name = "fake"
    cylinders = 3

    def __init__(self, before=60.0, gain=80.0, slope=0.4, pulse=50.0):
        self.before, self.gain, self.slope, self.pulse = before, gain, slope, pulse
        self.omega0 = None
        self.calls = 0

    def torque(self, t, omega, pedal):
        return self.before + pedal * (self.gain + self.slope * (omega - self.omega0))

    def tip_in(self, *, speed, pedal_from, pedal_to, t_tip, duration):
        self.omega0 = speed  # rad/s
        t = np.arange(0.0, duration + 5e-5, 1e-4)
        pedal = np.interp(t, (t_tip, t_tip + 0.05), (pedal_from, pedal_to))
        omega = np.full_like(t, self.omega0)
        self.calls += 1
        return FakeRun(t, omega, self.torque(t, omega, pedal))

    def simulate(self, manoeuvre):
        t = np.arange(0.0, manoeuvre.duration + 5e-5, 1e-4)
        times, speeds, pedal_times, pedals = manoeuvre.arrays()
        omega = np.interp(t, times, speeds)
        pedal = np.interp(t, pedal_times, pedals)
        self.calls += 1
        return FakeRun(t, omega, self.torque(t, omega, pedal))

    def steady(self, *, speed, pedal, cycles):
        omega = speed  # rad/s
        period = 4 * math.pi / omega
        t = np.linspace(0.0, cycles * period, cycles * 720 + 1)
        theta = omega * t
        torque = 150.0 + self.pulse * np.cos(1.5 * theta)
        return FakeRun(t, np.full_like(t, omega), torque)


def test_engine_and_drivetrain_coupling_converges_to_a_consistent_pair():
    engine = FakeEngine()
    result = verify_shuffle(CAR, engine, variants={"original": CAR, "mod1": CAR.modify("mod1")},
                            duration=1.5, tolerance=1e-4, max_passes=12)
    d = result.dataset
    assert d.attrs["coupling_residual"] <= 1e-4
    assert d.attrs["coupling_passes"] >= 3  # the speed dependence needs iterations
    # consistency: the torque that drove the original is the engine's answer to its speed,
    # averaged over the trailing working cycle (cycle_mean_torque, tested above)
    t = d["time"].values
    pedal = np.interp(t, (0.5, 0.55), (0.25, 1.0))
    speed = d["engine_speed"].sel(variant="original").values
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(t))])
    answer = cycle_mean_torque(theta, engine.torque(t, speed, pedal))
    np.testing.assert_allclose(d["engine_torque"].values, answer, atol=2e-3 * engine.gain)
    # and every variant saw that same torque
    assert d["acceleration"].shape[0] == 2


@pytest.mark.slow
def test_shuffle_verification_reproduces_the_papers_findings_with_the_engine_model():
    from drivetrain.engine import three_cylinder

    result = verify_shuffle(CAR, three_cylinder(), duration=2.0)
    m = result.metrics().set_index("variant")
    # §4.5: mod1 raises the shuffle frequency and lowers the oscillation; mod2 marginally
    assert m.loc["mod1", "frequency"] > m.loc["mod2", "frequency"] > m.loc["original", "frequency"]
    assert m.loc["mod1", "peak_to_peak_relative"] < m.loc["original", "peak_to_peak_relative"]
    # the detailed model rings near its linearised shuffle mode, not the simplified chain's
    assert 2.6 < m.loc["original", "frequency"] < 3.2
    # nothing oscillates before the tip-in: the drivetrain starts in its steady state; what is
    # left is the engine's own slow settling (its cycle-mean torque drifts by a fraction of a
    # N m), three orders of magnitude below the shuffle
    acc = result["acceleration"].sel(variant="original").values
    before = acc[result["time"].values < 0.5]
    assert np.max(np.abs(before)) < 1e-3 * m.loc["original", "peak_to_peak"]


def test_cyclic_irregularity_is_linear_in_the_pulsation_and_zero_without_it():
    variants = {"original": CAR}
    low = verify_cyclic_irregularity(CAR, FakeEngine(pulse=20.0), variants=variants,
                                     duration=2.0, settle=1.5)
    high = verify_cyclic_irregularity(CAR, FakeEngine(pulse=40.0), variants=variants,
                                      duration=2.0, settle=1.5)
    none = verify_cyclic_irregularity(CAR, FakeEngine(pulse=0.0), variants=variants,
                                      duration=2.0, settle=1.5)
    a_low = low.amplitudes().values
    a_high = high.amplitudes().values
    np.testing.assert_allclose(a_high, 2 * a_low, rtol=0.02)  # a nearly linear drivetrain
    assert np.max(none.amplitudes().values) < 1e-3 * np.max(a_low)
    assert low.shaft == "c7"  # the default: the sideshaft on a rim


@pytest.mark.slow
def test_cyclic_irregularity_verification_with_the_engine_model():
    from drivetrain.engine import three_cylinder

    result = verify_cyclic_irregularity(CAR, three_cylinder())
    amp = result.dataset["amplitude"].sel(spring="c7")
    # §4.5: the amplitude falls with mod1 (paper 70 -> 30 N m), less with mod2 (Figure 16)
    assert float(amp.sel(variant="mod1")) < float(amp.sel(variant="mod2")) < float(
        amp.sel(variant="original"))
    # the excitation is the 1.5th order: the shaft torque repeats at 25 Hz at 1000 rpm
    torque = result.dataset["shaft_torque"].sel(variant="original").values
    t = result.dataset["time"].values
    spectrum = np.abs(np.fft.rfft(torque - torque.mean()))
    freqs = np.fft.rfftfreq(torque.size, t[1] - t[0])
    assert freqs[np.argmax(spectrum)] == pytest.approx(25.0, abs=1.0 / (t[-1] - t[0]) + 1e-9)


def test_one_cycle_of_a_steady_run():
    run = FakeEngine().steady(speed=1000.0 * math.pi / 30, pedal=1.0, cycles=3)
    t, torque, period = one_cycle(run)
    assert period == pytest.approx(0.12, rel=1e-6)  # 4 pi / (1000 rpm)
    assert 0.0 <= t[0] < 0.12 / 720 and t[-1] < period
    assert torque.size in (719, 720)


def test_verification_figures_have_a_line_per_variant():
    from drivetrain.plotting.verification import (
        amplitude_bars,
        cyclic_irregularity_figure,
        engine_torque_figure,
        shuffle_figure,
    )

    variants = {"original": CAR, "mod1": CAR.modify("mod1")}
    shuffle = verify_shuffle(CAR, FakeEngine(), variants=variants, duration=1.2)
    ci = verify_cyclic_irregularity(CAR, FakeEngine(), variants=variants, duration=1.5,
                                    settle=1.0)

    def gids(fig):
        return {a.get_gid() for ax in fig.axes for a in (*ax.lines, *ax.patches) if a.get_gid()}

    assert {"acceleration:original", "acceleration:mod1"} <= gids(shuffle_figure(shuffle))
    assert {"torque:resolved", "torque:drive"} <= gids(engine_torque_figure(shuffle))
    assert {"shaft:original", "shaft:mod1"} <= gids(cyclic_irregularity_figure(ci))
    bars = gids(amplitude_bars(ci))
    assert all(f"amplitude:{v}:{s}" in bars for v in variants for s in ("c2", "c7"))


@pytest.mark.slow
def test_verify_command(tmp_path):
    import json

    from typer.testing import CliRunner

    from drivetrain.cli import app

    result = CliRunner().invoke(app, ["verify", "--json", "-o", str(tmp_path / "v")])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    freq = {row["variant"]: row["frequency"] for row in data["shuffle"]}
    assert freq["mod1"] > freq["original"]
    amp = data["cyclic_irregularity"]["amplitude_Nm"]
    assert amp["mod1"]["c7"] < amp["original"]["c7"]
    assert (tmp_path / "v" / "shuffle.nc").exists()
    assert (tmp_path / "v" / "fig-shuffle.svg").exists()
    bad = CliRunner().invoke(app, ["verify", "--engine", "no-such-engine"])
    assert bad.exit_code == 2 and "no-such-engine" in bad.output
