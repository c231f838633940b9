"""``drivetrain orders`` on CSV files (issue 18): units of the speed channel, the JSON keys as
written, the output folder, and bad input (exit 2, one line, nothing written)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]


def write_runup(path: Path, *, speed_unit: str = "rpm", speed_name: str = "n",
                duration: float = 4.0, fs: float = 2000.0, gap: bool = False,
                stop_at: float | None = None) -> Path:
    """1000 -> 3000 rpm, torque 5 cos(1.5 theta + 0.2) + 2 cos(3 theta) [N*m]."""
    t = np.arange(0.0, duration, 1.0 / fs)
    w0, alpha = 1000 * math.pi / 30, 2000 * math.pi / 30 / duration
    omega = w0 + alpha * t
    theta = w0 * t + 0.5 * alpha * t**2
    if stop_at is not None:
        omega = np.where(t >= stop_at, 0.0, omega)
    speed = {"rpm": omega * 30 / math.pi, "rad/s": omega, "N*m": omega}[speed_unit]
    torque = 5.0 * np.cos(1.5 * theta + 0.2) + 2.0 * np.cos(3.0 * theta)
    rows = [f"{a:.5f},{b:.9g},{c:.9g}" for a, b, c in zip(t, speed, torque, strict=True)]
    if gap:
        rows[len(rows) // 2] = f"{t[len(rows) // 2]:.5f},{speed[len(rows) // 2]:.9g},"
    path.write_text(f"time [s],{speed_name} [{speed_unit}],torque [N*m]\n" + "\n".join(rows)
                    + "\n")
    return path


def orders_json(path: Path, *extra: str) -> dict:
    out = runner.invoke(app, ["orders", str(path), "--speed-channel", "n", "--channel",
                              "torque", "--order", "1.5", "--order", "3.0", "--json", *extra])
    assert out.exit_code == 0, out.output
    return json.loads(out.output)


def test_rpm_and_rad_per_s_give_the_same_orders(tmp_path):
    a = orders_json(write_runup(tmp_path / "rpm.csv", speed_unit="rpm"))
    b = orders_json(write_runup(tmp_path / "rad.csv", speed_unit="rad/s"))
    assert list(a["orders"]) == ["1.5", "3.0"]  # the keys as written
    for key in ("1.5", "3.0"):
        assert a["orders"][key]["unit"] == "N*m"
        assert np.allclose(a["orders"][key]["amplitude"], b["orders"][key]["amplitude"],
                           rtol=1e-6)
        assert np.allclose(a["orders"][key]["rpm"], b["orders"][key]["rpm"], rtol=1e-6)
    assert np.allclose(a["orders"]["1.5"]["amplitude"], 5.0, rtol=0.02)
    assert np.allclose(a["orders"]["3.0"]["phase_rad"], 0.0, atol=0.02)


def test_out_folder_holds_json_netcdf_and_figures(tmp_path):
    from drivetrain.results import load_result

    csv = write_runup(tmp_path / "run.csv")
    out = runner.invoke(app, ["orders", str(csv), "--speed-channel", "n", "--channel", "torque",
                              "--order", "1.5", "-o", str(tmp_path / "res")])
    assert out.exit_code == 0, out.output
    names = sorted(p.name for p in (tmp_path / "res").iterdir())
    assert names == [".drivetrain-output", "order-cuts.png", "order-map.png", "orders.json",
                     "orders.nc"]
    saved = json.loads((tmp_path / "res" / "orders.json").read_text())
    back = load_result(tmp_path / "res" / "orders.nc")
    assert saved["orders"]["1.5"]["amplitude"] == back.to_dict()["orders"]["1.5"]["amplitude"]


@pytest.mark.parametrize(("case", "args", "words"), [
    ("missing channel", ["--channel", "strain"], ["--channel", "'strain'", "channels are",
                                                  "n, torque"]),
    ("speed in N*m", ["--speed-unit", "N*m"], ["--speed-channel", "= 'n'", "'N*m'",
                                               "not an engine speed", "rpm or rad/s"]),
    ("stopped shaft", ["--stop-at", "2.5"], ["not positive at t = 2.5 s"]),
    ("too short", ["--revs", "200"], ["--revs", "needs at least 200 revolutions"]),
    ("NaN gap", ["--gap"], ["torque", "data row 4001", "is empty"]),
    ("bad order", ["--order", "1,5"], ["--order", "'1,5'", "not a positive number"]),
], ids=lambda v: v if isinstance(v, str) else None)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, case, args, words):
    opts = dict(speed_unit="rpm", gap=False, stop_at=None)
    cli = ["--order", "1.5"]
    i = 0
    while i < len(args):
        flag = args[i]
        if flag == "--speed-unit":
            opts["speed_unit"] = args[i + 1]
            i += 2
        elif flag == "--gap":
            opts["gap"] = True
            i += 1
        elif flag == "--stop-at":
            opts["stop_at"] = float(args[i + 1])
            i += 2
        else:
            cli += args[i:i + 2]
            i += 2
    csv = write_runup(tmp_path / "run.csv", **opts)
    if "--channel" not in cli:
        cli += ["--channel", "torque"]
    if case == "bad order":
        cli = [c for c in cli if c != "1.5"][1:]
    out = runner.invoke(app, ["orders", str(csv), "--speed-channel", "n", *cli, "-o",
                              str(tmp_path / "res")])
    assert out.exit_code == 2, out.output
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.output, out.output
    for word in words:
        assert word in lines[0], lines[0]
    assert not (tmp_path / "res").exists()


def test_make_runup_never_replaces_a_file(tmp_path):
    script = ROOT / "examples" / "data" / "make_runup.py"

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(script), *args], cwd=tmp_path,
                              env=dict(os.environ), capture_output=True, text=True, timeout=120)

    mine = tmp_path / "runup.csv"
    mine.write_text("my own run-up\n")
    refused = run()
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    assert mine.read_text() == "my own run-up\n"
    assert run("fresh").returncode == 0
    first = (tmp_path / "fresh" / "runup.csv").read_bytes()
    again = run("fresh")
    assert again.returncode == 0 and "up to date" in again.stdout
    assert (tmp_path / "fresh" / "runup.csv").read_bytes() == first
    assert sorted(p.name for p in (tmp_path / "fresh").iterdir()) == ["runup.csv"]


def test_mdf4_with_a_pulse_channel_on_its_own_time_base(tmp_path):
    """MDF4 (asammdf): a 36-tooth pick-up at 20 kHz and the torque at 2 kHz, each on its own
    time base; the orders equal those of the speed channel in rpm (0.5 %, 0.01 rad)."""
    from asammdf import MDF, Signal

    duration = 4.0
    w0, alpha = 1000 * math.pi / 30, 2000 * math.pi / 30 / duration

    def theta(t):
        return w0 * t + 0.5 * alpha * t**2

    tp = np.arange(0.0, duration + 0.01, 1 / 20000)
    ts = np.arange(0.0, duration, 1 / 2000)
    torque = 5.0 * np.cos(1.5 * theta(ts) + 0.2) + 2.0 * np.cos(3.0 * theta(ts))
    mdf = MDF()
    mdf.append([Signal(2.5 + 2.5 * np.sin(36 * theta(tp)), tp, name="pickup", unit="V")])
    mdf.append([Signal((w0 + alpha * tp) * 30 / math.pi, tp, name="n", unit="rpm")])
    mdf.append([Signal(torque, ts, name="torque", unit="Nm")])
    path = Path(mdf.save(tmp_path / "run.mf4", overwrite=True))
    mdf.close()
    pulses = runner.invoke(app, ["orders", str(path), "--speed-channel", "pickup",
                                 "--pulses-per-rev", "36", "--channel", "torque", "--order",
                                 "1.5", "--json"])
    assert pulses.exit_code == 0, pulses.output
    a = json.loads(pulses.output)["orders"]["1.5"]
    b = orders_json(path)["orders"]["1.5"]
    assert a["unit"] == "N*m"
    assert np.allclose(a["amplitude"], 5.0, rtol=0.005) and np.allclose(b["amplitude"], 5.0,
                                                                        rtol=0.005)
    assert np.max(np.abs(np.subtract(a["phase_rad"], b["phase_rad"]))) < 0.01
