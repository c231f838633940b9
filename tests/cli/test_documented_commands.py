"""Every documented command runs as printed (issue 8): each ``drivetrain ...`` line of README.md
(code blocks and inline code) and each example in a ``--help`` text is run, exactly as written,
in a fresh folder holding the example inputs of ``examples/data/``, and must exit with 0."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DATA = ROOT / "examples" / "data"
SLOW_COMMANDS = {"study", "verify", "engine"}  # the engine kernel or a full study
SERVER_COMMANDS = {"explore"}  # serve until Ctrl-C: run until the page answers, then Ctrl-C
# commands whose documented run takes 4-15 s (a time simulation, a second producer run, a
# bootstrap): the full run executes them as printed, the quick loop has their in-process
# tests (tests/cli/test_drivability_commands.py, test_identify_cli.py, test_orders_command.py,
# tests/sweep, tests/methodology, tests/explore)
QUICK_LOOP_SKIPS = {("simulate", "steady"), ("simulate", "tip-in"), ("simulate", "compare"),
                    ("simulate", "tip-out"), ("simulate", "launch"), ("simulate", "shift"),
                    ("identify",), ("campbell",), ("sweep",), ("sensitivity",), ("orders",),
                    ("explore",)}


def readme_commands(text: str) -> list[str]:
    """``drivetrain ...`` lines of fenced shell blocks and of inline code spans."""
    found: list[str] = []
    fence: str | None = None
    for line in text.splitlines():
        if line.startswith("```"):
            fence = line[3:].strip() if fence is None else None
            continue
        if fence is not None:
            if fence in ("", "sh", "bash", "console") and line.lstrip().startswith("drivetrain "):
                found.append(line.strip())
            continue
        for span in re.findall(r"`([^`]+)`", line):
            match = re.search(r"(?:^|&&\s*)(drivetrain(?:\s.*)?)$", span.strip())
            if match:
                found.append(match.group(1))
    return found


def help_examples() -> list[str]:
    """Example lines (``drivetrain ...``) of every command's help text."""
    import typer.main

    from drivetrain.cli import app

    def walk(command):
        yield command
        for sub in getattr(command, "commands", {}).values():
            yield from walk(sub)

    lines = []
    for command in walk(typer.main.get_command(app)):
        for line in (command.help or "").splitlines():
            if line.strip().startswith("drivetrain "):
                lines.append(line.strip())
    return lines


def argv_of(line: str) -> list[str]:
    return shlex.split(line, comments=True)


DOCUMENTED = list(dict.fromkeys(" ".join(shlex.quote(a) for a in argv_of(line))
                                for line in [*readme_commands(README.read_text()),
                                             *help_examples()]))


def _output_of(argv: list[str]) -> str | None:
    for i, arg in enumerate(argv[:-1]):
        if arg in ("-o", "--out"):
            return argv[i + 1]
    return None


def _producer(argv: list[str]) -> list[str] | None:
    """The documented command whose output folder this one reads (e.g. tip-in/result.nc)."""
    needed = {a.split("/", 1)[0] for a in argv[1:] if "/" in a}
    for other in DOCUMENTED:
        other_argv = argv_of(other)
        if other_argv != argv and _output_of(other_argv) in needed:
            return other_argv
    return None


@pytest.fixture(scope="session")
def example_inputs(tmp_path_factory) -> Path:
    """examples/data and the sweep specs of examples/sweeps, with run.mf4, runup.csv,
    runup-model.csv and tipin.csv written by their scripts."""
    folder = tmp_path_factory.mktemp("example-inputs")
    for path in [*DATA.iterdir(), *(ROOT / "examples" / "sweeps").iterdir()]:
        if path.is_file() and path.suffix != ".py":
            shutil.copy(path, folder / path.name)
    subprocess.run([sys.executable, str(DATA / "make_measurement.py"), str(folder)], check=True,
                   capture_output=True, timeout=300)
    subprocess.run([sys.executable, str(DATA / "make_runup.py"), str(folder)], check=True,
                   capture_output=True, timeout=300)
    subprocess.run([sys.executable, str(DATA / "make_model_runup.py"), str(folder)], check=True,
                   capture_output=True, timeout=300)
    subprocess.run([sys.executable, str(DATA / "make_tipin.py"), str(folder)], check=True,
                   capture_output=True, timeout=300)
    return folder


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "120"}
    return subprocess.run([sys.executable, "-m", "drivetrain", *argv[1:]], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=1800)


def _params():
    """Every documented line; in the quick loop (``-m "not slow"``) the first line of each
    (sub)command and every ``--help``, the other lines of a command (other flags of the same
    code, each a Python start-up of seconds) only in the full run, as CI's."""
    seen: set[tuple[str, ...]] = set()
    for line in DOCUMENTED:
        argv = argv_of(line)
        command = tuple(argv[1:3] if argv[1:2] == ["simulate"] else argv[1:2])
        slow = (len(argv) > 1 and argv[1] in SLOW_COMMANDS) or (
            command in seen and "--help" not in argv) or (
            command in QUICK_LOOP_SKIPS and "--help" not in argv)
        seen.add(command)
        yield pytest.param(line, id=line, marks=[pytest.mark.slow] if slow else [])


def test_the_documentation_names_commands():
    readme = readme_commands(README.read_text())
    assert len(readme) >= 14 and len(help_examples()) >= 10
    for argv in (argv_of(line) for line in DOCUMENTED):
        assert argv[0] == "drivetrain"
        for arg in argv:  # no placeholders such as ..., [VEHICLE], DIR
            assert arg != "..." and not re.fullmatch(r"\[?[A-Z][A-Z_]*\]?", arg), argv


@pytest.mark.parametrize("line", list(_params()))
def test_documented_command_runs_as_printed(line, example_inputs, tmp_path):
    for path in example_inputs.iterdir():
        shutil.copy(path, tmp_path / path.name)
    argv = argv_of(line)
    producer = _producer(argv)
    if producer is not None:
        first = _run(producer, tmp_path)
        assert first.returncode == 0, f"{shlex.join(producer)}\n{first.stderr[-3000:]}"
    if argv[1] in SERVER_COMMANDS and "--help" not in argv:
        _serve_and_stop(argv, tmp_path)
        return
    proc = _run(argv, tmp_path)
    assert proc.returncode == 0, f"{line}\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    assert "Traceback" not in proc.stderr


def _serve_and_stop(argv: list[str], cwd: Path) -> None:
    """A server command as printed: it prints its URL, the page answers, Ctrl-C ends it with 0."""
    import signal
    import urllib.request

    env = {**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "120"}
    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", *argv[1:]], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        url = re.search(r"(http://\S+)", line)
        assert url, f"{shlex.join(argv)}: no URL in {line!r}\n{proc.stderr.read()[-3000:]}"
        with urllib.request.urlopen(url.group(1), timeout=120) as answer:
            assert answer.status == 200
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, f"{shlex.join(argv)}\n{err[-3000:]}"
    assert "stopped" in out and "Traceback" not in err
