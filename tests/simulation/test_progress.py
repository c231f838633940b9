"""Progress messages (:mod:`drivetrain.progress`): the compile notice appears exactly when a
kernel has no cache and goes once it is compiled; off a terminal, plain lines with a heartbeat."""

from __future__ import annotations

import importlib
import io
import os
import subprocess
import sys
import threading
import time

import pytest
from rich.console import Console

from drivetrain import progress as pg


def test_plain_lines_one_per_step_and_a_heartbeat_in_long_steps():
    out = io.StringIO()
    stamps: list[float] = []

    class Stream(io.StringIO):
        def write(self, text: str) -> int:
            stamps.append(time.monotonic())
            return out.write(text)

    with pg.PlainProgress(Stream(), heartbeat=0.2) as display:
        report = display.task()
        report("first step", 0, 2)
        report("first step", 0, 2)  # the same again: no new line
        time.sleep(1.0)  # a long step
        display.task("writing")("figures", 1, 2)
    lines = out.getvalue().splitlines()
    assert lines[0] == "[0/2] first step"
    assert lines[-1] == "[1/2] writing figures"
    beats = [line for line in lines if line.startswith("  ... still first step (")]
    assert len(beats) >= 3  # 1 s of silence, a line after every 0.2 s of it
    assert len(lines) == 2 + len(beats)
    assert max(b - a for a, b in zip(stamps, stamps[1:], strict=False)) < 0.2 + 0.6
    assert not any(t.name == "drivetrain-heartbeat" for t in threading.enumerate())


def test_the_display_is_plain_off_a_terminal_and_live_on_one():
    assert isinstance(pg.progress_display(Console(file=io.StringIO())), pg.PlainProgress)
    live = pg.progress_display(Console(file=io.StringIO(), force_terminal=True))
    assert not isinstance(live, pg.PlainProgress)
    with live as display:
        display.task()("a step with [brackets] in it", 0, 1)  # not rich markup


def test_the_notice_names_the_kernels_and_the_time():
    engine = pg.KERNELS["engine"].seconds
    sim = pg.KERNELS["simulation"].seconds
    assert pg.compile_notice(["engine"]) == (
        f"compiling the engine kernel, first run only, about {engine:.0f} s")
    assert pg.compile_notice(["engine", "simulation"]) == (
        "compiling the engine kernel and the drivetrain simulation kernel, first run only, "
        f"about {engine + sim:.0f} s")


def test_every_named_entry_point_exists():
    """A renamed kernel would silently lose its compile notice."""
    for group in pg.KERNELS.values():
        module = importlib.import_module(group.module)
        for name in group.entry_points:
            assert hasattr(getattr(module, name), "signatures"), (group.module, name)


_PROBE = """
import numpy as np
from drivetrain import progress as pg
pg.KERNELS["probe"] = pg.KernelGroup("the probe", "drivetrain.simulation._kernels",
                                     ("next_knot",), 1.0)
seen = []
print(pg.missing_kernels(["probe"]))
with pg.step(lambda d, i, n: seen.append(d), "a step", 0, 1, ["probe"], poll=0.05):
    from drivetrain.simulation import _kernels as k
    k.next_knot(0.1, np.array([0.0, 0.5, 1.0]), 0.0)
    import time
    time.sleep(0.3)
print(seen)
print(pg.missing_kernels(["probe"]))
"""


def _probe(cache: str) -> list[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                         text=True, check=True)
    return out.stdout.splitlines()


@pytest.mark.slow
def test_the_notice_shows_while_compiling_and_not_once_cached(tmp_path):
    cold = _probe(str(tmp_path))
    assert cold[0] == "['probe']"
    assert cold[1] == ("['compiling the probe, first run only, about 1 s (a step)', "
                       "'a step']")
    assert cold[2] == "[]"
    warm = _probe(str(tmp_path))  # a new process: the cache is on disk
    assert warm == ["[]", "['a step']", "[]"]


class _Modal:
    """A stand-in for a study section that needs the modal kernel."""

    key = "campbell"
    title = "A section on the modal kernel"

    def __init__(self, compiled: list[bool]) -> None:
        self.compiled = compiled

    def run(self, context):
        from drivetrain.report.items import SectionResult

        time.sleep(0.3)
        self.compiled[0] = True  # as numba writes the cache index
        time.sleep(0.3)
        return SectionResult(self.key, self.title)


def test_the_study_progress_names_the_compiling_kernel(monkeypatch):
    from drivetrain.report import run_study
    from drivetrain.vehicles import load_vehicle

    compiled = [False]
    monkeypatch.setattr(pg, "missing_kernels",
                        lambda names: [] if compiled[0] else [n for n in names if n == "modal"])
    calls: list[str] = []
    run_study(load_vehicle("reference-6cyl"), progress=lambda text: calls.append(text),
              sections=[_Modal(compiled)])
    assert calls == [f"{pg.compile_notice(['modal'])} (A section on the modal kernel)",
                     "A section on the modal kernel", "done"]
    assert pg.compile_notice(["modal"]).startswith("compiling the modal kernel, first run only")
