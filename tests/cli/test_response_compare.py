"""``drivetrain response --compare`` (issue 18): the output folder and JSON, and bad input
(exit 2, one line naming the flag as typed, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app

runner = CliRunner()


@pytest.fixture(scope="module")
def runup(tmp_path_factory) -> Path:
    """12 s from 500 to 2000 rpm at 1 kHz: the reference's own c7 torque at order 1.5."""
    from drivetrain.response.order_comparison import model_runup
    from drivetrain.vehicles import load_vehicle

    t, rpm, torque = model_runup(load_vehicle("reference-6cyl"), 5, element="c7", order=1.5,
                                 rpm=(500.0, 2000.0), duration=12.0, sample_rate=1000.0,
                                 mean=200.0, noise=0.5, seed=4)
    path = tmp_path_factory.mktemp("runup") / "run.csv"
    path.write_text("time [s],n [rpm],torque [N*m]\n" + "".join(
        f"{a:.4f},{b:.4f},{c:.5f}\n" for a, b, c in zip(t, rpm, torque, strict=True)))
    return path


BASE = ["--speed-channel", "n", "--channel", "torque", "--element", "c7", "--gear", "5",
        "--order", "1.5"]


def test_json_and_output_folder(runup, tmp_path):
    out = tmp_path / "cmp"
    res = runner.invoke(app, ["response", "--compare", str(runup), *BASE, "--json", "-o",
                              str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "comparison.json", "comparison.nc", "comparison.png"]
    assert json.loads((out / "comparison.json").read_text()) == data
    assert data["element"] == "c7" and data["gear"] == 5 and data["order_label"] == "1.5"
    assert len(data["peaks"]) == 2 and all(p["matched"] for p in data["peaks"])
    for p in data["peaks"]:
        # the model's own run-up: within the order tracking's 2 % (the windows' smearing of
        # the fast run-up, 4 % at the DMF peak, is in the prediction through the windows too)
        assert abs(p["amplitude_difference_pct"]) < 2.0 and abs(p["speed_difference_pct"]) < 0.5
        assert p["predicted_tracked_amplitude_nm"] < p["predicted_amplitude_nm"]
        assert len(p["parameters"]) == 3
        assert {"name", "d_amplitude_nm", "d_speed_rpm", "amplitude_factor",
                "fit_factor"} <= set(p["parameters"][0])
    assert len(data["parameters"]) == 3
    from drivetrain.results import load_result

    assert load_result(out / "comparison.nc").to_dict() == data


@pytest.mark.parametrize(("extra", "drop", "words"), [
    ([], ["--speed-channel", "n"], ["--speed-channel", "needed with --compare"]),
    ([], ["--channel", "torque"], ["--channel", "needed with --compare"]),
    (["--channel", "nope"], ["--channel", "torque"], ["--channel", "nope", "n, torque"]),
    (["--channel", "n"], ["--channel", "torque"], ["--channel", "not a torque"]),
    (["--gear", "2"], [], ["--gear", "one gear at a time"]),
    (["--order", "3"], [], ["--order", "one order at a time"]),
    (["--element", "c2"], [], ["--element", "one spring at a time"]),
    (["--element", "c99"], ["--element", "c7"], ["--element", "c99", "no such spring"]),
    (["--rpm", "3000:6000:10"], [], ["--rpm", "3000:6000:10", "outside the measurement"]),
    (["--rpm", "600:1500:0"], [], ["--rpm"]),
    (["--top", "0"], [], ["--top"]),
    (["--rank-by", "luck"], [], ["--rank-by", "luck", "'gap', 'amplitude' or 'speed'"]),
])
def test_bad_input_is_one_line_and_writes_nothing(runup, tmp_path, extra, drop, words):
    argv = list(BASE)
    for i in range(0, len(drop), 2):
        j = argv.index(drop[i])
        del argv[j:j + 2]
    out = tmp_path / "res"
    res = runner.invoke(app, ["response", "--compare", str(runup), *argv, *extra, "-o",
                              str(out)])
    assert res.exit_code == 2, res.output
    lines = [line for line in res.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in res.output, res.output
    for word in words:
        assert word in lines[0], lines[0]
    assert not out.exists()


def test_measurement_flags_without_compare_are_refused(tmp_path):
    res = runner.invoke(app, ["response", "--speed-channel", "n", "-o", str(tmp_path / "r")])
    assert res.exit_code == 2 and "--speed-channel" in res.output and "--compare" in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_rank_by_amplitude_orders_by_the_amplitude_sensitivity(runup):
    res = runner.invoke(app, ["response", "--compare", str(runup), *BASE, "--rank-by",
                              "amplitude", "--top", "5", "--json"])
    assert res.exit_code == 0, res.output
    for p in json.loads(res.stdout)["peaks"]:
        sens = [abs(q["d_ln_amplitude"]) for q in p["parameters"]]
        assert sens == sorted(sens, reverse=True) and len(sens) == 5


def test_a_missing_file_is_one_line(tmp_path):
    res = runner.invoke(app, ["response", "--compare", str(tmp_path / "none.csv"), *BASE])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1, res.output
