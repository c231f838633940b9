"""What ``simulate(system, manoeuvre, solver)`` accepts, as structural types.

A *system* is a vehicle or a ready drivetrain model; a *manoeuvre* is anything that makes itself
concrete for a system (``prepare``); a *solver* anything that integrates a prepared model. The
built-in ones (``TipIn``, ``SteadyPeriodic``; ``CompiledSolver``, ``ScipySolver``) satisfy these
protocols; a user's own manoeuvre or solver needs no base class.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, TypeAlias, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from drivetrain.simulation.manoeuvres import Prepared
    from drivetrain.simulation.model import DrivetrainModel
    from drivetrain.simulation.solvers import SolverOutput
    from drivetrain.simulation.torque import TorqueInput
    from drivetrain.vehicles import Vehicle

__all__ = ["Manoeuvre", "Solver", "System"]

System: TypeAlias = "Vehicle | DrivetrainModel"
"""A vehicle (the manoeuvre picks gear and grade) or a ready :class:`DrivetrainModel`."""


@runtime_checkable
class Manoeuvre(Protocol):
    """Says what is done: made concrete for one system by :meth:`prepare`."""

    def prepare(self, system: System) -> Prepared:
        """The model, start state, torque input and output times for ``system``."""
        ...


@runtime_checkable
class Solver(Protocol):
    """Says how it is integrated."""

    def solve(self, model: DrivetrainModel, y0: np.ndarray, torque: TorqueInput,
              t_eval: np.ndarray, t0: float = 0.0) -> SolverOutput:
        """States of ``model`` from ``y0`` at ``t_eval`` [s] under ``torque``."""
        ...
