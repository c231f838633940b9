"""Benchmark: order tracking of a 60 s run-up at 10 kHz (issue 18: target under 5 s).

Compares, in the same run on one core:

* ``drivetrain``: :func:`drivetrain.analysis.orders.crank_phase` and
  :func:`~drivetrain.analysis.orders.order_analysis` (anti-alias filter, angle resampling, Hann
  windows of 8 revolutions at 75 % overlap, orders 1.5 and 3 plus the spectrum to order 6);
* the baseline: :func:`scipy.signal.stft` of the same signal in the time domain (Hann windows of
  4096 samples, 75 % overlap): what an analysis without order tracking costs.

Prints the best of ``repeats`` for each and the ratio. Usage::

    python benchmarks/bench_orders.py [REPEATS]      # sets the thread variables to 1 itself
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads

import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
from scipy.signal import stft  # noqa: E402

from drivetrain.analysis.orders import crank_phase, order_analysis  # noqa: E402

TARGET_S = 5.0


def main(repeats: int = 3) -> None:
    fs, duration = 10_000.0, 60.0
    t = np.arange(0.0, duration, 1.0 / fs)
    w0, alpha = 1000 * math.pi / 30, 5000 * math.pi / 30 / duration  # 1000 -> 6000 rpm
    omega = w0 + alpha * t
    theta_true = w0 * t + 0.5 * alpha * t**2
    rng = np.random.default_rng(18)
    x = (20 * np.cos(1.5 * theta_true + 0.3) + 8 * np.cos(3 * theta_true)
         + rng.normal(0.0, 1.0, t.size))
    ours, base = [], []
    for _ in range(repeats):
        start = time.perf_counter()
        result = order_analysis(t, x, crank_phase(t, t, omega), [1.5, 3.0])
        ours.append(time.perf_counter() - start)
        start = time.perf_counter()
        stft(x, fs=fs, window="hann", nperseg=4096, noverlap=3072)
        base.append(time.perf_counter() - start)
    best, ref = min(ours), min(base)
    amp = result["amplitude"].values
    print(f"orders on {duration:g} s at {fs:g} Hz ({t.size} samples, "
          f"{result.dataset.sizes['window']} windows, {result.dataset.attrs['samples_per_rev']} "
          f"samples/rev): {best:.3f} s (target {TARGET_S:g} s: "
          f"{'met' if best < TARGET_S else 'MISSED'})")
    print(f"baseline scipy.signal.stft of the same signal: {ref:.3f} s; ratio {best / ref:.1f}")
    print(f"order 1.5 amplitude {amp[0].min():.3f}..{amp[0].max():.3f} (20 put in), "
          f"order 3 {amp[1].min():.3f}..{amp[1].max():.3f} (8 put in)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
