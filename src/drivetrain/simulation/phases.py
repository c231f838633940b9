"""A simulation as a sequence of phases, each a :class:`DrivetrainModel` of its own network.

A gear shift changes the topology: the engaged stage goes, the engine side runs free (neutral),
another stage comes. Each phase is an ordinary model with its own network; at each switch the
state is carried over by name and the speeds by an impulsive, perfectly plastic constraint:

* twists by spring name (a spring of both networks keeps its twist, so its torque is continuous;
  its stiffness must not change); a spring only in the new network engages *unloaded* (twist
  0) and *synchronised*: its twist rate is held at zero at the instant (a dog clutch after the
  synchroniser, a clutch modelled as closing at once); a spring with a clutch (a series friction
  element) engages unloaded with its twist rate free, the slip taken by its slider; a spring
  only in the old network is released, its strain energy is lost (``k e^2 / 2`` of a clutch's
  series spring);
* the vehicle speed as it is (the tires transmit no impulse), and any further state of the
  layout (internal states of elements, after ``[z, w, v]``) by its name in
  :attr:`DrivetrainModel.state_names` (zero when the old model has no state of that name);
* the generalised speeds by the momentum-conserving projection in node space: with ``T_X`` the
  node maps of network ``X`` (:meth:`Network.node_map` of the inertia nodes), ``J`` the
  inertias, ``N`` a basis of the speeds of ``B`` that leave every new spring untwisted
  (``N = I`` without new springs),

  .. math::  w_B = N (N^T T_B^T J T_B N)^{-1} N^T T_B^T J T_A w_A .

  This is the velocity of ``B`` closest to the old motion in the kinetic-energy metric (a
  ``J``-orthogonal projection), so the generalised momentum ``N^T T_B^T J v`` of every motion
  ``B`` allows is conserved (the impulse of the constraint does no work on them) and the kinetic
  energy cannot grow: ``E_lost = E_A - E_B >= 0`` (Kelvin's theorem on impulsive constraints).

The results of all phases are joined into one :class:`SimulationResult` (samples of a phase
after its start; the state just after a switch is the first sample of the next phase's
integration and is not repeated), with the variables ``gear`` and ``phase`` per sample and the
switches in the attributes (``switch_times_s``, ``switch_energy_lost_J``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import Network
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import Solver
    from drivetrain.simulation.result import SimulationResult

__all__ = ["Phase", "PhasedRun", "Switch", "project_speeds", "simulate_phases", "switch_state",
           "with_network"]


@dataclass(frozen=True)
class Phase:
    """One phase: a model, its torque (in simulation time) and the time it ends [s].

    Parameters
    ----------
    model
        The model of this phase (its own network).
    torque
        Engine torque over the phase, in the absolute simulation time; or a function of the
        state at the phase's start that returns it (a controller set up at the switch).
    t_end
        End of the phase [s].
    gear
        Engaged gear recorded per sample (0: neutral).
    label
        Name of the phase (``"ramp-down"``, ``"neutral"``, ...).
    """

    model: DrivetrainModel
    torque: TorqueInput | Callable[[np.ndarray], TorqueInput]
    t_end: float
    gear: int = 0
    label: str = ""

    def torque_from(self, y: np.ndarray) -> TorqueInput:
        """The torque of the phase; a factory is called with the state at the phase's start."""
        return self.torque if isinstance(self.torque, TorqueInput) else self.torque(y)


@dataclass(frozen=True)
class Switch:
    """What happened at a switch between two phases.

    Attributes
    ----------
    time
        Time of the switch [s].
    before, after
        Labels of the phases.
    energy_before, energy_after
        Energy of the state before and after [J] (:meth:`DrivetrainModel.energy`).
    kinetic_lost
        Kinetic energy taken by the plastic constraint [J] (>= 0).
    strain_lost
        Strain energy of the released springs [J] (>= 0).
    released, engaged
        Springs only in the old network, and only in the new one.
    """

    time: float
    before: str
    after: str
    energy_before: float
    energy_after: float
    kinetic_lost: float
    strain_lost: float
    released: tuple[str, ...] = ()
    engaged: tuple[str, ...] = ()

    @property
    def energy_lost(self) -> float:
        """``E_before - E_after`` [J]; never negative (module docstring)."""
        return self.energy_before - self.energy_after

    def to_dict(self) -> dict[str, Any]:
        return {"time": self.time, "before": self.before, "after": self.after,
                "energy_before": self.energy_before, "energy_after": self.energy_after,
                "energy_lost": self.energy_lost, "kinetic_lost": self.kinetic_lost,
                "strain_lost": self.strain_lost, "released": list(self.released),
                "engaged": list(self.engaged)}


def _null_space(matrix: np.ndarray, n: int) -> np.ndarray:
    """Orthonormal basis of ``{x : matrix x = 0}`` (SVD, relative rank tolerance)."""
    if matrix.size == 0:
        return np.eye(n)
    _, sv, vt = np.linalg.svd(matrix)
    tol = max(matrix.shape) * np.finfo(float).eps * (sv[0] if sv.size else 0.0)
    rank = int(np.sum(sv > tol))
    return vt[rank:].T


def project_speeds(a: Network, b: Network, w_a: np.ndarray, engaged: Sequence[str] = ()
                   ) -> np.ndarray:
    """The generalised speeds of ``b`` after the plastic switch from ``a`` (module docstring).

    Parameters
    ----------
    a, b
        The networks before and after.
    w_a
        Generalised speeds of ``a``, shape ``(..., a.n_dofs)``.
    engaged
        Springs of ``b`` that engage synchronised (their twist rate is zero after the switch).

    Raises
    ------
    ParameterError
        If an inertia node of ``b`` is no node of ``a`` (its speed before is unknown), or the
        engaged springs leave no motion.
    """
    w_a = np.asarray(w_a, dtype=float)
    missing = [i.node for i in b.inertias if i.node not in a.nodes]
    if missing:
        raise ParameterError("the new network has inertia nodes the old one lacks: their speed "
                             "before the switch is unknown", key="phases", value=missing)
    t_a = np.array([a.node_map(i.node) for i in b.inertias]).reshape(len(b.inertias), a.n_dofs)
    h_b = b.inertia_map
    j = b.inertia
    rows = [b.spring_names.index(s) for s in engaged]
    basis = _null_space(b.twist_map[rows], b.n_dofs)
    if basis.shape[1] == 0:
        raise ParameterError("the engaged springs lock every motion", key="engaged",
                             value=list(engaged))
    hn = h_b @ basis                     # T_B N
    m_red = hn.T @ (j[:, None] * hn)     # N^T T_B^T J T_B N
    p = (w_a @ t_a.T * j) @ hn           # N^T T_B^T J T_A w_A (row form for batches)
    return np.linalg.solve(m_red, p.T).T @ basis.T


def switch_state(a: DrivetrainModel, b: DrivetrainModel, y_a: np.ndarray, *, time: float = 0.0,
                 labels: tuple[str, str] = ("", "")) -> tuple[np.ndarray, Switch]:
    """Map the state ``y_a`` of model ``a`` to model ``b`` (module docstring).

    Parameters
    ----------
    a, b
        The models before and after.
    y_a
        State of ``a``.
    time
        Time of the switch [s], recorded.
    labels
        Names of the phases before and after, recorded.

    Returns
    -------
    y_b, switch
        The state of ``b`` and the energy bookkeeping of the switch.

    Raises
    ------
    ParameterError
        If a spring of both models changes its stiffness (its twist would change the strain
        energy), or only one model has a vehicle.
    """
    y_a = np.asarray(y_a, dtype=float)
    if a.has_vehicle != b.has_vehicle:
        raise ParameterError("both phases need a vehicle, or neither", key="phases")
    za, wa, iva = a.slices()
    names_a = a.network.spring_names
    names_b = b.network.spring_names
    z_b = np.zeros(b.m)
    engaged: list[str] = []
    for k, name in enumerate(names_b):
        if name in names_a:
            ka = names_a.index(name)
            if a.stiffness[ka] != b.stiffness[k]:
                raise ParameterError(
                    f"spring '{name}' changes its stiffness at the switch ({a.stiffness[ka]!r} "
                    f"-> {b.stiffness[k]!r} N*m/rad): release it in a phase between",
                    key="phases", value=name)
            z_b[k] = y_a[za][ka]
        else:
            engaged.append(name)
    released = tuple(n for n in names_a if n not in names_b)
    strain_lost = 0.5 * float(sum(a.stiffness[names_a.index(n)] * y_a[za][names_a.index(n)] ** 2
                                  for n in released if n not in a.friction_springs))
    # a clutch (series friction element) strains only its series spring, ``k e^2 / 2``
    strain_lost += 0.5 * float(sum(
        a.stiffness[names_a.index(n)] * y_a[a.state_names.index(f"deflection_{n}")] ** 2
        for n in released if n in a.friction_springs))
    # a new clutch engages through its slider: its twist rate stays free (no synchronising
    # impulse), the slip is taken by the friction element
    sliding = {s.name for s in b.network.springs
               if s.friction is not None and s.friction.series}
    w_b = project_speeds(a.network, b.network, y_a[wa],
                         [n for n in engaged if n not in sliding])
    zs_b, ws_b, iv_b = b.slices()
    y_b = np.zeros(len(b.state_names))
    y_b[zs_b], y_b[ws_b], y_b[iv_b] = z_b, w_b, y_a[iva]
    # states after [z, w, v] (internal states of elements) by name; new ones start at zero
    names_state_a = a.state_names
    for k in range(iv_b + 1, y_b.size):
        name = b.state_names[k]
        if name in names_state_a:
            y_b[k] = y_a[names_state_a.index(name)]
    kinetic_a = 0.5 * float(y_a[wa] @ a.M @ y_a[wa])
    kinetic_b = 0.5 * float(w_b @ b.M @ w_b)
    switch = Switch(time=float(time), before=labels[0], after=labels[1],
                    energy_before=float(a.energy(y_a)), energy_after=float(b.energy(y_b)),
                    kinetic_lost=kinetic_a - kinetic_b, strain_lost=strain_lost,
                    released=released, engaged=tuple(engaged))
    return y_b, switch


def with_network(model: DrivetrainModel, network: Network, **attrs: Any) -> DrivetrainModel:
    """``model`` (tires, road, wheel radius, engine node) on another network.

    An engine torque reacting on a block (attribute ``mount``) keeps its reaction.

    Parameters
    ----------
    model
        The model whose tires, road and engine node are kept.
    network
        The new network.
    **attrs
        Attributes to add or replace.
    """
    return model.with_network(network, **attrs)


def _phase_times(t_start: float, t_end: float, dt: float, first: bool) -> np.ndarray:
    """Grid points ``k dt`` in ``(t_start, t_end)`` (``[t_start`` for the first phase), and
    ``t_end``."""
    k0 = math.ceil(t_start / dt - 1e-9)
    k1 = math.floor(t_end / dt + 1e-9)
    grid = np.arange(k0, k1 + 1) * dt
    grid = grid[(grid > t_start + 1e-9 * dt) | (first & (grid >= t_start - 1e-9 * dt))]
    grid = grid[grid < t_end - 1e-9 * dt]
    return np.concatenate([grid, [t_end]])


def _pad_element_variables(datasets: list[Any]) -> list[Any]:
    """Give every phase's dataset the element variables (dimension ``friction_spring`` or
    ``lash_spring``) another phase has: a phase without the element (a clutch taken out with
    the gear in neutral) gets NaN, and -1 in the integer mode variables."""
    wanted: dict[str, Any] = {}
    optional = {"input_work", "damper_dissipation", "external_dissipation", "driver_reaction"}
    for ds in datasets:
        for name, var in ds.data_vars.items():
            if (({"friction_spring", "lash_spring", "curve_spring"} & set(var.dims)
                 or name in optional) and name not in wanted):
                wanted[name] = var
    out = []
    for ds in datasets:
        missing = {k: v for k, v in wanted.items() if k not in ds.data_vars}
        for name, var in missing.items():
            if var.dims == ("time",):
                ds = ds.assign({name: ("time", np.full(ds.sizes["time"], np.nan),
                                       dict(var.attrs))})
                continue
            dim = var.dims[1]
            labels = var[dim].values
            shape = (ds.sizes["time"], labels.size)
            integer = np.issubdtype(var.dtype, np.integer)
            fill = np.full(shape, -1 if integer else np.nan, dtype=var.dtype if integer
                           else float)
            ds = ds.assign({name: (("time", dim), fill, dict(var.attrs))})
            ds = ds.assign_coords({dim: labels})
        out.append(ds)
    return out


@dataclass
class PhasedRun:
    """The joined result and the switches of :func:`simulate_phases`.

    Parameters
    ----------
    result
        All phases in one result, ``gear`` and ``phase`` per sample.
    switches
        One :class:`Switch` per phase change.
    """

    result: SimulationResult
    switches: list[Switch] = field(default_factory=list)


def simulate_phases(phases: Sequence[Phase], y0: np.ndarray, *, t0: float = 0.0,
                    sample_rate: float = 1000.0, solver: Solver | None = None,
                    attrs: dict[str, Any] | None = None) -> PhasedRun:
    """Integrate the phases one after the other, switching the state between them.

    Parameters
    ----------
    phases
        The phases, in order; each ends at its ``t_end`` (increasing).
    y0
        State of the first phase's model at ``t0``.
    t0
        Start time [s].
    sample_rate
        Output samples per second [Hz] (on the grid ``k / sample_rate``, plus every switch
        time).
    solver
        Default :class:`~drivetrain.simulation.solvers.CompiledSolver` ``()``.
    attrs
        Attributes of the joined result.
    """
    import xarray as xr

    from drivetrain.simulation.result import SimulationResult
    from drivetrain.simulation.solvers import CompiledSolver

    if not phases:
        raise ParameterError("no phases", key="phases")
    if not sample_rate > 0:
        raise ParameterError("must be positive", key="sample_rate", value=sample_rate,
                             expected="Hz")
    solver = solver or CompiledSolver()
    dt = 1.0 / sample_rate
    t = float(t0)
    y = np.asarray(y0, dtype=float)
    datasets = []
    switches: list[Switch] = []
    stats = {"n_steps": 0, "n_rejected": 0, "n_rhs": 0, "wall_time_s": 0.0}
    previous: Phase | None = None
    events: list[tuple[float, str, str]] = []
    for k, phase in enumerate(phases):
        if not phase.t_end > t:
            raise ParameterError(f"phase {k} ({phase.label}) ends at {phase.t_end!r} s, not "
                                 f"after its start {t!r} s", key=f"phases[{k}].t_end",
                                 value=phase.t_end)
        if previous is not None:
            y, switch = switch_state(previous.model, phase.model, y, time=t,
                                     labels=(previous.label, phase.label))
            switches.append(switch)
        times = _phase_times(t, phase.t_end, dt, first=k == 0)
        t_eval = times if k == 0 else np.concatenate([[t], times])
        torque = phase.torque_from(y)
        out = solver.solve(phase.model, y, torque, t_eval, t0=t)
        keep = slice(0, None) if k == 0 else slice(1, None)
        modes = out.modes[keep] if out.modes is not None else None  # as integrated
        part = SimulationResult.from_solution(phase.model, out.t[keep], out.y[keep], torque, {},
                                              modes, events=(out.event_times, out.event_codes))
        if previous is not None:
            events.append((t, f"{previous.label or k - 1} -> {phase.label or k}",
                           "phase switch"))
        events.extend((e["time"], e["element"], e["kind"]) for e in part.events())
        ds = part.dataset.drop_vars([v for v in ("event_time", "event_element", "event_kind")
                                     if v in part.dataset])
        n = ds.sizes["time"]
        ds = ds.assign(gear=("time", np.full(n, phase.gear, dtype=np.int64),
                             {"units": "1", "long_name": "engaged gear (0: neutral)"}),
                       phase=("time", np.full(n, k, dtype=np.int64),
                              {"units": "1", "long_name": "phase index"}))
        datasets.append(ds)
        for key in stats:
            stats[key] += out.stats.get(key, 0)
        y = out.y[-1]
        t = float(phase.t_end)
        previous = phase
    datasets = _pad_element_variables(datasets)
    joined = xr.concat(datasets, dim="time", join="outer", data_vars="all", coords="different",
                       compat="equals", combine_attrs="drop")
    first = phases[0].model
    meta: dict[str, Any] = {k: (v if isinstance(v, int | float | str) else str(v))
                            for k, v in {**first.attrs, **(attrs or {})}.items()}
    meta = {k: (int(v) if isinstance(v, bool) else v) for k, v in meta.items()}
    meta |= {"phases": "; ".join(p.label or str(i) for i, p in enumerate(phases)),
             "solver": getattr(solver, "name", type(solver).__name__),
             "switch_times_s": np.array([s.time for s in switches]),
             "switch_energy_lost_J": np.array([s.energy_lost for s in switches]),
             **{k: (int(v) if k != "wall_time_s" else float(v)) for k, v in stats.items()}}
    meta.pop("gear", None)  # recorded per sample
    joined.attrs = meta
    if events:
        joined = joined.assign(
            event_time=("event", np.array([e[0] for e in events], dtype=float),
                        {"units": "s", "long_name": "time of the event"}),
            event_element=("event", np.array([e[1] for e in events], dtype=str),
                           {"long_name": "element (spring) of the event, or the phases"}),
            event_kind=("event", np.array([e[2] for e in events], dtype=str),
                        {"long_name": "kind of the event"}))
    return PhasedRun(SimulationResult(joined, first), switches)
