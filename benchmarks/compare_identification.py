"""Side by side: ``drivetrain.analysis.identification`` (matrix pencil) and the N4SID of the
package ``nfoursid`` (Van Overschee & De Moor 1994; PyPI, MIT licence), output-only, on the
same seeded signals: two damped modes and an offset at 30, 20 and 10 dB, and the project's own
tip-in (sideshaft torque).

``nfoursid`` is no dependency of drivetrain; run this in a private environment that has it:

    python -m venv --system-site-packages /tmp/identify-venv
    /tmp/identify-venv/bin/pip install nfoursid
    PYTHONPATH=src /tmp/identify-venv/bin/python benchmarks/compare_identification.py

N4SID is given the order the pencil chose (its own choice needs its eigenvalue plot) and 100
block rows (as the pencil parameter); its poles are filtered to the same band and 0 < zeta < 1.
"""

from __future__ import annotations

import math
import os
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from drivetrain.analysis.identification import identify_modes  # noqa: E402

MODES = [(3.0, 0.05, 1.0, 0.4), (11.0, 0.04, 0.3, -1.0)]
BAND = (0.5, 40.0)
BLOCK_ROWS = 100  # as the pencil parameter L (with 20, N4SID doubles the damping at 30 dB)


def ringing(t: np.ndarray, snr_db: float | None, seed: int) -> np.ndarray:
    clean = np.zeros(t.size)
    for f, z, a, ph in MODES:
        wn = 2 * math.pi * f / math.sqrt(1 - z * z)
        clean += a * np.exp(-z * wn * t) * np.cos(2 * math.pi * f * t + ph)
    if snr_db is None:
        return clean + 1.0
    sigma = math.sqrt(float(np.mean(clean**2)) / 10 ** (snr_db / 10))
    return clean + 1.0 + np.random.default_rng(seed).normal(0.0, sigma, t.size)


def n4sid(t: np.ndarray, y: np.ndarray, order: int, band: tuple[float, float]
          ) -> list[tuple[float, float]]:
    from nfoursid.nfoursid import NFourSID

    dt = float(t[1] - t[0])
    frame = pd.DataFrame({"y": y})
    model = NFourSID(frame, output_columns=["y"], num_block_rows=min(BLOCK_ROWS, y.size // 4))
    model.subspace_identification()
    ss, _ = model.system_identification(rank=order)
    s = np.log(np.linalg.eigvals(ss.a).astype(complex)) / dt
    f = s.imag / (2 * np.pi)
    z = -s.real / np.abs(s)
    keep = (s.imag > 0) & (f >= band[0]) & (f <= band[1]) & (z > 0) & (z < 1)
    return sorted(zip(f[keep].tolist(), z[keep].tolist(), strict=True))


def row(name: str, t: np.ndarray, y: np.ndarray, band: tuple[float, float]) -> None:
    t0 = time.perf_counter()
    ours = identify_modes(t, y, band=band, bootstrap=0)
    t1 = time.perf_counter()
    theirs = n4sid(t, y, int(ours.dataset.attrs["order"]), band)
    t2 = time.perf_counter()
    pencil = ", ".join(f"{f:.4f} Hz/{z:.4f}" for f, z in zip(ours.frequencies_hz,
                                                               ours.damping_ratios, strict=True))
    other = ", ".join(f"{f:.4f} Hz/{z:.4f}" for f, z in theirs)
    print(f"{name:28s} pencil ({(t1 - t0) * 1e3:6.1f} ms): {pencil}")
    print(f"{'':28s} N4SID  ({(t2 - t1) * 1e3:6.1f} ms): {other}")


def main() -> None:
    print("truth: 3.0000 Hz/0.0500, 11.0000 Hz/0.0400")
    t = np.arange(0.0, 3.0, 0.005)
    row("noise-free", t, ringing(t, None, 0), BAND)
    for snr in (30.0, 20.0, 10.0):
        row(f"{snr:.0f} dB (seed 1)", t, ringing(t, snr, 1), BAND)
    from drivetrain.simulation import TipIn, simulate
    from drivetrain.vehicles import load_vehicle

    run = simulate(load_vehicle("reference-6cyl"),
                   TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=1.2))
    tt = run.dataset["time"].values
    keep = tt >= 0.55
    print("tip-in c7, linearised at 0.875 s: 2.862 Hz/0.087 (0.083..0.10 over the window), "
          "15.84 Hz/0.117")
    row("tip-in c7 0.55..1.2 s", tt[keep][::5], run.spring_torque("c7")[keep][::5], (1.0, 20.0))


if __name__ == "__main__":
    main()
