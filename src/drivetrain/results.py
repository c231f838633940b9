"""Base class of result objects.

Every analysis returns a result object that holds its data as an :class:`xarray.Dataset` (units in
the variables' ``units`` attribute, SI throughout), plots itself with ``.plot()`` (returning a
matplotlib figure, never calling ``show``), converts to a :class:`pandas.DataFrame` and saves to
netCDF atomically.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # xarray is heavy: imported by the analyses that build datasets
    import xarray as xr


class DatasetResult:
    """A result backed by an :class:`xarray.Dataset`.

    Subclasses set the dataset in ``__init__`` (``self.dataset``) and override :meth:`plot` and,
    where useful, :meth:`summary` (the lines of ``repr``).
    """

    dataset: xr.Dataset

    def __init__(self, dataset: xr.Dataset) -> None:
        self.dataset = dataset

    # -- access ---------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> xr.DataArray:
        return self.dataset[name]

    @property
    def variables(self) -> list[str]:
        """Names of the data variables."""
        return [str(name) for name in self.dataset.data_vars]

    # -- conversion -----------------------------------------------------------------------------
    def to_xarray(self) -> xr.Dataset:
        """The underlying dataset (not a copy)."""
        return self.dataset

    def to_dataframe(self, *names: str) -> Any:
        """A :class:`pandas.DataFrame` of the chosen (default: all) variables."""
        data = self.dataset[list(names)] if names else self.dataset
        return data.to_dataframe()

    def to_netcdf(self, path: str | Path) -> Path:
        """Save to netCDF atomically: a temporary sibling, then :func:`os.replace`."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        try:
            self.dataset.to_netcdf(tmp)
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(tmp, 0o666 & ~mask)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    # -- presentation ---------------------------------------------------------------------------
    def summary(self) -> list[str]:
        """Lines shown by ``repr``; subclasses add the figures that matter."""
        dims = ", ".join(f"{k}: {v}" for k, v in self.dataset.sizes.items())
        return [f"dims ({dims})", f"variables: {', '.join(self.variables)}"]

    def __repr__(self) -> str:
        lines = self.summary()
        body = "\n".join(f"  {line}" for line in lines)
        return f"<{type(self).__name__}\n{body}>"

    def plot(self, *args: Any, **kwargs: Any) -> Any:  # pragma: no cover - overridden
        raise NotImplementedError(f"{type(self).__name__} has no default plot")
