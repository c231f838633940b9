"""``drivetrain calibrate --measurement``: the JSON it prints, the folder it writes, and bad
input (exit 2, one line naming the flag as typed, nothing written)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app

runner = CliRunner()
SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "data" / "make_tipin.py"


@pytest.fixture(scope="module")
def tipin(tmp_path_factory):
    """tipin.csv of the example script: hidden c7, c8 x 1.3 and c4.damping x 0.7."""
    folder = tmp_path_factory.mktemp("tipin")
    subprocess.run([sys.executable, str(SCRIPT), str(folder)], check=True, capture_output=True,
                   timeout=300)
    return folder / "tipin.csv"


def _one_line_error(result, *needles):
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert "Traceback" not in result.output
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.slow
def test_json_recovers_the_hidden_changes(tipin, tmp_path):
    out = tmp_path / "fit"
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "acceleration", "--gear", "1", "-p", "c7+c8", "-p",
                                 "c4.damping", "--json", "-o", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert set(data) >= {"parameters", "residual", "correlations", "warnings"}
    for name, truth in {"c7+c8": 1.3, "c4.damping": 0.7}.items():
        entry = data["parameters"][name]
        lo, hi = entry["ci"]
        assert lo <= truth <= hi and lo <= entry["factor"] <= hi, (name, entry)
    assert abs(data["correlations"]["c7+c8"]["c4.damping"]) < 0.5
    assert data["warnings"] == []
    assert abs(data["residual"] / 0.003 - 1) < 0.1  # the noise of the script
    assert {p.name for p in out.iterdir()} >= {"calibration.nc", "calibration.json",
                                               "calibration.png", "modification.txt"}


@pytest.mark.slow
def test_quick_fit_of_one_factor_on_a_window(tipin):
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "acceleration", "-p", "c7+c8", "--window", "0.9:1.6",
                                 "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    lo, hi = data["parameters"]["c7+c8"]["ci"]
    assert 1.2 < lo < hi < 1.4
    assert data["window_s"][0] >= 0.9 and data["window_s"][1] <= 1.6


def test_sideshaft_torque_channel_with_a_picked_variable(tipin):
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "sideshaft_torque", "--variable", "spring_torque[c7]",
                                 "-p", "c7+c8", "--window", "0.9:1.6", "--json"])
    assert result.exit_code == 0, result.output
    lo, hi = json.loads(result.stdout)["parameters"]["c7+c8"]["ci"]
    assert lo < 1.3 < hi


def _gap_file(path: Path) -> Path:
    t = np.round(np.arange(0.0, 1.0, 0.002), 6)
    rows = [f"{ti:.3f},{'nan' if i == 100 else f'{np.sin(ti):.5f}'}" for i, ti in enumerate(t)]
    path.write_text("time [s],acceleration [m/s^2]\n" + "\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(("args", "needles"), [
    (["--channel", "speed", "-p", "c7+c8"], ["--channel", "speed", "acceleration",
                                             "sideshaft_torque"]),
    (["--channel", "acceleration", "-p", "c99"], ["-p", "c99", "unknown parameter"]),
    (["--channel", "acceleration", "-p", "u3"], ["-p", "u3"]),
    (["--channel", "acceleration", "-p", "c7+c8", "--gear", "9"], ["--gear", "9", "1..6"]),
    (["--channel", "acceleration", "-p", "c7+c8", "--window", "1:9"],
     ["--window", "1:9", "outside the record"]),
    (["--channel", "acceleration", "-p", "c7+c8", "--window", "late"], ["--window", "late"]),
    (["--channel", "acceleration"], ["-p"]),
    (["--channel", "acceleration", "-p", "c7+c8", "--step", "100", "--torque", "trace.csv"],
     ["--torque"]),
    (["--channel", "acceleration", "-p", "c7+c8", "--variable", "spring_torque"],
     ["--variable", "spring_torque[c1]"]),
    (["--channel", "sideshaft_torque", "-p", "c7+c8"], ["sideshaft_torque", "N*m", "m/s^2"]),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tipin, tmp_path, args, needles):
    out = tmp_path / "never"
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), *args, "-o",
                                 str(out)])
    _one_line_error(result, *needles)
    assert not out.exists()


def test_gap_in_the_record_exits_2(tmp_path):
    path = _gap_file(tmp_path / "gap.csv")
    result = runner.invoke(app, ["calibrate", "--measurement", str(path), "--channel",
                                 "acceleration", "-p", "c7+c8", "-o", str(tmp_path / "never")])
    _one_line_error(result, "gap.csv", "nan")
    assert not (tmp_path / "never").exists()


def test_measurement_and_targets_do_not_mix(tipin):
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "-t",
                                 "gear=1, mode=1, f=3.1 Hz", "-p", "c7+c8"])
    _one_line_error(result, "--measurement")


def _identified(tipin, tmp_path, start, end, name="modes.json", bootstrap="100"):
    result = runner.invoke(app, ["identify", str(tipin), "--channel", "acceleration", "--start",
                                 start, "--end", end, "--band", "1:20", "--json",
                                 "--bootstrap", bootstrap])
    assert result.exit_code == 0, result.output
    path = tmp_path / name
    path.write_text(result.stdout)
    return path


@pytest.mark.slow
def test_modes_of_an_early_record_recover_the_sideshafts(tipin, tmp_path):
    """Modal residuals alone: the shuffle identified over 0.85..1.5 s (0.05..0.7 s after the
    tip-in) against the linearised model, the estimator's bias on the prior's own simulation
    taken off; hidden c7 + c8 x 1.3 inside the interval. Jointly with the time signal too."""
    modes = _identified(tipin, tmp_path, "0.85", "1.5")
    base = ["calibrate", "--measurement", str(tipin), "--channel", "acceleration", "-p",
            "c7+c8", "--modes", str(modes), "--json"]
    alone = runner.invoke(app, [*base, "--modes-only"])
    assert alone.exit_code == 0, alone.output
    data = json.loads(alone.stdout)
    lo, hi = data["parameters"]["c7+c8"]["ci"]
    assert lo <= 1.3 <= hi and hi / lo < 1.1, data["parameters"]
    (mode,) = data["modes"]
    assert abs(mode["fitted_hz"] / mode["identified_hz"] - 1) < 0.01
    assert data["warnings"] == []
    joint = json.loads(runner.invoke(app, base).stdout)
    lo, hi = joint["parameters"]["c7+c8"]["ci"]
    assert lo <= 1.3 <= hi


@pytest.mark.slow
def test_modes_of_a_long_tip_in_record_are_warned_unreliable(tipin, tmp_path):
    """Over 0.9..2.2 s the shuffle's damping doubles (tire slip as the car speeds up): the
    identification of the prior's simulation splits it, and the warning says so."""
    modes = _identified(tipin, tmp_path, "0.9", "2.2")
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "acceleration", "-p", "c7+c8", "--modes", str(modes),
                                 "--modes-only", "--json"])
    assert result.exit_code == 0, result.output
    assert any("modal residual is unreliable" in w
               for w in json.loads(result.stdout)["warnings"])


@pytest.mark.parametrize(("content", "needle"), [
    ('{"modes": []}', "no identified mode"),
    ("not json", "is not JSON"),
    ('{"modes": [{"frequency_hz": 3.0, "damping_ratio": 0.1, "amplitude": 1.0, '
     '"frequency_ci_hz": [null, null], "damping_ci": [null, null]}]}', "bootstrap"),
    ('{"modes": [{"frequency_hz": 0.5, "damping_ratio": 0.1, "amplitude": 1.0, '
     '"frequency_ci_hz": [0.4, 0.6], "damping_ci": [0.05, 0.15]}]}', "no mode of the model"),
])
def test_bad_modes_file_exits_2(tipin, tmp_path, content, needle):
    path = tmp_path / "modes.json"
    path.write_text(content)
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "acceleration", "-p", "c7+c8", "--modes", str(path),
                                 "--modes-only"])
    _one_line_error(result, "--modes", needle)


def test_modes_only_needs_modes(tipin):
    result = runner.invoke(app, ["calibrate", "--measurement", str(tipin), "--channel",
                                 "acceleration", "-p", "c7+c8", "--modes-only"])
    _one_line_error(result, "--modes-only")


@pytest.mark.slow
def test_make_tipin_is_deterministic_and_never_replaces_a_file(tipin, tmp_path):
    def run(folder):
        return subprocess.run([sys.executable, str(SCRIPT), str(folder)], capture_output=True,
                              text=True, timeout=300)

    again = run(tipin.parent)  # the same seeded data: left as it is
    assert again.returncode == 0 and "up to date" in again.stdout
    mine = tmp_path / "tipin.csv"
    mine.write_text("my own measurement\n")
    refused = run(tmp_path)
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    assert mine.read_text() == "my own measurement\n"
    assert [p.name for p in tmp_path.iterdir()] == ["tipin.csv"]  # no temporary left
