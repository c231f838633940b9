"""Warm study: the sections that need nothing from the others run in a second process.

A study's sections run in report order, and most read what earlier ones left in
``context.shared`` (the sensitivities, the ranking, the engine). A section that reads and writes
nothing there, depending only on the vehicle and the configuration, says so with a class
attribute ``independent = True`` (the Campbell diagram; the production scatter, a Saltelli
design of the modal kernel and its Sobol indices). When the figures are rendered in a worker
beside the numerics (the renderer has a worker: :func:`drivetrain.report.render.render_workers`)
and every kernel such a section needs is compiled, :class:`SectionsAhead` forks a child at the
start of the study that runs those sections on its own copy of the context and renders their
figures (:func:`~drivetrain.report.render.render_figure`: the bytes of a render in the parent),
while the parent runs the others. Since nothing else needs them, the parent takes their results
after its own sections (waiting if need be): the tables and text as computed there, each figure
as its file bytes (:attr:`FigureItem.rendered`; the matplotlib figure itself is not sent). The
child pickles each result to a file of a temporary folder of its own (created private by
:func:`tempfile.mkdtemp`, removed when the parent is done) and sends a few bytes through a pipe:
it never waits for the parent to read. The report keeps the order of the sections.

On the development machine the second core is otherwise idle for about 3 s of a warm study
while the parent computes sections without figures; the two sections take 2.5 s of
computation and about 2.5 s of rendering off the parent's path.

Nothing depends on the child: if it fails, is killed or sends an error, the parent runs the
section itself, as in a serial run (so a section's error is raised where it would be). On a
cold cache nothing is run ahead (the second core compiles the engine kernel then:
:mod:`drivetrain.report.compile_ahead`).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import pickle
import shutil
import tempfile
import warnings
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from drivetrain.progress import missing_kernels
from drivetrain.report.items import SectionResult
from drivetrain.report.render import _flush, render_figure

__all__ = ["SectionsAhead"]


def _copy(context: Any) -> Any:
    return dataclasses.replace(context, modes=dict(context.modes), shared=dict(context.shared))


def _rendered(result: SectionResult, formats: Sequence[str]) -> SectionResult:
    """``result`` with every figure replaced by its file bytes (the figure object dropped) and
    every interactive figure by its ``to_dict()`` (a plotly figure rebuilt from a pickle orders
    its JSON differently; :func:`~drivetrain.plotting.save.plotly_html` writes the dict as
    the figure)."""
    figures = [dataclasses.replace(item, figure=None,
                                   rendered=render_figure(item.figure, formats),
                                   interactive=[f.to_dict() for f in item.interactive])
               for item in result.figures]
    return dataclasses.replace(result, figures=figures)


def _child(conn: Any, folder: str, sections: Sequence[Any], indices: Sequence[int],
           context: Any, formats: Sequence[str]) -> None:
    """Run ``sections`` in order; after each, its result pickled to ``<folder>/<index>`` and
    ``("done", index)`` sent; on an error ``("error", index)`` and stop (the parent runs the
    rest)."""
    index = -1
    try:
        for index, section in zip(indices, sections, strict=True):
            result = _rendered(section.run(context), formats)
            Path(folder, str(index)).write_bytes(
                pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))
            conn.send(("done", index))
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: end quietly
        pass
    except BaseException:  # noqa: BLE001 - any failure: the parent runs the section itself
        try:
            conn.send(("error", index))
        except (OSError, ValueError):  # the parent closed the pipe: it needs nothing more
            pass
    finally:
        conn.close()


class SectionsAhead:
    """The child that runs the independent sections of a study (module docstring)."""

    def __init__(self, process: Any, conn: Any, folder: str, indices: Sequence[int]) -> None:
        self.process = process
        self.conn = conn
        self.folder = folder
        self.indices = list(indices)
        self._sent: set[int] = set()
        self._ended = False
        # removed by close(), or when this object is freed or the interpreter ends (the
        # folder is this object's and holds only the child's files)
        self._cleanup = weakref.finalize(self, shutil.rmtree, folder, True)

    @classmethod
    def start(cls, sections: Sequence[Any], context: Any, renderer: Any,
              kernels_of: Callable[[Any, Any], tuple[str, ...]]) -> SectionsAhead | None:
        """Fork the child if some section is independent, ``renderer`` has a worker (a core
        is idle) and every kernel of those sections is compiled; else ``None``."""
        if renderer is None or getattr(renderer, "workers", 0) < 1:
            return None
        indices = [i for i, s in enumerate(sections) if getattr(s, "independent", False)]
        kernels = [k for i in indices for k in kernels_of(sections[i], context)]
        if not indices or missing_kernels(list(dict.fromkeys(kernels))):
            return None
        context_ = multiprocessing.get_context("fork")
        conn, child = context_.Pipe(duplex=False)
        folder = tempfile.mkdtemp(prefix="drivetrain-ahead-")
        process = context_.Process(
            target=_child, args=(child, folder, [sections[i] for i in indices], indices,
                                 _copy(context), tuple(renderer.formats)),
            name="drivetrain-ahead", daemon=True)
        _flush()  # the child flushes its copy of unwritten output on exit
        with warnings.catch_warnings():  # python >= 3.12 warns about fork with threads alive
            warnings.simplefilter("ignore", DeprecationWarning)
            process.start()
        child.close()
        return cls(process, conn, folder, indices)

    def runs(self, index: int) -> bool:
        """Whether the child runs section ``index``."""
        return index in self.indices

    def take(self, index: int) -> SectionResult | None:
        """The child's result of section ``index`` (waits for it); ``None`` if the child does
        not run that section or failed before sending it: then the caller runs it."""
        if not self.runs(index):
            return None
        while index not in self._sent and not self._ended:
            try:
                kind, sent = self.conn.recv()
            except (EOFError, OSError):  # ended without a word
                kind, sent = "error", -1
            if kind == "done":
                self._sent.add(sent)
            else:
                self._ended = True
        if index not in self._sent:
            return None
        try:  # written by the child forked from this process, in a folder only this user reads
            result = pickle.loads(Path(self.folder, str(index)).read_bytes())  # noqa: S301
        except (OSError, EOFError, pickle.UnpicklingError):  # a lost file: the caller runs it
            return None
        return result if isinstance(result, SectionResult) else None

    def close(self) -> None:
        """Stop the child (if it still runs) and release the pipe."""
        if self.process.is_alive():
            self.process.terminate()
        self.process.join()
        self.conn.close()
        self._cleanup()
