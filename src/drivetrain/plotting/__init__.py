"""Figures: matplotlib (publication: PNG, SVG, PDF) and plotly (interactive HTML).

Everything here imports matplotlib or plotly when called, never at import of the numerics. The
figures are :class:`matplotlib.figure.Figure` objects made without pyplot (nothing is shown,
nothing accumulates in a global figure manager; they render with the Agg, SVG and PDF canvases
without a display), and :func:`save_figure` writes them byte-identically on every run.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "campbell_figure": "campbell",
    "conflict_map": "conflict",
    "order_cuts_figure": "orders",
    "order_map_figure": "orders",
    "pareto_figure": "pareto",
    "sensitivity_bars": "sensitivity",
    "figure_bytes": "save",
    "plotly_html": "save",
    "save_figure": "save",
    "save_plotly_html": "save",
    "campbell_interactive": "interactive",
    "conflict_map_interactive": "interactive",
    "pareto_interactive": "interactive",
    "sensitivity_bars_interactive": "interactive",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"drivetrain.plotting.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'drivetrain.plotting' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
