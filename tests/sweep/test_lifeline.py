"""Issue 17: SIGKILL or SIGTERM of ``drivetrain sweep --workers 2`` left the fork server and both
workers running (~500 MB, still alive 31 minutes later). Now they die with the sweep: a real
sweep runs in a subprocess, its process tree is recorded once both workers compute, the sweep's
process is killed, and a few seconds later no process of the run is left."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

psutil = pytest.importorskip("psutil")

SPEC = '''vehicle = "reference-6cyl"
seed = 3
[design]
method = "lhs"
samples = 400
[parameters]
c4 = { dist = "loguniform", low = 0.7, high = 1.4 }
[[evaluate]]
kind = "tip-in"
duration = 2.0
'''


def _tree(pid: int) -> list:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


@pytest.mark.slow  # a real sweep with two workers, twice (about 25 s)
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the test reads /proc (psutil)")
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_workers_die_with_the_sweep(tmp_path, sig):
    spec = tmp_path / "tipin.toml"
    spec.write_text(SPEC)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", "sweep", str(spec),
                             "--workers", "2", "-o", str(tmp_path / "out")], cwd=tmp_path,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        deadline = time.monotonic() + 120
        busy: list = []
        while time.monotonic() < deadline and proc.poll() is None:
            tree = _tree(proc.pid)
            # the workers are the fork server's children; wait until both use the CPU
            busy = [p for p in tree if p.ppid() != proc.pid]
            if len(busy) >= 2 and sum(p.cpu_times().user for p in busy) > 1.0:
                break
            time.sleep(0.3)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert len(busy) >= 2, [p.cmdline() for p in _tree(proc.pid)]
        recorded = _tree(proc.pid)  # fork server, workers (and the resource tracker)
        os.kill(proc.pid, sig)
        proc.wait(timeout=30)
        gone, alive = psutil.wait_procs(recorded, timeout=10)
        assert not alive, [(p.pid, p.cmdline()) for p in alive]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        for p in _tree(proc.pid):
            p.kill()
