"""Every result type saves to netCDF and loads back with ``drivetrain.load_result`` to an equal
object: same class, identical dataset and state, and a ``plot()`` drawing the same data.

The comparison is made against the object as computed (not against the file), on the artists'
arrays of both figures (not on pixels): a state that did not survive the file would change the
data drawn or the dataset.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from foundation.helpers import paper_chain, serial_chain
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import drivetrain
from drivetrain.modal import modal_analysis, modal_sweep
from drivetrain.network import Differential, Gear, Inertia, Network, Spring
from drivetrain.results import DatasetResult, decode_state, encode_state


# -- helpers ---------------------------------------------------------------------------------------
def figure_data(fig) -> list:
    """What a figure draws, as arrays: per axes its lines, collections, patches, images, texts."""
    out = []
    for ax in fig.axes:
        out.append(("labels", ax.get_xlabel(), ax.get_ylabel(), ax.get_title()))
        out += [("line", np.asarray(line.get_xydata(), dtype=float)) for line in ax.get_lines()]
        for coll in ax.collections:
            out.append(("offsets", np.asarray(coll.get_offsets(), dtype=float)))
            arr = coll.get_array()
            if arr is not None:
                out.append(("array", np.asarray(arr, dtype=float)))
            out += [("path", np.asarray(p.vertices)) for p in coll.get_paths()]
        out += [("patch", np.asarray(p.get_path().vertices) @ np.eye(2)
                 if not hasattr(p, "get_bbox") else np.asarray(p.get_bbox().get_points()))
                for p in ax.patches]
        out += [("image", np.asarray(im.get_array(), dtype=float)) for im in ax.get_images()]
        out += [("text", t.get_text()) for t in ax.texts]
        legend = ax.get_legend()
        if legend is not None:
            out += [("legend", t.get_text()) for t in legend.get_texts()]
    return out


def assert_same_figure(fig_a, fig_b) -> None:
    a, b = figure_data(fig_a), figure_data(fig_b)
    assert len(a) == len(b) and len(a) > 1, "the figures draw different artists"
    for x, y in zip(a, b, strict=True):
        assert x[0] == y[0]
        if isinstance(x[1], np.ndarray):
            np.testing.assert_array_equal(x[1], y[1])
        else:
            assert x[1:] == y[1:]


def round_trip(result: DatasetResult, tmp_path, plot=lambda r: r.plot()) -> DatasetResult:
    """Save, load, and check class, data, state and plot; return the loaded object."""
    import matplotlib.pyplot as plt

    path = result.to_netcdf(tmp_path / f"{type(result).__name__}.nc")
    loaded = drivetrain.load_result(path)
    assert type(loaded) is type(result)
    assert loaded.dataset.identical(result.dataset)
    assert loaded.stored_dataset().identical(result.stored_dataset())
    assert loaded == result
    json.dumps(loaded.to_dict())  # JSON-ready
    assert json.dumps(loaded.to_dict(), sort_keys=True) == json.dumps(result.to_dict(),
                                                                      sort_keys=True)
    if plot is not None:
        fig_a, fig_b = plot(result), plot(loaded)
        assert_same_figure(fig_a, fig_b)
        plt.close(fig_a)
        plt.close(fig_b)
    return loaded


# -- the codec and the base class ------------------------------------------------------------------
state_values = st.recursive(
    st.none() | st.booleans() | st.integers(-2**62, 2**62) | st.text(max_size=8)
    | st.floats(allow_nan=False),
    lambda inner: st.lists(inner, max_size=3) | st.tuples(inner, inner)
    | st.dictionaries(st.text(max_size=4) | st.integers(-5, 5), inner, max_size=3),
    max_leaves=12)


@given(value=state_values)
@settings(max_examples=80, deadline=None)
def test_state_codec_is_exact_and_deterministic(value):
    text = encode_state(value)
    back = decode_state(text)
    assert back == value
    assert type(back) is type(value)
    assert encode_state(back) == text


def test_state_codec_keeps_networks_arrays_and_non_finite_floats():
    net = paper_chain(np.linspace(0.1, 0.8, 8), np.linspace(1e3, 8e3, 8), 3.5, 4.1)
    back = decode_state(encode_state({"net": net, "a": np.arange(6.0).reshape(2, 3),
                                      "x": (float("inf"), float("-inf"))}))
    assert back["net"].elements == net.elements
    np.testing.assert_array_equal(back["net"].stiffness_matrix(), net.stiffness_matrix())
    assert back["a"].shape == (2, 3) and back["a"].dtype == np.float64
    assert back["x"] == (float("inf"), float("-inf"))
    nan = decode_state(encode_state(float("nan")))
    assert isinstance(nan, float) and np.isnan(nan)


def test_base_result_keeps_attributes_netcdf_cannot_hold(tmp_path):
    import xarray as xr

    ds = xr.Dataset({"a": ("x", np.array([1.5, -2.0]), {"units": "m", "flag": True}),
                     "ok": ("x", np.array([True, False]))}, coords={"x": ["p", "§"]},
                    attrs={"none": None, "pair": (1, 2.5), "by_gear": {3: "third"},
                           "names": ["a", "b"], "yes": False})
    loaded = round_trip(DatasetResult(ds), tmp_path, plot=None)
    assert loaded.dataset.attrs["by_gear"] == {3: "third"}
    assert loaded.dataset["a"].attrs["flag"] is True


def test_load_result_names_the_file_when_it_is_no_result(tmp_path):
    import xarray as xr

    from drivetrain.errors import ParameterError

    with pytest.raises(ParameterError, match="no such file"):
        drivetrain.load_result(tmp_path / "missing.nc")
    path = tmp_path / "plain.nc"
    xr.Dataset({"a": ("x", [1.0])}).to_netcdf(path)
    with pytest.raises(ParameterError, match="plain.nc.*result_class"):
        drivetrain.load_result(path)
    xr.Dataset(attrs={"result_class": "os:system"}).to_netcdf(tmp_path / "evil.nc")
    with pytest.raises(ParameterError, match="not a drivetrain result class"):
        drivetrain.load_result(tmp_path / "evil.nc")


# -- modal -----------------------------------------------------------------------------------------
def _geared_free_network() -> Network:
    return Network([Inertia("engine", 0.2), Inertia("wheel_l", 1.3), Inertia("wheel_r", 1.1),
                    Spring("shaft", "engine", "gb", 900.0, damping=0.5),
                    Gear("g", "gb", "carrier", 3.2),
                    Differential("diff", "carrier", "wheel_l", "wheel_r")])


@given(j=st.lists(st.floats(1e-3, 5.0), min_size=1, max_size=6), data=st.data())
@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_modal_result_round_trips(tmp_path, j, data):
    c = data.draw(st.lists(st.floats(10.0, 1e6), min_size=len(j), max_size=len(j)))
    result = modal_analysis(serial_chain(j, c), groups={"c1": "first spring"})
    loaded = round_trip(result, tmp_path)
    np.testing.assert_array_equal(loaded.frequencies_hz, result.frequencies_hz)
    assert loaded.labels == result.labels


def test_modal_result_of_a_vehicle_and_of_a_free_network_round_trip(tmp_path):
    from drivetrain.vehicles import load_vehicle

    vehicle = load_vehicle("reference-6cyl")
    result = modal_analysis(vehicle, 2)
    loaded = round_trip(result, tmp_path)
    assert loaded.attrs == result.attrs and loaded.attrs["gear"] == 2
    assert loaded.to_dict() == result.to_dict()
    free = modal_analysis(_geared_free_network())
    # one spring, three inertias: whole-body rotation and the wheels' counter-rotation are free
    assert free.rigid_body_modes == 2
    assert round_trip(free, tmp_path).rigid_body_modes == 2


def test_modal_sweep_round_trips(tmp_path):
    net = serial_chain([1.0, 2.0, 0.5], [100.0, 300.0, 50.0])
    rng = np.random.default_rng(7)
    sweep = modal_sweep(net, stiffness=net.stiffness * rng.uniform(0.5, 2.0, (6, 3)),
                        backend="numpy")
    loaded = round_trip(sweep, tmp_path)
    assert loaded.network.elements == net.elements
    round_trip(sweep.tracked(), tmp_path)


# -- sensitivities and methodology -----------------------------------------------------------------
@pytest.fixture(scope="module")
def car():
    from drivetrain.vehicles import load_vehicle

    return load_vehicle("reference-6cyl")


@pytest.fixture(scope="module")
def sensitivities(car):
    from drivetrain.methodology import use_case_sensitivities

    return use_case_sensitivities(car)


def test_use_case_sensitivities_round_trip(tmp_path, sensitivities):
    loaded = round_trip(sensitivities, tmp_path, plot=lambda r: r.plot("inertia"))
    assert loaded.vehicle == sensitivities.vehicle
    assert loaded.use_cases == sensitivities.use_cases
    assert loaded.modes.keys() == sensitivities.modes.keys()
    for gear, modes in sensitivities.modes.items():
        assert loaded.modes[gear] == modes


def test_measure_ranking_keeps_its_levers_and_pairs(tmp_path, car, sensitivities):
    from drivetrain.methodology import rank_measures

    ranking = rank_measures(car, sensitivities=sensitivities)
    assert ranking.pairs and any(ranking.levers.values())
    loaded = round_trip(ranking, tmp_path)
    assert loaded.levers == ranking.levers  # lived only in memory before issue 13
    assert loaded.pairs == ranking.pairs
    assert loaded.groups == ranking.groups
    assert loaded.levers_table().equals(ranking.levers_table())
    assert loaded.pairs_table().equals(ranking.pairs_table())
    assert loaded.summary() == ranking.summary()


def test_tradeoff_pareto_and_target_variation_round_trip(tmp_path, car):
    from drivetrain.methodology import best_tradeoff, pareto_front, variation_for_targets

    trade = best_tradeoff(car, ["c7+c8", "c2"], max_factor=2.0)
    loaded = round_trip(trade, tmp_path)
    assert loaded.expression() == trade.expression() and loaded.limits == trade.limits
    front = pareto_front(car, ["c7+c8", "c2"], max_factor=3.0, points=7)
    assert round_trip(front, tmp_path).groups == front.groups
    fit = variation_for_targets(car, {"shuffle": 2.8, "cyclic_irregularity": 15.5},
                                ["c7+c8", "c2"])
    loaded = round_trip(fit, tmp_path)
    assert loaded.vehicle == fit.vehicle and loaded.original == fit.original
    assert loaded.group_factors == fit.group_factors and loaded.summary() == fit.summary()


def test_fit_result_and_prediction_round_trip(tmp_path, car):
    from drivetrain.sensitivity import compare_variation
    from drivetrain.sensitivity.fitting import FrequencyTarget, required_variation

    fit = required_variation(car, FrequencyTarget(gear=2, mode=1, frequency_hz=4.2), ["c7"])
    loaded = round_trip(fit, tmp_path)
    assert loaded.vehicle == fit.vehicle and loaded.scale == fit.scale
    assert loaded.modification() == fit.modification()
    mod = list(car.modifications)[0]
    round_trip(compare_variation(car, car.modify(mod), 2), tmp_path)


def test_campbell_round_trips(tmp_path, car):
    from drivetrain.methodology import campbell

    result = campbell(car, [1, 5], orders=[3.0, 1.5], from_rpm=0.0, points=31)
    loaded = round_trip(result, tmp_path)
    assert loaded.orders == result.orders


# -- simulation and measurement comparison ---------------------------------------------------------
@pytest.fixture(scope="module")
def tip_in(car):
    from drivetrain.simulation import TipIn, simulate

    return simulate(car, TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=0.6))


def test_simulation_result_round_trips_with_its_model(tmp_path, tip_in):
    loaded = round_trip(tip_in, tmp_path)
    assert loaded.model is not None
    assert encode_state(loaded.model) == encode_state(tip_in.model)
    y = np.concatenate([tip_in["twist"].values[-1], tip_in["speed"].values[-1],
                        tip_in["vehicle_speed"].values[-1:]])
    np.testing.assert_array_equal(loaded.model.energy(y[None, :]), tip_in.model.energy(y[None, :]))
    for kind in ("torques", "speeds", "slip"):
        round_trip(tip_in, tmp_path, plot=lambda r, k=kind: r.plot(k))


def test_linearisation_and_mode_comparison_round_trip(tmp_path, car, tip_in):
    from drivetrain.simulation.linearise import compare_with_simplified, linearise

    y = np.concatenate([tip_in["twist"].values[-1], tip_in["speed"].values[-1],
                        tip_in["vehicle_speed"].values[-1:]])
    lin = linearise(tip_in.model, y)
    loaded = round_trip(lin, tmp_path)
    np.testing.assert_array_equal(loaded.jacobian, lin.jacobian)
    assert loaded.vectors.dtype == lin.vectors.dtype
    np.testing.assert_array_equal(loaded.vectors, lin.vectors)
    round_trip(compare_with_simplified(car, [1]), tmp_path)


def test_measurement_comparison_round_trips(tmp_path, tip_in):
    from drivetrain.analysis.comparison import compare_to_measurement

    t = tip_in.time
    measured = tip_in["acceleration"].values * 1.05 + 0.01 * np.sin(40.0 * t)
    comp = compare_to_measurement(tip_in, (t + 0.01, measured))
    loaded = round_trip(comp, tmp_path)
    assert loaded.to_dict() == comp.to_dict() and loaded.figures == comp.figures


# -- forced response -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def response(car):
    from drivetrain.response import forced_response

    return forced_response(car, 5, orders=[1.5, 3.0], damping="elements", rpm="800:4000:200")


def test_forced_response_round_trips_with_its_systems(tmp_path, response):
    loaded = round_trip(response, tmp_path)
    assert loaded.orders == response.orders
    assert loaded.to_dict() == response.to_dict()
    assert_same_figure(loaded.plot_map("c7"), response.plot_map("c7"))
    # the linear systems came back: the sensitivities of the loaded result are the same numbers
    a = response.sensitivities("c7", order=1.5, rpm=(1500.0, 3000.0))
    b = loaded.sensitivities("c7", order=1.5, rpm=(1500.0, 3000.0))
    assert b.dataset.identical(a.dataset)
    round_trip(a, tmp_path)


def test_amplitude_measure_ranking_round_trips(tmp_path, car):
    from drivetrain.response.sensitivity import AmplitudeTarget, rank_by_amplitude

    target = AmplitudeTarget(element="c7", order=3.0, gear=5, rpm=(1500.0, 3000.0), points=21)
    round_trip(rank_by_amplitude(car, target), tmp_path)


# -- verification, time comparison, engine ---------------------------------------------------------
def test_verification_results_round_trip(tmp_path, car):
    from methodology.test_verification import FakeEngine

    from drivetrain.methodology.verification import verify_cyclic_irregularity, verify_shuffle

    variants = {"original": car, "mod1": car.modify("mod1")}
    shuffle = verify_shuffle(car, FakeEngine(), variants=variants, duration=1.2)
    loaded = round_trip(shuffle, tmp_path)
    assert loaded.metrics().equals(shuffle.metrics())
    ci = verify_cyclic_irregularity(car, FakeEngine(pulse=30.0), variants=variants,
                                    duration=1.5, settle=1.0)
    loaded = round_trip(ci, tmp_path)
    assert loaded.amplitudes().equals(ci.amplitudes())


def test_time_comparison_round_trips(tmp_path):
    """Its dataset alone is its state (no plot): built here with the documented variables."""
    import xarray as xr

    from drivetrain.response.verification import TimeComparison

    v = ["original", "mod1"]
    ds = xr.Dataset({name: ("variant", np.array(values)) for name, values in {
        "firing_order_nm": [120.0, 80.0], "all_orders_nm": [130.0, 85.0],
        "time_simulation_nm": [128.0, 84.0], "error_firing": [-0.06, -0.05],
        "error_all": [0.01, 0.012], "mode_hz": [47.0, 52.0], "ratio": [1.06, 0.96],
        "zeta": [0.05, 0.06], "amplification": [5.1, 4.0]}.items()},
        coords={"variant": v}, attrs={"shaft": "c7", "engine_speed_rpm": 1000.0, "gear": 5,
                                      "firing_order": 1.5, "excitation_hz": 25.0})
    comp = TimeComparison(ds)
    loaded = round_trip(comp, tmp_path, plot=None)
    assert loaded.summary() == comp.summary() and loaded.same_ranking() == comp.same_ranking()


def test_engine_result_round_trips(tmp_path):
    """Runs the engine model (its compiled kernel; cached after the first run)."""
    from drivetrain.engine import three_cylinder

    run = three_cylinder().tip_in(speed="2000 rpm", pedal_from=0.25, pedal_to=1.0, t_tip=0.1,
                                  duration=0.4)
    loaded = round_trip(run, tmp_path)
    for kind in ("manifold", "pv", "spectrum"):
        round_trip(run, tmp_path, plot=lambda r, k=kind: r.plot(k))
    np.testing.assert_array_equal(loaded.torque_series()[1], run.torque_series()[1])


def test_saving_twice_gives_the_same_bytes(tmp_path, car, sensitivities):
    """Determinism: the file is a function of the result (no time stamps, ordered state)."""
    from drivetrain.methodology import rank_measures

    for result in (modal_analysis(car, 2), rank_measures(car, sensitivities=sensitivities)):
        a = result.to_netcdf(tmp_path / "a.nc").read_bytes()
        b = result.to_netcdf(tmp_path / "b.nc").read_bytes()
        assert a == b


ROUND_TRIPPED = {
    # every result type, each with its round-trip test above
    "drivetrain.results:DatasetResult",
    "drivetrain.modal.analysis:ModalResult", "drivetrain.modal.analysis:ModalSweep",
    "drivetrain.methodology.sensitivities:UseCaseSensitivities",
    "drivetrain.methodology.measures:MeasureRanking",
    "drivetrain.methodology.tradeoff:TradeOff", "drivetrain.methodology.tradeoff:TargetVariation",
    "drivetrain.methodology.pareto:ParetoFront",
    "drivetrain.methodology.campbell:CampbellResult",
    "drivetrain.methodology.verification:ShuffleVerification",
    "drivetrain.methodology.verification:CyclicIrregularityVerification",
    "drivetrain.sensitivity.fitting:FitResult", "drivetrain.sensitivity.prediction:Prediction",
    "drivetrain.simulation.result:SimulationResult",
    "drivetrain.simulation.linearise:Linearisation",
    "drivetrain.simulation.linearise:ModeComparison",
    "drivetrain.analysis.comparison:MeasurementComparison",
    "drivetrain.response.result:ForcedResponse",
    "drivetrain.response.sensitivity:AmplitudeSensitivity",
    "drivetrain.response.sensitivity:AmplitudeMeasureRanking",
    "drivetrain.response.verification:TimeComparison",
    "drivetrain.engine.result:EngineResult",
    "drivetrain.sweep.result:SweepResult",
    # round-trip tests beside their analyses: tests/analysis/test_orders.py
    # (test_result_round_trip_plots_and_repr), tests/simulation/test_identification.py
    # (test_result_round_trip_dataframe_and_repr), tests/response/test_order_comparison.py
    # (test_result_round_trip_plot_json_and_repr)
    "drivetrain.analysis.orders:OrderAnalysis",
    "drivetrain.response.order_comparison:OrderComparison",
    "drivetrain.analysis.identification:ModalIdentification",
    # tests/foundation/test_model_updating.py (test_result_round_trips_plots_and_repr)
    "drivetrain.sensitivity.updating:ModelUpdate",
}


def test_sweep_result_round_trips_with_its_spec_and_errors(tmp_path):
    from drivetrain.sweep import run

    spec = {"vehicle": "reference-6cyl", "seed": 3,
            "design": {"method": "sobol", "samples": 64},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.1},
                           "c7": {"dist": "lognormal", "rel_sd": 0.1, "tie": ["c8"]}},
            "evaluate": [{"kind": "modal", "use_case": "shuffle=1:1"}]}
    result = run(spec)
    result.errors[5] = "a recorded failure"  # failures travel with the result
    loaded = round_trip(result, tmp_path)
    assert loaded.errors == {5: "a recorded failure"}
    assert loaded.problem.labels == result.problem.labels
    assert loaded.quantiles("shuffle") == result.quantiles("shuffle")
    round_trip(result, tmp_path, plot=lambda r: r.plot(kind="scatter"))


def test_every_result_type_has_a_round_trip_test():
    """A new result class must be added here together with its round-trip test."""
    import importlib
    import pkgutil

    from drivetrain.results import _REGISTRY

    for info in pkgutil.walk_packages(drivetrain.__path__, "drivetrain."):
        if ".cli" not in info.name and not info.name.endswith("__main__"):
            importlib.import_module(info.name)
    assert set(_REGISTRY) == ROUND_TRIPPED


def test_engines_are_stored_by_their_parameters():
    from drivetrain.engine import three_cylinder

    engine = three_cylinder()
    back = decode_state(encode_state({"engine": engine}))["engine"]
    assert type(back) is type(engine) and back.parameters == engine.parameters
    assert back.layout.n_cells == engine.layout.n_cells


def test_cli_json_is_the_results_to_dict(car, sensitivities):
    """``--json`` prints ``to_dict()`` of the result the library computes (no second dict)."""
    from typer.testing import CliRunner

    from drivetrain.cli import app
    from drivetrain.modal import modal_analysis as modal

    runner = CliRunner()
    printed = json.loads(runner.invoke(app, ["sensitivity", "--json"]).stdout)
    assert printed == json.loads(json.dumps(sensitivities.to_dict()))
    printed = json.loads(runner.invoke(app, ["modal", "--gear", "2", "--json"]).stdout)
    assert printed == json.loads(json.dumps(modal(car, 2).to_dict()))
