"""Engine-order excitation: complex torque amplitudes per order and engine speed.

The excitation torque on the engine node is ``T(theta) = T_0 + sum_k Re(F_k e^{i k theta})``
with ``theta`` the crank angle [rad] and ``k`` the engine order [1/rev]; at constant engine speed
``n`` [rpm] order ``k`` acts at the circular frequency ``Omega = k 2 pi n / 60``. Three sources:

* :class:`FlatExcitation` - one amplitude for every order and speed (a quick look);
* :class:`TableExcitation` - amplitude and phase over engine speed (and load) from a CSV or TOML
  file with units;
* :class:`EngineExcitation` - the thermodynamic engine's order spectrum over a speed grid at a
  given pedal, cached on disk (:mod:`drivetrain.response.cache`).
"""

from __future__ import annotations

import csv
import functools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.stored import stored_type

__all__ = ["EngineExcitation", "Excitation", "FlatExcitation", "TableExcitation",
           "order_coefficients", "parse_excitation"]


class Excitation:
    """Base class: :meth:`phasors` gives ``F_k(n)`` [N*m] for orders and engine speeds."""

    def phasors(self, orders: Sequence[float], rpm: np.ndarray) -> np.ndarray:
        """Complex torque amplitudes, shape ``(n_orders, n_rpm)`` [N*m]."""
        raise NotImplementedError

    def describe(self) -> str:
        return type(self).__name__


@stored_type
@dataclass(frozen=True)
class FlatExcitation(Excitation):
    """The same real amplitude (phase 0) for every order and speed.

    Attributes
    ----------
    amplitude
        Torque amplitude of every order [N*m].
    """

    amplitude: float

    def phasors(self, orders: Sequence[float], rpm: np.ndarray) -> np.ndarray:
        return np.full((len(orders), np.size(rpm)), complex(self.amplitude))

    def describe(self) -> str:
        return f"{self.amplitude:g} N*m on every order"


@stored_type
@dataclass(frozen=True)
class TableExcitation(Excitation):
    """Order amplitude and phase over engine speed, interpolated linearly in speed.

    Attributes
    ----------
    table
        ``order -> (rpm, amplitude [N*m], phase [rad])`` arrays, rpm ascending. Outside the
        tabulated range the end values hold.
    source
        Where the table came from.
    """

    table: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]]
    source: str = ""

    def phasors(self, orders: Sequence[float], rpm: np.ndarray) -> np.ndarray:
        rpm = np.atleast_1d(np.asarray(rpm, dtype=float))
        out = np.empty((len(orders), rpm.size), dtype=complex)
        for i, order in enumerate(orders):
            key = next((k for k in self.table if abs(k - order) < 1e-9), None)
            if key is None:
                raise ParameterError(
                    f"the excitation table has no order {order:g}; orders: "
                    f"{', '.join(f'{k:g}' for k in sorted(self.table))}",
                    source=self.source or None, key="order", value=order)
            speeds, amp, phase = self.table[key]
            out[i] = np.interp(rpm, speeds, amp) * np.exp(1j * np.interp(rpm, speeds, phase))
        return out

    def describe(self) -> str:
        return f"table {self.source}" if self.source else "table"

    @classmethod
    def from_file(cls, path: str | Path, load: float | None = None) -> TableExcitation:
        """Read a CSV or TOML table.

        CSV: a header row with units in brackets, columns ``order``, ``speed`` (or ``rpm``),
        ``amplitude``, ``phase`` and optionally ``load``::

            order,speed [rpm],amplitude [N*m],phase [deg],load [1]
            1.5,1000,120,15,1.0

        TOML: ``[[order]]`` tables with ``order``, ``speed``, ``amplitude``, ``phase`` (lists of
        quantities with units, e.g. ``"1000 rpm"``, ``"120 N*m"``, ``"15 deg"``) and an optional
        ``load``.

        Parameters
        ----------
        load
            Select this load (rows of other loads are interpolated linearly in load); required
            when the table holds several loads.
        """
        path = Path(path)
        if not path.is_file():
            raise ParameterError("no such file", source=path, key="excitation")
        rows = _toml_rows(path) if path.suffix.lower() == ".toml" else _csv_rows(path)
        if not rows:
            raise ParameterError("the excitation table is empty", source=path)
        return cls(_tabulate(rows, load, path), source=str(path))


def _parse(value: Any, unit: str, path: Path, key: str) -> float:
    from drivetrain.units import parse_quantity

    return parse_quantity(value, unit, source=path, key=key)


_HEADER = re.compile(r"^\s*([A-Za-z_]+)\s*(?:\[(.*)\])?\s*$")
_UNITS = {"order": "", "speed": "rpm", "amplitude": "N*m", "phase": "rad", "load": ""}


def _csv_rows(path: Path) -> list[dict[str, float]]:
    with path.open(newline="", encoding="utf-8") as handle:
        reader = csv.reader(row for row in handle if row.strip() and not row.startswith("#"))
        try:
            header = next(reader)
        except StopIteration:
            return []
        columns: list[tuple[str, str]] = []
        for cell in header:
            match = _HEADER.match(cell)
            if not match:
                raise ParameterError("cannot read the column header", source=path, key=cell,
                                     expected="name [unit]")
            name = match.group(1).lower()
            name = "speed" if name == "rpm" else name
            unit = match.group(2) or ("rpm" if match.group(1).lower() == "rpm" else "")
            if name not in _UNITS:
                raise ParameterError("unknown column", source=path, key=cell,
                                     expected=", ".join(_UNITS))
            if _UNITS[name] and not unit:
                raise ParameterError("the column needs a unit in brackets", source=path,
                                     key=cell, expected=f"{name} [{_UNITS[name]}]")
            columns.append((name, unit))
        rows = []
        for line, cells in enumerate(reader, start=2):
            if len(cells) != len(columns):
                raise ParameterError(f"line {line} has {len(cells)} cells, the header "
                                     f"{len(columns)}", source=path)
            row = {}
            for (name, unit), cell in zip(columns, cells, strict=True):
                text = f"{cell.strip()} {unit}" if unit else cell.strip()
                row[name] = _parse(text, _UNITS[name], path, f"line {line}, {name}")
            rows.append(row)
    return rows


def _toml_rows(path: Path) -> list[dict[str, float]]:
    import tomllib

    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"not valid TOML ({exc})", source=path) from None
    entries = data.get("order")
    if not isinstance(entries, list):
        raise ParameterError("expected [[order]] tables", source=path, key="order")
    rows = []
    for i, entry in enumerate(entries):
        key = f"order[{i}]"
        try:
            order = _parse(entry["order"], "", path, f"{key}.order")
            speeds, amps = entry["speed"], entry["amplitude"]
            phases = entry.get("phase", ["0 deg"] * len(speeds))
        except (KeyError, TypeError):
            raise ParameterError("needs order, speed, amplitude (and phase)", source=path,
                                 key=key) from None
        if not (len(speeds) == len(amps) == len(phases)):
            raise ParameterError("speed, amplitude and phase differ in length", source=path,
                                 key=key)
        load = _parse(entry["load"], "", path, f"{key}.load") if "load" in entry else None
        for j, (s, a, p) in enumerate(zip(speeds, amps, phases, strict=True)):
            row = {"order": order, "speed": _parse(s, "rpm", path, f"{key}.speed[{j}]"),
                   "amplitude": _parse(a, "N*m", path, f"{key}.amplitude[{j}]"),
                   "phase": _parse(p, "rad", path, f"{key}.phase[{j}]")}
            if load is not None:
                row["load"] = load
            rows.append(row)
    return rows


def _tabulate(rows: list[dict[str, float]], load: float | None,
              path: Path) -> dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    for row in rows:
        for name in ("order", "speed", "amplitude"):
            if name not in row:
                raise ParameterError(f"the table has no {name} column", source=path, key=name)
        if row["amplitude"] < 0.0:
            raise ParameterError("amplitudes must not be negative", source=path,
                                 key="amplitude", value=row["amplitude"], expected=">= 0 N*m")
    loads = sorted({row.get("load", math.nan) for row in rows if "load" in row})
    if loads and load is None:
        if len(loads) > 1:
            raise ParameterError(f"the table holds several loads ({loads}): choose one",
                                 source=path, key="load")
        load = loads[0]
    out: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for order in sorted({row["order"] for row in rows}):
        def curve(level: float | None, order: float = order,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            sel = [r for r in rows if r["order"] == order and (level is None
                                                                or r.get("load") == level)]
            sel.sort(key=lambda r: r["speed"])
            speeds = np.array([r["speed"] for r in sel])
            if np.any(np.diff(speeds) <= 0.0):
                raise ParameterError("engine speeds repeat within one order", source=path,
                                     key="speed", value=float(order))
            amp = np.array([r["amplitude"] for r in sel])
            phase = np.unwrap(np.array([r.get("phase", 0.0) for r in sel]))
            return speeds, amp, phase
        if not loads:
            out[order] = curve(None)
            continue
        assert load is not None  # the table has loads: the given one, or its only one (above)
        if not loads[0] <= load <= loads[-1]:
            raise ParameterError("load outside the table", source=path, key="load", value=load,
                                 expected=f"{loads[0]:g}..{loads[-1]:g}")
        hi = next(level for level in loads if level >= load)
        lo = max(level for level in loads if level <= load)
        s_lo, a_lo, p_lo = curve(lo)
        if hi == lo:
            out[order] = (s_lo, a_lo, p_lo)
            continue
        s_hi, a_hi, p_hi = curve(hi)
        speeds = np.union1d(s_lo, s_hi)
        t = (load - lo) / (hi - lo)
        low = np.interp(speeds, s_lo, a_lo) * np.exp(1j * np.interp(speeds, s_lo, p_lo))
        high = np.interp(speeds, s_hi, a_hi) * np.exp(1j * np.interp(speeds, s_hi, p_hi))
        phasor = (1 - t) * low + t * high
        out[order] = (speeds, np.abs(phasor), np.unwrap(np.angle(phasor)))
    return out


def order_coefficients(crank_angle: np.ndarray, torque: np.ndarray, orders: Sequence[float], *,
                       cycles: int | None = None,
                       samples_per_cycle: int = 1440) -> np.ndarray:
    """Complex order coefficients ``F_k`` of ``T(theta) = T_0 + sum Re(F_k e^{i k theta})``.

    The torque is resampled on a uniform crank-angle grid over the last whole four-stroke cycles
    (as :func:`drivetrain.engine.order_spectrum`, whose amplitudes are ``|F_k|``) and Fourier
    transformed; the phase refers to the absolute crank angle ``theta``. ``F_0`` is the mean
    (real). An order must be a multiple of 1/(2 cycles).

    Parameters
    ----------
    crank_angle
        Crank angle, ascending [rad].
    torque
        Torque at those angles [N*m].
    orders
        Engine orders to return (0 is the mean).
    cycles
        Whole four-stroke cycles to analyse, counted back from the end; default all.
    samples_per_cycle
        Points of the uniform resampling per cycle.

    Returns
    -------
    numpy.ndarray
        ``F_k`` [N*m], complex, one per order.
    """
    theta = np.asarray(crank_angle, dtype=float)
    values = np.asarray(torque, dtype=float)
    whole = int(math.floor((theta[-1] - theta[0]) / (4.0 * math.pi) + 1e-9))
    if whole < 1:
        raise ParameterError("need at least one whole cycle (720 deg) of data",
                             key="crank_angle")
    c = whole if cycles is None else min(int(cycles), whole)
    n = samples_per_cycle * c
    start = theta[-1] - 4.0 * math.pi * c
    grid = start + np.arange(n) * (4.0 * math.pi * c / n)
    spectrum = np.fft.rfft(np.interp(grid, theta, values))
    out = np.empty(len(orders), dtype=complex)
    for i, k in enumerate(orders):
        j = k * 2.0 * c
        if abs(j - round(j)) > 1e-9:
            raise ParameterError(f"order {k:g} is not resolved by {c} cycle(s)", key="order",
                                 value=k)
        j = int(round(j))
        scale = 1.0 if j == 0 else 2.0
        out[i] = scale * spectrum[j] / n * np.exp(-1j * k * start)
    return out


@stored_type
@dataclass
class EngineExcitation(Excitation):
    """The engine model's order coefficients over a speed grid at a fixed pedal.

    Each grid speed is one steady engine run (:meth:`Engine.steady`); the coefficients are
    interpolated linearly in speed (amplitude and unwrapped phase) and cached on disk as netCDF,
    keyed by a hash of the engine parameters, the pedal, the grid and the orders
    (:mod:`drivetrain.response.cache`), so that a second call does not run the engine.

    Attributes
    ----------
    engine
        The :class:`~drivetrain.engine.Engine` to run.
    pedal
        Pedal position of the steady runs, 0 (closed) .. 1 (full load).
    grid_rpm
        Engine speeds of the steady runs [rpm].
    cycles
        Four-stroke cycles analysed per run (after the settling cycles).
    cache
        Keep the coefficients on disk (``False``: always run the engine).
    """

    engine: Any
    pedal: float = 1.0
    grid_rpm: Sequence[float] = tuple(range(750, 7001, 250))
    cycles: int = 3
    cache: bool = True
    _data: dict[tuple[float, ...], np.ndarray] = field(default_factory=dict, repr=False)

    def coefficients(self, orders: Sequence[float]) -> np.ndarray:
        """``F_k`` at the grid speeds, shape ``(n_orders, n_grid)`` (cached)."""
        from drivetrain.response.cache import cached_engine_coefficients

        key = tuple(float(o) for o in orders)
        if key not in self._data:
            self._data[key] = cached_engine_coefficients(
                self.engine, key, np.asarray(self.grid_rpm, dtype=float), self.pedal,
                self.cycles, use_cache=self.cache)
        return self._data[key]

    def phasors(self, orders: Sequence[float], rpm: np.ndarray) -> np.ndarray:
        coef = self.coefficients(orders)
        grid = np.asarray(self.grid_rpm, dtype=float)
        rpm = np.atleast_1d(np.asarray(rpm, dtype=float))
        out = np.empty((len(orders), rpm.size), dtype=complex)
        for i in range(len(orders)):
            amp = np.interp(rpm, grid, np.abs(coef[i]))
            phase = np.interp(rpm, grid, np.unwrap(np.angle(coef[i])))
            out[i] = amp * np.exp(1j * phase)
        return out

    def describe(self) -> str:
        return f"engine '{self.engine.name}' at pedal {self.pedal:g}"


@functools.lru_cache(maxsize=64)
def _amplitude(text: str) -> float:
    """The amplitude [N*m] of a text such as ``"100 N*m"`` (memoised: the unit parser costs
    about 0.2 ms, a fixed cost of every forced-response call with the default excitation)."""
    from drivetrain.units import parse_quantity

    return parse_quantity(text, "N*m", key="excitation", nonnegative=True)


def parse_excitation(text: str | float | Excitation) -> Excitation:
    """An excitation from an amplitude with unit (``"100 N*m"``), a table file (``.csv`` or
    ``.toml``), the engine model (``"engine:three-cylinder"`` or ``"engine:NAME:PEDAL"``,
    pedal 0..1, default full load) or an :class:`Excitation`.

    Parameters
    ----------
    text
        The excitation as text, a number (an amplitude [N*m]) or an :class:`Excitation`.
    """
    if isinstance(text, Excitation):
        return text
    if isinstance(text, int | float):
        if isinstance(text, bool) or not (math.isfinite(text) and text > 0):
            raise ParameterError("must be positive: a zero excitation has a zero response",
                                 key="excitation", value=text, expected="N*m > 0")
        return FlatExcitation(float(text))
    s = str(text).strip()
    if s.lower().startswith("engine:"):
        from drivetrain.engine import load_engine

        name, _, pedal_text = s[len("engine:"):].partition(":")
        try:
            pedal = float(pedal_text) if pedal_text else 1.0
        except ValueError:
            raise ParameterError("the pedal must be a number in [0, 1]", key="excitation",
                                 value=s, expected="engine:NAME:PEDAL") from None
        if not 0.0 <= pedal <= 1.0:
            raise ParameterError("the pedal must lie in [0, 1]", key="excitation", value=s,
                                 expected="engine:NAME:PEDAL")
        return EngineExcitation(load_engine(name.strip()), pedal=pedal)
    if s.lower().endswith((".csv", ".toml")):
        return TableExcitation.from_file(s)
    amplitude = _amplitude(s)
    if amplitude == 0.0:  # every response amplitude would be 0: nothing to report
        raise ParameterError("must be positive: a zero excitation has a zero response",
                             key="excitation", value=text, expected="N*m > 0")
    return FlatExcitation(amplitude)
