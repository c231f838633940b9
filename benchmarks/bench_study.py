"""Benchmark: ``drivetrain study`` warm and cold, with and without the second process.

Every study runs as ``python -m drivetrain study --out <tmp>`` in a subprocess with its own
``NUMBA_CACHE_DIR`` (a temporary folder: no real cache is touched). Two modes, interleaved so
that a change of the machine's load hits both alike:

* ``serial``: ``DRIVETRAIN_RENDER_WORKERS=0``, everything in one process, in order;
* ``parallel``: ``DRIVETRAIN_RENDER_WORKERS=1``, figures rendered in a forked worker beside the
  numerical sections and, on a cold cache, the engine kernel compiled in a forked child beside
  the other kernels;
* ``auto`` (not run unless named): the default, render workers only when a core is idle.

Printed, besides the load average before and after:

* the baseline, measured in the same run: ``python -c "import numpy"`` (median of 5);
* per mode the warm study (median of ``--repeat``; target under 20 s) as wall seconds, as a ratio
  to the baseline, and its CPU time (the process and its children: less sensitive to the load of
  a shared machine, and the price of the parallelism);
* with ``--cold``, per mode the study on an empty cache, and cold minus the warm median: the
  compile of everything a study needs (target under 90 s).

Usage: ``python benchmarks/bench_study.py [--repeat 3] [--cold] [--modes serial,parallel]``
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

MODES = {"serial": {"DRIVETRAIN_RENDER_WORKERS": "0"},
         "parallel": {"DRIVETRAIN_RENDER_WORKERS": "1"}, "auto": {}}


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """(wall, cpu) seconds of a subprocess, its own children included in the CPU time."""
    cpu0, t0 = _children_cpu(), time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    if out.returncode:
        raise SystemExit(f"benchmark step failed: {' '.join(cmd)}\n{out.stderr}")
    return wall, cpu


def _env(cache: str, mode: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "DRIVETRAIN_RENDER_WORKERS"}
    env |= MODES[mode]
    env["NUMBA_CACHE_DIR"] = cache
    return env


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="warm studies per mode (median)")
    parser.add_argument("--cold", action="store_true", help="also one cold study per mode")
    parser.add_argument("--modes", default="serial,parallel")
    args = parser.parse_args()
    modes = [m for m in args.modes.split(",") if m]
    print(f"load average {_load()}")
    base = statistics.median(_run([sys.executable, "-c", "import numpy"], dict(os.environ))[0]
                             for _ in range(5))
    print(f"baseline: python -c 'import numpy' {base:.3f} s")
    study = [sys.executable, "-m", "drivetrain", "study", "--out"]
    with tempfile.TemporaryDirectory(prefix="drivetrain-bench-study-") as root:
        cold: dict[str, tuple[float, float]] = {}
        if args.cold:
            for mode in modes:
                cache = os.path.join(root, f"cold-{mode}")
                cold[mode] = _run(study + [os.path.join(root, f"out-cold-{mode}")],
                                  _env(cache, mode))
        warm: dict[str, list[tuple[float, float]]] = {m: [] for m in modes}
        cache = os.path.join(root, "warm")
        _run(study + [os.path.join(root, "out-fill")], _env(cache, modes[0]))  # fill the cache
        for i in range(args.repeat):
            for mode in modes:
                warm[mode].append(_run(study + [os.path.join(root, f"out-{mode}-{i}")],
                                       _env(cache, mode)))
        for mode in modes:
            walls = [w for w, _ in warm[mode]]
            wall, cpu = statistics.median(walls), statistics.median(c for _, c in warm[mode])
            print(f"{mode:>8} warm study: median {wall:5.1f} s of "
                  f"{', '.join(f'{w:.1f}' for w in walls)} = {wall / base:5.0f}x baseline "
                  f"(target under 20 s), CPU {cpu:5.1f} s")
            if mode in cold:
                c_wall, c_cpu = cold[mode]
                print(f"{mode:>8} cold study: {c_wall:5.1f} s (CPU {c_cpu:5.1f} s); compile "
                      f"(cold - warm) {c_wall - wall:5.1f} s = {(c_wall - wall) / base:5.0f}x "
                      f"baseline (target under 90 s), CPU {c_cpu - cpu:5.1f} s")
    print(f"load average {_load()}")


if __name__ == "__main__":
    main()
