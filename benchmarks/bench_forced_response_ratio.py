"""Benchmark (issue 21): the full order response against numpy doing the same work stacked.

Work: the reference chain, 6 gears x 3 orders (1.5, 3, 4.5) x 500 speeds (600-7000 rpm),
``damping="elements"``, flat 100 N m excitation.

* ``drivetrain``: :func:`drivetrain.response.forced_response` with every output (all spring
  torques, stiffness and damper parts, angles, speeds, accelerations, phases, the superposed
  peak-to-peak) and the peaks refined (:func:`~drivetrain.response.harmonic.refine_peaks`),
  the linear systems built inside the call;
* ``numpy``: on the unrefined grid, from the assembled ``M``, ``C``, ``D`` of the six chains:
  build the 9000 complex 8x8 ``Z = C - Omega^2 M + i Omega D``, one stacked
  :func:`numpy.linalg.solve`, amplitude and phase of every spring torque.

Prints the median of ``repeats`` runs of each (interleaved, one core) and their ratio
``drivetrain / numpy`` (1.0: as fast as numpy's unrefined stacked solve) in wall and in process
time (on a shared machine the process time is the steadier), with the load average, and the
median process time of each stage of the call (building the six systems, the compiled
refinement, the solve and outputs on the refined grid, the superposed peak-to-peak, the
dataset), to show where the time goes, and the one-gear case of issue 22 (5th gear, modal
damping ``zeta=0.02``) against numpy's stacked work for that gear. Usage::

    python benchmarks/bench_forced_response_ratio.py [REPEATS]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy/numba load

import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from drivetrain.response import chain_system, forced_response  # noqa: E402
from drivetrain.vehicles import load_vehicle  # noqa: E402

ORDERS = [1.5, 3.0, 4.5]
RPM = np.linspace(600.0, 7000.0, 500)
GEARS = list(range(1, 7))


def numpy_work(mass, stiff, damp, force, twist, c, d, omega):
    """The stacked numpy solve of all gears, orders and speeds, and amplitude and phase of every
    spring torque ``(c_k + i Omega d_k) g_k^T q``."""
    w = omega[None, :, None, None]
    z = stiff[:, None] - w**2 * mass[:, None] + 1j * w * damp[:, None]
    rhs = np.broadcast_to(100.0 * force[:, None, :, None], z.shape[:-1] + (1,))
    q = np.linalg.solve(z.reshape(-1, *z.shape[-2:]), rhs.reshape(-1, rhs.shape[-2], 1))
    q = q.reshape(z.shape[:-1])
    t = (c[:, None, :] + 1j * omega[None, :, None] * d[:, None, :]) * (q @ twist.T)
    return np.abs(t), np.angle(t)


def main(repeats: int = 3) -> float:
    car = load_vehicle("reference-6cyl")
    systems = [chain_system(car, g) for g in GEARS]
    mass = np.stack([s.mass for s in systems])
    stiff = np.stack([s.stiffness for s in systems])
    damp = np.stack([s.damping_matrix for s in systems])
    force = np.stack([s.force for s in systems])
    c = np.stack([s.network.stiffness for s in systems])
    d = np.stack([s.spring_damping for s in systems])
    twist = systems[0].network.twist_map
    omega = (np.asarray(ORDERS)[:, None] * RPM[None, :] * np.pi / 30.0).ravel()

    def ours():
        return forced_response(car, GEARS, orders=ORDERS, rpm=RPM)

    def theirs():
        return numpy_work(mass, stiff, damp, force, twist, c, d, omega)

    ours()
    theirs()  # warm (compiled kernels, caches)
    t_ours, t_np, c_ours, c_np = [], [], [], []
    for _ in range(repeats):
        for fn, wall, cpu in ((ours, t_ours, c_ours), (theirs, t_np, c_np)):
            t0, p0 = time.perf_counter(), time.process_time()
            fn()
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - p0)
    a, b = statistics.median(t_ours), statistics.median(t_np)
    ca, cb = statistics.median(c_ours), statistics.median(c_np)
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"uptime: {uptime}")
    print(f"forced_response (6 gears x 3 orders x 500 speeds, all outputs, peaks refined): "
          f"{1e3 * a:.1f} ms; numpy stacked solve of the unrefined grid + amplitude and phase: "
          f"{1e3 * b:.1f} ms; ratio {a / b:.2f}x (median of {repeats}; process time "
          f"{1e3 * ca:.1f} / {1e3 * cb:.1f} ms = {ca / cb:.2f}x)")
    stages(car, repeats)
    one_gear(car, repeats)
    return a / b


def one_gear(car, repeats: int) -> None:
    """The peer comparison's case of issue 22 (one gear, 3 orders x 500 speeds, modal damping)
    against the same stacked numpy work for that gear, in process time: the per-call fixed cost
    is the difference."""
    damping = "zeta=0.02"
    s = chain_system(car, 5, damping)
    omega = (np.asarray(ORDERS)[:, None] * RPM[None, :] * np.pi / 30.0).ravel()
    args = (s.mass[None], s.stiffness[None], s.damping_matrix[None], s.force[None],
            s.network.twist_map, s.network.stiffness[None], s.spring_damping[None], omega)
    t_ours, t_np = [], []
    for fn, out in ((lambda: forced_response(car, 5, orders=ORDERS, rpm=RPM, damping=damping),
                     t_ours), (lambda: numpy_work(*args), t_np)):
        fn()
        for _ in range(max(repeats, 5)):
            p0 = time.process_time()
            fn()
            out.append(time.process_time() - p0)
    a, b = statistics.median(t_ours), statistics.median(t_np)
    print(f"one gear (5th), 3 orders x 500 speeds, {damping}: forced_response {1e3 * a:.2f} ms, "
          f"numpy stacked {1e3 * b:.2f} ms (process time), ratio {a / b:.2f}x, fixed cost "
          f"{1e3 * (a - b):.2f} ms")


def stages(car, repeats: int) -> None:
    """Median process time of each stage of :func:`forced_response`, called one by one."""
    from drivetrain.response.damping import parse_damping
    from drivetrain.response.excitation import parse_excitation
    from drivetrain.response.harmonic import output_fields, peak_to_peak_parts, refine_peaks
    from drivetrain.response.result import build_dataset

    model, exc = parse_damping(None), parse_excitation("100 N*m")
    full = forced_response(car, GEARS, orders=ORDERS, rpm=RPM).rpm
    systems = {g: chain_system(car, g, model) for g in GEARS}
    fields = output_fields(systems, ORDERS, full, exc)
    parts_re, parts_im = fields["spring_torque_re"], fields["spring_torque_im"]
    ptp = peak_to_peak_parts(parts_re, parts_im, ORDERS).transpose(0, 2, 1)
    work = {
        "systems": lambda: [chain_system(car, g, model) for g in GEARS],
        "refinement": lambda: [refine_peaks(s, ORDERS, RPM, exc) for s in systems.values()],
        "solve + outputs": lambda: output_fields(systems, ORDERS, full, exc),
        "peak-to-peak": lambda: peak_to_peak_parts(parts_re, parts_im, ORDERS),
        "dataset": lambda: build_dataset(systems, fields, ptp, ORDERS, full, RPM, exc, model,
                                         "chain"),
    }
    parts = []
    for name, fn in work.items():
        fn()
        times = []
        for _ in range(repeats):
            t0 = time.process_time()
            fn()
            times.append(time.process_time() - t0)
        parts.append(f"{name} {1e3 * statistics.median(times):.1f}")
    print(f"stages [ms process time, {full.size} speeds after refinement]: " + ", ".join(parts))


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
