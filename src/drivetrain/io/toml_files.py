"""Parameter files shared by vehicles and engines: reading TOML text, pydantic quantity fields,
validation errors in one :class:`~drivetrain.errors.ParameterError` style, and a registry of
built-in files (a package data folder plus an entry-point group).

Every refusal names the file, the dotted key, the value as written, the expected unit and the
reason, e.g. ``engine.toml: key 'geometry.bore' = '84 kg': wrong dimension: 'kg' cannot be
converted to 'm' (expected m)``. A binary or non-UTF-8 file is refused in one line.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Mapping
from importlib import metadata, resources
from pathlib import Path
from typing import Annotated, Any

from drivetrain.errors import ParameterError

__all__ = ["Registry", "bounded", "bounded_converter", "checked_section", "converter",
           "list_converter", "quantity", "quantity_list", "read_toml", "translate"]


# ------------------------------------------------------------------------------------------------
# reading
# ------------------------------------------------------------------------------------------------


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The parsed TOML table of the ``what`` file (``"vehicle"``, ``"engine"``) at ``path``.

    Raises
    ------
    ParameterError
        For a folder, an unreadable file, a binary or non-UTF-8 file, or a TOML syntax error.
    """
    a_what = f"{'an' if what[:1] in 'aeiou' else 'a'} {what}"
    try:
        raw = path.read_bytes()
    except IsADirectoryError:
        raise ParameterError(f"is a folder, not {a_what} file", source=path) from None
    except OSError as exc:
        raise ParameterError(f"cannot read the file: {exc.strerror}", source=path) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"not a UTF-8 text file (byte 0x{raw[exc.start]:02x} at offset {exc.start}): "
            f"{a_what} file is TOML text; is this a binary file or another encoding?",
            source=path) from None
    if "\x00" in text:
        raise ParameterError(f"not a text file (it contains NUL bytes): {a_what} file is TOML "
                             "text", source=path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"not valid TOML: {exc}", source=path) from None


# ------------------------------------------------------------------------------------------------
# pydantic field types
# ------------------------------------------------------------------------------------------------


def _convert(unit: str, positive: bool, nonnegative: bool) -> Callable[[object], float]:
    from drivetrain.units import parse_quantity

    def convert(value: object) -> float:
        # ParameterError is a ValueError, so pydantic reports it with its location.
        return parse_quantity(value, unit, positive=positive, nonnegative=nonnegative)

    return convert


def converter(unit: str, *, positive: bool = False,
              nonnegative: bool = False) -> Callable[[object], float]:
    """A pydantic ``BeforeValidator`` function: a string with a unit (a plain number if ``unit``
    is ``""``) converted to a float in the SI unit ``unit`` by
    :func:`drivetrain.units.parse_quantity`. Use it as
    ``Annotated[float, BeforeValidator(converter("m", positive=True))]``."""
    return _convert(unit, positive, nonnegative)


def _check_bounds(magnitude: float, value: object, unit: str, low: float | None,
                  high: float | None) -> None:
    if (low is None or magnitude >= low) and (high is None or magnitude <= high):
        return
    text = f"{'-inf' if low is None else f'{low:g}'} .. {'inf' if high is None else f'{high:g}'}"
    unit_text = f" {unit}" if unit else ""
    raise ParameterError(f"outside the physical range {text}{unit_text}", value=value,
                         expected=f"{unit or 'a number'} within {text}")


def bounded_converter(unit: str, low: float | None = None, high: float | None = None, *,
                      positive: bool = False,
                      nonnegative: bool = False) -> Callable[[object], float]:
    """:func:`converter` whose result must also lie in ``[low, high]`` (in ``unit``; None:
    open)."""
    convert = _convert(unit, positive, nonnegative)

    def check(value: object) -> float:
        magnitude = convert(value)
        _check_bounds(magnitude, value, unit, low, high)
        return magnitude

    return check


def list_converter(unit: str, *, positive: bool = False, nonnegative: bool = False,
                   increasing: bool = False, high: float | None = None,
                   min_length: int = 2) -> Callable[[object], tuple[float, ...]]:
    """A ``BeforeValidator`` function for a list of at least ``min_length`` quantities (a tuple
    of floats in ``unit``), optionally strictly increasing and at most ``high``."""
    convert = _convert(unit, positive, nonnegative)
    expected = unit or "numbers"

    def check(value: object) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) < min_length:
            raise ParameterError(f"must be a list of at least {min_length} entries",
                                 value=value, expected=f"a list of {expected}")
        out = []
        for i, entry in enumerate(value):
            try:
                magnitude = convert(entry)
                _check_bounds(magnitude, entry, unit, None, high)
            except ParameterError as exc:
                raise ParameterError(f"entry {i} ({entry!r}): {exc.reason}", value=value,
                                     expected=exc.expected) from None
            out.append(magnitude)
        if increasing and any(b <= a for a, b in zip(out, out[1:], strict=False)):
            raise ParameterError("must increase strictly", value=value,
                                 expected=f"increasing {expected}")
        return tuple(out)

    return check


def quantity(unit: str, *, positive: bool = False, nonnegative: bool = False) -> Any:
    """``Annotated[float, BeforeValidator(converter(...))]`` built at run time (typed code
    writes the alias out with :func:`converter` so that a type checker sees ``float``)."""
    from pydantic import BeforeValidator

    return Annotated[float, BeforeValidator(converter(unit, positive=positive,
                                                      nonnegative=nonnegative))]


def bounded(unit: str, low: float | None = None, high: float | None = None, *,
            positive: bool = False, nonnegative: bool = False) -> Any:
    """:func:`quantity` that must also lie in ``[low, high]`` (see :func:`bounded_converter`)."""
    from pydantic import BeforeValidator

    return Annotated[float, BeforeValidator(bounded_converter(
        unit, low, high, positive=positive, nonnegative=nonnegative))]


def quantity_list(unit: str, *, positive: bool = False, nonnegative: bool = False,
                  increasing: bool = False, high: float | None = None,
                  min_length: int = 2) -> Any:
    """A list of quantities as a pydantic type (see :func:`list_converter`)."""
    from pydantic import BeforeValidator

    return Annotated[tuple[float, ...], BeforeValidator(list_converter(
        unit, positive=positive, nonnegative=nonnegative, increasing=increasing, high=high,
        min_length=min_length))]


def checked_section(section: object, name: str, known: tuple[str, ...],
                    required: tuple[str, ...], source: Path | str | None) -> Mapping[str, Any]:
    """``section`` (the TOML table ``[name]``) after the checks every hand-parsed section needs:
    a table, no unknown key (the known ones listed), every required key present.

    Raises
    ------
    ParameterError
        Naming the file, the dotted key and the reason.
    """
    if not isinstance(section, Mapping):
        raise ParameterError("must be a table", source=source, key=name, value=section)
    unknown = sorted(set(section) - set(known))
    if unknown:
        raise ParameterError(f"unknown key; known: {', '.join(known)}", source=source,
                             key=f"{name}.{unknown[0]}", value=section[unknown[0]])
    for key in required:
        if key not in section:
            raise ParameterError(f"is required in [{name}]", source=source, key=f"{name}.{key}")
    return section


# ------------------------------------------------------------------------------------------------
# validation errors
# ------------------------------------------------------------------------------------------------


def _location(loc: tuple[Any, ...]) -> str:
    # pydantic adds the branch of a union ("float", "list[float]", "ModificationEntry") to loc
    parts = [str(p) for p in loc if not (isinstance(p, str) and ("[" in p or p[:1].isupper()))]
    return ".".join(parts)


def translate(error: Any, source: Path | str | None) -> ParameterError:
    """The first error of a pydantic ``ValidationError`` as a :class:`ParameterError` (file,
    dotted key, value as written, expected unit, reason; ``[and N more errors]``)."""
    # a misspelt key shows up as "unknown" and as "missing": report the unknown one first
    errors = sorted(error.errors(), key=lambda e: e["type"] != "extra_forbidden")
    first = errors[0]
    key = _location(first["loc"])
    more = error.error_count() - 1
    suffix = f" [and {more} more error{'s' if more > 1 else ''}]" if more else ""
    kind = first["type"]
    if kind == "extra_forbidden":
        return ParameterError(f"unknown key (check the spelling){suffix}", source=source, key=key,
                              value=first.get("input"))
    if kind == "missing":
        return ParameterError(f"missing key{suffix}", source=source, key=key)
    cause = (first.get("ctx") or {}).get("error")
    if isinstance(cause, ParameterError):
        return ParameterError(cause.reason + suffix, source=source, key=key, value=first["input"],
                              expected=cause.expected)
    message = first["msg"].removeprefix("Value error, ")
    return ParameterError(message + suffix, source=source, key=key, value=first.get("input"))


# ------------------------------------------------------------------------------------------------
# registry of built-in files
# ------------------------------------------------------------------------------------------------


class Registry:
    """Built-in parameter files by name: ``<package>/data/<name>.toml`` plus the entry points of
    ``group`` (each resolves to the path of a TOML file), as PyBaMM does for its parameter sets.

    ``derived`` names sets built in code (listed and looked up like files, resolved by the
    caller). The entry points are scanned once, and only when a name is not in the data folder
    (the scan costs ~40 ms).
    """

    def __init__(self, what: str, package: str, group: str, *,
                 derived: tuple[str, ...] = ()) -> None:
        self.what = what
        self.package = package
        self.group = group
        self.derived = derived
        self._data: dict[str, Path] | None = None
        self._all: dict[str, Path] | None = None

    def data_files(self) -> dict[str, Path]:
        """The package's own files by name."""
        if self._data is None:
            data = resources.files(self.package) / "data"
            self._data = {entry.name[: -len(".toml")]: Path(str(entry))
                          for entry in sorted(data.iterdir(), key=lambda e: e.name)
                          if entry.name.endswith(".toml")}
        return self._data

    def files(self) -> dict[str, Path]:
        """The package's files and those of the entry points (the package's win a clash)."""
        if self._all is None:
            files = dict(self.data_files())
            for ep in sorted(metadata.entry_points(group=self.group), key=lambda e: e.name):
                files.setdefault(ep.name, Path(str(ep.load())))
            self._all = files
        return self._all

    def names(self) -> tuple[str, ...]:
        """The package's names in data-folder order, the derived ones, then the entry points'."""
        own = [*self.data_files(), *self.derived]
        return (*own, *sorted(set(self.files()) - set(own)))

    def resolve(self, name_or_path: str | Path) -> str | Path:
        """A built-in name (returned as ``str``: a derived name, or a key of :meth:`files`) or
        the path of an existing file.

        Raises
        ------
        ParameterError
            ``unknown <what> 'x'; known: a, b`` for a name that is neither built in nor a file.
        """
        text = str(name_or_path)
        if isinstance(name_or_path, str) and text in self.derived:
            return text
        if text in self.data_files():
            return text
        path = Path(name_or_path)
        if path.exists():
            return path
        if text in self.files():
            return text
        known = ", ".join(self.names())
        if text.endswith(".toml") or "/" in text or "\\" in text:
            raise ParameterError(f"no such file or built-in {self.what} (built-in: {known})",
                                 source=path)
        raise ParameterError(f"unknown {self.what} '{text}'; known: {known}",
                             expected=f"a built-in {self.what} or the path of a TOML file")
