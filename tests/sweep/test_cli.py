"""``drivetrain sweep``: the issue's file with --json prints exactly the documented structure;
-o writes the folder (resumable store beside it while running); bad input exits 2 in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.cli.sweep_cmd import partial_store
from drivetrain.modal import modal_analysis
from drivetrain.sweep import run
from drivetrain.vehicles import load_vehicle
from sweep.support import issue_toml, modal_spec

runner = CliRunner()


def test_issue_file_json_structure(tmp_path):
    path = issue_toml(tmp_path)
    out = runner.invoke(app, ["sweep", str(path), "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.stdout)
    assert list(data) == ["outputs"]
    assert list(data["outputs"]) == ["shuffle"]
    shuffle = data["outputs"]["shuffle"]
    # the indices of ln f, as the report, the figure and the README give them
    assert list(shuffle) == ["mean_hz", "quantiles_hz", "sobol_of", "sobol"]
    assert shuffle["sobol_of"] == "ln shuffle"
    assert list(shuffle["quantiles_hz"]) == ["0.05", "0.5", "0.95"]
    assert list(shuffle["sobol"]) == ["c4", "c7+c8", "j2", "j3"]
    for entry in shuffle["sobol"].values():
        assert list(entry) == ["S1", "ST", "S1_conf", "ST_conf"]
        assert all(np.isfinite(list(entry.values())))
    # 5 % log scatter of four parameters moves the mean by far less than 1 %
    f0 = modal_analysis(load_vehicle("reference-6cyl"), 1).frequencies_hz[0]
    assert shuffle["mean_hz"] == pytest.approx(f0, rel=0.01)
    q = shuffle["quantiles_hz"]
    assert q["0.05"] < q["0.5"] < q["0.95"]
    assert sum(e["S1"] for e in shuffle["sobol"].values()) == pytest.approx(1.0, abs=0.05)


def test_out_folder_and_resume(tmp_path):
    spec = modal_spec(samples=3000, chunk=1000)
    path = tmp_path / "spec.toml"
    path.write_text(_toml(spec))
    out = tmp_path / "result"

    class Stop(Exception):
        pass

    def interrupt(done, total, samples):
        if done == 1:
            raise Stop

    with pytest.raises(Stop):  # an interrupted CLI run leaves exactly this store behind
        run(spec, store=partial_store(out), on_block=interrupt)
    refused = runner.invoke(app, ["sweep", str(path), "-o", str(out)])
    assert refused.exit_code == 2 and "--resume" in refused.output
    done = runner.invoke(app, ["sweep", str(path), "-o", str(out), "--resume"])
    assert done.exit_code == 0, done.output
    assert not partial_store(out).exists()
    assert {p.name for p in out.iterdir()} >= {"sweep.zarr", "summary.json", "histogram.png",
                                               "scatter.png"}
    stored = xr.open_zarr(out / "sweep.zarr", consolidated=False)
    assert np.array_equal(stored["shuffle"].values, run(spec).values("shuffle"))
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["outputs"]) == {"shuffle", "boom"}


@pytest.mark.parametrize(("args", "words"), [
    (["missing.toml"], "no such sweep file"),
    (["{spec}", "--resume"], "--resume needs --out"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, words):
    path = tmp_path / "spec.toml"
    path.write_text(_toml(modal_spec(samples=10, chunk=None)))
    out = runner.invoke(app, ["sweep", *[a.format(spec=path) for a in args]])
    assert out.exit_code == 2
    assert words in out.output
    assert "Traceback" not in out.output and len(out.output.strip().splitlines()) == 1


def test_bad_key_names_file_and_key(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(issue_toml(tmp_path).read_text().replace('dist = "lognormal", rel_sd = 0.05 }',
                                                             'dist = "beta", rel_sd = 0.05 }', 1))
    out = runner.invoke(app, ["sweep", str(path)])
    assert out.exit_code == 2
    assert "bad.toml" in out.output and "parameters.c4.dist" in out.output


def _toml(spec: dict) -> str:
    """Write the spec dictionaries of the tests as TOML (flat enough for this writer)."""
    def value(v):
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        return repr(v)

    lines = [f"vehicle = {value(spec['vehicle'])}", f"seed = {spec['seed']}", "[design]"]
    lines += [f"{k} = {value(v)}" for k, v in spec["design"].items()]
    lines.append("[parameters]")
    lines += [f"{k} = {value(v)}" for k, v in spec["parameters"].items()]
    for ev in spec["evaluate"]:
        lines.append("[[evaluate]]")
        lines += [f"{k} = {value(v)}" for k, v in ev.items()]
    return "\n".join(lines) + "\n"
