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

from drivetrain.errors import DrivetrainError, ParameterError
from drivetrain.sweep.evaluate import (
    BlockResult,
    Problem,
    evaluate_task,
    warm_worker,
    worker_task,
)
from drivetrain.sweep.spec import QUANTITIES, ModalEvaluation, SweepSpec

__all__ = ["WORKER_TIMEOUT_S", "ClusterError", "connect", "prestart", "run_blocks"]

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

    from drivetrain.sweep.lifeline import PARENT_ENV

    os.environ[PARENT_ENV] = str(os.getpid())  # the fork server dies with this process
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


def _pool(problem: Problem, payload: dict, blocks: Sequence[Block], workers: int
          ) -> Iterator[tuple[int, BlockResult]]:
    from concurrent.futures import ProcessPoolExecutor

    # The spec and the vehicle go to every worker once (initializer: bind them, no unit
    # registry; the worker dies with this process); a task is (start, stop, design rows), drawn
    # here so that workers never import the samplers (scipy.stats, SALib); at most 2 tasks per
    # worker are in flight (bounded memory).
    with ProcessPoolExecutor(max_workers=workers, mp_context=_context(), initializer=warm_worker,
                             initargs=(payload, dict(QUANTITIES), os.getpid())) as pool:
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


WORKER_TIMEOUT_S = 60.0
"""How long a sweep on a Dask cluster waits for a worker: at the start (none connected) and
after it lost every worker, before it stops with one line (the blocks stored so far stay in
the store: resume continues)."""

MAX_TRIES = 3
"""A block whose result is lost with its worker is submitted again, at most this often."""

GATHER_TIMEOUT_S = 20.0
"""Longest wait for the result of a finished block; longer, and it is taken as lost with its
worker (the scheduler would wait for a worker to compute it again) and submitted again."""

POLL_S = 2.0
"""How often a sweep on a Dask cluster checks, while it waits for blocks, that workers remain."""


class ClusterError(DrivetrainError, RuntimeError):
    """The Dask cluster cannot run the sweep: unreachable, no workers, lost every worker."""


def connect(client: Any, *, key: str = "client",
            timeout: float = WORKER_TIMEOUT_S) -> tuple[Any, bool]:
    """A connected :class:`distributed.Client` with at least one worker, and whether it was
    made here (from an address ``"tcp://host:8786"``; the caller closes it).

    Raises
    ------
    ParameterError
        The scheduler cannot be reached (naming ``key`` and the address).
    ClusterError
        No worker connected within ``timeout`` seconds.
    """
    own = isinstance(client, str)
    address = client if own else getattr(getattr(client, "scheduler", None), "address", "")
    if own:
        from distributed import Client

        try:
            client = Client(address, timeout=f"{min(20.0, timeout):g}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ParameterError(f"cannot reach the Dask scheduler: {_first_line(exc)}",
                                 key=key, value=address,
                                 expected="an address such as tcp://host:8786") from None
    try:
        client.wait_for_workers(1, timeout=timeout)
    except (TimeoutError, OSError):
        if own:
            client.close()
        raise ClusterError(f"the Dask scheduler {address} has no workers: none connected within "
                           f"{timeout:g} s (start them first: dask worker {address})"
                           ) from None
    return client, own


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _workers(client: Any) -> int:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - the scheduler is gone: no workers
        return 0


def _dask(client: Any, payload: dict, blocks: Sequence[Block], timeout: float
          ) -> Iterator[tuple[int, BlockResult]]:
    import time

    from distributed import wait

    # the payload (spec and vehicle text, a few kB) goes with every task: nothing to lose with
    # a worker (scattered data lives on workers only)
    limit = 4 * max(_workers(client), 1)
    queue = list(blocks)
    pending: dict[Any, Block] = {}
    tries: dict[int, int] = {}
    alone_since: float | None = None
    try:
        while queue or pending:
            while queue and len(pending) < limit:
                block = queue.pop(0)
                pending[client.submit(evaluate_task, payload, block[1], block[2],
                                      pure=False)] = block
            try:
                finished = wait(list(pending), timeout=POLL_S,
                                return_when="FIRST_COMPLETED").done
            except TimeoutError:
                finished = set()
            except Exception:  # noqa: BLE001 - cancelled (lost with a worker): retried below
                finished = {f for f in pending if f.done()}
            if _workers(client):
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since > timeout:
                raise ClusterError(f"lost every Dask worker: none for {timeout:g} s; the "
                                   "blocks done so far stay in the store")
            for future in sorted(finished, key=lambda f: pending[f][0]):
                block = pending.pop(future)
                try:
                    result = future.result(timeout=GATHER_TIMEOUT_S)
                except DrivetrainError:
                    raise
                except Exception as exc:  # noqa: BLE001 - lost with its worker: again
                    future.cancel()
                    tries[block[0]] = tries.get(block[0], 0) + 1
                    if tries[block[0]] > MAX_TRIES:
                        raise ClusterError(f"the Dask cluster failed block {block[0]} "
                                           f"{MAX_TRIES} times: {_first_line(exc)}; the blocks "
                                           "done so far stay in the store") from None
                    queue.insert(0, block)
                    continue
                yield block[0], result
    except DrivetrainError:
        raise
    except Exception as exc:  # noqa: BLE001 - a cluster fault (lost scheduler)
        raise ClusterError(f"the Dask cluster failed: {_first_line(exc)}; the blocks done so "
                           "far stay in the store") from None
    finally:
        for f in pending:
            f.cancel()


def run_blocks(problem: Problem, blocks: Sequence[Block], *, client: Any = None,
               workers: int | None = None, worker_timeout: float = WORKER_TIMEOUT_S
               ) -> Iterator[tuple[int, BlockResult]]:
    """Evaluate ``blocks``; yields ``(block index, result)``.

    ``client``: a :class:`distributed.Client` (or a scheduler address ``"tcp://host:8786"``).
    Otherwise ``workers`` processes (``None``: this process for modal-only sweeps, which run in
    the compiled kernel, else every core); ``1``: this process. ``worker_timeout``: seconds a
    cluster may be without workers (:data:`WORKER_TIMEOUT_S`) before :class:`ClusterError`.
    """
    payload = problem.payload()  # the vehicle as content: a worker's folder does not matter
    if client is not None:
        client, own = connect(client, timeout=worker_timeout)
        try:
            yield from _dask(client, payload, blocks, worker_timeout)
        finally:
            if own:
                client.close()
        return
    workers = min(_local_workers(problem.spec, workers), max(len(blocks), 1))
    if workers <= 1:
        yield from _serial(problem, blocks)
    else:
        yield from _pool(problem, payload, blocks, workers)
