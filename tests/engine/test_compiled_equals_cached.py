"""A kernel compiled in this process and the same kernel loaded from the numba cache give the
same bits: the first run after an install equals every later one and every pool worker.

With LLVM's ``reassoc`` fast-math flag the engine kernel broke this (results some 1e-12 apart,
numba 0.68): the check runs the engine and the drivetrain simulation once on an empty cache
folder (everything compiled) and once on the filled folder (everything loaded), in fresh
processes, and compares the results bit for bit.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow

_PROBE = """
import math
from drivetrain._numba_cache import cache_dir
from drivetrain.engine import load_engine
from drivetrain.simulation import TipIn, simulate
from drivetrain.vehicles import load_vehicle

run = load_engine("three-cylinder").steady(speed=1000 * math.pi / 30, pedal=0.5, cycles=2)
tip = simulate(load_vehicle("reference-6cyl").with_nonlinear_elements(),
               TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=0.5))
values = [*run.torque, *run.time, *tip["acceleration"].values]
print(len(values), sum(1 for _ in (cache_dir() / "engine").glob("*.nbc")))
print(" ".join(float(v).hex() for v in values))
"""


def _probe(cache) -> tuple[str, int]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                         text=True, check=True)
    head, values = out.stdout.strip().splitlines()
    return values, int(head.split()[1])


def test_a_freshly_compiled_kernel_equals_the_one_loaded_from_the_cache(tmp_path):
    compiled, _ = _probe(tmp_path)
    loaded, n_cached = _probe(tmp_path)
    assert n_cached > 0  # the second process had a cache to load
    assert loaded == compiled
