"""The measured order cut against the predicted forced response (issue 18, "Comparison").

Synthetic run-ups are made from the model's own steady forced response (amplitude and phase of
the order over rpm on a linear run-up, ``model_runup``), once from the unmodified reference and
once with a hidden stiffness change. Checked against independent routes: the peaks of the
hidden model found by a dense-grid search of its amplitude (no refinement, no order tracking),
the peak sensitivities against central finite differences of re-solved peaks, and the joint
fit against the factor that was hidden.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drivetrain.analysis.orders import OrderAnalysis, crank_phase, order_analysis
from drivetrain.errors import ParameterError
from drivetrain.response import forced_response
from drivetrain.response.order_comparison import (
    OrderComparison,
    model_runup,
    order_comparison,
    peak_sensitivities,
)
from drivetrain.results import load_result
from drivetrain.vehicles import load_vehicle

GEAR, ORDER, ELEMENT, RPM = 5, 1.5, "c7", (500.0, 2000.0)
HIDDEN = 0.85  # c2 of the "measured" vehicle


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


def measured(vehicle, *, noise=1.0, seed=1, duration=30.0, fs=2000.0):
    t, rpm, torque = model_runup(vehicle, GEAR, element=ELEMENT, order=ORDER, rpm=RPM,
                                 duration=duration, sample_rate=fs, mean=200.0, noise=noise,
                                 seed=seed)
    theta = crank_phase(t, t, rpm * math.pi / 30.0)
    return order_analysis(t, torque, theta, [ORDER], unit="N*m", channel="torque",
                          speed_channel="n")


@pytest.fixture(scope="module")
def fast(car):
    """A fast (12 s), noise-free run-up of the unmodified model, tracked."""
    return measured(car, noise=0.0, duration=12.0, fs=1000.0)


@pytest.fixture(scope="module")
def same(car):
    return order_comparison(measured(car), car, GEAR, element=ELEMENT, order="1.5")


@pytest.fixture(scope="module")
def hidden(car):
    truth = car.modify(f"c2 *= {HIDDEN}")
    return truth, order_comparison(measured(truth, seed=2), car, GEAR, element=ELEMENT,
                                   order=1.5)


def dense_peaks(vehicle, lo=520.0, hi=1990.0, step=0.05):
    """Interior maxima of the c7 amplitude on a dense grid (no peak refinement)."""
    grid = np.arange(lo, hi, step)
    res = forced_response(vehicle, GEAR, orders=[ORDER], rpm=grid, refine=False,
                          superpose=False)
    a = res.amplitude(ELEMENT, ORDER, GEAR)
    i = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    return grid[i], a[i]


@pytest.mark.slow  # two run-ups of 30 s at 2 kHz, tracked and compared: ~7 s
def test_the_unmodified_model_agrees_within_the_order_tracking_accuracy(same, car):
    peaks = same.peaks()
    assert len(peaks) == 2 and all(p["matched"] for p in peaks)
    n_dense, a_dense = dense_peaks(car)
    np.testing.assert_allclose([p["predicted_rpm"] for p in peaks], n_dense, atol=0.05)  # grid
    np.testing.assert_allclose([p["predicted_amplitude_nm"] for p in peaks], a_dense, rtol=1e-6)
    for p in peaks:  # the spec is 2 % (the order tracking); measured 0.03 % and 0.4 %
        assert abs(p["amplitude_difference_pct"]) < 1.0, p
        assert abs(p["speed_difference_pct"]) < 0.3, p
    assert [p["mode_label"] for p in peaks] == ["DMF", "rubber joint + sideshafts"]


def test_the_prediction_through_the_windows_is_what_the_order_tracking_reads(car, fast):
    """A fast, noise-free run-up (12 s): the windows smear the DMF peak by 5 %; the prediction
    put through the same Hann average (``window_speeds``) equals the order tracking of the
    model's own signal at every window within 0.2 % (measured 0.07 %), an independent route
    (resampling to the crank angle, low-pass, FFT-free demodulation of the tracker)."""
    cmp = order_comparison(fast, car, GEAR, element=ELEMENT)
    d = cmp.dataset
    tracked = d["measured_amplitude"].values / d["predicted_tracked"].values - 1.0
    raw = d["measured_amplitude"].values / d["predicted_at_window"].values - 1.0
    assert np.max(np.abs(tracked)) < 2e-3
    assert np.max(np.abs(raw)) > 0.03  # the smearing the comparison removes
    for p in cmp.peaks():
        assert abs(p["amplitude_difference_pct"]) < 0.2 and abs(p["speed_difference_pct"]) < 0.1


@pytest.mark.slow
def test_a_hidden_stiffness_change_is_found_with_its_sign_and_size(hidden, car):
    truth, cmp = hidden
    peaks = cmp.peaks()
    assert len(peaks) == 2 and all(p["matched"] for p in peaks)
    n_true, a_true = dense_peaks(truth)  # the hidden model's peaks, an independent search
    n_model, a_model = dense_peaks(car)
    true_shift = n_true - n_model
    assert true_shift[0] < -30.0  # the softer DMF spring moves the DMF peak down by ~6 %
    for p, shift, at, am, nt in zip(peaks, true_shift, a_true, a_model, n_true, strict=True):
        assert abs(p["speed_difference_rpm"] - shift) < 0.005 * nt, (p, shift)
        assert abs(p["amplitude_difference_pct"] - 100 * (at / am - 1)) < 2.0, p
    assert peaks[0]["speed_difference_rpm"] < 0
    named = cmp.named_parameters(3)
    assert named[0]["name"] == "c2"
    assert named[0]["factor"] == pytest.approx(HIDDEN, abs=0.02)  # first order of a 15 % change
    assert named[0]["residual"] < 2.0 < named[1]["residual"]


def test_peak_sensitivities_match_finite_differences_of_re_solved_peaks(car):
    """d ln A* / d ln p and d ln n* / d ln p against central differences (step 1 %) of the
    peak re-found by a dense search around it, for stiffness, inertia and damper parameters."""
    res = forced_response(car, GEAR, orders=[ORDER], rpm=np.linspace(520, 1990, 400))
    system = res.systems[GEAR]
    rpm_peak = 661.9161525357868
    s = peak_sensitivities(system, ELEMENT, ORDER, rpm_peak, res.excitation)
    assert s["curvature"] < 0
    h = 0.01

    def peak(vehicle):
        grid = np.linspace(rpm_peak * 0.9, rpm_peak * 1.1, 40001)
        r = forced_response(vehicle, GEAR, orders=[ORDER], rpm=grid, refine=False,
                            superpose=False)
        a = r.amplitude(ELEMENT, ORDER, GEAR)
        i = int(np.argmax(a))
        return math.log(grid[i]), math.log(a[i])

    for name in ("c2", "j3", "c4", "c2.damping"):
        up, down = (peak(car.modify(f"{name} *= {math.exp(x)}")) for x in (h, -h))
        j = s["names"].index(name)
        fd_speed = (up[0] - down[0]) / (2 * h)
        fd_amp = (up[1] - down[1]) / (2 * h)
        # grid step 5e-6 relative: the speed difference is good to ~3e-4
        assert s["d_ln_speed"][j] == pytest.approx(fd_speed, abs=2e-3), name
        assert s["d_ln_amplitude"][j] == pytest.approx(fd_amp, abs=2e-3), name


@pytest.mark.slow
def test_a_first_order_factor_closes_the_gap_to_second_order(hidden, car):
    """Applying the joint factor of c2 to the model leaves a speed gap much smaller than the
    original one (the remainder is the first order's error and the measurement's)."""
    truth, cmp = hidden
    factor = cmp.named_parameters(1)[0]["factor"]
    n_fixed, _ = dense_peaks(car.modify(f"c2 *= {factor}"))
    n_true, _ = dense_peaks(truth)
    n_model, _ = dense_peaks(car)
    assert abs(n_fixed[0] - n_true[0]) < 0.15 * abs(n_model[0] - n_true[0])


def test_rankings_by_amplitude_and_speed_sort_their_sensitivity(car, fast):
    m = fast
    for by, var in (("amplitude", "d_ln_amplitude"), ("speed", "d_ln_speed")):
        cmp = order_comparison(m, car, GEAR, element=ELEMENT, rank_by=by)
        d = cmp.dataset
        for i in range(d.sizes["peak"]):
            order = np.argsort(d["rank"].values[i])
            values = np.abs(d[var].values[i][order])
            assert np.all(np.diff(values) <= 1e-12)


def test_result_round_trip_plot_json_and_repr(car, fast, tmp_path):
    import matplotlib.pyplot as plt

    same = order_comparison(fast, car, GEAR, element=ELEMENT)
    path = same.to_netcdf(tmp_path / "c.nc")
    back = load_result(path)
    assert type(back) is OrderComparison and back == same
    assert back.dataset.identical(same.dataset)
    assert json.dumps(back.to_dict(), sort_keys=True) == json.dumps(same.to_dict(),
                                                                    sort_keys=True)
    fig = back.plot()
    assert len(fig.axes) == 2 and len(fig.axes[0].get_lines()) >= 4
    plt.close(fig)
    text = repr(same)
    assert "peak DMF" in text and "rpm measured" in text
    assert json.loads(json.dumps(same.to_dict()))["peaks"][0]["parameters"]


@given(scale=st.floats(0.5, 2.0))
@settings(max_examples=6, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_scaling_the_measurement_scales_only_the_amplitude_differences(car, fast, scale):
    """Linearity: a measurement s times larger moves no peak and multiplies 1 + the relative
    amplitude difference by s; the amplitude-closing factor of every parameter becomes
    ``f s^(1 / S_A)``."""
    m = fast
    scaled = OrderAnalysis(m.dataset.copy(deep=True))
    scaled.dataset["amplitude"] = scaled.dataset["amplitude"] * scale
    a = order_comparison(m, car, GEAR, element=ELEMENT, rank_by="amplitude")
    b = order_comparison(scaled, car, GEAR, element=ELEMENT, rank_by="amplitude")
    for p, q in zip(a.peaks(), b.peaks(), strict=True):
        assert q["measured_rpm"] == pytest.approx(p["measured_rpm"], rel=1e-12)
        assert 1 + q["amplitude_difference_pct"] / 100 == pytest.approx(
            scale * (1 + p["amplitude_difference_pct"] / 100), rel=1e-10)
    s_a = a.dataset["d_ln_amplitude"].values
    fa, fb = a.dataset["amplitude_factor"].values, b.dataset["amplitude_factor"].values
    ok = np.isfinite(fa) & np.isfinite(fb)
    np.testing.assert_allclose(fb[ok], fa[ok] * scale ** (1.0 / s_a[ok]), rtol=1e-9)


def test_bad_arguments_are_parameter_errors(car, fast):
    m = fast
    with pytest.raises(ParameterError, match="no such spring"):
        order_comparison(m, car, GEAR, element="c99")
    with pytest.raises(ParameterError, match="not in the order analysis"):
        order_comparison(m, car, GEAR, element=ELEMENT, order="3")
    with pytest.raises(ParameterError, match="outside the measured speeds"):
        order_comparison(m, car, GEAR, element=ELEMENT, rpm="3000:6000:10")
    with pytest.raises(ParameterError, match="unknown ranking"):
        order_comparison(m, car, GEAR, element=ELEMENT, rank_by="luck")
