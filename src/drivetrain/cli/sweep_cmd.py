"""``drivetrain sweep``: production scatter, design studies and global sensitivity from a sweep
file, locally or on a Dask cluster."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from drivetrain.cli._common import (
    ForceOpt,
    check_out_dir,
    console,
    err_console,
    print_json,
    user_errors,
)


def register(app: typer.Typer) -> None:
    app.command("sweep")(sweep)


def partial_store(out: Path) -> Path:
    """The Zarr store a sweep into ``out`` writes while it runs (resumable): a hidden sibling
    ``.OUT.sweep-partial.zarr``, moved into ``out/sweep.zarr`` when the sweep is complete."""
    return out.parent / f".{out.name}.sweep-partial.zarr"


def sweep(
    spec: Annotated[Path, typer.Argument(help="Sweep file (TOML).")],
    out: Annotated[Path | None, typer.Option(
        "--out", "-o", callback=check_out_dir,
        help="Results folder: sweep.zarr (all samples), summary.json, histogram.png, "
             "scatter.png and (Saltelli design) sobol.png.")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", "-w", min=1, help="Local worker processes (default: this process for "
                                       "modal sweeps, every core for simulations).")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Dask scheduler address, e.g. tcp://host:8786: the blocks run on "
                            "that cluster (workers need the installed package).")] = None,
    worker_timeout: Annotated[float, typer.Option(
        "--worker-timeout", min=0.1, help="Seconds to wait for a Dask worker (at the start, or "
                                          "after losing every worker) before stopping; the "
                                          "blocks stored so far stay (--resume).")] = 60.0,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue an interrupted sweep into the same --out: only the blocks "
                         "not yet stored are evaluated.")] = False,
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    force: ForceOpt = False,
) -> None:
    """Sample the scattered parameters of a sweep file and evaluate every sample.

    Prints mean and 5/50/95 % quantiles of every output, the share outside its band, and with
    the saltelli design first-order and total Sobol indices (bootstrap confidence; of ln of an
    output that is positive, such as a frequency), with the morris design the elementary
    effects. Example (the spec is examples/sweeps/ of the
    repository):

    \b
    drivetrain sweep shuffle_scatter.toml --json
    """
    from drivetrain.errors import ParameterError
    from drivetrain.sweep import load_spec
    from drivetrain.sweep.execute import ClusterError

    client, own = None, False
    try:
        with user_errors():
            if resume and out is None:
                raise ParameterError("--resume needs --out (the folder of the interrupted "
                                     "sweep)", key="--resume")
            sweep_spec = load_spec(spec)
            store = partial_store(out) if out is not None else None
            problem = _bind(sweep_spec, spec, store)  # every setting checked, nothing drawn
            if out is not None:
                from drivetrain.io.outputs import check_replaceable

                check_replaceable(out, ["sweep.zarr"])  # a user's files in it: refused now
            if store is not None and store.exists() and not resume:
                raise ParameterError(f"an interrupted sweep is stored in {store}: add --resume "
                                     "to continue it (or remove that folder)", key="--out",
                                     value=str(out))
            finished = _finished(out, problem) if resume and out is not None else None
            if finished is not None:  # nothing left to compute: its summary
                result, fresh = finished, False
            else:
                fresh = store is not None and not store.exists()
                try:
                    if scheduler is not None:
                        client, own = _connect(scheduler, worker_timeout)  # before any store
                    result = _run(sweep_spec, client, store, resume, workers, worker_timeout)
                except ClusterError as exc:  # a fault, not bad input: exit 1, one line
                    _cluster_failed(exc, out, store)
            _all_failed(result, store if fresh else None)
            lines, data = result.summary(), result.to_dict()  # before the store moves
            if out is not None and finished is None:
                _write(out, store, result, data)
    finally:
        if own and client is not None:
            client.close()
    if as_json:
        print_json(data)
        return
    for line in lines:
        console.print(line, markup=False, highlight=False)
    for name, entry in data["outputs"].items():
        if entry.get("share_outside") is not None:
            console.print(f"{name}: {entry['share_outside'] * 100:.2f} % outside the band",
                          markup=False)
        for key in ("sobol", "morris"):
            if key in entry:
                _print_indices(entry.get("sobol_of", name) if key == "sobol" else name, key,
                               entry[key])
                if f"{key}_reason" in entry:
                    console.print(f"{name}: {key} indices undefined: {entry[key + '_reason']}",
                                  markup=False, highlight=False, soft_wrap=True)
    if out is not None and finished is None:
        console.print(f"wrote {out}", markup=False)


def _bind(spec, path: Path, store: Path | None):
    """Bind the spec (vehicle, parameters, design, memory, evaluations): errors name the file;
    the store's resume check names --resume."""
    from drivetrain.sweep.run import bind

    return bind(spec, store=store is not None, source=str(path))


def _finished(out: Path, problem):
    """The finished sweep in ``out/sweep.zarr`` if ``--resume`` finds no interrupted one there
    (refused if it holds another sweep or was computed with another vehicle content)."""
    import zarr

    from drivetrain.errors import ParameterError
    from drivetrain.sweep.result import SweepResult
    from drivetrain.sweep.storage import check_same_sweep, read_errors

    if partial_store(out).exists() or not (out / "sweep.zarr").is_dir():
        return None
    stored = out / "sweep.zarr"
    try:
        attrs = dict(zarr.open_group(str(stored), mode="r").attrs)
    except Exception:  # noqa: BLE001 - not a store: refused below
        attrs = {}
    try:
        check_same_sweep(attrs, problem, stored)
    except ParameterError as exc:
        raise ParameterError(exc.reason.replace("start afresh without resume",
                                                "the sweep there is finished; run it afresh "
                                                "without --resume"),
                             key="--resume", value=str(out)) from None
    return SweepResult.from_store(problem, stored, read_errors(stored))


def _connect(scheduler: str, timeout: float):
    import logging

    from drivetrain.sweep.execute import connect

    for name in ("distributed", "asyncio"):  # a cluster's faults: our one line, not theirs
        logging.getLogger(name).setLevel(logging.CRITICAL)
    return connect(scheduler, key="--scheduler", timeout=timeout)


def _cluster_failed(exc: Exception, out: Path | None, store: Path | None) -> None:
    from drivetrain.cli._common import print_error

    hint = (f"; continue with --resume -o {out}" if out is not None and store is not None
            and store.exists() else "")
    print_error(f"{exc}{hint}")
    raise typer.Exit(code=1)


def _all_failed(result, created: Path | None) -> None:
    """Exit 1 with one line naming the first failure when no sample succeeded (removing the
    store this run created: it holds nothing)."""
    import shutil

    from drivetrain.cli._common import print_error

    n = int(result.dataset.sizes["sample"])
    if n == 0 or len(result.errors) < n:
        return
    first = min(result.errors)
    if created is not None and created.exists():
        shutil.rmtree(created, ignore_errors=True)
    print_error(f"every one of the {n} samples failed; the first (sample {first}): "
                f"{result.errors[first]}")
    raise typer.Exit(code=1)


def _run(spec, client, store, resume, workers, worker_timeout):
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    from drivetrain.sweep import run

    with Progress(TextColumn("sweep"), BarColumn(), MofNCompleteColumn(),
                  TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                  console=err_console.get(), transient=True) as progress:
        task = progress.add_task("sweep", total=None, rate="")

        def on_block(done: int, total: int, samples: int) -> None:
            elapsed = progress.tasks[task].elapsed or 0.0
            rate = f"{samples / elapsed:,.0f} samples/s" if elapsed > 0 else ""
            progress.update(task, completed=done, total=total, rate=rate)

        from drivetrain.errors import ParameterError

        try:
            return run(spec, client=client, store=store, resume=resume, workers=workers,
                       on_block=on_block, worker_timeout=worker_timeout)
        except ParameterError as exc:
            if exc.key != "resume":
                raise
            raise ParameterError(exc.reason.replace("without resume", "without --resume"),
                                 key="--resume", value=str(store)) from None


def _write(out: Path, store: Path | None, result, data: dict) -> None:
    import json
    import shutil

    from drivetrain.io import atomic_output_dir
    from drivetrain.plotting.save import save_figure

    with atomic_output_dir(out) as tmp:
        (tmp / "summary.json").write_text(json.dumps(data, indent=2) + "\n")
        save_figure(result.plot(kind="histogram"), tmp / "histogram", ["png"], dpi=110)
        save_figure(result.plot(kind="scatter"), tmp / "scatter", ["png"], dpi=110)
        if result.problem.spec.design.method == "saltelli":
            save_figure(result.plot(kind="sobol"), tmp / "sobol", ["png"], dpi=110)
        if store is not None:
            shutil.move(str(store), str(tmp / "sweep.zarr"))  # same parent: a rename


def _print_indices(name: str, key: str, indices: dict) -> None:
    from rich.table import Table

    columns = (["S1", "S1_conf", "ST", "ST_conf"] if key == "sobol"
               else ["mu_star", "mu_star_conf", "sigma"])
    table = Table(title=(f"Sobol indices of {name}" if key == "sobol"
                         else f"{name}: Morris screening"))
    table.add_column("parameter")
    for c in columns:
        table.add_column(c, justify="right")
    for param, row in indices.items():
        table.add_row(param, *("-" if row[c] is None else f"{row[c]:.3g}" for c in columns))
    console.print(table)
