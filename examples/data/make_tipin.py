"""Write tipin.csv: a "measured" tip-in for ``drivetrain calibrate --measurement``.

The project's own non-linear tip-in of the reference vehicle (1st gear, 18 km/h, 150 N*m after
the tip-in, a 20 ms ramp: the ``TipIn`` defaults) with hidden changes, the values a calibration
should find again:

* sideshafts stiffer, ``c7`` and ``c8`` x 1.3 (HIDDEN_CHANGE);
* the rubber joint's damping ``c4.damping`` x 0.7.

The logger starts 0.3 s before the simulation's time zero (the tip-in shows at 0.8 s of measured
time), samples at 500 Hz for 2.5 s, and white noise (seeded) is added: 0.003 m/s^2 on the
acceleration, 1.5 N*m on the sideshaft torque. Columns ``time [s]``, ``acceleration [m/s^2]``,
``sideshaft_torque [N*m]``. It is not a recording of a real car.

Run:  python examples/data/make_tipin.py [FOLDER]   (default: the current folder)

It never replaces a file: a tipin.csv that already holds the same text is left as it is ("up to
date"), any other refuses the run with one line (exit 2).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from _write_once import main as run_command_line
from _write_once import write_once

HIDDEN_CHANGE = "c7*=1.3, c8*=1.3, c4.damping*=0.7"
LOGGER_LEAD = 0.3  # s: measured time = simulation time + LOGGER_LEAD
RATE, SPAN = 500.0, 2.5  # Hz, s
NOISE_ACC, NOISE_TORQUE = 0.003, 1.5  # m/s^2, N*m (standard deviations)
SEED = 18


def text() -> str:
    """The CSV text of tipin.csv (deterministic: seeded noise, six significant digits)."""
    from drivetrain.simulation import CompiledSolver, TipIn, simulate
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl").modify(HIDDEN_CHANGE)
    result = simulate(car, TipIn(gear=1, vehicle_speed=5.0, duration=SPAN), CompiledSolver(
        rtol=1e-10))
    ds = result.dataset
    t_sim = ds["time"].values
    tm = np.round(np.arange(0.0, SPAN - LOGGER_LEAD + 0.5 / RATE, 1.0 / RATE), 6)
    rng = np.random.default_rng(SEED)
    acc = np.interp(tm - LOGGER_LEAD, t_sim, ds["acceleration"].values)
    tq = np.interp(tm - LOGGER_LEAD, t_sim, ds["spring_torque"].sel(spring="c7").values)
    acc = acc + rng.normal(0.0, NOISE_ACC, tm.size)
    tq = tq + rng.normal(0.0, NOISE_TORQUE, tm.size)
    rows = "".join(f"{a:.3f},{b:.6g},{c:.6g}\n" for a, b, c in zip(tm, acc, tq, strict=True))
    return "time [s],acceleration [m/s^2],sideshaft_torque [N*m]\n" + rows


def write(folder: Path) -> Path | None:
    """Write ``folder/tipin.csv``; ``None`` if it already holds the same text.

    Raises
    ------
    FileExistsError
        If a file of that name holds other data (it is kept and nothing is written).
    """
    return write_once(folder, "tipin.csv", text().encode("utf-8"), "make_tipin.py")


def main(argv: list[str]) -> int:
    """Command line: ``[FOLDER]``; one line and exit code 2 on bad use or a refusal."""
    return run_command_line(argv, "make_tipin.py", "tipin.csv", write)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
