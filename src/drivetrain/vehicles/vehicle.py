"""The vehicle: a validated parameter set and the networks it defines.

A :class:`Vehicle` holds the topology (which element joins which nodes), the titles and sources, and
the values of all named parameters in SI units in one flat namespace:

============================  =================================  ==============
name                          meaning                            unit
============================  =================================  ==============
``j3``                        inertia                            kg*m^2
``c2``                        spring stiffness                   N*m/rad
``c2.damping``                damping of spring ``c2``           N*m*s/rad
``u3``                        gear ratio                         1
``c3[5]``, ``u3[1]``          per-gear value of gear 5, 1        as above
``chassis.mass``              a chassis value                    as in schema
``tire.b3``                   a tire coefficient                 1
============================  =================================  ==============

Per-gear parameters (the gearbox ratio ``u3`` and the gear-mesh stiffness ``c3`` of the paper) hold
one value per gear; the engaged gear picks one when a network is built.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from drivetrain.errors import ModificationError, ParameterError, plain
from drivetrain.network import (
    Differential,
    Friction,
    Gear,
    Ground,
    Inertia,
    Network,
    Spring,
)
from drivetrain.stored import stored_type
from drivetrain.vehicles.limits import check_range

if TYPE_CHECKING:
    from drivetrain.vehicles.brakes import Brakes
    from drivetrain.vehicles.mount import Mount

__all__ = [
    "Chassis",
    "EngineData",
    "ParameterInfo",
    "Tire",
    "UseCase",
    "Vehicle",
]

Value = float | tuple[float, ...]


@stored_type
@dataclass(frozen=True)
class ParameterInfo:
    """What a named parameter is: its kind, SI unit, title and whether it is per gear."""

    name: str
    kind: str
    """``"inertia"``, ``"stiffness"``, ``"damping"``, ``"ratio"``, ``"chassis"`` or ``"tire"``."""
    unit: str
    title: str = ""
    group: str = ""
    source: str = ""
    per_gear: bool = False
    positive: bool = True


@stored_type
@dataclass(frozen=True)
class EngineData:
    """Engine data of the drivetrain analysis: cylinders (firing order ``z/2`` for a
    four-stroke), speed range and the node on which the engine torque acts.

    Parameters
    ----------
    cylinders
        Number of cylinders ``z``.
    strokes
        2 or 4.
    idle_speed, max_speed
        Engine speed range [rad/s].
    torque_node
        The node on which the engine torque acts.
    title
        Description.
    extra_orders
        Further engine orders [1/rev] of interest (Campbell diagram), besides the firing order.
    """

    cylinders: int
    strokes: int
    idle_speed: float
    """[rad/s]"""
    max_speed: float
    """[rad/s]"""
    torque_node: str
    title: str = ""
    extra_orders: tuple[float, ...] = ()
    """Further engine orders of interest (Campbell diagram), besides the firing order."""

    @property
    def firing_order(self) -> float:
        """Main excitation order: ``z / 2`` for a four-stroke, ``z`` for a two-stroke engine."""
        return self.cylinders * 2.0 / self.strokes

    @property
    def idle_rpm(self) -> float:
        return self.idle_speed * 30.0 / math.pi

    @property
    def max_rpm(self) -> float:
        return self.max_speed * 30.0 / math.pi


@stored_type
@dataclass(frozen=True)
class UseCase:
    """An operating case of the methodology: a gear, a mode and the wanted direction.

    Parameters
    ----------
    name
        Name of the use case (``"shuffle"``).
    gear
        Gear number, 1 first.
    mode
        Mode number (1 = lowest elastic mode) or a label that only one mode carries.
    objective
        ``"raise"`` or ``"lower"`` the mode's frequency.
    title
        Description for tables and legends.
    """

    name: str
    gear: int
    mode: int | str
    objective: str
    title: str = ""


@stored_type
@dataclass(frozen=True)
class Chassis:
    """Longitudinal vehicle data (paper Figure 2, eq. (5)), SI units.

    Parameters
    ----------
    mass
        Vehicle mass [kg].
    cg_height
        Height of the centre of gravity ``h`` [m].
    cg_to_front_axle, cg_to_rear_axle
        Distances ``l_f``, ``l_r`` of the centre of gravity to the axles [m].
    wheel_radius
        Rolling radius [m].
    drag_area
        Drag coefficient times frontal area ``c_d A`` [m^2].
    air_density
        [kg/m^3].
    rolling_resistance
        Rolling-resistance coefficient [1].
    gravity
        Gravitational acceleration [m/s^2].
    front_wheel_inertia
        Spin inertia of one non-driven wheel (rim and tire) [kg*m^2].
    driven_axle
        ``"rear"`` or ``"front"``.
    """

    mass: float
    cg_height: float
    cg_to_front_axle: float
    cg_to_rear_axle: float
    wheel_radius: float
    drag_area: float
    air_density: float
    rolling_resistance: float
    gravity: float
    front_wheel_inertia: float
    driven_axle: str

    @property
    def wheelbase(self) -> float:
        return self.cg_to_front_axle + self.cg_to_rear_axle


@stored_type
@dataclass(frozen=True)
class Tire:
    """Pacejka & Bakker magic-formula coefficients (see :class:`~.schema.TireSection`).

    Parameters
    ----------
    b
        The 13 coefficients ``b0 .. b12`` (tire load in kN, slip in percent, force in N).
    slip_speed_floor
        Slip-speed floor of the regularised slip [m/s] (paper eq. (4)).
    """

    b: tuple[float, ...]
    slip_speed_floor: float


_CHASSIS_UNITS = {
    "mass": "kg",
    "cg_height": "m",
    "cg_to_front_axle": "m",
    "cg_to_rear_axle": "m",
    "wheel_radius": "m",
    "drag_area": "m^2",
    "air_density": "kg/m^3",
    "rolling_resistance": "",
    "gravity": "m/s^2",
    "front_wheel_inertia": "kg*m^2",
}


@stored_type
@dataclass(frozen=True)
class _Topology:
    """Which element joins which nodes; fixed for a vehicle, values live elsewhere."""

    inertia_nodes: Mapping[str, str]
    wheels: Mapping[str, str]
    springs: Mapping[str, tuple[str, str]]
    gears: Mapping[str, tuple[str, str]]
    differentials: Mapping[str, tuple[str, str, str]]

    def __reduce__(self) -> tuple:
        # read-only mapping views do not pickle: store dicts, restore the views
        return (_restore, (_Topology, {f.name: dict(getattr(self, f.name)) for f in fields(self)}))


_MAPPING_FIELDS = ("info", "values", "modifications", "use_cases", "limits", "nonlinear",
                   "available_nonlinear")


def _restore(cls: type, state: dict) -> object:
    """Rebuild a pickled :class:`_Topology` or :class:`Vehicle` with read-only mappings."""
    names = _MAPPING_FIELDS if cls is Vehicle else tuple(state)
    frozen = {k: MappingProxyType(v) if k in names else v for k, v in state.items()}
    return cls(**frozen)


@stored_type
@dataclass(frozen=True)
class Vehicle:
    """A vehicle parameter set.

    Build one with :func:`drivetrain.vehicles.load_vehicle`; derive variants with
    :meth:`modify`. Instances are immutable.
    """

    name: str
    title: str
    description: str
    source: str
    engine: EngineData
    topology: _Topology
    info: Mapping[str, ParameterInfo]
    values: Mapping[str, Value]
    n_gears: int
    gear_names: tuple[str, ...]
    driven_axle: str = "rear"
    modifications: Mapping[str, tuple[str, str]] = field(default_factory=dict)
    """name -> (expression, title)"""
    use_cases: Mapping[str, UseCase] = field(default_factory=dict)
    path: Path | None = None
    applied: tuple[str, ...] = ()
    """Modification expressions applied to the loaded file, in order."""
    free: bool = False
    """The file says the drivetrain is meant to be free (rigid-body modes allowed)."""
    limits: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    """The file's overrides of the sensible ranges (:mod:`drivetrain.vehicles.limits`)."""
    mount: Mount | None = None
    """The powertrain block on its mounts (``[mount]``, :mod:`drivetrain.vehicles.mount`);
    ``None``: no block, the old networks."""
    brakes: Brakes | None = None
    """The wheel brakes (``[brakes]``, :mod:`drivetrain.vehicles.brakes`); never in
    :meth:`network` (released they carry nothing): manoeuvres add them."""
    nonlinear: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """The *active* non-linear laws by spring name (backlash, torque-angle curve, clutch): used
    by the time simulation; the linear analyses use each spring's linear value (contact
    engaged, clutch locked, the stage around zero twist). Empty after loading: activate the
    file's laws with :meth:`with_nonlinear_elements`."""
    available_nonlinear: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """The non-linear laws the file describes (active or not)."""
    _networks: dict[tuple[str, int], Network] = field(
        default_factory=dict, init=False, repr=False, compare=False)
    """Networks built from this (immutable) vehicle, by (kind, gear); a modified vehicle is a
    new instance with an empty cache. Treat the cached networks' arrays as read-only."""

    def __reduce__(self) -> tuple:
        state = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
        state |= {k: dict(state[k]) for k in _MAPPING_FIELDS}
        return (_restore, (Vehicle, state))

    # -- parameters -----------------------------------------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        """All parameter names, in file order."""
        return tuple(self.info)

    def __getitem__(self, name: str) -> Value:
        return self.get(name)

    def get(self, name: str) -> Value:
        """Value of a parameter (SI); ``"c3[5]"`` picks the value of gear 5."""
        base, gear = split_indexed(name)
        if base not in self.values:
            raise ParameterError(
                f"unknown parameter; known: {', '.join(self.parameter_names)}",
                source=self.path, key=name)
        value = self.values[base]
        if gear is None:
            return value
        if not isinstance(value, tuple):
            raise ParameterError("not a per-gear parameter, so it takes no [gear] index",
                                 source=self.path, key=name)
        self.check_gear(gear)
        return value[gear - 1]

    def value_in_gear(self, name: str, gear: int) -> float:
        """Value of ``name`` with ``gear`` engaged (per-gear parameters pick their entry)."""
        value = self.get(name)
        if isinstance(value, tuple):
            self.check_gear(gear)
            return value[gear - 1]
        return value

    def check_gear(self, gear: int) -> None:
        """Raise :class:`ParameterError` unless ``gear`` exists (1..n_gears)."""
        if not isinstance(gear, int | np.integer) or not 1 <= gear <= self.n_gears:
            raise ParameterError(
                f"gear {plain(gear)!r} does not exist: this vehicle has gears 1..{self.n_gears}",
                source=self.path, key="gear", value=gear, expected=f"1..{self.n_gears}")

    def with_values(self, values: Mapping[str, Value]) -> Vehicle:
        """A copy with new parameter values (SI), validated (finite, positive where required)."""
        new = dict(self.values)
        for name, value in values.items():
            base, gear = split_indexed(name)
            if base not in self.info:
                raise ParameterError(
                    f"unknown parameter; known: {', '.join(self.parameter_names)}",
                    source=self.path, key=name)
            spec = self.info[base]
            if gear is not None:
                if not spec.per_gear:
                    raise ParameterError("not a per-gear parameter, so it takes no [gear] index",
                                         source=self.path, key=name)
                self.check_gear(gear)
                entries = list(cast("tuple[float, ...]", new[base]))  # per_gear: a tuple
                entries[gear - 1] = _checked(spec, name, value, self.path, self.limits)
                new[base] = tuple(entries)
            elif spec.per_gear:
                if isinstance(value, tuple | list):
                    if len(value) != self.n_gears:
                        raise ParameterError(
                            f"needs one value per gear ({self.n_gears})", source=self.path,
                            key=name, value=value)
                    new[base] = tuple(_checked(spec, name, v, self.path, self.limits)
                                      for v in value)
                else:
                    new[base] = (_checked(spec, name, value, self.path, self.limits),
                                 ) * self.n_gears
            else:
                if isinstance(value, tuple | list):
                    raise ParameterError("is not per gear: give one value", source=self.path,
                                         key=name, value=value)
                new[base] = _checked(spec, name, value, self.path, self.limits)
        return replace(self, values=MappingProxyType(new))

    def modify(self, expression: str) -> Vehicle:
        """Apply a modification expression or the name of a stored modification.

        Examples
        --------
        >>> from drivetrain.vehicles import load_vehicle
        >>> car = load_vehicle("reference-6cyl")
        >>> mod1 = car.modify("c2*=0.5, c7*=2, c8=c7")
        >>> mod1["c8"] == 2 * car["c7"]
        True
        """
        from drivetrain.vehicles.modify import apply_modification

        if expression in self.modifications:
            text = self.modifications[expression][0]
        elif expression.strip().isidentifier() and expression.strip() not in self.info:
            known = ", ".join(self.modifications) or "none in this vehicle file"
            raise ModificationError(
                f"unknown modification {expression.strip()!r}; known: {known} (or write an "
                "expression such as 'c2*=0.5, c8=c7')")
        else:
            text = expression
        modified = apply_modification(self, text)
        return replace(modified, applied=(*self.applied, text))

    # -- derived data ---------------------------------------------------------------------------
    @property
    def wheel_nodes(self) -> tuple[str, ...]:
        """Nodes of the rims in road contact (grounded by the simplification)."""
        return tuple(self.topology.inertia_nodes[n] for n in self.topology.wheels)

    @property
    def chassis(self) -> Chassis | None:
        if "chassis.mass" not in self.values:
            return None
        # chassis and tire values are never per gear: plain numbers
        kwargs = {k: cast(float, self.values[f"chassis.{k}"]) for k in _CHASSIS_UNITS}
        return Chassis(**kwargs, driven_axle=self.driven_axle)

    @property
    def tire(self) -> Tire | None:
        if "tire.b0" not in self.values:
            return None
        b = tuple(float(cast(float, self.values[f"tire.b{i}"])) for i in range(13))
        floor = float(cast(float, self.values["tire.slip_speed_floor"]))
        return Tire(b=b, slip_speed_floor=floor)

    def total_ratio(self, gear: int) -> float:
        """Product of all gear ratios with ``gear`` engaged (engine speed / wheel speed)."""
        return float(np.prod([self.value_in_gear(g, gear) for g in self.topology.gears]))

    def network(self, gear: int) -> Network:
        """The full torsional network with ``gear`` engaged: rims free, damping included.

        Tires and the vehicle mass are not torsional elements; the non-linear simulation attaches
        them to :attr:`wheel_nodes`. The springs carry the active non-linear laws
        (:meth:`with_nonlinear_elements`) for the time simulation; the matrices use their linear
        values (:attr:`linear_state` says which state that is).
        """
        cached = self._networks.get(("full", gear))
        if cached is None:
            cached = Network(self._elements(gear))
            self._networks[("full", gear)] = cached
        return cached

    def _elements(self, gear: int, fixed: frozenset[str] = frozenset(),
                  damping: bool = True) -> list[Inertia | Spring | Gear | Differential | Ground]:
        """Elements with ``gear`` engaged; inertias on ``fixed`` nodes become grounds."""
        self.check_gear(gear)
        elements: list[Inertia | Spring | Gear | Differential | Ground] = []
        for name, node in self.topology.inertia_nodes.items():
            if node not in fixed:
                elements.append(Inertia(name, self.value_in_gear(name, gear), node,
                                        self.info[name].title))
        for name, (a, b) in self.topology.springs.items():
            c = self.value_in_gear(name, gear)
            elements.append(Spring(name, a, b, c,
                                   self.value_in_gear(f"{name}.damping", gear) if damping
                                   else 0.0, self.info[name].title,
                                   **self._spring_laws(name, c)))
        for name, (a, b) in self.topology.gears.items():
            elements.append(Gear(name, a, b, self.value_in_gear(name, gear), self.info[name].title))
        for name, (carrier, left, right) in self.topology.differentials.items():
            elements.append(Differential(name, carrier, left, right))
        elements.extend(Ground(node) for node in self.wheel_nodes if node in fixed)
        if self.mount is not None:  # its values live in the namespace (modifications)
            return self.mount.with_values(self.values).apply(elements)
        return elements

    def _spring_laws(self, name: str, stiffness: float) -> dict[str, Any]:
        """Keyword arguments of the non-linear law of spring ``name`` (the curve scaled to the
        current stiffness)."""
        laws = dict(self.nonlinear.get(name, {}))
        if not laws:
            return {}
        laws.pop("error", None)
        per = laws.pop("curve_torque_per_stiffness", None)
        if per is not None:
            laws["curve_torque"] = tuple(stiffness * r for r in per)
        fr = laws.pop("friction", None)
        if fr is not None:
            laws["friction"] = Friction(**fr)
        return laws

    def tire_relaxation(self) -> dict[str, float]:
        """Keyword arguments of the tire relaxation for
        :class:`drivetrain.simulation.DrivetrainModel` (none: the instantaneous slip)."""
        sigma = self.values.get("tire.relaxation_length")
        if sigma is None or "tire" not in self.nonlinear:
            return {}
        return {"relaxation_length": float(cast(float, sigma)),
                "low_speed_damping": float(cast(float, self.values["tire.low_speed_damping"])),
                "low_speed": float(cast(float, self.values["tire.low_speed"]))}

    def linear_elements(self) -> Vehicle:
        """The same vehicle without backlash, curves and clutches: every spring linear in the
        time simulation too (the behaviour of a freshly loaded vehicle)."""
        return replace(self, nonlinear=MappingProxyType({}))

    def with_nonlinear_elements(self, *names: str) -> Vehicle:
        """The same vehicle with the non-linear laws of the file active in the time simulation:
        all of them, or those of the springs ``names`` (``"tire"``: the tire relaxation).

        Examples
        --------
        >>> from drivetrain.vehicles import load_vehicle
        >>> car = load_vehicle("reference-6cyl").with_nonlinear_elements()
        >>> sorted(car.nonlinear)
        ['c2', 'c3', 'c6', 'tire']
        """
        chosen = names or tuple(self.available_nonlinear)
        unknown = [n for n in chosen if n not in self.available_nonlinear]
        if unknown:
            raise ParameterError(
                "no backlash, characteristic or clutch in the file for "
                + ", ".join(unknown), source=self.path, key=unknown[0],
                expected="one of " + (", ".join(self.available_nonlinear) or "(none)"))
        for n in chosen:
            error = self.available_nonlinear[n].get("error")
            if error is not None:
                raise error
        return replace(self, nonlinear=MappingProxyType(
            {n: self.available_nonlinear[n] for n in chosen}))

    @property
    def linear_state(self) -> str:
        """What the linear analyses assume of the non-linear springs."""
        if not self.nonlinear:
            return "all springs linear"
        parts = []
        for name, laws in self.nonlinear.items():
            if name == "tire":
                parts.append("tire: relaxation ignored (the linearised slip of eq. (4))")
                continue
            what = []
            if "lash" in laws:
                what.append("backlash contact engaged")
            if "curve_angle" in laws:
                what.append("stage around zero twist")
            fr = laws.get("friction")
            if fr is not None:
                what.append("clutch locked" if fr["series"] else "friction branch ignored")
            parts.append(f"{name}: {', '.join(what)}")
        return "; ".join(parts)

    def simplified(self, gear: int) -> Network:
        """The linear chain of paper §4.1 with ``gear`` engaged: rims (and with them the
        vehicle) fixed to the inertial frame, tires and damping dropped. Non-linear springs enter
        with their linear value (contact engaged, clutch locked, the stage around zero twist:
        :attr:`linear_state`)."""
        cached = self._networks.get(("simplified", gear))
        if cached is None:
            # the same as simplify(self.network(gear), self.wheel_nodes), in one construction
            cached = Network(self._elements(gear, frozenset(self.wheel_nodes), damping=False))
            self._networks[("simplified", gear)] = cached
        return cached

    def undamped(self, gear: int) -> Network:
        """The full network with ``gear`` engaged and every damper removed (rims free)."""
        cached = self._networks.get(("undamped", gear))
        if cached is None:
            cached = self.network(gear).without_damping()
            self._networks[("undamped", gear)] = cached
        return cached

    def analysed_chain(self, gear: int) -> Network:
        """The chain the modal analysis uses by default: :meth:`simplified` when rims are
        marked (``wheel``), otherwise the undamped network itself."""
        return self.simplified(gear) if self.wheel_nodes else self.undamped(gear)

    def groups(self) -> dict[str, str]:
        """Element name -> group (or title when no group is given), for mode labels."""
        return {n: (i.group or i.title or n) for n, i in self.info.items()
                if i.kind in ("inertia", "stiffness")}

    def titles(self) -> dict[str, str]:
        """Parameter name -> title."""
        return {n: i.title for n, i in self.info.items()}

    def __repr__(self) -> str:
        mods = f", modified by {'; '.join(self.applied)}" if self.applied else ""
        return (f"<Vehicle '{self.name}': {len(self.topology.inertia_nodes)} inertias, "
                f"{len(self.topology.springs)} springs, {self.n_gears} gears{mods}>")


def split_indexed(name: str) -> tuple[str, int | None]:
    """Split ``"c3[5]"`` into ``("c3", 5)`` and ``"c7"`` into ``("c7", None)``."""
    name = name.strip()
    if name.endswith("]") and "[" in name:
        base, _, index = name[:-1].partition("[")
        try:
            return base.strip(), int(index)
        except ValueError:
            raise ParameterError("gear index must be an integer", key=name) from None
    return name, None


def _checked(spec: ParameterInfo, name: str, value: object, path: Path | None,
             limits: Mapping[str, tuple[float, float]] | None = None) -> float:
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError("not a number", source=path, key=name, value=value,
                             expected=spec.unit or "a number") from None
    if not math.isfinite(number):
        raise ParameterError("non-finite value: must be a finite number", source=path,
                             key=name, value=value, expected=spec.unit or "a number")
    if spec.positive and number <= 0.0:
        raise ParameterError("must be positive", source=path, key=name, value=value,
                             expected=f"{spec.unit or 'a number'} > 0")
    if not spec.positive and number < 0.0 and spec.kind in ("damping", "chassis"):
        raise ParameterError("must not be negative", source=path, key=name, value=value,
                             expected=f"{spec.unit or 'a number'} >= 0")
    check_range(spec.kind, number, limits, source=path, key=name)
    return number
