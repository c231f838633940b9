"""Independent study sections run ahead in a forked child: the parent takes results equal to a
run here (tables, text, figure bytes), runs a section itself when the child fails, removes the
child's folder, and runs nothing ahead without a render worker or with a kernel to compile.
The whole study with the child against a serial one, file for file, is
``test_report_parallel.py::test_the_study_with_workers_writes_the_files_of_a_serial_study``."""

import multiprocessing
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from drivetrain.plotting.style import new_figure, style
from drivetrain.report import render, run_ahead
from drivetrain.report.items import FigureItem, SectionResult, TableItem
from drivetrain.report.render import FigureRenderer, render_figure
from drivetrain.report.run_ahead import SectionsAhead

FORK = 1 if "fork" in multiprocessing.get_all_start_methods() else 0
FORMATS = ("png", "svg", "pdf")


@dataclass
class _Context:
    modes: dict = field(default_factory=dict)
    shared: dict = field(default_factory=dict)


def _figure(seed: int) -> Any:
    with style():
        fig = new_figure(4.0, 3.0)
        ax = fig.subplots()
        x = np.linspace(0.0, 1.0, 50)
        ax.plot(x, np.sin((seed + 1) * x), label=f"seed {seed}")
        ax.legend()
    return fig


@dataclass
class _Section:
    key: str
    folder: Path
    independent: bool = True
    fail_in_child: bool = False

    def run(self, context: _Context) -> SectionResult:
        if self.fail_in_child and os.getpid() != PARENT:
            raise RuntimeError("a failure in the child")
        (self.folder / f"{self.key}-{os.getpid()}").write_text("ran")
        seed = len(self.key)
        table = TableItem(self.key, pd.DataFrame({"x [Hz]": np.arange(3) / 7.0}), "t")
        return SectionResult(self.key, self.key, paragraphs=[f"from {self.key}"], tables=[table],
                             figures=[FigureItem(f"fig-{self.key}", _figure(seed), "f")])


PARENT = os.getpid()


def _ran(folder: Path) -> dict[str, int]:
    return {p.name.rsplit("-", 1)[0]: int(p.name.rsplit("-", 1)[1]) for p in folder.iterdir()}


def test_the_child_runs_the_independent_sections_and_sends_what_a_run_here_gives(tmp_path):
    sections = [_Section("first", tmp_path, independent=False), _Section("second", tmp_path),
                _Section("third", tmp_path)]
    here = [s.run(_Context()) for s in sections]
    for p in list(tmp_path.iterdir()):
        p.unlink()
    renderer = FigureRenderer(FORMATS, workers=FORK)
    ahead = SectionsAhead.start(sections, _Context(), renderer, lambda s, c: ())
    if not FORK or render.workers_available() < 1:
        assert ahead is None
        return
    assert ahead is not None
    assert [ahead.runs(i) for i in range(3)] == [False, True, True]
    assert ahead.take(0) is None  # not the child's: the caller runs it
    folder = Path(ahead.folder)
    got = {i: ahead.take(i) for i in (2, 1)}  # in any order
    ahead.close()
    assert not folder.exists()
    ran = _ran(tmp_path)
    assert set(ran) == {"second", "third"} and PARENT not in ran.values()
    for i in (1, 2):
        result, reference = got[i], here[i]
        assert result.paragraphs == reference.paragraphs
        pd.testing.assert_frame_equal(result.tables[0].data, reference.tables[0].data)
        (item,), (ref,) = result.figures, reference.figures
        assert item.figure is None and item.name == ref.name
        assert item.rendered == render_figure(ref.figure, FORMATS)


def test_a_section_the_child_fails_on_is_left_to_the_parent(tmp_path):
    sections = [_Section("second", tmp_path, fail_in_child=True), _Section("third", tmp_path)]
    ahead = SectionsAhead.start(sections, _Context(), FigureRenderer(FORMATS, workers=FORK),
                                lambda s, c: ())
    if ahead is None:
        assert not FORK or render.workers_available() < 1
        return
    assert ahead.take(0) is None  # failed there: the parent runs it
    assert ahead.take(1) is None  # the child stopped at the failure
    ahead.close()
    assert not list(tmp_path.iterdir())  # the child ran nothing to the end


def test_a_result_file_lost_before_it_is_read_is_left_to_the_parent(tmp_path):
    ahead = SectionsAhead.start([_Section("second", tmp_path)], _Context(),
                                FigureRenderer(FORMATS, workers=FORK), lambda s, c: ())
    if ahead is None:
        assert not FORK or render.workers_available() < 1
        return
    ahead.process.join()  # the child is done and has written its file
    (Path(ahead.folder) / "0").write_bytes(b"damaged")
    assert ahead.take(0) is None
    ahead.close()


def test_nothing_runs_ahead_without_a_worker_or_with_a_kernel_to_compile(tmp_path, monkeypatch):
    sections = [_Section("second", tmp_path)]
    assert SectionsAhead.start(sections, _Context(), None, lambda s, c: ()) is None
    assert SectionsAhead.start(sections, _Context(), FigureRenderer(FORMATS, workers=0),
                               lambda s, c: ()) is None
    monkeypatch.setattr(run_ahead, "missing_kernels", lambda names: list(names))
    assert SectionsAhead.start(sections, _Context(), FigureRenderer(FORMATS, workers=FORK),
                               lambda s, c: ("modal",)) is None
    assert SectionsAhead.start([_Section("x", tmp_path, independent=False)], _Context(),
                               FigureRenderer(FORMATS, workers=FORK), lambda s, c: ()) is None
    assert not list(tmp_path.iterdir())
