"""Output folders never lose a user's file (issue 8, "Outputs").

Every case is checked against the file system itself: the bytes of the user's files before and
after, the presence of the marker, what is left beside the folder.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivetrain import __version__
from drivetrain.cli import app
from drivetrain.errors import ParameterError
from drivetrain.io import atomic_output_dir
from drivetrain.io.outputs import (
    MARKER,
    STALE_AGE_S,
    check_output_dir,
    check_output_file,
    remove_stale_temporaries,
)

runner = CliRunner()


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _user_folder(path: Path) -> Path:
    path.mkdir()
    (path / "notes.txt").write_text("my notes, not a result")
    (path / "sub").mkdir()
    (path / "sub" / "data.csv").write_text("1,2,3\n")
    return path


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# -- the library: atomic_output_dir and the checks -------------------------------------------

def test_a_new_folder_carries_the_marker(tmp_path):
    with atomic_output_dir(tmp_path / "out", command="campbell") as tmp:
        (tmp / "a.csv").write_text("a")
        (tmp / "b.png").write_bytes(b"b")
    marker = json.loads((tmp_path / "out" / MARKER).read_text())
    assert marker == {"tool": "drivetrain", "version": __version__, "command": "campbell",
                      "files": ["a.csv", "b.png"], "manifest": ["a.csv", "b.png"]}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary left


def test_a_marked_folder_is_replaced_but_user_files_in_it_stay(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "old.csv").write_text("old")
        (tmp / "kept-name.csv").write_text("first run")
    (out / "my-comment.txt").write_text("added by the user")
    with atomic_output_dir(out) as tmp:
        (tmp / "kept-name.csv").write_text("second run")
    assert (out / "my-comment.txt").read_text() == "added by the user"
    assert (out / "kept-name.csv").read_text() == "second run"
    assert not (out / "old.csv").exists()  # the earlier run's own file, no longer written
    assert json.loads((out / MARKER).read_text())["files"] == ["kept-name.csv"]
    # a run whose files are all its own is swapped in as a whole
    (out / "my-comment.txt").unlink()
    with atomic_output_dir(out) as tmp:
        (tmp / "third.csv").write_text("3")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "third.csv"]


def test_a_user_file_of_an_output_name_in_a_marked_folder_needs_force(tmp_path):
    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "a.csv").write_text("run")
    (out / "b.csv").write_text("user's b")
    with pytest.raises(ParameterError, match="would replace b.csv"), \
            atomic_output_dir(out) as tmp:
        (tmp / "b.csv").write_text("run's b")
    assert (out / "b.csv").read_text() == "user's b"
    assert (out / "a.csv").read_text() == "run"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_folder_without_marker_is_refused_and_untouched(tmp_path):
    out = _user_folder(tmp_path / "project")
    before = _snapshot(out)
    with pytest.raises(ParameterError, match="not written by drivetrain"):
        check_output_dir(out)
    with pytest.raises(ParameterError, match="--force"), atomic_output_dir(out) as tmp:
        (tmp / "x.csv").write_text("x")
    assert _snapshot(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["project"]


def test_force_replaces_only_the_files_written(tmp_path):
    out = _user_folder(tmp_path / "project")
    (out / "result.csv").write_text("user's old result")
    before = _snapshot(out)
    with atomic_output_dir(out, force=True) as tmp:
        (tmp / "result.csv").write_text("new")
        (tmp / "figure.svg").write_text("<svg/>")
    after = _snapshot(out)
    assert after["result.csv"] == b"new" and after["figure.svg"] == b"<svg/>"
    for name in ("notes.txt", "sub/data.csv"):
        assert after[name] == before[name]
    assert json.loads(after[MARKER])["files"] == ["figure.svg", "result.csv"]
    # the next run without --force is accepted (marker) and keeps the user's files again
    with atomic_output_dir(out) as tmp:
        (tmp / "result.csv").write_text("newer")
    assert not (out / "figure.svg").exists()
    assert (out / "notes.txt").read_bytes() == before["notes.txt"]


def test_an_empty_folder_is_accepted(tmp_path):
    (tmp_path / "empty").mkdir()
    with atomic_output_dir(tmp_path / "empty") as tmp:
        (tmp / "a").write_text("a")
    assert (tmp_path / "empty" / "a").read_text() == "a"


@pytest.mark.parametrize("force", [False, True])
def test_a_regular_file_is_never_replaced_by_a_folder(tmp_path, force):
    target = tmp_path / "report"
    target.write_text("a file of the user")
    with pytest.raises(ParameterError, match="is a file, not a folder"):
        check_output_dir(target, force=force)
    assert target.read_text() == "a file of the user"


def test_a_parent_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "plain").write_text("x")
    with pytest.raises(ParameterError, match="plain is a file, not a folder"):
        check_output_dir(tmp_path / "plain" / "deeper" / "out")


def test_an_unwritable_place_is_refused(tmp_path, monkeypatch):
    # the tests run as root, for whom every mode bit is writable: os.access is what the check
    # asks, so it answers here as it would for a normal user in a read-only folder
    locked = tmp_path / "locked"
    locked.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if Path(p) == locked
                        else real(p, mode))
    with pytest.raises(ParameterError, match="permission denied"):
        check_output_dir(locked / "out")


@pytest.mark.parametrize("where", ["/proc/drivetrain-out", "/sys/x", "/dev/null", "/"])
def test_system_places_and_the_root_are_refused(where):
    with pytest.raises(ParameterError, match="refused as an output location"):
        check_output_dir(where, force=True)


def test_current_home_and_parents_are_refused_even_with_force(tmp_path, monkeypatch):
    home = tmp_path / "home"
    work = home / "work" / "here"
    work.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.chdir(work)
    for path, why in ((".", "the current folder"), (str(work), "the current folder"),
                      (str(home), "home folder"), ("..", "parent of the current folder"),
                      (str(tmp_path), "parent of the current folder")):
        with pytest.raises(ParameterError, match=why):
            check_output_dir(path, force=True)
    check_output_dir("results")  # a new folder inside the current one is fine


def test_git_checkouts_and_their_parents_are_refused(tmp_path, monkeypatch):
    clone = tmp_path / "projects" / "clone"
    (clone / ".git").mkdir(parents=True)
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    with pytest.raises(ParameterError, match="this is a git checkout"):
        check_output_dir(clone, force=True)
    check_output_dir(clone / "results")  # a new folder inside it is fine
    # the parent of the checkout this package runs from (cwd elsewhere)
    import drivetrain

    package = Path(drivetrain.__file__).resolve()
    top = next((f for f in package.parents if (f / ".git").exists()), None)
    assert top is not None, "the tests run from a git checkout"
    monkeypatch.chdir("/")  # so that the checkout's parent is no parent of the current folder
    with pytest.raises(ParameterError, match="parent of the git checkout|root"):
        check_output_dir(top.parent, force=True)


def test_a_result_file_is_not_replaced_without_force(tmp_path):
    figure = tmp_path / "compare.png"
    figure.write_bytes(b"user's figure")
    with pytest.raises(ParameterError, match="the file exists"):
        check_output_file(figure)
    check_output_file(figure, force=True)
    with pytest.raises(ParameterError, match="is a folder"):
        check_output_file(tmp_path, force=True)


# -- leftovers of killed runs ------------------------------------------------------------------

def _leftover(parent: Path, name: str, pid: int | None, started: float | None,
              marker: bool = True) -> Path:
    folder = parent / name
    folder.mkdir()
    (folder / "half.nc").write_bytes(b"half written")
    if marker:
        data = {"tool": "drivetrain", "version": __version__, "command": "study"}
        if pid is not None:
            data["pid"] = pid
        if started is not None:
            data["started"] = started
        (folder / MARKER).write_text(json.dumps(data))
    return folder


def test_stale_temporaries_of_killed_runs_are_removed(tmp_path):
    now = time.time()
    dead = _leftover(tmp_path, ".report.k1ll3d.tmp", _dead_pid(), now)
    old = _leftover(tmp_path, ".report.0ld.tmp", os.getppid(), now - 2 * STALE_AGE_S)
    running = _leftover(tmp_path, ".report.l1ve.tmp", os.getppid(), now)
    unmarked = _leftover(tmp_path, ".report.mine.tmp", None, None, marker=False)
    other = _leftover(tmp_path, ".summary.x.tmp", _dead_pid(), now)
    swapped = _leftover(tmp_path, f".report.old-{_dead_pid()}", None, None)
    removed = remove_stale_temporaries(tmp_path / "report")
    assert sorted(removed) == sorted([dead, old, swapped])
    for kept in (running, unmarked, other):
        assert (kept / "half.nc").exists()


def test_the_next_run_cleans_up_after_a_sigkill(tmp_path):
    killed = _leftover(tmp_path, ".out.abc123.tmp", _dead_pid(), time.time())
    with atomic_output_dir(tmp_path / "out") as tmp:
        (tmp / "a").write_text("a")
    assert not killed.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# -- the command line: checked before any work -----------------------------------------------

COMMANDS_WITH_OUT = [
    ["study"], ["verify"], ["campbell"], ["sensitivity"], ["measures"], ["calibrate"],
    ["simulate", "tip-in"], ["simulate", "steady"], ["simulate", "launch"], ["simulate", "shift"],
    ["simulate", "tip-out"], ["engine", "tip-in"], ["engine", "steady"],
    ["response"], ["sweep"], ["orders"], ["identify"],
]


COMMANDS_WITH_OUT_FILE = [["simulate", "compare"], ["export", "statespace"], ["export", "fmu"]]
"""Commands whose ``--out`` is one file (their tests: refused existing files, atomic writes)."""


def _commands_with_out_folder() -> list[list[str]]:
    """Every command of the app whose ``--out`` is a folder (:data:`COMMANDS_WITH_OUT_FILE`
    write a file)."""
    import typer.main

    found = []

    def walk(command, path: list[str]) -> None:
        if hasattr(command, "commands"):  # a group
            for name, sub in command.commands.items():
                walk(sub, [*path, name])
        elif (any("--out" in p.opts for p in command.params)
              and path not in COMMANDS_WITH_OUT_FILE):
            found.append(path)

    walk(typer.main.get_command(app), [])
    return found


def test_the_list_covers_every_command_with_an_output_folder():
    assert sorted(_commands_with_out_folder()) == sorted(COMMANDS_WITH_OUT)


@pytest.mark.parametrize("command", COMMANDS_WITH_OUT, ids=" ".join)
def test_every_command_refuses_a_user_folder_before_any_work(command, tmp_path):
    out = _user_folder(tmp_path / "project")
    before = _snapshot(out)
    result = runner.invoke(app, [*command, "-o", str(out)])
    assert result.exit_code == 2, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and "--force" in lines[0], result.output
    assert _snapshot(out) == before


@pytest.mark.parametrize("command", COMMANDS_WITH_OUT, ids=" ".join)
def test_the_output_check_comes_before_any_work(command, tmp_path):
    """The folder is checked at parsing: the (missing) input file is not even opened."""
    (tmp_path / "plain").write_text("x")
    missing = str(tmp_path / "missing.toml")
    inputs = ["--spec", missing] if command == ["calibrate"] else [missing]
    result = runner.invoke(app, [*command, *inputs, "-o", str(tmp_path / "plain")])
    assert result.exit_code == 2 and "is a file, not a folder" in result.output, result.output
    assert "no such file" not in result.output


@pytest.mark.parametrize("where", ["/proc/drivetrain-out", "PARENT_FILE/out", "."])
def test_bad_places_give_one_line_without_traceback(where, tmp_path):
    (tmp_path / "PARENT_FILE").write_text("x")
    proc = subprocess.run([sys.executable, "-m", "drivetrain", "campbell", "-o", where],
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and proc.stderr.startswith("error: ")
    assert "Traceback" not in proc.stderr and not proc.stdout


def test_compare_refuses_to_replace_a_file(tmp_path):
    figure = tmp_path / "figure.png"
    figure.write_bytes(b"user's")
    result = runner.invoke(app, ["simulate", "compare", str(tmp_path / "r.nc"),
                                 str(tmp_path / "m.csv"), "-o", str(figure)])
    assert result.exit_code == 2 and "the file exists" in result.output
    assert figure.read_bytes() == b"user's"


def test_force_on_the_command_line_keeps_the_other_files(tmp_path):
    out = _user_folder(tmp_path / "project")
    before = _snapshot(out)
    result = runner.invoke(app, ["campbell", "-g", "1", "--format", "svg", "-o", str(out),
                                 "--force"])
    assert result.exit_code == 0, result.output
    after = _snapshot(out)
    assert {k: after[k] for k in before} == before
    marker = json.loads(after[MARKER])
    assert marker["command"] == "campbell" and "campbell.svg" in marker["files"]
    assert "notes.txt" not in marker["files"]


@pytest.mark.slow
def test_ctrl_c_prints_one_line_and_writes_nothing(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", "study", "--no-simulate",
                             "--format", "svg", "-o", "report"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)  # past start-up (the handler is installed first), inside the analysis
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.strip() == "interrupted, nothing written"
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_while_writing_is_one_line_and_keeps_the_old_folder(tmp_path):
    import errno

    out = tmp_path / "out"
    with atomic_output_dir(out) as tmp:
        (tmp / "a.csv").write_text("good")
    with pytest.raises(ParameterError, match="No space left on device; nothing written"), \
            atomic_output_dir(out) as tmp:
        (tmp / "a.csv").write_text("half")
        raise OSError(errno.ENOSPC, "No space left on device")
    assert (out / "a.csv").read_text() == "good"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_an_interrupt_while_writing_leaves_nothing(tmp_path):
    from drivetrain.cli import Interrupted
    from drivetrain.io.atomic import written_paths

    before = written_paths()
    with pytest.raises(Interrupted), atomic_output_dir(tmp_path / "out") as tmp:
        (tmp / "a.csv").write_text("half")
        raise Interrupted
    assert list(tmp_path.iterdir()) == [] and written_paths() == before
