"""Benchmark: single-model latency of loading a vehicle and of one modal analysis.

Measured in the same run, on one core, against the baseline of one
``scipy.linalg.eigh(C, M)`` of the same chain (the reference vehicle's simplified chain in 1st
gear, 8 degrees of freedom, matrices assembled beforehand):

* ``load_vehicle("reference-6cyl")``, warm (the parsed built-in is cached); target < 5 ms;
* ``modal_analysis(vehicle, 1)``, warm: eigenfrequencies, shapes, phi and kappa (eq. (20), (21));
  target < 1 ms and at most 20x the baseline;
* for information: ``modal_analysis(vehicle.modify("c2*=1.1"), 1)``, a new variant each call
  (network assembled afresh), the first (cold) ``load_vehicle`` of this process, and a fresh
  Python process that imports, loads and analyses (the between-process cache of the built-in
  warm), against ``python -c "import numpy"``.

Each figure is the median of ``repeats`` timings of ``number`` calls. Usage::

    python benchmarks/bench_latency.py [repeats]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core, before numpy loads

import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import timeit  # noqa: E402
from collections.abc import Callable  # noqa: E402

import scipy.linalg  # noqa: E402

from drivetrain.modal import modal_analysis  # noqa: E402
from drivetrain.vehicles import load_vehicle  # noqa: E402


def _median_seconds(func: Callable[[], object], number: int, repeats: int) -> float:
    return statistics.median(timeit.repeat(func, number=number, repeat=repeats)) / number


def main(repeats: int = 7) -> None:
    start = time.perf_counter()
    car = load_vehicle("reference-6cyl")
    cold_load = time.perf_counter() - start
    chain = car.simplified(1)
    stiffness, mass = chain.stiffness_matrix(), chain.mass_matrix()

    modal_analysis(car, 1)  # warm: the chain of gear 1 is built once per vehicle
    t_eigh = _median_seconds(lambda: scipy.linalg.eigh(stiffness, mass), 2000, repeats)
    t_load = _median_seconds(lambda: load_vehicle("reference-6cyl"), 2000, repeats)
    t_modal = _median_seconds(lambda: modal_analysis(car, 1), 500, repeats)
    t_variant = _median_seconds(lambda: modal_analysis(car.modify("c2*=1.1"), 1), 200, repeats)

    result = modal_analysis(car, 1)
    print(f"chain: {chain.n_dofs} degrees of freedom, {len(chain.springs)} springs; "
          f"mode 1 = {result.frequencies_hz[0]:.3f} Hz; median of {repeats} repeats")
    print(f"baseline scipy.linalg.eigh(C, M):            {t_eigh * 1e3:8.4f} ms")
    print(f"load_vehicle('reference-6cyl'), warm:        {t_load * 1e3:8.4f} ms  "
          f"RATIO {t_load / t_eigh:6.1f}x eigh   (target < 5 ms)")
    print(f"modal_analysis(vehicle, 1), warm:            {t_modal * 1e3:8.4f} ms  "
          f"RATIO {t_modal / t_eigh:6.1f}x eigh   (target < 1 ms, <= 20x)")
    print(f"modal_analysis(vehicle.modify(...), 1):      {t_variant * 1e3:8.4f} ms  "
          f"RATIO {t_variant / t_eigh:6.1f}x eigh   (new variant: network built afresh)")
    print(f"first load_vehicle of this process (cold):   {cold_load * 1e3:8.1f} ms")

    def process(code: str) -> float:
        times = []
        for _ in range(3):
            start = time.perf_counter()
            subprocess.run([sys.executable, "-c", code], check=True)
            times.append(time.perf_counter() - start)
        return statistics.median(times)

    process(_FRESH)  # fills the between-process cache if it is empty
    t_numpy = process("import numpy")
    t_fresh = process(_FRESH)
    print(f"fresh process: import, load, modal_analysis: {t_fresh * 1e3:8.1f} ms  "
          f"RATIO {t_fresh / t_numpy:6.1f}x python -c 'import numpy' ({t_numpy * 1e3:.0f} ms)")


_FRESH = ("from drivetrain.vehicles import load_vehicle\n"
          "from drivetrain.modal import modal_analysis\n"
          "modal_analysis(load_vehicle('reference-6cyl'), 1).to_dict()\n")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
