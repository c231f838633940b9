"""The package is typed: ``py.typed`` ships, and mypy on ``src/`` is clean with the
configuration of ``pyproject.toml`` (the modules listed there as debt excepted)."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import drivetrain

ROOT = Path(__file__).resolve().parents[2]


def test_py_typed_marker_ships():
    assert (Path(drivetrain.__file__).parent / "py.typed").is_file()
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "py.typed" in config["tool"]["setuptools"]["package-data"]["*"]


def test_version_is_single_sourced():
    from drivetrain._version import __version__

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in config["project"]
    assert config["project"]["dynamic"] == ["version"]
    assert drivetrain.__version__ == __version__
    assert __version__.count(".") == 2


@pytest.mark.slow  # 14-28 s cold on two cores (measured), 0.4 s with mypy's cache
def test_mypy_is_clean():
    pytest.importorskip("mypy")
    done = subprocess.run([sys.executable, "-m", "mypy", "--no-error-summary"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
