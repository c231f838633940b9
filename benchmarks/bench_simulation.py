"""Benchmark: a 3 s tip-in of the reference vehicle on one core.

Two cases: every spring linear (the reference vehicle as loaded, the case measured before the
non-linear elements) and the same vehicle with all the non-linear elements of its file active
(``Vehicle.with_nonlinear_elements()``: DMF arc-spring stages with friction, clutch, final-drive
backlash; events located).

Prints
* the compiled DOPRI5 (numba kernel + compiled loop) as times faster than real time (best of
  ``--repeat`` runs of the integrator, and of the whole ``simulate`` call with the outputs);
* the same manoeuvre with :func:`scipy.integrate.solve_ivp` (RK45, same tolerances) on the plain
  numpy right-hand side, measured in the same run, and the ratio;
* the numba compile time: a fresh process on an empty numba cache folder (cold; a temporary
  ``NUMBA_CACHE_DIR``, so no real cache is touched) and a second one on that cache (warm:
  loading only), first call of each;
* the largest difference of the two solutions (speeds, rad/s).

Usage: ``python benchmarks/bench_simulation.py [--repeat 7] [--no-scipy] [--no-compile]``
"""

from __future__ import annotations

import os

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

DURATION = 3.0
FIRST_CALL = """
import time
t0 = time.perf_counter()
from drivetrain.vehicles import load_vehicle
from drivetrain.simulation import TipIn, simulate
car = load_vehicle("reference-6cyl")
t1 = time.perf_counter()
simulate(car, TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=0.05))
print(f"{time.perf_counter() - t1:.3f}")
"""


def _first_call(cache: str) -> float:
    """First call in a fresh process on the numba cache folder ``cache`` (empty: cold)."""
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = cache
    out = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True,
                         env=env, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _calibration() -> float:
    """ns per iteration of a dependent multiply-add chain: how much of a core this run gets
    (other jobs and hypervisor steal inflate every figure; about 1-3 ns on an idle core)."""
    from numba import njit

    @njit
    def chain(n: int) -> float:
        x = 1.0
        s = 0.0
        for _ in range(n):
            x = x * 1.0000001 + 1e-9
            s += x
        return s

    chain(10)
    best = 1e9
    for _ in range(3):
        t0 = time.perf_counter()
        chain(20_000_000)
        best = min(best, time.perf_counter() - t0)
    return best / 20_000_000 * 1e9


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument("--no-scipy", action="store_true")
    parser.add_argument("--no-compile", action="store_true")
    args = parser.parse_args()

    if not args.no_compile:
        with tempfile.TemporaryDirectory(prefix="drivetrain-bench-cache-") as cache:
            cold = _first_call(cache)
            warm = _first_call(cache)
        print(f"numba first call: cold (compile, fresh cache) {cold:.2f} s, "
              f"warm (cache load) {warm:.2f} s")

    from drivetrain.simulation import CompiledSolver, ScipySolver, TipIn, simulate
    from drivetrain.vehicles import load_vehicle

    print(f"machine calibration: dependent multiply-add {_calibration():.2f} ns/iteration "
          f"(load average {os.getloadavg()[0]:.2f})")
    full = load_vehicle("reference-6cyl").with_nonlinear_elements()
    tip = TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=DURATION)
    # the linear chain (every spring linear, the case before issue 11) and the reference vehicle
    # with all its non-linear elements active (DMF stages and friction, clutch, final-drive lash)
    cases = {"linear springs": full.linear_elements(), "all non-linear elements": full}
    for label, car in cases.items():
        prep = tip.prepare(car)
        results = {}
        for method in ("dopri5", "rk43"):
            solver = CompiledSolver(method=method)
            solver.solve(prep.model, prep.y0, prep.torque, prep.t_eval)  # warm-up
            times, whole = [], []
            for _ in range(args.repeat):
                out = solver.solve(prep.model, prep.y0, prep.torque, prep.t_eval)
                times.append(out.stats["wall_time_s"])
                t0 = time.perf_counter()
                simulate(car, tip, solver)
                whole.append(time.perf_counter() - t0)
            best = min(times)
            results[method] = (best, out)
            print(f"{label}, compiled {method}: {out.stats['n_steps']} steps, "
                  f"{out.stats['n_rejected']} rejected, {out.stats['n_rhs']} RHS calls, "
                  f"{out.stats['n_events']} events; integrator best {best * 1e3:.1f} ms "
                  f"(median {np.median(times) * 1e3:.1f} ms) = {DURATION / best:.0f}x real time "
                  f"(median {DURATION / np.median(times):.0f}x); whole simulate() best "
                  f"{min(whole) * 1e3:.1f} ms = {DURATION / min(whole):.0f}x")
        if label == "linear springs":
            linear = (prep, results)
    prep, results = linear
    best, out = results["rk43"]
    solver = CompiledSolver()
    if args.no_scipy:
        return
    ref = ScipySolver(method="RK45", rtol=solver.rtol, atol_torque=solver.atol_torque,
                      atol_speed=solver.atol_speed, h_max=np.inf)
    sc = ref.solve(prep.model, prep.y0, prep.torque, prep.t_eval)
    t_sc = sc.stats["wall_time_s"]
    print(f"solve_ivp RK45 on the numpy RHS: {sc.stats['n_rhs']} RHS calls, {t_sc:.2f} s = "
          f"{DURATION / t_sc:.2f}x real time")
    print(f"ratio solve_ivp / compiled rk43: {t_sc / best:.0f}x "
          f"(dopri5: {t_sc / results['dopri5'][0]:.0f}x)")
    ws = slice(prep.model.m, prep.model.m + prep.model.n)
    diff = np.max(np.abs(sc.y[:, ws] - out.y[:, ws]))
    print(f"largest speed difference between the two: {diff:.2e} rad/s")


if __name__ == "__main__":
    main()
