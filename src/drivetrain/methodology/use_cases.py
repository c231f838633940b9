"""Use cases of the methodology: (gear, mode, objective), paper §3 and §4.3.

A *use case* names one eigenfrequency of the simplified chain (paper §4.1) and the direction it
should move: the paper's shuffle is the 1st mode in 1st gear, to be raised (§3: "a driver prefers
higher frequencies for the first eigenfrequency"); its cyclic irregularity is the 2nd mode in 5th
gear, to be lowered (away from the engine's firing order at low engine speed).

Use cases come from the ``[use_cases]`` table of the vehicle file or from strings such as
``"shuffle=1:1:raise"`` or ``"boom=5:DMF:lower"`` (``name=gear:mode:objective``; the mode by
1-based number or by part of its label).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from drivetrain.errors import ParameterError
from drivetrain.modal import ModalResult, modal_analysis
from drivetrain.stored import stored_type
from drivetrain.vehicles import UseCase, Vehicle

__all__ = [
    "OBJECTIVES",
    "ResolvedUseCase",
    "default_use_cases",
    "parse_use_case",
    "resolve_use_cases",
    "select_use_cases",
]

OBJECTIVES: dict[str, int] = {"raise": +1, "lower": -1}
"""Objective -> sign of the wanted frequency change."""

_SPEC = re.compile(r"^\s*(?P<name>[A-Za-z_][A-Za-z0-9_]*)\s*=\s*(?P<gear>[^:]+?)\s*:\s*"
                   r"(?P<mode>[^:]+?)\s*:\s*(?P<objective>[A-Za-z]+)\s*$")
_FORMAT = "'name=gear:mode:objective', e.g. 'shuffle=1:1:raise' or 'boom=5:DMF:lower'"


@stored_type
@dataclass(frozen=True)
class ResolvedUseCase:
    """A use case bound to a vehicle: its mode found, its frequency known.

    Attributes
    ----------
    name, gear, mode, objective, title
        As defined (``mode`` as given: a number or a label).
    index
        0-based index of the mode in the modal analysis of ``gear`` (ascending frequency).
    frequency_hz
        Eigenfrequency of that mode [Hz].
    label
        Mode label (where its strain energy sits).
    """

    name: str
    gear: int
    mode: int | str
    objective: str
    title: str
    index: int
    frequency_hz: float
    label: str

    @property
    def sign(self) -> int:
        """+1 for a frequency to be raised, -1 for one to be lowered."""
        return OBJECTIVES[self.objective]

    @property
    def mode_number(self) -> int:
        """1-based mode number."""
        return self.index + 1

    def wanted(self, before_hz: float, after_hz: float) -> bool:
        """Whether a change from ``before_hz`` to ``after_hz`` goes the wanted way."""
        return (after_hz - before_hz) * self.sign > 0.0

    def describe(self) -> str:
        """One line, e.g. ``"shuffle: gear 1, mode 1 (sideshafts ...) 2.484 Hz, raise"``."""
        return (f"{self.name}: gear {self.gear}, mode {self.mode_number} ({self.label}) at "
                f"{self.frequency_hz:.3f} Hz, to {self.objective}")


def default_use_cases(vehicle: Vehicle) -> dict[str, UseCase]:
    """The vehicle file's use cases, or the paper's two: shuffle (1st gear, mode 1, raise) and
    cyclic irregularity (5th gear, mode 2, lower; only if the vehicle has a 5th gear).

    Parameters
    ----------
    vehicle
        The vehicle whose ``[use_cases]`` are read.
    """
    if vehicle.use_cases:
        return dict(vehicle.use_cases)
    cases = {"shuffle": UseCase("shuffle", 1, 1, "raise", "shuffle, 1st gear")}
    if vehicle.n_gears >= 5:
        cases["cyclic_irregularity"] = UseCase("cyclic_irregularity", 5, 2, "lower",
                                               "cyclic irregularity, 5th gear")
    return cases


def parse_use_case(text: str) -> UseCase:
    """Read ``"name=gear:mode:objective"`` (e.g. ``"shuffle=1:1:raise"``) into a UseCase.

    The mode is a 1-based number or (part of) a mode label such as ``"DMF"``; the objective is
    ``raise`` or ``lower``. Whether the gear and mode exist is checked by
    :func:`resolve_use_cases`, against a vehicle.

    Parameters
    ----------
    text
        ``"name=gear:mode:objective"``.

    Examples
    --------
    >>> parse_use_case("boom=5:DMF:lower")
    UseCase(name='boom', gear=5, mode='DMF', objective='lower', title='')
    """
    match = _SPEC.match(text)
    if match is None:
        raise ParameterError(f"cannot read the use case; expected {_FORMAT}", key="use case",
                             value=text)
    gear_text, mode_text = match["gear"], match["mode"]
    objective = match["objective"].lower()
    if not gear_text.isdigit():
        raise ParameterError("the gear must be a whole number", key="use case", value=text,
                             expected=_FORMAT)
    if objective not in OBJECTIVES:
        raise ParameterError(f"unknown objective {match['objective']!r}", key="use case",
                             value=text, expected="raise or lower")
    mode: int | str = int(mode_text) if mode_text.isdigit() else mode_text
    return UseCase(match["name"], int(gear_text), mode, objective)


def select_use_cases(
    vehicle: Vehicle, specs: Iterable[str | UseCase] | None = None
) -> dict[str, UseCase]:
    """The use cases to analyse.

    Parameters
    ----------
    vehicle
        Gives the stored use cases (``[use_cases]``) and the defaults.
    specs
        ``None`` or empty: :func:`default_use_cases`. Otherwise each entry is a
        :class:`~drivetrain.vehicles.UseCase`, the name of a stored use case (``"shuffle"``) or a
        string ``"name=gear:mode:objective"``.
    """
    specs = list(specs or [])
    if not specs:
        return default_use_cases(vehicle)
    stored = default_use_cases(vehicle)
    cases: dict[str, UseCase] = {}
    for spec in specs:
        if isinstance(spec, UseCase):
            case = spec
        elif spec.strip() in stored:
            case = stored[spec.strip()]
        elif "=" in spec:
            case = parse_use_case(spec)
        else:
            raise ParameterError(
                f"neither a stored use case ({', '.join(stored) or 'none stored'}) nor a "
                f"definition {_FORMAT}", key="use case", value=spec)
        if case.name in cases:
            raise ParameterError("use case named twice", key="use case", value=case.name)
        cases[case.name] = case
    return cases


def _mode_index(result: ModalResult, mode: int | str) -> int:
    """0-based mode index; a label given in full wins over labels that merely contain it
    (``"DMF"`` is the mode labelled ``DMF``, not ``sideshafts + DMF / shuffle``)."""
    if isinstance(mode, str):
        exact = [i for i, label in enumerate(result.labels) if label.lower() == mode.lower()]
        if len(exact) == 1:
            return exact[0]
    return result.mode_index(mode)


def resolve_use_cases(
    vehicle: Vehicle,
    cases: Mapping[str, UseCase] | Iterable[UseCase],
    modes: dict[int, ModalResult] | None = None,
) -> list[ResolvedUseCase]:
    """Find each use case's mode in the modal analysis of its gear.

    Parameters
    ----------
    vehicle
        The vehicle whose simplified chain is analysed.
    cases
        The use cases (a mapping name -> UseCase or an iterable).
    modes
        Optional cache gear -> modal analysis of ``vehicle``; filled as gears are analysed.

    Raises
    ------
    ParameterError
        If a gear or a mode does not exist, or an objective is unknown.
    """
    modes = {} if modes is None else modes
    items = list(cases.values()) if isinstance(cases, Mapping) else list(cases)
    resolved = []
    for case in items:
        key = f"use_cases.{case.name}"
        if case.objective not in OBJECTIVES:
            raise ParameterError("unknown objective", key=f"{key}.objective",
                                 value=case.objective, expected="raise or lower")
        vehicle.check_gear(case.gear)
        if case.gear not in modes:
            modes[case.gear] = modal_analysis(vehicle, case.gear)
        result = modes[case.gear]
        stored = vehicle.use_cases.get(case.name) == case
        try:
            index = _mode_index(result, case.mode)
        except ValueError as exc:
            raise ParameterError(str(exc), source=vehicle.path if stored else None,
                                 key=f"{key}.mode" if stored else f"use case {case.name}",
                                 value=case.mode) from None
        resolved.append(ResolvedUseCase(
            name=case.name, gear=int(case.gear), mode=case.mode, objective=case.objective,
            title=case.title or case.name.replace("_", " "), index=index,
            frequency_hz=float(result.frequencies_hz[index]), label=result.labels[index]))
    if not resolved:
        raise ParameterError("no use cases to analyse", key="use cases")
    return resolved
