"""Write ``runup-model.csv``: a synthetic run-up whose 1.5th order is the reference model's own
forced response with a hidden change, read by the README's ``drivetrain response --compare``.

The "measured" vehicle is ``reference-6cyl`` with the DMF arc spring ``c2`` softened to 0.85
times its value (the hidden change the comparison is to find). In 5th gear its sideshaft ``c7``
torque at the 1.5th engine order (flat excitation 100 N*m, the file's element dampers) is the
steady forced response ``X(n)`` of that model, put on a linear run-up from 500 to 2000 rpm in
20 s sampled at 1 kHz (:func:`drivetrain.response.order_comparison.model_runup`):

    T(t) = 200 N*m + Re(X(n(t)) exp(1.5 i theta(t))) + noise (1 N*m, seed 18),

``theta = w0 t + alpha t^2 / 2``. It is not a recording of a real car.

Run:  python examples/data/make_model_runup.py [FOLDER]   (default: the current folder)

It never replaces a file: a ``runup-model.csv`` that already holds the same data is left as it
is ("up to date"), any other refuses the run with one line (exit 2) before anything is written.
The file is written beside its place and linked into it (no half-written file).
"""

from __future__ import annotations

import sys
from pathlib import Path

from _write_once import main as run_command_line
from _write_once import write_once

NAME = "runup-model.csv"
HIDDEN = "c2 *= 0.85"  # the change the comparison should find
GEAR, ORDER, ELEMENT = 5, 1.5, "c7"
RPM = (500.0, 2000.0)  # rpm
DURATION, FS = 20.0, 1000.0  # s, Hz
MEAN, NOISE, SEED = 200.0, 1.0, 18  # N*m, N*m


def text() -> str:
    """The CSV text (deterministic)."""
    from drivetrain.response.order_comparison import model_runup
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl").modify(HIDDEN)
    t, rpm, torque = model_runup(car, GEAR, element=ELEMENT, order=ORDER, rpm=RPM,
                                 duration=DURATION, sample_rate=FS, mean=MEAN, noise=NOISE,
                                 seed=SEED)
    rows = "".join(f"{a:.4f},{b:.4f},{c:.4f}\n" for a, b, c in zip(t, rpm, torque, strict=True))
    return "time [s],engine_speed [rpm],torque [N*m]\n" + rows


def write(folder: Path) -> Path | None:
    """Write ``folder/runup-model.csv``; ``None`` if it already holds the same text.

    Raises
    ------
    FileExistsError
        If a file of that name holds other data (it is kept and nothing is written).
    """
    return write_once(folder, NAME, text().encode("utf-8"), "make_model_runup.py")


def main(argv: list[str]) -> int:
    """Command line: ``[FOLDER]``; one line and exit code 2 on bad use or a refusal."""
    return run_command_line(argv, "make_model_runup.py", NAME, write)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
