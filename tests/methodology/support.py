"""Shared helpers of the methodology tests: the reference vehicle, a user vehicle file and an
independent eigen-solver (scipy on the network's matrices)."""

from __future__ import annotations

import functools
import math
from importlib import resources
from pathlib import Path

import numpy as np
import scipy.linalg

from drivetrain.vehicles import Vehicle, load_vehicle

REFERENCE_FILE = Path(str(resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"))


@functools.cache
def reference() -> Vehicle:
    return load_vehicle("reference-6cyl")


def frequencies(vehicle: Vehicle, gear: int) -> np.ndarray:
    """Eigenfrequencies [Hz] of the simplified chain by scipy.linalg.eigh on C and M."""
    network = vehicle.simplified(gear)
    omega2 = scipy.linalg.eigh(network.stiffness_matrix(), network.mass_matrix(),
                               eigvals_only=True)
    return np.sqrt(np.clip(omega2, 0.0, None)) / (2.0 * math.pi)


def eigen_rtol(vehicle: Vehicle, gear: int) -> np.ndarray:
    """Relative accuracy of each eigenfrequency of the simplified chain in double precision.

    A symmetric eigensolver returns every eigenvalue within ``p(n) eps ||A||_2`` of the exact
    one (LAPACK Users' Guide, 3rd ed., §4.7.1; ``p(n)`` taken as ``n``), ``||A||_2 = w^2_max``
    for the mass-normalised problem; a frequency ``f = sqrt(w^2) / 2 pi`` has half the relative
    error of its ``w^2``: ``n eps w^2_max / (2 w_k^2)``. Two solvers (scipy here, the package's
    LAPACK or QL kernel there) may each err by that much: compare with twice this.
    """
    f = frequencies(vehicle, gear)
    elastic = f[f > 0.0]
    eps = float(np.finfo(float).eps)
    return len(f) * eps * (elastic[-1] / elastic) ** 2 / 2


def scaled(vehicle: Vehicle, factors: dict[str, float]) -> Vehicle:
    """``vehicle`` with parameters multiplied (per-gear values entry by entry)."""
    values = {}
    for name, factor in factors.items():
        value = vehicle.get(name)
        values[name] = (tuple(v * factor for v in value) if isinstance(value, tuple)
                        else value * factor)
    return vehicle.with_values(values)


def write_user_vehicle(folder: Path) -> Path:
    """A user's vehicle file: the reference with another name, softer sideshafts, its own
    modification and use cases in other gears (2nd gear shuffle, 6th gear boom)."""
    text = REFERENCE_FILE.read_text(encoding="utf-8")
    head = text.split("# --- the paper's palliation measures")[0]
    head = head.replace('name = "reference-6cyl"', 'name = "my-car"')
    head = head.replace('stiffness = "14.52 kN*m/rad"', 'stiffness = "12 kN*m/rad"')
    head += '''
[modifications.soft]
expression = "c2*=0.7"
title = "softer DMF"

[use_cases.shuffle]
gear = 2
mode = 1
objective = "raise"

[use_cases.boom]
gear = 6
mode = 2
objective = "lower"
'''
    path = folder / "my-car.toml"
    path.write_text(head, encoding="utf-8")
    return path
