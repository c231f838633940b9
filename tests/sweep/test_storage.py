"""Zarr storage block by block: resume after an interruption recomputes only the missing blocks
and gives the uninterrupted numbers bit for bit; a failing sample is recorded, not fatal."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.sweep import evaluate as evaluate_module
from drivetrain.sweep import run
from drivetrain.sweep.storage import read_errors
from sweep.support import modal_spec


class Stop(Exception):
    pass


def _same(a, b) -> None:
    for name in ("log_factor", "shuffle", "boom"):
        assert np.array_equal(a.dataset[name].values, b.dataset[name].values, equal_nan=True)


@pytest.mark.parametrize("method", ["montecarlo", "sobol", "lhs"])
def test_resume_recomputes_only_missing_blocks_bit_for_bit(tmp_path, monkeypatch, method):
    spec = modal_spec(method=method, samples=5000, chunk=1000)
    reference = run(spec)
    store = tmp_path / "s.zarr"
    k = 2

    def interrupt(done, total, samples):
        if done == k:
            raise Stop

    with pytest.raises(Stop):
        run(spec, store=store, on_block=interrupt)
    stored = xr.open_zarr(store, consolidated=False)
    assert int(stored["done"].sum()) == k
    assert np.isnan(stored["shuffle"].values[k * 1000:]).all()  # nothing beyond k blocks

    evaluated: list[int] = []
    original = evaluate_module.Problem.evaluate_block

    def counting(self, start, stop, hook=None):
        evaluated.append(start)
        return original(self, start, stop, hook)

    monkeypatch.setattr(evaluate_module.Problem, "evaluate_block", counting)
    resumed = run(spec, store=store, resume=True)
    assert evaluated == [2000, 3000, 4000]
    _same(resumed, reference)
    # the store read back by xarray holds the same numbers
    again = xr.open_zarr(store, consolidated=False)
    assert np.array_equal(again["shuffle"].values, reference.values("shuffle"))


def test_resume_refuses_another_spec(tmp_path):
    store = tmp_path / "s.zarr"
    run(modal_spec(samples=2000, chunk=1000), store=store)
    with pytest.raises(ParameterError, match="another sweep"):
        run(modal_spec(samples=2000, chunk=1000, seed=99), store=store, resume=True)
    with pytest.raises(ParameterError, match="exists already"):
        run(modal_spec(samples=2000, chunk=1000), store=store)


@pytest.mark.slow
def test_failed_sample_is_recorded_and_the_sweep_continues(tmp_path, monkeypatch):
    """A kernel failure in a block (here forced for variants with c4 above 1.15 x nominal)
    fails only those samples, with the message; every other sample equals the clean run."""
    spec = modal_spec(samples=3000, chunk=1000)
    clean = run(spec)
    nominal = clean.problem.vehicle.get("c4")
    original = evaluate_module._frequencies

    def fragile(network, c, j, maps=None):
        index = list(network.spring_names).index("c4")
        if np.any(c[:, index] > 1.15 * nominal):
            raise ArithmeticError("the eigen-solution did not converge (forced)")
        return original(network, c, j, maps)

    monkeypatch.setattr(evaluate_module, "_frequencies", fragile)
    store = tmp_path / "s.zarr"
    result = run(spec, store=store)
    c4 = result.dataset["factor"].sel(parameter="c4").values
    should_fail = c4 > 1.15
    assert should_fail.any() and not should_fail.all()
    failed = result.dataset["failed"].values
    assert np.array_equal(failed, should_fail)
    first = int(np.flatnonzero(failed)[0])
    assert "did not converge (forced)" in result.errors[first]
    assert np.isnan(result.values("shuffle")[failed]).all()
    ok = ~failed
    assert np.array_equal(result.values("shuffle")[ok], clean.values("shuffle")[ok])
    assert set(read_errors(store)) == set(np.flatnonzero(failed).tolist())
    assert result.to_dict()["failed"] == int(failed.sum())
