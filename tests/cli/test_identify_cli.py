"""``drivetrain identify``: the JSON it prints, the folder it writes, and bad input (exit 2, one
line naming the flag or the file's key as typed, nothing written)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app

runner = CliRunner()
F, ZETA, AMP = 2.9, 0.08, 40.0  # damped frequency [Hz], damping ratio, amplitude [N*m]


def _write_csv(path, *, nan_at: float | None = None, seconds: float = 3.0):
    """A tip-in's sideshaft torque: 200 N*m after the step plus a damped shuffle and seeded
    noise (30 dB), 500 Hz."""
    t = np.round(np.arange(0.0, seconds, 0.002), 6)
    wn = 2 * math.pi * F / math.sqrt(1 - ZETA**2)
    tau = np.clip(t - 0.5, 0.0, None)
    y = np.where(t >= 0.5, 200.0 + AMP * np.exp(-ZETA * wn * tau) * np.cos(2 * math.pi * F * tau),
                 10.0)
    y = y + np.random.default_rng(4).normal(0.0, 0.4, t.size)
    text = ["time [s],sideshaft torque [N*m],wheel speed [rad/s]"]
    for ti, yi in zip(t, y, strict=True):
        value = "nan" if nan_at is not None and abs(ti - nan_at) < 1e-9 else f"{yi:.6f}"
        text.append(f"{ti:.3f},{value},{30 + ti:.3f}")
    path.write_text("\n".join(text) + "\n")
    return path


@pytest.fixture
def tipin(tmp_path):
    return _write_csv(tmp_path / "tipin.csv")


def test_json_schema_and_values(tipin):
    result = runner.invoke(app, ["identify", str(tipin), "--channel", "sideshaft torque",
                                 "--start", "0.55", "--band", "1:20", "--json",
                                 "--bootstrap", "30"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["channel"] == "sideshaft torque"
    (mode,) = data["modes"]
    assert set(mode) >= {"frequency_hz", "damping_ratio", "amplitude", "frequency_ci_hz",
                         "damping_ci"}
    assert abs(mode["frequency_hz"] / F - 1) < 0.005
    assert abs(mode["damping_ratio"] / ZETA - 1) < 0.10
    # the amplitude at the start time 0.55 s, 0.05 s after the step
    wn = 2 * math.pi * F / math.sqrt(1 - ZETA**2)
    assert abs(mode["amplitude"] / (AMP * math.exp(-ZETA * wn * 0.05)) - 1) < 0.05
    lo, hi = mode["frequency_ci_hz"]
    assert lo <= mode["frequency_hz"] <= hi


def test_json_is_strict_without_bootstrap(tipin):
    result = runner.invoke(app, ["identify", str(tipin), "--channel", "sideshaft torque",
                                 "--start", "0.55", "--band", "1:20", "--json",
                                 "--bootstrap", "0"])
    assert result.exit_code == 0, result.output

    def refuse(name):
        raise AssertionError(f"not JSON: {name}")

    data = json.loads(result.output, parse_constant=refuse)
    assert data["modes"][0]["frequency_ci_hz"] == [None, None]


def test_out_writes_json_and_figure(tipin, tmp_path):
    out = tmp_path / "ident"
    result = runner.invoke(app, ["identify", str(tipin), "--channel", "sideshaft torque",
                                 "--start", "0.55", "--band", "1:20", "--bootstrap", "5",
                                 "-o", str(out)])
    assert result.exit_code == 0, result.output
    assert {p.name for p in out.iterdir()} >= {"identification.json", "stabilisation.png"}
    assert json.loads((out / "identification.json").read_text())["modes"]
    assert (out / "stabilisation.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(("args", "expected"), [
    (["--channel", "torque"], ["'--channel' = 'torque'", "sideshaft torque, wheel speed"]),
    (["--channel", "sideshaft torque", "--band", "20:1"], ["'--band' = '20:1'", "LO < HI"]),
    (["--channel", "sideshaft torque", "--band", "1-20"], ["'--band' = '1-20'", "LO:HI"]),
    (["--channel", "sideshaft torque", "--start", "5"], ["'--start' = 5", "after the end"]),
    (["--channel", "sideshaft torque", "--start", "2.9"],
     ["'--start' = 2.9", "at least 64"]),
    (["--channel", "sideshaft torque", "--band", "1:400"], ["'--band'", "Nyquist"]),
])
def test_bad_input(tipin, tmp_path, args, expected):
    out = tmp_path / "never"
    result = runner.invoke(app, ["identify", str(tipin), *args, "-o", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for text in expected:
        assert text in lines[0], lines[0]
    assert "Traceback" not in result.output and "identify_modes" not in result.output
    assert not out.exists()


def test_nan_gap_is_one_line(tmp_path):
    path = _write_csv(tmp_path / "gap.csv", nan_at=1.0)
    out = tmp_path / "never"
    result = runner.invoke(app, ["identify", str(path), "--channel", "sideshaft torque",
                                 "-o", str(out)])
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "sideshaft torque" in lines[0], result.output
    assert not out.exists()
