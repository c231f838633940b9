"""Benchmark: ``identify_modes`` on 10 s at 1 kHz (issue 18: under 1 s), with a baseline measured
in the same run.

The signal: two damped modes (3 Hz, zeta 0.02; 11 Hz, zeta 0.03) on an offset, white noise at
30 dB (seeded). Timed, best of ``repeats``, interleaved so that a drifting machine load hits
both alike:

* ``identify``: :func:`drivetrain.analysis.identification.identify_modes` with the band 1:20 Hz
  (FIR decimation, order criterion, stabilisation diagram, 100 bootstrap fits);
* ``identify, no band``: the same without a band (no decimation; 10,000-row Hankel matrix);
* the baseline: one ``numpy.linalg.svd`` of the Hankel matrix that the pencil would use without
  decimation (9,900 x 101), the core operation of the method done once.

Prints the times and the ratios. Usage::

    python benchmarks/bench_identify.py [REPEATS]   # sets the thread variables to 1 itself
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from numpy.lib.stride_tricks import sliding_window_view  # noqa: E402

from drivetrain.analysis.identification import MAX_PENCIL, identify_modes  # noqa: E402


def signal() -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(0.0, 10.0, 0.001)
    clean = np.zeros(t.size)
    for f, z, a in ((3.0, 0.02, 1.0), (11.0, 0.03, 0.3)):
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        clean += a * np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t)
    sigma = math.sqrt(float(np.mean(clean**2)) / 10**3)
    return t, 1.0 + clean + np.random.default_rng(18).normal(0.0, sigma, t.size)


def best(fun, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fun()
        times.append(time.perf_counter() - start)
    return min(times)


def main(repeats: int = 3) -> None:
    t, y = signal()
    identify_modes(t, y, band=(1.0, 20.0), bootstrap=2)  # imports (scipy.signal, xarray)
    hankel = np.ascontiguousarray(sliding_window_view(y, MAX_PENCIL + 1))
    ours, plain, base = [], [], []
    for _ in range(repeats):
        ours.append(best(lambda: identify_modes(t, y, band=(1.0, 20.0)), 1))
        plain.append(best(lambda: identify_modes(t, y), 1))
        base.append(best(lambda: np.linalg.svd(hankel, full_matrices=False), 1))
    result = identify_modes(t, y, band=(1.0, 20.0))
    found = zip(result.frequencies_hz, result.damping_ratios, strict=True)
    print("modes: " + ", ".join(f"{f:.4f} Hz / {z:.4f}" for f, z in found))
    print(f"identify, band 1:20 Hz (decimation {result.dataset.attrs['decimation']}): "
          f"{min(ours):.3f} s  (target < 1 s)")
    print(f"identify, no band:                       {min(plain):.3f} s")
    print(f"baseline, one SVD of the {hankel.shape[0]} x {hankel.shape[1]} Hankel matrix: "
          f"{min(base):.3f} s")
    print(f"ratio identify / SVD: {min(ours) / min(base):.2f} (band), "
          f"{min(plain) / min(base):.2f} (no band)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
