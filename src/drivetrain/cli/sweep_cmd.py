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

    with user_errors():
        if resume and out is None:
            raise ParameterError("--resume needs --out (the folder of the interrupted sweep)",
                                 key="--resume")
        sweep_spec = load_spec(spec)
        store = partial_store(out) if out is not None else None
        if store is not None and store.exists() and not resume:
            raise ParameterError(f"an interrupted sweep is stored in {store}: add --resume to "
                                 "continue it (or remove that folder)", key="--out",
                                 value=str(out))
        result = _run(sweep_spec, scheduler, store, resume, workers)
        data = result.to_dict()
        if out is not None:
            _write(out, store, result, data)
    if as_json:
        print_json(data)
        return
    for line in result.summary():
        console.print(line, markup=False, highlight=False)
    for name, entry in data["outputs"].items():
        if "share_outside" in entry:
            console.print(f"{name}: {entry['share_outside'] * 100:.2f} % outside the band",
                          markup=False)
        for key in ("sobol", "morris"):
            if key in entry:
                _print_indices(entry.get("sobol_of", name) if key == "sobol" else name, key,
                               entry[key])
    if out is not None:
        console.print(f"wrote {out}", markup=False)


def _run(spec, scheduler, store, resume, workers):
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

        return run(spec, client=scheduler, store=store, resume=resume, workers=workers,
                   on_block=on_block)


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
        table.add_row(param, *(f"{row[c]:.3g}" for c in columns))
    console.print(table)
