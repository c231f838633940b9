"""Progress messages (:mod:`drivetrain.progress`): the compile notice appears exactly when a
kernel has no cache and goes once it is compiled; off a terminal, plain lines with a heartbeat."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import threading
import time

import pytest
from hypothesis import given
from hypothesis import strategies as st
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
    quiet = (pg.PROBE_SECONDS, 0.0, 2)  # the reference machine's speed, nothing else running
    assert pg.compile_estimate(["engine"], *quiet) == pytest.approx((engine, engine))
    assert pg.compile_notice(["engine"], pg.compile_estimate(["engine"], *quiet)) == (
        f"compiling the engine kernel, first run only, about {engine:.0f} s")
    both = pg.compile_estimate(["engine", "simulation"], *quiet)
    assert pg.compile_notice(["engine", "simulation"], both) == (
        "compiling the engine kernel and the drivetrain simulation kernel, first run only, "
        f"about {engine + sim:.0f} s")


@given(speed=st.floats(0.5, 8.0), load=st.floats(0.0, 40.0), cores=st.integers(1, 64))
def test_the_estimate_scales_with_the_speed_and_stretches_with_the_load(speed, load, cores):
    # a one-threaded compile beside L runnable processes on n cores gets n / (L + 1) of a core
    quiet = pg.KERNELS["engine"].seconds
    low, high = pg.compile_estimate(["engine"], speed * pg.PROBE_SECONDS, load, cores)
    assert low == pytest.approx(quiet * speed, rel=1e-12)
    assert high == pytest.approx(quiet * speed * max(1.0, (load + 1.0) / cores), rel=1e-12)


def test_a_loaded_machine_gets_a_range():
    quiet = pg.KERNELS["engine"].seconds
    text = pg.compile_notice(["engine"], pg.compile_estimate(["engine"], pg.PROBE_SECONDS, 6.0, 2))
    found = re.search(r"about (\d+)-(\d+) s$", text)
    assert found, text  # load 6 on 2 cores: a compile gets 2/7 of a core at worst
    assert int(found.group(1)) == pytest.approx(quiet, rel=0.05)
    assert int(found.group(2)) == pytest.approx(3.5 * quiet, rel=0.05)


@pytest.mark.skipif(not os.path.exists("/proc/loadavg"), reason="the running count is Linux's")
def test_the_load_counts_processes_that_began_a_moment_ago():
    # two busy processes started half a second ago: the one-minute average has hardly moved,
    # the count of running processes has
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        time.sleep(0.5)
        assert pg.machine_load() >= 2.0 - 1e-9
    finally:
        for proc in busy:
            proc.kill()
            proc.wait()
    assert pg.machine_load() >= os.getloadavg()[0]


def test_the_probe_measures_something_and_the_rounding_keeps_two_figures():
    assert 0.0 < pg.speed_probe(repeats=1) < 1.0
    assert [pg._round_seconds(x) for x in (0.2, 4.4, 12.4, 99.6, 154.0, 1234.0)] == [
        1, 4, 12, 100, 150, 1200]


def test_every_named_entry_point_exists():
    """A renamed kernel would silently lose its compile notice."""
    for group in pg.KERNELS.values():
        for name in group.entry_points:
            assert hasattr(group.dispatcher(name), "signatures"), (group.module, name)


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
    assert re.fullmatch(r"\['compiling the probe, first run only, about \d+(-\d+)? s \(a step\)', "
                        r"'a step'\]", cold[1]), cold[1]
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
    # the estimate is measured on each call (speed probe, load): one value for both sides
    estimate = pg.compile_estimate(["modal"])
    monkeypatch.setattr(pg, "compile_estimate", lambda names, *a, **k: estimate)
    monkeypatch.setattr(pg, "missing_kernels",
                        lambda names: [] if compiled[0] else [n for n in names if n == "modal"])
    calls: list[str] = []
    run_study(load_vehicle("reference-6cyl"), progress=lambda text: calls.append(text),
              sections=[_Modal(compiled)])
    assert calls == [f"{pg.compile_notice(['modal'])} (A section on the modal kernel)",
                     "A section on the modal kernel", "done"]
    assert pg.compile_notice(["modal"]).startswith("compiling the modal kernel, first run only")
