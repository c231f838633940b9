"""Issue 17: ``--resume`` notices an edited vehicle file (blocks computed with two different cars
ended in one summary); the digest covers the file's content. ``--resume`` of a finished sweep
with a changed spec is refused; with the same spec it prints the summary without recomputing."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.cli.sweep_cmd import partial_store
from drivetrain.errors import ParameterError
from drivetrain.sweep import evaluate as evaluate_module
from drivetrain.sweep import run
from drivetrain.vehicles.loader import REGISTRY

runner = CliRunner()


class Stop(Exception):
    pass


def _car(folder, c4: str = "3373 N*m/rad"):
    """A vehicle file: the reference vehicle with the rubber joint ``c4``."""
    text = REGISTRY.data_files()["reference-6cyl"].read_text()
    assert 'stiffness = "3373 N*m/rad"' in text
    path = folder / "my-car.toml"
    path.write_text(text.replace('stiffness = "3373 N*m/rad"', f'stiffness = "{c4}"', 1))
    return path


def _spec_file(folder, samples: int = 3000, seed: int = 2):
    path = folder / "spec.toml"
    path.write_text(f'''vehicle = "my-car.toml"
seed = {seed}
[design]
method = "montecarlo"
samples = {samples}
chunk = 1000
[parameters]
c4 = {{ dist = "lognormal", rel_sd = 0.05 }}
[[evaluate]]
kind = "modal"
use_case = "shuffle=1:1"
''')
    return path


def _interrupt_after_one_block(monkeypatch):
    original = evaluate_module.Problem.evaluate_block
    calls = []

    def once(self, start, stop, hook=None, u=None):
        if calls:
            raise Stop
        calls.append(start)
        return original(self, start, stop, hook, u)

    monkeypatch.setattr(evaluate_module.Problem, "evaluate_block", once)


def test_resume_refuses_an_edited_vehicle_file_api(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _car(tmp_path)
    spec = {"vehicle": "my-car.toml", "seed": 2,
            "design": {"method": "montecarlo", "samples": 3000, "chunk": 1000},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.05}},
            "evaluate": [{"kind": "modal", "use_case": "shuffle=1:1"}]}
    store = tmp_path / "s.zarr"

    def interrupt(done, total, samples):
        raise Stop

    with pytest.raises(Stop):
        run(spec, store=store, on_block=interrupt)
    _car(tmp_path, c4="10119 N*m/rad")  # edited between the two runs
    with pytest.raises(ParameterError, match="another content of the vehicle file"):
        run(spec, store=store, resume=True)
    _car(tmp_path)  # the same bytes again: resumes
    assert run(spec, store=store, resume=True).dataset.sizes["sample"] == 3000


def test_cli_resume_refuses_an_edited_vehicle_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _car(tmp_path)
    path = _spec_file(tmp_path)
    with monkeypatch.context() as m:
        _interrupt_after_one_block(m)
        runner.invoke(app, ["sweep", str(path), "-o", "result"])
    assert partial_store(tmp_path / "result").exists()
    _car(tmp_path, c4="10119 N*m/rad")
    out = runner.invoke(app, ["sweep", str(path), "-o", "result", "--resume"])
    assert out.exit_code == 2, out.output
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "--resume" in lines[0] and "my-car.toml" in lines[0], out.output
    assert "changed since" in lines[0]


def test_resume_of_a_finished_sweep(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _car(tmp_path)
    path = _spec_file(tmp_path, samples=2000)
    first = runner.invoke(app, ["sweep", str(path), "-o", "result", "--json"])
    assert first.exit_code == 0, first.output
    before = {p: p.stat().st_mtime_ns for p in (tmp_path / "result").rglob("*")}

    def no_sampling(self, *args, **kwargs):
        raise AssertionError("recomputed")

    monkeypatch.setattr(evaluate_module.Problem, "evaluate_block", no_sampling)
    same = runner.invoke(app, ["sweep", str(path), "-o", "result", "--resume", "--json"])
    assert same.exit_code == 0, same.output
    assert json.loads(same.stdout) == json.loads(first.stdout)  # the stored sweep's summary
    _spec_file(tmp_path, samples=2000, seed=9)  # another spec
    changed = runner.invoke(app, ["sweep", str(path), "-o", "result", "--resume"])
    assert changed.exit_code == 2, changed.output
    lines = changed.output.strip().splitlines()
    assert len(lines) == 1 and "finished" in lines[0] and "another sweep" in lines[0]
    _spec_file(tmp_path, samples=2000)
    _car(tmp_path, c4="10119 N*m/rad")  # the same spec, an edited vehicle
    edited = runner.invoke(app, ["sweep", str(path), "-o", "result", "--resume"])
    assert edited.exit_code == 2 and "changed since" in edited.output, edited.output
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "result").rglob("*")} == before
