"""Every example script runs (as PyBaMM does for its examples)."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
ENGINE = {"engine_model.py", "verification.py"}  # run the engine kernel
LONG = {"anti_jerk.py"}  # 12 non-linear simulations, ~10 s
SCRIPTS = [pytest.param(name, marks=pytest.mark.slow) if name in ENGINE | LONG else name
           for name in sorted(p.name for p in EXAMPLES.glob("*.py"))]


@pytest.mark.parametrize("script", SCRIPTS)
def test_example_runs(script, capsys, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(EXAMPLES / script), run_name="__main__")
    assert capsys.readouterr().out.strip()
