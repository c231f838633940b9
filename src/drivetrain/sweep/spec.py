"""The sweep file: base vehicle, scattered parameters, design and evaluations (pydantic).

A sweep file is TOML (or the same structure as a Python mapping)::

    vehicle = "reference-6cyl"
    seed = 1
    [design]
    method = "saltelli"          # montecarlo, lhs, sobol, saltelli, morris, grid
    samples = 4096
    [parameters]
    c4 = { dist = "lognormal", rel_sd = 0.05 }
    c7 = { dist = "lognormal", rel_sd = 0.05, tie = ["c8"] }
    [[evaluate]]
    kind = "modal"
    use_case = "shuffle=1:1"

Every parameter is varied by a factor on its nominal value; tied members (``tie``) get the same
factor. Distributions (of the parameter ``p`` with nominal ``p0``):

``lognormal``  ``ln p ~ N(ln p0, rel_sd^2)`` (``rel_sd`` is the standard deviation of ``ln p``);
``normal``     ``p ~ N(p0, (rel_sd p0)^2)`` or ``sd`` absolute (a quantity with unit); samples
               with ``p <= 0`` are recorded as failed;
``uniform``    ``p ~ U(low, high)``; ``loguniform``: ``ln p ~ U(ln low, ln high)``. ``low`` and
               ``high`` are factors on ``p0`` (numbers) or absolute quantities (``"12 kN*m/rad"``);
``levels``     (grid design) factors or quantities.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
)

from drivetrain.errors import ParameterError

__all__ = [
    "DesignSpec",
    "ModalEvaluation",
    "ParameterSpec",
    "ResponseEvaluation",
    "SteadyEvaluation",
    "SweepSpec",
    "TipInEvaluation",
    "load_spec",
]

Number = float | int
QuantityOrFactor = float | int | str


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ParameterSpec(_Strict):
    """One scattered parameter (and the members tied to it)."""

    dist: Literal["normal", "uniform", "lognormal", "loguniform"] | None = None
    rel_sd: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    sd: QuantityOrFactor | None = None
    low: QuantityOrFactor | None = None
    high: QuantityOrFactor | None = None
    levels: list[QuantityOrFactor] | None = None
    tie: list[str] = Field(default_factory=list)


class DesignSpec(_Strict):
    """The design of experiments.

    ``samples``: Monte Carlo, LHS and Sobol: number of samples; Saltelli: base samples ``N``
    (``N (D + 2)`` evaluations, first and total order; with ``second_order`` ``N (2 D + 2)``
    and the second-order indices of every pair); Morris: trajectories ``r``
    (``r (D + 1)`` evaluations). Ignored by ``grid`` (the product of the levels).
    """

    method: Literal["montecarlo", "lhs", "sobol", "saltelli", "morris", "grid"] = "montecarlo"
    samples: int = Field(default=1024, ge=1)
    chunk: int | None = Field(default=None, ge=1)
    levels: int = Field(default=4, ge=2)  # Morris grid levels
    conf_level: float = Field(default=0.95, gt=0, lt=1)
    resamples: int = Field(default=200, ge=10)  # bootstrap resamples of the indices
    second_order: bool = False  # Saltelli: also the second-order Sobol indices S2


class ModalEvaluation(_Strict):
    """Eigenfrequency of use cases ``name=gear:mode`` (as in ``drivetrain sensitivity``; an
    objective ``:raise``/``:lower`` may follow) or stored use-case names. ``sensitivities``
    adds per sample the local slopes ``d ln f / d ln p`` of every group (paper eq. (19)); a
    ``band_hz`` gives the share of samples outside it."""

    kind: Literal["modal"]
    use_case: str | list[str]
    band_hz: tuple[float, float] | None = None
    sensitivities: bool = False

    @field_validator("band_hz")
    @classmethod
    def _band(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None:
            low, high = value
            if not (math.isfinite(low) and math.isfinite(high) and 0 <= low < high):
                raise ValueError("needs [low, high] in Hz with 0 <= low < high")
        return value


class TipInEvaluation(_Strict):
    """Tip-in time simulation (:class:`drivetrain.simulation.TipIn`); outputs the shuffle
    metrics of the longitudinal acceleration."""

    kind: Literal["tip-in"]
    name: str = "tipin"
    gear: int = Field(default=1, ge=1)
    vehicle_speed: str | None = None
    engine_speed: str | None = None
    torque: str = "150 N*m"
    t_tip: float = Field(default=0.5, ge=0, allow_inf_nan=False)
    rise_time: float = Field(default=0.02, ge=0, allow_inf_nan=False)
    duration: float = Field(default=3.0, gt=0, allow_inf_nan=False)
    sample_rate: float = Field(default=1000.0, gt=0, allow_inf_nan=False)
    metrics: list[str] = Field(default_factory=lambda: ["frequency", "peak_to_peak",
                                                        "damping_ratio"])


class ResponseEvaluation(_Strict):
    """Largest forced-response torque amplitude of one spring for one order over an engine
    speed band (:func:`drivetrain.response.forced_response`)."""

    kind: Literal["response"]
    name: str = "response"
    gear: int = Field(default=5, ge=1)
    order: float = Field(default=3.0, gt=0, allow_inf_nan=False)
    element: str = "c2"
    rpm: str = "800:4000:20"
    excitation: str = "100 N*m"
    damping: str = "elements"


class SteadyEvaluation(_Strict):
    """Steady-periodic cyclic irregularity (:class:`drivetrain.simulation.SteadyPeriodic`, paper
    §4.5, Figure 14): half the peak-to-peak torque of spring ``element`` after ``settle`` [s],
    at ``gear`` and engine ``speed``.

    The drive is either a sinusoidal engine order, ``T = mean_torque + amplitude cos(order
    Omega t)`` (give ``order`` and ``amplitude``), or the crank-angle resolved torque of one
    working cycle of the thermodynamic engine ``engine`` at ``pedal`` (run once per worker: the
    engine runs at the prescribed steady speed, independent of the drivetrain variant).
    """

    kind: Literal["steady"]
    name: str = "steady"
    gear: int = Field(default=5, ge=1)
    speed: str = "1000 rpm"
    element: str = "c7"
    order: float | None = Field(default=None, gt=0)
    amplitude: str | None = None
    mean_torque: str = "100 N*m"
    engine: str | None = None
    pedal: float = Field(default=1.0, ge=0, le=1)
    duration: float = Field(default=2.0, gt=0)
    settle: float = Field(default=1.0, ge=0)
    sample_rate: float = Field(default=5000.0, gt=0)

    @field_validator("order")
    @classmethod
    def _repeats(cls, value: float | None) -> float | None:
        if value is not None and abs(2 * value - round(2 * value)) > 1e-9:
            raise ValueError("order must be a multiple of 0.5 (it repeats over the four-stroke "
                             "cycle of two revolutions)")
        return value


Evaluation = Annotated[ModalEvaluation | TipInEvaluation | ResponseEvaluation | SteadyEvaluation,
                       Field(discriminator="kind")]


class SweepSpec(_Strict):
    """A whole sweep: what is varied, how it is sampled and what is evaluated."""

    vehicle: str = "reference-6cyl"
    modify: str | None = None
    seed: int = 0
    design: DesignSpec = Field(default_factory=DesignSpec)
    parameters: dict[str, ParameterSpec]
    evaluate: list[Evaluation]

    @field_validator("parameters")
    @classmethod
    def _some(cls, value: dict[str, ParameterSpec]) -> dict[str, ParameterSpec]:
        if not value:
            raise ValueError("no parameters to vary")
        return value

    @field_validator("evaluate")
    @classmethod
    def _any(cls, value: list[Any]) -> list[Any]:
        if not value:
            raise ValueError("no evaluation given")
        return value

    def digest(self) -> str:
        """SHA-256 of the canonical JSON form (a store refuses to resume another spec)."""
        text = json.dumps(self.model_dump(mode="json"), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


def load_spec(source: str | Path | dict[str, Any] | SweepSpec) -> SweepSpec:
    """Read a sweep file (TOML path), a mapping or a spec; errors name file, key and value.

    Parameters
    ----------
    source
        The path of a sweep TOML file, the same content as a mapping, or a spec (returned as is).
    """
    if isinstance(source, SweepSpec):
        return source
    origin: str | None = None
    if isinstance(source, dict):
        data = source
    else:
        path = Path(source)
        origin = str(path)
        if not path.exists():
            raise ParameterError("no such sweep file", key="spec", value=str(path))
        from drivetrain.io.toml_files import read_toml

        data = read_toml(path, "sweep")  # binary, non-UTF-8 and bad TOML: one line
    try:
        return SweepSpec.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = _key_as_written(err["loc"])
        message = err["msg"].removeprefix("Value error, ")
        if err["type"] in ("union_tag_not_found", "union_tag_invalid"):
            key, message = f"{key}.kind", f"needs kind = one of {', '.join(_KINDS)}"
        raise ParameterError(message, source=origin, key=key,
                             value=err.get("input") if not isinstance(err.get("input"), dict)
                             else None) from None


_KINDS = ("modal", "tip-in", "response", "steady")


def _key_as_written(loc: tuple[Any, ...]) -> str:
    """Pydantic's location as the dotted key of the file: ``evaluate.0.duration`` (the tag of
    the evaluation kind that pydantic inserts after the index is not part of the file)."""
    parts: list[str] = []
    for i, p in enumerate(loc):
        if p in _KINDS and i > 0 and isinstance(loc[i - 1], int) and loc[0] == "evaluate":
            continue
        parts.append(str(p))
    return ".".join(parts)


QUANTITIES: dict[tuple[str, str], float] = {}
"""The SI values of the quantity strings read in this process, by ``(text, unit)``; a local
pool's workers start with the parent's, so that they need not load the unit registry."""


def quantity(value: object, unit: str, key: str) -> float:
    """:func:`drivetrain.units.parse_quantity` of ``value`` in ``unit``, remembered."""
    if isinstance(value, str) and (value, unit) in QUANTITIES:
        return QUANTITIES[(value, unit)]
    from drivetrain.units import parse_quantity

    result = parse_quantity(value, unit, key=key)
    if isinstance(value, str):
        QUANTITIES[(value, unit)] = result
    return result


def positive_finite(value: float) -> bool:
    return math.isfinite(value) and value > 0
