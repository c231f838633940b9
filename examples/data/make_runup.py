"""Write ``runup.csv``, the synthetic run-up that the README's ``drivetrain orders`` command reads.

A full-load run-up from 1000 to 5000 rpm in 8 s (constant angular acceleration), sampled at
2 kHz: the engine speed [rpm] and a "measured" sideshaft torque [N*m]

    T(t) = T0 + A1.5 H(r) cos(1.5 theta + phi(r)) + A3 cos(3 theta - 1) + noise,

``theta`` the crank angle, ``H(r) = 1 / sqrt((1 - r^2)^2 + (2 zeta r)^2)`` and
``phi(r) = -atan2(2 zeta r, 1 - r^2)`` the single-degree-of-freedom magnification and phase at
``r = f / f0`` (quasi-stationary passage of a mode at f0 = 60 Hz, zeta = 0.05, crossed by order
1.5 at 2400 rpm), T0 = 400 N*m, A1.5 = 20 N*m, A3 = 8 N*m, white noise 2 N*m (seed 18). It is not
a recording of a real car.

Run:  python examples/data/make_runup.py [FOLDER]   (default: the current folder)

It never replaces a file: a ``runup.csv`` that already holds the same data is left as it is ("up
to date"), any other refuses the run with one line (exit 2) before anything is written. The file
is written beside its place and linked into it, so an interrupted run leaves no half-written file.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from _write_once import main as run_command_line
from _write_once import write_once

FS, DURATION = 2000.0, 8.0  # Hz, s
RPM0, RPM1 = 1000.0, 5000.0  # rpm, start and end of the run-up
F0, ZETA = 60.0, 0.05  # Hz, damping ratio of the passed mode
T0, A15, A3, NOISE = 400.0, 20.0, 8.0, 2.0  # N*m
SEED = 18


def runup() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t [s], speed [rpm], torque [N*m])`` of the synthetic run-up."""
    t = np.round(np.arange(0.0, DURATION, 1.0 / FS), 6)
    rpm = RPM0 + (RPM1 - RPM0) * t / DURATION
    w0, alpha = RPM0 * math.pi / 30.0, (RPM1 - RPM0) * math.pi / 30.0 / DURATION
    theta = w0 * t + 0.5 * alpha * t**2
    r = 1.5 * rpm / 60.0 / F0
    h = 1.0 / np.sqrt((1.0 - r**2) ** 2 + (2.0 * ZETA * r) ** 2)
    phi = -np.arctan2(2.0 * ZETA * r, 1.0 - r**2)
    rng = np.random.default_rng(SEED)
    torque = (T0 + A15 * h * np.cos(1.5 * theta + phi) + A3 * np.cos(3.0 * theta - 1.0)
              + rng.normal(0.0, NOISE, t.size))
    return t, rpm, torque


def text() -> str:
    """The CSV text (deterministic)."""
    t, rpm, torque = runup()
    rows = "".join(f"{a:.4f},{b:.3f},{c:.4f}\n" for a, b, c in zip(t, rpm, torque, strict=True))
    return "time [s],engine_speed [rpm],torque [N*m]\n" + rows


def write(folder: Path) -> Path | None:
    """Write ``folder/runup.csv``; ``None`` if it already holds the same text.

    Raises
    ------
    FileExistsError
        If a file of that name holds other data (it is kept and nothing is written).
    """
    return write_once(folder, "runup.csv", text().encode("utf-8"), "make_runup.py")


def main(argv: list[str]) -> int:
    """Command line: ``[FOLDER]``; one line and exit code 2 on bad use or a refusal."""
    return run_command_line(argv, "make_runup.py", "runup.csv", write)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
