"""Start-up latency of the command line against ``python -c "import numpy"`` (issue 9).

Each case is a fresh interpreter (``sys.executable -m drivetrain ...``), timed wall-clock, the
median of N repeats; the baseline ``python -c "import numpy"`` is measured in the same run,
interleaved with the cases, so that the ratios hold on a loaded machine. Targets: ``--help`` and
``modal --help`` at most 4x the baseline (0.4 s on an idle machine), ``modal reference-6cyl
--gear 1 --json`` under 1.0 s warm (the first call is a warm-up and not counted).

Run:  python benchmarks/bench_cli.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

CASES = {
    "drivetrain --help": ["-m", "drivetrain", "--help"],
    "drivetrain modal --help": ["-m", "drivetrain", "modal", "--help"],
    "drivetrain modal reference-6cyl --gear 1 --json": ["-m", "drivetrain", "modal",
                                                        "reference-6cyl", "--gear", "1",
                                                        "--json"],
}
BASELINE = ["-c", "import numpy"]


def wall(args: list[str]) -> float:
    """Seconds of one fresh interpreter running ``args`` (output discarded)."""
    start = time.perf_counter()
    subprocess.run([sys.executable, *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    repeats = parser.parse_args().repeats
    for args in (BASELINE, *CASES.values()):  # warm the caches (bytecode, numba, file system)
        wall(args)
    times: dict[str, list[float]] = {name: [] for name in ("baseline", *CASES)}
    for _ in range(repeats):
        for name, args in (("baseline", BASELINE), *CASES.items()):
            times[name].append(wall(args))
    base = statistics.median(times["baseline"])
    print(f"load average {os.getloadavg()[0]:.2f}, median of {repeats} runs")
    label = 'python -c "import numpy"'
    print(f"{label:<52} {base:7.3f} s   1.00x")
    for name in CASES:
        t = statistics.median(times[name])
        print(f"{name:<52} {t:7.3f} s  {t / base:5.2f}x")


if __name__ == "__main__":
    main()
