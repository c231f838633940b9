"""The result of a sweep: samples, outputs, failures and their statistics."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.results import DatasetResult
from drivetrain.sweep.analysis import (
    clipped_sobol,
    local_first_order,
    local_slopes,
    morris_indices,
    quantiles,
    share_outside,
    sobol_indices,
)

if TYPE_CHECKING:
    import xarray as xr

    from drivetrain.sweep.evaluate import Problem
    from drivetrain.vehicles.embedded import EmbeddedVehicle

__all__ = ["SweepResult"]


def _attrs(problem: Problem, n_failed: int) -> dict[str, Any]:
    spec = problem.spec
    return {"vehicle": problem.vehicle.name, "design": spec.design.method,
            "samples": int(spec.design.samples), "seed": int(spec.seed), "n_failed": n_failed}


class SweepResult(DatasetResult):
    """Samples and outputs of a sweep.

    Dataset (coordinate ``sample`` in design order, ``parameter`` the groups' labels):
    ``log_factor`` ``ln(p / p0)`` and ``factor`` (sample, parameter), one variable per output
    (sample; NaN where the sample failed), ``failed`` (sample, bool). :attr:`errors` holds the
    failed samples' messages. Attributes: ``vehicle``, ``design``, ``seed``, ``n_failed``.
    A result read from a Zarr store is lazy (dask arrays): an output is loaded when used.
    """

    # saved as JSON; the problem is rebuilt from the spec and the vehicle it was computed with
    _state_attrs = ("spec", "errors", "embedded_vehicle")

    def __init__(self, dataset: xr.Dataset, problem: Problem,
                 errors: dict[int, str] | None = None) -> None:
        super().__init__(dataset)
        self.problem = problem
        self.errors: dict[int, str] = dict(errors or {})
        """Message of each failed sample, by sample index."""

    @property
    def spec(self) -> dict[str, Any]:
        """The sweep spec as plain data (its canonical JSON form)."""
        return self.problem.spec.model_dump(mode="json")

    @property
    def embedded_vehicle(self) -> EmbeddedVehicle:
        """The vehicle the sweep was computed with (values, file path and the file's hash)."""
        return self.problem.embedded

    @classmethod
    def from_dataset(cls, dataset: xr.Dataset) -> SweepResult:
        """Rebuild a saved sweep: its data, its spec and vehicle (and so its problem) and its
        errors. The vehicle is the one stored in the file (a file saved before it was stored:
        the one the spec names); a warning says if the vehicle file now differs."""
        from drivetrain.errors import ResultFileError
        from drivetrain.results import split_state
        from drivetrain.sweep.evaluate import Problem
        from drivetrain.sweep.spec import load_spec
        from drivetrain.vehicles.embedded import EmbeddedVehicle

        data, state = split_state(dataset)
        if "spec" not in state or "errors" not in state:
            raise ResultFileError("the saved SweepResult lacks its state", key="state_spec",
                                  expected="a JSON attribute")
        embedded = state.get("embedded_vehicle")
        if embedded is not None and not isinstance(embedded, EmbeddedVehicle):
            raise ResultFileError("not a stored vehicle", key="state_embedded_vehicle")
        if embedded is not None:
            embedded.checked()  # warns if the file now differs
        return cls(data, Problem(load_spec(state["spec"]), embedded), state["errors"])

    @classmethod
    def from_arrays(cls, problem: Problem, x: np.ndarray, values: dict[str, np.ndarray],
                    errors: dict[int, str]) -> SweepResult:
        import xarray as xr

        n = len(x)
        failed = np.zeros(n, dtype=bool)
        failed[list(errors)] = True
        data: dict[str, Any] = {
            "log_factor": (("sample", "parameter"), np.asarray(x),
                           {"units": "1", "long_name": "ln(p / p0)"}),
            "factor": (("sample", "parameter"), np.exp(np.asarray(x)),
                       {"units": "1", "long_name": "p / p0"}),
            "failed": ("sample", failed, {"long_name": "the sample failed (see .errors)"}),
        }
        for o in problem.outputs:
            data[o.name] = ("sample", np.asarray(values[o.name]),
                            {"units": o.units, "long_name": o.long_name})
        ds = xr.Dataset(data, coords={"sample": np.arange(n), "parameter": problem.labels},
                        attrs=_attrs(problem, len(errors)))
        return cls(ds, problem, errors)

    @classmethod
    def from_store(cls, problem: Problem, path: Any, errors: dict[int, str]) -> SweepResult:
        """The samples of a Zarr store, lazily (memory bounded for any number of samples)."""
        import xarray as xr

        stored = xr.open_zarr(path, consolidated=False)
        ds = stored.drop_vars(["done"]).assign(factor=np.exp(stored["log_factor"]))
        ds = ds.assign_coords(sample=np.arange(ds.sizes["sample"]),
                              parameter=[str(p) for p in stored["parameter"].values])
        ds.attrs = _attrs(problem, len(errors))
        return cls(ds, problem, errors)

    # -- statistics -------------------------------------------------------------------------
    @property
    def output_names(self) -> list[str]:
        return [o.name for o in self.problem.outputs]

    def values(self, name: str) -> np.ndarray:
        """The values of an output (loaded), NaN where the sample failed."""
        return np.asarray(self.dataset[name].values)

    def quantiles(self, name: str, qs: tuple[float, ...] = (0.05, 0.5, 0.95)) -> dict[str, float]:
        return quantiles(self.values(name), qs)

    def mean(self, name: str) -> float:
        v = self.values(name)
        v = v[np.isfinite(v)]
        return float(np.mean(v)) if len(v) else math.nan

    def share_outside(self, name: str, low: float, high: float) -> float:
        """Share of the samples (that succeeded) with the output outside ``[low, high]``."""
        return share_outside(self.values(name), low, high)

    def sobol(self, name: str, *, log: bool = False) -> dict[str, dict[str, Any]]:
        """First-order and total Sobol indices with bootstrap confidence (Saltelli design;
        with ``second_order`` in the design also ``S2``, ``S2_conf`` per pair); ``log``: of ``ln``
        of the output."""
        d = self.problem.spec.design
        if d.method != "saltelli":
            raise ValueError("Sobol indices need the saltelli design")
        y = self.values(name)
        return sobol_indices(self.problem.design.problem(self.problem.labels),
                             np.log(y) if log else y, conf_level=d.conf_level,
                             resamples=d.resamples, seed=self.problem.spec.seed,
                             second_order=d.second_order)

    def sobol_of_log(self, name: str) -> bool:
        """Whether the summary, the tables and the figure give the Sobol indices of ``ln`` of
        output ``name`` (every value positive: frequencies, amplitudes; the local prediction
        of eq. (19) is of ``ln f``) rather than of the output itself."""
        y = self.values(name)
        y = y[np.isfinite(y)]
        return bool(y.size) and bool(np.all(y > 0))

    def morris(self, name: str) -> dict[str, dict[str, float]]:
        """Morris elementary effects on the quantile scale (Morris design)."""
        d = self.problem.spec.design
        if d.method != "morris":
            raise ValueError("Morris screening needs the morris design")
        design = self.problem.design
        return morris_indices(design.problem(self.problem.labels), design.block(0, design.n_total),
                              self.values(name), levels=d.levels, conf_level=d.conf_level,
                              resamples=d.resamples, seed=self.problem.spec.seed)

    def local_prediction(self, name: str) -> dict[str, float] | None:
        """First-order indices of ``ln f`` predicted from phi/kappa (paper eq. (19)) for
        log-normal scatter of a modal output; ``None`` where it does not apply."""
        cases = {c.name: c for _, c in self.problem._modal}
        if name not in cases or any(s.dist != "lognormal" for s in self.problem.scatters):
            return None
        from drivetrain.modal import modal_analysis

        case = cases[name]
        modes = modal_analysis(self.problem.vehicle, case.gear)
        slopes = local_slopes(modes, [s.group for s in self.problem.scatters], case.index)
        shares = local_first_order(slopes, np.array([s.scale for s in self.problem.scatters]))
        return dict(zip(self.problem.labels, map(float, shares), strict=True))

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary: per output mean, quantiles (Hz outputs: ``mean_hz``,
        ``quantiles_hz``), share outside its band, Sobol indices (of ``ln`` of a positive
        output, ``sobol_of`` says which: :meth:`sobol_of_log`) or Morris indices."""
        outputs: dict[str, Any] = {}
        method = self.problem.spec.design.method
        for o in self.problem.outputs:
            suffix = "_hz" if o.units == "Hz" else ""
            entry: dict[str, Any] = {f"mean{suffix}": self.mean(o.name),
                                     f"quantiles{suffix}": self.quantiles(o.name)}
            if o.band is not None:
                entry["share_outside"] = self.share_outside(o.name, *o.band)
            if method == "saltelli":
                log = self.sobol_of_log(o.name)
                entry["sobol_of"] = f"ln {o.name}" if log else o.name
                entry["sobol"] = self.sobol(o.name, log=log)
            elif method == "morris":
                entry["morris"] = self.morris(o.name)
            outputs[o.name] = entry
        out: dict[str, Any] = {"outputs": outputs}
        failed = int(self.dataset.attrs.get("n_failed", 0))
        if failed:
            out["failed"] = failed
        return out

    def summary(self) -> list[str]:
        a = self.dataset.attrs
        lines = [f"{a['vehicle']}: {a['design']} design, {self.dataset.sizes['sample']} samples "
                 f"of {', '.join(self.problem.labels)}, {a['n_failed']} failed"]
        for o in self.problem.outputs:
            q = self.quantiles(o.name)
            lines.append(f"{o.name}: mean {self.mean(o.name):.4g} {o.units}, 5/50/95 % "
                         f"{q['0.05']:.4g} / {q['0.5']:.4g} / {q['0.95']:.4g}")
        return lines

    # -- plots ------------------------------------------------------------------------------
    def plot(self, name: str | None = None, kind: str = "histogram", ax: Any = None) -> Any:
        """``kind``: ``"histogram"`` of an output, ``"scatter"`` against the most influential
        parameters, ``"sobol"`` bars (S1, ST and the local prediction from phi/kappa)."""
        from drivetrain.plotting.style import figure_axes

        name = name or self.output_names[0]
        units = self.dataset[name].attrs.get("units", "")
        y = self.values(name)
        if kind == "histogram":
            fig, ax = figure_axes(ax)
            ax.hist(y[np.isfinite(y)], bins=60, color="C0")
            ax.set_xlabel(f"{name} [{units}]")
            ax.set_ylabel("samples")
            return fig
        if kind == "scatter":
            import matplotlib.pyplot as plt

            x = self.dataset["factor"].values
            ok = np.isfinite(y)
            corr = [abs(np.corrcoef(np.log(x[ok, g]), y[ok])[0, 1]) if np.std(x[ok, g]) > 0
                    else 0.0 for g in range(x.shape[1])]
            order = np.argsort(corr)[::-1][:3]
            fig, axes = plt.subplots(1, len(order), figsize=(4 * len(order), 3.2),
                                     squeeze=False)
            for a, g in zip(axes[0], order, strict=False):
                a.plot(x[ok, g], y[ok], ".", markersize=1.5, alpha=0.4)
                a.set_xlabel(f"{self.problem.labels[g]} factor")
                a.set_ylabel(f"{name} [{units}]")
            fig.tight_layout()
            return fig
        if kind == "sobol":
            from drivetrain.plotting.sensitivity import sobol_bars

            log = self.sobol_of_log(name)
            si = clipped_sobol(self.sobol(name, log=log))
            return sobol_bars(list(self.problem.labels), si, self.local_prediction(name),
                              of=f"ln {name}" if log else name, ax=ax)
        raise ValueError(f"unknown plot kind {kind!r}: histogram, scatter or sobol")
