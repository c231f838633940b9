"""Modal analysis: batched eigen-solution, modal mass and stiffness, mode labels, MAC tracking.

Every name is loaded on first use (PEP 562; MAC tracking needs :mod:`scipy.optimize`), so that
importing this package stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports

if TYPE_CHECKING:
    from drivetrain.modal.analysis import ModalResult, ModalSweep, modal_analysis, modal_sweep
    from drivetrain.modal.solve import eigh_generalized
    from drivetrain.modal.tracking import mac_matrix, track_modes

_SOURCES = {
    "ModalResult": "analysis", "ModalSweep": "analysis", "modal_analysis": "analysis",
    "modal_sweep": "analysis", "eigh_generalized": "solve", "mac_matrix": "tracking",
    "track_modes": "tracking",
}

__getattr__, __dir__, __all__ = lazy_exports(__name__, _SOURCES)
