"""The study's second process: figures rendered in forked workers give the bytes of a render in
this process, a failed worker changes nothing, the compile-ahead child runs the engine sections
on its own copy and the parent's later sections run once on a copy before the wait."""

import gc
import multiprocessing
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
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


def _slow_workers(monkeypatch: Any, items: list[FigureItem]) -> list[str]:
    """Make every render in a worker take a second longer; returns the list that collects the
    names of the figures this process renders."""
    parent = os.getpid()
    original = render.render_figure
    name_of = {id(item.figure): item.name for item in items}
    by_parent: list[str] = []

    def slow_in_a_child(figure: Any, formats: Any) -> Any:
        if os.getpid() == parent:
            by_parent.append(name_of[id(figure)])
        else:
            time.sleep(1.0)
        return original(figure, formats)

    monkeypatch.setattr(render, "render_figure", slow_in_a_child)
    return by_parent


def test_the_parent_renders_from_the_end_while_the_worker_goes_on(monkeypatch):
    # the worker is slow (a second per figure): the parent, waiting in collect, renders the
    # last figures itself, the worker the first; the bytes are those of a render here
    here = {item.name: render_figure(item.figure, FORMATS) for item in _figures(4)}
    items = _figures(4)
    by_parent = _slow_workers(monkeypatch, items)
    renderer = FigureRenderer(FORMATS, workers=min(FORK, 1))
    assert renderer.collect(items) == here
    assert not renderer._jobs  # the worker is stopped
    names = [item.name for item in items]
    if not FORK:  # no worker here: this process renders everything, in order
        assert by_parent == names
        return
    # the parent took a tail of the list (at least the last figure), the worker the rest
    assert by_parent and by_parent == names[::-1][:len(by_parent)]
    assert len(by_parent) < len(names)  # the worker's first figure came from the worker


def test_a_new_worker_starts_beside_one_on_its_last_figure(monkeypatch):
    # the first worker is on its one (slow) figure when collect begins: the other figures go
    # to a second worker at once instead of waiting in this process until the first is done
    here = {item.name: render_figure(item.figure, FORMATS) for item in _figures(4)}
    items = _figures(4)
    by_parent = _slow_workers(monkeypatch, items)
    renderer = FigureRenderer(FORMATS, workers=min(FORK, 1))
    renderer.submit(items[:1])
    assert renderer.collect(items) == here
    if not FORK:
        assert by_parent == [i.name for i in items]
        return
    # the parent rendered from the end; "f1" went to the second worker, "f0" stayed the first's
    assert by_parent == ["f3", "f2"]


def test_the_workers_folders_are_removed_collected_or_not():
    items = _figures(2)
    renderer = FigureRenderer(("png",), workers=min(FORK, 1))
    renderer.submit(items)
    folders = [Path(job.folder) for job in renderer._jobs]
    renderer.collect(items)
    assert folders == [] or not any(f.exists() for f in folders)
    # a study that fails before collecting: the folder goes with the job
    renderer = FigureRenderer(("png",), workers=min(FORK, 1))
    renderer.submit(_figures(1))
    if not renderer._jobs:
        return  # no worker here: no folder either
    job = renderer._jobs.pop()
    folder = Path(job.folder)
    job.process.join()
    assert folder.exists()
    del job
    gc.collect()
    assert not folder.exists()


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


def test_compile_ahead_compiles_the_engine_in_a_child_and_the_rest_beside_it(tmp_path,
                                                                            monkeypatch):
    monkeypatch.setattr(compile_ahead, "missing_kernels", lambda names: list(names))

    def warm(group):
        def run(context):
            (tmp_path / f"warm_{group}-{os.getpid()}").write_text("ran")
            context.shared[group] = os.getpid()
        return run

    monkeypatch.setattr(compile_ahead, "WARM_UP", {"engine": warm("engine"),
                                                   "simulation": warm("simulation")})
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
    ran = {p.name.rsplit("-", 1)[0]: int(p.name.rsplit("-", 1)[1]) for p in tmp_path.iterdir()}
    # the child: the engine's warm-up alone; the parent, before waiting: the warm-up of the
    # other kernel of the engine's section, and the later section that needs another missing
    # kernel (not the plain one, not the earlier one); no section ran twice
    assert set(ran) == {"warm_engine", "warm_simulation", "response_one"}
    assert ran["warm_engine"] != os.getpid()
    assert ran["warm_simulation"] == ran["response_one"] == os.getpid()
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


def _specialisations(groups: tuple[str, ...]) -> set[tuple[str, str, str]]:
    """Every compiled (or cache-loaded) signature, in this process, of the kernel modules of the
    groups (``engine``, ``simulation``)."""
    import importlib
    import pkgutil

    import drivetrain

    out = set()
    root = Path(drivetrain.__file__).parent
    for group in groups:
        for info in pkgutil.iter_modules([str(root / group)]):
            if "_kernels" not in info.name:
                continue
            name = f"drivetrain.{group}.{info.name}"
            module = importlib.import_module(name)
            for attr, obj in vars(module).items():
                if hasattr(obj, "signatures") and getattr(obj, "py_func", None) is not None \
                        and obj.py_func.__module__ == name:
                    out.update((name, attr, str(sig)) for sig in obj.signatures)
    return out


@pytest.mark.slow
def test_the_warm_ups_compile_every_specialisation_the_study_runs(monkeypatch):
    # what the child and the parent compile ahead must be what the study then runs, or the
    # study compiles again on the spot (a read-only array, for one, is another type to numba)
    from drivetrain.report import study
    from drivetrain.vehicles import load_vehicle

    groups = ("engine", "simulation")
    warmed: dict[str, set] = {}

    def warm_here(sections, context, kernels_of):
        compile_ahead._warm(list(groups), compile_ahead._copy(context))
        warmed["after"] = _specialisations(groups)
        return None

    monkeypatch.setattr(study.CompileAhead, "start", staticmethod(warm_here))
    run_study(load_vehicle("reference-6cyl"), progress=lambda *a: None)
    assert warmed["after"]
    assert _specialisations(groups) - warmed["after"] == set()
