"""``drivetrain simulate compare`` end to end: units, offset, low-pass, and one-line errors
(exit code 2) for the bad inputs of issue 8. The simulation is the synthetic tip-in of
signals.py written as result.nc, so the truth is known in closed form."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from simulation import signals as sig

runner = CliRunner()
DELAY = 0.12


@pytest.fixture()
def files(tmp_path):
    run = tmp_path / "tip-in"
    run.mkdir()
    sig.simulation_result().to_netcdf(run / "result.nc")
    tm = np.arange(0.0, 3.0, 2e-3)
    meas = tmp_path / "run.csv"
    sig.write_csv(meas, tm, sig.acceleration(tm, DELAY), "t [ms];acc [g]", time_scale=1e3,
                  value_scale=1 / sig.G_N, sep=";")
    return run, meas


def _compare(*args: str):
    return runner.invoke(app, ["simulate", "compare", *args])


def _one_line_error(res) -> str:
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    return lines[0]


def test_offset_units_and_metrics_in_json(files):
    run, meas = files
    res = _compare(str(run / "result.nc"), str(meas), "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert abs(out["shift_s"] + DELAY) < 2e-3 and out["shift_source"] == "cross-correlation"
    assert out["unit"] == "m/s^2" and out["measured_unit"] == "g"
    assert abs(out["amplitude_error"]) < 0.01
    assert out["amplitude_sim"] == pytest.approx(sig.PEAK_TO_PEAK, rel=1e-4)
    assert out["frequency_meas"] == pytest.approx(sig.FREQ, rel=0.01)
    assert out["damping_meas"] == pytest.approx(sig.DAMPING_RATIO, rel=0.01)
    assert out["warnings"] == [] and res.stderr == ""


def test_folder_argument_and_readable_report(files):
    run, meas = files
    res = _compare(str(run), str(meas), "--lowpass", "20")
    assert res.exit_code == 0, res.output
    for part in ("cross-correlation", "low-pass 20 Hz", "standard gravity", "peak-to-peak"):
        assert part in res.stdout


@pytest.mark.parametrize("value", ["-0.12", "-120 ms"])
def test_shift_overrides_alignment(files, value):
    run, meas = files
    res = _compare(str(run), str(meas), "--shift", value, "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["shift_s"] == pytest.approx(-DELAY, abs=1e-15)
    assert out["shift_source"] == "given"


def test_no_align_warns_about_the_offset_it_leaves(files):
    run, meas = files
    res = _compare(str(run), str(meas), "--no-align", "--json")
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["shift_s"] == 0.0
    assert res.stderr.startswith("warning: the cross-correlation puts the measurement -0.12")


def test_decimal_comma_is_one_line(files, tmp_path):
    run, _ = files
    meas = tmp_path / "comma.csv"
    meas.write_text("t [ms];acc [g]\n0;0,0\n2;0,1\n4;0,2\n")
    line = _one_line_error(_compare(str(run), str(meas)))
    assert "decimal comma" in line and str(meas) in line and "--decimal" in line


def test_simulation_that_is_not_netcdf_is_one_line(files, tmp_path):
    _, meas = files
    for content in (b"time,acc\n0,1\n", b"\x00\x01\x02garbage"):
        fake = tmp_path / "result.nc"
        fake.write_bytes(content)
        line = _one_line_error(_compare(str(fake), str(meas)))
        assert "is not a netCDF file" in line and str(fake) in line
    line = _one_line_error(_compare(str(tmp_path / "missing.nc"), str(meas)))
    assert "no such file" in line


def test_torque_column_compared_as_acceleration_is_refused(files, tmp_path):
    run, _ = files
    meas = tmp_path / "tq.csv"
    meas.write_text("time,tq [N*m]\n0,1\n0.5,2\n1,3\n")
    line = _one_line_error(_compare(str(run), str(meas)))
    for part in (str(meas), "'tq'", "'N*m'", "m/s^2"):
        assert part in line


@pytest.mark.parametrize("args,part", [
    (["--lowpass", "600"], "Nyquist"),
    (["--lowpass", "20 m"], "--lowpass"),
    (["--shift", "nan"], "--shift"),
    (["--decimal", ";"], "--decimal"),
    (["--variable", "nothing"], "no variable 'nothing'"),
])
def test_bad_options_are_one_line(files, args, part):
    run, meas = files
    assert part in _one_line_error(_compare(str(run), str(meas), *args))
