"""The study as one self-contained HTML page, and the interactive figures as a second page.

``report.html`` needs nothing but itself: the figures are embedded as base64 SVG images (each
one isolated, so their internal ids cannot clash), the style sheet is inline, and no script,
font or image is fetched. ``interactive.html`` holds the plotly figures with the plotly library
inlined once (``include_plotlyjs=True``; no CDN). Both are deterministic.
"""

from __future__ import annotations

import base64
import html
from typing import TYPE_CHECKING, Any

import pandas as pd

from drivetrain.report.columns import format_column, is_numeric
from drivetrain.report.items import FigureItem, SectionResult, TableItem

if TYPE_CHECKING:
    from drivetrain.report.study import Study

__all__ = ["render_interactive", "render_report", "table_html"]

DIGITS = 4
"""Significant digits of a number column unless the table says otherwise."""

_LONG = 40
"""Text cells longer than this wrap (the others stay on one line)."""

_CSS = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; margin: 2rem auto;
       max-width: 72rem; padding: 0 1rem; color: #222; line-height: 1.4; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2.5rem;
     border-bottom: 1px solid #ccc; } h3 { font-size: 1.0rem; margin-top: 1.5rem; }
.scroll { overflow-x: auto; max-width: 100%; margin: 0.5rem 0 0.2rem; }
table { border-collapse: separate; border-spacing: 0; font-size: 0.78rem; }
th, td { border: 1px solid #ddd; border-width: 0 1px 1px 0; padding: 0.15rem 0.45rem;
         text-align: right; white-space: nowrap; background: #fff;
         font-variant-numeric: tabular-nums; }
tr > :first-child { border-left-width: 1px; } thead th { border-top-width: 1px; }
th { background: #f3f3f3; vertical-align: bottom; white-space: normal; min-width: 3.5rem; }
th.text, td.text { text-align: left; } td.long { white-space: normal; min-width: 16rem; }
tr > :first-child { position: sticky; left: 0; z-index: 1; }
th:first-child { background: #f3f3f3; } td:first-child { background: #fafafa; }
caption { caption-side: top; text-align: left; font-size: 0.8rem; color: #444; }
figure { margin: 1rem 0; } figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.85rem; color: #444; }
.notes li { font-size: 0.9rem; } .paper-badge { font-size: 0.75rem; color: #8a5a00; }
.data { font-size: 0.8rem; color: #555; margin-top: 0.2rem; }
nav ol { columns: 2; font-size: 0.9rem; }
"""


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _columns(table: TableItem) -> list[tuple[str, list[str], bool]]:
    """Per column: header, cell texts (same significant digits down the column) and whether
    it is text (left aligned)."""
    frame: pd.DataFrame = table.frame
    out = []
    for column in frame.columns:
        values = list(frame[column])
        digits = table.digits.get(column, DIGITS)
        out.append((table.header(column), format_column(values, digits),
                    not is_numeric(values)))
    return out


def table_html(table: TableItem) -> str:
    """A table as HTML: human headers, numbers with the same significant digits down a column
    (default 4), text left aligned; wide tables scroll sideways with the first column fixed."""
    frame: pd.DataFrame = table.frame
    columns = _columns(table)
    out = ['<div class="scroll"><table>']
    if table.paper:
        out.append(f'<caption><span class="paper-badge">paper: {_e(table.paper)}</span>'
                   "</caption>")
    out.append("<thead><tr>" + "".join(
        f'<th class="text">{_e(h)}</th>' if text else f"<th>{_e(h)}</th>"
        for h, _, text in columns) + "</tr></thead><tbody>")
    for i in range(len(frame)):
        cells = []
        for _, texts, is_text in columns:
            cell = texts[i]
            kind = ("text long" if len(cell) > _LONG else "text") if is_text else ""
            cells.append(f'<td class="{kind}">{_e(cell)}</td>' if kind else f"<td>{_e(cell)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</tbody></table></div>")
    if table.caption:
        out.append(f"<p><small>{_e(table.caption)}</small></p>")
    return "\n".join(out)


def _data_note(table: TableItem) -> str:
    """Where the whole table is: the CSV file beside the page (a relative link)."""
    shown, total = len(table.frame), len(table.data)
    rows = f"{shown} of {total} rows shown; all in " if shown < total else "Data: "
    return (f'<p class="data">{_e(rows)}<a href="{_e(table.name)}.csv">'
            f"{_e(table.name)}.csv</a></p>")


def _figure_html(figure: FigureItem, svg: bytes | None) -> str:
    if svg is None:
        return ""
    data = base64.b64encode(svg).decode("ascii")
    return (f'<figure id="fig-{_e(figure.name)}"><img alt="{_e(figure.title)}" '
            f'src="data:image/svg+xml;base64,{data}">'
            f"<figcaption><b>{_e(figure.title)}.</b> {_e(figure.caption)} "
            f"Files: fig-{_e(figure.name)}.png, .svg, .pdf.</figcaption></figure>")


def _section_html(section: SectionResult, svgs: dict[str, bytes]) -> str:
    parts = [f'<section id="{_e(section.key)}"><h2>{_e(section.title)}</h2>']
    parts += [f"<p>{_e(p)}</p>" for p in section.paragraphs]
    if section.notes:
        parts.append('<ul class="notes">' + "".join(f"<li>{_e(n)}</li>" for n in section.notes)
                     + "</ul>")
    parts += [_figure_html(f, svgs.get(f.name)) for f in section.figures]
    for table in section.tables:
        parts.append(f'<h3 id="table-{_e(table.name)}">'
                     f"{_e(table.title or table.name.replace('_', ' '))}</h3>")
        parts.append(table_html(table))
        parts.append(_data_note(table))
    parts.append("</section>")
    return "\n".join(parts)


def _page(title: str, body: str, head: str = "") -> str:
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            f"<title>{_e(title)}</title>\n<style>{_CSS}</style>\n{head}</head>\n<body>\n"
            f"{body}\n</body>\n</html>\n")


def render_report(study: Study, svgs: dict[str, bytes],
                  interactive_page: str | None = None) -> str:
    """The report page: title, vehicle, notes, contents, every section with its figures (SVG
    embedded) and tables; the paper's values beside ours where the paper publishes them."""
    v = study.vehicle
    title = f"Drivetrain study: {v.title or v.name}"
    body = [f"<h1>{_e(title)}</h1>",
            f"<p>Vehicle <code>{_e(v.name)}</code>"
            + (f" from <code>{_e(v.path.name)}</code>" if v.path else "") + ". "
            + _e(v.description.strip()) + "</p>",
            "<p>Method: Eigenfrequency based sensitivity analysis of vehicle drivetrain "
            "oscillations (paper §4). Frequencies of the simplified chain (§4.1).</p>"]
    if interactive_page:
        body.append(f'<p>Interactive figures with hover values: <a href="{_e(interactive_page)}">'
                    f"{_e(interactive_page)}</a> (same folder, opens offline).</p>")
    body.append("<nav><ol>" + "".join(f'<li><a href="#{_e(s.key)}">{_e(s.title)}</a></li>'
                                      for s in study.sections) + "</ol></nav>")
    glance = next((t for s in study.sections for t in s.tables if t.name == "paper_comparison"),
                  None)
    if glance is not None:
        body.append("<h2>At a glance: the paper's eigenfrequencies beside ours</h2>")
        body.append(table_html(TableItem(glance.name, glance.frame, "", glance.caption,
                                         headers=glance.headers, digits=glance.digits)))
    body += [_section_html(s, svgs) for s in study.sections]
    return _page(title, "\n".join(body))


def render_interactive(study: Study) -> str:
    """The interactive page: every plotly figure of the study, plotly inlined once."""
    from drivetrain.plotting.save import plotly_html

    v = study.vehicle
    title = f"Interactive figures: {v.title or v.name}"
    parts = [f"<h1>{_e(title)}</h1>"]
    first = True
    for figure in study.figures:
        for k, plotly_figure in enumerate(figure.interactive):
            parts.append(f"<h2>{_e(figure.title)}</h2><p>{_e(figure.caption)}</p>")
            parts.append(plotly_html(plotly_figure, f"plot-{figure.name}-{k}",
                                     include_plotlyjs=first, full_html=False))
            first = False
    return _page(title, "\n".join(parts))
