"""Publication style: fonts, sizes, colours (Okabe-Ito, colour-blind safe), line styles."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any, cast

__all__ = [
    "COLORS",
    "LINESTYLES",
    "MODE_COLORS",
    "RC",
    "color",
    "figure_axes",
    "legend_outside",
    "linestyle",
    "mode_color",
    "new_figure",
    "style",
]

COLORS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
          "#000000")
"""Okabe & Ito's colour-blind safe palette (black last)."""

LINESTYLES = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3)))

SALT = "drivetrain"
"""Fixed ``svg.hashsalt``: SVG element ids, and so the files, are the same on every run."""

RC: dict[str, Any] = {
    "font.family": "DejaVu Sans",
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 8.0,
    "ytick.labelsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.axisbelow": True,
    "lines.linewidth": 1.4,
    "legend.frameon": False,
    "svg.hashsalt": SALT,
    "svg.fonttype": "path",
    "pdf.fonttype": 3,  # 42 (TrueType, editable text) triples the PDF time; set it if needed
    "path.simplify": True,
}


def color(i: int) -> str:
    return COLORS[i % len(COLORS)]


MODE_COLORS = (*COLORS[:-1], "#882255", "#999933", "#888888")
"""Mode colours: the palette without black (black marks the engine orders), extended."""


def mode_color(i: int) -> str:
    """Colour of mode ``i``."""
    return MODE_COLORS[i % len(MODE_COLORS)]


def linestyle(i: int) -> Any:
    return LINESTYLES[i % len(LINESTYLES)]


@contextlib.contextmanager
def style() -> Iterator[None]:
    """The package's matplotlib style, for the time of the block."""
    import matplotlib

    with matplotlib.rc_context(cast(Any, RC)):  # stubs type the keys as Literal names
        yield


def new_figure(width: float = 7.0, height: float = 4.0, **kwargs: Any) -> Any:
    """A :class:`matplotlib.figure.Figure` without pyplot, constrained layout on."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained", **kwargs)


def figure_axes(ax: Any = None, width: float = 7.0, height: float = 4.0) -> tuple[Any, Any]:
    """``(figure, axes)``: the given axes and its figure, or a new figure with one axes."""
    if ax is not None:
        return ax.figure, ax
    fig = new_figure(width, height)
    return fig, fig.subplots()


def legend_outside(ax: Any, where: str = "right", **kwargs: Any) -> Any:
    """A legend that never lies on the data: beside the axes (``"right"``, top aligned) or
    under the figure (``"below"``, a figure legend below the x label and tick labels); the
    constrained layout of :func:`new_figure` makes room for it."""
    if where == "right":
        return ax.legend(**({"loc": "upper left", "bbox_to_anchor": (1.02, 1.0),
                             "borderaxespad": 0.0} | kwargs))
    if where == "below":
        handles, labels = ax.get_legend_handles_labels()
        return ax.figure.legend(handles, labels, **({"loc": "outside lower center"} | kwargs))
    raise ValueError(f"where must be 'right' or 'below', got {where!r}")
