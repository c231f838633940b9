"""``simulate(vehicle, manoeuvre, solver)``: the one entry point of the time simulation."""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain.simulation.result import SimulationResult
from drivetrain.simulation.solvers import CompiledSolver

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import Manoeuvre, Solver, System

__all__ = ["simulate"]


def simulate(system: System, manoeuvre: Manoeuvre, solver: Solver | None = None
             ) -> SimulationResult:
    """Run ``manoeuvre`` on a vehicle (or a ready :class:`DrivetrainModel`).

    Parameters
    ----------
    system
        A :class:`~drivetrain.vehicles.Vehicle` (the manoeuvre picks the gear) or a
        :class:`~drivetrain.simulation.model.DrivetrainModel`.
    manoeuvre
        :class:`~drivetrain.simulation.manoeuvres.TipIn`,
        :class:`~drivetrain.simulation.manoeuvres.SteadyPeriodic` or any object with
        ``prepare(system) -> Prepared``.
    solver
        Default :class:`~drivetrain.simulation.solvers.CompiledSolver` ``()``.

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> from drivetrain.simulation import TipIn, simulate
    >>> result = simulate(load_vehicle("reference-6cyl"),
    ...                   TipIn(gear=1, vehicle_speed=5.0, torque=250.0, duration=1.0))
    >>> bool(result["acceleration"].max() > 1.0)
    True
    """
    prepared = manoeuvre.prepare(system)
    solver = solver or CompiledSolver()
    out = solver.solve(prepared.model, prepared.y0, prepared.torque, prepared.t_eval)
    if hasattr(out, "event_times"):
        return SimulationResult.from_output(prepared.model, out, prepared.torque,
                                            prepared.attrs)
    return SimulationResult.from_solution(prepared.model, out.t, out.y, prepared.torque,
                                          {**prepared.attrs, **out.stats},
                                          modes=getattr(out, "modes", None))
