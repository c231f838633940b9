"""How much to change, the best trade-off and the Pareto front: checked against exact re-solves
and against brute force."""

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from drivetrain.errors import ParameterError
from drivetrain.methodology import (
    best_tradeoff,
    non_dominated,
    pareto_front,
    resolve_use_cases,
    variation_for_targets,
)
from drivetrain.methodology.use_cases import default_use_cases
from methodology.support import eigen_rtol, frequencies, reference, scaled


def _dominated_brute(values):
    n = len(values)
    out = np.zeros(n, dtype=bool)
    for i in range(n):
        for j in range(n):
            if np.all(values[j] >= values[i]) and np.any(values[j] > values[i]):
                out[i] = True
                break
    return out


@settings(max_examples=150, deadline=None)
@given(arrays(float, st.tuples(st.integers(0, 40), st.integers(2, 3)),
              elements=st.integers(-4, 4).map(float)))
def test_non_dominated_against_brute_force(values):
    # small integers give many ties and duplicates
    assert np.array_equal(non_dominated(values), ~_dominated_brute(values))


def test_how_much_for_the_mod1_pair_to_reach_the_papers_values():
    car = reference()
    fit = variation_for_targets(car, {"shuffle": 2.8, "cyclic_irregularity": 15.5},
                                ["c7+c8", "c2"])
    assert fit.success
    modified = car.modify(fit.modification(12))  # independent: re-solve the modified vehicle
    assert frequencies(modified, 1)[0] == pytest.approx(2.8, abs=1e-7)
    assert frequencies(modified, 5)[1] == pytest.approx(15.5, abs=1e-7)
    factor = dict(zip(fit.dataset["parameter"].values, fit.dataset["factor"].values,
                      strict=True))
    assert factor["c7"] == factor["c8"]  # tied, symmetry kept as in eq. (22c)
    assert 1.8 < factor["c7"] < 2.1 and 0.45 < factor["c2"] < 0.56  # near eq. (22): x2, x0.5
    # one linear step of eq. (19) alone falls short (the paper's weakness, §4.4)
    assert abs(fit.dataset["first_order"].values[1] - 15.5) > 0.1


def test_unknown_use_case_in_targets():
    with pytest.raises(ParameterError, match="no such use case"):
        variation_for_targets(reference(), {"judder": 3.0}, ["c2"])


def _grid_objectives(car, groups, bound, points):
    """Brute force on scipy.linalg.eigh: sign ln(f / f0) of every grid point."""
    cases = resolve_use_cases(car, default_use_cases(car))
    axis = np.linspace(-bound, bound, points)
    rows = []
    for x in itertools.product(axis, repeat=len(groups)):
        factors = {n: math.exp(v) for g, v in zip(groups, x, strict=True) for n in g}
        variant = scaled(car, factors)
        rows.append([c.sign * math.log(frequencies(variant, c.gear)[c.index] / c.frequency_hz)
                     for c in cases])
    return np.array(rows)


def test_best_tradeoff_beats_every_point_of_a_grid():
    car = reference()
    trade = best_tradeoff(car, ["c7+c8", "c2"], max_factor=2.0)
    best = trade.dataset.attrs["balanced_improvement"]
    assert np.all(np.abs(trade.dataset["log_factor"].values) <= math.log(2.0) + 1e-12)
    grid = _grid_objectives(car, [("c7", "c8"), ("c2",)], math.log(2.0), 13)
    assert best >= float(np.max(np.min(grid, axis=1))) - 1e-9
    # and it is what the modified vehicle really does
    variant = car.modify(trade.expression(12))
    assert frequencies(variant, 1)[0] == pytest.approx(trade.dataset["achieved"].values[0])
    assert best > 0.1  # both frequencies move by more than 10 % the wanted way


@pytest.fixture(scope="module")
def front():
    return pareto_front(reference(), ["c7+c8", "c2"], max_factor=3.0, points=21)


def test_pareto_points_are_non_dominated_by_brute_force(front):
    objective = front.dataset["objective"].values
    on_front = front.dataset["pareto"].values
    assert np.array_equal(on_front, ~_dominated_brute(objective))
    assert 0 < on_front.sum() < len(on_front)


def test_pareto_grid_frequencies_are_exact(front):
    car = reference()
    d = front.dataset
    grid = _grid_objectives(car, [("c7", "c8"), ("c2",)], math.log(3.0), 21)
    # both sides are sign ln(f/f0) with the same f0, f from two eigensolvers, each within
    # eigen_rtol (LAPACK's bound) of the exact f; ln f errs by the relative error of f. Within
    # the factors 1/3..3 of the grid, w^2_max grows and w^2 falls at most 3-fold (Rayleigh's
    # quotient), so the bound of the nominal vehicle grows at most 9-fold
    cases = resolve_use_cases(car, default_use_cases(car))
    rtol = np.array([eigen_rtol(car, c.gear)[c.index] for c in cases])
    np.testing.assert_allclose(d["objective"].values, grid, rtol=0, atol=2 * 9 * rtol.max())
    centre = int(np.flatnonzero(np.all(d["log_factor"].values == 0.0, axis=1))[0])
    # the unchanged vehicle: two solvers, each within eigen_rtol
    assert np.all(np.abs(d["frequency"].values[centre] / d["original"].values - 1) <= 2 * rtol)
    assert np.all(d["mac"].values > 0.5) and np.all(d["mac"].values <= 1 + 1e-12)


def test_front_table_and_balanced_point(front):
    table = front.front()
    assert len(table) == int(front.dataset["pareto"].sum())
    assert list(table.columns[:2]) == ["c7+c8 factor", "c2 factor"]
    best = front.balanced()
    assert front.dataset["pareto"].values[best]


def test_pareto_needs_valid_sizes():
    with pytest.raises(ParameterError, match="max_factor"):
        pareto_front(reference(), ["c2"], max_factor=1.0)
    with pytest.raises(ParameterError, match="too many"):
        pareto_front(reference(), ["c2", "c4", "c5", "c6"], points=100)


def test_pareto_of_a_single_group_is_a_line():
    result = pareto_front(reference(), ["c2"], max_factor=2.0, points=11)
    assert result.dataset.sizes["variant"] == 11
    objective = result.dataset["objective"].values
    mask = ~_dominated_brute(objective)
    assert np.array_equal(result.dataset["pareto"].values, mask)



def _shuffle_at_upper_bound(car, names, bound):
    """Shuffle frequency with every named stiffness at ``bound`` times its value: by Rayleigh's
    quotient no stiffer chain within the bounds has a higher one (stiffening raises every
    eigenfrequency), so this is the most the variation can reach. Solved by scipy on the
    network's matrices, not by the fitting code."""
    return float(frequencies(scaled(car, {n: bound for n in names}), 1)[0])


def test_a_target_out_of_reach_is_not_offered_as_an_answer():
    car = reference()
    best = _shuffle_at_upper_bound(car, ["c4"], 10.0)
    target = best + 0.1  # provably out of reach within x/10
    fit = variation_for_targets(car, {"shuffle": target}, ["c4"], max_factor=10.0)
    assert not fit.success
    assert fit.limits == [("c4", "upper", pytest.approx(10.0))]
    assert fit.dataset["achieved"].values[0] == pytest.approx(best, rel=1e-9)
    text = repr(fit)
    assert "not reachable within bounds x/10" in text
    assert f"shuffle {best:.4g} Hz (target {target:g})" in text
    assert "limited by c4 at its upper bound x10" in text
    answer = fit.answer()
    assert answer.startswith("not reachable") and not answer.startswith("c4*=")
    assert fit.summary()[0] == answer


def test_a_reachable_target_gives_the_modification():
    car = reference()
    best = _shuffle_at_upper_bound(car, ["c4"], 10.0)
    car_shuffle = float(frequencies(car, 1)[0])
    target = 0.5 * (car_shuffle + best)
    fit = variation_for_targets(car, {"shuffle": target}, ["c4"], max_factor=10.0)
    assert fit.success and not fit.limits and fit.limit_text() == ""
    assert fit.answer(12) == fit.modification(12)
    assert frequencies(car.modify(fit.answer(12)), 1)[0] == pytest.approx(target, abs=1e-7)
    assert car_shuffle < target < best


def test_two_targets_one_group_names_the_conflict_not_a_bound():
    fit = variation_for_targets(reference(), {"shuffle": 2.8, "cyclic_irregularity": 15.5},
                                ["c2"])
    assert not fit.success and not fit.limits
    # lowering c2 lowers both frequencies (phi > 0 for both): they cannot move apart
    assert fit.answer().startswith("not reachable with c2")
    assert "2 targets conflict for 1 parameter group" in fit.limit_text()


def test_measures_cli_says_not_reachable(tmp_path):
    from typer.testing import CliRunner

    from drivetrain.cli import app

    car = reference()
    best = _shuffle_at_upper_bound(car, ["c4", "c7", "c8"], 10.0)
    target = f"shuffle={best + 0.2:.3f} Hz"
    result = CliRunner().invoke(app, ["measures", "--pair", "c4, c7+c8", "-t", target,
                                      "-t", "cyclic_irregularity=15.5", "-n", "1"],
                                env={"COLUMNS": "200"})
    assert result.exit_code == 0, result.output
    line = next(t for t in result.stdout.splitlines() if t.startswith("how much"))
    assert "not reachable within bounds x/10" in line and "limited by" in line
    assert "targets reached" not in result.stdout
    result = CliRunner().invoke(app, ["measures", "--pair", "c4, c7+c8", "-t", target,
                                      "-t", "cyclic_irregularity=15.5", "--json"])
    how = json.loads(result.stdout)["how_much"]
    assert not how["reached"] and how["answer"].startswith("not reachable")
    assert "upper bound" in how["limited_by"]


def test_tradeoff_summary_says_when_nothing_helps_every_use_case():
    car = reference()
    # c2 alone: the brute-force grid finds no factor that improves both use cases
    trade = best_tradeoff(car, ["c2"], max_factor=4.0)
    # the solvers' accuracy of the smallest improvement (LAPACK's eigenvalue bound n eps w^2_max
    # / w^2_1 with w^2_max / w^2_1 ~ 1.1e5 in 1st gear, plus SLSQP's ftol): ~1e-10, far below
    # any improvement worth reporting, far above the 1e-11 round-off that x = 1 comes back with
    accuracy = trade.dataset.attrs["improvement_accuracy"]
    assert 1e-11 < accuracy < 1e-9
    # the grid's x = 1 point differs from f0 only by eigensolver round-off (scipy.linalg.eigh
    # here, the chain solver there), bounded by that same accuracy
    grid = _grid_objectives(car, [("c2",)], math.log(4.0), 21)
    assert float(np.max(np.min(grid, axis=1))) <= accuracy
    assert abs(trade.dataset.attrs["balanced_improvement"]) <= accuracy
    assert trade.summary()[0].startswith("no variation of c2 within x/4 improves every use case")
    # the mod1 pair does: the summary gives the factor every use case moves by, and the bound
    trade = best_tradeoff(car, ["c7+c8", "c2"], max_factor=4.0)
    t = trade.dataset.attrs["balanced_improvement"]
    variant = car.modify(trade.expression(12))
    moves = [frequencies(variant, 1)[0] / frequencies(car, 1)[0],
             frequencies(car, 5)[1] / frequencies(variant, 5)[1]]  # raise shuffle, lower CI
    assert min(moves) == pytest.approx(math.exp(t), rel=1e-9)
    head = trade.summary()[0]
    assert f"at least a factor {min(moves):.4f}" in head
    assert trade.limits == [("c2", "lower", pytest.approx(0.25))]
    assert "held at the lower bound by c2" in head
