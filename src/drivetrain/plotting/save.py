"""Deterministic figure files: PNG, SVG and PDF from matplotlib, HTML from plotly.

Matplotlib stamps dates and its version into files and salts SVG ids randomly; here the
metadata are fixed (``Date``/``CreationDate`` removed, ``Software``/``Creator`` set to the
package) and ``svg.hashsalt`` is constant, so that the same figure gives the same bytes on every
run. Plotly figures get a fixed ``div_id`` for the same reason.
"""

from __future__ import annotations

import io
from collections.abc import Iterable
from pathlib import Path
from typing import Any, cast

from drivetrain.io import atomic_write_bytes, atomic_write_text
from drivetrain.plotting.style import RC

__all__ = [
    "FORMATS",
    "figure_bytes",
    "freeze_layout",
    "plotly_html",
    "save_figure",
    "save_plotly_html",
]

FORMATS = ("png", "svg", "pdf")

_METADATA: dict[str, dict[str, Any]] = {
    "png": {"Software": "drivetrain"},
    "svg": {"Date": None, "Creator": "drivetrain"},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": "drivetrain",
            "Producer": "drivetrain"},
}


def figure_bytes(fig: Any, fmt: str, *, dpi: float = 200.0) -> bytes:
    """The figure rendered as ``fmt`` (``"png"``, ``"svg"`` or ``"pdf"``), deterministically.

    Parameters
    ----------
    fig
        A matplotlib figure.
    fmt
        ``"png"``, ``"svg"`` or ``"pdf"``.
    dpi
        Resolution of raster output [dots per inch].

    Returns
    -------
    bytes
        The file's content; the same figure gives the same bytes on every run.
    """
    import matplotlib

    if fmt not in _METADATA:
        raise ValueError(f"unknown figure format {fmt!r}; use one of {', '.join(FORMATS)}")
    buffer = io.BytesIO()
    with matplotlib.rc_context(cast(Any, RC)):  # stubs type the keys as Literal names
        fig.savefig(buffer, format=fmt, dpi=dpi, metadata=_METADATA[fmt])
    return buffer.getvalue()


def save_figure(fig: Any, stem: str | Path, formats: Iterable[str] = FORMATS, *,
                dpi: float = 200.0) -> dict[str, Path]:
    """Write ``fig`` as ``stem.png``, ``stem.svg``, ``stem.pdf`` (atomically, byte-identical
    across runs); returns format -> path.

    The layout is computed by the first rendering and then kept (the figure's layout engine
    is switched off), so that every format shows the same layout and it is computed once.

    Parameters
    ----------
    fig
        A matplotlib figure.
    stem
        Path without the suffix; one file per format is written beside it.
    formats
        Any of ``"png"``, ``"svg"``, ``"pdf"`` (default all three).
    dpi
        Resolution of raster output [dots per inch].
    """
    stem = Path(stem)
    out = {}
    for fmt in formats:
        path = stem.with_name(f"{stem.name}.{fmt}")
        out[fmt] = atomic_write_bytes(path, figure_bytes(fig, fmt, dpi=dpi))
        freeze_layout(fig)
    return out


def freeze_layout(fig: Any) -> None:
    """Keep the current positions of the axes (after a first rendering) for later renderings.

    The layout engine is removed, not replaced by matplotlib's placeholder (``"none"``): with
    any engine set, every ``savefig`` first draws the whole figure once without output to run
    it, which for the placeholder does nothing and costs a full draw per format.
    """
    import matplotlib

    if fig.get_layout_engine() is not None:
        # None means "no engine" only while the rcParams ask for none
        with matplotlib.rc_context({"figure.autolayout": False,
                                    "figure.constrained_layout.use": False}):
            fig.set_layout_engine(None)


def plotly_html(fig: Any, div_id: str, *, include_plotlyjs: bool = True,
                full_html: bool = True) -> str:
    """HTML of a plotly figure with a fixed ``div_id``; with ``include_plotlyjs`` the plotly
    library is inlined (the page opens offline, no CDN).

    Parameters
    ----------
    fig
        A plotly figure, or its ``Figure.to_dict()`` (as a section run in another process
        sends it: the same HTML, byte for byte, since a dict is written as it is; a figure
        rebuilt from it would order its keys differently).
    div_id
        The id of the figure's ``<div>`` (fixed, so that the HTML is deterministic).
    include_plotlyjs
        Inline the plotly library (once per page is enough).
    full_html
        A whole page (``True``) or only the ``<div>`` to embed in a page.
    """
    import plotly.io as pio

    return pio.to_html(fig, validate=False, include_plotlyjs=bool(include_plotlyjs),
                       full_html=full_html, div_id=div_id,
                       config={"displaylogo": False, "responsive": True})


def save_plotly_html(fig: Any, path: str | Path, div_id: str) -> Path:
    """Write a self-contained interactive HTML page (plotly inlined) atomically.

    Parameters
    ----------
    fig
        A plotly figure.
    path
        The HTML file to write.
    div_id
        The id of the figure's ``<div>``.
    """
    return atomic_write_text(path, plotly_html(fig, div_id))
