"""Calibration specs: model updating described in a TOML file.

A spec names a vehicle, the priors (starting values), the parameter groups to fit with their
bounds, and the target eigenfrequencies (each of the vehicle itself or of a named modification).
Built-in specs live in ``drivetrain/vehicles/data/calibration/<name>.toml``; the one named like a
built-in vehicle derives that vehicle's fitted values.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from drivetrain.errors import ParameterError
from drivetrain.sensitivity.fitting import FitResult, FrequencyTarget, calibrate
from drivetrain.units import parse_quantity
from drivetrain.vehicles import Vehicle, load_vehicle

__all__ = ["CalibrationSpec", "load_calibration_spec", "run_calibration"]

_UNITS = {"inertia": "kg*m^2", "stiffness": "N*m/rad"}


@dataclass(frozen=True)
class CalibrationSpec:
    """A parsed calibration spec.

    Parameters
    ----------
    prior
        The vehicle whose values are the priors of the fit.
    groups
        Parameter groups fitted with one common factor each (``("c7", "c8")``).
    bounds
        Parameter -> ``(lower, upper)`` in SI units.
    targets
        The eigenfrequencies to reach.
    prior_weight
        Weight of the pull towards the prior values (``None``: the default of
        :func:`~drivetrain.sensitivity.calibrate`).
    path
        The spec file.
    """

    prior: Vehicle
    groups: list[tuple[str, ...]]
    bounds: dict[str, tuple[float, float]]
    targets: list[FrequencyTarget]
    prior_weight: float | None
    path: Path


def _builtin(name: str) -> Path | None:
    entry = resources.files("drivetrain.vehicles") / "data" / "calibration" / f"{name}.toml"
    return Path(str(entry)) if entry.is_file() else None


def load_calibration_spec(name_or_path: str | Path) -> CalibrationSpec:
    """Read a calibration spec (built-in name or TOML path) and validate it.

    Parameters
    ----------
    name_or_path
        A built-in spec name (e.g. ``"reference-6cyl"``) or the path of a spec TOML file.
    """
    path = _builtin(str(name_or_path)) or Path(name_or_path)
    if not path.is_file():
        raise ParameterError("no such calibration spec (file or built-in name)", source=path)
    try:
        data: dict[str, Any] = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"not valid TOML: {exc}", source=path) from None
    allowed = {"vehicle", "prior_weight", "priors", "parameters", "targets"}
    for key in data:
        if key not in allowed:
            raise ParameterError(f"unknown key; allowed: {', '.join(sorted(allowed))}",
                                 source=path, key=key)
    for key in ("vehicle", "parameters", "targets"):
        if key not in data:
            raise ParameterError("missing key", source=path, key=key)
    vehicle_ref = str(data["vehicle"])
    candidate = (path.parent / vehicle_ref)
    vehicle = load_vehicle(candidate if candidate.suffix == ".toml" and candidate.exists()
                           else vehicle_ref)

    def unit_of(name: str, key: str) -> str:
        if name.split("[")[0] not in vehicle.info:
            raise ParameterError("unknown parameter of the vehicle", source=path, key=key,
                                 value=name)
        kind = vehicle.info[name.split("[")[0]].kind
        if kind not in _UNITS:
            raise ParameterError("only inertias and stiffnesses can be calibrated", source=path,
                                 key=key, value=name)
        return _UNITS[kind]

    priors = {name: parse_quantity(value, unit_of(name, f"priors.{name}"), source=path,
                                   key=f"priors.{name}", positive=True)
              for name, value in data.get("priors", {}).items()}
    prior = vehicle.with_values(priors) if priors else vehicle
    groups: list[tuple[str, ...]] = []
    bounds: dict[str, tuple[float, float]] = {}
    for i, entry in enumerate(data["parameters"]):
        key = f"parameters[{i}]"
        names = entry.get("names")
        if not names or not isinstance(names, list):
            raise ParameterError("needs a non-empty list 'names'", source=path, key=key)
        unit = unit_of(names[0], f"{key}.names")
        groups.append(tuple(str(n) for n in names))
        if "lower" in entry or "upper" in entry:
            lower = parse_quantity(entry.get("lower"), unit, source=path, key=f"{key}.lower",
                                   positive=True)
            upper = parse_quantity(entry.get("upper"), unit, source=path, key=f"{key}.upper",
                                   positive=True)
            if lower >= upper:
                raise ParameterError("lower bound must be below the upper bound", source=path,
                                     key=key, value=(entry.get("lower"), entry.get("upper")))
            bounds[names[0]] = (lower, upper)
    targets = []
    for i, entry in enumerate(data["targets"]):
        key = f"targets[{i}]"
        for required in ("gear", "mode", "frequency"):
            if required not in entry:
                raise ParameterError("missing key", source=path, key=f"{key}.{required}")
        targets.append(FrequencyTarget(
            gear=int(entry["gear"]), mode=entry["mode"],
            frequency_hz=parse_quantity(entry["frequency"], "Hz", source=path,
                                        key=f"{key}.frequency", positive=True),
            modification=entry.get("modification") or None,
            weight=float(entry.get("weight", 1.0)), name=str(entry.get("name", ""))))
    weight = data.get("prior_weight")
    return CalibrationSpec(prior, groups, bounds, targets,
                           None if weight is None else float(weight), path)


def run_calibration(spec: CalibrationSpec | str | Path) -> FitResult:
    """Run a calibration spec (object, built-in name or path) and return the fit.

    Parameters
    ----------
    spec
        A :class:`CalibrationSpec`, or a built-in name or path for :func:`load_calibration_spec`.
    """
    if not isinstance(spec, CalibrationSpec):
        spec = load_calibration_spec(spec)
    return calibrate(spec.prior, spec.targets, spec.groups, bounds=spec.bounds,
                     prior_weight=spec.prior_weight)
