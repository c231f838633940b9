"""Preloaded by the fork server of a local sweep pool (``multiprocessing`` forkserver preload):
importing this module loads, once, what every time-simulation worker needs, before the workers
are forked from that server: the evaluation modules, the compiled simulation kernels from
numba's cache (one short nominal tip-in of the reference vehicle) and the shuffle metrics'
scipy.signal / scipy.optimize. Workers forked afterwards share it instead of each importing and
loading it again (pool start-up of issue 12).

Importing it anywhere else only costs that warm-up; numbers never depend on it.
"""

from __future__ import annotations

__all__ = ["warm"]


def warm() -> None:
    """Import the sweep evaluation and run one 1.5 s tip-in of ``reference-6cyl`` as a sweep
    evaluates it (kernels from the numba cache, the shuffle metrics)."""
    from drivetrain.simulation.manoeuvres import TipIn
    from drivetrain.sweep.evaluate import _tipin_metrics
    from drivetrain.vehicles import load_vehicle

    _tipin_metrics(load_vehicle("reference-6cyl"),
                   TipIn(gear=1, vehicle_speed=20 / 3.6, torque=150.0, t_tip=0.3, duration=1.5))


def _tie() -> None:
    """In the fork server of a sweep: die with the sweep's process (its pid in the environment,
    :mod:`drivetrain.sweep.lifeline`)."""
    import os

    from drivetrain.sweep.lifeline import PARENT_ENV, tie_to

    pid = os.environ.get(PARENT_ENV, "")
    if pid.isdigit():
        tie_to(int(pid), thread=False)


_tie()
try:
    warm()
except Exception:  # noqa: BLE001 - a failed warm-up only means workers load lazily
    pass
