"""Measured channels from CSV files (with a time column) and MDF4 files (through asammdf).

CSV
    A header row names the columns; one column is the time (named ``time``, ``t``,
    ``timestamp``, ``time_s``, ``zeit``, or ``time_ms``/``t_ms`` for milliseconds, or given by
    ``time_column``). A unit may follow a column name in brackets, ``"torque [N*m]"`` or
    ``"a (m/s^2)"``, or stand in a second header line (``time;acc`` then ``s;g``). The
    separator is ``;``, tab or ``,`` (whichever the header uses); the decimal separator is a
    point; a file written with a decimal comma is refused with that reason (pass
    ``decimal=","``, on the command line ``--decimal ,``, to read such a file when its
    separator is ``;`` or tab). Lines starting with
    ``#`` are comments.
MDF4
    Every channel carries its own time base (ASAM MDF 4 time master channels are in seconds) and
    its unit; asammdf applies the channel's conversion to physical values.

Units are converted with pint (the package registry :data:`drivetrain.units.ureg`) by
:meth:`Channel.to`. Conventions of measurement headers that pint would read otherwise:
``g``/``G`` on an acceleration channel is the standard gravity ``g_n = 9.80665 m/s^2`` (CGPM
1901, ISO 80000-3), not the gram; ``Nm`` is the newton metre; ``-`` is dimensionless. A column
without a unit is taken to be in the expected SI unit, and the :attr:`Channel.notes` say so.

Every loader checks what a simulation needs: a time that exists, is finite and strictly
increasing, and finite samples; a violation raises :class:`~drivetrain.errors.ParameterError`
naming the file, the column or channel, the row and the reason.
"""

from __future__ import annotations

import io
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["Channel", "convert_values", "load_channel", "load_measurement"]

TIME_NAMES = ("time", "t", "timestamp", "timestamps", "time_s", "zeit")
# a time column whose name carries the unit: time_ms, t_ms, time_us
_TIME_WITH_UNIT = re.compile(r"^(?:time|t|timestamp|zeit)_(?P<unit>s|ms|us|ns|min|h)$",
                             re.IGNORECASE)
_UNIT = re.compile(r"^\s*(?P<name>.*?)\s*[\[(](?P<unit>[^\])]*)[\])]\s*$")
_DECIMAL_COMMA = re.compile(r"^\s*[+-]?\d*,\d+(?:[eE][+-]?\d+)?\s*$")
# unit spellings of measurement headers that pint reads as something else
_ALIASES = {"Nm": "N*m", "kNm": "kN*m", "-": "", "1": ""}
_GRAVITY = ("g", "G", "gn", "g_n", "g0")
STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity [m/s^2] (3rd CGPM 1901; ISO 80000-3)."""

_KINDS = {  # dimensionality -> what a reader calls it (for the error message)
    "[length] / [time] ** 2": "an acceleration",
    "[length] / [time]": "a speed",
    "[mass] * [length] ** 2 / [time] ** 2": "a torque or energy",
    "[mass] * [length] / [time] ** 2": "a force",
    "1 / [time]": "an angular speed or frequency",
    "1 / [time] ** 2": "an angular acceleration",
    "[time]": "a time",
    "[length]": "a length",
    "[mass]": "a mass",
    "dimensionless": "dimensionless (an angle, ratio or slip)",
}


@dataclass(frozen=True)
class Channel:
    """One measured signal: samples on their own time base [s].

    ``unit`` is the unit of ``values`` as stated by the file (``""`` if it states none);
    ``notes`` record the assumptions made on the way (a unit taken as SI, ``g`` read as the
    standard gravity).
    """

    name: str
    time: np.ndarray
    values: np.ndarray
    unit: str
    source: str
    notes: tuple[str, ...] = ()

    def resample(self, t: np.ndarray) -> np.ndarray:
        """Linear interpolation onto ``t``; NaN outside the measured time span."""
        t = np.asarray(t, dtype=float)
        out = np.interp(t, self.time, self.values)
        out[(t < self.time[0]) | (t > self.time[-1])] = np.nan
        return out

    def shifted(self, shift: float) -> Channel:
        """The same samples with ``shift`` [s] added to the time."""
        return replace(self, time=self.time + float(shift))

    def to(self, unit: str) -> Channel:
        """The channel converted to ``unit`` (see the module docstring for the conventions).

        Raises
        ------
        ParameterError
            If the stated unit is unknown or of another dimension, naming the file, the
            channel, the unit found and the unit expected.
        """
        values, note = convert_values(self.values, self.unit, unit, source=self.source,
                                      key=self.name)
        notes = self.notes + ((note,) if note else ())
        return replace(self, values=values, unit=unit, notes=notes)


def _split_unit(column: str) -> tuple[str, str]:
    match = _UNIT.match(column)
    if match:
        return match["name"], match["unit"].strip()
    return column.strip(), ""


def _kind(dimensionality: object) -> str:
    text = str(dimensionality)
    return _KINDS.get(text, text)


def convert_values(values: np.ndarray, unit: str, target: str, *, source: str, key: str
                   ) -> tuple[np.ndarray, str]:
    """``values`` stated in ``unit`` converted to ``target``, and a note on any assumption.

    An empty ``unit`` means the file states none: the values are taken to be in ``target``
    (the SI unit the caller expects) and the note says so.
    """
    values = np.asarray(values, dtype=float)
    unit = unit.strip()
    if not unit:
        return values, (f"'{key}' states no unit: taken as {target or 'dimensionless'} (SI)"
                        if target else "")
    from pint.errors import DimensionalityError, UndefinedUnitError

    from drivetrain.units import ureg

    expected = ureg.Quantity(1.0, target) if target else ureg.Quantity(1.0)
    note = ""
    spelled = _ALIASES.get(unit, unit)
    if unit in _GRAVITY and expected.check("[length] / [time] ** 2"):
        spelled = "standard_gravity"
        note = (f"'{key}' in '{unit}': read as the standard gravity, 1 {unit} = "
                f"{STANDARD_GRAVITY} m/s^2")
    try:
        quantity = ureg.Quantity(values, spelled) if spelled else ureg.Quantity(values)
    except (UndefinedUnitError, AttributeError, TypeError, ValueError, AssertionError) as exc:
        raise ParameterError(f"cannot convert the unit '{unit}': pint does not know it "
                             f"({exc.__class__.__name__})", source=source, key=key,
                             value=unit, expected=target or "dimensionless") from None
    except Exception as exc:  # noqa: BLE001 - pint's parser raises many types
        raise ParameterError(f"cannot convert the unit '{unit}': unreadable "
                             f"({exc.__class__.__name__})", source=source, key=key,
                             value=unit, expected=target or "dimensionless") from None
    try:
        converted = quantity.to(target) if target else quantity.to("dimensionless")
    except DimensionalityError:
        raise ParameterError(
            f"cannot convert the unit '{unit}' ({_kind(quantity.dimensionality)}) to "
            f"'{target or 'dimensionless'}' ({_kind(expected.dimensionality)})",
            source=source, key=key, value=unit, expected=target or "dimensionless") from None
    return np.asarray(converted.magnitude, dtype=float), note


def _check_time(t: np.ndarray, source: str, key: str) -> None:
    if t.size < 2:
        raise ParameterError("needs at least two samples", source=source, key=key,
                             value=int(t.size))
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ParameterError(f"time sample {int(bad[0])} is not finite", source=source,
                             key=f"{key}[{int(bad[0])}]", value=float(t[bad[0]]))
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise ParameterError(
            f"time is not strictly increasing at sample {i}: {float(t[i])!r} s after "
            f"{float(t[i - 1])!r} s", source=source, key=f"{key}[{i}]", value=float(t[i]),
            expected=f"> {float(t[i - 1])!r} s")


def _read_text(path: Path) -> str:
    raw = path.read_bytes()
    if b"\x00" in raw[:4096]:
        raise ParameterError("is a binary file, not CSV (an MDF4 file needs the suffix .mf4)",
                             source=path)
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        # Windows exports write units such as 'm/s²' in cp1252/latin-1; every byte decodes
        return raw.decode("latin-1")


def _separator(header: str) -> str:
    counts = {sep: header.count(sep) for sep in (";", "\t", ",")}
    best = max(counts, key=lambda s: counts[s])
    return best if counts[best] else r"\s+"


def _data_lines(text: str) -> list[tuple[int, str]]:
    lines = [(i + 1, line) for i, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith("#")]
    return lines


def _check_decimal(lines: list[tuple[int, str]], sep: str, path: Path) -> None:
    """Refuse a decimal comma with that reason (pandas would read text, i.e. NaN)."""
    header = lines[0][1]
    if sep == ",":
        n_head = len(header.split(","))
        for number, line in lines[1:6]:
            n = len(line.split(","))
            if n > n_head:
                raise ParameterError(
                    f"line {number} has {n} comma-separated fields for {n_head} columns: a "
                    f"decimal comma in a comma-separated file? ({line.strip()!r}); write "
                    "decimal points", source=path)
        return
    if sep not in (";", "\t"):
        return
    names = [_split_unit(c)[0] for c in header.split(sep)]
    for number, line in lines[1:6]:
        for col, field in zip(names, line.split(sep), strict=False):
            if _DECIMAL_COMMA.match(field):
                raise ParameterError(
                    f"line {number} holds {field.strip()!r}: the file uses a decimal comma; "
                    "write decimal points, or read it with the decimal separator ',' "
                    "(--decimal ,)", source=path,
                    key=col)


def _read_csv(path: Path, time_column: str | None, decimal: str
              ) -> tuple[np.ndarray, str, dict[str, tuple[object, str]]]:
    """The time [s], a note on its unit, and by name every other column with its unit."""
    import pandas as pd

    text = _read_text(path)
    lines = _data_lines(text)
    if len(lines) < 2:
        raise ParameterError("is empty or has a header only: no samples", source=path)
    sep = _separator(lines[0][1])
    if decimal == ".":
        _check_decimal(lines, sep, path)
    try:
        frame = pd.read_csv(io.StringIO(text), sep=sep, comment="#", decimal=decimal,
                            skipinitialspace=True, keep_default_na=False,
                            engine="python" if len(sep) > 1 else "c")
    except Exception as exc:  # noqa: BLE001 - pandas raises many types
        reason = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        raise ParameterError(f"cannot read as CSV: {reason}", source=path) from None
    units_row = _units_row(frame)
    if units_row:
        frame = frame.iloc[1:].reset_index(drop=True)
    columns: dict[str, tuple[str, str]] = {}
    for col in frame.columns:
        name, unit = _split_unit(str(col))
        columns[name] = (str(col), unit or units_row.get(str(col), ""))
    if time_column is not None:
        tname = _split_unit(time_column)[0]
        if tname not in columns:
            raise ParameterError(f"no time column '{time_column}'; columns are "
                                 f"{', '.join(map(str, frame.columns))}", source=path,
                                 key="time_column", value=time_column)
    else:
        found = [n for n in columns if n.lower() in TIME_NAMES or _TIME_WITH_UNIT.match(n)]
        if not found:
            raise ParameterError(
                "no time column: name one 'time' (seconds) or pass time_column; columns are "
                + ", ".join(map(str, frame.columns)), source=path, key="time_column")
        tname = found[0]
    tcol, tunit = columns.pop(tname)
    t = _numbers(frame[tcol], decimal, path, tname)
    named = _TIME_WITH_UNIT.match(tname)
    if not tunit and named:
        tunit = named["unit"]
    # a time column without a unit is in seconds (SI), the documented default
    t, note = convert_values(t, tunit, "s", source=str(path), key=tname)
    _check_time(t, str(path), tname)
    return t, note, {name: (frame[col], unit) for name, (col, unit) in columns.items()}


def _units_row(frame: object) -> dict[str, str]:
    """The units of a second header line (``time;acc`` then ``s;g``, as many loggers export),
    by column; empty if the first data line holds numbers."""
    import pandas as pd

    if len(frame) < 2:  # type: ignore[arg-type]
        return {}
    first = frame.iloc[0].astype(str).str.strip()  # type: ignore[attr-defined]
    if not first.str.len().any() or pd.to_numeric(first, errors="coerce").notna().any():
        return {}
    second = frame.iloc[1].astype(str).str.strip()  # type: ignore[attr-defined]
    second = second.str.replace(",", ".", regex=False)
    if pd.to_numeric(second, errors="coerce").isna().all():
        return {}
    return {str(c): u.strip("[]()").strip() for c, u in first.items()}


def _numbers(column: object, decimal: str, path: Path, name: str) -> np.ndarray:
    import pandas as pd

    if pd.api.types.is_numeric_dtype(column):  # parsed by pandas already
        values = column.to_numpy(dtype=float)  # type: ignore[attr-defined]
        text = column.astype(str)  # type: ignore[attr-defined]
    else:
        text = column.astype(str).str.strip()  # type: ignore[attr-defined]
        if decimal != ".":
            text = text.str.replace(decimal, ".", regex=False)
        values = pd.to_numeric(text, errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        i = int(bad[0])
        raw = str(text.iloc[i])
        why = "is empty" if not raw else f"holds {raw!r}, not a finite number"
        raise ParameterError(f"data row {i + 1} {why}", source=path, key=f"{name}[{i}]")
    return values


def _read_mdf(path: Path, names: Sequence[str] | None) -> dict[str, Channel]:
    try:
        from asammdf import MDF
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise ParameterError("reading MDF4 needs asammdf", source=path) from exc
    try:
        mdf = MDF(str(path))
    except Exception as exc:  # noqa: BLE001
        raise ParameterError(f"cannot read as MDF: {exc}", source=path) from None
    try:
        masters = set(getattr(mdf, "masters_db", {}).items())
        available = [c for c, where in mdf.channels_db.items() if not c.startswith("$")
                     and not all(w in masters for w in where)]
        wanted = list(names) if names else available
        out = {}
        for name in wanted:
            if name not in available:
                raise ParameterError(f"no channel '{name}'; channels are {', '.join(available)}",
                                     source=path, key="channel", value=name)
            where = [w for w in mdf.channels_db[name] if w not in masters]
            group, index = where[0]
            try:
                sig = mdf.get(name, group=group, index=index)
            except Exception as exc:  # noqa: BLE001 - asammdf raises many types
                raise ParameterError(f"cannot read the channel: {exc}", source=path,
                                     key=name) from None
            notes = (f"'{name}' is in {len(where)} channel groups: the first (group {group}) "
                     "is used",) if len(where) > 1 else ()
            t = np.asarray(sig.timestamps, dtype=float)
            _check_time(t, str(path), f"{name}.time")
            try:
                values = np.asarray(sig.samples, dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(f"is not numeric (samples of type {sig.samples.dtype})",
                                     source=path, key=name) from None
            bad = np.flatnonzero(~np.isfinite(values))
            if bad.size:
                raise ParameterError(f"sample {int(bad[0])} is not finite", source=path,
                                     key=f"{name}[{int(bad[0])}]")
            unit = sig.unit.decode() if isinstance(sig.unit, bytes) else str(sig.unit or "")
            out[name] = Channel(name, t, values, unit.strip(), str(path), notes)
        return out
    finally:
        mdf.close()


def load_measurement(path: str | Path, channels: Sequence[str] | None = None, *,
                     time_column: str | None = None, decimal: str = ".") -> dict[str, Channel]:
    """All (or the named) channels of a CSV or MDF4 file, by name, in the file's units.

    The file type follows the suffix: ``.mf4``/``.mdf``/``.dat`` -> MDF, anything else CSV.
    ``decimal`` is the decimal separator of a CSV file. Convert with :meth:`Channel.to`.
    """
    path = Path(path)
    if not path.exists():
        raise ParameterError("no such file", source=path)
    if path.is_dir():
        raise ParameterError("is a folder, not a measurement file", source=path)
    if path.suffix.lower() in (".mf4", ".mdf", ".dat"):
        return _read_mdf(path, channels)
    t, time_note, data = _read_csv(path, time_column, decimal)
    notes = (time_note,) if time_note else ()
    names = list(channels) if channels else list(data)
    out = {}
    for name in names:
        key = _split_unit(name)[0]
        if key not in data:
            raise ParameterError(f"no column '{name}'; columns are {', '.join(data)}",
                                 source=path, key="channel", value=name)
        text, unit = data[key]
        out[key] = Channel(key, t, _numbers(text, decimal, path, key), unit, str(path), notes)
    return out


def load_channel(path: str | Path, channel: str | None = None, *, time_column: str | None = None,
                 unit: str | None = None, default_names: Sequence[str] = (),
                 require_unit: bool = False) -> tuple[np.ndarray, np.ndarray, str]:
    """One channel as ``(t, values, unit)``, converted to ``unit`` if given.

    Without ``channel`` the first of ``default_names`` present is taken, else the only
    non-time channel. A channel without a unit is taken to be in ``unit``, or refused with
    ``require_unit`` (an input whose scale a guess would change, such as a torque: N*m or
    kN*m).
    """
    path = Path(path)
    all_ch = load_measurement(path, None, time_column=time_column)
    if channel is None:
        found = [n for n in default_names if n in all_ch]
        if found:
            channel = found[0]
        elif len(all_ch) == 1:
            channel = next(iter(all_ch))
        else:
            raise ParameterError(f"name the channel: the file has {', '.join(all_ch)}",
                                 source=path, key="channel")
    if channel not in all_ch:
        raise ParameterError(f"no channel '{channel}'; channels are {', '.join(all_ch)}",
                             source=path, key="channel", value=channel)
    ch = all_ch[channel]
    if require_unit and not ch.unit:
        example = f"'{channel} [{unit}]'" if unit else f"'{channel} [unit]'"
        raise ParameterError(f"states no unit: write it in the header, e.g. {example}",
                             source=path, key=channel, expected=unit)
    if unit is not None:
        ch = ch.to(unit)
    return ch.time, ch.values, ch.unit
