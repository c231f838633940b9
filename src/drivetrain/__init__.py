"""drivetrain: vehicle drivetrain oscillation analysis.

Shuffle (first drivetrain eigenfrequency, excited by a tip-in) against cyclic irregularity (a
higher eigenfrequency excited by the engine's firing order), after

    Eigenfrequency based sensitivity analysis of vehicle drivetrain oscillations
    (the method of Dresig & Holzweißig 2010, "Dynamics of Machinery", §4 of the paper).

The package separates *what* from *how*: parameter sets (``drivetrain.vehicles``), the torsional
network that is the single source of truth for the mechanics (``drivetrain.network``), modal
analysis (``drivetrain.modal``), eigenfrequency sensitivities (``drivetrain.sensitivity``).
"""

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports
from drivetrain._version import __version__

if TYPE_CHECKING:
    from drivetrain.errors import (
        DrivetrainError,
        ModificationError,
        ParameterError,
        ResultFileError,
    )
    from drivetrain.results import load_result

# lazy: ``import drivetrain`` (and ``drivetrain --help``) stays light
__getattr__, __dir__, _public = lazy_exports(__name__, {
    "DrivetrainError": "errors", "ModificationError": "errors", "ParameterError": "errors",
    "ResultFileError": "errors", "load_result": "results"})
__all__ = [*_public, "__version__"]
