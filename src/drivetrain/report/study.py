"""Run the method of paper §4 on a vehicle and write the report folder.

The study runs a list of sections (:mod:`drivetrain.report.sections`) on the vehicle as given and
on every modification stored in its file (and any given ones):

* eigenfrequencies of the simplified chain (paper §4.1) in every gear;
* sensitivities of the use cases (eq. (20), (21)): Figures 7-10 side by side, the conflict map;
* the modifications: exact re-solve against the first-order estimate of eq. (19);
* ranked palliation measures (levers and pairs), the "how much" for target frequencies, the best
  trade-off and the Pareto front;
* the Campbell diagram (Figure 11) with the resonance speeds;
* for the paper's reference vehicle: the paper's published values beside ours.

:meth:`Study.write` puts everything into one flat folder, atomically: ``report.html`` (one
self-contained page: figures embedded, tables, no network needed), ``interactive.html`` (the
plotly figures, library inlined), ``summary.md``, ``study.json``, one CSV per table and every
figure as PNG, SVG and PDF. Running a study twice writes byte-identical files.

Tables (:mod:`drivetrain.report.columns`): the CSV and JSON headers are ``snake_case`` with the
unit as the last token (``paper_hz``, ``speed_rpm``, ``amplitude_nm``); the page shows words with
the unit in brackets (``paper [Hz]``), the same significant digits down a column, and long
tables (ranked pairs, Pareto fronts) as an excerpt with the whole table in the CSV file.
"""

from __future__ import annotations

import inspect
import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from drivetrain.io import atomic_output_dir
from drivetrain.methodology.use_cases import (
    default_use_cases,
    resolve_use_cases,
    select_use_cases,
)
from drivetrain.methodology.variants import variants as make_variants
from drivetrain.modal import ModalResult
from drivetrain.progress import step
from drivetrain.report.columns import format_column
from drivetrain.report.compile_ahead import CompileAhead
from drivetrain.report.context import StudyConfig, StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem
from drivetrain.report.render import FigureRenderer
from drivetrain.report.run_ahead import SectionsAhead
from drivetrain.report.sections import StudySection, default_sections
from drivetrain.vehicles import UseCase, Vehicle

__all__ = ["Study", "StudyConfig", "default_use_cases", "run_study"]

Progress = Callable[..., None]
"""``progress(description)`` or ``progress(description, done, total)``."""


def _reporter(progress: Progress | None) -> Callable[[str, int, int], None]:
    if progress is None:
        return lambda description, done, total: None
    try:
        parameters = inspect.signature(progress).parameters.values()
        takes_three = sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
                          for p in parameters) >= 3 or any(
            p.kind == p.VAR_POSITIONAL for p in parameters)
    except (TypeError, ValueError):
        takes_three = False
    if takes_three:
        return progress
    return lambda description, done, total: progress(description)


@dataclass
class Study:
    """Everything the report shows, section by section."""

    vehicle: Vehicle
    use_cases: dict[str, UseCase]
    modes: dict[tuple[str, str], ModalResult]
    """(variant, use case) -> modal analysis of that use case's gear."""
    sections: list[SectionResult] = field(default_factory=list)
    config: StudyConfig = field(default_factory=StudyConfig)
    renderer: FigureRenderer | None = field(default=None, repr=False, compare=False)
    """Renders the figures for :meth:`write` (given to :func:`run_study`, it has rendered them
    beside the numerics); ``None``: :meth:`write` renders them, in two processes if it can."""

    @property
    def tables(self) -> dict[str, pd.DataFrame]:
        """Every table by name (also the CSV file name), whole, with the CSV headers."""
        return {t.name: t.data for s in self.sections for t in s.tables}

    @property
    def figures(self) -> list[FigureItem]:
        return [f for s in self.sections for f in s.figures]

    @property
    def notes(self) -> list[str]:
        return [n for s in self.sections for n in s.notes]

    def section(self, key: str) -> SectionResult:
        for s in self.sections:
            if s.key == key:
                return s
        raise KeyError(f"no section {key!r}; sections: {[s.key for s in self.sections]}")

    def write(self, folder: str | Path, progress: Progress | None = None) -> Path:
        """Write the report folder atomically (replacing an existing one); returns its path."""
        from drivetrain.report.html import render_interactive, render_report
        from drivetrain.report.render import FigureRenderer

        report = _reporter(progress)
        folder = Path(folder)
        figures = self.figures
        total = len(figures) + 2
        formats = list(self.config.formats)
        report("figures", 0, total)
        renderer = self.renderer or FigureRenderer(formats)
        rendered = renderer.collect(figures)
        with atomic_output_dir(folder) as tmp:
            svgs: dict[str, bytes] = {}
            for done, item in enumerate(figures):
                report(f"figure {item.name}", done, total)
                svgs[item.name] = rendered[item.name]["svg"]
                for fmt in formats:
                    (tmp / f"fig-{item.name}.{fmt}").write_bytes(rendered[item.name][fmt])
            report("tables and report", len(figures), total)
            for table in (t for s in self.sections for t in s.tables):
                table.data.to_csv(tmp / f"{table.name}.csv", index=False, float_format="%.6g",
                                  lineterminator="\n")
            (tmp / "summary.md").write_text(self.markdown(), encoding="utf-8")
            (tmp / "study.json").write_text(json.dumps(self.to_dict(), indent=2) + "\n",
                                            encoding="utf-8")
            interactive = self.config.interactive and any(f.interactive for f in figures)
            (tmp / "report.html").write_text(
                render_report(self, svgs, interactive_page="interactive.html"
                              if interactive else None), encoding="utf-8")
            if interactive:
                report("interactive figures", len(figures) + 1, total)
                (tmp / "interactive.html").write_text(render_interactive(self),
                                                      encoding="utf-8")
            report("done", total, total)
        return folder

    def markdown(self) -> str:
        """The report as Markdown (``summary.md``)."""
        v = self.vehicle
        lines = [f"# Drivetrain study: {v.title or v.name}", "",
                 f"Vehicle `{v.name}`" + (f" from `{v.path.name}`" if v.path else ""), ""]
        lines += [f"- {note}" for note in self.notes] + [""]
        for section in self.sections:
            lines += [f"## {section.title}", ""]
            lines += [*(p for p in section.paragraphs), ""] if section.paragraphs else []
            for figure in section.figures:
                lines += [f"![{figure.title}](fig-{figure.name}.svg)", ""]
            for table in section.tables:
                lines += [f"### {table.title or table.name.replace('_', ' ')}", "",
                          _markdown(table), ""]
                if len(table.frame) < len(table.data):
                    lines += [f"{len(table.frame)} of {len(table.data)} rows shown; all in "
                              f"{table.name}.csv", ""]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready content: notes, tables (records), sections, modal results."""
        return {
            "vehicle": self.vehicle.name,
            "notes": self.notes,
            "use_cases": {n: {"gear": c.gear, "mode": c.mode, "objective": c.objective,
                              "title": c.title} for n, c in self.use_cases.items()},
            "sections": [{"key": s.key, "title": s.title, "paragraphs": s.paragraphs,
                          "tables": [t.name for t in s.tables],
                          "figures": [{"name": f.name, "title": f.title, "caption": f.caption}
                                      for f in s.figures]} for s in self.sections],
            "tables": {t.name: json.loads(t.data.to_json(orient="records",
                                                         double_precision=10))
                       for s in self.sections for t in s.tables},
            "modes": {f"{variant}/{case}": m.to_dict()
                      for (variant, case), m in self.modes.items()},
        }


def _markdown(table: TableItem) -> str:
    """A Markdown table with the page's headers and number format."""
    from drivetrain.report.html import DIGITS

    frame = table.frame
    columns = [(table.header(c), format_column(list(frame[c]), table.digits.get(c, DIGITS)))
               for c in frame.columns]
    header = "| " + " | ".join(h.replace("|", "\\|") for h, _ in columns) + " |"
    rule = "|" + "|".join("---" for _ in columns) + "|"
    rows = ["| " + " | ".join(texts[i].replace("|", "\\|") for _, texts in columns) + " |"
            for i in range(len(frame))]
    return "\n".join([header, rule, *rows])


_SECTION_KERNELS = {"campbell": ("modal",), "measurement": ("simulation",),
                    "verification_shuffle": ("engine", "simulation"),
                    "verification_cyclic_irregularity": ("engine", "simulation"),
                    "verification_drivability": ("engine", "simulation"),
                    "forced_response": ("modal", "response"),
                    "production_scatter": ("modal", "response")}
"""The compiled kernels (:data:`drivetrain.progress.KERNELS`) a section needs: the progress
says when they compile (first run only), and :class:`~drivetrain.report.compile_ahead.
CompileAhead` compiles the engine's beside the others. The measures use the modal kernel only
for large batches; the Campbell diagram always does."""


def _kernels_of(section: StudySection, context: StudyContext) -> tuple[str, ...]:
    kernels = _SECTION_KERNELS.get(getattr(section, "key", ""), ())
    if "engine" in kernels:
        from drivetrain.report.verification import study_engine

        if study_engine(context) is None:
            return ()  # the section is skipped
    return kernels


def run_study(
    vehicle: Vehicle,
    progress: Progress | None = None,
    config: StudyConfig | None = None,
    sections: Sequence[StudySection] | None = None,
    renderer: FigureRenderer | None = None,
) -> Study:
    """Run the methodology of paper §4 on ``vehicle`` (see the module docstring).

    Parameters
    ----------
    vehicle
        The vehicle; its stored modifications become variants.
    progress
        Called before each section as ``progress(description)`` or
        ``progress(description, done, total)``.
    config
        Options (:class:`~drivetrain.report.context.StudyConfig`).
    sections
        The sections to run, in order; default :func:`~drivetrain.report.sections.default_sections`.
    renderer
        If given, each section's figures are submitted to it as soon as the section is done
        (rendered in a worker process while the next sections run; do not change them
        afterwards) and :meth:`Study.write` takes their bytes from it. If it has a worker, the
        sections marked ``independent`` run in a second process from the start
        (:mod:`~drivetrain.report.run_ahead`; same results, their figures come back rendered).
    """
    config = config or StudyConfig()
    report = _reporter(progress)
    cases = select_use_cases(vehicle, config.use_cases)
    resolved = resolve_use_cases(vehicle, cases)
    context = StudyContext(vehicle=vehicle, config=config,
                           variants=make_variants(vehicle, config.modifications),
                           use_cases=cases, resolved=resolved)
    chosen = list(default_sections() if sections is None else sections)
    if config.measurement is not None and sections is None:
        from drivetrain.report.measurement import MeasurementSection

        chosen.insert(len(chosen) - 1, MeasurementSection())  # before the paper's values
    ahead = CompileAhead.start(chosen, context, _kernels_of)  # first run only
    beside = (SectionsAhead.start(chosen, context, renderer, _kernels_of) if ahead is None
              else None)  # warm runs
    results: list[SectionResult | None] = []
    try:
        for done, section in enumerate(chosen):
            if beside is not None and beside.runs(done):
                results.append(None)  # taken from the child after the others
                continue
            with step(report, section.title, done, len(chosen), _kernels_of(section, context)):
                if ahead is not None and ahead.needed_by(done):
                    ahead.finish(chosen, done, context)
                    ahead = None
                result = section.run(context)
            results.append(result)
            if renderer is not None:
                renderer.submit(result.figures)
        for done, section in enumerate(chosen):
            if results[done] is None and beside is not None:
                with step(report, section.title, done, len(chosen),
                          _kernels_of(section, context)):
                    taken = beside.take(done)
                    result = taken if taken is not None else section.run(context)
                results[done] = result
                if renderer is not None:
                    renderer.submit(result.figures)
    finally:
        if beside is not None:
            beside.close()
    report("done", len(chosen), len(chosen))
    modes = {(variant, case.name): context.modal(variant, case.gear)
             for variant in context.variants for case in resolved}
    return Study(vehicle, cases, modes, [r for r in results if r is not None], config,
                 renderer)

