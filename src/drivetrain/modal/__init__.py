"""Modal analysis: batched eigen-solution, modal mass and stiffness, mode labels, MAC tracking.

MAC tracking (which needs :mod:`scipy.optimize`) is loaded on first use (PEP 562), so that
importing this package stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

from drivetrain.modal.analysis import ModalResult, ModalSweep, modal_analysis, modal_sweep
from drivetrain.modal.solve import eigh_generalized

__all__ = [
    "ModalResult",
    "ModalSweep",
    "eigh_generalized",
    "mac_matrix",
    "modal_analysis",
    "modal_sweep",
    "track_modes",
]

_LAZY = {"mac_matrix": "tracking", "track_modes": "tracking"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"drivetrain.modal.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'drivetrain.modal' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
