"""drivetrain: vehicle drivetrain oscillation analysis.

Shuffle (first drivetrain eigenfrequency, excited by a tip-in) against cyclic irregularity (a
higher eigenfrequency excited by the engine's firing order), after

    Eigenfrequency based sensitivity analysis of vehicle drivetrain oscillations
    (the method of Dresig & Holzweißig 2010, "Dynamics of Machinery", §4 of the paper).

The package separates *what* from *how*: parameter sets (``drivetrain.vehicles``), the torsional
network that is the single source of truth for the mechanics (``drivetrain.network``), modal
analysis (``drivetrain.modal``), eigenfrequency sensitivities (``drivetrain.sensitivity``).
"""

from drivetrain._version import __version__
from drivetrain.errors import DrivetrainError, ModificationError, ParameterError, ResultFileError

__all__ = ["DrivetrainError", "ModificationError", "ParameterError", "ResultFileError",
           "__version__", "load_result"]


def __getattr__(name: str) -> object:
    # lazy: ``import drivetrain`` (and ``drivetrain --help``) stays light
    if name == "load_result":
        from drivetrain.results import load_result

        return load_result
    raise AttributeError(f"module 'drivetrain' has no attribute {name!r}")
