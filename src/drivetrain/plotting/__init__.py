"""Figures: matplotlib (publication: PNG, SVG, PDF) and plotly (interactive HTML).

Everything here imports matplotlib or plotly when called, never at import of the numerics. The
figures are :class:`matplotlib.figure.Figure` objects made without pyplot (nothing is shown,
nothing accumulates in a global figure manager; they render with the Agg, SVG and PDF canvases
without a display), and :func:`save_figure` writes them byte-identically on every run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports

if TYPE_CHECKING:
    from drivetrain.plotting.campbell import campbell_figure
    from drivetrain.plotting.conflict import conflict_map
    from drivetrain.plotting.interactive import (
        campbell_interactive,
        conflict_map_interactive,
        pareto_interactive,
        sensitivity_bars_interactive,
    )
    from drivetrain.plotting.orders import order_cuts_figure, order_map_figure
    from drivetrain.plotting.pareto import pareto_figure
    from drivetrain.plotting.save import figure_bytes, plotly_html, save_figure, save_plotly_html
    from drivetrain.plotting.sensitivity import sensitivity_bars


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

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS)
