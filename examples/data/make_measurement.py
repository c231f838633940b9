"""Write the example inputs that the README's commands name: trace.csv and run.mf4.

Both are synthetic, made here so that every documented command runs as printed:

``trace.csv``
    An engine torque trace for ``drivetrain simulate tip-in --torque trace.csv``: the level-road
    load of the reference vehicle in 1st gear at 18 km/h (about 4 N*m), then at 0.5 s a 20 ms
    ramp to 150 N*m (the defaults of ``TipIn``), 1 kHz, 3 s.
``run.mf4``
    A "measured" longitudinal acceleration for ``drivetrain simulate compare``: the step
    response of a damped oscillator, ``a(t) = a_ss (1 - exp(-zeta w t) (cos(w_d t) +
    zeta / sqrt(1 - zeta^2) sin(w_d t)))`` after the tip-in, with the shuffle frequency of the
    full model (2.9 Hz, README table), damping ratio 0.1, the steady acceleration
    ``a_ss = dT u3 u6 / (r m)`` of the reference vehicle (rotating inertias neglected) and white
    noise of 0.005 m/s^2 (seeded). It is not a recording of a real car.

Run:  python examples/data/make_measurement.py [FOLDER]   (default: the current folder)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

T_TIP = 0.5  # s, tip-in time (TipIn default)
RISE = 0.02  # s, ramp time (TipIn default)
T_BASE, T_STEP = 4.0, 150.0  # N*m, before and after the tip-in
# reference-6cyl.toml: 1st gear 4.055, final drive 3.077, dynamic radius 0.314 m, mass 1640 kg
U3, U6, RADIUS, MASS = 4.055, 3.077, 0.314, 1640.0
F_SHUFFLE, ZETA = 2.9, 0.1  # Hz (README: full model, 1st gear), damping ratio (assumed)


def torque_trace(t: np.ndarray) -> np.ndarray:
    """Engine torque [N*m]: base load, linear ramp over RISE from T_TIP, then the step value."""
    ramp = np.clip((t - T_TIP) / RISE, 0.0, 1.0)
    return T_BASE + (T_STEP - T_BASE) * ramp


def acceleration(t: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Synthetic measured acceleration [m/s^2]: damped step response after the tip-in."""
    a_ss = (T_STEP - T_BASE) * U3 * U6 / (RADIUS * MASS)
    w = 2.0 * math.pi * F_SHUFFLE
    wd = w * math.sqrt(1.0 - ZETA**2)
    tau = np.clip(t - T_TIP, 0.0, None)
    step = 1.0 - np.exp(-ZETA * w * tau) * (np.cos(wd * tau)
                                            + ZETA / math.sqrt(1.0 - ZETA**2) * np.sin(wd * tau))
    return a_ss * step + rng.normal(0.0, 0.005, t.size)


def write(folder: Path) -> list[Path]:
    """Write trace.csv and run.mf4 into ``folder``; return their paths."""
    from asammdf import MDF, Signal

    folder.mkdir(parents=True, exist_ok=True)
    t = np.round(np.arange(0.0, 3.0 + 5e-4, 1e-3), 6)
    csv = folder / "trace.csv"
    rows = "".join(f"{ti:.3f},{ti_q:.6g}\n" for ti, ti_q in zip(t, torque_trace(t), strict=True))
    csv.write_text("time [s],torque [N*m]\n" + rows, encoding="utf-8")
    tm = np.round(np.arange(0.0, 3.0 + 1e-3, 2e-3), 6)
    mdf = MDF()
    mdf.append([Signal(acceleration(tm, np.random.default_rng(8)), tm, name="acceleration",
                       unit="m/s^2", comment="synthetic: see make_measurement.py")])
    mf4 = folder / "run.mf4"
    mdf.save(mf4, overwrite=True)
    return [csv, mf4]


if __name__ == "__main__":
    for path in write(Path(sys.argv[1]) if len(sys.argv) > 1 else Path.cwd()):
        print(f"wrote {path}")
