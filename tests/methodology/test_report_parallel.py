"""The study's second process: figures rendered in forked workers give the bytes of a render in
this process, a failed worker changes nothing, the compile-ahead child runs the engine sections
on its own copy and the parent's later sections run once on a copy before the wait."""

import multiprocessing
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from drivetrain.plotting.style import new_figure, style
from drivetrain.report import compile_ahead, render
from drivetrain.report.items import FigureItem, SectionResult
from drivetrain.report.render import FigureRenderer, render_figure
from drivetrain.report.study import run_study
from methodology.support import reference

FORK = 2 if "fork" in multiprocessing.get_all_start_methods() else 0
FORMATS = ("png", "svg", "pdf")


def _figures(n: int = 3) -> list[FigureItem]:
    """Small figures with what the study's have: constrained layout, log axis, legend."""
    items = []
    with style():
        for i in range(n):
            fig = new_figure(4.0, 3.0)
            ax = fig.subplots()
            x = np.linspace(500.0, 6000.0, 200)
            ax.plot(x, 10.0 ** (1 + i) / (1.0 + ((x - 2000.0) / 300.0) ** 2), label=f"line {i}")
            ax.set_yscale("log")
            ax.set_xlabel("engine speed [rpm]")
            ax.legend()
            items.append(FigureItem(f"f{i}", fig, f"figure {i}"))
    return items


def test_workers_give_the_bytes_of_a_render_here():
    here = {item.name: render_figure(item.figure, FORMATS) for item in _figures()}
    renderer = FigureRenderer(FORMATS, workers=FORK)
    items = _figures()
    renderer.submit(items[:1])
    assert len(renderer._jobs) == min(FORK, 1)  # a worker took the first figure
    renderer.submit(items[1:])
    assert renderer.collect(items) == here
    assert set(here["f0"]) == {"png", "svg", "pdf"}


def test_svg_is_rendered_even_when_not_written():
    item = _figures(1)[0]
    out = FigureRenderer(("png",), workers=FORK).collect([item])["f0"]
    assert set(out) == {"svg", "png"}
    assert out["svg"].lstrip().startswith(b"<?xml")


def test_a_failed_worker_is_rendered_again_here(monkeypatch):
    parent = os.getpid()
    original = render.render_figure

    def fails_in_a_child(figure: Any, formats: Any) -> Any:
        if os.getpid() != parent:
            raise RuntimeError("worker failure")
        return original(figure, formats)

    here = {item.name: original(item.figure, FORMATS) for item in _figures(2)}
    monkeypatch.setattr(render, "render_figure", fails_in_a_child)
    renderer = FigureRenderer(FORMATS, workers=FORK)
    items = _figures(2)
    renderer.submit(items)
    assert renderer.collect(items) == here


@dataclass
class _Context:
    modes: dict = field(default_factory=dict)
    shared: dict = field(default_factory=dict)


@dataclass
class _Section:
    key: str
    kernels: tuple[str, ...]
    folder: Any

    def run(self, context: _Context) -> SectionResult:
        (self.folder / f"{self.key}-{os.getpid()}").write_text("ran")
        context.shared[self.key] = os.getpid()
        return SectionResult(self.key, self.key)


def test_compile_ahead_runs_the_engine_sections_in_a_child(tmp_path, monkeypatch):
    monkeypatch.setattr(compile_ahead, "missing_kernels", lambda names: list(names))
    sections = [_Section("modal_one", ("modal",), tmp_path),
                _Section("engine_one", ("engine", "simulation"), tmp_path),
                _Section("response_one", ("response",), tmp_path),
                _Section("engine_two", ("engine",), tmp_path),
                _Section("plain", (), tmp_path)]
    context = _Context(shared={"given": 1})
    ahead = compile_ahead.CompileAhead.start(sections, context, lambda s, c: s.kernels)
    if not FORK or render.workers_available() < 1:
        assert ahead is None  # no second process here: everything runs in order
        return
    assert ahead is not None
    assert [ahead.needed_by(i) for i in range(5)] == [False, True, False, True, False]
    ahead.finish(sections, 1, context)
    assert not ahead.process.is_alive()
    ran = sorted(p.name.rsplit("-", 1)[0] for p in tmp_path.iterdir())
    # the child: both engine sections; the parent, before waiting: the later section that
    # needs another missing kernel (not the plain one, not the earlier one)
    assert ran == ["engine_one", "engine_two", "response_one"]
    parent = {p.name.rsplit("-", 1)[0] for p in tmp_path.iterdir()
              if p.name.endswith(f"-{os.getpid()}")}
    assert parent == {"response_one"}
    assert context.shared == {"given": 1}  # the runs before the real ones worked on copies


def test_no_compile_ahead_when_the_engine_is_cached(tmp_path, monkeypatch):
    monkeypatch.setattr(compile_ahead, "missing_kernels", lambda names: [])
    sections = [_Section("engine_one", ("engine",), tmp_path)]
    assert compile_ahead.CompileAhead.start(sections, _Context(), lambda s, c: s.kernels) is None
    assert not list(tmp_path.iterdir())


@pytest.mark.slow
def test_the_study_with_workers_writes_the_files_of_a_serial_study(tmp_path, monkeypatch):
    parallel = run_study(reference(), renderer=FigureRenderer(FORMATS, workers=FORK))
    parallel.write(tmp_path / "parallel")
    monkeypatch.setenv("DRIVETRAIN_RENDER_WORKERS", "0")
    run_study(reference()).write(tmp_path / "serial")
    names = sorted(p.name for p in (tmp_path / "serial").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "parallel").iterdir())
    assert any(n.endswith(".png") for n in names)
    for name in names:
        assert (tmp_path / "parallel" / name).read_bytes() == (
            tmp_path / "serial" / name).read_bytes(), name


@pytest.mark.parametrize(("load", "env", "expected"), [
    (0.4, None, "available"), (1.6, None, 0), (3.0, None, 0), (3.0, "1", "available"),
    (0.4, "0", 0)])
def test_render_workers_only_on_an_idle_core(monkeypatch, load, env, expected):
    monkeypatch.setattr(render.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(render.os, "cpu_count", lambda: 2)
    if env is None:
        monkeypatch.delenv("DRIVETRAIN_RENDER_WORKERS", raising=False)
    else:
        monkeypatch.setenv("DRIVETRAIN_RENDER_WORKERS", env)
    available = render.workers_available()
    assert render.render_workers() == (available if expected == "available" else expected)
    if env != "0":  # the rule never hides a possible worker on an idle machine
        assert available == (1 if FORK and render.sys.platform.startswith("linux") else 0)
