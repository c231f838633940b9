"""Benchmark: forced response of the 8-DOF reference chain.

Two measurements, each against a plain numpy baseline in the same run on one core:

1. **Full order response**: 3 orders x 500 speeds x 6 gears (9,000 harmonic solves plus every
   output) by :func:`drivetrain.response.forced_response` (``refine=False``; with refinement for
   information), against a Python loop of ``np.linalg.solve`` per solve.
   Median of 15 calls.
2. **Variant batch**: 1 order x 500 speeds per variant, the sideshaft torque (``c7``), by
   :func:`drivetrain.response.batch.batch_response` with the compiled kernels (modal damping:
   modal superposition; element dampers: banded complex-symmetric solve), against the numpy
   reference that calls ``np.linalg.solve`` once per variant on the stacked 500 speeds, and
   (on a subset) a loop of ``np.linalg.solve`` per solve.

Prints times, variant responses per second and ratios (median of ``repeats`` runs), and for the
fast paths the process time too (the machine may be shared: wall time then includes waiting
for a core, process time is the one-core cost). Usage::

    python benchmarks/bench_response.py [N_VARIANTS]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy/numba load

import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from drivetrain.response import chain_system, forced_response  # noqa: E402
from drivetrain.response.batch import batch_response  # noqa: E402
from drivetrain.vehicles import load_vehicle  # noqa: E402

CPU: list[float] = []  # process-time medians of the fast paths, in the order measured


def _median(fun, repeats: int, cpu: bool = False) -> float:
    """Median wall time [s] of ``repeats`` calls; with ``cpu`` the median process time is
    appended to :data:`CPU` (on a shared machine the process time is the one-core cost)."""
    times, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fun()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    if cpu:
        CPU.append(statistics.median(cpus))
    return statistics.median(times)


def full_order_response(car, repeats: int) -> None:
    repeats = max(repeats, 15)  # a call takes tens of ms: the median of few is noise
    orders = [1.5, 3.0, 4.5]
    rpm = np.linspace(600, 7000, 500)
    gears = list(range(1, 7))
    forced_response(car, gears, orders=orders, rpm=rpm, refine=False)  # warm
    t_fast = _median(lambda: forced_response(car, gears, orders=orders, rpm=rpm,
                                             refine=False), repeats, cpu=True)
    t_plain = _median(lambda: forced_response(car, gears, orders=orders, rpm=rpm,
                                              refine=False, superpose=False), repeats, cpu=True)
    t_refined = _median(lambda: forced_response(car, gears, orders=orders, rpm=rpm), 1)
    systems = [chain_system(car, g) for g in gears]
    w = (np.asarray(orders)[:, None] * rpm[None, :] * np.pi / 30).ravel()

    def loop():
        for s in systems:
            for wi in w:
                z = s.stiffness - wi**2 * s.mass + 1j * wi * s.damping_matrix
                np.linalg.solve(z, 100.0 * s.force)

    t_loop = _median(loop, 3)
    print(f"full order response (8 DOF, 3 orders x 500 speeds x 6 gears, all outputs): "
          f"{1e3 * t_fast:.1f} ms warm (process time {1e3 * CPU[-2]:.1f} ms), "
          f"{1e3 * t_plain:.1f} ms without the superposed peak-to-peak (process time "
          f"{1e3 * CPU[-1]:.1f} ms; refined peaks: {1e3 * t_refined:.0f} ms); "
          f"np.linalg.solve loop (solves only): {1e3 * t_loop:.1f} ms; "
          f"ratio {t_loop / t_fast:.1f}x ({t_loop / t_plain:.1f}x)")


def variants(car, n: int, repeats: int) -> None:
    net = car.network(5).grounded(car.wheel_nodes)
    rng = np.random.default_rng(2024)
    c = net.stiffness * rng.uniform(0.5, 1.5, (n, len(net.springs)))
    j = net.inertia * rng.uniform(0.5, 1.5, (n, len(net.inertias)))
    rpm = np.linspace(600, 7000, 500)
    k = list(net.spring_names).index("c7")
    w = 1.5 * rpm * np.pi / 30
    for damping in ("zeta=0.05", "elements"):
        kw = dict(stiffness=c, inertia=j, orders=[1.5], rpm=rpm, damping=damping,
                  springs=["c7"])
        batch_response(car, 5, **{**kw, "stiffness": c[:4], "inertia": j[:4]})  # compile
        t_fast = _median(lambda kw=kw: batch_response(car, 5, **kw), repeats, cpu=True)
        m = max(n // 20, 50)
        sub = {**kw, "stiffness": c[:m], "inertia": j[:m]}
        t_ref = _median(lambda sub=sub: batch_response(car, 5, backend="numpy", **sub),
                        repeats) * n / m
        base = chain_system(car, 5, damping)
        mm, cc = net.mass_matrix(j[:5]), net.stiffness_matrix(c[:5])

        def loop(mm=mm, cc=cc, base=base):
            for v in range(mm.shape[0]):
                for wi in w:
                    z = cc[v] - wi**2 * mm[v] + 1j * wi * base.damping_matrix
                    q = np.linalg.solve(z, 100.0 * base.force)
                    abs(net.stiffness[k] * (net.twist_map[k] @ q))

        t_loop = _median(loop, 1) * n / 5
        rate = n / t_fast
        print(f"variants, damping {damping!r}: {n} x 500 speeds in {t_fast:.3f} s = "
              f"{rate:,.0f} variant responses/s (per process second {n / CPU[-1]:,.0f}/s); "
              f"numpy stacked solve {n / t_ref:,.0f}/s "
              f"(ratio {t_ref / t_fast:.1f}x); np.linalg.solve loop {n / t_loop:,.0f}/s "
              f"(ratio {t_loop / t_fast:.0f}x)")


def main(n: int = 20_000, repeats: int = 3) -> None:
    car = load_vehicle("reference-6cyl")
    print(f"load average: {os.getloadavg()[0]:.2f} (1 min)")
    full_order_response(car, repeats)
    variants(car, n, repeats)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20_000)
