"""Modal identification by the matrix pencil (drivetrain.analysis.identification), checked
against truths it does not compute: synthetic sums of damped modes whose parameters are set
here (noise-free: exact to rounding; with seeded white noise at a stated SNR: within stated
tolerances; bootstrap intervals that cover the truth as often as a binomial bound allows), and
the project's own non-linear tip-in against the damped eigenvalues of the linearised full model
(an independent route: the Jacobian of the right-hand side, not the time history)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import binom

import drivetrain
from drivetrain.analysis.identification import (
    MIN_SAMPLES,
    ModalIdentification,
    identify_modes,
    matrix_pencil_poles,
)
from drivetrain.errors import ParameterError

DOMINANT = (3.0, 0.05, 1.0, 0.4)  # damped frequency [Hz], damping ratio, amplitude, phase [rad]
WEAK = (11.0, 0.04, 0.3, -1.0)
OFFSET = 1.0


def ringing(t: np.ndarray, modes, offset: float = OFFSET) -> np.ndarray:
    """``offset + sum A exp(-zeta omega_n t) cos(2 pi f_d t + phi)``, ``omega_n = 2 pi f_d /
    sqrt(1 - zeta^2)``."""
    y = np.full(t.size, float(offset))
    for f, z, a, ph in modes:
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        y = y + a * np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t + ph)
    return y


def noisy(t: np.ndarray, modes, snr_db: float, seed: int) -> np.ndarray:
    """The ringing plus white noise; SNR = mean square of the modes (offset excluded) over the
    noise variance, over the record."""
    clean = ringing(t, modes, 0.0)
    sigma = math.sqrt(float(np.mean(clean**2)) / 10 ** (snr_db / 10))
    return clean + OFFSET + np.random.default_rng(seed).normal(0.0, sigma, t.size)


T3 = np.arange(0.0, 3.0, 0.005)  # 3 s at 200 Hz


def test_noise_free_recovery_is_exact():
    result = identify_modes(T3, ringing(T3, [DOMINANT, WEAK]), band=(0.5, 40), bootstrap=0)
    assert result.dataset.attrs["order"] == 5  # two modes (four poles) and the offset
    truth = np.array([DOMINANT, WEAK])
    assert np.allclose(result.frequencies_hz, truth[:, 0], rtol=1e-8, atol=0)
    assert np.allclose(result.damping_ratios, truth[:, 1], rtol=1e-8, atol=0)
    assert np.allclose(result.amplitudes, truth[:, 2], rtol=1e-8, atol=0)
    assert np.allclose(result.dataset["phase"].values, truth[:, 3], atol=1e-8)


def test_docstring_examples():
    import doctest

    from drivetrain.analysis import identification

    failures, tried = doctest.testmod(identification)
    assert tried > 0 and failures == 0


def test_pencil_poles_of_a_single_mode():
    t = np.arange(400) * 0.01
    s = matrix_pencil_poles(np.exp(-0.7 * t) * np.sin(9.0 * t), 0.01, 2)
    assert np.allclose(np.sort_complex(s), [-0.7 - 9j, -0.7 + 9j], atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_thirty_db_dominant_and_weak_mode(seed):
    result = identify_modes(T3, noisy(T3, [DOMINANT, WEAK], 30.0, seed), band=(0.5, 40),
                            bootstrap=0)
    i = result.dominant()
    assert abs(result.frequencies_hz[i] / DOMINANT[0] - 1) < 0.005
    assert abs(result.damping_ratios[i] / DOMINANT[1] - 1) < 0.10
    weak = np.flatnonzero(np.abs(result.frequencies_hz - WEAK[0]) < 0.02 * WEAK[0])
    assert weak.size == 1
    assert abs(result.damping_ratios[weak[0]] / WEAK[1] - 1) < 0.25
    assert result.frequencies_hz.size == 2  # no noise mode reported


def test_offset_and_step_do_not_enter_the_modes():
    """The same ringing on offsets of 0 and 1000 gives the same modes (a real pole at z = 1)."""
    clean = ringing(T3, [DOMINANT], 0.0)
    a = identify_modes(T3, clean, band=(0.5, 40), bootstrap=0)
    b = identify_modes(T3, clean + 1000.0, band=(0.5, 40), bootstrap=0)
    assert np.allclose(a.frequencies_hz, b.frequencies_hz, rtol=1e-7)
    assert np.allclose(a.damping_ratios, b.damping_ratios, rtol=1e-6)


@pytest.mark.slow  # 1,800 bootstrap fits: 3 s alone, minutes when BLAS threads contend
def test_bootstrap_intervals_cover_the_truth():
    """95 % percentile intervals: in N seeded trials at 20 dB the count of covering intervals is
    Binomial(N, p); under p = 0.95 fewer than the 0.1 % quantile would be a failure."""
    t = np.arange(0.0, 2.0, 0.005)
    n = 30
    hits_f = hits_z = 0
    for seed in range(n):
        result = identify_modes(t, noisy(t, [DOMINANT, WEAK], 20.0, 100 + seed),
                                band=(0.5, 40), bootstrap=60, seed=seed)
        i = result.dominant()
        lo, hi = result.dataset["frequency_ci"].values[i]
        zl, zh = result.dataset["damping_ci"].values[i]
        hits_f += bool(lo <= DOMINANT[0] <= hi)
        hits_z += bool(zl <= DOMINANT[1] <= zh)
    bound = binom.ppf(0.001, n, 0.95)
    assert hits_f >= bound and hits_z >= bound, (hits_f, hits_z, bound)


def test_the_bootstrap_is_seeded():
    y = noisy(T3, [DOMINANT], 20.0, 3)
    a = identify_modes(T3, y, band=(0.5, 40), bootstrap=10, seed=7)
    b = identify_modes(T3, y, band=(0.5, 40), bootstrap=10, seed=7)
    assert a == b
    c = identify_modes(T3, y, band=(0.5, 40), bootstrap=10, seed=8)
    assert not np.array_equal(a.dataset["frequency_ci"].values, c.dataset["frequency_ci"].values)


def test_decimation_keeps_the_poles():
    """10 s at 1 kHz with the band 0.5..20 Hz: filtered and decimated by 10, the same modes."""
    t = np.arange(0.0, 10.0, 0.001)
    y = ringing(t, [(3.0, 0.02, 1.0, 0.4), (11.0, 0.03, 0.3, -1.0)])
    result = identify_modes(t, y, band=(0.5, 20), bootstrap=0)
    assert result.dataset.attrs["decimation"] > 5
    assert np.allclose(result.frequencies_hz, [3.0, 11.0], rtol=1e-7)
    assert np.allclose(result.damping_ratios, [0.02, 0.03], rtol=1e-5)
    assert np.allclose(result.amplitudes, [1.0, 0.3], rtol=1e-5)


@settings(max_examples=15, deadline=None)
@given(scale=st.floats(1e-3, 1e3), shift=st.floats(-50.0, 50.0))
def test_scaling_and_time_shift(scale, shift):
    """Scaling the signal scales the amplitudes only; shifting the time origin changes nothing."""
    y = ringing(T3, [DOMINANT, WEAK])
    ref = identify_modes(T3, y, band=(0.5, 40), bootstrap=0)
    moved = identify_modes(T3 + shift, scale * y, band=(0.5, 40), bootstrap=0)
    assert np.allclose(moved.frequencies_hz, ref.frequencies_hz, rtol=1e-6)
    assert np.allclose(moved.damping_ratios, ref.damping_ratios, rtol=1e-5)
    assert np.allclose(moved.amplitudes, scale * ref.amplitudes, rtol=1e-5)


# -- limits (docs/guide/identification.md) ------------------------------------------------------
def test_limit_short_records():
    """1.5 periods of the 3 Hz mode (0.5 s) suffice at 30 dB; one period (0.35 s) does not."""
    ok = np.arange(0.0, 0.5, 0.005)
    result = identify_modes(ok, noisy(ok, [DOMINANT, WEAK], 30.0, 1), band=(0.5, 40),
                            bootstrap=0)
    assert np.any(np.abs(result.frequencies_hz / 3.0 - 1) < 0.005)
    short = np.arange(0.0, 0.35, 0.005)
    result = identify_modes(short, noisy(short, [DOMINANT, WEAK], 30.0, 1), band=(0.5, 40),
                            bootstrap=0)
    assert not np.any(np.abs(result.frequencies_hz / 3.0 - 1) < 0.005)
    with pytest.raises(ParameterError, match=f"at least {MIN_SAMPLES}"):
        identify_modes(T3[:MIN_SAMPLES - 1], ringing(T3[:MIN_SAMPLES - 1], [DOMINANT]))


def test_limit_close_modes():
    """Two modes 0.5 Hz apart in 3 s (1.5 / T) are resolved; 0.1 Hz apart (0.3 / T) are not."""
    resolved = [(3.0, 0.02, 1.0, 0.4), (3.5, 0.02, 0.7, -1.0)]
    result = identify_modes(T3, noisy(T3, resolved, 30.0, 1), band=(0.5, 40), bootstrap=0)
    assert np.allclose(result.frequencies_hz, [3.0, 3.5], rtol=0.005)
    assert np.allclose(result.damping_ratios, [0.02, 0.02], rtol=0.10)
    merged = [(3.0, 0.02, 1.0, 0.4), (3.1, 0.02, 0.7, -1.0)]
    result = identify_modes(T3, noisy(T3, merged, 30.0, 1), band=(0.5, 40), bootstrap=0)
    err = np.abs(result.damping_ratios / 0.02 - 1)
    assert result.frequencies_hz.size != 2 or np.max(err) > 0.10


def test_limit_low_snr():
    """At 10 dB the dominant mode is still within 0.5 % / 10 %; at 0 dB the weak mode is lost."""
    for seed in range(3):
        result = identify_modes(T3, noisy(T3, [DOMINANT, WEAK], 10.0, seed), band=(0.5, 40),
                                bootstrap=0)
        i = result.dominant()
        assert abs(result.frequencies_hz[i] / 3.0 - 1) < 0.005
        assert abs(result.damping_ratios[i] / 0.05 - 1) < 0.10
        result = identify_modes(T3, noisy(T3, [DOMINANT, WEAK], 0.0, seed), band=(0.5, 40),
                                bootstrap=0)
        assert not np.any(np.abs(result.frequencies_hz - WEAK[0]) < 0.02 * WEAK[0])


# -- the project's own tip-in --------------------------------------------------------------------
def _state_at(result, time):
    ds = result.dataset.sel(time=time, method="nearest")
    return result.model.state(
        twist={str(k): float(ds["twist"].sel(spring=k)) for k in ds["spring"].values},
        speed={str(k): float(ds["speed"].sel(dof=k)) for k in ds["dof"].values},
        vehicle_speed=float(ds["vehicle_speed"]))


def test_tip_in_against_the_linearised_model(vehicle):
    """Sideshaft torque (c7) of a 150 N*m tip-in in 1st gear, 0.55..1.2 s after a tip at 0.5 s:
    the shuffle and the c2 mode against the damped eigenvalues of the Jacobian. The damping of
    the shuffle grows as the car speeds up (tire slip), so the identified value is compared
    with the range of the linearised one over the window (+-10 %); frequencies within 1 %."""
    from drivetrain.simulation import TipIn, simulate
    from drivetrain.simulation.linearise import linearise

    run = simulate(vehicle, TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=1.2))
    t = run.dataset["time"].values
    ident = identify_modes(t, run.spring_torque("c7"), start=0.55, band=(1.0, 20.0),
                           bootstrap=0)
    lins = [linearise(run.model, _state_at(run, time)) for time in (0.55, 0.875, 1.2)]
    for mode in (0, 1):  # shuffle (c4 + c8) at 2.9 Hz, the c2 mode at 15.8 Hz
        f_lin = lins[1].frequencies_hz[mode]
        zetas = [lin.damping_ratios[mode] for lin in lins]
        hit = np.flatnonzero(np.abs(ident.frequencies_hz / f_lin - 1) < 0.01)
        assert hit.size == 1, (ident, f_lin)
        zeta = ident.damping_ratios[hit[0]]
        assert 0.9 * min(zetas) <= zeta <= 1.1 * max(zetas), (zeta, zetas)


# -- the result object -------------------------------------------------------------------------
def test_result_round_trip_dataframe_and_repr(tmp_path):
    result = identify_modes(T3, noisy(T3, [DOMINANT, WEAK], 30.0, 0), band=(0.5, 40),
                            bootstrap=10, channel="torque", unit="N*m")
    loaded = drivetrain.load_result(result.to_netcdf(tmp_path / "ident.nc"))
    assert isinstance(loaded, ModalIdentification) and loaded == result
    assert loaded.to_dict() == result.to_dict()
    frame = result.to_dataframe("frequency", "damping_ratio")
    assert len(frame) == result.frequencies_hz.size
    assert "Hz" in repr(result) and "torque" in repr(result)
    modes = result.to_dict()["modes"]
    assert set(modes[0]) >= {"frequency_hz", "damping_ratio", "amplitude", "frequency_ci_hz",
                             "damping_ci"}


def test_plot_draws_the_stabilisation_diagram():
    from matplotlib.figure import Figure

    result = identify_modes(T3, noisy(T3, [DOMINANT, WEAK], 30.0, 0), band=(0.5, 40),
                            bootstrap=0)
    fig = result.plot(Figure())
    ax_f, ax_z = fig.axes
    assert ax_f.get_ylabel() == "model order" and ax_z.get_xlabel() == "damping ratio [-]"
    stable = result.dataset["pole_stable"].values.astype(bool)
    assert stable.any() and (~stable).any()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"band": (5.0, 2.0)}, "LO < HI"),
    ({"band": (1.0, 500.0)}, "Nyquist"),
    ({"start": 10.0}, "after the end"),
    ({"start": 1.0, "end": 0.5}, "after the start"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        identify_modes(T3, ringing(T3, [DOMINANT]), **kwargs)


def test_the_largest_order_on_a_long_noisy_record():
    """Over-fitting by far (order 97 of at most 97) gives growing noise poles: no overflow, and
    the true mode is still there."""
    t = np.arange(0.0, 20.0, 0.005)
    result = identify_modes(t, noisy(t, [DOMINANT], 10.0, 2), order=97, bootstrap=3)
    assert np.all(np.isfinite(result.amplitudes))
    assert np.any(np.abs(result.frequencies_hz / DOMINANT[0] - 1) < 0.005)
    with pytest.raises(ParameterError, match="must be 1..97"):
        identify_modes(t, noisy(t, [DOMINANT], 10.0, 2), order=98)


def test_nan_gap_is_refused():
    y = ringing(T3, [DOMINANT])
    y[100:110] = np.nan
    with pytest.raises(ParameterError, match=r"not a number at t = 0.5 s"):
        identify_modes(T3, y)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(2, 3000), frac=st.floats(0.01, 1.0),
       offset=st.floats(-1e3, 1e3))
def test_the_hankel_gram_by_recursion_equals_the_product(seed, n, frac, offset):
    # the O(N L) Gram of the pencil's Hankel matrix against the plain product H^T H (both
    # branches: small matrices take the product, large ones the diagonal recursion)
    from numpy.lib.stride_tricks import sliding_window_view

    from drivetrain.analysis.identification import hankel_gram

    y = np.random.default_rng(seed).standard_normal(n) + offset
    cols = max(1, min(n, int(frac * n)))
    h = sliding_window_view(y, cols)
    exact = h.T @ h
    np.testing.assert_allclose(hankel_gram(y, cols), exact, rtol=0,
                               atol=1e-12 * np.max(np.abs(exact)))
