"""Model updating in the time domain (``drivetrain.sensitivity.updating``).

The truth is known independently of the fit: the measurement is the project's own tip-in of a
vehicle with hidden changes (factors chosen here), sampled on another time base with a known
offset and seeded white noise of known standard deviation. The covariance is checked against the
scatter of repeated fits over noise seeds (a Monte Carlo of the estimator), not against itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.io.measurements import load_measurement
from drivetrain.results import load_result
from drivetrain.sensitivity.updating import ModelUpdate, update_model
from drivetrain.simulation import CompiledSolver, TipIn, simulate
from drivetrain.vehicles import load_vehicle

LEAD = 0.3  # s: measured time = simulation time + LEAD, so the fitted shift is -LEAD
NOISE = 0.003  # m/s^2


@pytest.fixture(scope="module")
def car():
    return load_vehicle("reference-6cyl")


def _truth(car, change: str, duration: float = 2.5):
    ds = simulate(car.modify(change), TipIn(gear=1, vehicle_speed=5.0, duration=duration),
                  CompiledSolver(rtol=1e-10)).dataset
    return ds["time"].values, ds["acceleration"].values


def _measured(t_sim, a_sim, seed: int, rate: float = 500.0, span: float = 2.2):
    tm = np.round(np.arange(0.0, span, 1.0 / rate), 6)
    noise = np.random.default_rng(seed).normal(0.0, NOISE, tm.size)
    return tm, np.interp(tm - LEAD, t_sim, a_sim) + noise


def _csv(path, tm, am):
    rows = "".join(f"{a:.4f},{b:.7g}\n" for a, b in zip(tm, am, strict=True))
    path.write_text("time [s],acceleration [m/s^2]\n" + rows)
    return path


@pytest.mark.slow
def test_hidden_changes_recovered_within_the_interval(car, tmp_path):
    t_sim, a_sim = _truth(car, "c7*=1.3, c8*=1.3, c4.damping*=0.7")
    path = _csv(tmp_path / "tipin.csv", *_measured(t_sim, a_sim, seed=5))
    channel = load_measurement(path)["acceleration"]
    fit = update_model(car, channel, ["c7+c8", "c4.damping"], gear=1)
    truth = {"c7+c8": 1.3, "c4.damping": 0.7}
    for name, value in truth.items():
        lo, hi = fit.intervals[name]
        assert lo <= value <= hi, (name, lo, hi)
        assert hi / lo < 1.2  # an interval that says something
    assert fit.warnings == []
    assert abs(fit.dataset.attrs["shift_s"] + LEAD) < 1e-3
    # the residual is the noise: its estimate within 10 % of the known standard deviation
    assert abs(fit.dataset.attrs["noise_std"] / NOISE - 1) < 0.1
    assert fit.residual < 0.05 * fit.dataset.attrs["prior_rms"]
    assert abs(fit.correlations["c7+c8"]["c4.damping"]) < 0.5
    assert fit.dataset["correlation"].values.diagonal() == pytest.approx([1.0, 1.0])


@pytest.mark.slow
def test_interval_width_matches_the_scatter_over_noise_seeds(car):
    """z = (estimate - truth) / stated standard deviation over 12 noise seeds: mean z^2 is
    chi^2(12)/12, inside [0.37, 1.94] with 95 % probability if the covariance is right."""
    t_sim, a_sim = _truth(car, "c4.damping*=0.7")
    z = []
    for seed in range(12):
        fit = update_model(car, _measured(t_sim, a_sim, seed=100 + seed), ["c4.damping"],
                           gear=1, window=(0.7, 2.1))
        std = float(fit.dataset["std_log"].values[0])
        z.append((math.log(fit.factors["c4.damping"]) - math.log(0.7)) / std)
    mean_z2 = float(np.mean(np.square(z)))
    assert 0.37 < mean_z2 < 1.94, z


@pytest.mark.slow
def test_sideshafts_apart_are_not_identifiable(car):
    """c7 and c8 drive the two wheels symmetrically: a straight tip-in sees only their sum, so
    the two factors trade off exactly (the pair the warning must name)."""
    t_sim, a_sim = _truth(car, "c7*=1.3, c8*=1.3")
    fit = update_model(car, _measured(t_sim, a_sim, seed=2), ["c7", "c8"], gear=1)
    assert fit.correlations["c7"]["c8"] < -0.95
    told = [w for w in fit.warnings if "c7 and c8 cannot be told apart" in w]
    assert told, fit.warnings
    lo, hi = fit.intervals["c7"]
    assert hi > 10.0 * lo  # no interval to speak of
    # their product is identified: the sum of the logs sits at ln(1.3^2)
    total = math.log(fit.factors["c7"]) + math.log(fit.factors["c8"])
    assert abs(total - 2 * math.log(1.3)) < 0.01


@pytest.mark.slow
def test_springs_in_series_are_not_identifiable(car):
    """The rubber joint c4 and the sideshafts c7 + c8 carry the shuffle in series: the record
    sees mainly their series stiffness, so a fit of both trades one for the other."""
    t_sim, a_sim = _truth(car, "c7*=1.3, c8*=1.3")
    fit = update_model(car, _measured(t_sim, a_sim, seed=4), ["c4", "c7+c8"], gear=1)
    assert fit.correlations["c4"]["c7+c8"] < -0.95
    assert any("c4 and c7+c8 cannot be told apart" in w for w in fit.warnings), fit.warnings


def test_parameter_without_effect_is_named(car):
    """The linear tire has no relaxation: its length cannot be seen in the record."""
    t_sim, a_sim = _truth(car, "c7*=1.1", duration=1.6)
    fit = update_model(car, _measured(t_sim, a_sim, seed=3, span=1.4), ["tire.relaxation_length"],
                       gear=1, window=(0.7, 1.3))
    assert any("tire.relaxation_length has no visible effect" in w for w in fit.warnings)


def test_exact_prior_gives_unit_factors_and_the_offset(car):
    """A noise-free measurement of the prior itself, offset in time: factor 1, shift -LEAD."""
    t_sim, a_sim = _truth(car, "c7*=1", duration=1.6)
    tm = np.round(np.arange(0.0, 1.4, 0.002), 6)
    fit = update_model(car, (tm, np.interp(tm - LEAD, t_sim, a_sim)), ["c7+c8"], gear=1,
                       window=(0.7, 1.3))
    assert fit.factors["c7+c8"] == pytest.approx(1.0, abs=2e-4)
    assert fit.dataset.attrs["shift_s"] == pytest.approx(-LEAD, abs=1e-4)


@pytest.mark.slow
def test_result_round_trips_plots_and_repr(car, tmp_path):
    import matplotlib.pyplot as plt

    t_sim, a_sim = _truth(car, "c7*=1.2, c8*=1.2", duration=1.6)
    fit = update_model(car, _measured(t_sim, a_sim, seed=1, span=1.4), ["c7+c8"], gear=1,
                       window=(0.7, 1.3))
    back = load_result(fit.to_netcdf(tmp_path / "update.nc"))
    assert isinstance(back, ModelUpdate) and back == fit
    assert back.to_dict() == fit.to_dict()
    assert f"c7+c8: x{fit.factors['c7+c8']:.4f} (95 % interval" in repr(back)
    assert set(fit.to_dataset().data_vars) >= {"measured", "prior", "fitted", "factor"}
    fig = back.plot()
    assert [line.get_label() for line in fig.axes[0].lines] == ["measured", "prior model",
                                                                "fitted model"]
    plt.close(fig)
    # the fitted vehicle carries the factor
    assert back.apply(car).get("c8") == pytest.approx(car.get("c8") * fit.factors["c7+c8"])
    assert back.modification(4).startswith("c7*=1.2")  # 1.1995 to four digits
    # with modal residuals the modes travel too
    from drivetrain.sensitivity.updating import ModeTarget

    joint = update_model(car, _measured(t_sim, a_sim, seed=1, span=1.4), ["c7+c8"], gear=1,
                         window=(0.7, 1.3), modes=[ModeTarget(2.98, 0.1, 0.05, 0.02, 1.0)])
    again = load_result(joint.to_netcdf(tmp_path / "joint.nc"))
    assert again == joint and len(again.to_dict()["modes"]) == 1
    assert "identified: model" in repr(again)


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"parameters": ["c99"]}, "parameters"),
    ({"parameters": ["u3"]}, "parameters"),
    ({"parameters": ["c7", "c7"]}, "parameters"),
    ({"gear": 9}, "gear"),
    ({"window": (-1.0, 1.0)}, "window"),
    ({"window": (1.0, 0.5)}, "window"),
])
def test_bad_arguments_are_refused_before_simulating(car, kwargs, key):
    from drivetrain.errors import ParameterError

    tm = np.arange(0.0, 1.0, 0.01)
    args = {"parameters": ["c7+c8"], **kwargs}
    with pytest.raises(ParameterError) as info:
        update_model(car, (tm, np.sin(tm)), args.pop("parameters"), **args)
    assert info.value.key == key


def test_gap_in_an_array_is_refused(car):
    from drivetrain.errors import ParameterError

    tm = np.arange(0.0, 1.0, 0.01)
    y = np.sin(tm)
    y[40] = np.nan
    with pytest.raises(ParameterError, match="not finite"):
        update_model(car, (tm, y), ["c7+c8"])


def test_modal_residual_derivatives_of_springs_match_the_exact_phi(car):
    """The modal residuals difference the linearised full model's shuffle; for a spring that
    derivative is the chain's exact eq. (20), d ln f / d ln c_k = phi_k / 2 (the tires and the
    free vehicle change the inertias' shares, kappa, not the springs'): within 2 %."""
    from drivetrain.modal import modal_analysis
    from drivetrain.sensitivity.updating import _linearised

    modes = modal_analysis(car, 1)
    phi = dict(zip(modes.network.spring_names, modes.phi[:, 0], strict=True))

    def ln_f(vehicle):
        run = simulate(vehicle, TipIn(gear=1, vehicle_speed=5.0, duration=0.8),
                       CompiledSolver(rtol=1e-9))
        return math.log(_linearised(run, 0.55).frequencies_hz[0])

    h = 1e-3
    for name in ("c4", "c7"):
        v = car.get(name)
        d = (ln_f(car.with_values({name: v * math.exp(h)}))
             - ln_f(car.with_values({name: v * math.exp(-h)}))) / (2 * h)
        assert d == pytest.approx(phi[name] / 2, rel=0.02), name
