"""Input that used to be accepted (exit 0 with nonsense), end in a traceback or exhaust the memory
(issue 17): every case ends with exit code 2 and one line naming the flag or the file key as the
user wrote it and the value, before any computation."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from importlib import resources
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app

runner = CliRunner()
ROOT = Path(__file__).resolve().parents[2]
REFERENCE = resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"
# names of the API that a user never typed (issue 17)
INTERNAL = ("t_settle", "'orders'", "'rpm'", "'t_tip'", "'duration'", "pedal_torque",
            "'excitation'", "'boundary'", "KeyError", "Traceback")


@pytest.fixture
def no_computation(monkeypatch):
    """Fail the test if a simulation, a steady state or a forced response starts."""
    def refuse(*args, **kwargs):
        raise AssertionError("computation started before the input was checked")

    from drivetrain.response import api
    from drivetrain.simulation import manoeuvres, shifts, solvers

    monkeypatch.setattr(solvers.CompiledSolver, "solve", refuse)
    monkeypatch.setattr(solvers.ScipySolver, "solve", refuse)
    monkeypatch.setattr(manoeuvres, "steady_state", refuse)
    monkeypatch.setattr(shifts, "_steady", refuse)
    monkeypatch.setattr(api, "build_system", refuse)
    monkeypatch.setattr(api, "evaluate", refuse)


def one_line(result) -> str:
    """The single line a refused command prints (stdout and stderr together)."""
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    line = lines[0]
    assert line.startswith("error: "), line
    assert not any(name in line for name in INTERNAL), line
    return line


CLI_CASES = [
    # drivetrain response
    (["response", "--rpm", "nan:6000:10"], ["'--rpm' = 'nan:6000:10'", "finite"]),
    (["response", "--rpm", "600:inf:10"], ["'--rpm' = '600:inf:10'", "finite"]),
    (["response", "--rpm", "600:1e9:1"], ["'--rpm' = '600:1e9:1'", "999,999,401 speeds",
                                          "limit of 100000"]),
    (["response", "--rpm", "0:100:10"], ["'--rpm' = '0:100:10'"]),
    (["response", "--excitation", "0 N*m"], ["'--excitation' = '0 N*m'", "positive"]),
    (["response", "--order", "1.5", "--order", "1.5"], ["'--order' = [1.5, 1.5]",
                                                        "given twice"]),
    (["response", "--gear", "0"], ["'--gear' = 0", "does not exist"]),
    (["response", "--gear", "5", "--gear", "5"], ["'--gear' = [5, 5]", "given twice"]),
    (["response", "--boundary", "foo"], ["'--boundary' = 'foo'"]),
    # drivetrain simulate
    (["simulate", "launch", "--duration", "1e9"], ["'--duration' = 1000000000.0", "TiB",
                                                   "limit of 1 GiB"]),
    (["simulate", "shift", "--duration", "1e9"], ["'--duration' = 1000000000.0", "TiB"]),
    (["simulate", "tip-out", "--duration", "1e9"], ["'--duration' = 1000000000.0", "TiB"]),
    (["simulate", "tip-in", "--duration", "1e9"], ["'--duration' = 1000000000.0", "TiB"]),
    (["simulate", "steady", "--duration", "1e9"], ["'--duration' = 1000000000.0", "TiB"]),
    (["simulate", "shift", "--spring", "c99"], ["'--spring' = 'c99'", "c1, c2"]),
    (["simulate", "tip-out", "--spring", "c99"], ["'--spring' = 'c99'", "c1, c2"]),
    (["simulate", "launch", "--pedal", "-80 N*m"], ["'--pedal' = '-80 N*m'", "positive"]),
    (["simulate", "launch", "--pedal", "1e6 N*m"], ["'--pedal' = '1e6 N*m'", "400 N*m"]),
    (["simulate", "launch", "--duration", "0.5"], ["'--duration' = 0.5", "> 0.6 s"]),
    (["simulate", "tip-in", "--t-tip", "5", "--duration", "1"], ["'--t-tip' = 5.0",
                                                                 "after the end"]),
    (["simulate", "tip-out", "--duration", "0.3"], ["'--duration' = 0.3", "> 0.5 s"]),
    (["simulate", "shift", "--from-gear", "2", "--to-gear", "2"], ["'--to-gear' = 2"]),
    # drivetrain measures
    (["measures", "--top", "0"], ["'--top' = 0", ">= 1"]),
]


@pytest.mark.parametrize("args, expected", CLI_CASES, ids=[" ".join(a) for a, _ in CLI_CASES])
def test_bad_flag_value_is_one_line_naming_the_flag(args, expected, no_computation):
    line = one_line(runner.invoke(app, args))
    for part in expected:
        assert part in line, line
    assert ".toml" not in line  # the built-in vehicle was not wrong


USAGE_CASES = [
    (["response", "--bogus"], ["drivetrain response", "--bogus", "drivetrain response --help"]),
    (["simulate", "bogus"], ["drivetrain simulate", "'bogus'"]),
    (["simulat"], ["'simulat'", "'simulate'"]),
    (["simulate", "compare"], ["drivetrain simulate compare", "Missing argument"]),
    (["modal", "--gear", "x"], ["'--gear'", "integer"]),
    (["response", "--boundary"], ["'--boundary' requires an argument"]),
]


@pytest.mark.parametrize("args, expected", USAGE_CASES, ids=[" ".join(a) for a, _ in USAGE_CASES])
def test_usage_errors_are_one_line(args, expected):
    line = one_line(runner.invoke(app, args))
    for part in expected:
        assert part in line, line


def test_usage_error_of_the_console_script_is_one_line_on_stderr():
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run([sys.executable, "-m", "drivetrain", "response", "--bogus"],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 2 and proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "--bogus" in proc.stderr


def test_a_bare_group_still_prints_its_help():
    result = runner.invoke(app, ["simulate"])
    assert "tip-in" in result.output and "launch" in result.output


_LIMITED = """
import resource, sys
limit = 2 << 30  # 2 GiB of address space: the old code asked for 6.5 GB (response), 7 TiB
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
sys.argv = ["drivetrain", *sys.argv[1:]]
from drivetrain.cli import main
main()
"""


@pytest.mark.parametrize("args", [["response", "--rpm", "600:1e9:1"],
                                  ["simulate", "launch", "--duration", "1e9"],
                                  ["simulate", "tip-in", "--duration", "1e9"]])
def test_huge_grids_are_refused_without_allocating(args):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"}
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", _LIMITED, *args], capture_output=True,
                          text=True, env=env, timeout=300)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and args[-2] in lines[0] and "limit" in lines[0], proc.stderr
    assert time.monotonic() - start < 120.0  # imports only (about 5 s on a quiet machine)


def test_a_torque_trace_without_unit_is_refused(tmp_path, no_computation):
    trace = tmp_path / "trace.csv"
    trace.write_text("time,torque\n0,4\n0.5,4\n0.52,150\n3,150\n")
    line = one_line(runner.invoke(app, ["simulate", "tip-in", "--torque", str(trace)]))
    assert str(trace) in line and "'torque'" in line and "no unit" in line
    assert "torque [N*m]" in line  # how to fix it


def test_a_brake_on_the_crankshaft_is_refused(tmp_path):
    car = tmp_path / "car.toml"
    car.write_text(REFERENCE.read_text(encoding="utf-8") + '\n[brakes]\nmax_torque = '
                   '"1500 N*m"\npad_stiffness = "2e5 N*m/rad"\nrims = ["j2"]\n',
                   encoding="utf-8")
    line = one_line(runner.invoke(app, ["modal", str(car)]))
    assert str(car) in line and "'brakes.rims' = 'j2'" in line and "is no rim" in line
    assert "j9" in line  # the rims it could name


@pytest.mark.slow
def test_make_measurement_never_replaces_a_file(tmp_path):
    script = ROOT / "examples" / "data" / "make_measurement.py"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, str(script), *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=300)

    mine = tmp_path / "run.mf4"
    mine.write_bytes(b"my own measurement")
    refused = run()  # the current folder, the default
    assert refused.returncode == 2 and len(refused.stderr.strip().splitlines()) == 1
    assert "run.mf4" in refused.stderr and refused.stdout == ""
    assert mine.read_bytes() == b"my own measurement"
    assert not (tmp_path / "trace.csv").exists()  # nothing written at all
    fresh = run("-o", "fresh")
    assert fresh.returncode == 0, fresh.stderr
    first = {p.name: p.read_bytes() for p in (tmp_path / "fresh").iterdir()}
    assert sorted(first) == ["run.mf4", "trace.csv"]  # no temporary left behind
    again = run("fresh")  # the same data: left as it is
    assert again.returncode == 0 and again.stdout.count("up to date") == 2
    assert {p.name: p.read_bytes() for p in (tmp_path / "fresh").iterdir()} == first
    (tmp_path / "fresh" / "trace.csv").write_text("time [s],torque [N*m]\n0,1\n1,2\n")
    edited = run("fresh")
    assert edited.returncode == 2 and "trace.csv" in edited.stderr
    assert (tmp_path / "fresh" / "trace.csv").read_text().endswith("1,2\n")
