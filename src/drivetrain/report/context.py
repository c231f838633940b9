"""What the sections of a study share: the vehicle, its variants, the use cases, the options and
a cache of modal analyses and intermediate results."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from drivetrain.methodology.use_cases import ResolvedUseCase
from drivetrain.modal import ModalResult, modal_analysis
from drivetrain.plotting.save import FORMATS
from drivetrain.vehicles import UseCase, Vehicle

__all__ = ["StudyConfig", "StudyContext"]


@dataclass(frozen=True)
class StudyConfig:
    """Options of a study (all have defaults that reproduce the paper on the reference vehicle).

    Attributes
    ----------
    use_cases
        Use case specs (names, ``"name=gear:mode:objective"``); default: the vehicle's.
    modifications
        Extra variants (``"name: expression"``) beside those stored in the vehicle file.
    orders
        Extra engine orders for the Campbell diagram beside the firing order (the paper's
        vehicle adds 1.5, its three-cylinder derivative, Figure 11).
    campbell_from_rpm
        Start of the Campbell speed grid (default 0: the resonances passed below idle show).
    campbell_points
        Speeds of the Campbell grid.
    factor
        Nominal size of a ranked measure (largest factor), default 2 as in mod1.
    max_factor
        Admissible variations ``[1/max_factor, max_factor]`` for trade-offs and Pareto fronts.
    pareto_points
        Grid points per parameter group of a Pareto front.
    targets
        Use case -> target frequency [Hz] for the "how much" of the ranked pairs; ``None``: the
        paper's mod1 values for the paper's vehicle, none otherwise.
    formats
        Figure file formats.
    interactive
        Also write ``interactive.html`` (plotly, inlined).
    engine
        Engine model of the time simulations of §4.5 (built-in name or TOML file); ``None``:
        the three-cylinder for the paper's vehicle, no simulation for others.
    simulate
        Run the time simulations of §4.5 at all.
    tip_in_rpm
        Engine speed before the tip-in [rpm].
    measurement
        A measured tip-in (CSV or MDF4; at 18 km/h, 150 N*m after the tip-in): adds the
        measurement section (:mod:`drivetrain.report.measurement`); ``None``: no section.
    measurement_channel, measurement_gear, measurement_variable, measurement_parameters
        Its channel (default: the first), gear, the simulated variable it is compared with and
        the parameters (groups ``"c7+c8"``) to update (default: the stiffest lever of the
        shuffle).
    """

    use_cases: tuple[str | UseCase, ...] = ()
    modifications: tuple[str, ...] = ()
    orders: tuple[float, ...] = ()
    campbell_from_rpm: float = 0.0
    campbell_points: int = 61
    factor: float = 2.0
    max_factor: float = 4.0
    pareto_points: int = 41
    targets: Mapping[str, float] | None = None
    formats: tuple[str, ...] = FORMATS
    interactive: bool = True
    engine: str | None = None
    simulate: bool = True
    tip_in_rpm: float = 1500.0
    measurement: str | None = None
    measurement_channel: str | None = None
    measurement_gear: int = 1
    measurement_variable: str = "acceleration"
    measurement_parameters: tuple[str, ...] = ()


@dataclass
class StudyContext:
    """Shared state of one study run; sections read it and may store results in ``shared``."""

    vehicle: Vehicle
    config: StudyConfig
    variants: dict[str, Vehicle]
    use_cases: dict[str, UseCase]
    resolved: list[ResolvedUseCase]
    modes: dict[tuple[str, int], ModalResult] = field(default_factory=dict)
    shared: dict[str, Any] = field(default_factory=dict)

    def modal(self, variant: str, gear: int) -> ModalResult:
        """Modal analysis of a variant in a gear (computed once)."""
        key = (variant, gear)
        if key not in self.modes:
            self.modes[key] = modal_analysis(self.variants[variant], gear)
        return self.modes[key]

    def gear_name(self, gear: int) -> str:
        names = self.vehicle.gear_names
        return f"{names[gear - 1]} gear" if names else f"gear {gear}"
