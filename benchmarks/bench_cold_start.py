"""Benchmark: the first run on a fresh install - cold numba compilation - and the warm study.

Every measurement runs in a subprocess with a fresh, empty ``NUMBA_CACHE_DIR`` (a temporary
folder, removed afterwards), so no real cache is touched and every kernel compiles from scratch.
Printed:

* the baseline, measured in the same run: a fresh process that compiles one small reference
  kernel (a dependent multiply-add loop), the fixed cost of numba in a new process;
* per kernel of a ``drivetrain study`` (modal sweep, drivetrain simulation, engine): the first
  call in a fresh cache (cold: compile) and in a second process on that cache (warm: load),
  each as seconds and as a ratio to the baseline;
* what the compile notice would say at that moment (:func:`drivetrain.progress.compile_estimate`,
  with the speed probe of the same moment), beside the compile time it estimates;
* ``drivetrain study`` (all sections, all figures) on a fresh cache (cold) and then warm, the
  median of ``--repeat`` warm runs; cold minus warm is the compile time of everything a study
  needs (target: under 90 s on the 2-core development machine; warm study under 20 s).

Usage: ``python benchmarks/bench_cold_start.py [--repeat 3] [--no-study] [--only modal,...]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

from drivetrain import progress as pg

BASELINE = """
import time
t0 = time.perf_counter()
from numba import njit
@njit
def chain(n):
    x = 1.0
    s = 0.0
    for _ in range(n):
        x = x * 1.0000001 + 1e-9
        s += x
    return s
chain(10)
print(f"{time.perf_counter() - t0:.3f}")
"""

SETUP = {
    "modal": ("from drivetrain.vehicles import load_vehicle\n"
              "from drivetrain.modal import modal_sweep\n"
              "import numpy as np\n"
              "car = load_vehicle('reference-6cyl')\n"
              "net = car.simplified(1)\n"),
    "simulation": ("from drivetrain.vehicles import load_vehicle\n"
                   "from drivetrain.simulation import TipIn, simulate\n"
                   "car = load_vehicle('reference-6cyl')\n"),
    "response": ("from drivetrain.vehicles import load_vehicle\n"
                 "from drivetrain.response import forced_response\n"
                 "car = load_vehicle('reference-6cyl')\n"),
    "engine": ("from drivetrain.engine import three_cylinder\n"
               "from drivetrain.engine.manoeuvres import steady\n"
               "engine = three_cylinder()\n"),
}
FIRST_CALL = {
    "modal": "modal_sweep(net, np.tile(net.stiffness, (4, 1)))",
    "simulation": "simulate(car, TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=0.05))",
    "response": "forced_response(car, 5, orders=[1.5, 3], damping='elements')",
    "engine": "engine.simulate(steady(1000.0, 1.0, cycles=1, settle_time=0.0))",
}


def _timed_call(kernel: str) -> str:
    return (f"{SETUP[kernel]}import time\nt0 = time.perf_counter()\n{FIRST_CALL[kernel]}\n"
            "print(f'{time.perf_counter() - t0:.3f}')\n")


def _env(cache: str) -> dict[str, str]:
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = cache
    for var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(var, "1")
    return env


def _python(code: str, cache: str) -> float:
    out = subprocess.run([sys.executable, "-c", code], env=_env(cache), capture_output=True,
                         text=True)
    if out.returncode:
        raise SystemExit(f"benchmark step failed:\n{code}\n{out.stderr}")
    return float(out.stdout.strip().splitlines()[-1])


def _study(cache: str, out: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "drivetrain", "study", "--out", out], env=_env(cache),
                   capture_output=True, text=True, check=True)
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="warm studies (median)")
    parser.add_argument("--no-study", action="store_true")
    parser.add_argument("--only", default="modal,simulation,response,engine",
                        help="kernels, comma separated")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
          f"{os.getloadavg()[2]:.2f}")
    with tempfile.TemporaryDirectory(prefix="drivetrain-bench-cache-") as root:
        base = _python(BASELINE, os.path.join(root, "baseline"))
        print(f"baseline: numba import + compile of a small loop kernel {base:.2f} s")
        total = 0.0
        for kernel in [k for k in args.only.split(",") if k]:
            cache = os.path.join(root, kernel)
            # what the compile notice says at this moment (progress.compile_estimate: the
            # quiet time scaled by the speed probe and the load), against what it takes
            probe = statistics.median(pg.speed_probe() for _ in range(5))
            low, high = pg.compile_estimate([kernel], probe=probe)
            cold = _python(_timed_call(kernel), cache)
            warm = _python(_timed_call(kernel), cache)
            total += cold - warm
            print(f"{kernel:>10}: first call cold {cold:7.2f} s ({cold / base:5.1f}x baseline), "
                  f"warm (cache load) {warm:5.2f} s; compile {cold - warm:.1f} s, the notice "
                  f"said {low:.0f}-{high:.0f} s (speed probe {probe * 1e3:.2f} ms, reference "
                  f"{pg.PROBE_SECONDS * 1e3:.2f} ms)")
        print(f"sum of the cold compiles (cold - warm) {total:.1f} s = {total / base:.0f}x "
              "baseline (target under 90 s)")
        if args.no_study:
            return
        cache = os.path.join(root, "study")
        cold = _study(cache, os.path.join(root, "s-cold"))
        warm = [_study(cache, os.path.join(root, f"s-warm-{i}")) for i in range(args.repeat)]
        median = statistics.median(warm)
        print(f"drivetrain study: cold {cold:.1f} s, warm median {median:.1f} s of "
              f"{', '.join(f'{w:.1f}' for w in warm)} (target under 20 s); compile "
              f"{cold - median:.1f} s = {(cold - median) / base:.0f}x baseline")
        print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} "
              f"{os.getloadavg()[2]:.2f}")


if __name__ == "__main__":
    main()
