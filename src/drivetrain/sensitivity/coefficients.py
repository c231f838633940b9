"""Eigenfrequency sensitivity coefficients, paper eq. (20) and (21).

The energy fractions belong to the modal analysis and live in :mod:`drivetrain.modal.energy`;
this module keeps the name ``drivetrain.sensitivity.coefficients.energy_fractions`` working
(sensitivity builds on modal, never the other way round).
"""

from __future__ import annotations

from drivetrain.modal.energy import energy_fractions

__all__ = ["energy_fractions"]
