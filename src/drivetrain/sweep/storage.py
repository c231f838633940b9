"""Where evaluated blocks go: memory, or a Zarr store written block by block.

The Zarr store holds one Zarr chunk per evaluated block (``sample`` is chunked by the sweep's
block size), a ``done`` flag per block set after its data, the failed samples' messages, the
spec and the vehicle's name and content hash, and their digest (:meth:`Problem.digest`). An
interrupted sweep is resumed by opening the store again: only blocks whose flag is unset are
evaluated. The layout is an xarray Dataset (``dimension_names``), so ``xarray.open_zarr(path)``
reads it."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.sweep.evaluate import BlockResult, Problem

if TYPE_CHECKING:
    import zarr


def _array(group: zarr.Group, name: str) -> zarr.Array:
    """``group[name]``, an array: zarr types a member as array or group, and this store holds
    only arrays."""
    return cast("zarr.Array", group[name])


def _errors(group: zarr.Group) -> dict[str, Any]:
    """The ``errors`` attribute, a JSON object (sample index -> message)."""
    return dict(cast("Mapping[str, Any]", group.attrs.get("errors", {})))

__all__ = ["MemorySink", "ZarrSink"]


class MemorySink:
    """All samples in memory (the default of :func:`drivetrain.sweep.run` without a store)."""

    def __init__(self, problem: Problem, n_blocks: int) -> None:
        n = problem.design.n_total
        self.problem = problem
        self.x = np.full((n, len(problem.scatters)), np.nan)
        self.values = {o.name: np.full(n, np.nan) for o in problem.outputs}
        self.errors: dict[int, str] = {}
        self.done = np.zeros(n_blocks, dtype=bool)

    def write(self, index: int, block: BlockResult) -> None:
        s, e = block.start, block.start + len(block.x)
        self.x[s:e] = block.x
        for name, v in block.values.items():
            self.values[name][s:e] = v
        self.errors.update({s + i: m for i, m in enumerate(block.errors) if m})
        self.done[index] = True

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray], dict[int, str]]:
        return self.x, self.values, self.errors


class ZarrSink:
    """A Zarr store at ``path``, created new or (``resume``) reopened for the same spec."""

    def __init__(self, path: str | Path, problem: Problem, n_blocks: int, chunk: int, *,
                 resume: bool = False) -> None:
        import zarr

        self.path = Path(path)
        self.problem = problem
        digest = problem.digest()
        n, d = problem.design.n_total, len(problem.scatters)
        if resume and self.path.exists():
            self.group = zarr.open_group(str(self.path), mode="r+")
            check_same_sweep(self.group.attrs, problem, self.path)
            self.done = np.asarray(_array(self.group, "done")[:], dtype=bool)
            return
        if self.path.exists():
            raise ParameterError("the store exists already: resume it or choose another place",
                                 key="store", value=str(self.path))
        g = zarr.open_group(str(self.path), mode="w-")
        source = problem.vehicle_source
        g.attrs.update({"spec": problem.spec.model_dump(mode="json"), "spec_digest": digest,
                        "vehicle_sha256": source.sha256, "n_samples": n, "chunk": chunk,
                        "errors": {}})
        g.create_array("log_factor", shape=(n, d), chunks=(chunk, d), dtype="f8",
                       fill_value=np.nan, dimension_names=["sample", "parameter"],
                       compressors=None)
        for o in problem.outputs:
            a = g.create_array(o.name, shape=(n,), chunks=(chunk,), dtype="f8",
                               fill_value=np.nan, dimension_names=["sample"], compressors=None)
            a.attrs.update({"units": o.units, "long_name": o.long_name})
        g.create_array("failed", shape=(n,), chunks=(chunk,), dtype="bool", fill_value=False,
                       dimension_names=["sample"])
        g.create_array("done", shape=(n_blocks,), chunks=(n_blocks,), dtype="bool",
                       fill_value=False, dimension_names=["block"])
        labels = g.create_array("parameter", shape=(d,), dtype=str,
                                dimension_names=["parameter"])
        labels[:] = np.array(problem.labels)
        self.group = g
        self.done = np.zeros(n_blocks, dtype=bool)

    def write(self, index: int, block: BlockResult) -> None:
        """Write one block (one Zarr chunk per array), then flag it done."""
        g = self.group
        s, e = block.start, block.start + len(block.x)
        _array(g, "log_factor")[s:e] = block.x
        for name, v in block.values.items():
            _array(g, name)[s:e] = v
        failed = np.array([bool(m) for m in block.errors])
        _array(g, "failed")[s:e] = failed
        if failed.any():
            errors = _errors(g)
            errors.update({str(s + i): m for i, m in enumerate(block.errors) if m})
            g.attrs["errors"] = errors
        self.done[index] = True
        _array(g, "done")[:] = self.done  # last: a block is done only when its data is written

    def errors(self) -> dict[int, str]:
        """Messages of the failed samples, by sample index."""
        return {int(k): str(v) for k, v in _errors(self.group).items()}


def check_same_sweep(attrs: Mapping[str, Any], problem: Problem, path: str | Path) -> None:
    """Refuse to continue (or reuse) the store at ``path`` unless it holds ``problem``: the same
    spec and the same vehicle content.

    Raises
    ------
    ParameterError
        Naming the store and what differs: the vehicle file (edited since), or the spec.
    """
    if attrs.get("spec_digest") == problem.digest():
        return
    stored_spec = attrs.get("spec")
    stored_vehicle = attrs.get("vehicle_sha256")
    if stored_spec == problem.spec.model_dump(mode="json"):
        if stored_vehicle is None:
            reason = ("was written by an older version that did not record the vehicle's "
                      "content, so a changed vehicle file cannot be ruled out")
        else:
            reason = (f"was computed with another content of the vehicle file "
                      f"'{problem.spec.vehicle}' (sha256 {str(stored_vehicle)[:12]}..., now "
                      f"{problem.vehicle_source.sha256[:12]}...): it changed since")
    else:
        reason = "holds another sweep (its spec differs)"
    raise ParameterError(f"the store {reason}; start afresh without resume or into another "
                         "folder", key="resume", value=str(path))


def read_errors(path: str | Path) -> dict[int, str]:
    """Messages of the failed samples of a store, by sample index."""
    import zarr

    g = zarr.open_group(str(path), mode="r")
    errors = cast("Mapping[str, Any]", g.attrs["errors"])  # a JSON object (see Store.write)
    return {int(k): str(v) for k, v in json.loads(json.dumps(dict(errors))).items()}
