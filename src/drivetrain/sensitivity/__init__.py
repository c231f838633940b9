"""Eigenfrequency sensitivities (paper eq. (15)-(21)), first-order prediction, the exact
"how much" variation and calibration (model updating).

The names are loaded lazily (PEP 562) so that importing the package stays light. This package
builds on :mod:`drivetrain.modal`; the energy fractions themselves live in
:mod:`drivetrain.modal.energy`.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "energy_fractions": "coefficients",
    "FitResult": "fitting",
    "FrequencyTarget": "fitting",
    "calibrate": "fitting",
    "required_variation": "fitting",
    "Prediction": "prediction",
    "compare_variation": "prediction",
    "predict_frequencies": "prediction",
    "relative_changes": "prediction",
    "CalibrationSpec": "spec",
    "load_calibration_spec": "spec",
    "run_calibration": "spec",
    "ModelUpdate": "updating",
    "update_model": "updating",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"drivetrain.sensitivity.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'drivetrain.sensitivity' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
