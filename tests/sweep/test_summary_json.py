"""Issue 17: the printed summary with ``-o`` equals the JSON (it was all NaN: read lazily from the
store after it had been moved); ``--json`` is strict JSON (``null`` and a reason instead of NaN);
a sweep whose every sample fails exits 1 with one line naming the first failure."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.cli.sweep_cmd import partial_store
from drivetrain.sweep import evaluate as evaluate_module
from drivetrain.sweep import run
from sweep.support import modal_spec
from sweep.test_cli import _toml

runner = CliRunner()


def _strict(text: str):
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_printed_summary_with_out_equals_the_json_and_the_samples(tmp_path):
    spec = modal_spec(samples=3000, chunk=1000)
    path = tmp_path / "spec.toml"
    path.write_text(_toml(spec))
    out = tmp_path / "result"
    printed = runner.invoke(app, ["sweep", str(path), "-o", str(out)])
    assert printed.exit_code == 0, printed.output
    assert "nan" not in printed.output
    summary = _strict((out / "summary.json").read_text())
    reference = run(spec)  # in memory: the numbers the summary must show
    for name in ("shuffle", "boom"):
        line = next(x for x in printed.output.splitlines() if x.startswith(f"{name}: mean"))
        numbers = [float(v) for v in re.findall(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?", line)]
        mean, q05, q50, q95 = numbers[0], *numbers[-3:]
        entry = summary["outputs"][name]
        assert mean == pytest.approx(entry["mean_hz"], rel=5e-4)  # printed with 4 digits
        for q, printed_q in zip(("0.05", "0.5", "0.95"), (q05, q50, q95), strict=True):
            assert printed_q == pytest.approx(entry["quantiles_hz"][q], rel=5e-4)
            values = reference.values(name)
            assert entry["quantiles_hz"][q] == pytest.approx(
                float(np.quantile(values[np.isfinite(values)], float(q))), rel=1e-12)


def _fragile(threshold: float):
    """``_frequencies`` that fails for variants with c4 above ``threshold`` x nominal."""
    original = evaluate_module._frequencies

    def fragile(network, c, j, maps=None):
        index = list(network.spring_names).index("c4")
        if np.any(c[:, index] > threshold * fragile.nominal):
            raise ArithmeticError("the eigen-solution did not converge (forced)")
        return original(network, c, j, maps)

    return fragile


def test_json_is_strict_and_undefined_sobol_indices_say_why(tmp_path, monkeypatch):
    spec = modal_spec(method="saltelli", samples=64, chunk=None)
    path = tmp_path / "spec.toml"
    path.write_text(_toml(spec))
    fragile = _fragile(1.1)
    fragile.nominal = run(modal_spec(samples=1, chunk=None)).problem.vehicle.get("c4")
    monkeypatch.setattr(evaluate_module, "_frequencies", fragile)
    out = runner.invoke(app, ["sweep", str(path), "--json"])
    assert out.exit_code == 0, out.output
    data = _strict(out.stdout)  # raises on NaN or Infinity
    shuffle = data["outputs"]["shuffle"]
    assert all(v is None for row in shuffle["sobol"].values() for v in row.values())
    assert re.match(r"\d+ of \d+ samples failed; Sobol indices need every sample",
                    shuffle["sobol_reason"])
    assert data["failed"] > 0 and shuffle["mean_hz"] is not None
    text = runner.invoke(app, ["sweep", str(path)])
    assert "Sobol indices need every sample" in text.output and "nan" not in text.output


@pytest.mark.parametrize("with_out", [False, True])
def test_every_sample_failing_exits_1_naming_the_first_failure(tmp_path, monkeypatch,
                                                               with_out):
    spec = modal_spec(samples=40, chunk=20)
    path = tmp_path / "spec.toml"
    path.write_text(_toml(spec))
    fragile = _fragile(0.0)  # every variant fails
    fragile.nominal = 1.0
    monkeypatch.setattr(evaluate_module, "_frequencies", fragile)
    out_dir = tmp_path / "result"
    args = ["sweep", str(path), "--json", *(["-o", str(out_dir)] if with_out else [])]
    out = runner.invoke(app, args)
    assert out.exit_code == 1, out.output
    lines = out.output.strip().splitlines()
    assert len(lines) == 1, out.output
    assert "every one of the 40 samples failed; the first (sample 0): ArithmeticError: the " \
           "eigen-solution did not converge (forced)" in lines[0]
    assert not out_dir.exists() and not partial_store(out_dir).exists()
