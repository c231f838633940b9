"""Every sweep file under examples/sweeps reads and binds to its vehicle; the modal ones run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from drivetrain.sweep import load_spec, run
from drivetrain.sweep.evaluate import Problem

FILES = sorted((Path(__file__).resolve().parents[2] / "examples" / "sweeps").glob("*.toml"))


def test_there_are_examples():
    assert len(FILES) >= 3


@pytest.mark.parametrize("path", FILES, ids=[p.name for p in FILES])
def test_example_binds(path):
    problem = Problem(load_spec(path))
    assert problem.design.n_total > 0 and problem.outputs


@pytest.mark.parametrize("name", ["grid_dmf.toml", "morris_screening.toml"])
def test_modal_example_runs(name):
    result = run(next(p for p in FILES if p.name == name))
    assert not result.errors
    for output in result.output_names:
        assert np.all(np.isfinite(result.values(output)))
    data = result.to_dict()
    if name == "morris_screening.toml":
        shuffle = data["outputs"]["shuffle"]
        assert 0.0 <= shuffle["share_outside"] <= 1.0
        assert max(shuffle["morris"], key=lambda k: shuffle["morris"][k]["mu_star"]) == "c4"
