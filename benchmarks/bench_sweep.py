"""Benchmark: a modal sweep with sensitivities through ``drivetrain.sweep.run`` against the
compiled kernel :func:`drivetrain.modal.modal_sweep` called directly on the same samples.

Both sides solve the same variants (the sweep's Monte Carlo design of four log-normally
scattered groups of the reference vehicle, 1st gear; frequencies, phi and kappa), in the same
blocks of 65,536 (one call on all 10^6 variants would hold ~1.5 GB of shapes and
sensitivities). The baseline's stiffness and inertia arrays are built before its timing; the
sweep times everything it does: sampling, inverse CDFs, assembly of the variants, the kernel, the
slopes and storing. Prints samples per second, the ratio sweep / baseline (target >= 0.8), the
Zarr-store variant, and the peak memory of a store-backed sweep at two sizes (bounded: it must not
grow with the number of samples). With ``TIPIN`` > 0 (or mode ``tipin``) also:
that many tip-in time simulations in this process (T1) and on two local worker processes (T2: the
first pool of a fresh interpreter whose spec is bound, fork-server start-up included; and a second
pool of that interpreter); parallel efficiency = T1 / (2 T2), with the CPU seconds of the parent
and of every pool process and the load average (the 2 cores are shared); and end to end, as the
CLI runs it, a fresh interpreter on 1 worker against one on 2 workers (binding, design and the
pool's start-up included, which overlap). ``startup`` measures the
start-up of the first 2-worker pool of a fresh interpreter (until both workers returned one
tip-in sample) against its baseline, one fresh interpreter doing one worker's work in series
(import, bind, one sample), with the phases of that work. Usage::

    python benchmarks/bench_sweep.py [N] [REPEATS] [TIPIN]   # thread variables set to 1
    python benchmarks/bench_sweep.py startup [REPEATS]
    python benchmarks/bench_sweep.py tipin [TIPIN] [REPEATS]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

if __name__ == "__main__":  # not in the spawned workers, which re-import this file
    from drivetrain.modal import modal_sweep
    from drivetrain.sweep import run
    from drivetrain.sweep.evaluate import problem_for

CHUNK = 65_536


def spec(n: int) -> dict:
    return {"vehicle": "reference-6cyl", "seed": 1,
            "design": {"method": "montecarlo", "samples": n, "chunk": CHUNK},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.15},
                           "c7": {"dist": "lognormal", "rel_sd": 0.10, "tie": ["c8"]},
                           "j2": {"dist": "lognormal", "rel_sd": 0.05},
                           "j3": {"dist": "lognormal", "rel_sd": 0.05}},
            "evaluate": [{"kind": "modal", "use_case": "shuffle=1:1", "sensitivities": True}]}


def baseline(n: int) -> float:
    """Seconds of modal_sweep on the sweep's variants, in the same blocks."""
    problem = problem_for(spec(n))
    network = problem.chains.networks[1]
    groups = [s.group for s in problem.scatters]
    blocks = []
    for start in range(0, n, CHUNK):
        x = problem.log_factors(problem.design.block(start, start + CHUNK))
        blocks.append(problem.chains.values(1, groups, x))
    t0 = time.perf_counter()
    for c, j in blocks:
        modal_sweep(network, c, j, sensitivities=True)
    return time.perf_counter() - t0


def through_sweep(n: int, store: Path | None = None) -> float:
    t0 = time.perf_counter()
    run(spec(n), store=store)
    return time.perf_counter() - t0


def peak_memory_mb(n: int) -> float:
    """Peak resident memory [MB] of a fresh process running a store-backed sweep of n."""
    here = str(Path(__file__).parent)
    code = "\n".join([
        "import pathlib, resource, sys, tempfile",
        f"sys.path.insert(0, {here!r})",
        "from bench_sweep import spec",
        "from drivetrain.sweep import run",
        "with tempfile.TemporaryDirectory() as d:",
        f"    r = run(spec({n}), store=pathlib.Path(d) / 's.zarr')",
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)",
    ])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def tipin_spec(n: int) -> dict:
    return {"vehicle": "reference-6cyl", "seed": 3,
            "design": {"method": "sobol", "samples": n},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.15},
                           "c7": {"dist": "lognormal", "rel_sd": 0.10, "tie": ["c8"]}},
            "evaluate": [{"kind": "tip-in", "duration": 3.0}]}


_POOL_RUN = """
import json, os, resource, sys, time
sys.path.insert(0, {here!r})
import psutil
from bench_sweep import tipin_spec
from drivetrain.sweep import run
from drivetrain.sweep.evaluate import problem_for
if {prebind}:
    problem = problem_for(tipin_spec({n}))  # the parent's state before its pool: spec bound,
    problem.design.block(0, 1)               # samplers imported (as in run())
me = psutil.Process()
cpu = {{}}

def on_block(done, total, samples):
    if done == total:  # the pool still runs: CPU seconds of its worker processes
        for p in me.children(recursive=True):
            try:
                cpu[p.pid] = (" ".join(p.cmdline())[-60:], sum(p.cpu_times()[:2]))
            except psutil.Error:
                pass

walls = []
for _ in range(2):  # the first pool of this process (fork server started), then a second one
    c0, t0 = time.process_time(), time.perf_counter()
    run(tipin_spec({n}), workers={workers}, on_block=on_block)
    walls.append(time.perf_counter() - t0)
    if len(walls) == 1:
        first_cpu, parent_cpu = dict(cpu), time.process_time() - c0
print(json.dumps({{"walls": walls, "parent_cpu": parent_cpu,
                  "cpu": sorted(v for v in first_cpu.values())}}))
"""


def _fresh_pool_run(n: int, workers: int = 2, prebind: bool = True) -> dict:
    """A fresh interpreter (``prebind``: spec bound, samplers imported; no pool yet) runs the
    sweep on ``workers`` twice: wall times, its own CPU and the CPU of every process of its
    pool."""
    import json

    code = _POOL_RUN.format(here=str(Path(__file__).parent), n=n, workers=workers,
                            prebind=prebind)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def tipin(n: int, repeats: int) -> None:
    """Parallel efficiency T1 / (2 T2): T1 the sweep in this process (warm), T2 on 2 local
    worker processes, the first pool of a fresh interpreter (server start-up included)."""
    run(tipin_spec(4), workers=1)  # numba cache loaded in this process
    load0 = os.getloadavg()
    one, one_cpu, fresh, cold_one, cold_two = [], [], [], [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        run(tipin_spec(n), workers=1)
        one.append(time.perf_counter() - t0)
        one_cpu.append(time.process_time() - c0)
        fresh.append(_fresh_pool_run(n))
        cold_one.append(_fresh_pool_run(n, workers=1, prebind=False)["walls"][0])
        cold_two.append(_fresh_pool_run(n, workers=2, prebind=False)["walls"][0])
    t1 = statistics.median(one)
    t2 = statistics.median(f["walls"][0] for f in fresh)
    t2_again = statistics.median(f["walls"][1] for f in fresh)
    effs = sorted(a / (2 * f["walls"][0]) for a, f in zip(one, fresh, strict=True))
    print(f"{n} tip-in simulations (3 s each), median of {repeats}; load before {load0}, "
          f"after {os.getloadavg()}")
    print(f"  1 worker (this process): {t1:.2f} s ({statistics.median(one_cpu):.2f} s CPU), "
          f"{n / t1:.1f} simulations/s")
    print(f"  2 workers, first pool of a fresh process: {t2:.2f} s, parallel efficiency "
          f"T1 / (2 T2) = {t1 / (2 * t2):.3f} (target >= 0.9; per run {effs})")
    print(f"  2 workers, second pool of that process (server running): {t2_again:.2f} s, "
          f"efficiency {t1 / (2 * t2_again):.3f}")
    c1w, c2w = statistics.median(cold_one), statistics.median(cold_two)
    print(f"  end to end in fresh processes (as the CLI: bind, design, pool start overlapping the "
          f"binding): 1 worker {c1w:.2f} s, 2 workers {c2w:.2f} s, efficiency "
          f"{c1w / (2 * c2w):.3f}")
    c1 = statistics.median(one_cpu)
    for k, f in enumerate(fresh):
        cpus = sorted(c for _, c in f["cpu"])  # resource tracker, fork server, workers
        busy = sum(cpus)
        print(f"  run {k}: CPU s: parent {f['parent_cpu']:.2f}, pool processes "
              f"{', '.join(f'{c:.2f}' for c in cpus)} (tracker, server, workers); work "
              f"T1_cpu / all CPU = {c1 / (busy + f['parent_cpu']):.3f}; share of the 2 cores "
              f"the pool got {busy / (2 * f['walls'][0]):.2f}")


_STARTUP = """
import sys, time
sys.path.insert(0, {here!r})
from bench_sweep import tipin_spec
from drivetrain.sweep.evaluate import problem_for
from drivetrain.sweep.execute import run_blocks
p = problem_for(tipin_spec(64))
p.design.block(0, 1)
t0 = time.perf_counter()
list(run_blocks(p, [(0, 0, 1), (1, 1, 2)], workers=2))
t1 = time.perf_counter()
list(run_blocks(p, [(0, 0, 1), (1, 1, 2)], workers=2))
print(t1 - t0, time.perf_counter() - t1)
"""


_WORKER = """
import time
t0 = time.perf_counter()
from drivetrain.sweep.evaluate import problem_for
t1 = time.perf_counter()
p = problem_for({spec!r})
t2 = time.perf_counter()
u = p.design.block(0, 1)
t3 = time.perf_counter()
p.evaluate_block(0, 1, u=u)
t4 = time.perf_counter()
print(t4 - t0, t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def startup(repeats: int) -> None:
    """Median start-up of the first 2-worker pool of a fresh process (its spec bound) until both
    workers returned one tip-in sample, against one fresh worker's work in series."""
    pool, again, fresh = [], [], []
    for _ in range(repeats):
        out = subprocess.run([sys.executable, "-c", _WORKER.format(spec=tipin_spec(64))],
                             capture_output=True, text=True, check=True)
        fresh.append([float(v) for v in out.stdout.split()])
        out = subprocess.run([sys.executable, "-c",
                              _STARTUP.format(here=str(Path(__file__).parent))],
                             capture_output=True, text=True, check=True)
        first, second = (float(v) for v in out.stdout.split())
        pool.append(first)
        again.append(second)
    phases = np.median(np.array(fresh), axis=0)
    p = statistics.median(pool)
    print(f"pool start-up, median of {repeats}; load {os.getloadavg()}")
    print(f"  one fresh worker in series: {phases[0]:.2f} s = import {phases[1]:.2f} + bind "
          f"{phases[2]:.2f} + design rows {phases[3]:.2f} + first sample {phases[4]:.2f}")
    print(f"  first 2-worker pool of a fresh process, one sample each: {p:.2f} s "
          f"(target < 2 s; runs {sorted(round(v, 2) for v in pool)}), ratio to one fresh "
          f"worker {p / phases[0]:.2f}; a second pool (server running) "
          f"{statistics.median(again):.2f} s")


def main(n: int = 1_000_000, repeats: int = 3, n_tipin: int = 0) -> None:
    if n_tipin:
        tipin(n_tipin, repeats)
    through_sweep(CHUNK)  # load the kernel from the numba cache, bind the vehicle
    base, sweep, stored = [], [], []
    for _ in range(repeats):
        base.append(baseline(n))
        sweep.append(through_sweep(n))
        with tempfile.TemporaryDirectory() as tmp:
            stored.append(through_sweep(n, Path(tmp) / "s.zarr"))
    b, s, z = (statistics.median(v) for v in (base, sweep, stored))
    print(f"{n:,} samples, blocks of {CHUNK:,}, median of {repeats}; load {os.getloadavg()}")
    print(f"  modal_sweep directly : {n / b:12,.0f} samples/s ({b:.2f} s)")
    print(f"  drivetrain.sweep.run : {n / s:12,.0f} samples/s ({s:.2f} s)  "
          f"ratio {b / s:.3f} (target >= 0.8)")
    print(f"  run(store=Zarr)      : {n / z:12,.0f} samples/s ({z:.2f} s)  ratio {b / z:.3f}")
    small, large = max(n // 4, CHUNK), n
    m_small, m_large = peak_memory_mb(small), peak_memory_mb(large)
    print(f"  peak memory, Zarr-backed: {small:,} samples {m_small:.0f} MB, {large:,} samples "
          f"{m_large:.0f} MB (x{large / small:.0f} samples -> x{m_large / m_small:.2f} memory)")
    np.testing.assert_array_less(0.0, b)


if __name__ == "__main__":
    if sys.argv[1:2] == ["startup"]:
        startup(int(sys.argv[2]) if len(sys.argv) > 2 else 3)
    elif sys.argv[1:2] == ["tipin"]:
        tipin(*(int(a) for a in sys.argv[2:4]))
    else:
        main(*(int(a) for a in sys.argv[1:4]))
