"""The study's figures rendered to file bytes, in forked worker processes beside the numerics.

Rendering 15-17 figures as SVG, PNG and PDF costs about as much CPU as all numerical sections
of a study together. A :class:`FigureRenderer` renders a section's figures in a child process
(``fork``: the child sees the finished figures in its copy of the memory, nothing is pickled)
while the parent goes on with the next section, so that on two cores the two overlap; the
bytes come back figure by figure (files in a temporary folder of the job's own, a short line
through a pipe for each: the worker never waits for the parent). :meth:`FigureRenderer.collect`
returns the bytes of every figure: once the numerics are done the parent renders a worker's
figures from the end of its list while the worker goes on from the start (both cores busy to
the last figure), and whatever a failed worker did not send it renders itself (the result never
depends on the workers: the bytes are those of :func:`render_figure` in this process).

Forks happen only from the calling thread between sections (never while a figure is being
built). Without ``fork`` (Windows, macOS), with ``DRIVETRAIN_RENDER_WORKERS=0``, or when no
core is idle (:func:`render_workers`), everything is rendered in the calling process, in order.

A submitted figure is rendered as it is at submission: change it afterwards and the files show
the old state. :func:`drivetrain.report.study.run_study` submits only when given a renderer
(the CLI does).
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import sys
import tempfile
import traceback
import warnings
import weakref
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from drivetrain.report.items import FigureItem

__all__ = ["FigureRenderer", "render_figure", "render_workers", "workers_available"]

Rendered = dict[str, bytes]
"""Format -> file content of one figure."""

MAX_WORKERS = 1
"""Worker processes at the same time beside the parent (two cores: one each). One worker also
means fewer, larger batches: each fork starts with cold matplotlib caches."""


def render_figure(figure: Any, formats: Sequence[str]) -> Rendered:
    """The figure as every format of ``formats`` plus SVG (the HTML report embeds it), SVG
    first; the layout of that first rendering is kept for the others (``freeze_layout``)."""
    from drivetrain.plotting.save import figure_bytes, freeze_layout

    out: Rendered = {}
    for fmt in ["svg"] + [f for f in formats if f != "svg"]:
        out[fmt] = figure_bytes(figure, fmt)
        freeze_layout(figure)
    return out


def workers_available() -> int:
    """How many worker processes may run: 0 without ``fork``, on one core, or when
    ``DRIVETRAIN_RENDER_WORKERS`` says 0; else at most :data:`MAX_WORKERS`."""
    if not sys.platform.startswith("linux"):
        return 0  # fork is unsafe on macOS and absent on Windows
    if "fork" not in multiprocessing.get_all_start_methods():
        return 0
    try:
        wanted = int(os.environ.get("DRIVETRAIN_RENDER_WORKERS", str(MAX_WORKERS)))
    except ValueError:
        wanted = MAX_WORKERS
    return max(0, min(wanted, MAX_WORKERS, (os.cpu_count() or 1)))


def render_workers() -> int:
    """Render workers for a study: :func:`workers_available`, but none when no core is idle
    (1-minute load average above the cores less one half, this process included) unless
    ``DRIVETRAIN_RENDER_WORKERS`` asks for them. On a saturated machine the workers cost more
    than they bring: each starts with matplotlib's text and font caches of the parent, which
    never renders (measured with ``benchmarks/bench_study.py``: at load 4-5 on two cores the
    warm study took longer with them, at load 1.2 shorter)."""
    available = workers_available()
    if "DRIVETRAIN_RENDER_WORKERS" in os.environ or not available:
        return available
    cores = os.cpu_count() or 1
    return available if os.getloadavg()[0] < cores - 0.5 else 0


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass


def _render_batch(conn: Any, folder: str, items: Sequence[FigureItem],
                  formats: Sequence[str]) -> None:
    """The worker: each figure's files written to ``folder`` (``<index>.<format>``) as soon as
    it is rendered, in order, and a line of a few bytes sent for it (never blocks: the pipe
    holds thousands), then ``end``."""
    try:
        for index, item in enumerate(items):
            rendered = render_figure(item.figure, formats)
            for fmt, data in rendered.items():
                Path(folder, f"{index}.{fmt}").write_bytes(data)
            conn.send(("figure", index, tuple(rendered)))
        conn.send(("end", -1, ()))
    except BaseException:  # noqa: BLE001 - report anything; the parent renders the rest
        try:
            conn.send(("error", -1, (traceback.format_exc(),)))
        except (OSError, ValueError):  # the parent closed the pipe: it needs nothing more
            pass
    finally:
        conn.close()


class _Job:
    """One worker rendering ``items`` from the first; the parent may render from the last."""

    def __init__(self, items: Sequence[FigureItem], formats: Sequence[str]) -> None:
        context = multiprocessing.get_context("fork")
        self.items = list(items)
        self.received: dict[str, Rendered] = {}
        self.ended = False
        self.folder = tempfile.mkdtemp(prefix="drivetrain-render-")
        # removed by close(), or, if a study fails before collecting, when the job is freed
        # or the interpreter ends (the folder is this job's and holds only its files)
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.folder, True)
        self.conn, child = context.Pipe(duplex=False)
        self.process = context.Process(target=_render_batch,
                                       args=(child, self.folder, self.items, formats),
                                       name="drivetrain-render", daemon=True)
        _flush()  # the child flushes its copy of unwritten output on exit
        with warnings.catch_warnings():  # python >= 3.12 warns about fork with threads alive;
            warnings.simplefilter("ignore", DeprecationWarning)  # the child draws only
            self.process.start()
        child.close()

    def pull(self, wait: bool = False) -> None:
        """Take every figure the worker has finished so far (if ``wait``, wait for one)."""
        while not self.ended and (wait or self.conn.poll()):
            wait = False
            try:
                kind, index, formats = self.conn.recv()
            except (EOFError, OSError):  # ended without a word: the parent renders the rest
                kind, index, formats = "error", -1, ()
            if kind == "figure":
                self.received[self.items[index].name] = {
                    fmt: Path(self.folder, f"{index}.{fmt}").read_bytes() for fmt in formats}
                # done with the last figure: free for the next batch now, not once its
                # "end" is read
                self.ended = len(self.received) == len(self.items)
            else:  # "end", or "error": what it did not send is rendered by the parent
                self.ended = True

    def done(self) -> bool:
        self.pull()
        return self.ended

    def close(self) -> dict[str, Rendered]:
        """Stop the worker (it may still be on figures the parent rendered meanwhile), remove
        its folder and return what it sent."""
        if not self.ended and self.process.is_alive():
            self.process.terminate()
        self.process.join()
        self.conn.close()
        self._cleanup()
        return self.received


class FigureRenderer:
    """Renders figures to bytes in up to ``workers`` forked processes (module docstring).

    Parameters
    ----------
    formats
        The figure formats to write (SVG is always rendered as well).
    workers
        Worker processes at the same time; default :func:`render_workers`.
    """

    def __init__(self, formats: Sequence[str], workers: int | None = None) -> None:
        self.formats = tuple(formats)
        self.workers = render_workers() if workers is None else workers
        self._queue: list[FigureItem] = []
        self._jobs: list[_Job] = []
        self._done: dict[str, Rendered] = {}

    def submit(self, items: Iterable[FigureItem]) -> None:
        """Queue finished figures; start a worker on the queue if one is free. Figures
        rendered elsewhere (:attr:`FigureItem.rendered`) are kept as they are."""
        for item in items:
            if item.rendered is not None:
                self._done[item.name] = item.rendered
            else:
                self._queue.append(item)
        self._harvest()
        if self._queue and len(self._jobs) < self.workers:
            self._jobs.append(_Job(self._queue, self.formats))
            self._queue = []

    def _harvest(self) -> None:
        for job in list(self._jobs):
            if job.done():
                self._take(job)

    def _take(self, job: _Job) -> None:
        """Keep what the worker of ``job`` sent (beside what this process rendered: the same
        bytes) and stop it."""
        for name, data in job.close().items():
            self._done.setdefault(name, data)
        self._jobs.remove(job)

    def _left(self, job: _Job) -> list[FigureItem]:
        """The figures of ``job`` that neither the worker sent nor this process rendered."""
        return [i for i in job.items if i.name not in job.received and i.name not in self._done]

    def collect(self, items: Sequence[FigureItem]) -> dict[str, Rendered]:
        """The bytes of every figure of ``items`` (by name), both cores busy to the last
        figure: what no worker has goes to a worker as soon as one is free, and this process
        renders from the end of the lists (the figures not yet given to a worker, then a
        worker's own, from its last back, until one is left: the one the worker is on); what
        a failed worker did not send is rendered here."""
        names = {i.name for i in items}
        self._done.update((i.name, i.rendered) for i in items if i.rendered is not None)
        busy = {i.name for job in self._jobs for i in job.items}
        pending = [i for i in items if i.name not in self._done and i.name not in busy]
        self._queue = []
        while True:
            self._harvest()
            # a worker on its last figure counts as free: the next job starts beside it, not
            # after the figure this process may be rendering meanwhile (about 1 s idle)
            if pending and sum(len(self._left(j)) > 1 for j in self._jobs) < self.workers:
                self._jobs.append(_Job(pending, self.formats))
                pending = []
            if pending:
                item = pending.pop()
            else:
                share = [left for left in map(self._left, self._jobs) if len(left) > 1]
                if not share:
                    break
                item = share[0][-1]
            self._done[item.name] = render_figure(item.figure, self.formats)
        for job in list(self._jobs):  # at most the figure each worker is on is left
            while not job.ended and self._left(job):
                job.pull(wait=True)
            self._take(job)
        for item in items:  # a failed worker: render its figures here
            if item.name not in self._done:
                self._done[item.name] = render_figure(item.figure, self.formats)
        return {name: data for name, data in self._done.items() if name in names}
