"""Side-by-side comparison with rota-order (PyPI ``rota-order``, GPL-3.0-or-later, module ``rota``),
an independent order-tracking library, on the same synthetic run-ups (issue 18).

It is a documented comparison only: rota-order is not a dependency of drivetrain (and its licence
would not fit one); install it in a private environment to run this script::

    python3 -m venv --system-site-packages /tmp/rota-venv
    /tmp/rota-venv/bin/pip install --no-deps rota-order==0.3.0
    PYTHONPATH=src /tmp/rota-venv/bin/python benchmarks/compare_rota.py

For each case it prints the largest relative amplitude error against the closed form of
drivetrain's :func:`~drivetrain.analysis.orders.order_analysis`, of rota's
``rpm_order_map`` + ``order_slice`` (peak amplitude, 8-revolution Hann frames, 75 % overlap)
and of rota's ``tracked_harmonics`` (phase-locked demodulation over 8-revolution frames), and the
phase error of the two that give a phase. Measured here (rota-order 0.3.0; 1000 -> 4000 rpm in
16 s at 4 kHz, orders 1.5 (10) and 3 (3)):

=========================================  ===================  ==============  ==================
case                                        drivetrain            rota map+slice  rota tracked
=========================================  ===================  ==============  ==================
constant order 1.5, 0.3 rad                 2.6e-4, 2e-6 rad      3.1e-5          4e-9, 2e-9 rad
SDOF passage, zeta 0.05                     3.2e-3, 2.1e-3 rad    3.3e-3          6.4e-3, 5.4e-3 rad
SDOF passage, zeta 0.01 (peak smeared)      6.6e-2, 4.7e-2 rad    6.7e-2          1.2e-1, 8.8e-2 rad
=========================================  ===================  ==============  ==================

The windowed transforms agree with each other at the resonance (the error there is the window's
averaging over 8 revolutions, the same in both); rota's envelope, interpolated between frames to
every sample, is smoother on a constant order and smears a sharp peak more.
"""

from __future__ import annotations

import math

import numpy as np

from drivetrain.analysis.orders import crank_phase, order_analysis

F0 = 60.0  # Hz


def sdof(order: float, rpm: np.ndarray, zeta: float) -> np.ndarray:
    r = order * rpm / 60.0 / F0
    return 1.0 / (1.0 - r**2 + 2j * zeta * r)


def case(name: str, zeta: float | None) -> None:
    import rota.extract
    import rota.maps
    import rota.slices

    fs, duration = 4000.0, 16.0
    t = np.arange(0.0, duration, 1.0 / fs)
    w0, alpha = 1000 * math.pi / 30, 3000 * math.pi / 30 / duration
    theta = w0 * t + 0.5 * alpha * t**2
    rpm_t = (w0 + alpha * t) * 30 / math.pi
    h = sdof(1.5, rpm_t, zeta) if zeta else np.full(t.size, np.exp(0.3j))
    x = 10 * np.abs(h) * np.cos(1.5 * theta + np.angle(h)) + 3 * np.cos(3 * theta - 1.0)

    ours = order_analysis(t, x, crank_phase(t, t, rpm_t * math.pi / 30), [1.5])
    rpm = ours["rpm"].values
    z = ours["amplitude"].values[0] * np.exp(1j * ours["phase"].values[0])
    truth = 10 * (sdof(1.5, rpm, zeta) if zeta else np.full(rpm.size, np.exp(0.3j)))
    print(f"{name}:")
    print(f"  drivetrain     amplitude {np.max(np.abs(np.abs(z) / np.abs(truth) - 1)):.2e}, "
          f"phase {np.max(np.abs(np.angle(z / truth))):.2e} rad ({rpm.size} windows)")

    m = rota.maps.rpm_order_map(x, fs, rpm_t, order_resolution=1 / 8, overlap=0.75,
                                amplitude="peak", max_order=6.0)
    sl = rota.slices.order_slice(m, 1.5, method="peak")
    r_rpm = np.asarray(sl.rpm, dtype=float)
    r_amp = np.asarray(sl.amplitude, dtype=float)
    ok = np.isfinite(r_amp)
    ref = 10 * np.abs(sdof(1.5, r_rpm[ok], zeta) if zeta else np.ones(ok.sum()))
    print(f"  rota map+slice amplitude {np.max(np.abs(r_amp[ok] / ref - 1)):.2e}")

    th = rota.extract.tracked_harmonics(x, fs, rpm_t, [1.5], window_revs=8.0, overlap=0.75)
    env = np.asarray(th.envelopes).reshape(t.size, -1)[:, 0]
    mid = slice(int(0.1 * t.size), int(0.9 * t.size))
    ref = 10 * (h if zeta else np.full(t.size, np.exp(0.3j)))
    err = np.max(np.abs(np.abs(env[mid]) / np.abs(ref[mid]) - 1))
    phase = np.max(np.abs(np.angle(env[mid] / ref[mid])))
    print(f"  rota tracked   amplitude {err:.2e}, phase {phase:.2e} rad (middle 80 %)")


if __name__ == "__main__":
    case("constant order 1.5 (10, 0.3 rad) beside order 3", None)
    case("order 1.5 through a mode at 60 Hz, zeta 0.05", 0.05)
    case("order 1.5 through a mode at 60 Hz, zeta 0.01", 0.01)
