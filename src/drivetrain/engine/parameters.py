"""Engine parameter files: loading, validation, the registry of built-in engines and the
programmatic three-cylinder derivation.

An engine file is TOML; every dimensional entry is a string with a unit (``"84 mm"``,
``"2.0 l"``, ``"1.6 bar"``, ``"18000 rpm"``), validated by the pydantic schema
:class:`drivetrain.engine.schema.EngineFile` with the machinery of the vehicle files
(:mod:`drivetrain.io.toml_files`) and converted once to SI. Unknown keys, missing keys, wrong
dimensions, values outside their physical range, non-finite values and binary or non-UTF-8 files
raise a :class:`~drivetrain.errors.ParameterError` naming the file, the dotted key, the value,
the expected unit and the reason. Turbocharger maps are CSV files referenced relative to the
engine file.

Built-in engines are looked up by name like the vehicles: the files of ``data/`` (the
``six-cylinder``), the entry-point group ``drivetrain.engines`` (each entry point resolves to the
path of an engine TOML file) and the ``three-cylinder``, which is not a file but
:func:`derive_three_cylinder` applied to the six-cylinder (paper §4.5). Parsed built-ins are
cached in memory (an :class:`EngineParameters` is immutable) and, for the files of the package,
between processes (:mod:`drivetrain.io.parse_cache`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from drivetrain.engine.combustion import Wiebe
from drivetrain.engine.crank_drive import CrankDrive
from drivetrain.engine.friction import ChenFlynnFriction
from drivetrain.engine.gas import GasModel
from drivetrain.engine.throttle import Throttle
from drivetrain.engine.turbocharger import BoostController, CompressorMap, TurbineMap, Turbocharger
from drivetrain.engine.valves import ValveSet
from drivetrain.errors import ParameterError
from drivetrain.io.toml_files import Registry, read_toml, translate
from drivetrain.stored import stored_type

__all__ = ["EngineParameters", "builtin_engines", "derive_three_cylinder", "engine_from_dict",
           "load_parameters"]

ENTRY_POINT_GROUP = "drivetrain.engines"
DATA_DIR = Path(__file__).resolve().parent / "data"
REGISTRY = Registry("engine", "drivetrain.engine", ENTRY_POINT_GROUP,
                    derived=("three-cylinder",))
BUILTIN_FILES: Mapping[str, Path] = {path.stem: path for path in sorted(DATA_DIR.glob("*.toml"))}
"""The engine files of the package's data folder by name (the derived three-cylinder is none)."""

_PARSED: dict[tuple[str, int, int], EngineParameters] = {}
"""Parsed built-in engines by (path, mtime_ns, size)."""


# ------------------------------------------------------------------------------------------------
# parameter objects
# ------------------------------------------------------------------------------------------------


@stored_type
@dataclass(frozen=True)
class PipeSpec:
    """A constant-area pipe. ``heat_transfer`` and ``friction`` multiply the correlations;
    ``cells`` (0: from the numerics cell length) sets the grid."""

    length: float
    diameter: float
    wall_temperature: float
    friction: float = 1.0
    heat_transfer: float = 1.0
    roughness: float = 0.0
    cells: int = 0

    @property
    def area(self) -> float:
        return math.pi * self.diameter**2 / 4.0

    @property
    def volume(self) -> float:
        return self.area * self.length

    def with_area_factor(self, factor: float) -> PipeSpec:
        """Same length, ``factor`` times the cross-section (and volume)."""
        return replace(self, diameter=self.diameter * math.sqrt(factor))


@stored_type
@dataclass(frozen=True)
class CombustionSpec:
    wiebe: Wiebe
    start_retard_per_pressure: float   # deg per Pa of IVC pressure above the reference
    retard_reference_pressure: float   # Pa
    air_fuel_equivalence: float


@stored_type
@dataclass(frozen=True)
class WallHeatSpec:
    head_area_factor: float
    piston_area_factor: float
    head_temperature: float
    piston_temperature: float
    liner_temperature: float
    polytropic_exponent: float
    multiplier: float


@stored_type
@dataclass(frozen=True)
class IntercoolerSpec:
    effectiveness: float
    coolant_temperature: float
    pressure_loss: float
    reference_mass_flow: float
    reference_density: float

    @property
    def effective_area(self) -> float:
        """Area of the incompressible orifice with the rated loss: ``mdot/sqrt(2 rho dp)``."""
        return self.reference_mass_flow / math.sqrt(2.0 * self.reference_density
                                                    * self.pressure_loss)


@stored_type
@dataclass(frozen=True)
class NumericsSpec:
    cell_length: float
    cfl: float
    max_crank_step: float   # rad
    output_step: float      # rad
    limiter: str


@stored_type
@dataclass(frozen=True)
class EngineParameters:
    """All parameters of the engine system (SI units; angles in rad unless named ``_deg``)."""

    name: str
    description: str
    source: str
    cylinders: int
    firing_order: tuple[int, ...]
    crank: CrankDrive
    crankcase_pressure: float
    intake_valves: ValveSet
    exhaust_valves: ValveSet
    combustion: CombustionSpec
    gas: GasModel
    wall_heat: WallHeatSpec
    friction: ChenFlynnFriction
    ambient_pressure: float
    ambient_temperature: float
    air_filter_loss: float
    air_filter_reference_flow: float
    compressor_outlet_volume: float
    intercooler: IntercoolerSpec
    intercooler_outlet_volume: float
    charge_pipe: PipeSpec
    throttle: Throttle
    plenum_volume: float
    intake_runner: PipeSpec
    exhaust_runner: PipeSpec
    exhaust_path_cylinders: tuple[tuple[int, ...], ...]
    collector_volume: float
    exhaust_path: PipeSpec
    turbine_outlet_volume: float
    downpipe: PipeSpec
    tail_effective_area: float
    turbocharger: Turbocharger
    numerics: NumericsSpec
    sources: tuple[str, ...] = ()

    @property
    def displacement(self) -> float:
        """Total displacement [m^3]."""
        return self.cylinders * self.crank.displacement

    @property
    def exhaust_paths(self) -> int:
        return len(self.exhaust_path_cylinders)


# ------------------------------------------------------------------------------------------------
# reading
# ------------------------------------------------------------------------------------------------


def _pipe(entry: Any) -> PipeSpec:
    return PipeSpec(length=entry.length, diameter=entry.diameter,
                    wall_temperature=entry.wall_temperature, friction=entry.friction_multiplier,
                    heat_transfer=entry.heat_transfer_multiplier, roughness=entry.roughness,
                    cells=entry.cells or 0)


def _valves(entry: Any) -> ValveSet:
    return ValveSet(count=entry.count, diameter=entry.diameter, max_lift=entry.max_lift,
                    opens=entry.opens % 720.0, closes=entry.closes % 720.0,
                    profile_exponent=entry.profile_exponent, lift_ratio=entry.lift_ratio,
                    cd_forward=entry.cd_forward, cd_reverse=entry.cd_reverse)


def _check_cylinders(spec: Any, data: Mapping[str, Any], path: Path | None) -> None:
    """The firing order and the exhaust paths name each cylinder 1..n once."""
    n = spec.geometry.cylinders
    if sorted(spec.geometry.firing_order) != list(range(1, n + 1)):
        raise ParameterError(f"must be a permutation of 1..{n}", source=path,
                             key="geometry.firing_order",
                             value=data["geometry"]["firing_order"],
                             expected=f"each cylinder 1..{n} once")
    flat = sorted(c for p in spec.exhaust.path_cylinders for c in p)
    if flat != list(range(1, n + 1)) or not all(spec.exhaust.path_cylinders):
        raise ParameterError(f"must split the cylinders 1..{n} into paths", source=path,
                             key="exhaust.path_cylinders",
                             value=data["exhaust"]["path_cylinders"],
                             expected=f"non-empty lists naming each cylinder 1..{n} once")


class _CsvMap(Protocol):
    """A map class read from a CSV file (``CompressorMap``, ``TurbineMap``)."""

    @classmethod
    def from_csv(cls, path: str | Path) -> Any: ...


def _turbo_map(kind: type[_CsvMap], base: Path | None, name: str, key: str,
               path: Path | None) -> Any:
    where = (base / name) if base is not None else Path(name)
    if not where.is_file():
        raise ParameterError("no such map file (a path relative to the engine file)",
                             source=path, key=key, value=name, expected="a CSV map file")
    return kind.from_csv(where)


def engine_from_dict(data: Mapping[str, Any], source: Path | str | None = None
                     ) -> EngineParameters:
    """Validate a parsed engine file and build the :class:`EngineParameters` (SI units).

    Turbocharger map files are read relative to the folder of ``source``.
    """
    from pydantic import ValidationError

    from drivetrain.engine.schema import EngineFile

    try:
        spec = EngineFile.model_validate(data)
    except ValidationError as exc:
        raise translate(exc, source) from None
    path = Path(source) if source is not None else None
    _check_cylinders(spec, data, path)
    geo, comb, fuel, wh = spec.geometry, spec.combustion, spec.fuel, spec.wall_heat_transfer
    crank = CrankDrive(bore=geo.bore, stroke=geo.stroke, rod_length=geo.connecting_rod,
                       compression_ratio=geo.compression_ratio,
                       oscillating_mass=geo.oscillating_mass)
    combustion = CombustionSpec(
        wiebe=Wiebe(start=comb.start, duration=comb.duration, a=comb.wiebe_a, m=comb.wiebe_m),
        start_retard_per_pressure=comb.start_retard_per_bar / 1.0e5,  # deg/bar -> deg/Pa
        retard_reference_pressure=comb.retard_reference_pressure,
        air_fuel_equivalence=comb.air_fuel_equivalence)
    gas = GasModel.for_fuel(hydrogen_carbon=fuel.hydrogen_carbon_ratio,
                            oxygen_carbon=fuel.oxygen_carbon_ratio,
                            lower_heating_value=fuel.lower_heating_value)
    wall_heat = WallHeatSpec(head_area_factor=wh.head_area_factor,
                             piston_area_factor=wh.piston_area_factor,
                             head_temperature=wh.head_temperature,
                             piston_temperature=wh.piston_temperature,
                             liner_temperature=wh.liner_temperature,
                             polytropic_exponent=wh.polytropic_exponent,
                             multiplier=wh.multiplier)
    fr = spec.friction
    friction = ChenFlynnFriction(constant=fr.constant, peak_pressure_factor=fr.peak_pressure_factor,
                                 speed_factor=fr.speed_factor,
                                 speed_squared_factor=fr.speed_squared_factor)
    ic = spec.intercooler
    intercooler = IntercoolerSpec(effectiveness=ic.effectiveness,
                                  coolant_temperature=ic.coolant_temperature,
                                  pressure_loss=ic.pressure_loss,
                                  reference_mass_flow=ic.reference_mass_flow,
                                  reference_density=ic.reference_density)
    th = spec.throttle
    throttle = Throttle(diameter=th.diameter, closed_angle=th.closed_angle,
                        leakage_area=th.leakage_area, opening_points=th.opening,
                        discharge_coefficients=th.discharge_coefficient,
                        pedal_points=th.pedal, opening_for_pedal=th.pedal_opening,
                        time_constant=th.time_constant)
    tc, bc = spec.turbocharger, spec.boost_control
    base = path.parent if path is not None else None
    controller = BoostController(
        proportional_gain=bc.proportional_gain, integral_gain=bc.integral_gain,
        feedforward=bc.feedforward, time_constant=bc.time_constant, pedal_start=bc.pedal_start,
        speed_points=bc.speed, target_pressure=bc.target_pressure)
    turbo = Turbocharger(
        compressor=_turbo_map(CompressorMap, base, tc.compressor_map,
                              "turbocharger.compressor_map", path),
        turbine=_turbo_map(TurbineMap, base, tc.turbine_map, "turbocharger.turbine_map", path),
        inertia=tc.inertia, friction_power=tc.friction_power,
        reference_speed=tc.reference_speed, initial_speed=tc.initial_speed,
        minimum_speed=tc.minimum_speed, wastegate_area=tc.wastegate_area,
        controller=controller)
    num = spec.numerics
    numerics = NumericsSpec(cell_length=num.cell_length, cfl=num.cfl,
                            max_crank_step=num.max_crank_step, output_step=num.output_step,
                            limiter=num.limiter)
    pipes, vols = spec.pipes, spec.volumes
    return EngineParameters(
        name=spec.meta.name, description=spec.meta.description,
        source="" if source is None else str(source),
        cylinders=geo.cylinders, firing_order=tuple(geo.firing_order), crank=crank,
        crankcase_pressure=geo.crankcase_pressure,
        intake_valves=_valves(spec.intake_valves), exhaust_valves=_valves(spec.exhaust_valves),
        combustion=combustion, gas=gas, wall_heat=wall_heat, friction=friction,
        ambient_pressure=spec.ambient.pressure, ambient_temperature=spec.ambient.temperature,
        air_filter_loss=spec.air_filter.pressure_loss,
        air_filter_reference_flow=spec.air_filter.reference_mass_flow,
        compressor_outlet_volume=vols.compressor_outlet, intercooler=intercooler,
        intercooler_outlet_volume=vols.intercooler_outlet, charge_pipe=_pipe(pipes.charge),
        throttle=throttle, plenum_volume=vols.intake_plenum,
        intake_runner=_pipe(pipes.intake_runner), exhaust_runner=_pipe(pipes.exhaust_runner),
        exhaust_path_cylinders=tuple(tuple(p) for p in spec.exhaust.path_cylinders),
        collector_volume=vols.exhaust_collector, exhaust_path=_pipe(pipes.exhaust_path),
        turbine_outlet_volume=vols.turbine_outlet, downpipe=_pipe(pipes.downpipe),
        tail_effective_area=spec.exhaust.tail_effective_area, turbocharger=turbo,
        numerics=numerics, sources=tuple(spec.meta.sources))


def _load_file(path: Path) -> EngineParameters:
    return engine_from_dict(read_toml(path, "engine"), source=path)


def _load_builtin(name: str) -> EngineParameters:
    if name == "three-cylinder":
        return derive_three_cylinder(_load_builtin("six-cylinder"))
    path = REGISTRY.files()[name] if name not in BUILTIN_FILES else BUILTIN_FILES[name]
    try:
        stat = path.stat()
    except OSError:
        return _load_file(path)  # reports the unreadable file
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    if key not in _PARSED:
        _PARSED[key] = _load_cached(path)
    return _PARSED[key]


def _disk_cache_file(path: Path, raw: bytes) -> Path | None:
    """Where the parsed engine file ``path`` (content ``raw``) of the package's data folder is
    cached between processes (:mod:`drivetrain.io.parse_cache`), keyed also by every other
    file of that folder (the turbocharger maps it reads) and the engine package's sources;
    ``None`` for a file elsewhere (parsed every time)."""
    from drivetrain.io.parse_cache import cache_file, package_sources

    if path.resolve().parent != DATA_DIR.resolve():
        return None
    inputs = [p for p in sorted(DATA_DIR.iterdir()) if p.is_file() and p != path]
    return cache_file("engines", path, raw, package_sources(
        "engine/*.py", "units.py", "errors.py", "stored.py", "io/toml_files.py",
        "io/parse_cache.py"), inputs)


def _load_cached(path: Path) -> EngineParameters:
    """A built-in engine file, from the between-process cache when it is valid (the parse
    imports pint and pydantic: ~0.5 s in a fresh process, the cached entry under 1 ms), else
    parsed and cached."""
    from drivetrain.io.parse_cache import load_cached

    return load_cached(path, EngineParameters, _load_file, _disk_cache_file)


def load_parameters(name_or_path: str | Path) -> EngineParameters:
    """Read an engine by built-in name (``"six-cylinder"``, ``"three-cylinder"``, or one
    registered under the entry-point group ``drivetrain.engines``) or from a TOML file.

    Parameters
    ----------
    name_or_path
        The built-in name or the path of an engine TOML file.

    Raises
    ------
    ParameterError
        ``unknown engine 'x'; known: ...`` for an unknown name; for a missing file, a binary
        file, a TOML syntax error or any invalid entry, naming the file, the key, the value, the
        expected unit and the reason.
    """
    found = REGISTRY.resolve(name_or_path)
    if isinstance(found, str):
        return _load_builtin(found)
    return _load_file(found)


def builtin_engines() -> tuple[str, ...]:
    """Names of the built-in engines: the data folder's, the derived three-cylinder, then those
    of the entry-point group ``drivetrain.engines``."""
    return REGISTRY.names()


def derive_three_cylinder(six: EngineParameters) -> EngineParameters:
    """Derive the three-cylinder engine from the six-cylinder, as the paper §4.5 does.

    * remove three cylinders -- those of the second exhaust path (4, 5, 6 of the in-line six,
      which fire at 120, 360 and 600 deg, so the remaining 1-3-2 still fire every 240 deg);
    * remove one of the two parallel paths (its exhaust collector, passage and turbine scroll);
    * halve the parts with one common path: throttle cross section, intake plenum volume, the
      charge-air volumes and pipe cross-section, the intercooler flow rating, the air filter
      rating, the turbine outlet volume, the exhaust pipe cross-section and tail area, the
      wastegate area, and the turbocharger itself (map flows, rotor inertia, bearing friction),
      so that pressures and temperatures at equal engine speed stay those of the six-cylinder.
    """
    if six.exhaust_paths != 2 or six.cylinders % 2:
        raise ParameterError("the derivation needs an engine with two exhaust paths",
                             source=six.source, key="exhaust.path_cylinders")
    keep = six.exhaust_path_cylinders[0]
    order = tuple(c for c in six.firing_order if c in keep)
    renumber = {old: new for new, old in enumerate(sorted(keep), start=1)}
    half = 0.5
    th = six.throttle
    tc = six.turbocharger
    ic = six.intercooler
    return replace(
        six,
        name="three-cylinder",
        description=f"derived from {six.name} (paper §4.5): three cylinders and one exhaust "
                    "path removed, common parts halved",
        cylinders=len(keep),
        firing_order=tuple(renumber[c] for c in order),
        exhaust_path_cylinders=(tuple(renumber[c] for c in keep),),
        throttle=replace(th, diameter=th.diameter * math.sqrt(half),
                         leakage_area=th.leakage_area * half),
        plenum_volume=six.plenum_volume * half,
        compressor_outlet_volume=six.compressor_outlet_volume * half,
        intercooler_outlet_volume=six.intercooler_outlet_volume * half,
        intercooler=replace(ic, reference_mass_flow=ic.reference_mass_flow * half),
        charge_pipe=six.charge_pipe.with_area_factor(half),
        air_filter_reference_flow=six.air_filter_reference_flow * half,
        turbine_outlet_volume=six.turbine_outlet_volume * half,
        downpipe=six.downpipe.with_area_factor(half),
        tail_effective_area=six.tail_effective_area * half,
        turbocharger=replace(tc, compressor=tc.compressor.scaled(half),
                             turbine=tc.turbine.scaled(half), inertia=tc.inertia * half,
                             friction_power=tc.friction_power * half,
                             wastegate_area=tc.wastegate_area * half),
    )
