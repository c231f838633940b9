"""Turbocharger: compressor and turbine from characteristic maps, shaft dynamics, wastegate.

Maps are SAE-style tables (SAE J1826 gas-stand practice: points on lines of constant corrected
speed) in CSV files that users can replace. Header lines ``# key = value unit`` give the reference
state and geometry; the columns are fixed (see :data:`COMPRESSOR_COLUMNS`,
:data:`TURBINE_COLUMNS`).

Compressor (paper §2.1: "the mass flow is estimated according to the turbocharger shaft speed and
the fluid pressure of the incoming and outgoing pipes"). Corrected quantities
``N_c = N / sqrt(T_01/T_ref)``, ``mdot_c = mdot sqrt(T_01/T_ref) / (p_01/p_ref)``. A query
``(N_c, PR)`` is answered from the two speed lines ``j`` that bracket ``N_c``, each scaled to the
query speed by the fan (affinity) laws -- ``mdot ~ N``, ``PR - 1 ~ N^2``, efficiency unchanged:

.. math::  \\dot m_c = \\frac{N_c}{N_j}\\,\\dot m_j\\!\\left(1 + (PR-1)\\frac{N_j^2}{N_c^2}\\right),

then interpolated linearly in speed (Baines & Fredriksson 2007 discuss the similarity laws; OpenWAM
``TSAEMap`` extrapolates with similar power laws). Outside the speed range the nearest line alone is
scaled, which is the "sensible extrapolation" of the issue. Along a line, ``mdot(PR)`` is linear
between points; below the lowest PR (choke side) it continues with the last slope; above the surge
point the flow falls linearly to zero within 10 % of ``PR_surge - 1`` (surge itself is not modelled
dynamically). Outlet state: ``h_02 = h_01 + (h(T_01 PR^((g-1)/g)) - h_01) / eta``; power
``P_C = mdot (h_02 - h_01)``.

Turbine: the map's reduced flow ``mdot sqrt(T_03)/p_03`` is converted, point by point, into the
area of an equivalent isentropic nozzle ``A_eq = mdot_red / Psi(ER)`` (``Psi``: orifice flow
function of :mod:`.orifice` at the map's reference gas). ``A_eq`` varies little across the map and
extrapolates sensibly: held constant beyond the measured expansion ratios and speeds, the flow
goes to zero at ``ER = 1`` and chokes at large ``ER`` like a nozzle. The efficiency is interpolated
against the blade-speed ratio ``BSR = U_t / c_s`` (``c_s = sqrt(2 dh_s)``); beyond a line's BSR
range it follows the parabola ``eta_max (1 - ((BSR - BSR_opt)/BSR_opt)^2)`` (Watson & Janota
1982 describe this shape), shifted to join the line. Power ``P_T = mdot eta (h_03 - h(T_03
ER^-((g-1)/g)))``.

Shaft: ``J omega d(omega)/dt = P_T - P_C - P_f`` with bearing friction
``P_f = P_f,ref (omega/omega_ref)^2``. Wastegate: an orifice from the turbine inlet to the turbine
outlet whose opening a PI boost-pressure controller sets (see :class:`BoostController`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from drivetrain.engine.gas import arrays_equal
from drivetrain.engine.orifice import orifice_mass_flow
from drivetrain.errors import ParameterError
from drivetrain.stored import stored_type
from drivetrain.units import parse_quantity

COMPRESSOR_COLUMNS = ("speed_corrected_rpm", "mass_flow_corrected_kg_s", "pressure_ratio",
                      "efficiency")
TURBINE_COLUMNS = ("speed_reduced_rpm_per_sqrt_K", "expansion_ratio",
                   "mass_flow_reduced_kg_sqrtK_per_s_kPa", "efficiency")
COMPRESSOR_HEADER = {"reference_temperature": "K", "reference_pressure": "Pa",
                     "wheel_diameter": "m"}
TURBINE_HEADER = {"wheel_diameter": "m", "reference_gas_constant": "J/(kg*K)",
                  "reference_heat_capacity_ratio": ""}
SURGE_FALL = 0.1
"""Beyond the surge point the flow falls to zero within this fraction of ``PR_surge - 1``."""


def _read_map_file(path: Path, columns: tuple[str, ...], header_units: dict[str, str]):
    """Read ``# key = value`` header lines and the numeric table of a map file."""
    if not path.is_file():
        raise ParameterError("map file not found", source=path, key=None)
    header: dict[str, float] = {}
    rows: list[str] = []
    for line in path.read_text(encoding="utf-8").splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            body = stripped.lstrip("#").strip()
            if "=" in body:
                key, value = (s.strip() for s in body.split("=", 1))
                if key in header_units:
                    unit = header_units[key]
                    value_q: object = value
                    if unit == "":
                        try:
                            value_q = float(value)
                        except ValueError:
                            raise ParameterError("not a number", source=path, key=key,
                                                 value=value, expected="a number") from None
                    header[key] = parse_quantity(value_q, unit, source=path, key=key,
                                                 positive=True)
            continue
        rows.append(stripped)
    missing = [k for k in header_units if k not in header]
    if missing:
        raise ParameterError(f"missing header line '# {missing[0]} = ...'", source=path,
                             key=missing[0], expected=header_units[missing[0]] or "a number")
    reader = csv.reader(rows)
    try:
        names = [c.strip() for c in next(reader)]
    except StopIteration:
        raise ParameterError("no table in map file", source=path) from None
    if tuple(names) != columns:
        raise ParameterError(f"columns must be {', '.join(columns)}", source=path,
                             key="columns", value=",".join(names))
    data = []
    for number, row in enumerate(reader, start=1):
        try:
            values = [float(v) for v in row]
        except ValueError:
            raise ParameterError("non-numeric entry", source=path, key=f"row {number}",
                                 value=",".join(row)) from None
        if len(values) != len(columns) or not all(math.isfinite(v) for v in values):
            raise ParameterError("need four finite numbers", source=path, key=f"row {number}",
                                 value=",".join(row))
        data.append(values)
    table = np.array(data, dtype=float)
    if table.shape[0] < 4:
        raise ParameterError("a map needs at least two speed lines of two points", source=path)
    if np.any(table <= 0.0):
        raise ParameterError("all map entries must be positive", source=path)
    return header, table


def _lines(table: np.ndarray, sort_column: int, source: Path):
    """Group rows by speed (column 0); each line sorted by ``sort_column`` ascending."""
    speeds = np.unique(table[:, 0])
    if speeds.size < 2:
        raise ParameterError("a map needs at least two speed lines", source=source)
    lines = []
    for s in speeds:
        rows = table[table[:, 0] == s]
        if rows.shape[0] < 2:
            raise ParameterError(f"speed line {s:g} has fewer than two points", source=source)
        lines.append(rows[np.argsort(rows[:, sort_column])])
    return speeds, lines


def _pad(lines: list[np.ndarray], column: int) -> np.ndarray:
    width = max(line.shape[0] for line in lines)
    out = np.zeros((len(lines), width))
    for j, line in enumerate(lines):
        out[j, : line.shape[0]] = line[:, column]
        out[j, line.shape[0]:] = line[-1, column]
    return out


@stored_type
@dataclass(frozen=True, eq=False)
class CompressorMap:
    """Compressor map as speed lines (arrays padded to a common width, ``counts`` valid points).

    ``pressure_ratio[j]`` ascends along line ``j``; ``mass_flow`` (corrected, kg/s) descends.
    """

    speeds: np.ndarray          # corrected speed of each line [rad/s]
    pressure_ratio: np.ndarray  # (lines, points)
    mass_flow: np.ndarray       # (lines, points) corrected [kg/s]
    efficiency: np.ndarray      # (lines, points)
    counts: np.ndarray          # (lines,) int
    reference_temperature: float
    reference_pressure: float
    wheel_diameter: float
    source: str = ""
    __eq__ = arrays_equal
    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_csv(cls, path: str | Path) -> CompressorMap:
        """Load an SAE-style compressor map (see module doc for the format)."""
        path = Path(path)
        header, table = _read_map_file(path, COMPRESSOR_COLUMNS, COMPRESSOR_HEADER)
        speeds, lines = _lines(table, 2, path)
        for s, line in zip(speeds, lines, strict=True):
            if np.any(np.diff(line[:, 2]) <= 0.0) or np.any(np.diff(line[:, 1]) >= 0.0):
                raise ParameterError(
                    f"speed line {s:g} rpm: the pressure ratio must fall strictly as the mass "
                    "flow rises (the lookup inverts mdot(PR))", source=path, key="speed line")
            if np.any(line[:, 3] > 1.0):
                raise ParameterError(f"speed line {s:g} rpm: efficiency above 1", source=path,
                                     key="efficiency")
        return cls(speeds=speeds * np.pi / 30.0, pressure_ratio=_pad(lines, 2),
                   mass_flow=_pad(lines, 1), efficiency=_pad(lines, 3),
                   counts=np.array([line.shape[0] for line in lines], dtype=np.int64),
                   reference_temperature=header["reference_temperature"],
                   reference_pressure=header["reference_pressure"],
                   wheel_diameter=header["wheel_diameter"], source=str(path))

    def scaled(self, mass_flow_factor: float) -> CompressorMap:
        """The map of a compressor with ``mass_flow_factor`` times the flow at equal PR and speed
        (e.g. 0.5 for "half the common part", paper §4.5)."""
        return replace(self, mass_flow=self.mass_flow * mass_flow_factor)

    def _line(self, j: int, pr: float) -> tuple[float, float]:
        n = int(self.counts[j])
        prs, ms, es = self.pressure_ratio[j, :n], self.mass_flow[j, :n], self.efficiency[j, :n]
        if pr <= prs[0]:
            slope = (ms[1] - ms[0]) / (prs[1] - prs[0])
            return ms[0] + (pr - prs[0]) * slope, es[0]
        if pr >= prs[-1]:
            fall = SURGE_FALL * (prs[-1] - 1.0) + 1e-3
            return ms[-1] * max(0.0, 1.0 - (pr - prs[-1]) / fall), es[-1]
        k = int(np.searchsorted(prs, pr, side="right")) - 1
        w = (pr - prs[k]) / (prs[k + 1] - prs[k])
        return ms[k] + w * (ms[k + 1] - ms[k]), es[k] + w * (es[k + 1] - es[k])

    def _scaled_line(self, j: int, speed: float, pr: float) -> tuple[float, float]:
        x = max(speed / self.speeds[j], 1e-3)
        m, e = self._line(j, 1.0 + (pr - 1.0) / (x * x))
        return m * x, e

    def lookup(self, corrected_speed: float, pressure_ratio: float) -> tuple[float, float]:
        """Corrected mass flow [kg/s] and isentropic efficiency at ``(N_c [rad/s], PR)``."""
        s = self.speeds
        if corrected_speed <= s[0]:
            return self._scaled_line(0, corrected_speed, pressure_ratio)
        if corrected_speed >= s[-1]:
            return self._scaled_line(len(s) - 1, corrected_speed, pressure_ratio)
        j = int(np.searchsorted(s, corrected_speed, side="right")) - 1
        w = (corrected_speed - s[j]) / (s[j + 1] - s[j])
        m0, e0 = self._scaled_line(j, corrected_speed, pressure_ratio)
        m1, e1 = self._scaled_line(j + 1, corrected_speed, pressure_ratio)
        return (1.0 - w) * m0 + w * m1, (1.0 - w) * e0 + w * e1

    def kernel_arrays(self):
        """``(speeds, pressure_ratio, mass_flow, efficiency, counts, refs)`` for the kernel."""
        refs = np.array([self.reference_temperature, self.reference_pressure, SURGE_FALL])
        return (np.ascontiguousarray(self.speeds), np.ascontiguousarray(self.pressure_ratio),
                np.ascontiguousarray(self.mass_flow), np.ascontiguousarray(self.efficiency),
                np.ascontiguousarray(self.counts), refs)


def nozzle_flow_function(expansion_ratio, gamma: float, gas_constant: float) -> np.ndarray:
    """``Psi(ER) = mdot sqrt(T0) / (p0 A)`` of an isentropic nozzle [kg sqrt(K)/(s Pa m^2)]."""
    return orifice_mass_flow(1.0, 1.0, 1.0, 1.0 / np.asarray(expansion_ratio, dtype=float),
                             gamma, gas_constant)


def isentropic_velocity_reduced(expansion_ratio, gamma: float, gas_constant: float):
    """``c_s / sqrt(T0) = sqrt(2 cp (1 - ER^-((g-1)/g)))`` for the reference gas."""
    cp = gamma * gas_constant / (gamma - 1.0)
    er = np.asarray(expansion_ratio, dtype=float)
    return np.sqrt(2.0 * cp * (1.0 - er ** (-(gamma - 1.0) / gamma)))


@stored_type
@dataclass(frozen=True, eq=False)
class TurbineMap:
    """Turbine map as equivalent-nozzle areas and efficiencies on reduced-speed lines."""

    speeds: np.ndarray           # reduced speed of each line [rad/s per sqrt(K)]
    expansion_ratio: np.ndarray  # (lines, points), ascending
    nozzle_area: np.ndarray      # (lines, points) [m^2]
    blade_speed_ratio: np.ndarray  # (lines, points), ascending (reversed order of ER)
    efficiency_by_bsr: np.ndarray  # (lines, points), matching blade_speed_ratio
    counts: np.ndarray
    wheel_diameter: float
    reference_gas_constant: float
    reference_heat_capacity_ratio: float
    bsr_optimum: float
    efficiency_max: float
    source: str = ""
    __eq__ = arrays_equal
    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_csv(cls, path: str | Path) -> TurbineMap:
        """Load an SAE-style turbine map (see module doc for the format)."""
        path = Path(path)
        header, table = _read_map_file(path, TURBINE_COLUMNS, TURBINE_HEADER)
        if np.any(table[:, 1] <= 1.0):
            raise ParameterError("expansion ratios must exceed 1", source=path,
                                 key="expansion_ratio")
        if np.any(table[:, 3] > 1.0):
            raise ParameterError("efficiency above 1", source=path, key="efficiency")
        speeds, lines = _lines(table, 1, path)
        gam = header["reference_heat_capacity_ratio"]
        r = header["reference_gas_constant"]
        diameter = header["wheel_diameter"]
        areas, bsrs, etas = [], [], []
        for s, line in zip(speeds, lines, strict=True):
            er = line[:, 1]
            mdot_red = line[:, 2] / 1000.0  # kg sqrt(K) / (s kPa) -> per Pa
            areas.append(np.column_stack([er, mdot_red / nozzle_flow_function(er, gam, r)]))
            bsr = (0.5 * diameter * s * np.pi / 30.0) / isentropic_velocity_reduced(er, gam, r)
            order = np.argsort(bsr)
            bsrs.append(bsr[order])
            etas.append(line[order, 3])
        width = max(a.shape[0] for a in areas)

        def pad(items, col=None):
            out = np.zeros((len(items), width))
            for j, it in enumerate(items):
                v = it[:, col] if col is not None else it
                out[j, : v.size] = v
                out[j, v.size:] = v[-1]
            return out

        all_bsr = np.concatenate(bsrs)
        all_eta = np.concatenate(etas)
        best = int(np.argmax(all_eta))
        return cls(speeds=speeds * np.pi / 30.0, expansion_ratio=pad(areas, 0),
                   nozzle_area=pad(areas, 1), blade_speed_ratio=pad(bsrs),
                   efficiency_by_bsr=pad(etas),
                   counts=np.array([a.shape[0] for a in areas], dtype=np.int64),
                   wheel_diameter=diameter, reference_gas_constant=r,
                   reference_heat_capacity_ratio=gam, bsr_optimum=float(all_bsr[best]),
                   efficiency_max=float(all_eta[best]), source=str(path))

    def scaled(self, mass_flow_factor: float) -> TurbineMap:
        """A turbine with ``mass_flow_factor`` times the flow capacity (nozzle area)."""
        return replace(self, nozzle_area=self.nozzle_area * mass_flow_factor)

    def _parabola(self, bsr: float) -> float:
        x = (bsr - self.bsr_optimum) / self.bsr_optimum
        return self.efficiency_max * (1.0 - x * x)

    def _line(self, j: int, er: float, bsr: float) -> tuple[float, float]:
        n = int(self.counts[j])
        ers, areas = self.expansion_ratio[j, :n], self.nozzle_area[j, :n]
        area = float(np.interp(er, ers, areas))
        bs, es = self.blade_speed_ratio[j, :n], self.efficiency_by_bsr[j, :n]
        if bsr < bs[0]:
            eta = es[0] - (self._parabola(bs[0]) - self._parabola(bsr))
        elif bsr > bs[-1]:
            eta = es[-1] - (self._parabola(bs[-1]) - self._parabola(bsr))
        else:
            eta = float(np.interp(bsr, bs, es))
        return area, max(eta, 0.0)

    def blade_speed_ratio_at(self, reduced_speed: float, expansion_ratio: float) -> float:
        """``BSR = (D/2) N_red / (c_s/sqrt(T0))`` with the reference gas."""
        cs = float(isentropic_velocity_reduced(max(expansion_ratio, 1.0 + 1e-9),
                                               self.reference_heat_capacity_ratio,
                                               self.reference_gas_constant))
        return 0.5 * self.wheel_diameter * reduced_speed / cs

    def lookup(self, reduced_speed: float, expansion_ratio: float) -> tuple[float, float]:
        """Equivalent nozzle area [m^2] and efficiency at ``(N/sqrt(T0) [rad/s/sqrt(K)], ER)``."""
        bsr = self.blade_speed_ratio_at(reduced_speed, expansion_ratio)
        s = self.speeds
        if reduced_speed <= s[0]:
            return self._line(0, expansion_ratio, bsr)
        if reduced_speed >= s[-1]:
            return self._line(len(s) - 1, expansion_ratio, bsr)
        j = int(np.searchsorted(s, reduced_speed, side="right")) - 1
        w = (reduced_speed - s[j]) / (s[j + 1] - s[j])
        a0, e0 = self._line(j, expansion_ratio, bsr)
        a1, e1 = self._line(j + 1, expansion_ratio, bsr)
        return (1.0 - w) * a0 + w * a1, (1.0 - w) * e0 + w * e1

    def mass_flow_reduced(self, reduced_speed: float, expansion_ratio: float) -> float:
        """Reduced mass flow ``mdot sqrt(T0)/p0`` [kg sqrt(K)/(s Pa)] of the reference gas."""
        area, _ = self.lookup(reduced_speed, expansion_ratio)
        return area * float(nozzle_flow_function(expansion_ratio,
                                                 self.reference_heat_capacity_ratio,
                                                 self.reference_gas_constant))

    def kernel_arrays(self):
        """Arrays for the kernel: ``(speeds, er, area, bsr, eta, counts, refs)``."""
        refs = np.array([self.wheel_diameter, self.reference_gas_constant,
                         self.reference_heat_capacity_ratio, self.bsr_optimum,
                         self.efficiency_max])
        return (np.ascontiguousarray(self.speeds), np.ascontiguousarray(self.expansion_ratio),
                np.ascontiguousarray(self.nozzle_area),
                np.ascontiguousarray(self.blade_speed_ratio),
                np.ascontiguousarray(self.efficiency_by_bsr),
                np.ascontiguousarray(self.counts), refs)


@stored_type
@dataclass(frozen=True)
class BoostController:
    """PI control of the charge pressure (before the throttle) with the wastegate.

    Wastegate opening ``u = clip(u_0 + K_p e + K_i int e dt, 0, 1)`` with the error
    ``e = p_charge - p_target`` (too much boost opens the wastegate), conditional integration as
    anti-windup, and a first-order actuator with time constant ``tau``. The target is
    ``p_amb + (p_full(n) - p_amb) * clip((pedal - pedal_0)/(1 - pedal_0), 0, 1)`` with the full-load
    target ``p_full(n)`` from a table against engine speed.
    """

    proportional_gain: float   # 1/Pa
    integral_gain: float       # 1/(Pa s)
    feedforward: float         # opening at zero error
    time_constant: float       # s
    pedal_start: float         # pedal above which boost is requested
    speed_points: tuple[float, ...]     # rad/s
    target_pressure: tuple[float, ...]  # Pa (absolute, charge pressure)

    def target(self, pedal: float, speed: float, ambient_pressure: float) -> float:
        """Charge-pressure target [Pa]."""
        full = float(np.interp(speed, self.speed_points, self.target_pressure))
        ramp = min(max((pedal - self.pedal_start) / (1.0 - self.pedal_start), 0.0), 1.0)
        return ambient_pressure + (full - ambient_pressure) * ramp


@stored_type
@dataclass(frozen=True)
class Turbocharger:
    """Compressor, turbine, shaft and wastegate of the engine."""

    compressor: CompressorMap
    turbine: TurbineMap
    inertia: float                 # kg m^2
    friction_power: float          # W at reference_speed
    reference_speed: float         # rad/s
    initial_speed: float           # rad/s
    minimum_speed: float           # rad/s (speed floor)
    wastegate_area: float          # effective area fully open [m^2]
    controller: BoostController
