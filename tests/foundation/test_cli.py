"""The command-line interface: modal tables and JSON, study and calibrate, and clear errors."""

import json
import re
from importlib import resources
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.modal import modal_analysis
from drivetrain.vehicles import load_vehicle

runner = CliRunner()
REFERENCE = Path(str(resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"))


def test_modal_json_for_scripts():
    result = runner.invoke(app, ["modal", "--gear", "5", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    f = data["frequencies_hz"]
    assert f == sorted(f)
    expected = modal_analysis(load_vehicle("reference-6cyl"), 5).frequencies_hz
    assert f[1] == expected[1]
    mode = data["modes"][1]
    assert set(mode) >= {"label", "phi", "kappa"}
    assert abs(sum(mode["phi"].values()) - 1) < 1e-9 and "c7" in mode["phi"]
    assert "j3" in mode["kappa"]


def test_modal_modify_applies_left_to_right():
    plain = json.loads(runner.invoke(app, ["modal", "--json", "--modify",
                                           "c2*=0.5, c7*=2, c8=c7"]).stdout)
    named = json.loads(runner.invoke(app, ["modal", "--json", "--modify", "mod1"]).stdout)
    assert plain["frequencies_hz"] == named["frequencies_hz"]
    assert abs(plain["frequencies_hz"][0] - 2.8) < 0.05


def test_modal_tables_for_people():
    result = runner.invoke(app, ["modal", str(REFERENCE), "--gear", "1"], env={"COLUMNS": "240"})
    assert result.exit_code == 0
    for text in ("frequency", "modal", "phi", "kappa", "shuffle", "sideshaft right"):
        assert text in result.stdout


def test_clear_errors_and_exit_code_2(tmp_path):
    bad = runner.invoke(app, ["modal", "--modify", "c2*0.5"])
    assert bad.exit_code == 2 and "cannot read assignment" in bad.output
    unknown = runner.invoke(app, ["modal", "--modify", "c77*=2"])
    assert unknown.exit_code == 2 and "unknown parameter 'c77'" in unknown.output
    gear = runner.invoke(app, ["modal", "--gear", "9"])
    assert gear.exit_code == 2 and "gear 9 does not exist" in gear.output
    missing = runner.invoke(app, ["modal", str(tmp_path / "none.toml")])
    assert missing.exit_code == 2 and "no such file" in missing.output


@pytest.mark.slow
def test_study_writes_the_report(tmp_path):
    # determinism (run twice, same bytes), figure formats and the time simulations of §4.5:
    # tests/methodology/test_report.py
    options = ["--format", "svg", "--no-interactive", "--no-simulate"]
    first = runner.invoke(app, ["study", "--out", str(tmp_path / "a"), *options])
    assert first.exit_code == 0, first.output
    files = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert {"summary.md", "study.json", "frequencies.csv", "paper_comparison.csv"} <= set(files)
    # not a terminal: plain progress lines, one per section
    assert re.search(r"^\[0/\d+\] Eigenfrequencies", first.output, flags=re.M), first.output
    payload = json.loads((tmp_path / "a" / "study.json").read_text())
    rows = payload["tables"]["paper_comparison"]
    assert len(rows) == 6 and all(abs(r["difference_hz"]) <= 0.05 for r in rows)


def test_calibrate_reproduces_the_reference_fit(tmp_path):
    result = runner.invoke(app, ["calibrate", "--json", "--out", str(tmp_path / "fit")])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["success"] and data["max_error_hz"] < 0.05
    assert (tmp_path / "fit" / "fitted-values.toml").exists()


def test_calibrate_inline_targets():
    result = runner.invoke(app, ["calibrate", "-t", "gear=1, mode=1, f=2.7 Hz", "-p", "c7+c8",
                                 "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert abs(data["targets"][0]["achieved_hz"] - 2.7) < 1e-6
    bad = runner.invoke(app, ["calibrate", "-t", "gear 1 mode 1", "-p", "c7"])
    assert bad.exit_code == 2 and "cannot read the target" in bad.output


def test_calibrate_exits_1_when_a_bound_stops_the_fit():
    # 10 Hz shuffle would need sideshafts far stiffer than the default factor range allows
    result = runner.invoke(app, ["calibrate", "-t", "gear=1, mode=1, f=10 Hz", "-p", "c7+c8"])
    assert result.exit_code == 1
    assert "not within tolerance" in result.output
