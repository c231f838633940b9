"""The explorer's state logic, checked without a browser against independent computations.

Truths used: ``modal_analysis`` of the same modification built another way (``with_values``),
the exact scaling law of the eigenproblem (every stiffness x a, every inertia x b: every
eigenfrequency x sqrt(a / b)), finite differences of the frequencies against phi / 2 (the
logarithmic derivative, paper eq. (20)), the crossing formula n = 60 f / k of a speed-independent
mode, a direct harmonic solve of the damped chain for the order cut, and the paper's published
frequencies of mod1 (2.8 Hz / 15.5 Hz, paper §4.4).
"""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import DrivetrainError, ModificationError, ParameterError
from drivetrain.explore.state import FACTOR_RANGE, ExplorerState
from drivetrain.modal import modal_analysis
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")


def frequencies(state: ExplorerState) -> np.ndarray:
    return state.frequency_table()["frequency_hz"]


def expected_table(vehicle) -> np.ndarray:
    return np.array([modal_analysis(vehicle, g).frequencies_hz
                     for g in range(1, vehicle.n_gears + 1)])


def test_unmodified_table_is_the_modal_analysis_of_every_gear():
    state = ExplorerState(CAR)
    np.testing.assert_array_equal(frequencies(state), expected_table(CAR))
    assert state.expression == ""


def test_slider_factors_match_the_same_values_set_directly():
    state = ExplorerState(CAR)
    state.set_factor("c7", 2.0)
    state.set_factor("j3", 0.5)
    state.set_factor("c3", 1.25)  # per gear: every gear's value scaled
    direct = CAR.with_values({"c7": 2.0 * CAR["c7"], "j3": 0.5 * CAR["j3"],
                              "c3": tuple(1.25 * v for v in CAR["c3"])})
    np.testing.assert_allclose(frequencies(state), expected_table(direct), rtol=1e-13)
    # the expression reproduces the state from the loaded vehicle
    again = CAR.modify(state.expression)
    np.testing.assert_array_equal(frequencies(state), expected_table(again))


def test_all_stiffnesses_and_inertias_scaled_obey_the_scaling_law():
    # K -> a K, M -> b M: w^2 -> (a / b) w^2 exactly (paper eq. (8))
    state = ExplorerState(CAR)
    a, b = 4.0, 0.25
    for item in state.sliders():
        if item.kind == "stiffness":
            state.set_factor(item.name, a)
        elif item.kind == "inertia":
            state.set_factor(item.name, b)
    np.testing.assert_allclose(frequencies(state), expected_table(CAR) * math.sqrt(a / b),
                               rtol=1e-9)


@settings(max_examples=15, deadline=None)
@given(st.sampled_from(["c2", "c4", "c7", "j3", "j5"]),
       st.floats(min_value=math.log10(FACTOR_RANGE[0]), max_value=math.log10(FACTOR_RANGE[1])))
def test_any_slider_position_gives_the_modal_analysis_of_that_value(name, log_factor):
    state = ExplorerState(CAR)
    state.set_factor(name, 10.0 ** log_factor)
    factor = state.factors.get(name, 1.0)
    direct = CAR.with_values({name: factor * CAR[name]})
    np.testing.assert_allclose(frequencies(state), expected_table(direct), rtol=1e-12)
    assert state.sliders()[state.slider_names.index(name)].value == pytest.approx(
        factor * CAR[name], rel=1e-15)


def test_reset_brings_back_the_loaded_vehicle():
    state = ExplorerState(CAR)
    state.set_factor("c2", 3.0)
    state.set_factor("c7", 0.3)
    state.reset("c2")
    assert state.factors == {"c7": 0.3}
    state.reset()
    np.testing.assert_array_equal(frequencies(state), expected_table(CAR))
    assert state.expression == ""


def test_mod1_preset_gives_the_paper_frequencies():
    # paper §4.4: mod1 moves shuffle (1st gear) to 2.8 Hz and the 5th-gear mode 2 to 15.5 Hz
    state = ExplorerState(CAR)
    state.apply_preset("mod1")
    assert state.cases["shuffle"].frequency_hz == pytest.approx(2.8, abs=0.05)
    assert state.cases["cyclic_irregularity"].frequency_hz == pytest.approx(15.5, abs=0.05)
    assert state.expression == CAR.modifications["mod1"][0]


@pytest.mark.parametrize("bad", ["c2*=", "c99*=2", "c2=1e20 N*m/rad", "c2=5 kg", "j3*=-1",
                                 "c2*=nan"])
def test_bad_expression_raises_and_keeps_the_state(bad):
    state = ExplorerState(CAR)
    state.set_factor("c7", 2.0)
    before = frequencies(state).copy(), state.expression, dict(state.factors)
    with pytest.raises(DrivetrainError):
        state.apply_expression(bad)
    np.testing.assert_array_equal(frequencies(state), before[0])
    assert (state.expression, state.factors) == before[1:]


@pytest.mark.parametrize("factor", [0.05, 11.0, float("nan"), float("inf")])
def test_factor_out_of_range_is_refused(factor):
    state = ExplorerState(CAR)
    with pytest.raises(ParameterError, match="factor"):
        state.set_factor("c2", factor)
    assert state.expression == ""


def test_phi_is_the_logarithmic_derivative_of_the_frequency():
    # d ln f / d ln c_k = phi_k / 2 (paper eq. (20)): central differences, step 1e-3
    state = ExplorerState(CAR)
    bars = state.sensitivity_bars("shuffle")
    h = 1e-3
    for k, spring in enumerate(bars["springs"]):
        f = [modal_analysis(CAR.modify(f"{spring}*={math.exp(s * h)}"), 1).frequencies_hz[0]
             for s in (-1, 1)]
        slope = (math.log(f[1]) - math.log(f[0])) / (2 * h)
        assert slope == pytest.approx(bars["phi"][k] / 2, abs=1e-6)
    assert bars["phi"].sum() == pytest.approx(1.0, abs=1e-12)
    assert bars["kappa"].sum() == pytest.approx(1.0, abs=1e-12)


def test_mode_shape_is_the_eigenvector_of_the_selected_mode():
    state = ExplorerState(CAR)
    state.set_gear(5)
    state.set_mode(2)
    shape = state.mode_shape()
    net = CAR.simplified(5)
    k, m = net.stiffness_matrix(), net.mass_matrix()
    x = shape["shape"]
    w2 = (2 * math.pi * shape["frequency_hz"]) ** 2
    np.testing.assert_allclose(k @ x, w2 * (m @ x), rtol=0, atol=1e-8 * np.abs(k @ x).max())
    assert np.max(np.abs(x)) == pytest.approx(1.0)


def test_campbell_crossings_agree_with_the_campbell_diagram():
    from drivetrain.methodology.campbell import campbell

    state = ExplorerState(CAR)
    state.set_gear(5)
    lines = state.campbell_lines()
    diagram = campbell(CAR, [5], variants={"original": CAR}, from_rpm=0, points=241)
    table = diagram.crossings()
    for c in lines["crossings"]:
        rows = table[(table["mode"] == c["mode"]) & (table["order"] == c["order"])]
        assert len(rows) == 1
        assert rows.iloc[0].speed_rpm == pytest.approx(c["speed_rpm"], rel=1e-9)
    assert len(lines["crossings"]) == len(table)


def test_order_cut_matches_a_direct_harmonic_solve():
    # (K - W^2 M + i W D) x = F e_node, spring torque (c + i W d) * twist; W = order * 2 pi n / 60
    state = ExplorerState(CAR)
    state.set_gear(3)
    state.set_order_cut(spring="c2", order=3.0, damping="elements")
    cut = state.order_cut(points=40)
    chain = CAR.simplified(3)
    names = list(chain.spring_names)
    k = chain.stiffness_matrix()
    m = chain.mass_matrix()
    d_values = np.array([CAR.value_in_gear(f"{n}.damping", 3) for n in names])
    c_values = chain.stiffness
    g = chain.twist_map  # twist of every spring from the coordinates
    dmat = g.T @ np.diag(d_values) @ g
    force = np.zeros(chain.n_dofs)
    force[list(chain.dofs).index(CAR.engine.torque_node)] = 100.0
    i = names.index("c2")
    for rpm, amp in zip(cut["rpm"][::7], cut["amplitude"][::7], strict=True):
        w = 3.0 * rpm * math.pi / 30.0
        x = np.linalg.solve(k - w * w * m + 1j * w * dmat, force)
        torque = (c_values[i] + 1j * w * d_values[i]) * (g[i] @ x)
        assert amp == pytest.approx(abs(torque), rel=1e-6)


def test_how_much_reaches_the_target_exactly():
    state = ExplorerState(CAR)
    result = state.how_much(2.8, "c4", case="shuffle")
    assert result["success"]
    moved = CAR.modify(result["expression"])
    assert modal_analysis(moved, 1).frequencies_hz[0] == pytest.approx(2.8, rel=1e-5)
    with pytest.raises(ParameterError, match="target"):
        state.how_much(-1.0, "c4")
    with pytest.raises(ParameterError, match="parameter"):
        state.how_much(2.8, "c4.damping")


def test_monte_carlo_quantiles_bracket_the_nominal_and_shrink_with_the_spread():
    state = ExplorerState(CAR)
    wide = state.monte_carlo(spread=0.05)
    q = wide["frequency_hz"]
    assert np.all(q[0] < wide["nominal_hz"]) and np.all(wide["nominal_hz"] < q[2])
    narrow = state.monte_carlo(spread=0.001)["frequency_hz"]
    np.testing.assert_allclose(narrow[1], wide["nominal_hz"], rtol=2e-3)
    assert np.all(narrow[2] - narrow[0] < (q[2] - q[0]) / 10)
    np.testing.assert_array_equal(state.monte_carlo(spread=0.05)["frequency_hz"], q)  # seeded


def test_save_writes_an_expression_and_a_vehicle_file_that_load(tmp_path):
    state = ExplorerState(CAR)
    state.apply_preset("mod2")
    state.set_factor("c2", 0.7)
    state.set_factor("c2.damping", 2.0)
    state.set_factor("j5", 1.3)
    files = state.save(tmp_path / "variant")
    expression = (tmp_path / "variant" / "modification.txt").read_text().strip()
    assert expression == state.expression
    saved = load_vehicle(tmp_path / "variant" / "vehicle.toml")
    for name, value in state.vehicle.values.items():
        assert saved.values[name] == value, name
    np.testing.assert_array_equal(expected_table(saved), frequencies(state))
    np.testing.assert_array_equal(expected_table(CAR.modify(expression)), frequencies(state))
    # the characteristic of c2 scaled with its stiffness: the time simulation accepts it
    saved.with_nonlinear_elements("c2")
    raw = tomllib.loads((tmp_path / "variant" / "vehicle.toml").read_text())
    assert "modifications" not in raw
    assert [p.name for p in files] == ["modification.txt", "vehicle.toml"]
    # saving again replaces the explorer's own files
    state.set_factor("c2", 0.8)
    state.save(tmp_path / "variant")
    assert (tmp_path / "variant" / "modification.txt").read_text().strip() == state.expression


def test_save_never_writes_over_a_foreign_file(tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "vehicle.toml").write_text("my own file\n")
    state = ExplorerState(CAR)
    state.set_factor("c7", 2.0)
    with pytest.raises(ParameterError):
        state.save(folder)
    assert (folder / "vehicle.toml").read_text() == "my own file\n"
    assert sorted(p.name for p in folder.iterdir()) == ["vehicle.toml"]


def test_gear_and_use_case_selection_are_checked():
    state = ExplorerState(CAR)
    with pytest.raises(ParameterError):
        state.set_gear(7)
    with pytest.raises(ParameterError):
        state.set_use_case("boom")
    with pytest.raises(ParameterError):
        state.set_order_cut(spring="c99")
    with pytest.raises(ParameterError):
        state.set_order_cut(damping="zeta=-1")
    assert state.gear == 1 and state.spring in CAR.simplified(1).spring_names


def test_unknown_preset_and_the_highlighted_use_cases():
    state = ExplorerState(CAR)
    with pytest.raises(ParameterError):
        state.apply_preset("mod9")
    assert state.frequency_table()["highlight"] == {(1, 1): "shuffle",
                                                   (5, 2): "cyclic_irregularity"}
    with pytest.raises(ModificationError):
        state.apply_expression("")
