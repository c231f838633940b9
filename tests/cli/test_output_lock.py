"""Issue 17, output folders: ``--force`` into a folder whose ``sweep.zarr/`` holds a user's file
deleted that file; two runs into one ``-o`` folder at once both exited 0 and the last won. Now a
sub-folder is replaced only when it holds nothing but files drivetrain wrote (the marker's
manifest), and a folder being written is locked: a second run refuses in one line naming the
running one (every command with an output folder: the lock is taken where they all check it)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import pytest
from typer.testing import CliRunner

from cli.test_outputs import COMMANDS_WITH_OUT
from drivetrain.cli import app
from drivetrain.io.atomic import atomic_output_dir
from drivetrain.io.outputs import MARKER, lock_output_dir, release_output_dir

runner = CliRunner()

SPEC = '''vehicle = "reference-6cyl"
[design]
samples = 100
[parameters]
c4 = { dist = "lognormal", rel_sd = 0.05 }
[[evaluate]]
kind = "modal"
use_case = "shuffle=1:1"
'''


def _one_line(output: str) -> str:
    lines = output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in output, output
    return lines[0]


def test_force_never_removes_a_user_file_inside_a_folder_it_writes(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "mine"
    (out / "sweep.zarr").mkdir(parents=True)
    (out / "sweep.zarr" / "notes.txt").write_text("my notes")
    (out / "other.txt").write_text("kept")
    result = runner.invoke(app, ["sweep", str(spec), "-o", str(out), "--force"])
    assert result.exit_code == 2
    line = _one_line(result.output)
    assert "sweep.zarr/notes.txt" in line and "not written by drivetrain" in line, line
    assert (out / "sweep.zarr" / "notes.txt").read_text() == "my notes"
    assert sorted(p.name for p in out.iterdir()) == ["other.txt", "sweep.zarr"]


def test_a_file_added_to_an_earlier_runs_store_is_kept(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "result"
    assert runner.invoke(app, ["sweep", str(spec), "-o", str(out)]).exit_code == 0
    manifest = json.loads((out / MARKER).read_text())["manifest"]
    assert "sweep.zarr/zarr.json" in manifest and "summary.json" in manifest
    (out / "sweep.zarr" / "mine.txt").write_text("x")
    again = runner.invoke(app, ["sweep", str(spec), "-o", str(out)])
    assert again.exit_code == 2 and "sweep.zarr/mine.txt" in _one_line(again.output)
    assert (out / "sweep.zarr" / "mine.txt").read_text() == "x"
    (out / "sweep.zarr" / "mine.txt").unlink()
    assert runner.invoke(app, ["sweep", str(spec), "-o", str(out)]).exit_code == 0


def test_the_library_refuses_too_and_writes_nothing(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out, command="test") as tmp:
        (tmp / "data").mkdir()
        (tmp / "data" / "a.txt").write_text("1")
    (out / "data" / "user.txt").write_text("mine")
    from drivetrain.errors import ParameterError

    with pytest.raises(ParameterError, match="data/user.txt"):
        with atomic_output_dir(out, command="test") as tmp:
            (tmp / "data").mkdir()
            (tmp / "data" / "a.txt").write_text("2")
    assert (out / "data" / "a.txt").read_text() == "1"
    assert (out / "data" / "user.txt").read_text() == "mine"


HOLDER = textwrap.dedent('''
    import sys, time
    from drivetrain.io.outputs import lock_output_dir
    lock_output_dir(sys.argv[1], command="sweep")
    print("locked", flush=True)
    time.sleep(120)
''')


@pytest.fixture
def held(tmp_path):
    """A folder whose lock another process holds (as a running command does)."""
    out = tmp_path / "busy"
    proc = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdout=subprocess.PIPE,
                            text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        yield out, proc.pid
    finally:
        proc.kill()
        proc.wait()


@pytest.mark.parametrize("command", COMMANDS_WITH_OUT, ids=" ".join)
def test_a_second_run_into_a_busy_folder_refuses_naming_the_first(held, command):
    out, pid = held
    result = runner.invoke(app, [*command, "-o", str(out)])
    assert result.exit_code == 2, result.output
    line = _one_line(result.output)
    assert "--out" in line and "another drivetrain run" in line and f"pid {pid}" in line, line
    assert not out.exists()


def test_two_sweeps_at_once(tmp_path):
    """Two real processes: the first holds the folder while it runs, the second refuses."""
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC.replace("samples = 100", "samples = 100\nmethod = \"lhs\"").replace(
        '[[evaluate]]\nkind = "modal"\nuse_case = "shuffle=1:1"',
        '[[evaluate]]\nkind = "tip-in"\nduration = 1.5'))
    first = subprocess.Popen([sys.executable, "-m", "drivetrain", "sweep", str(spec), "-o",
                              "out", "--workers", "1"], cwd=tmp_path,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        lock = tmp_path / ".out.drivetrain-lock"
        for _ in range(600):
            if lock.exists() and lock.read_text():
                break
            import time

            time.sleep(0.05)
        second = subprocess.run([sys.executable, "-m", "drivetrain", "sweep", str(spec), "-o",
                                 "out"], cwd=tmp_path, capture_output=True, text=True,
                                timeout=120)
        assert second.returncode == 2, second.stderr
        line = _one_line(second.stderr)
        assert f"pid {first.pid}" in line and "drivetrain sweep" in line, line
    finally:
        first.kill()
        first.wait()


def test_the_lock_is_released_and_taken_again(tmp_path):
    out = tmp_path / "x"
    assert lock_output_dir(out) is True
    assert lock_output_dir(out) is False  # held by this process already
    release_output_dir(out)
    assert not (tmp_path / ".x.drivetrain-lock").exists()
    assert lock_output_dir(out) is True
    release_output_dir(out)
