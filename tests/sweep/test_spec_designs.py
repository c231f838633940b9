"""Sweep file reading, distributions (against scipy.stats) and the designs' block streaming."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from drivetrain.errors import ParameterError
from drivetrain.sweep import load_spec
from drivetrain.sweep.designs import Design
from drivetrain.sweep.evaluate import Problem
from sweep.support import issue_toml, modal_spec


def test_issue_file_reads(tmp_path):
    spec = load_spec(issue_toml(tmp_path))
    assert spec.design.method == "saltelli" and spec.design.samples == 4096
    problem = Problem(spec)
    assert problem.labels == ["c4", "c7+c8", "j2", "j3"]
    assert problem.design.n_total == 4096 * (4 + 2)  # Saltelli, first and total order
    assert [o.name for o in problem.outputs] == ["shuffle"]


@pytest.mark.parametrize(("change", "key"), [
    ({"parameters": {"c4": {"dist": "gamma", "rel_sd": 0.1}}}, "parameters.c4"),
    ({"parameters": {"c99": {"dist": "lognormal", "rel_sd": 0.1}}}, "parameters.c99"),
    ({"parameters": {"c4": {"dist": "lognormal"}}}, "parameters.c4"),
    ({"parameters": {"c4": {"dist": "uniform", "low": 1.2, "high": 0.8}}}, "parameters.c4.high"),
    ({"parameters": {"c7": {"dist": "lognormal", "rel_sd": 0.1, "tie": ["c7"]}}}, "parameters.c7"),
    ({"design": {"method": "sobol", "samples": 0}}, "design.samples"),
])
def test_bad_input_names_the_key(change, key):
    spec = modal_spec() | change
    with pytest.raises(ParameterError) as err:
        Problem(load_spec(spec))
    assert f"'{key}" in str(err.value)


def test_absolute_bounds_with_units():
    spec = modal_spec(parameters={"c4": {"dist": "uniform", "low": "10 kN*m/rad",
                                         "high": "20 kN*m/rad"}})
    problem = Problem(load_spec(spec))
    c4 = problem.vehicle.get("c4")
    scatter = problem.scatters[0]
    assert scatter.low * c4 == pytest.approx(10e3) and scatter.high * c4 == pytest.approx(20e3)


@pytest.mark.parametrize("method", ["montecarlo", "sobol"])
@settings(max_examples=20, deadline=None)
@given(start=st.integers(0, 300), length=st.integers(0, 200))
def test_streamed_blocks_equal_the_whole_design(method, start, length):
    design = Design(method, 512, seed=7, dims=3)
    whole = design.block(0, 512)
    assert np.array_equal(design.block(start, start + length), whole[start:start + length])


def test_sobol_block_is_scipy_sobol():
    from scipy.stats import qmc

    design = Design("sobol", 256, seed=5, dims=2)
    ref = qmc.Sobol(2, scramble=True, seed=np.random.default_rng(5)).random(256)
    assert np.array_equal(design.block(0, 256), ref)


def test_lhs_one_point_per_stratum():
    u = Design("lhs", 200, seed=1, dims=3).block(0, 200)
    for col in u.T:
        assert sorted(np.floor(col * 200).astype(int)) == list(range(200))


def test_grid_is_the_full_factorial():
    spec = modal_spec(method="grid", chunk=None, parameters={
        "c4": {"levels": [0.9, 1.0, 1.1]}, "c2": {"levels": [0.5, 2.0]}})
    problem = Problem(load_spec(spec))
    x = problem.log_factors(problem.design.block(0, problem.design.n_total))
    got = {tuple(np.round(np.exp(row), 12)) for row in x}
    assert got == {(a, b) for a in (0.9, 1.0, 1.1) for b in (0.5, 2.0)}


@pytest.mark.parametrize(("entry", "reference"), [
    ({"dist": "lognormal", "rel_sd": 0.15}, stats.lognorm(0.15)),
    ({"dist": "normal", "rel_sd": 0.1}, stats.norm(1.0, 0.1)),
    ({"dist": "uniform", "low": 0.85, "high": 1.15}, stats.uniform(0.85, 0.3)),
    ({"dist": "loguniform", "low": 0.5, "high": 2.0}, stats.loguniform(0.5, 2.0)),
])
def test_factor_distributions_match_scipy(entry, reference):
    """Kolmogorov-Smirnov against scipy.stats: with 20000 samples a correct map fails with
    probability 1e-4 (p-value threshold), a wrong scale by a few percent always fails."""
    problem = Problem(load_spec(modal_spec(samples=20000, parameters={"c4": entry})))
    factor = np.exp(problem.log_factors(problem.design.block(0, 20000))[:, 0])
    assert stats.kstest(factor, reference.cdf).pvalue > 1e-4


def test_normal_tail_below_zero_is_a_failed_sample_not_a_crash():
    from drivetrain.sweep import run

    # the widest normal accepted (rel_sd = 1/3, NORMAL_MAX_REL_SD): P(1 + z / 3 <= 0) = Phi(-3)
    n = 30_000
    result = run(modal_spec(samples=n, chunk=None,
                            parameters={"c4": {"dist": "normal", "rel_sd": 1 / 3}}))
    failed = result.dataset["failed"].values
    expected = stats.norm.cdf(-3.0) * n
    assert abs(failed.sum() - expected) < 5 * math.sqrt(expected)
    assert np.all(np.isnan(result.values("shuffle")[failed]))
    assert np.all(np.isfinite(result.values("shuffle")[~failed]))
    assert "not positive" in result.errors[int(np.flatnonzero(failed)[0])]
