"""Output times of a simulation, checked before anything is computed.

A simulation stores every state and the derived quantities (twists, spring torques, speeds,
accelerations, node speeds, tire forces, ...) at every output sample, as 8-byte floats. The
size of that result follows from the duration, the sample rate and the model before the
integration starts; a run whose result would exceed :data:`MAX_OUTPUT_BYTES` is refused with the
estimate (``--duration 1e9`` at 1 kHz would need terabytes), instead of failing after minutes or
exhausting the memory.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.simulation.model import DrivetrainModel

__all__ = ["MAX_OUTPUT_BYTES", "check_output_size", "output_bytes", "output_times",
           "values_per_sample"]

MAX_OUTPUT_BYTES = 2**30
"""Largest estimated result of one simulation [bytes]: 1 GiB (of the order of 10^3 simulated
seconds at 1 kHz for the reference vehicle). The working memory of the run, the netCDF file and
the plots come on top of it."""


def values_per_sample(model: DrivetrainModel) -> int:
    """Floats a result stores per output sample for ``model``: the state (as integrated), twist
    and torque of every spring, speed and acceleration of every degree of freedom, the speed of
    every node, slip, force and load of every wheel, state, slip speed and capacity of every
    friction element, the contact of every backlash, the stage of every curve, the energy
    ledger, the driver's reaction, and the scalar series (engine torque and speed, energy,
    vehicle speed, acceleration, axle loads)."""
    net = model.network
    nodes = sum(1 for nd in net.nodes if nd != "ground")
    return (int(model.ny) + 2 * int(model.m) + 2 * int(model.n) + nodes
            + 3 * len(model.wheel_nodes) + 3 * int(model.n_fric) + int(model.n_lash) + 8
            + int(model.n_led) + int(model.n_curve) + (model.driver is not None))


def output_bytes(duration: float, sample_rate: float, model: DrivetrainModel) -> float:
    """Estimated size [bytes] of the result: samples x :func:`values_per_sample` x 8."""
    return (math.floor(duration * sample_rate + 0.5) + 1.0) * values_per_sample(model) * 8.0


def _size(n: float) -> str:
    for unit, scale in (("TiB", 2.0**40), ("GiB", 2.0**30), ("MiB", 2.0**20)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n / 1024.0:.3g} KiB"


def check_output_size(duration: float, sample_rate: float, model: DrivetrainModel,
                      key: str = "duration") -> None:
    """Refuse a simulation whose result would not fit (before anything is computed).

    Parameters
    ----------
    duration, sample_rate
        Simulated time [s] and output samples per second [Hz].
    model
        The model to be simulated (it sets the values per sample).
    key
        Name of the duration in error messages.

    Raises
    ------
    ParameterError
        If the duration or the rate is not a positive finite number, or the estimated result
        (:func:`output_bytes`) exceeds :data:`MAX_OUTPUT_BYTES`.
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise ParameterError("must be positive", key=key, value=duration, expected="s")
    if not (math.isfinite(sample_rate) and sample_rate > 0.0):
        raise ParameterError("must be positive", key="sample_rate", value=sample_rate,
                             expected="Hz")
    size = output_bytes(duration, sample_rate, model)
    if size > MAX_OUTPUT_BYTES:
        longest = MAX_OUTPUT_BYTES / (values_per_sample(model) * 8.0 * sample_rate)
        raise ParameterError(
            f"the result would need about {_size(size)} ({duration * sample_rate + 1:.4g} "
            f"samples of {values_per_sample(model)} values at {sample_rate:g} Hz), above the "
            f"limit of {_size(MAX_OUTPUT_BYTES)}", key=key, value=duration,
            expected=f"at most {longest:.4g} s")


def output_times(duration: float, sample_rate: float, model: DrivetrainModel,
                 key: str = "duration") -> np.ndarray:
    """The output times ``k / sample_rate``, ``k = 0 .. round(duration sample_rate)`` [s],
    after :func:`check_output_size`."""
    check_output_size(duration, sample_rate, model, key)
    n = int(round(duration * sample_rate))
    return np.arange(n + 1) / sample_rate
