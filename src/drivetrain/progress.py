"""Progress of long commands: the first-run compile notice, and plain lines off a terminal.

Two things a user should never have to guess:

* **Compiling.** The numba kernels compile on their first use and then load from the cache
  (:mod:`drivetrain._numba_cache`). Before a step that needs a kernel, :func:`missing_kernels`
  looks for its cache (the dispatcher's index file, stamped with the current kernel source); if it
  is absent, the step's description says so - "compiling the engine kernel, first run only, about
  45-90 s" - until the cache appears (:func:`step`). The time is the development machine's,
  scaled by a 6 ms measure of this machine's speed and stretched by its load
  (:func:`compile_estimate`): a range when the machine is busy.
* **Not a terminal** (CI, ``| tee``, a log file): no live bar, which would print nothing or
  garbage, but plain lines: one per step and a heartbeat at least every :data:`HEARTBEAT` seconds
  during a long step (:class:`PlainProgress`).

Light on purpose (standard library only at import): the CLI imports it at start.
"""

from __future__ import annotations

import importlib
import math
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import IO, Any

__all__ = ["KERNELS", "PROBE_SECONDS", "PlainProgress", "compile_estimate", "compile_notice",
           "machine_load", "missing_kernels", "progress_display", "speed_probe", "step"]

Report = Callable[[str, int, int], None]
"""``report(description, done, total)``."""

HEARTBEAT = 5.0
"""Seconds without output after which :class:`PlainProgress` prints a heartbeat line (the
promise is at least one line every 10 s)."""


@dataclass(frozen=True)
class KernelGroup:
    """The compiled entry points of one kernel module and their cold compile time."""

    title: str
    module: str
    entry_points: tuple[str, ...]
    """Names in :attr:`module`, or ``"other.module:name"`` for one defined elsewhere."""
    seconds: float
    """Cold compile time [s] of the entry points together on the 2-core development machine,
    quiet, measured with ``benchmarks/bench_cold_start.py`` in the run that measured
    :data:`PROBE_SECONDS` (cold minus warm first call; 2026-12-22 at load 0.6-0.9: modal 4.6 s,
    simulation 21.5 s, response 21.8 s, engine 40.2 s), rounded up."""

    def dispatcher(self, entry: str) -> Any:
        """The compiled function ``entry`` names (imports its module, compiles nothing);
        ``None`` if it is not there."""
        module, _, name = entry.rpartition(":")
        return getattr(importlib.import_module(module or self.module), name, None)


KERNELS: dict[str, KernelGroup] = {
    "engine": KernelGroup("the engine kernel", "drivetrain.engine._kernels", ("run_engine",),
                          41.0),
    "simulation": KernelGroup("the drivetrain simulation kernel",
                              "drivetrain.simulation._kernels", ("integrate_rk43", "outputs"),
                              22.0),
    "modal": KernelGroup("the modal kernel", "drivetrain.modal._kernels",
                         ("modal_batch_diagonal",), 5.0),
    "response": KernelGroup("the forced-response kernels", "drivetrain.response._kernels",
                            ("harmonic_solve",
                             "drivetrain.response._kernels_peak_to_peak:peak_to_peak_kernel"),
                            22.0),
}

PROBE_SECONDS = 2.1e-3
"""Time [s] of :func:`speed_probe` on the development machine in the run that measured the
compile times of :data:`KERNELS` (``benchmarks/bench_cold_start.py`` prints both)."""


def _probe_work() -> float:
    # interpreter work of the kind a compiler does (dicts, attribute-free loops, float math):
    # numba's typing and lowering are Python, LLVM's passes scale with the same CPU
    table: dict[int, float] = {}
    x = 0.0
    for i in range(12000):
        table[i % 97] = table.get(i % 89, 1.0) * 0.5 + i
        x += table[i % 97] * 1e-9
    return x


def speed_probe(repeats: int = 3) -> float:
    """CPU seconds of a fixed piece of interpreter work, the fastest of ``repeats`` (about
    2 ms each on the development machine): how fast this machine is, whatever else runs (the
    process's CPU time leaves out the time it waits for a core; :func:`machine_load` counts
    that)."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        _probe_work()
        best = min(best, time.process_time() - t0)
    return best


def machine_load() -> float:
    """Runnable processes beside this one: the larger of the one-minute load average and the
    number running right now (``/proc/loadavg``, less this process). The average lags a load
    that began less than a minute ago (two busy loops started 40 s before: 1.3 for 2), the
    instant count misses one that pauses; 0 where neither is known."""
    try:
        average = os.getloadavg()[0]
    except (AttributeError, OSError):  # not on every platform
        average = 0.0
    try:
        with open("/proc/loadavg", encoding="ascii") as f:
            running = int(f.read().split()[3].split("/")[0]) - 1
    except (OSError, ValueError, IndexError):
        running = 0
    return max(average, float(running))


def compile_estimate(names: Sequence[str], probe: float | None = None,
                     load: float | None = None, cores: int | None = None
                     ) -> tuple[float, float]:
    """The compile time [s] of the kernel groups ``names`` here and now, as a range.

    ``low = T s`` and ``high = T s c``: ``T`` the quiet time of the development machine
    (:data:`KERNELS`), ``s`` this machine's speed against it (:func:`speed_probe` over
    :data:`PROBE_SECONDS`, at least 0.5), ``c = max(1, (L + 1) / n)`` the share of a core a
    one-threaded compile gets beside ``L`` runnable processes (:func:`machine_load`) on ``n``
    cores. The arguments default to the measured values.
    """
    quiet = sum(KERNELS[n].seconds for n in names)
    probe = speed_probe() if probe is None else probe
    load = machine_load() if load is None else load
    cores = (os.cpu_count() or 1) if cores is None else cores
    speed = max(0.5, probe / PROBE_SECONDS)
    contention = max(1.0, (load + 1.0) / cores)
    return quiet * speed, quiet * speed * contention


def _round_seconds(seconds: float) -> int:
    """Two significant figures at most, never below 1 s (an estimate, not a measurement)."""
    if seconds < 10:
        return max(1, round(seconds))
    step = 10 ** (len(str(int(seconds))) - 2)  # 10-99: 1 s, 100-999: 10 s
    return int(round(seconds / step) * step)


def _is_cached(dispatcher: Any) -> bool:
    if getattr(dispatcher, "signatures", None):
        return True  # compiled or loaded in this process
    cache = getattr(dispatcher, "_cache", None)
    if cache is None:
        return True  # as the lenient branch below: no cache object, nothing to say
    try:
        return bool(cache._cache_file._load_index())  # numba internals: be lenient
    except Exception:  # noqa: BLE001 - unknown layout of a numba version: say nothing
        return True


def missing_kernels(names: Sequence[str]) -> list[str]:
    """The kernel groups of :data:`KERNELS` among ``names`` that will compile on first use
    (imports their modules, which imports numba; compiles nothing)."""
    missing = []
    for name in names:
        group = KERNELS[name]
        dispatchers = [d for d in map(group.dispatcher, group.entry_points) if d is not None]
        if not all(_is_cached(d) for d in dispatchers):
            missing.append(name)
    return missing


def compile_notice(names: Sequence[str], estimate: tuple[float, float] | None = None) -> str:
    """``"compiling the engine kernel and ..., first run only, about N s"`` (or ``N-M s`` when
    the machine is loaded: :func:`compile_estimate`, measured unless ``estimate`` is given)."""
    titles = [KERNELS[n].title for n in names]
    what = titles[0] if len(titles) == 1 else ", ".join(titles[:-1]) + " and " + titles[-1]
    low, high = compile_estimate(names) if estimate is None else estimate
    lo, hi = _round_seconds(low), _round_seconds(high)
    span = f"{lo} s" if hi <= lo * 1.25 else f"{lo}-{hi} s"
    return f"compiling {what}, first run only, about {span}"


@contextmanager
def step(report: Report, description: str, done: int, total: int,
         kernels: Sequence[str] = (), poll: float = 0.5) -> Iterator[None]:
    """Report a step; if some of its ``kernels`` have no cache, say that they compile and
    return to the plain description once their caches exist (a watcher thread)."""
    missing = missing_kernels(kernels) if kernels else []
    if not missing:
        report(description, done, total)
        yield
        return
    report(f"{compile_notice(missing)} ({description})", done, total)
    stop = threading.Event()

    def watch() -> None:
        while not stop.wait(poll):
            if not missing_kernels(missing):
                report(description, done, total)
                return

    watcher = threading.Thread(target=watch, name="drivetrain-compile-watch", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        stop.set()
        watcher.join()


class PlainProgress:
    """Progress as plain lines: one per new description, and ``... still <description>
    (<elapsed> s)`` after :data:`HEARTBEAT` seconds without output (a daemon thread).

    Parameters
    ----------
    stream
        Where to write (flushed after every line).
    heartbeat
        Seconds of silence before a heartbeat line.
    """

    def __init__(self, stream: IO[str], heartbeat: float = HEARTBEAT,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.stream = stream
        self.heartbeat = heartbeat
        self.clock = clock
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._description = ""
        self._since = self._last = clock()

    def _write(self, line: str) -> None:
        self.stream.write(line + "\n")
        self.stream.flush()
        self._last = self.clock()

    def task(self, prefix: str = "") -> Report:
        """A ``report(description, done, total)`` callback; ``prefix`` before the description."""

        def report(description: str, done: int, total: int) -> None:
            text = f"{prefix} {description}".strip()
            with self._lock:
                if text == self._description:
                    return
                self._description = text
                self._since = self.clock()
                counter = f"[{done}/{total}] " if total else ""
                self._write(f"{counter}{text}")

        return report

    def _beat(self) -> None:
        while not self._stop.wait(min(1.0, self.heartbeat / 2)):
            with self._lock:
                now = self.clock()
                if self._description and now - self._last >= self.heartbeat:
                    self._write(f"  ... still {self._description} ({now - self._since:.0f} s)")

    def __enter__(self) -> PlainProgress:
        self._thread = threading.Thread(target=self._beat, name="drivetrain-heartbeat",
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


class _RichProgress:
    """The live bar on a terminal (rich refreshes it, elapsed time included, ten times a
    second)."""

    def __init__(self, console: Any) -> None:
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )
        from rich.table import Column

        text = TextColumn("{task.description}", markup=False,
                          table_column=Column(no_wrap=True, overflow="ellipsis"))
        self._progress = Progress(text, BarColumn(),
                                  MofNCompleteColumn(), TimeElapsedColumn(), console=console,
                                  transient=True)

    def task(self, prefix: str = "") -> Report:
        task_id: list[Any] = []

        def report(description: str, done: int, total: int) -> None:
            text = f"{prefix} {description}".strip()
            if not task_id:
                task_id.append(self._progress.add_task(text, total=total or None))
            self._progress.update(task_id[0], description=text, completed=done,
                                  total=total or None)

        return report

    def __enter__(self) -> _RichProgress:
        self._progress.__enter__()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._progress.__exit__(*exc)


def progress_display(console: Any) -> PlainProgress | _RichProgress:
    """The live bar on a terminal, plain lines with a heartbeat otherwise (``console``: a
    :class:`rich.console.Console`); a context manager whose ``task(prefix)`` gives callbacks."""
    if getattr(console, "is_terminal", False):
        return _RichProgress(console)
    return PlainProgress(console.file)
