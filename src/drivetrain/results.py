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

Result files are data. A tagged object is decoded only if its tag is one of the codec's data tags
or the name of a type registered with :func:`drivetrain.stored.stored_type` (the package's own
dataclasses and element types, registered where they are defined), and ``result_class`` only if it
names a registered result class. Nothing the file names is imported, looked up by attribute or
called: an unknown name is a :class:`~drivetrain.errors.ResultFileError` naming the file and the
tag.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import tempfile
from collections.abc import Callable
from pathlib import Path, PurePath
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from drivetrain.errors import ParameterError, ResultFileError
from drivetrain.stored import import_defining_module, lookup, registered, type_name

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
                raise ResultFileError(f"the saved {cls.__name__} lacks its state",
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
    return type_name(cls)


def result_class(key: str, source: str | Path | None = None) -> type[DatasetResult]:
    """The registered result class named ``module:QualName``.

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
    ResultFileError
        If ``key`` names no registered result class. Only a module of the package's static list
        (:data:`drivetrain.stored.MODULES`) is ever imported, never one the file names.
    """
    if key not in _REGISTRY:
        try:
            import_defining_module(key)
        except ImportError as err:  # e.g. an optional dependency of that part of the package
            raise ResultFileError(f"the result class cannot be loaded here ({err})",
                                  source=source, key=CLASS_ATTR, value=key, tag=key) from None
    if key not in _REGISTRY:
        raise ResultFileError("not a drivetrain result class", source=source, key=CLASS_ATTR,
                              value=key, tag=key,
                              expected="a registered result class, e.g. "
                                       "'drivetrain.modal.analysis:ModalResult'")
    return _REGISTRY[key]


def load_result(path: str | Path) -> DatasetResult:
    """Read a result saved with :meth:`DatasetResult.to_netcdf` back to an object of its class.

    The file is data: only the codec's data tags, the registered types
    (:mod:`drivetrain.stored`) and the registered result classes are decoded; nothing the file
    names is imported or called.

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
        If the file is missing or not netCDF.
    ResultFileError
        If it is not a saved drivetrain result, names a class or type a result file may not
        contain, or lacks what its result class holds (a :class:`ParameterError`).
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
    key = ds.attrs.get(CLASS_ATTR)
    if not isinstance(key, str):
        raise ResultFileError("the file is not a saved drivetrain result", source=path,
                              key=CLASS_ATTR, expected="the attribute naming the result class")
    cls = result_class(key, path)
    ds = _decode_attrs(ds, path)
    for var in ds.variables.values():
        var.encoding = {}
    return _rebuilt(cls, ds, path, key)


def _rebuilt(cls: type[DatasetResult], ds: xr.Dataset, path: Path, key: str) -> DatasetResult:
    """``cls.from_dataset(ds)`` and its :meth:`~DatasetResult.summary` (which reads the
    variables and attributes the class needs), any failure as one :class:`ResultFileError`."""
    try:
        result = cls.from_dataset(ds)
        result.summary()
    except ResultFileError as err:
        raise err.located(path) from None
    except ParameterError as err:  # e.g. a stored spec that no longer validates
        raise ResultFileError(err.reason, source=path, key=err.key, value=err.value,
                              expected=err.expected) from None
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
        raise ResultFileError(
            f"the file does not hold a complete {cls.__name__}: it lacks {_missing(err)}"
            if isinstance(err, KeyError) else
            f"the file does not hold a valid {cls.__name__} ({_one_line(err)})",
            source=path, key=CLASS_ATTR, value=key,
            expected=f"the variables, attributes and state a saved {cls.__name__} holds",
        ) from None
    return result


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
            try:
                state[key[len(STATE_PREFIX):]] = decode_state(value)
            except ResultFileError as err:
                raise ResultFileError(err.reason, key=key, value=err.value,
                                      expected=err.expected, tag=err.tag) from None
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


def _decoded(attrs: dict[Any, Any], source: Path | None = None,
             prefix: str = "") -> dict[Any, Any]:
    if JSON_ATTRS not in attrs:
        return dict(attrs)
    coded = _decoded_value(attrs[JSON_ATTRS], source, prefix + JSON_ATTRS)
    if not isinstance(coded, list) or not all(isinstance(k, str) for k in coded):
        raise ResultFileError("not a list of attribute names", source=source,
                              key=prefix + JSON_ATTRS)
    return {k: _decoded_value(v, source, prefix + k) if k in coded else v
            for k, v in attrs.items() if k != JSON_ATTRS}


def _decoded_value(text: Any, source: Path | None, key: str) -> Any:
    try:
        return decode_state(text)
    except ResultFileError as err:
        raise ResultFileError(err.reason, source=source, key=key, value=err.value,
                              expected=err.expected, tag=err.tag) from None


def _decode_attrs(ds: xr.Dataset, source: Path | None = None) -> xr.Dataset:
    ds.attrs = _decoded(ds.attrs, source)
    for name, var in ds.variables.items():
        var.attrs = _decoded(var.attrs, source, f"{name}.")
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

    Raises
    ------
    ResultFileError
        For malformed JSON, an unknown tag or a name that is not a registered type; nothing
        the text names is imported or called.
    """
    if not isinstance(text, str):
        raise _bad(f"a JSON attribute holds {type(text).__name__}, not text")
    try:
        return _from_json(json.loads(text))
    except ResultFileError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, ArithmeticError,
            RecursionError) as err:
        raise _bad(f"malformed stored value ({_one_line(err)})") from None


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
    entry = registered(type(value))
    if entry is not None and entry.args is not None:
        return {"__object__": entry.name, "args": _to_json(entry.args(value))}
    if entry is not None:
        fields = {f.name: _to_json(getattr(value, f.name))
                  for f in dataclasses.fields(value) if f.init}
        return {"__dataclass__": entry.name, "fields": fields}
    if isinstance(value, DatasetResult):
        ds = value.stored_dataset()
        return {"__result__": class_key(type(value)),
                "dataset": _to_json(ds.to_dict(data="array", encoding=False))}
    raise TypeError(f"cannot store {class_key(type(value))} in a result file: not a registered "
                    "type (see drivetrain.stored.stored_type)")


# -- decoding: data only ---------------------------------------------------------------------------
_ARRAY_KINDS = "biufcUSMmO"
"""numpy dtype kinds a stored array may have (objects: of decoded values; no raw void records)."""


def _bad(reason: str, tag: str | None = None) -> ResultFileError:
    return ResultFileError(reason, tag=tag, expected="data written by drivetrain; result files "
                           "are data, nothing they name is imported or run")


def _entry(value: dict[str, Any], name: str, kind: type | tuple[type, ...]) -> Any:
    item = value.get(name)
    if not isinstance(item, kind):
        raise _bad(f"a tagged object lacks its '{name}' entry")
    return item


def _dtype(value: dict[str, Any]) -> np.dtype[Any]:
    try:
        dtype = np.dtype(_entry(value, "dtype", str))
    except TypeError:
        raise _bad(f"unknown array type {value['dtype']!r}") from None
    if dtype.kind not in _ARRAY_KINDS:
        raise _bad(f"arrays of type {dtype.str!r} are not stored in result files")
    return dtype


def _array(value: dict[str, Any]) -> np.ndarray:
    data = np.array(_from_json(value["__ndarray__"]), dtype=_dtype(value))
    return data.reshape([int(n) for n in _entry(value, "shape", list)])


def _complex_array(value: dict[str, Any]) -> np.ndarray:
    real, imag = (np.asarray(_from_json(v), dtype=float)
                  for v in _entry(value, "__complex_ndarray__", list))
    return (real + 1j * imag).astype(_dtype(value))


def _network(value: dict[str, Any]) -> Any:
    from drivetrain.network import Network

    return Network([_from_json(e) for e in _entry(value, "__network__", list)])


def _nested_result(value: dict[str, Any]) -> DatasetResult:
    import xarray as xr

    cls = result_class(_entry(value, "__result__", str))
    ds = xr.Dataset.from_dict(_from_json(_entry(value, "dataset", dict)))
    return cls.from_dataset(ds)


def _registered(value: dict[str, Any], tag: str, entry_name: str) -> Any:
    name = _entry(value, tag, str)
    entry = lookup(name)
    if entry is None or (entry.args is None) != (tag == "__dataclass__"):
        raise _bad(f"{tag} names {name!r}, which is not a type a result file may contain",
                   tag=name)
    args = _entry(value, entry_name, dict)
    kwargs = {str(k): _from_json(v) for k, v in args.items()}
    try:
        return entry.cls(**kwargs)  # the registered class, nothing else, with decoded data
    except (TypeError, ValueError, KeyError, IndexError, AttributeError, ArithmeticError) as err:
        if isinstance(err, ResultFileError):
            raise
        raise _bad(f"cannot rebuild {name} from the stored values ({_one_line(err)})",
                   tag=name) from None


_DECODERS: dict[str, Callable[[dict[str, Any]], Any]] = {
    "__float__": lambda v: float(_entry(v, "__float__", str)),
    "__complex__": lambda v: complex(*(float(_from_json(x))
                                       for x in _entry(v, "__complex__", list))),
    "__complex_ndarray__": _complex_array,
    "__tuple__": lambda v: tuple(_from_json(x) for x in _entry(v, "__tuple__", list)),
    "__ndarray__": _array,
    "__proxy__": lambda v: MappingProxyType(_from_json(_entry(v, "__proxy__", dict))),
    "__items__": lambda v: {_from_json(k): _from_json(x)
                            for k, x in _entry(v, "__items__", list)},
    "__path__": lambda v: Path(_entry(v, "__path__", str)),
    "__network__": _network,
    "__result__": _nested_result,
    "__object__": lambda v: _registered(v, "__object__", "args"),
    "__dataclass__": lambda v: _registered(v, "__dataclass__", "fields"),
}
"""Decoder of each tag: data types of the codec, and registered types by name only."""


def _from_json(value: Any) -> Any:
    if isinstance(value, list):
        return [_from_json(v) for v in value]
    if not isinstance(value, dict):
        return value
    tags = [k for k in value if k.startswith("__")]
    if not tags:
        return {k: _from_json(v) for k, v in value.items()}
    if len(tags) != 1 or tags[0] not in _DECODERS:
        raise _bad(f"unknown tag {', '.join(map(repr, tags))}", tag=tags[0])
    return _DECODERS[tags[0]](value)


def _missing(err: KeyError) -> str:
    """The name a ``KeyError`` is about, quoted (xarray's ``No variable named 'x'. ...``: x)."""
    text = _one_line(err)
    found = re.match(r"No variable named '([^']*)'", text)
    return repr(found.group(1) if found else text)


def _one_line(err: BaseException) -> str:
    text = err.args[0] if isinstance(err, KeyError) and err.args else str(err)
    return " ".join(str(text).split()) or type(err).__name__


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
