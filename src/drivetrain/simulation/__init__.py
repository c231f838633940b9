"""Non-linear time simulation of the drivetrain and the vehicle (paper §2.2-2.3, §3, §4.5).

The model is assembled from the torsional network (:class:`DrivetrainModel`), a manoeuvre says
what is driven (:class:`TipIn`, :class:`SteadyPeriodic`), a solver integrates
(:class:`CompiledSolver`, :class:`ScipySolver`), and :func:`simulate` joins them into a
:class:`SimulationResult`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports

_WHERE = {
    "CompiledSolver": "solvers", "DrivetrainModel": "model", "ScipySolver": "solvers",
    "SimulationResult": "result", "SteadyPeriodic": "manoeuvres", "SteadyState": "initial",
    "TipIn": "manoeuvres", "TorqueInput": "torque", "simulate": "simulate",
    "steady_state": "initial", "GearShift": "shifts", "TipOut": "shifts", "Phase": "phases",
    "simulate_phases": "phases", "Launch": "launch", "PrescribedMotion": "driver",
}
"""Public name -> submodule, imported on first use (xarray and scipy.optimize only when a
result or a steady state is made; the compiled kernels import without either)."""

if TYPE_CHECKING:
    from drivetrain.simulation.driver import PrescribedMotion
    from drivetrain.simulation.initial import SteadyState, steady_state
    from drivetrain.simulation.launch import Launch
    from drivetrain.simulation.manoeuvres import SteadyPeriodic, TipIn
    from drivetrain.simulation.model import DrivetrainModel
    from drivetrain.simulation.phases import Phase, simulate_phases
    from drivetrain.simulation.result import SimulationResult
    from drivetrain.simulation.shifts import GearShift, TipOut
    from drivetrain.simulation.simulate import simulate
    from drivetrain.simulation.solvers import CompiledSolver, ScipySolver
    from drivetrain.simulation.torque import TorqueInput


__getattr__, __dir__, __all__ = lazy_exports(__name__, _WHERE)
