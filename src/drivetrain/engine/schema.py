"""Schema of an engine parameter file (TOML with units), validated with pydantic.

The same machinery as the vehicle files (:mod:`drivetrain.vehicles.schema`,
:mod:`drivetrain.io.toml_files`): every dimensional entry is a string with a unit (``"84 mm"``,
``"2.0 l"``, ``"1.6 bar"``, ``"18000 rpm"``) converted once to SI, unknown keys are refused, and
each value is checked against a physical range. :func:`drivetrain.engine.parameters.load_parameters`
turns a validation error into a :class:`~drivetrain.errors.ParameterError` naming the file, the
dotted key, the value, the expected unit and the reason.

Physical ranges (beyond positive/non-negative where the quantity demands it):

==========================================  ============  ===============================
key                                         range         why
==========================================  ============  ===============================
``geometry.compression_ratio``              1.5 .. 40     SI engines ~8-14, diesel ~14-23
``geometry.connecting_rod``                 > stroke / 2  the crank drive must close
``*_valves.profile_exponent``               0.5 .. 4      shape of the lift profile
``*_valves.cd_forward``, ``cd_reverse``     0 .. 1        a discharge coefficient
``combustion.wiebe_m``                      0 .. 10       Wiebe shape, typically 2
``combustion.air_fuel_equivalence``         0.7 .. 2.5    rich to lean limits
``fuel.hydrogen_carbon_ratio``              0 .. 4        methane (4) is the most
``fuel.oxygen_carbon_ratio``                0 .. 1        alcohols (methanol is 1)
``wall_heat_transfer.polytropic_exponent``  1 .. 1.67     isothermal to monatomic
``intercooler.effectiveness``               0 .. 1        an effectiveness
``boost_control.feedforward``               0 .. 1        a wastegate position
``boost_control.pedal_start``               0 .. 0.99     below full load
``numerics.cfl``                            0 .. 1        explicit scheme stability
==========================================  ============  ===============================

Compression ratios and the Wiebe shape: Heywood 1988, *Internal Combustion Engine
Fundamentals*, ch. 1 and 9.

Consistency between sections (firing order and exhaust paths against the cylinder count) is
checked after the schema, by the loader.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictInt, field_validator

from drivetrain.io.toml_files import bounded, quantity, quantity_list

__all__ = ["EngineFile"]

Length = quantity("m", positive=True)
LengthOrZero = quantity("m", nonnegative=True)
Area = quantity("m^2", positive=True)
AreaOrZero = quantity("m^2", nonnegative=True)
Volume = quantity("m^3", positive=True)
Mass = quantity("kg", positive=True)
Pressure = quantity("Pa", positive=True)
PressureOrZero = quantity("Pa", nonnegative=True)
Temperature = quantity("K", positive=True)
MassFlow = quantity("kg/s", positive=True)
Density = quantity("kg/m^3", positive=True)
Time = quantity("s", positive=True)
AngularSpeed = quantity("rad/s", positive=True)
CrankAngle = quantity("deg")
PositiveNumber = quantity("", positive=True)
Number = quantity("")
Fraction = bounded("", 0.0, 1.0)
Count = Annotated[StrictInt, Field(ge=1)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MetaSection(_Strict):
    name: Annotated[str, Field(min_length=1)]
    description: str = ""
    sources: list[str] = []


class GeometrySection(_Strict):
    cylinders: Annotated[StrictInt, Field(ge=1, le=16)]
    firing_order: list[StrictInt]
    bore: Length
    stroke: Length
    connecting_rod: Length
    compression_ratio: bounded("", 1.5, 40.0, positive=True)
    oscillating_mass: Mass
    crankcase_pressure: Pressure

    @field_validator("connecting_rod")
    @classmethod
    def _closes(cls, value: float, info: Any) -> float:
        stroke = info.data.get("stroke")
        if stroke is not None and value <= 0.5 * stroke:
            raise ValueError("the connecting rod must be longer than the crank radius "
                             f"(stroke / 2 = {0.5 * stroke:g} m)")
        return value


class ValvesSection(_Strict):
    count: Count
    diameter: Length
    max_lift: Length
    opens: CrankAngle
    closes: CrankAngle
    profile_exponent: bounded("", 0.5, 4.0, positive=True)
    lift_ratio: quantity_list("", nonnegative=True, increasing=True)
    cd_forward: quantity_list("", nonnegative=True)
    cd_reverse: quantity_list("", nonnegative=True)

    @field_validator("closes")
    @classmethod
    def _distinct(cls, value: float, info: Any) -> float:
        opens = info.data.get("opens")
        if opens is not None and abs(value % 720.0 - opens % 720.0) < 1.0:
            raise ValueError("opening and closing angle coincide")
        return value

    @field_validator("cd_forward", "cd_reverse")
    @classmethod
    def _table(cls, value: tuple[float, ...], info: Any) -> tuple[float, ...]:
        if any(v > 1.0 for v in value):
            raise ValueError("discharge coefficients must not exceed 1")
        points = info.data.get("lift_ratio")
        if points is not None and len(value) != len(points):
            raise ValueError(f"needs one entry per lift_ratio point ({len(points)})")
        return value


class CombustionSection(_Strict):
    start: CrankAngle
    duration: quantity("deg", positive=True)
    wiebe_a: PositiveNumber
    wiebe_m: bounded("", 0.0, 10.0)
    start_retard_per_bar: quantity("deg", nonnegative=True)
    retard_reference_pressure: Pressure
    air_fuel_equivalence: bounded("", 0.7, 2.5, positive=True)


class FuelSection(_Strict):
    hydrogen_carbon_ratio: bounded("", None, 4.0, positive=True)
    oxygen_carbon_ratio: bounded("", 0.0, 1.0)
    lower_heating_value: quantity("J/kg", positive=True)


class WallHeatSection(_Strict):
    head_area_factor: PositiveNumber
    piston_area_factor: PositiveNumber
    head_temperature: Temperature
    piston_temperature: Temperature
    liner_temperature: Temperature
    polytropic_exponent: bounded("", 1.0, 1.67, positive=True)
    multiplier: Number = 1.0


class FrictionSection(_Strict):
    """Chen & Flynn (1965) form ``fmep = A + B p_max + C c_m + D c_m^2``."""

    constant: PressureOrZero
    peak_pressure_factor: bounded("", 0.0, None)
    speed_factor: quantity("Pa*s/m", nonnegative=True)
    speed_squared_factor: quantity("Pa*s^2/m^2", nonnegative=True)


class AmbientSection(_Strict):
    pressure: Pressure
    temperature: Temperature


class AirFilterSection(_Strict):
    pressure_loss: PressureOrZero
    reference_mass_flow: MassFlow


class VolumesSection(_Strict):
    compressor_outlet: Volume
    intercooler_outlet: Volume
    intake_plenum: Volume
    exhaust_collector: Volume
    turbine_outlet: Volume


class IntercoolerSection(_Strict):
    effectiveness: Fraction
    coolant_temperature: Temperature
    pressure_loss: Pressure
    reference_mass_flow: MassFlow
    reference_density: Density


class PipeEntry(_Strict):
    length: Length
    diameter: Length
    wall_temperature: Temperature
    friction_multiplier: Number = 1.0
    heat_transfer_multiplier: Number = 1.0
    roughness: LengthOrZero = 0.0
    cells: Annotated[StrictInt, Field(ge=2)] | None = None


class PipesSection(_Strict):
    charge: PipeEntry
    intake_runner: PipeEntry
    exhaust_runner: PipeEntry
    exhaust_path: PipeEntry
    downpipe: PipeEntry


class ThrottleSection(_Strict):
    diameter: Length
    closed_angle: quantity("rad", nonnegative=True)
    leakage_area: AreaOrZero
    opening: quantity_list("", nonnegative=True, increasing=True)
    discharge_coefficient: quantity_list("", nonnegative=True)
    pedal: quantity_list("", nonnegative=True, increasing=True)
    pedal_opening: quantity_list("", nonnegative=True)
    time_constant: Time

    @field_validator("discharge_coefficient", "pedal_opening")
    @classmethod
    def _per_point(cls, value: tuple[float, ...], info: Any) -> tuple[float, ...]:
        reference = {"discharge_coefficient": "opening", "pedal_opening": "pedal"}[info.field_name]
        points = info.data.get(reference)
        if points is not None and len(value) != len(points):
            raise ValueError(f"needs one entry per break point of {reference} ({len(points)})")
        return value


class ExhaustSection(_Strict):
    path_cylinders: list[list[StrictInt]]
    tail_effective_area: Area


class TurbochargerSection(_Strict):
    compressor_map: Annotated[str, Field(min_length=1)]
    turbine_map: Annotated[str, Field(min_length=1)]
    inertia: quantity("kg*m^2", positive=True)
    friction_power: quantity("W", nonnegative=True)
    reference_speed: AngularSpeed
    initial_speed: AngularSpeed
    minimum_speed: AngularSpeed
    wastegate_area: Area


class BoostControlSection(_Strict):
    proportional_gain: quantity("1/Pa", nonnegative=True)
    integral_gain: quantity("1/(Pa*s)", nonnegative=True)
    feedforward: Fraction
    time_constant: Time
    pedal_start: bounded("", 0.0, 0.99)
    speed: quantity_list("rad/s", positive=True, increasing=True)
    target_pressure: quantity_list("Pa", positive=True)

    @field_validator("target_pressure")
    @classmethod
    def _per_speed(cls, value: tuple[float, ...], info: Any) -> tuple[float, ...]:
        speeds = info.data.get("speed")
        if speeds is not None and len(value) != len(speeds):
            raise ValueError(f"needs one entry per speed point ({len(speeds)})")
        return value


class NumericsSection(_Strict):
    cell_length: Length
    cfl: bounded("", None, 1.0, positive=True)
    max_crank_step: quantity("rad", positive=True)
    output_step: quantity("rad", positive=True)
    limiter: Literal["none", "minmod", "vanleer"]


class EngineFile(_Strict):
    """The whole engine file (see ``data/six-cylinder.toml`` for a complete, commented one)."""

    meta: MetaSection
    geometry: GeometrySection
    intake_valves: ValvesSection
    exhaust_valves: ValvesSection
    combustion: CombustionSection
    fuel: FuelSection
    wall_heat_transfer: WallHeatSection
    friction: FrictionSection
    ambient: AmbientSection
    air_filter: AirFilterSection
    volumes: VolumesSection
    intercooler: IntercoolerSection
    pipes: PipesSection
    throttle: ThrottleSection
    exhaust: ExhaustSection
    turbocharger: TurbochargerSection
    boost_control: BoostControlSection
    numerics: NumericsSection
