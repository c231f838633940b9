"""``drivetrain.sweep.run``: evaluate a sweep block by block, locally or on Dask, into memory or
a Zarr store (resumable)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivetrain.errors import ParameterError
from drivetrain.sweep.evaluate import Problem, problem_for
from drivetrain.sweep.execute import WORKER_TIMEOUT_S, connect, prestart, run_blocks
from drivetrain.sweep.result import SweepResult
from drivetrain.sweep.spec import SweepSpec, load_spec
from drivetrain.sweep.storage import MemorySink, ZarrSink

__all__ = ["bind", "memory_needed", "run"]

FALLBACK_MEMORY = 8 * 2**30
"""Memory assumed where the platform does not tell (bytes)."""


def memory_limit() -> int:
    """Half of this machine's physical memory (bytes): the most a sweep's results may take."""
    import os

    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = 0
    return (total if total > 0 else FALLBACK_MEMORY) // 2


def memory_needed(problem: Problem, store: bool) -> int:
    """Bytes the results of ``problem`` hold at once: in memory the log-factors, factors and
    every output (8 bytes each per sample); with a store the summary still loads one output and
    the factors whole (quantiles, Sobol indices and plots need every sample)."""
    n, d, m = problem.design.n_total, len(problem.scatters), len(problem.outputs)
    per_sample = (d + 2) * 8 if store else (2 * d + m) * 8 + 1
    return n * per_sample


def _size(nbytes: float) -> str:
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes:.0f} B"


def bind(spec: SweepSpec | dict[str, Any] | str | Path, *, store: bool = False,
         source: str | Path | None = None) -> Problem:
    """The spec bound to its vehicle, every setting checked before any sample is drawn: the
    parameters, the design (and the memory its results need), the evaluations.

    Parameters
    ----------
    spec
        As :func:`run`.
    store
        The results go to a store (less memory: see :func:`memory_needed`).
    source
        The sweep file, named in the errors (default: ``spec`` if it is a path).

    Raises
    ------
    ParameterError
        One line naming the sweep file, the key as written, the value and what is wrong.
    """
    if source is None and isinstance(spec, str | Path):
        source = str(spec)
    try:
        problem = problem_for(load_spec(spec))
        need, limit = memory_needed(problem, store), memory_limit()
        if need > limit:
            d = problem.spec.design
            raise ParameterError(
                f"{problem.design.n_total} evaluations would need {_size(need)} of memory for "
                f"their results, more than {_size(limit)} (half of this machine's memory); use "
                "fewer samples", key="design.samples", value=d.samples)
    except ParameterError as exc:
        if exc.source is None and source is not None:
            raise ParameterError(exc.reason, source=source, key=exc.key, value=exc.value,
                                 expected=exc.expected) from None
        raise
    return problem


def run(
    spec: SweepSpec | dict[str, Any] | str | Path,
    client: Any = None,
    *,
    store: str | Path | None = None,
    resume: bool = False,
    workers: int | None = None,
    on_block: Callable[[int, int, int], None] | None = None,
    worker_timeout: float = WORKER_TIMEOUT_S,
) -> SweepResult:
    """Run a sweep.

    Parameters
    ----------
    spec
        A :class:`SweepSpec`, its mapping or a TOML file.
    client
        A :class:`distributed.Client` or a scheduler address: the blocks run on that cluster.
    store
        A Zarr store (folder) written block by block; ``None``: in memory.
    resume
        Reopen ``store`` (same spec) and evaluate only the blocks not yet done.
    workers
        Local processes (``None``: this process for modal sweeps, all cores for simulations).
    on_block
        Called as ``on_block(blocks_done, blocks_total, samples_done)`` after each block is
        stored (a progress bar; an exception raised there stops the sweep, the blocks stored so
        far stay in the store).
    worker_timeout
        Time [s] a Dask cluster may be without workers (at the start, or after losing every
        worker) before :class:`~drivetrain.sweep.execute.ClusterError`; the blocks stored so
        far stay in the store.

    Returns
    -------
    SweepResult
    """
    source = str(spec) if isinstance(spec, str | Path) else None
    spec = load_spec(spec)
    prestart(spec, workers, client)  # a local pool's server starts while the spec is bound
    problem = bind(spec, store=store is not None, source=source)
    own = isinstance(client, str)
    if client is not None:  # connected (with workers) before a store is made
        client, own = connect(client, timeout=worker_timeout)
    try:
        return _run(problem, client, store, resume, workers, on_block, worker_timeout)
    finally:
        if own:
            client.close()


def _run(problem: Problem, client: Any, store: str | Path | None, resume: bool,
         workers: int | None, on_block: Callable[[int, int, int], None] | None,
         worker_timeout: float) -> SweepResult:
    n, chunk = problem.design.n_total, problem.chunk
    blocks = [(i, s, min(s + chunk, n)) for i, s in enumerate(range(0, n, chunk))]
    sink: MemorySink | ZarrSink
    if store is None:
        if resume:
            raise ParameterError("resume needs a store", key="resume", value=True)
        sink = MemorySink(problem, len(blocks))
    else:
        sink = ZarrSink(store, problem, len(blocks), chunk, resume=resume)
    todo = [b for b in blocks if not sink.done[b[0]]]
    done_samples = sum(b[2] - b[1] for b in blocks if sink.done[b[0]])
    for index, block in run_blocks(problem, todo, client=client, workers=workers,
                                   worker_timeout=worker_timeout):
        sink.write(index, block)
        done_samples += len(block.x)
        if on_block is not None:
            on_block(int(sink.done.sum()), len(blocks), done_samples)
    if isinstance(sink, ZarrSink):
        return SweepResult.from_store(problem, sink.path, sink.errors())
    x, values, errors = sink.arrays()
    return SweepResult.from_arrays(problem, x, values, errors)
