"""Eigenfrequency sensitivities (paper eq. (15)-(21)), first-order prediction, the exact
"how much" variation and calibration (model updating).

The names are loaded lazily (PEP 562) so that importing the package stays light. This package
builds on :mod:`drivetrain.modal`; the energy fractions themselves live in
:mod:`drivetrain.modal.energy`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports

if TYPE_CHECKING:
    from drivetrain.sensitivity.coefficients import energy_fractions
    from drivetrain.sensitivity.fitting import (
        FitResult,
        FrequencyTarget,
        calibrate,
        required_variation,
    )
    from drivetrain.sensitivity.prediction import (
        Prediction,
        compare_variation,
        predict_frequencies,
        relative_changes,
    )
    from drivetrain.sensitivity.spec import CalibrationSpec, load_calibration_spec, run_calibration
    from drivetrain.sensitivity.updating import ModelUpdate, update_model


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

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS)
