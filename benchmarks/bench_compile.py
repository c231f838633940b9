"""Benchmark: cold numba compile time of the engine kernels (issue 9).

Each measurement runs in a fresh subprocess whose ``NUMBA_CACHE_DIR`` points at a new temporary
directory, so nothing is loaded from (or deleted in) the worktree's own caches. In that
subprocess, in this order:

1. a trivial ``njit`` function is compiled (numba's and LLVM's one-time initialisation, untimed);
2. the baseline: the cold compile of a small reference kernel defined below (a first-order
   finite-volume sweep with two helper functions, about 40 lines), the same in every run: one
   untimed copy first (numba loads its numpy typing templates on first use), then the median of
   three fresh copies;
3. the first call of :func:`drivetrain.engine._kernels.run_engine` (a one-step engine run: the
   compile of the whole call graph, what a first ``drivetrain study`` waits for);
4. the first calls of the validation harnesses ``run_closed_cylinder`` and ``run_single_pipe``.

A second subprocess with the now filled cache directory times the warm load. The ratio
``engine / baseline`` is printed beside the seconds: it is what to compare between machines and
loads. Usage::

    python benchmarks/bench_compile.py               # one cold run (minutes on a loaded machine)
    python benchmarks/bench_compile.py --repeats 3   # median of three cold runs
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

SNIPPET = r'''
import json
import math
import time

t0 = time.perf_counter()
import numba
import numpy as np
from numba import njit
import_numba_s = time.perf_counter() - t0


@njit
def _trivial(x):
    return x + 1.0


_trivial(1.0)


REFERENCE = """
@njit(inline="always")
def _flux(u):
    return 0.5 * u * u


@njit
def _speed(u):
    s = 0.0
    for i in range(u.shape[0]):
        if abs(u[i]) > s:
            s = abs(u[i])
    return s


@njit
def _reference_kernel(u, dx, t_end, cfl):
    # Burgers' equation, first-order Lax-Friedrichs flux, transmissive ends
    n = u.shape[0]
    f = np.zeros(n + 1)
    t = 0.0
    steps = 0
    while t < t_end:
        s = _speed(u)
        dt = cfl * dx / s if s > 0.0 else t_end - t
        if t + dt > t_end:
            dt = t_end - t
        for j in range(1, n):
            a = u[j - 1]
            b = u[j]
            f[j] = 0.5 * (_flux(a) + _flux(b)) - 0.5 * s * (b - a)
        f[0] = _flux(u[0])
        f[n] = _flux(u[n - 1])
        for j in range(n):
            u[j] -= dt / dx * (f[j + 1] - f[j])
        t += dt
        steps += 1
    return steps, math.sqrt(np.sum(u * u))
"""


def _compile_reference():
    """Cold compile of a fresh copy of the reference kernel (its own dispatchers) [s]."""
    scope = {"njit": njit, "np": np, "math": math}
    exec(REFERENCE, scope)
    x = np.linspace(0.0, 1.0, 64)
    t0 = time.perf_counter()
    scope["_reference_kernel"](np.sin(2 * np.pi * x), 1.0 / 64, 0.1, 0.5)
    return time.perf_counter() - t0


_compile_reference()  # numba's numpy typing templates load on first use: not part of the baseline
baseline_runs = sorted(_compile_reference() for _ in range(3))
baseline_s = baseline_runs[1]

t0 = time.perf_counter()
from drivetrain.engine import _kernels as K
from drivetrain.engine import six_cylinder, tip_in
engine = six_cylinder()
man = tip_in(2000.0, 0.25, 1.0, 0.5, 3.0)
import_engine_s = time.perf_counter() - t0

t0 = time.perf_counter()
engine.run_raw(man, max_steps=1)
run_engine_s = time.perf_counter() - t0

par = engine.parameters
lay = engine.layout
gas, rgas, tmid = lay.gas
t0 = time.perf_counter()
out = np.zeros((11, 5))
v0 = float(par.crank.volume(-np.pi))
K.run_closed_cylinder(1e-3, 0.0, 300.0, -np.pi, 0.0, 200.0, 10, lay.cylinder, lay.gas, -15.0,
                      0.0, True, 1e5, v0, 300.0, out)
closed_cylinder_s = time.perf_counter() - t0

n = 8
U = np.zeros((n, 4))
U[:, 0] = 1.2
U[:, 2] = 1.2 * 2.5e5
W = np.zeros((n, 13))
W[:, 4] = 300.0
t0 = time.perf_counter()
K.run_single_pipe(U, W, 0.01, 0.05, 300.0, 0.0, 0.0, 0.0, 0, 0, 1e-5, 0.5, 1, gas, rgas, tmid,
                  0, 1, np.zeros(4), np.zeros(4), 100, 1e-9)
single_pipe_s = time.perf_counter() - t0

print(json.dumps({"import_numba_s": import_numba_s, "baseline_s": baseline_s,
                  "import_engine_s": import_engine_s, "run_engine_s": run_engine_s,
                  "closed_cylinder_s": closed_cylinder_s, "single_pipe_s": single_pipe_s}))
'''


def _measure(cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", SNIPPET], env=env, check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=1, help="cold runs (median reported)")
    args = parser.parse_args()
    with open("/proc/loadavg") as fh:
        load_before = " ".join(fh.read().split()[:3])
    cold, warm = [], []
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="drivetrain-numba-") as cache:
            cold.append(_measure(cache))
            warm.append(_measure(cache))
    with open("/proc/loadavg") as fh:
        load_after = " ".join(fh.read().split()[:3])

    def med(runs: list[dict], key: str) -> float:
        return statistics.median(r[key] for r in runs)

    report = {
        "repeats": args.repeats,
        "load_average_before": load_before,
        "load_average_after": load_after,
        "cold_baseline_s": round(med(cold, "baseline_s"), 3),
        "cold_run_engine_s": round(med(cold, "run_engine_s"), 2),
        "cold_closed_cylinder_s": round(med(cold, "closed_cylinder_s"), 2),
        "cold_single_pipe_s": round(med(cold, "single_pipe_s"), 2),
        "warm_run_engine_s": round(med(warm, "run_engine_s"), 3),
        "import_numba_s": round(med(cold, "import_numba_s"), 3),
        "import_engine_s": round(med(cold, "import_engine_s"), 3),
        "ratio_run_engine_to_baseline": round(
            statistics.median(r["run_engine_s"] / r["baseline_s"] for r in cold), 1),
        "runs": cold,
    }
    print(f"cold compile of run_engine: {report['cold_run_engine_s']} s = "
          f"{report['ratio_run_engine_to_baseline']}x the baseline kernel "
          f"({report['cold_baseline_s']} s); closed cylinder {report['cold_closed_cylinder_s']} s,"
          f" single pipe {report['cold_single_pipe_s']} s; warm load "
          f"{report['warm_run_engine_s']} s (load {load_before} -> {load_after})")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
