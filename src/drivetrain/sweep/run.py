"""``drivetrain.sweep.run``: evaluate a sweep block by block, locally or on Dask, into memory or
a Zarr store (resumable)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivetrain.sweep.evaluate import problem_for
from drivetrain.sweep.execute import prestart, run_blocks
from drivetrain.sweep.result import SweepResult
from drivetrain.sweep.spec import SweepSpec, load_spec
from drivetrain.sweep.storage import MemorySink, ZarrSink

__all__ = ["run"]


def run(
    spec: SweepSpec | dict[str, Any] | str | Path,
    client: Any = None,
    *,
    store: str | Path | None = None,
    resume: bool = False,
    workers: int | None = None,
    on_block: Callable[[int, int, int], None] | None = None,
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

    Returns
    -------
    SweepResult
    """
    spec = load_spec(spec)
    prestart(spec, workers, client)  # a local pool's server starts while the spec is bound
    problem = problem_for(spec)
    n, chunk = problem.design.n_total, problem.chunk
    blocks = [(i, s, min(s + chunk, n)) for i, s in enumerate(range(0, n, chunk))]
    sink: MemorySink | ZarrSink
    if store is None:
        if resume:
            from drivetrain.errors import ParameterError

            raise ParameterError("resume needs a store", key="resume", value=True)
        sink = MemorySink(problem, len(blocks))
    else:
        sink = ZarrSink(store, problem, len(blocks), chunk, resume=resume)
    todo = [b for b in blocks if not sink.done[b[0]]]
    done_samples = sum(b[2] - b[1] for b in blocks if sink.done[b[0]])
    for index, block in run_blocks(problem, todo, client=client, workers=workers):
        sink.write(index, block)
        done_samples += len(block.x)
        if on_block is not None:
            on_block(int(sink.done.sum()), len(blocks), done_samples)
    if isinstance(sink, ZarrSink):
        return SweepResult.from_store(problem, sink.path, sink.errors())
    x, values, errors = sink.arrays()
    return SweepResult.from_arrays(problem, x, values, errors)
