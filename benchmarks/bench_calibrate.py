"""Benchmark: a time-domain calibration of two parameters on the reference vehicle (issue 18:
under 60 s), with a baseline measured in the same run.

The measurement: tipin.csv of ``examples/data/make_tipin.py`` (the reference tip-in with c7, c8
x 1.3 and c4.damping x 0.7 hidden, 500 Hz for 2.2 s, seeded noise), made in memory. Timed,
interleaved so that a drifting machine load hits both alike, median of ``repeats``:

* ``calibrate``: :func:`drivetrain.sensitivity.updating.update_model` fitting ``c7+c8`` and
  ``c4.damping`` (and the time shift) to the acceleration;
* the baseline: one compiled simulation of the same tip-in (the same duration and tolerance), the
  unit the fit is made of.

Prints the times, the ratio (about the number of simulations the fit needs), the load and the
fitted factors. Usage::

    python benchmarks/bench_calibrate.py [REPEATS]   # sets the thread variables to 1 itself
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads

import io  # noqa: E402
import runpy  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from drivetrain.io.measurements import load_measurement  # noqa: E402
from drivetrain.sensitivity.updating import update_model  # noqa: E402
from drivetrain.simulation import CompiledSolver, TipIn, simulate  # noqa: E402
from drivetrain.vehicles import load_vehicle  # noqa: E402

SCRIPT = Path(__file__).resolve().parents[1] / "examples" / "data" / "make_tipin.py"


def measurement():
    text = runpy.run_path(str(SCRIPT))["text"]()
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "tipin.csv"
        path.write_text(text)
        return load_measurement(path)["acceleration"]


def main(repeats: int = 3) -> None:
    car = load_vehicle("reference-6cyl")
    channel = measurement()
    span = float(channel.time[-1] - channel.time[0])
    tip = TipIn(gear=1, vehicle_speed=5.0, duration=0.5 + span + 0.5)
    simulate(car, tip, CompiledSolver(rtol=1e-8))  # compile / load the kernels
    fits, sims, result = [], [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = update_model(car, channel, ["c7+c8", "c4.damping"], gear=1)
        fits.append(time.perf_counter() - start)
        start = time.perf_counter()
        simulate(car, tip, CompiledSolver(rtol=1e-8))
        sims.append(time.perf_counter() - start)
    assert result is not None
    fit, sim = statistics.median(fits), statistics.median(sims)
    out = io.StringIO()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores", file=out)
    print(f"calibrate, 2 factors + shift ({result.dataset.attrs['simulations']} simulations): "
          f"{fit:.2f} s  (target < 60 s; median of {repeats})", file=out)
    print(f"baseline, one simulation of the tip-in: {sim * 1e3:.1f} ms", file=out)
    print(f"ratio calibrate / simulation: {fit / sim:.1f}", file=out)
    for name, factor in result.factors.items():
        lo, hi = result.intervals[name]
        print(f"{name}: x{factor:.4f} (95 % {lo:.4f}..{hi:.4f})", file=out)
    sys.stdout.write(out.getvalue())


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
