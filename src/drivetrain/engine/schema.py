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

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictInt, field_validator

from drivetrain.io.toml_files import bounded_converter, converter, list_converter

__all__ = ["EngineFile"]

Length = Annotated[float, BeforeValidator(converter("m", positive=True))]
LengthOrZero = Annotated[float, BeforeValidator(converter("m", nonnegative=True))]
Area = Annotated[float, BeforeValidator(converter("m^2", positive=True))]
AreaOrZero = Annotated[float, BeforeValidator(converter("m^2", nonnegative=True))]
Volume = Annotated[float, BeforeValidator(converter("m^3", positive=True))]
Mass = Annotated[float, BeforeValidator(converter("kg", positive=True))]
Pressure = Annotated[float, BeforeValidator(converter("Pa", positive=True))]
PressureOrZero = Annotated[float, BeforeValidator(converter("Pa", nonnegative=True))]
Temperature = Annotated[float, BeforeValidator(converter("K", positive=True))]
MassFlow = Annotated[float, BeforeValidator(converter("kg/s", positive=True))]
Density = Annotated[float, BeforeValidator(converter("kg/m^3", positive=True))]
Time = Annotated[float, BeforeValidator(converter("s", positive=True))]
AngularSpeed = Annotated[float, BeforeValidator(converter("rad/s", positive=True))]
CrankAngle = Annotated[float, BeforeValidator(converter("deg"))]
PositiveNumber = Annotated[float, BeforeValidator(converter("", positive=True))]
Number = Annotated[float, BeforeValidator(converter(""))]
Fraction = Annotated[float, BeforeValidator(bounded_converter("", 0.0, 1.0))]
CompressionRatio = Annotated[
    float, BeforeValidator(bounded_converter("", 1.5, 40.0, positive=True))]
ProfileExponent = Annotated[float, BeforeValidator(bounded_converter("", 0.5, 4.0, positive=True))]
IncreasingNumbers = Annotated[
    tuple[float, ...], BeforeValidator(list_converter("", nonnegative=True, increasing=True))]
NonNegativeNumbers = Annotated[
    tuple[float, ...], BeforeValidator(list_converter("", nonnegative=True))]
PositiveCrankAngle = Annotated[float, BeforeValidator(converter("deg", positive=True))]
WiebeShape = Annotated[float, BeforeValidator(bounded_converter("", 0.0, 10.0))]
CrankAngleOrZero = Annotated[float, BeforeValidator(converter("deg", nonnegative=True))]
AirFuelEquivalence = Annotated[
    float, BeforeValidator(bounded_converter("", 0.7, 2.5, positive=True))]
HydrogenCarbonRatio = Annotated[
    float, BeforeValidator(bounded_converter("", None, 4.0, positive=True))]
SpecificEnergy = Annotated[float, BeforeValidator(converter("J/kg", positive=True))]
PolytropicExponent = Annotated[
    float, BeforeValidator(bounded_converter("", 1.0, 1.67, positive=True))]
FactorOrZero = Annotated[float, BeforeValidator(bounded_converter("", 0.0, None))]
SpeedFrictionFactor = Annotated[float, BeforeValidator(converter("Pa*s/m", nonnegative=True))]
SpeedSquaredFrictionFactor = Annotated[
    float, BeforeValidator(converter("Pa*s^2/m^2", nonnegative=True))]
AngleOrZero = Annotated[float, BeforeValidator(converter("rad", nonnegative=True))]
Inertia = Annotated[float, BeforeValidator(converter("kg*m^2", positive=True))]
PowerOrZero = Annotated[float, BeforeValidator(converter("W", nonnegative=True))]
ProportionalGain = Annotated[float, BeforeValidator(converter("1/Pa", nonnegative=True))]
IntegralGain = Annotated[float, BeforeValidator(converter("1/(Pa*s)", nonnegative=True))]
BelowFullLoad = Annotated[float, BeforeValidator(bounded_converter("", 0.0, 0.99))]
IncreasingSpeeds = Annotated[
    tuple[float, ...], BeforeValidator(list_converter("rad/s", positive=True, increasing=True))]
Pressures = Annotated[tuple[float, ...], BeforeValidator(list_converter("Pa", positive=True))]
CourantNumber = Annotated[float, BeforeValidator(bounded_converter("", None, 1.0, positive=True))]
Angle = Annotated[float, BeforeValidator(converter("rad", positive=True))]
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
    compression_ratio: CompressionRatio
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
    profile_exponent: ProfileExponent
    lift_ratio: IncreasingNumbers
    cd_forward: NonNegativeNumbers
    cd_reverse: NonNegativeNumbers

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
    duration: PositiveCrankAngle
    wiebe_a: PositiveNumber
    wiebe_m: WiebeShape
    start_retard_per_bar: CrankAngleOrZero
    retard_reference_pressure: Pressure
    air_fuel_equivalence: AirFuelEquivalence


class FuelSection(_Strict):
    hydrogen_carbon_ratio: HydrogenCarbonRatio
    oxygen_carbon_ratio: Fraction
    lower_heating_value: SpecificEnergy


class WallHeatSection(_Strict):
    head_area_factor: PositiveNumber
    piston_area_factor: PositiveNumber
    head_temperature: Temperature
    piston_temperature: Temperature
    liner_temperature: Temperature
    polytropic_exponent: PolytropicExponent
    multiplier: Number = 1.0


class FrictionSection(_Strict):
    """Chen & Flynn (1965) form ``fmep = A + B p_max + C c_m + D c_m^2``."""

    constant: PressureOrZero
    peak_pressure_factor: FactorOrZero
    speed_factor: SpeedFrictionFactor
    speed_squared_factor: SpeedSquaredFrictionFactor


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
    closed_angle: AngleOrZero
    leakage_area: AreaOrZero
    opening: IncreasingNumbers
    discharge_coefficient: NonNegativeNumbers
    pedal: IncreasingNumbers
    pedal_opening: NonNegativeNumbers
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
    inertia: Inertia
    friction_power: PowerOrZero
    reference_speed: AngularSpeed
    initial_speed: AngularSpeed
    minimum_speed: AngularSpeed
    wastegate_area: Area


class BoostControlSection(_Strict):
    proportional_gain: ProportionalGain
    integral_gain: IntegralGain
    feedforward: Fraction
    time_constant: Time
    pedal_start: BelowFullLoad
    speed: IncreasingSpeeds
    target_pressure: Pressures

    @field_validator("target_pressure")
    @classmethod
    def _per_speed(cls, value: tuple[float, ...], info: Any) -> tuple[float, ...]:
        speeds = info.data.get("speed")
        if speeds is not None and len(value) != len(speeds):
            raise ValueError(f"needs one entry per speed point ({len(speeds)})")
        return value


class NumericsSection(_Strict):
    cell_length: Length
    cfl: CourantNumber
    max_crank_step: Angle
    output_step: Angle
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
