"""The state of the live explorer and every number its views show, without any web framework.

An :class:`ExplorerState` holds the vehicle as loaded, the modification applied to it (presets
and typed expressions, as modification expressions of :mod:`drivetrain.vehicles.modify`) and one
scale factor per slider on top of that. Every change is computed on a copy first and committed
only when the modified vehicle and its modal analysis of every gear succeed, so a bad input
leaves the previous state as it was (the caller shows the error's message). The views read
plain data from here: the eigenfrequency table of every gear (:meth:`frequency_table`), the
sensitivity bars of a use case (paper eq. (20)-(21), Fig. 7-10), a mode shape, the Campbell
lines and crossings (paper Figure 11), the forced-response order cut of a spring and the
"how much" variation for a target frequency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import DrivetrainError, ParameterError

if TYPE_CHECKING:
    from drivetrain.methodology.use_cases import ResolvedUseCase
    from drivetrain.modal import ModalResult
    from drivetrain.vehicles import Vehicle

__all__ = ["FACTOR_RANGE", "SLIDER_KINDS", "ExplorerState", "Slider", "format_value"]

FACTOR_RANGE = (0.1, 10.0)
"""Smallest and largest slider factor (a log-scale slider over two decades)."""

SLIDER_KINDS = ("inertia", "stiffness", "damping")
"""Parameter kinds that get a slider."""

DAMPING_CHOICES = ("elements", "zeta=0.02", "zeta=0.05", "elements, zeta=0.02")
"""Damping models offered for the order cut (:func:`drivetrain.response.damping.parse_damping`)."""

_DIGITS = 6  # significant digits of a factor in an expression (and in the state: exact round trip)


def format_value(value: float, unit: str) -> str:
    """A value in SI ``unit`` for display, with a k or M prefix where it reads better.

    Parameters
    ----------
    value
        The value in ``unit``.
    unit
        ``"kg*m^2"``, ``"N*m/rad"``, ``"N*m*s/rad"`` or another unit string.

    Examples
    --------
    >>> format_value(14520.0, "N*m/rad")
    '14.52 kN*m/rad'
    >>> format_value(0.2157, "kg*m^2")
    '0.2157 kg*m^2'
    """
    if unit.startswith("N*m") and abs(value) >= 1e6:
        return f"{value / 1e6:.4g} M{unit}"
    if unit.startswith("N*m") and abs(value) >= 1e4:
        return f"{value / 1e3:.4g} k{unit}"
    return f"{value:.4g} {unit}".strip()


@dataclass(frozen=True)
class Slider:
    """What a slider shows: parameter, kind, unit, title and the values.

    Attributes
    ----------
    name
        Parameter name (``"c7"``, ``"c2.damping"``).
    kind
        ``"inertia"``, ``"stiffness"`` or ``"damping"``.
    unit
        SI unit.
    title
        From the vehicle file.
    factor
        Current factor on the value of the base (preset and expressions).
    value
        Current value in the engaged gear [unit].
    """

    name: str
    kind: str
    unit: str
    title: str
    factor: float
    value: float

    @property
    def heading(self) -> str:
        """``"c7 sideshaft right"`` (the title cut to 30 characters)."""
        title = self.title if len(self.title) <= 30 else self.title[:29] + "…"
        return f"{self.name} {title}"

    @property
    def text(self) -> str:
        """``"c7 sideshaft right: 14.52 kN*m/rad"`` (the title cut to 30 characters)."""
        return f"{self.heading}: {format_value(self.value, self.unit)}"


def _modal_all(vehicle: Vehicle) -> dict[int, ModalResult]:
    from drivetrain.modal import modal_analysis

    return {g: modal_analysis(vehicle, g) for g in range(1, vehicle.n_gears + 1)}


class ExplorerState:
    """The explorer's model: a vehicle, its modification, the selections and the derived data.

    Parameters
    ----------
    vehicle
        The vehicle as loaded (a built-in set or a file).

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> state = ExplorerState(load_vehicle("reference-6cyl"))
    >>> state.set_factor("c7", 2.0)
    >>> state.expression
    'c7*=2'
    """

    def __init__(self, vehicle: Vehicle) -> None:
        from drivetrain.methodology.use_cases import default_use_cases

        self.original = vehicle
        self._base = vehicle
        self.factors: dict[str, float] = {}
        self.slider_names = tuple(n for n, i in vehicle.info.items() if i.kind in SLIDER_KINDS)
        self._cases = default_use_cases(vehicle)
        self._commit(vehicle, {})
        self.gear = 1
        self.use_case = next(iter(self._cases), "")
        self.mode = 1
        springs = self.modes[1].network.spring_names
        self.spring = springs[0]
        self.order = float(vehicle.engine.firing_order)
        self.damping = DAMPING_CHOICES[0]

    # -- the modification ---------------------------------------------------------------------
    @property
    def vehicle(self) -> Vehicle:
        """The current vehicle: the loaded one with the whole modification applied."""
        return self._current

    @property
    def expression(self) -> str:
        """The current modification as one expression (``""``: none), applied left to right to
        the loaded vehicle it gives :attr:`vehicle` exactly."""
        return ", ".join(self._current.applied)

    def _factor_expression(self, factors: dict[str, float]) -> str:
        return ", ".join(f"{n}*={f:.{_DIGITS}g}" for n, f in factors.items() if f != 1.0)

    def _build(self, base: Vehicle, factors: dict[str, float]) -> Vehicle:
        text = self._factor_expression(factors)
        return base.modify(text) if text else base

    def _commit(self, vehicle: Vehicle, factors: dict[str, float],
                base: Vehicle | None = None) -> None:
        """Analyse ``vehicle`` in every gear and resolve the use cases; only then take it."""
        from drivetrain.methodology.use_cases import resolve_use_cases

        modes = _modal_all(vehicle)
        cases = resolve_use_cases(vehicle, self._cases, modes) if self._cases else []
        self._current = vehicle
        self.factors = factors
        if base is not None:
            self._base = base
        self.modes = modes
        """Gear -> modal analysis of the current vehicle (simplified chain, paper §4.1)."""
        self.cases: dict[str, ResolvedUseCase] = {c.name: c for c in cases}
        """Use-case name -> the use case resolved on the current vehicle."""

    def set_factor(self, name: str, factor: float) -> None:
        """Scale parameter ``name`` by ``factor`` relative to the base (preset, expressions).

        Raises
        ------
        ParameterError
            For an unknown slider, a factor outside :data:`FACTOR_RANGE`, or a value the
            vehicle refuses (out of its sensible range); the state is then unchanged.
        """
        if name not in self.slider_names:
            raise ParameterError("has no slider", key=name,
                                 expected="one of " + ", ".join(self.slider_names))
        lo, hi = FACTOR_RANGE
        factor = float(factor)
        if not (math.isfinite(factor) and lo * (1 - 1e-9) <= factor <= hi * (1 + 1e-9)):
            raise ParameterError("factor out of range", key=name, value=factor,
                                 expected=f"a factor {lo:g} .. {hi:g}")
        factor = float(f"{factor:.{_DIGITS}g}")
        factors = {**self.factors, name: factor}
        if factor == 1.0:
            factors.pop(name)
        self._commit(self._build(self._base, factors), factors)

    def reset(self, name: str | None = None) -> None:
        """Slider ``name`` back to factor 1 (``None``: every slider)."""
        factors = {} if name is None else {k: v for k, v in self.factors.items() if k != name}
        self._commit(self._build(self._base, factors), factors)

    def presets(self) -> dict[str, str]:
        """``"original"`` and the vehicle file's modifications: name -> title with expression."""
        out = {"original": "the vehicle as loaded"}
        for name, (expression, title) in self.original.modifications.items():
            out[name] = f"{title}: {expression}" if title else expression
        return out

    def apply_preset(self, name: str) -> None:
        """Start again from the loaded vehicle with a stored modification (``"original"``:
        none); the sliders go back to 1."""
        if name == "original":
            vehicle = self.original
        elif name in self.original.modifications:
            vehicle = self.original.modify(name)
        else:
            raise ParameterError("unknown preset", key="preset", value=name,
                                 expected="one of " + ", ".join(self.presets()))
        self._commit(vehicle, {}, base=vehicle)

    def apply_expression(self, text: str) -> None:
        """Apply a modification expression (or a stored modification's name) to the current
        vehicle; the sliders' factors become part of the base and go back to 1.

        Raises
        ------
        ModificationError, ParameterError
            For an expression that does not parse or gives an invalid vehicle (state unchanged).
        """
        vehicle = self._current.modify(text)
        self._commit(vehicle, {}, base=vehicle)

    def sliders(self) -> list[Slider]:
        """Every slider with its current factor and value in the engaged gear."""
        out = []
        for name in self.slider_names:
            info = self.original.info[name]
            out.append(Slider(name, info.kind, info.unit, info.title,
                              self.factors.get(name, 1.0),
                              self._current.value_in_gear(name, self.gear)))
        return out

    # -- selections ---------------------------------------------------------------------------
    def set_gear(self, gear: int) -> None:
        """Engage ``gear`` (1-based) for the gear-dependent views."""
        self.original.check_gear(int(gear))
        self.gear = int(gear)
        self.mode = min(self.mode, len(self.modes[self.gear].frequencies_hz))

    def set_mode(self, mode: int) -> None:
        """Select the mode (1-based) whose shape is shown."""
        n = len(self.modes[self.gear].frequencies_hz)
        if not 1 <= int(mode) <= n:
            raise ParameterError("mode does not exist", key="mode", value=mode,
                                 expected=f"1..{n}")
        self.mode = int(mode)

    def set_use_case(self, name: str) -> None:
        """Select the use case whose sensitivity bars are shown."""
        if name not in self.cases:
            raise ParameterError("unknown use case", key="use case", value=name,
                                 expected="one of " + ", ".join(self.cases))
        self.use_case = name

    # -- views --------------------------------------------------------------------------------
    def frequency_table(self) -> dict[str, Any]:
        """Eigenfrequencies of every gear.

        Returns
        -------
        dict
            ``gears`` (1-based), ``gear_names``, ``modes`` (1-based), ``frequency_hz`` (gear,
            mode) [Hz], ``labels`` (gear, mode) and ``highlight``: (gear, mode) -> use-case name.
        """
        gears = list(self.modes)
        n = max(len(self.modes[g].frequencies_hz) for g in gears)
        freq = np.full((len(gears), n), np.nan)
        labels = [["" for _ in range(n)] for _ in gears]
        for a, g in enumerate(gears):
            f = self.modes[g].frequencies_hz
            freq[a, :len(f)] = f
            labels[a][:len(f)] = self.modes[g].labels
        highlight = {(c.gear, c.mode_number): c.name for c in self.cases.values()}
        return {"gears": gears, "gear_names": list(self.original.gear_names),
                "modes": list(range(1, n + 1)), "frequency_hz": freq, "labels": labels,
                "highlight": highlight}

    def sensitivity_bars(self, name: str | None = None) -> dict[str, Any]:
        """phi of every spring (eq. (20)) and kappa of every inertia (eq. (21)) of a use case's
        mode (paper Fig. 7-10).

        Returns
        -------
        dict
            ``case`` (the resolved use case), ``springs``, ``phi``, ``inertias``, ``kappa``.
        """
        case = self.cases[name or self.use_case]
        result = self.modes[case.gear]
        return {"case": case, "springs": list(result.network.spring_names),
                "phi": result.phi[:, case.index].copy(),
                "inertias": list(result.network.inertia_names),
                "kappa": result.kappa[:, case.index].copy()}

    def mode_shape(self) -> dict[str, Any]:
        """The selected mode of the engaged gear: ``dofs``, ``shape`` (largest entry 1),
        ``frequency_hz`` and ``label``."""
        result = self.modes[self.gear]
        i = self.mode - 1
        return {"dofs": list(result.network.dofs), "shape": result.shape_max[:, i].copy(),
                "frequency_hz": float(result.frequencies_hz[i]), "label": result.labels[i]}

    def campbell_lines(self, points: int = 2) -> dict[str, Any]:
        """Campbell diagram of the engaged gear (paper Figure 11).

        The simplified chain does not depend on engine speed, so each mode is a horizontal line
        and an order ``k`` crosses mode ``f`` at ``n = 60 f / k`` (the crossing formula of
        :mod:`drivetrain.methodology.campbell`).

        Returns
        -------
        dict
            ``rpm`` (0 .. maximum speed), ``frequency_hz`` per mode, ``labels``, ``orders`` and
            ``crossings``: a list of dicts ``order``, ``mode``, ``speed_rpm``, ``frequency_hz``,
            ``operating`` (between idle and maximum speed).
        """
        from drivetrain.methodology.campbell import engine_orders

        engine = self.original.engine
        top = engine.max_rpm
        result = self.modes[self.gear]
        orders = engine_orders(self.original)
        crossings = []
        for order in orders:
            for m, f in enumerate(result.frequencies_hz):
                speed = 60.0 * float(f) / order
                if speed <= top:
                    crossings.append({"order": order, "mode": m + 1, "speed_rpm": speed,
                                      "frequency_hz": float(f),
                                      "operating": bool(engine.idle_rpm <= speed <= top)})
        return {"rpm": np.linspace(0.0, top, points), "frequency_hz": result.frequencies_hz.copy(),
                "labels": list(result.labels), "orders": orders, "crossings": crossings,
                "idle_rpm": engine.idle_rpm, "max_rpm": top}

    def set_order_cut(self, spring: str | None = None, order: float | None = None,
                      damping: str | None = None) -> None:
        """Choose the spring, engine order and damping model of the order cut (checked)."""
        from drivetrain.response.damping import parse_damping

        springs = self.modes[self.gear].network.spring_names
        if spring is not None and spring not in springs:
            raise ParameterError("unknown spring", key="spring", value=spring,
                                 expected="one of " + ", ".join(springs))
        if order is not None and not (math.isfinite(float(order)) and float(order) > 0):
            raise ParameterError("an engine order must be positive", key="order", value=order,
                                 expected="order > 0 [1/rev]")
        if damping is not None:
            parse_damping(damping)
        self.spring = spring or self.spring
        self.order = float(order) if order is not None else self.order
        self.damping = damping or self.damping

    def order_cut(self, points: int = 240) -> dict[str, Any]:
        """Forced-response order cut: the torque amplitude of the chosen spring at the chosen
        engine order over engine speed, engaged gear, 100 N*m excitation at the engine node
        (:func:`drivetrain.response.order_cut`: the numbers of
        :func:`drivetrain.response.forced_response`, simplified chain).

        Returns
        -------
        dict
            ``rpm``, ``amplitude`` [N*m], ``spring``, ``order``, ``damping``, ``peak_rpm`` and
            ``peak`` (the largest amplitude and where).
        """
        from drivetrain.response import order_cut

        engine = self.original.engine
        rpm = np.linspace(engine.idle_rpm, engine.max_rpm, points)
        speeds, amplitude = order_cut(self._current, self.gear, self.order, self.spring,
                                      damping=self.damping, rpm=rpm)
        k = int(np.argmax(amplitude))
        return {"rpm": speeds, "amplitude": amplitude, "spring": self.spring,
                "order": self.order, "damping": self.damping,
                "peak_rpm": float(speeds[k]), "peak": float(amplitude[k])}

    def how_much(self, target_hz: float, parameter: str,
                 case: str | None = None) -> dict[str, Any]:
        """The exact factor on ``parameter`` that moves a use case's eigenfrequency to
        ``target_hz`` (:func:`drivetrain.sensitivity.required_variation`, factor within
        0.1 .. 10).

        Returns
        -------
        dict
            ``success``, ``factor``, ``expression``, ``achieved_hz``, ``start_hz``, ``text``.
        """
        from drivetrain.sensitivity import FrequencyTarget, required_variation

        target = float(target_hz)
        if not (math.isfinite(target) and target > 0):
            raise ParameterError("must be a positive frequency", key="target", value=target_hz,
                                 expected="Hz > 0")
        if parameter not in self.slider_names or self.original.info[parameter].kind == "damping":
            names = [n for n in self.slider_names if self.original.info[n].kind != "damping"]
            raise ParameterError("is no stiffness or inertia", key="parameter",
                                 value=parameter, expected="one of " + ", ".join(names))
        resolved = self.cases[case or self.use_case]
        fit = required_variation(self._current, FrequencyTarget(
            gear=resolved.gear, mode=resolved.mode_number, frequency_hz=target), [parameter],
            max_factor=FACTOR_RANGE[1])
        d = fit.dataset
        factor = float(d["factor"].values[0])
        achieved = float(d["achieved"].values[0])
        start = float(d["start"].values[0])
        expression = fit.modification(digits=_DIGITS)
        status = "reached" if fit.success else "not reachable within x0.1 .. x10"
        text = (f"{resolved.name} (gear {resolved.gear}, mode {resolved.mode_number}): "
                f"{start:.3f} Hz -> {achieved:.3f} Hz with {parameter} x{factor:.4g} "
                f"({status}); as a modification: {expression}")
        return {"success": fit.success, "factor": factor, "expression": expression,
                "achieved_hz": achieved, "start_hz": start, "text": text}

    def monte_carlo(self, spread: float = 0.05, samples: int = 400,
                    seed: int = 1) -> dict[str, Any]:
        """Production scatter: quantiles of every eigenfrequency of the engaged gear when every
        stiffness and inertia of the chain scatters log-normally with relative standard
        deviation ``spread`` (independent; fixed ``seed``: the same numbers every time).

        Returns
        -------
        dict
            ``quantiles`` (0.05, 0.5, 0.95), ``frequency_hz`` (quantile, mode) [Hz] and
            ``nominal_hz``.
        """
        from drivetrain.modal import modal_sweep

        if not (math.isfinite(spread) and 0.0 < spread <= 0.5):
            raise ParameterError("out of range", key="spread", value=spread,
                                 expected="a relative standard deviation 0 .. 0.5")
        network = self._current.simplified(self.gear)
        rng = np.random.default_rng(seed)
        sigma = math.sqrt(math.log1p(spread ** 2))  # log-normal with that relative std
        c = network.stiffness * np.exp(rng.normal(-sigma ** 2 / 2, sigma,
                                                  (samples, len(network.stiffness))))
        j = network.inertia * np.exp(rng.normal(-sigma ** 2 / 2, sigma,
                                                (samples, len(network.inertia))))
        sweep = modal_sweep(network, c, j, sensitivities=False, backend="numpy")
        q = (0.05, 0.5, 0.95)
        return {"quantiles": q, "frequency_hz": np.quantile(sweep.frequencies_hz, q, axis=0),
                "nominal_hz": self.modes[self.gear].frequencies_hz.copy()}

    # -- saving -------------------------------------------------------------------------------
    def save(self, folder: str | Path) -> list[Path]:
        """Write the current modification into ``folder``: ``modification.txt`` (the expression)
        and ``vehicle.toml`` (the modified vehicle as a file the loader reads).

        The folder is assembled by :func:`drivetrain.io.atomic.atomic_output_dir`: written
        atomically, refused when it holds files drivetrain did not write.

        Returns
        -------
        list of Path
            The two files written.
        """
        from drivetrain.explore.vehicle_file import modified_vehicle_toml
        from drivetrain.io.atomic import atomic_output_dir

        if not str(folder).strip():
            raise ParameterError("name a folder", key="folder", value=str(folder))
        path = Path(folder).expanduser()
        toml_text = modified_vehicle_toml(self.original, self._current, self.expression)
        with atomic_output_dir(path, force=False, command="explore") as tmp:
            (tmp / "modification.txt").write_text((self.expression or "") + "\n",
                                                  encoding="utf-8")
            (tmp / "vehicle.toml").write_text(toml_text, encoding="utf-8")
        return [path / "modification.txt", path / "vehicle.toml"]


def error_message(exc: BaseException) -> str:
    """The one-line message the page shows for an error of an input or an analysis."""
    if isinstance(exc, DrivetrainError | ValueError | ArithmeticError | KeyError):
        text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
        return " ".join(text.split())
    return f"{type(exc).__name__}: {' '.join(str(exc).split())}"
