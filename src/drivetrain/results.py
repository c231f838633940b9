"""Base class of result objects, and their round trip through netCDF.

Every analysis returns a result object that holds its data as an :class:`xarray.Dataset` (units in
the variables' ``units`` attribute, SI throughout), plots itself with ``.plot()`` (returning a
matplotlib figure, never calling ``show``), converts to a :class:`pandas.DataFrame`, to a
JSON-ready ``dict`` and saves to netCDF atomically. :func:`load_result` reads any saved result
back to an equal object of the same class.

The file holds everything: the class (attribute ``result_class``, ``module:QualName``), the data,
and the state a class keeps beside its dataset (its ``_state_attrs``, e.g. the levers of a measure
ranking or the network of a modal result), as deterministic JSON strings in attributes
``state_<name>``. Attribute values netCDF cannot hold (``None``, bools, dicts, tuples, lists of
strings, ...) are written as JSON strings too and listed in ``json_attrs``; they are decoded on
load. The JSON keeps Python types that JSON alone would lose (tuples, dataclasses, int dict keys,
numpy arrays, networks, nested results) as tagged objects, so that the round trip is exact.
"""

from __future__ import annotations

import dataclasses
import importlib
import json
import math
import os
import tempfile
from pathlib import Path, PurePath
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:  # xarray is heavy: imported by the analyses that build datasets
    import xarray as xr

__all__ = ["DatasetResult", "decode_state", "encode_state", "json_ready", "load_result"]

CLASS_ATTR = "result_class"
"""Dataset attribute naming the result class, ``module:QualName``."""
JSON_ATTRS = "json_attrs"
"""Dataset / variable attribute listing the attributes stored as JSON strings."""
STATE_PREFIX = "state_"

_REGISTRY: dict[str, type[DatasetResult]] = {}


class DatasetResult:
    """A result backed by an :class:`xarray.Dataset`.

    Subclasses set the dataset in ``__init__`` (``self.dataset``) and override :meth:`plot` and,
    where useful, :meth:`summary` (the lines of ``repr``) and :meth:`to_dict`. State kept beside
    the dataset is named in ``_state_attrs``; it is saved with the dataset and restored by
    :meth:`from_dataset`, which subclasses whose state is rebuilt otherwise override.

    Two results are equal when they are of the same class and their datasets, together with that
    state, are identical (:meth:`xarray.Dataset.identical`).
    """

    dataset: xr.Dataset
    _state_attrs: ClassVar[tuple[str, ...]] = ()

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _REGISTRY[class_key(cls)] = cls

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

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready ``dict``: the attributes, coordinates and variables (values as lists,
        with dimensions and units). Subclasses give the summary their command prints."""
        ds = self.dataset

        def column(var: Any) -> dict[str, Any]:
            out: dict[str, Any] = {"dims": [str(d) for d in var.dims],
                                   "data": json_ready(var.values.tolist())}
            if "units" in var.attrs:
                out["units"] = str(var.attrs["units"])
            return out

        return {
            "result": type(self).__name__,
            "attrs": {str(k): json_ready(v) for k, v in ds.attrs.items()},
            "coords": {str(k): column(v) for k, v in ds.coords.items()},
            "variables": {str(k): column(v) for k, v in ds.data_vars.items()},
        }

    def stored_dataset(self) -> xr.Dataset:
        """The dataset as saved: the data, the class name and the encoded state (a shallow copy;
        the values are shared with :attr:`dataset`)."""
        ds = self.dataset.copy(deep=False)
        ds.attrs = {**ds.attrs, CLASS_ATTR: class_key(type(self))}
        for name in self._state_attrs:
            ds.attrs[STATE_PREFIX + name.lstrip("_")] = encode_state(getattr(self, name))
        return ds

    def to_netcdf(self, path: str | Path) -> Path:
        """Save to netCDF atomically: a temporary sibling, then :func:`os.replace`.

        :func:`load_result` reads the file back to an equal object.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        ds = _encode_attrs(self.stored_dataset())
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        try:
            ds.to_netcdf(tmp, engine="netcdf4")
            mask = os.umask(0)
            os.umask(mask)
            os.chmod(tmp, 0o666 & ~mask)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    @classmethod
    def from_dataset(cls, dataset: xr.Dataset) -> DatasetResult:
        """Rebuild a result from its saved dataset.

        Parameters
        ----------
        dataset
            As returned by :meth:`stored_dataset` (or read by :func:`load_result`).

        Returns
        -------
        DatasetResult
            An object of this class equal to the saved one.
        """
        data, state = split_state(dataset)
        obj = cls.__new__(cls)
        obj.dataset = data
        for name in cls._state_attrs:
            key = name.lstrip("_")
            if key not in state:
                raise ParameterError(f"the saved {cls.__name__} lacks its state",
                                     key=STATE_PREFIX + key, expected="a JSON attribute")
            setattr(obj, name, state[key])
        return obj

    # -- comparison -----------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, DatasetResult)
        return bool(self.stored_dataset().identical(other.stored_dataset()))

    __hash__ = None  # type: ignore[assignment]  # equal by value, and mutable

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


def class_key(cls: type) -> str:
    """``module:QualName`` of a class (the value of the ``result_class`` attribute).

    Parameters
    ----------
    cls
        A result class (or any class the state codec names).

    Returns
    -------
    str
        E.g. ``"drivetrain.modal.analysis:ModalResult"``.
    """
    return f"{cls.__module__}:{cls.__qualname__}"


def result_class(key: str, source: str | Path | None = None) -> type[DatasetResult]:
    """The result class named ``module:QualName``, importing its module.

    Parameters
    ----------
    key
        The value of the ``result_class`` attribute.
    source
        The file it came from (for the error message).

    Returns
    -------
    type[DatasetResult]
        The registered class.

    Raises
    ------
    ParameterError
        If ``key`` names no result class of ``drivetrain`` (other modules are never imported).
    """
    if key in _REGISTRY:
        return _REGISTRY[key]
    module, _, name = key.partition(":")
    if not name or not (module == "drivetrain" or module.startswith("drivetrain.")):
        raise ParameterError("not a drivetrain result class", source=source, key=CLASS_ATTR,
                             value=key, expected="'drivetrain.<module>:<Class>'")
    try:
        importlib.import_module(module)
    except ImportError as err:
        raise ParameterError(f"the module of the result class cannot be imported ({err})",
                             source=source, key=CLASS_ATTR, value=key) from None
    if key not in _REGISTRY:
        raise ParameterError("no such result class", source=source, key=CLASS_ATTR, value=key,
                             expected="a subclass of drivetrain.results.DatasetResult")
    return _REGISTRY[key]


def load_result(path: str | Path) -> DatasetResult:
    """Read a result saved with :meth:`DatasetResult.to_netcdf` back to an object of its class.

    Parameters
    ----------
    path
        The netCDF file.

    Returns
    -------
    DatasetResult
        Equal to the saved object: same class, identical dataset and state, same ``plot()``.

    Raises
    ------
    ParameterError
        If the file is missing, not netCDF, or not a saved drivetrain result.
    """
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise ParameterError("no such file", source=path, expected="a netCDF file of a result")
    try:
        with xr.open_dataset(path, engine="netcdf4") as handle:
            ds = handle.load()
    except (OSError, ValueError) as err:
        raise ParameterError(f"cannot read it as netCDF ({err})", source=path,
                             expected="a netCDF file written by drivetrain") from None
    ds = _decode_attrs(ds)
    for var in ds.variables.values():
        var.encoding = {}
    key = ds.attrs.get(CLASS_ATTR)
    if not isinstance(key, str):
        raise ParameterError("the file is not a saved drivetrain result", source=path,
                             key=CLASS_ATTR, expected="the attribute naming the result class")
    return result_class(key, path).from_dataset(ds)


def split_state(dataset: xr.Dataset) -> tuple[xr.Dataset, dict[str, Any]]:
    """Separate a saved dataset into its data and its state.

    Parameters
    ----------
    dataset
        A dataset as written by :meth:`DatasetResult.to_netcdf` (attributes decoded).

    Returns
    -------
    tuple[xarray.Dataset, dict]
        The dataset without the ``result_class`` and ``state_*`` attributes (a shallow copy),
        and the decoded state by name (``state_network`` -> ``"network"``).
    """
    data = dataset.copy(deep=False)
    state = {}
    attrs = {}
    for key, value in dataset.attrs.items():
        if key == CLASS_ATTR:
            continue
        if key.startswith(STATE_PREFIX):
            state[key[len(STATE_PREFIX):]] = decode_state(value)
        else:
            attrs[key] = value
    data.attrs = attrs
    return data, state


# -- attributes netCDF cannot hold ----------------------------------------------------------------
def _native(value: Any) -> bool:
    """Whether netCDF stores ``value`` as an attribute and gives it back equal."""
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, str | int | float | np.integer | np.floating):
        return True
    return False


def _encode_attrs(ds: xr.Dataset) -> xr.Dataset:
    ds.attrs = _encoded(ds.attrs)
    for name in list(ds.variables):
        var = ds[name].variable
        if any(not _native(v) for v in var.attrs.values()):
            var.attrs = _encoded(var.attrs)
    return ds


def _encoded(attrs: dict[Any, Any]) -> dict[Any, Any]:
    out = {}
    coded = []
    for key, value in attrs.items():
        if _native(value):
            out[key] = value
        else:
            out[key] = encode_state(value)
            coded.append(key)
    if coded:
        out[JSON_ATTRS] = json.dumps(coded)
    return out


def _decoded(attrs: dict[Any, Any]) -> dict[Any, Any]:
    if JSON_ATTRS not in attrs:
        return dict(attrs)
    coded = set(json.loads(attrs[JSON_ATTRS]))
    return {k: decode_state(v) if k in coded else v for k, v in attrs.items() if k != JSON_ATTRS}


def _decode_attrs(ds: xr.Dataset) -> xr.Dataset:
    ds.attrs = _decoded(ds.attrs)
    for var in ds.variables.values():
        var.attrs = _decoded(var.attrs)
    return ds


# -- deterministic JSON of Python state ------------------------------------------------------------
def encode_state(value: Any) -> str:
    """Encode Python state as deterministic JSON.

    Parameters
    ----------
    value
        None, bools, numbers (non-finite too), strings, lists, tuples, dicts (any hashable
        encodable keys), read-only mappings, paths, numpy arrays (complex too) and scalars,
        frozen dataclasses of :mod:`drivetrain`, networks, drivetrain models, engines and
        nested results.

    Returns
    -------
    str
        JSON that :func:`decode_state` turns back into an equal object of the same types; the
        same value always gives the same text (dict order is kept, floats are exact).

    Raises
    ------
    TypeError
        For a type it cannot store.
    """
    return json.dumps(_to_json(value), ensure_ascii=False, allow_nan=True,
                      separators=(",", ":"))


def decode_state(text: str) -> Any:
    """Decode the JSON of :func:`encode_state`.

    Parameters
    ----------
    text
        The JSON string.

    Returns
    -------
    object
        An object equal to the encoded one, of the same types.
    """
    return _from_json(json.loads(text))


def _to_json(value: Any) -> Any:  # noqa: PLR0911 - one branch per type
    from drivetrain.network import Network

    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int | float):
        return value if not isinstance(value, float) or math.isfinite(value) else {
            "__float__": repr(value)}
    if isinstance(value, np.generic):
        return _to_json(value.item())
    if isinstance(value, complex):
        return {"__complex__": [_to_json(value.real), _to_json(value.imag)]}
    if isinstance(value, np.ndarray) and np.iscomplexobj(value):
        return {"__complex_ndarray__": [_to_json(value.real), _to_json(value.imag)],
                "dtype": value.dtype.str}
    if isinstance(value, np.ndarray):
        return {"__ndarray__": _to_json(value.tolist()), "dtype": value.dtype.str,
                "shape": list(value.shape)}
    if isinstance(value, tuple):
        return {"__tuple__": [_to_json(v) for v in value]}
    if isinstance(value, list):
        return [_to_json(v) for v in value]
    if isinstance(value, MappingProxyType):
        return {"__proxy__": _to_json(dict(value))}
    if isinstance(value, dict):
        if all(isinstance(k, str) and not k.startswith("__") for k in value):
            return {k: _to_json(v) for k, v in value.items()}
        return {"__items__": [[_to_json(k), _to_json(v)] for k, v in value.items()]}
    if isinstance(value, PurePath):
        return {"__path__": str(value)}
    if isinstance(value, Network):
        return {"__network__": [_to_json(e) for e in value.elements]}
    key = class_key(type(value))
    if key in _OBJECT_ARGS:
        return {"__object__": key, "args": _to_json(_OBJECT_ARGS[key](value))}
    if isinstance(value, DatasetResult):
        ds = value.stored_dataset()
        return {"__result__": class_key(type(value)),
                "dataset": _to_json(ds.to_dict(data="array", encoding=False))}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: _to_json(getattr(value, f.name))
                  for f in dataclasses.fields(value) if f.init}
        return {"__dataclass__": class_key(type(value)), "fields": fields}
    raise TypeError(f"cannot store {type(value).__name__} in a result file")


def _model_args(model: Any) -> dict[str, Any]:
    return {"network": model.network, "torque_node": model.torque_node,
            "wheel_nodes": model.wheel_nodes, "tire": model.tire, "vehicle": model.vehicle,
            "wheel_radius": model.radius, "slip_speed_floor": model.floor, "attrs": model.attrs}


_OBJECT_ARGS = {
    # classes that are no dataclasses: the keyword arguments that rebuild an equal object
    "drivetrain.simulation.model:DrivetrainModel": _model_args,
    # the engine is rebuilt from its parameters (a non-default ``cell_length`` is not kept)
    "drivetrain.engine.model:Engine": lambda engine: {"parameters": engine.parameters},
}


def _import(key: str) -> Any:
    module, _, name = key.partition(":")
    if not (module == "drivetrain" or module.startswith("drivetrain.")):
        raise ParameterError("refusing to import a class outside drivetrain", key="state",
                             value=key)
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def _from_json(value: Any) -> Any:  # noqa: PLR0911 - one branch per tag
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    if not isinstance(value, dict):
        return value
    if "__float__" in value:
        return float(value["__float__"])
    if "__complex__" in value:
        return complex(*(_from_json(v) for v in value["__complex__"]))
    if "__complex_ndarray__" in value:
        real, imag = (_from_json(v) for v in value["__complex_ndarray__"])
        return (real + 1j * imag).astype(np.dtype(value["dtype"]))
    if "__tuple__" in value:
        return tuple(_from_json(v) for v in value["__tuple__"])
    if "__ndarray__" in value:
        data = np.array(_from_json(value["__ndarray__"]), dtype=np.dtype(value["dtype"]))
        return data.reshape(value["shape"])
    if "__proxy__" in value:
        return MappingProxyType(_from_json(value["__proxy__"]))
    if "__items__" in value:
        return {_from_json(k): _from_json(v) for k, v in value["__items__"]}
    if "__path__" in value:
        return Path(value["__path__"])
    if "__network__" in value:
        from drivetrain.network import Network

        return Network([_from_json(e) for e in value["__network__"]])
    if "__result__" in value:
        import xarray as xr

        ds = xr.Dataset.from_dict(_from_json(value["dataset"]))
        return result_class(value["__result__"]).from_dataset(ds)
    if "__object__" in value:
        return _import(value["__object__"])(**_from_json(value["args"]))
    if "__dataclass__" in value:
        cls = _import(value["__dataclass__"])
        return cls(**{k: _from_json(v) for k, v in value["fields"].items()})
    return {k: _from_json(v) for k, v in value.items()}


def json_ready(value: Any) -> Any:
    """Make a value JSON-ready.

    Parameters
    ----------
    value
        Numbers, strings, numpy scalars and arrays, lists, tuples, dicts, paths.

    Returns
    -------
    object
        The same data with numpy scalars as Python numbers, arrays and tuples as lists, dict
        keys as strings and paths as strings.
    """
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, dict | MappingProxyType):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, PurePath):
        return str(value)
    return value


_REGISTRY[class_key(DatasetResult)] = DatasetResult
