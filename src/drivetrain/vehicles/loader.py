"""Loading vehicle parameter files and the registry of built-in parameter sets.

Built-in sets live in ``drivetrain/vehicles/data/<name>.toml``; third-party packages add their own
through the entry-point group ``drivetrain.vehicles`` (each entry point resolves to the path of a
TOML file), as PyBaMM does for its parameter sets.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from drivetrain.errors import ModificationError, ParameterError
from drivetrain.io.parse_cache import cache_file, load_cached, package_sources
from drivetrain.io.toml_files import Registry, read_toml, translate
from drivetrain.network import GROUND, Network, NetworkError
from drivetrain.vehicles.limits import check_range
from drivetrain.vehicles.vehicle import (
    _CHASSIS_UNITS,
    EngineData,
    ParameterInfo,
    UseCase,
    Value,
    Vehicle,
    _Topology,
)

__all__ = ["available_vehicles", "load_vehicle", "vehicle_from_dict"]

ENTRY_POINT_GROUP = "drivetrain.vehicles"


REGISTRY = Registry("vehicle", "drivetrain.vehicles", ENTRY_POINT_GROUP)
"""The package's data files and the entry points (scanned once, only for a name that is not in
the data folder: the scan costs ~40 ms)."""
_PARSED: dict[tuple[str, int, int], Vehicle] = {}
"""Parsed built-in vehicles by (path, mtime_ns, size). A Vehicle is immutable (its mappings are
read-only views), so the same instance is handed out again."""


def _disk_cache_file(path: Path, raw: bytes) -> Path | None:
    """Where the parsed built-in ``path`` with content ``raw`` is cached between processes
    (:mod:`drivetrain.io.parse_cache`): keyed by the file and the source of every module that
    turns a file into a :class:`Vehicle` (vehicles, network, units, errors, the TOML reader)."""
    return cache_file("vehicles", path, raw, package_sources(
        "vehicles/*.py", "network/*.py", "units.py", "errors.py", "io/toml_files.py",
        "io/parse_cache.py"))


def _load_builtin(path: Path) -> Vehicle:
    """A built-in file, from the between-process cache when it is valid (parsing with pydantic
    and pint costs ~0.5 s of imports in a fresh process), else parsed and cached."""
    return load_cached(path, Vehicle, _load_file, _disk_cache_file)


def available_vehicles() -> list[str]:
    """Names of the built-in (and entry-point registered) vehicle parameter sets."""
    return sorted(REGISTRY.files())


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load a vehicle by built-in name (e.g. ``"reference-6cyl"``) or from a TOML file.

    Parameters
    ----------
    name_or_path
        A built-in name (:func:`available_vehicles`) or the path of a vehicle TOML file.

    Raises
    ------
    ParameterError
        For a missing file, a TOML syntax error or any invalid entry; the message names the file,
        the key, the value, the expected unit and the reason.
    """
    found = REGISTRY.resolve(name_or_path)
    if isinstance(found, str):
        path = REGISTRY.files()[found] if found not in REGISTRY.data_files() else \
            REGISTRY.data_files()[found]
        try:
            stat = path.stat()
        except OSError:
            stat = None
        key = (str(path), stat.st_mtime_ns, stat.st_size) if stat else None
        if key is not None and key in _PARSED:
            return _PARSED[key]
        vehicle = _load_builtin(path)
        if key is not None:
            _PARSED[key] = vehicle
        return vehicle
    return _load_file(found)


def _load_file(path: Path) -> Vehicle:
    return vehicle_from_dict(read_toml(path, "vehicle"), source=path)


def vehicle_from_dict(data: Mapping[str, Any], source: Path | str | None = None) -> Vehicle:
    """Validate a parsed vehicle file and build the :class:`Vehicle`.

    Parameters
    ----------
    data
        The parsed TOML (values with units as strings, as in a vehicle file).
    source
        The file the data came from, named in error messages.
    """
    from pydantic import ValidationError

    from drivetrain.vehicles.brakes import parse_brakes
    from drivetrain.vehicles.mount import parse_mount
    from drivetrain.vehicles.schema import VehicleFile

    try:
        spec = VehicleFile.model_validate(data)
    except ValidationError as exc:
        raise translate(exc, source) from None
    path = Path(source) if source is not None else None
    limits = ({kind: value for kind, value in dict(spec.limits).items() if value is not None}
              if spec.limits is not None else {})
    _check_ranges(spec, data, limits, path)
    _check_nodes(spec, path)

    per_gear_lengths = {
        f"springs.{n}.stiffness": len(s.stiffness) for n, s in spec.springs.items()
        if isinstance(s.stiffness, list)
    } | {f"gears.{n}.ratio": len(g.ratio) for n, g in spec.gears.items()
         if isinstance(g.ratio, list)}
    if len(set(per_gear_lengths.values())) > 1:
        key, length = max(per_gear_lengths.items(), key=lambda kv: kv[1])
        raise ParameterError(
            "per-gear lists differ in length: "
            + ", ".join(f"{k} has {v}" for k, v in per_gear_lengths.items()),
            source=path, key=key, value=length, expected="one entry per gear, the same count")
    n_gears = next(iter(per_gear_lengths.values()), 1)
    gear_names = tuple(spec.gear_names) or tuple(str(i) for i in range(1, n_gears + 1))
    if len(gear_names) != n_gears:
        raise ParameterError(f"gives {len(gear_names)} names for {n_gears} gears", source=path,
                             key="gear_names", value=spec.gear_names)

    info: dict[str, ParameterInfo] = {}
    values: dict[str, Value] = {}

    def per_gear(value: float | list[float]) -> tuple[bool, Value]:
        return (True, tuple(value)) if isinstance(value, list) else (False, value)

    names: set[str] = set()
    for section, entries in (("inertias", spec.inertias), ("springs", spec.springs),
                             ("gears", spec.gears), ("differentials", spec.differentials)):
        for name in entries:
            if name in names:
                raise ParameterError(f"name '{name}' is used by two elements", source=path,
                                     key=f"{section}.{name}")
            names.add(name)
    for name, entry in spec.inertias.items():
        info[name] = ParameterInfo(name, "inertia", "kg*m^2", entry.title, entry.group,
                                   entry.source)
        values[name] = entry.value
    for name, spring in spec.springs.items():
        is_per_gear, value = per_gear(spring.stiffness)
        info[name] = ParameterInfo(name, "stiffness", "N*m/rad", spring.title, spring.group,
                                   spring.source, per_gear=is_per_gear)
        values[name] = value
        info[f"{name}.damping"] = ParameterInfo(f"{name}.damping", "damping", "N*m*s/rad",
                                                f"damping of {spring.title or name}",
                                                spring.group, positive=False)
        values[f"{name}.damping"] = spring.damping
    for name, gear in spec.gears.items():
        is_per_gear, value = per_gear(gear.ratio)
        info[name] = ParameterInfo(name, "ratio", "", gear.title, "", gear.source,
                                   per_gear=is_per_gear)
        values[name] = value
    if spec.chassis is not None:
        for key, unit in _CHASSIS_UNITS.items():
            info[f"chassis.{key}"] = ParameterInfo(
                f"chassis.{key}", "chassis", unit, key.replace("_", " "),
                positive=key not in ("rolling_resistance", "drag_area"))
            values[f"chassis.{key}"] = getattr(spec.chassis, key)
    if spec.tire is not None:
        for i in range(13):
            info[f"tire.b{i}"] = ParameterInfo(f"tire.b{i}", "tire", "",
                                               f"magic formula coefficient b{i}",
                                               positive=(i == 0))
            values[f"tire.b{i}"] = getattr(spec.tire, f"b{i}")
        info["tire.slip_speed_floor"] = ParameterInfo("tire.slip_speed_floor", "tire", "m/s",
                                                      "slip regularisation speed")
        values["tire.slip_speed_floor"] = spec.tire.slip_speed_floor
        if spec.tire.relaxation_length is not None:
            for key, unit in (("relaxation_length", "m"), ("low_speed_damping", "s"),
                              ("low_speed", "m/s")):
                info[f"tire.{key}"] = ParameterInfo(f"tire.{key}", "tire", unit,
                                                    key.replace("_", " "))
                values[f"tire.{key}"] = getattr(spec.tire, key)

    nonlinear = _nonlinear_springs(spec, path)
    if spec.tire is not None and spec.tire.relaxation_length is not None:
        nonlinear["tire"] = {"relaxation_length": float(spec.tire.relaxation_length)}

    topology = _Topology(
        inertia_nodes=MappingProxyType({n: n for n in spec.inertias}),
        wheels=MappingProxyType({n: e.wheel for n, e in spec.inertias.items() if e.wheel}),
        springs=MappingProxyType({n: s.between for n, s in spec.springs.items()}),  # a pair
        gears=MappingProxyType({n: (g.input, g.output) for n, g in spec.gears.items()}),
        differentials=MappingProxyType(
            {n: (d.carrier, *d.outputs) for n, d in spec.differentials.items()}),
    )
    engine = EngineData(spec.engine.cylinders, spec.engine.strokes, spec.engine.idle_speed,
                        spec.engine.max_speed, spec.engine.torque_node, spec.engine.title,
                        tuple(spec.engine.extra_orders))
    modifications = {
        name: (m, "") if isinstance(m, str) else (m.expression, m.title)
        for name, m in spec.modifications.items()
    }
    use_cases = {
        name: UseCase(name, u.gear, u.mode, u.objective, u.title)
        for name, u in spec.use_cases.items()
    }
    mount = parse_mount(spec.mount, path, gears=spec.gears, names=names)
    if mount is not None:  # block, mount, mount.damping join the namespace
        mount_info, mount_values = mount.parameters()
        info |= mount_info
        values |= mount_values
    vehicle = Vehicle(
        name=spec.name, title=spec.title, description=spec.description, source=spec.source,
        engine=engine, topology=topology, info=MappingProxyType(info),
        values=MappingProxyType(values), n_gears=n_gears, gear_names=gear_names,
        driven_axle=spec.chassis.driven_axle if spec.chassis else "rear",
        modifications=MappingProxyType(modifications), use_cases=MappingProxyType(use_cases),
        path=path, free=spec.free, limits=MappingProxyType(limits),
        mount=mount, brakes=parse_brakes(spec.brakes, path, nodes=spec.inertias,
                                                wheels=[name for name, entry in
                                                        spec.inertias.items() if entry.wheel]),
        available_nonlinear=MappingProxyType(nonlinear))
    _check_consistency(vehicle, path)
    return vehicle


def _nonlinear_springs(spec: Any, path: Path | None) -> dict[str, dict[str, Any]]:
    """The non-linear laws of the springs (backlash, curve, clutch) as keyword arguments of
    :class:`drivetrain.network.Spring`; curve torques per unit of the spring's stiffness, so
    that a modification of the stiffness scales the curve (its slope around zero is the linear
    value, checked here)."""
    out: dict[str, dict[str, Any]] = {}
    for name, entry in spec.springs.items():
        key = f"springs.{name}"
        laws: dict[str, Any] = {}
        if entry.lash > 0.0:
            laws["lash"] = float(entry.lash)
        if entry.characteristic is not None and isinstance(entry.stiffness, list):
            raise ParameterError("a characteristic needs one stiffness, not one per gear",
                                 source=path, key=f"{key}.stiffness", value=entry.stiffness,
                                 expected="N*m/rad")
        if laws and (entry.characteristic is not None or entry.clutch is not None):
            raise ParameterError("backlash combines only with a linear spring", source=path,
                                 key=f"{key}.lash", value=entry.lash, expected="rad")
        ch = entry.characteristic
        if ch is not None:
            ckey = f"{key}.characteristic"
            a = np.asarray(ch.angle, dtype=float)
            t = np.asarray(ch.torque, dtype=float)
            if a.size != t.size or a.size < 2:
                raise ParameterError("angle and torque need the same number (>= 2) of points",
                                     source=path, key=f"{ckey}.torque", value=list(ch.torque),
                                     expected=f"{a.size} values in N*m")
            if ch.symmetric:
                if a[0] != 0.0 or t[0] != 0.0:
                    raise ParameterError("a symmetric curve starts at (0 rad, 0 N*m)",
                                         source=path, key=f"{ckey}.angle", value=list(ch.angle),
                                         expected="first angle 0 rad, first torque 0 N*m")
                a = np.concatenate([-a[:0:-1], a])
                t = np.concatenate([-t[:0:-1], t])
            if np.any(np.diff(a) <= 0.0) or np.any(np.diff(t) <= 0.0):
                raise ParameterError("angles and torques must both ascend", source=path,
                                     key=f"{ckey}.angle", value=list(ch.angle),
                                     expected="ascending angles in rad, ascending torques")
            i = int(np.clip(np.searchsorted(a, 0.0, side="right") - 1, 0, a.size - 2))
            # the stage(s) around zero: the segment holding 0, and the one before if 0 is a point
            stages = [i - 1, i] if (a[i] == 0.0 and i > 0) else [i]
            slopes = [(t[s + 1] - t[s]) / (a[s + 1] - a[s]) for s in stages]
            c = float(entry.stiffness)
            slope = max(slopes, key=lambda x: abs(x - c))
            if abs(slope - c) > 1e-6 * c:
                # refused when the laws are activated (Vehicle.with_nonlinear_elements): the
                # linear chain alone stays usable with an edited stiffness
                laws["error"] = ParameterError(
                    f"the stage around zero twist has the slope {slope:.6g} N*m/rad, but the "
                    f"linear value (stiffness) is {c:.6g} N*m/rad: the linear analyses use the "
                    "stiffness, so the two must agree", source=path, key=f"{ckey}.torque",
                    value=list(ch.torque), expected=f"a first stage of {c:.6g} N*m/rad")
            # the stage around zero is the linear value exactly (agreeing within 1e-6 above);
            # a curve through the origin there has T = c z on it
            through = abs(t[i] - c * a[i]) <= 1e-6 * c * max(abs(a[i]), abs(a[i + 1]))
            if through:
                for s_ in stages:
                    t[s_:s_ + 2] = c * a[s_:s_ + 2]
            else:
                t[i + 1] = t[i] + c * (a[i + 1] - a[i])
            laws["curve_angle"] = tuple(a.tolist())
            laws["curve_torque_per_stiffness"] = tuple((t / c).tolist())
            if ch.friction > 0.0:
                node = ch.friction_node or entry.between[0]
                if node not in spec.inertias:
                    raise ParameterError("names no inertia", source=path,
                                         key=f"{ckey}.friction_node", value=node)
                laws["friction"] = {"capacity": (float(ch.friction),), "times": (0.0,),
                                    "static_ratio": 1.0, "series": False,
                                    "stiffness": float(ch.friction_stiffness),
                                    "kappa": float(ch.friction_growth), "speed_node": node}
        cl = entry.clutch
        if cl is not None:
            ckey = f"{key}.clutch"
            if len(cl.engagement) != len(cl.engagement_time):
                raise ParameterError("engagement and engagement_time differ in length",
                                     source=path, key=f"{ckey}.engagement",
                                     value=list(cl.engagement),
                                     expected=f"{len(cl.engagement_time)} values 0..1")
            if any(not 0.0 <= e <= 1.0 for e in cl.engagement):
                raise ParameterError("the engagement is normalised", source=path,
                                     key=f"{ckey}.engagement", value=list(cl.engagement),
                                     expected="values within 0 .. 1")
            if np.any(np.diff(cl.engagement_time) <= 0.0):
                raise ParameterError("must ascend", source=path, key=f"{ckey}.engagement_time",
                                     value=list(cl.engagement_time), expected="s, ascending")
            if cl.static_to_kinetic < 1.0:
                raise ParameterError("static capacity below the kinetic one", source=path,
                                     key=f"{ckey}.static_to_kinetic", value=cl.static_to_kinetic,
                                     expected="a ratio >= 1")
            laws["friction"] = {
                "capacity": tuple(float(cl.capacity) * e for e in cl.engagement),
                "times": tuple(float(x) for x in cl.engagement_time),
                "static_ratio": float(cl.static_to_kinetic), "series": True}
        if laws:
            out[name] = laws
    return out


def _raw(data: Mapping[str, Any], *keys: str | int) -> object:
    """The value as written in the file at ``keys`` (None if absent)."""
    node: Any = data
    for key in keys:
        try:
            node = node[key]
        except (KeyError, IndexError, TypeError):
            return None
    return node


def _check_ranges(spec: Any, data: Mapping[str, Any],
                  limits: Mapping[str, tuple[float, float]], path: Path | None) -> None:
    """Refuse torsional values outside the sensible ranges (:mod:`drivetrain.vehicles.limits`)."""
    for name, entry in spec.inertias.items():
        check_range("inertia", entry.value, limits, source=path, key=f"inertias.{name}.value",
                    given=_raw(data, "inertias", name, "value"))
    for name, entry in spec.springs.items():
        stiffness = entry.stiffness if isinstance(entry.stiffness, list) else [entry.stiffness]
        per_gear = isinstance(entry.stiffness, list)
        for i, value in enumerate(stiffness):
            key = f"springs.{name}.stiffness" + (f"[{i}]" if per_gear else "")
            raw = _raw(data, "springs", name, "stiffness", *((i,) if per_gear else ()))
            check_range("stiffness", value, limits, source=path, key=key, given=raw)
        check_range("damping", entry.damping, limits, source=path,
                    key=f"springs.{name}.damping", given=_raw(data, "springs", name, "damping"))
    for name, entry in spec.gears.items():
        ratios = entry.ratio if isinstance(entry.ratio, list) else [entry.ratio]
        per_gear = isinstance(entry.ratio, list)
        for i, value in enumerate(ratios):
            key = f"gears.{name}.ratio" + (f"[{i}]" if per_gear else "")
            check_range("ratio", value, limits, source=path, key=key,
                        given=_raw(data, "gears", name, "ratio", *((i,) if per_gear else ())))


def _check_nodes(spec: Any, path: Path | None) -> None:
    """Every node a spring names is an inertia, ground, or tied by a gear or differential."""
    rigid = {GROUND} | set(spec.inertias)
    for gear in spec.gears.values():
        rigid |= {gear.input, gear.output}
    for diff in spec.differentials.values():
        rigid |= {diff.carrier, *diff.outputs}
    for name, spring in spec.springs.items():
        for node in spring.between:
            if node in rigid:
                continue
            close = difflib.get_close_matches(node, sorted(rigid), n=2)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            raise ParameterError(
                f"spring '{name}' joins the unknown node '{node}': no inertia has that name and "
                f"no gear or differential ties it{hint} (known nodes: "
                f"{', '.join(sorted(rigid))})",
                source=path, key=f"springs.{name}.between", value=list(spring.between),
                expected="names of inertias, 'ground', or nodes of gears and differentials")


def _check_consistency(vehicle: Vehicle, path: Path | None) -> None:
    """Cross-field checks: the network is valid in every gear, nodes exist, names resolve."""
    try:
        network: Network = vehicle.network(1)
    except NetworkError as exc:
        raise ParameterError(f"the elements do not form a valid network: {exc}",
                             source=path) from None
    if vehicle.engine.torque_node not in network.nodes:
        raise ParameterError("names no node of the network", source=path,
                             key="engine.torque_node", value=vehicle.engine.torque_node,
                             expected=f"one of {', '.join(network.dofs)}")
    if vehicle.wheel_nodes:
        try:
            vehicle.simplified(1)
        except NetworkError as exc:
            raise ParameterError(f"the simplified chain is not valid: {exc}", source=path) from None
    if not vehicle.free:
        _check_not_free(vehicle, network, path)
    for name, (expression, _) in vehicle.modifications.items():
        try:
            vehicle.modify(expression)
        except (ModificationError, ParameterError) as exc:
            raise ParameterError(f"invalid modification: {exc}", source=path,
                                 key=f"modifications.{name}", value=expression) from None
    for name, case in vehicle.use_cases.items():
        if not 1 <= case.gear <= vehicle.n_gears:
            raise ParameterError(f"gear does not exist: the vehicle has gears 1..{vehicle.n_gears}",
                                 source=path, key=f"use_cases.{name}.gear", value=case.gear,
                                 expected=f"1..{vehicle.n_gears}")
        chain = vehicle.analysed_chain(case.gear)
        n_modes = chain.n_dofs - chain.rigid_body_modes
        if isinstance(case.mode, int) and not 1 <= case.mode <= n_modes:
            raise ParameterError("mode does not exist", source=path, key=f"use_cases.{name}.mode",
                                 value=case.mode, expected=f"1..{n_modes}")


def _check_not_free(vehicle: Vehicle, network: Network, path: Path | None) -> None:
    """No floating inertia, no rigid-body mode in the analysed chain, unless ``free = true``."""
    anchor = vehicle.engine.torque_node
    floating = network.floating_inertias(anchor)
    if floating:
        name = floating[0]
        others = f" (also: {', '.join(floating[1:])})" if len(floating) > 1 else ""
        raise ParameterError(
            f"inertia '{name}' is not connected to the rest of the drivetrain{others}: no chain "
            f"of springs, gears and differentials joins it to the engine node '{anchor}', so it "
            "would add a 0 Hz mode and shift the mode numbers (mode 1 would not be shuffle). "
            "Join it with a spring, or set free = true at the top of the file if the drivetrain "
            "is meant to be free",
            source=path, key=f"inertias.{name}", value=name)
    for gear in range(1, vehicle.n_gears + 1):
        chain = vehicle.analysed_chain(gear)
        rigid = chain.rigid_body_modes
        if rigid:
            where = ("the simplified chain (rims fixed)" if vehicle.wheel_nodes else
                     "the network (no inertia is marked as a rim with wheel = ...)")
            raise ParameterError(
                f"{where} has {rigid} rigid-body mode(s) in gear {gear}: nothing ties it to "
                "ground, so 0 Hz modes would shift the mode numbers. Mark the rims (wheel = "
                "\"rear right\"), join a node to ground, or set free = true if the drivetrain "
                "is meant to be free",
                source=path, key="free", value=False)
