"""Side by side with openTorsion (PyPI ``opentorsion``, MIT licence), the nearest open peer: the
steady-state order response of one gear, timed and compared (issue 22).

Case: the reference vehicle in 5th gear, the chain boundary, modal damping ``zeta = 0.02``,
orders 1.5, 3 and 4.5 at 500 engine speeds (600-7000 rpm), 100 N m at the flywheel per order.

* ``drivetrain``: :func:`drivetrain.response.forced_response` with every output (spring
  torques with their stiffness and damper parts, angles, speeds, accelerations, phases, the
  superposed peak-to-peak) and the peaks refined, the linear system built inside the call;
* ``openTorsion``: ``Assembly.ss_response`` over the 1500 excitation frequencies (a matrix
  inverse per frequency), and the spring torques ``c_k g_k^T q`` from its displacements.

openTorsion has no open differential (one of the reasons this project exists), so its assembly
cannot be built element by element for this chain: the Assembly is built for a plain 8-disk
chain and then given the chain's assembled ``M`` and ``K`` (``drivetrain.response.chain_system``)
and the modal damping matrix. The damping matrix of openTorsion's own ``C_modal(M, K, 0.02)``
is printed beside ours (the same modal damping, built another way), and the torques of the two
solves are compared on the speed grid (an independent solve: ``numpy.linalg.inv`` per frequency
against the project's banded kernel).

openTorsion is no dependency of drivetrain; install it where this script finds it without
touching the project's environment::

    python -m pip install --no-deps --target /tmp/ot-lib opentorsion==0.3.2
    PYTHONPATH=/tmp/ot-lib python benchmarks/compare_opentorsion.py [REPEATS]

Prints the load average, the median process time of each side over ``REPEATS`` (default 7,
interleaved, one core), their ratio, and the largest relative difference of the torques.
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
from drivetrain.vehicles import load_vehicle  # noqa: E402

GEAR = 5
ZETA = 0.02
ORDERS = [1.5, 3.0, 4.5]
RPM = np.linspace(600.0, 7000.0, 500)
AMPLITUDE = 100.0  # N m per order, as forced_response's default excitation


def opentorsion_assembly(mass: np.ndarray, stiffness: np.ndarray):
    """An openTorsion Assembly carrying the chain's ``M`` and ``K`` (see the module docstring)."""
    import opentorsion as ot

    n = mass.shape[0]
    shafts = [ot.Shaft(i, i + 1, k=1.0, I=0.0) for i in range(n - 1)]
    disks = [ot.Disk(i, I=1.0) for i in range(n)]
    assembly = ot.Assembly(shafts, disk_elements=disks)
    assembly.M = np.array(mass, dtype=float)
    assembly.K = np.array(stiffness, dtype=float)
    return assembly


def main(repeats: int = 7) -> None:
    car = load_vehicle("reference-6cyl")
    system = chain_system(car, GEAR, f"zeta={ZETA}")
    mass, stiffness, damping = system.mass, system.stiffness, system.damping_matrix
    twist, c = system.network.twist_map, system.network.stiffness
    omega = (np.asarray(ORDERS)[:, None] * RPM[None, :] * np.pi / 30.0).ravel()
    excitation = np.repeat(AMPLITUDE * system.force[:, None], omega.size, axis=1).astype(complex)

    assembly = opentorsion_assembly(mass, stiffness)
    own = assembly.C_modal(mass, stiffness, xi=ZETA)
    print(f"openTorsion's C_modal(M, K, {ZETA}) against the project's modal damping matrix: "
          f"largest difference {np.max(np.abs(own - damping)) / np.max(np.abs(damping)):.1e} "
          "of its largest entry")

    def ours():
        return forced_response(car, GEAR, orders=ORDERS, rpm=RPM, damping=f"zeta={ZETA}")

    def theirs():
        q, _ = assembly.ss_response(excitation, omega, C=damping)
        return c[:, None] * (twist @ q)

    result, torques = ours(), theirs()  # warm (compiled kernels, caches)
    t_ours, t_theirs = [], []
    for _ in range(repeats):
        for fn, out in ((ours, t_ours), (theirs, t_theirs)):
            p0 = time.process_time()
            fn()
            out.append(time.process_time() - p0)
    a, b = statistics.median(t_ours), statistics.median(t_theirs)

    ds = result.to_xarray().sel(gear=GEAR, rpm=RPM)
    mine = ds["stiffness_torque_amplitude"].values  # (order, rpm, spring)
    other = np.abs(torques).reshape(len(c), len(ORDERS), RPM.size).transpose(1, 2, 0)
    scale = np.max(other, axis=1, keepdims=True)  # per order and spring: its peak
    diff = np.max(np.abs(mine - other) / np.where(scale > 0, scale, 1.0))

    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"one gear ({GEAR}th), {len(ORDERS)} orders x {RPM.size} speeds, zeta={ZETA}: "
          f"drivetrain forced_response {1e3 * a:.2f} ms (every output, peaks refined, "
          f"{ds.sizes['rpm'] if 'rpm' in ds.sizes else RPM.size} grid speeds compared); "
          f"openTorsion ss_response + spring torques {1e3 * b:.2f} ms; openTorsion / drivetrain "
          f"{b / a:.1f}x (median of {repeats}, process time)")
    print(f"spring torques on the grid: largest difference {diff:.1e} of each spring's peak")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
