"""On-disk cache of engine order spectra (netCDF, written atomically).

The key is a SHA-256 hash of the engine parameters (every field of the frozen parameter
dataclasses, arrays by their bytes), the pedal, the speed grid, the orders and the number of
cycles, and of the engine model's source (every ``drivetrain/engine/*.py``: an edit of the
model or its kernel gives new spectra, never the ones of the old code). The folder is
``$DRIVETRAIN_CACHE_DIR`` if set, else the user cache folder of ``platformdirs`` (if
installed), else ``~/.cache/drivetrain``; entries live in ``spectra/``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from collections.abc import Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["cache_dir", "cached_engine_coefficients", "engine_source_key", "parameter_hash"]

ENV = "DRIVETRAIN_CACHE_DIR"


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    if os.environ.get(ENV):
        return Path(os.environ[ENV])
    try:
        import platformdirs
    except ImportError:
        return Path.home() / ".cache" / "drivetrain"
    return Path(platformdirs.user_cache_dir("drivetrain"))


def _feed(h: Any, value: Any) -> None:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        h.update(f"<{type(value).__name__}>".encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _feed(h, getattr(value, f.name))
    elif isinstance(value, np.ndarray):
        h.update(f"array{value.dtype.str}{value.shape}".encode())
        h.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, dict):
        for k in sorted(value, key=str):
            h.update(str(k).encode())
            _feed(h, value[k])
    elif isinstance(value, list | tuple):
        h.update(f"seq{len(value)}".encode())
        for item in value:
            _feed(h, item)
    elif isinstance(value, float):
        h.update(value.hex().encode())
    else:
        h.update(repr(value).encode())


def parameter_hash(*values: Any) -> str:
    """Hex SHA-256 of ``values`` (dataclasses field by field, arrays by bytes, floats exact)."""
    h = hashlib.sha256()
    for value in values:
        _feed(h, value)
    return h.hexdigest()


@lru_cache(maxsize=1)
def engine_source_key() -> str:
    """Hex SHA-256 of the engine model's source files (``drivetrain/engine/*.py``, by name)."""
    h = hashlib.sha256()
    for path in sorted((Path(__file__).resolve().parent.parent / "engine").glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def cached_engine_coefficients(engine: Any, orders: Sequence[float], grid_rpm: np.ndarray,
                               pedal: float, cycles: int, *, use_cache: bool = True
                               ) -> np.ndarray:
    """Order coefficients of ``engine`` at every grid speed, shape ``(n_orders, n_grid)``.

    Reads the cache entry if present, otherwise runs :meth:`Engine.steady` at every speed and
    writes the entry atomically (netCDF).
    """
    import xarray as xr

    from drivetrain.response.excitation import order_coefficients

    key = parameter_hash(engine.parameters, tuple(float(o) for o in orders),
                         [float(r) for r in grid_rpm], float(pedal), int(cycles), "v2",
                         engine_source_key())
    path = cache_dir() / "spectra" / f"{key}.nc"
    if use_cache and path.is_file():
        with xr.open_dataset(path) as ds:
            return ds["real"].values + 1j * ds["imag"].values
    coef = np.empty((len(orders), len(grid_rpm)), dtype=complex)
    for j, rpm in enumerate(grid_rpm):
        run = engine.steady(speed=float(rpm) * math.pi / 30.0, pedal=float(pedal),  # rad/s
                            cycles=int(cycles))
        coef[:, j] = order_coefficients(run.crank_angle, run.torque, orders)
    if use_cache:
        from drivetrain.results import DatasetResult

        ds = xr.Dataset(
            {"real": (("order", "rpm"), coef.real, {"units": "N*m"}),
             "imag": (("order", "rpm"), coef.imag, {"units": "N*m"})},
            coords={"order": list(orders), "rpm": np.asarray(grid_rpm, dtype=float)},
            attrs={"engine": str(engine.name), "pedal": float(pedal), "cycles": int(cycles),
                   "key": key, "convention": "T(theta) = T0 + sum Re(F_k exp(i k theta))"})
        try:
            DatasetResult(ds).to_netcdf(path)
        except OSError:
            pass  # a read-only cache folder only costs the next call a re-run
    return coef


