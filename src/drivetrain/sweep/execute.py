"""Executors of the blocks of a sweep: in this process, a local process pool, or Dask.

Every executor runs :func:`drivetrain.sweep.evaluate.evaluate_task` on ``(spec, start, stop)``;
each block's numbers depend only on the spec and its bounds, so the results are identical with
any executor and any number of workers. Blocks are yielded as they finish (the pool: in
submission order); at most ``2 * workers`` are in flight, so memory stays bounded.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from typing import Any

from drivetrain.sweep.evaluate import (
    BlockResult,
    Problem,
    evaluate_task,
    warm_worker,
    worker_task,
)
from drivetrain.sweep.spec import QUANTITIES, ModalEvaluation, SweepSpec

__all__ = ["prestart", "run_blocks"]

Block = tuple[int, int, int]  # (index, start, stop)


def _serial(problem: Problem, blocks: Sequence[Block]) -> Iterator[tuple[int, BlockResult]]:
    for index, start, stop in blocks:
        yield index, problem.evaluate_block(start, stop)


def _context() -> Any:
    """The pool's start method: a fork server where the platform has one (Linux, macOS), else
    spawn. Neither forks this process (its threads: Zarr's event loop, a progress bar, numba
    state); the server is a fresh interpreter that imports the evaluation and loads the compiled
    kernels once (:mod:`drivetrain.sweep._warm`, and this program's main module), and every worker
    is forked from it, so the workers share those instead of each importing them."""
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["__main__", "drivetrain.sweep._warm"])
        return ctx
    return multiprocessing.get_context("spawn")


def prestart(spec: SweepSpec, workers: int | None, client: Any = None) -> None:
    """Start the pool's fork server now if ``spec`` will run on a local pool, so that it imports
    and loads the kernels while this process binds the spec and opens the store."""
    if client is None and _local_workers(spec, workers) > 1:
        ctx = _context()
        if ctx.get_start_method() == "forkserver":
            from multiprocessing import forkserver

            forkserver.ensure_running()


def _local_workers(spec: SweepSpec, workers: int | None) -> int:
    if workers is None:
        modal_only = all(isinstance(e, ModalEvaluation) for e in spec.evaluate)
        return 1 if modal_only else (os.cpu_count() or 1)
    return int(workers)


def _pool(problem: Problem, spec_json: dict, blocks: Sequence[Block], workers: int
          ) -> Iterator[tuple[int, BlockResult]]:
    from concurrent.futures import ProcessPoolExecutor

    # The spec goes to every worker once (initializer: bind it, no unit registry); a task is
    # (start, stop, design rows), drawn here so that workers never import the samplers
    # (scipy.stats, SALib); at most 2 tasks per worker are in flight (bounded memory).
    with ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=warm_worker,
                             initargs=(spec_json, dict(QUANTITIES))) as pool:
        pending: list[tuple[int, Any]] = []
        queue = list(blocks)
        try:
            while queue or pending:
                while queue and len(pending) < 2 * workers:
                    index, start, stop = queue.pop(0)
                    u = problem.design.block(start, stop)
                    pending.append((index, pool.submit(worker_task, start, stop, u)))
                index, future = pending.pop(0)
                yield index, future.result()
        finally:
            for _, future in pending:
                future.cancel()


def _dask(client: Any, spec_json: dict, blocks: Sequence[Block]
          ) -> Iterator[tuple[int, BlockResult]]:
    from distributed import as_completed

    spec_future = client.scatter(spec_json, broadcast=True)
    n_workers = max(len(client.scheduler_info().get("workers", {})), 1)
    limit = 4 * n_workers
    queue = list(blocks)
    index_of: dict[Any, int] = {}
    done = as_completed()
    try:
        while queue and len(index_of) < limit:
            index, start, stop = queue.pop(0)
            f = client.submit(evaluate_task, spec_future, start, stop, pure=False)
            index_of[f.key] = index
            done.add(f)
        for future in done:
            result = future.result()
            yield index_of.pop(future.key), result
            if queue:
                index, start, stop = queue.pop(0)
                f = client.submit(evaluate_task, spec_future, start, stop, pure=False)
                index_of[f.key] = index
                done.add(f)
    finally:
        for f in list(done.futures):
            f.cancel()


def run_blocks(problem: Problem, blocks: Sequence[Block], *, client: Any = None,
               workers: int | None = None) -> Iterator[tuple[int, BlockResult]]:
    """Evaluate ``blocks``; yields ``(block index, result)``.

    ``client``: a :class:`distributed.Client` (or a scheduler address ``"tcp://host:8786"``).
    Otherwise ``workers`` processes (``None``: this process for modal-only sweeps, which run in
    the compiled kernel, else every core); ``1``: this process.
    """
    spec_json = problem.spec.model_dump(mode="json")
    if client is not None:
        own = isinstance(client, str)
        if own:
            from distributed import Client

            from drivetrain.errors import ParameterError

            address = client
            try:
                client = Client(address, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(f"cannot reach the Dask scheduler: {exc}",
                                     key="scheduler", value=address,
                                     expected="an address such as tcp://host:8786") from None
        try:
            yield from _dask(client, spec_json, blocks)
        finally:
            if own:
                client.close()
        return
    workers = min(_local_workers(problem.spec, workers), max(len(blocks), 1))
    if workers <= 1:
        yield from _serial(problem, blocks)
    else:
        yield from _pool(problem, spec_json, blocks, workers)
