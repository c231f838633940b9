"""Schema of a vehicle parameter file (TOML with units), validated with pydantic.

Every dimensional entry is a string with a unit, e.g. ``"0.145 kg*m^2"``, ``"12 kN*m/rad"``,
``"1650 kg"``; it is converted to SI by :func:`drivetrain.units.parse_quantity`. Unknown keys are
rejected (a typo must not silently fall back to a default). Validation errors are turned into a
:class:`~drivetrain.errors.ParameterError` that names the file, the key, the value, the expected
unit and the reason, by :func:`drivetrain.vehicles.loader.load_vehicle`.

Layout of a file (see ``data/reference-6cyl.toml`` for a complete, commented example)::

    name = "my-car"
    title = "..."

    [engine]            # cylinders, strokes, idle and maximum speed, torque node
    [inertias.j1]       # value, title, group, source; wheel = "rear right" marks a rim
    [springs.c1]        # between = [node_a, node_b], stiffness, damping, title, group, source,
                        # lash (total backlash angle)
    [springs.c2.characteristic]  # angle = [...], torque = [...]: a torque-angle curve (DMF),
                        # friction, friction_stiffness, friction_growth, friction_node
    [springs.c3.clutch] # capacity, engagement = [...], engagement_time = [...],
                        # static_to_kinetic: a clutch slider in series with the spring
    [gears.u3]          # input, output, ratio (a number, or one per gear of the gearbox)
    [differentials.d]   # carrier, outputs = [left, right]
    [chassis]           # mass, centre of gravity, wheel radius, drag, rolling resistance
    [tire]              # Pacejka magic formula coefficients (paper eq. (3))
    [modifications]     # named modification expressions, e.g. mod1 = "c2*=0.5, c7*=2, c8=c7"
    [use_cases.shuffle] # gear, mode, objective

Per-gear entries (a gear ratio or a spring stiffness that depends on the engaged gear) are lists
with one entry per gear, gear 1 first; all such lists must have the same length.

Sensible ranges. Torsional values outside these ranges are refused (file, key, value, unit and
why), because they are typos or unit slips, and values many decades apart exhaust double
precision in the modal analysis (:mod:`drivetrain.vehicles.limits` gives the reasoning):

==========  ===================================  ==============  ===========================
kind        keys                                 unit            range
==========  ===================================  ==============  ===========================
inertia     ``inertias.*.value``                 kg*m^2          1e-9 .. 1e6
stiffness   ``springs.*.stiffness``              N*m/rad         1e-6 .. 1e12
damping     ``springs.*.damping``                N*m*s/rad       0 .. 1e9
ratio       ``gears.*.ratio`` (magnitude)        1               1e-3 .. 1e3
==========  ===================================  ==============  ===========================

A file widens (or narrows) a range with a ``[limits]`` table, one ``[lowest, highest]`` pair per
kind, with units::

    [limits]
    inertia = ["1e-12 kg*m^2", "1e6 kg*m^2"]

The same ranges apply to modification expressions (``--modify``).

Free drivetrains. The analysed chain (the simplified chain of paper §4.1, or the network itself
when no rim is marked with ``wheel``) must have no rigid-body mode, and every inertia must be
joined to the engine node by springs, gears and differentials: a floating inertia or an
ungrounded chain adds 0 Hz modes that shift the mode numbers (mode 1 would no longer be the
shuffle mode). A file that describes a drivetrain meant to be free (a test rig, a free-free
shaft) says so with the top-level key ``free = true``; then the rigid-body modes are counted from
the topology and reported apart from the numbered elastic modes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator

from drivetrain.units import parse_quantity

__all__ = ["VehicleFile"]


def _quantity_parser(unit: str, *, positive: bool = False,
                     nonnegative: bool = False) -> Callable[[object], float]:
    """The validator of a quantity: a string with a unit, converted to a float in ``unit`` (SI)."""

    def convert(value: object) -> float:
        # ParameterError is a ValueError, so pydantic reports it with its location.
        return parse_quantity(value, unit, positive=positive, nonnegative=nonnegative)

    return convert


def _per_gear_parser(unit: str) -> Callable[[object], float | list[float]]:
    """The validator of one quantity, or a non-empty list of quantities (one per gear)."""

    def convert(value: object) -> float | list[float]:
        if isinstance(value, list):
            if not value:
                raise ValueError("an empty list: give one value per gear")
            return [parse_quantity(v, unit, positive=True) for v in value]
        return parse_quantity(value, unit, positive=True)

    return convert


# pydantic types, written out as ``Annotated`` so that they are type aliases for the type checker
Inertia = Annotated[float, BeforeValidator(_quantity_parser("kg*m^2", positive=True))]
Stiffness = Annotated[float, BeforeValidator(_quantity_parser("N*m/rad", positive=True))]
Damping = Annotated[float, BeforeValidator(_quantity_parser("N*m*s/rad", nonnegative=True))]
Mass = Annotated[float, BeforeValidator(_quantity_parser("kg", positive=True))]
Length = Annotated[float, BeforeValidator(_quantity_parser("m", positive=True))]
LengthOrZero = Annotated[float, BeforeValidator(_quantity_parser("m", nonnegative=True))]
Area = Annotated[float, BeforeValidator(_quantity_parser("m^2", nonnegative=True))]
Density = Annotated[float, BeforeValidator(_quantity_parser("kg/m^3", positive=True))]
AngularSpeed = Annotated[float, BeforeValidator(_quantity_parser("rad/s", positive=True))]
Dimensionless = Annotated[float, BeforeValidator(_quantity_parser("", nonnegative=True))]
PositiveNumber = Annotated[float, BeforeValidator(_quantity_parser("", positive=True))]
Number = Annotated[float, BeforeValidator(_quantity_parser(""))]
Acceleration = Annotated[float, BeforeValidator(_quantity_parser("m/s^2", positive=True))]
Speed = Annotated[float, BeforeValidator(_quantity_parser("m/s", positive=True))]
Angle = Annotated[float, BeforeValidator(_quantity_parser("rad", nonnegative=True))]
AngleOrZero = Angle
Torque = Annotated[float, BeforeValidator(_quantity_parser("N*m", positive=True))]
TorqueOrZero = Annotated[float, BeforeValidator(_quantity_parser("N*m", nonnegative=True))]
Time = Annotated[float, BeforeValidator(_quantity_parser("s", nonnegative=True))]
PerGearStiffness = Annotated[float | list[float], BeforeValidator(_per_gear_parser("N*m/rad"))]
PerGearRatio = Annotated[float | list[float], BeforeValidator(_per_gear_parser(""))]

NodeName = Annotated[str, Field(min_length=1, pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class EngineSection(_Strict):
    """Engine data needed by the drivetrain analysis (the thermodynamic engine is separate)."""

    cylinders: Annotated[int, Field(ge=1, le=16)]
    strokes: Literal[2, 4] = 4
    idle_speed: AngularSpeed
    max_speed: AngularSpeed
    torque_node: NodeName = "j2"
    extra_orders: list[PositiveNumber] = []
    """Engine orders to show besides the firing order (e.g. 1.5 for a three-cylinder
    derivative, or a balancer-shaft order)."""
    title: str = ""

    @field_validator("max_speed")
    @classmethod
    def _above_idle(cls, value: float, info: Any) -> float:
        idle = info.data.get("idle_speed")
        if idle is not None and value <= idle:
            raise ValueError("max_speed must be above idle_speed")
        return value


class InertiaEntry(_Strict):
    value: Inertia
    title: str = ""
    group: str = ""
    source: str = ""
    wheel: str = ""
    """Non-empty for a rim in road contact through a tire, e.g. ``"rear right"``."""


class CharacteristicEntry(_Strict):
    """A piecewise-linear torque-angle curve replacing ``c z`` in the time simulation (DMF arc
    springs: stages and end stop), with an optional parallel friction element whose limit
    grows with the speed of ``friction_node`` squared (arc-spring friction, centrifugal)."""

    angle: list[Angle]
    torque: list[TorqueOrZero]
    symmetric: bool = True
    """The points give ``z >= 0`` from ``(0, 0)``; the curve is odd-symmetric."""
    friction: TorqueOrZero = 0.0
    friction_stiffness: Stiffness = 1e4
    friction_growth: Annotated[float, BeforeValidator(
        _quantity_parser("N*m*s^2/rad^2", nonnegative=True))] = 0.0
    friction_node: NodeName | None = None
    source: str = ""


class ClutchEntry(_Strict):
    """A Coulomb slider in series with the spring (its stiffness and damping: the locked
    compliance): clutch capacity ``capacity * engagement(t)``."""

    capacity: Torque
    """Kinetic capacity with the clutch fully engaged."""
    engagement: list[Dimensionless] = [1.0]
    """Normalised engagement 0..1 at ``engagement_time`` (one entry: constant)."""
    engagement_time: list[Time] = [0.0]
    static_to_kinetic: PositiveNumber = 1.2
    source: str = ""


class SpringEntry(_Strict):
    between: tuple[NodeName, NodeName]
    stiffness: PerGearStiffness
    damping: Damping = 0.0
    title: str = ""
    group: str = ""
    source: str = ""
    lash: AngleOrZero = 0.0
    """Total backlash angle (time simulation; the linear analyses assume contact)."""
    lash_source: str = ""
    characteristic: CharacteristicEntry | None = None
    clutch: ClutchEntry | None = None


class GearEntry(_Strict):
    input: NodeName
    output: NodeName
    ratio: PerGearRatio
    title: str = ""
    source: str = ""


class DifferentialEntry(_Strict):
    carrier: NodeName
    outputs: tuple[NodeName, NodeName]
    title: str = ""
    source: str = ""


class ChassisSection(_Strict):
    """Longitudinal vehicle, paper Figure 2 and eq. (5)."""

    mass: Mass
    cg_height: Length
    cg_to_front_axle: Length
    cg_to_rear_axle: Length
    wheel_radius: Length
    drag_area: Area
    """Drag coefficient times frontal area, ``c_d * A``."""
    air_density: Density = 1.2041
    rolling_resistance: Dimensionless = 0.0
    gravity: Acceleration = 9.80665
    front_wheel_inertia: Inertia = 1.0
    """Rotational inertia of one front wheel (rim and tire); the front wheels roll freely."""
    driven_axle: Literal["rear", "front"] = "rear"
    source: str = ""


class TireSection(_Strict):
    """Longitudinal tire characteristic, paper eq. (3): ``F = s * beta(F_load)``.

    The curve is the Pacejka & Bakker (1992) magic formula for pure longitudinal slip with
    load-dependent coefficients (tire load ``Fz`` in kN, slip in percent, force in N)::

        C   = b0
        D   = (b1 * Fz + b2) * Fz
        BCD = (b3 * Fz**2 + b4 * Fz) * exp(-b5 * Fz)
        E   = b6 * Fz**2 + b7 * Fz + b8
        Sh  = b9 * Fz + b10,   Sv = b11 * Fz + b12

    Defaults: a Bakker/Nyborg/Pacejka (1987) style passenger-car set, labelled "Michelin MXV8"
    in the public script ``pacajeka_init.m`` of n-jokic/Vehicle_MPC_control (F_z in kN, slip in
    %).
    """

    model: Literal["pacejka-bakker"] = "pacejka-bakker"
    b0: PositiveNumber = 1.65
    b1: Number = -21.3
    b2: Number = 1144.0
    b3: Number = 49.6
    b4: Number = 226.0
    b5: Number = 0.069
    b6: Number = -0.006
    b7: Number = 0.056
    b8: Number = 0.486
    b9: Number = 0.0
    b10: Number = 0.0
    b11: Number = 0.0
    b12: Number = 0.0
    slip_speed_floor: Speed = 0.5
    """Regularisation of the slip denominator at low speed (see the tire module)."""
    relaxation_length: Length | None = None
    """Longitudinal relaxation length: the slip lags with ``sigma / |v|`` and the tire is a
    spring at standstill (time simulation only; absent: the instantaneous slip of eq. (4))."""
    low_speed_damping: Time = 0.04
    """Damping time of the tread deflection at low speed [s] (with ``relaxation_length``)."""
    low_speed: Speed = 1.0
    """Speed below which the low-speed damping fades in (MF tire files: VXLOW = 1 m/s)."""
    source: str = ""


class UseCaseEntry(_Strict):
    gear: Annotated[int, Field(ge=1)]
    mode: int | str
    objective: Literal["raise", "lower"]
    title: str = ""


class ModificationEntry(_Strict):
    expression: str
    title: str = ""
    source: str = ""


def _range_parser(unit: str) -> Callable[[object], tuple[float, float]]:
    """The validator of ``[lowest, highest]`` with units, ``0 <= lowest < highest``."""

    def convert(value: object) -> tuple[float, float]:
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise ValueError(f"give [lowest, highest] with units, e.g. ['1e-9 {unit}', "
                             f"'1e6 {unit}']".replace(" ']", "']"))
        low, high = (parse_quantity(v, unit, nonnegative=True) for v in value)
        if not low < high:
            raise ValueError("lowest must be below highest")
        return low, high

    return convert


InertiaRange = Annotated[tuple[float, float], BeforeValidator(_range_parser("kg*m^2"))]
StiffnessRange = Annotated[tuple[float, float], BeforeValidator(_range_parser("N*m/rad"))]
DampingRange = Annotated[tuple[float, float], BeforeValidator(_range_parser("N*m*s/rad"))]
RatioRange = Annotated[tuple[float, float], BeforeValidator(_range_parser(""))]


class LimitsSection(_Strict):
    """Overrides of the sensible ranges (see the module docstring)."""

    inertia: InertiaRange | None = None
    stiffness: StiffnessRange | None = None
    damping: DampingRange | None = None
    ratio: RatioRange | None = None


class VehicleFile(_Strict):
    """The whole vehicle file."""

    name: Annotated[str, Field(min_length=1)]
    free: bool = False
    """The drivetrain is meant to be free: rigid-body modes are allowed (not numbered)."""
    limits: LimitsSection | None = None
    title: str = ""
    description: str = ""
    source: str = ""
    engine: EngineSection
    inertias: dict[NodeName, InertiaEntry]
    springs: dict[NodeName, SpringEntry]
    gears: dict[NodeName, GearEntry] = {}
    differentials: dict[NodeName, DifferentialEntry] = {}
    chassis: ChassisSection | None = None
    tire: TireSection | None = None
    modifications: dict[NodeName, ModificationEntry | str] = {}
    use_cases: dict[NodeName, UseCaseEntry] = {}
    gear_names: list[str] = []
    """Optional names of the gears (default ``"1".."n"``)."""
    mount: dict[str, Any] | None = None
    """The powertrain block on its mounts (see :mod:`drivetrain.vehicles.mount`)."""
    brakes: dict[str, Any] | None = None
    """The wheel brakes (see :mod:`drivetrain.vehicles.brakes`)."""
