"""The pieces a study section produces: tables, figures, paragraphs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import pandas as pd

from drivetrain.report.columns import human_header, machine_name

__all__ = ["FigureItem", "SectionResult", "TableItem"]


def _machine_frame(frame: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, str]]:
    names = [machine_name(c) for c in frame.columns]
    if len(set(names)) != len(names):
        raise ValueError(f"table columns {list(frame.columns)} give repeated CSV names {names}")
    headers = {m: human_header(c) for m, c in zip(names, frame.columns, strict=True)}
    return frame.set_axis(names, axis=1), headers


@dataclass
class TableItem:
    """A table of the report, written as ``<name>.csv`` and shown in HTML and Markdown.

    The columns may be named either way (``"mode 1 [Hz]"`` or ``"mode_1_hz"``): ``frame`` is
    stored with the machine names of :mod:`drivetrain.report.columns` (the CSV and JSON
    headers) and ``headers`` maps them to the words shown on the page (``headers`` given by the
    section win, keyed by either name).
    """

    name: str
    frame: pd.DataFrame
    title: str = ""
    caption: str = ""
    paper: str = ""
    """Which published values of the paper the table compares with, if any."""
    headers: dict[str, str] = field(default_factory=dict)
    digits: dict[str, int] = field(default_factory=dict)
    """Significant digits of a column (machine or given name) on the page; default 4."""
    full: pd.DataFrame | None = None
    """The whole table for CSV and JSON when ``frame`` is an excerpt shown on the page."""

    def __post_init__(self) -> None:
        given = dict(self.headers)
        digits = dict(self.digits)
        self.frame, self.headers = _machine_frame(self.frame)
        if self.full is not None:
            self.full, full_headers = _machine_frame(self.full)
            self.headers = full_headers | self.headers
        self.headers |= {machine_name(k): v for k, v in given.items()}
        self.digits = {machine_name(k): int(v) for k, v in digits.items()}

    @property
    def data(self) -> pd.DataFrame:
        """The table as written to CSV and JSON (the whole table)."""
        return self.frame if self.full is None else self.full

    def header(self, column: str) -> str:
        return self.headers.get(column, human_header(column))


@dataclass
class FigureItem:
    """A figure: a matplotlib figure (written as ``fig-<name>.png/.svg/.pdf`` and embedded in the
    HTML report) and optionally its interactive plotly version."""

    name: str
    figure: Any
    title: str
    caption: str = ""
    interactive: list[Any] = field(default_factory=list)
    """Plotly figures (with hover values) shown on the interactive page (their
    ``to_dict()`` when rendered in another process, see :attr:`rendered`)."""
    rendered: dict[str, bytes] | None = None
    """Format -> file bytes, when the figure was rendered in another process (a section run
    ahead, :mod:`drivetrain.report.run_ahead`); ``figure`` is then ``None``."""


@dataclass
class SectionResult:
    """What one section of the study produced."""

    key: str
    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[TableItem] = field(default_factory=list)
    figures: list[FigureItem] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    """Short findings, also printed by the CLI."""
