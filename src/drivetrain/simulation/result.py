"""The result of a time simulation: every state and the derived quantities as an xarray Dataset."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.torque import TorqueInput

__all__ = ["SimulationResult"]


class SimulationResult(DatasetResult):
    """States and derived quantities of one run (SI units in the ``units`` attributes).

    Variables (dimension ``time``; ``spring``, ``dof``, ``node``, ``wheel``):

    ``twist`` (rad), ``spring_torque`` (N*m, ``c z + d dz/dt``), ``speed`` and
    ``angular_acceleration`` of the generalised coordinates, ``node_speed`` of every node
    (massless gear and differential nodes included), ``engine_torque``, ``engine_speed``,
    ``wheel_slip`` (eq. (4)), ``tire_force``
    (eq. (3)), ``tire_load``, ``front_axle_load`` and ``rear_axle_load`` (eq. (5)),
    ``vehicle_speed``, ``acceleration`` (longitudinal, m/s^2) and ``energy``. With non-linear
    springs: ``lash_contact`` (dimension ``lash_spring``: -1 / +1 in contact on the negative /
    positive flank, 0 in the gap), ``friction_state`` (``friction_spring``: clutch, brake or
    DMF friction; 0 open (capacity zero), 1 slipping, 2 locked), ``slip_speed`` (rad/s, the
    slider's rate ``dz/dt - de/dt`` while slipping, 0 locked), ``friction_capacity`` (N*m, kinetic),
    ``curve_segment`` (``curve_spring``: the stage of a torque-angle curve, 0 the first). With
    the energy ledger (any non-linear element or a driven node): ``input_work``,
    ``damper_dissipation``, ``external_dissipation`` (tires and road) and per friction element
    ``slider_dissipation`` (breakaway jumps included) and ``series_damper_dissipation`` (J,
    integrated with the states). With a driven node: ``driver_reaction`` (N*m). The events
    (dimension ``event``): ``event_time`` (s), ``event_element``, ``event_kind`` (contact
    closes / opens, stick, slip, knee; a phased run adds phase switches).

    A saved result keeps the model (the arguments that rebuild it) as a JSON attribute.
    """

    _state_attrs = ("model",)
    _solution: tuple[np.ndarray, np.ndarray, TorqueInput] | None = None
    """The states, modes and torque input of the run (in memory only; a loaded result has
    none)."""

    def __init__(self, dataset: xr.Dataset, model: DrivetrainModel | None = None) -> None:
        super().__init__(dataset)
        self.model = model
        self._solution = None

    @classmethod
    def from_output(cls, model: DrivetrainModel, out: Any, torque: TorqueInput,
                    attrs: dict[str, Any] | None = None) -> SimulationResult:
        """The result of a solver's raw output (:class:`~drivetrain.simulation.solvers.
        SolverOutput`: states, modes, statistics, events) in one call."""
        return cls.from_solution(model, out.t, out.y, torque, {**(attrs or {}), **out.stats},
                                 modes=out.modes, events=(out.event_times, out.event_codes))

    @classmethod
    def from_solution(cls, model: DrivetrainModel, t: np.ndarray, y: np.ndarray,
                      torque: TorqueInput, attrs: dict[str, Any],
                      modes: np.ndarray | None = None,
                      events: tuple[np.ndarray, np.ndarray] | None = None) -> SimulationResult:
        """Evaluate the derived quantities at the samples (in the element ``modes`` recorded
        there; None: the modes each state implies) and build the dataset."""
        from drivetrain.simulation import _kernels

        # contiguous and writeable: a read-only array is another type, another compilation
        t = np.require(t, dtype=float, requirements=("C", "W"))
        y = np.require(y, dtype=float, requirements=("C", "W"))
        if torque.function is None:  # is_table
            tt, tv, period = torque.kernel_table()
        else:
            tt = t.copy()
            tv = np.array([float(torque.function(a, b)) for a, b in
                           zip(t, model.engine_speed(y), strict=True)])
            period = 0.0
        modes = np.require(model.sample_modes(t, y, modes), dtype=np.int64,
                           requirements=("C", "W"))
        dy, tau, slip, force, extra = _kernels.outputs(  # type: ignore[call-arg]
            t, y, *model.kernel_args(tt, tv, period), modes)
        zs, ws, iv = model.slices()
        net = model.network
        nodes = [nd for nd in net.nodes if nd != "ground"]
        node_idx = [net.nodes.index(nd) for nd in nodes]
        node_speed = y[:, ws] @ net.kinematics[node_idx].T
        data: dict[str, Any] = {
            "twist": (("time", "spring"), y[:, zs], {"units": "rad", "long_name": "spring twist"}),
            "spring_torque": (("time", "spring"), tau,
                              {"units": "N*m", "long_name": "spring-damper torque"}),
            "speed": (("time", "dof"), y[:, ws], {"units": "rad/s", "long_name": "speed"}),
            "angular_acceleration": (("time", "dof"), dy[:, ws],
                                     {"units": "rad/s^2", "long_name": "angular acceleration"}),
            "node_speed": (("time", "node"), node_speed,
                           {"units": "rad/s", "long_name": "speed of every node"}),
            "engine_torque": ("time", extra[:, 0], {"units": "N*m", "long_name": "engine torque"}),
            "engine_speed": ("time", model.engine_speed(y),
                             {"units": "rad/s", "long_name": f"speed of {model.torque_node}"}),
            "energy": ("time", model.energy(y),
                       {"units": "J", "long_name": "kinetic + strain energy"}),
        }
        if model.wheel_nodes:
            # DrivetrainModel.__init__ refuses wheel nodes without a vehicle
            assert model.vehicle is not None
            nd = model.vehicle.n_driven
            load = extra[:, 1]
            front, rear = ((model.vehicle.weight * np.cos(model.vehicle.grade) - load, load)
                           if model.vehicle.driven_axle == "rear" else
                           (load, model.vehicle.weight * np.cos(model.vehicle.grade) - load))
            data |= {
                "wheel_slip": (("time", "wheel"), slip,
                               {"units": "1", "long_name": "wheel slip, eq. (4)"}),
                "tire_force": (("time", "wheel"), force,
                               {"units": "N", "long_name": "longitudinal tire force, eq. (3)"}),
                "tire_load": (("time", "wheel"), np.repeat(load[:, None] / nd, slip.shape[1], 1),
                              {"units": "N", "long_name": "vertical tire load"}),
                "front_axle_load": ("time", front, {"units": "N", "long_name": "front axle load"}),
                "rear_axle_load": ("time", rear,
                                   {"units": "N", "long_name": "rear axle load, eq. (5)"}),
            }
        if model.has_vehicle:
            data |= {
                "vehicle_speed": ("time", y[:, iv], {"units": "m/s", "long_name": "vehicle speed"}),
                "acceleration": ("time", dy[:, iv],
                                 {"units": "m/s^2", "long_name": "longitudinal acceleration"}),
            }
        coords: dict[str, Any] = {
            "time": ("time", t, {"units": "s"}), "spring": list(net.spring_names),
            "dof": list(net.dofs), "node": nodes}
        if model.n_lash:
            coords["lash_spring"] = list(model.lash_springs)
            data["lash_contact"] = (("time", "lash_spring"), modes[:, :model.n_lash],
                                    {"units": "1", "long_name": "backlash contact (-1, 0, +1)"})
        if model.n_fric:
            fm = modes[:, model.n_lash:model.n_lash + model.n_fric]
            cap = np.empty((t.size, model.n_fric))
            for j, name in enumerate(model.friction_springs):
                # T_k = table(t) + kappa omega^2 (as drivetrain.simulation._kernels.capacity)
                fr = model.springs[net.spring_names.index(name)].friction
                assert fr is not None  # a friction spring by construction
                cap[:, j] = np.interp(t, fr.times, fr.capacity)
                if fr.kappa:
                    cap[:, j] += fr.kappa * (y[:, ws] @ net.node_map(fr.speed_node)) ** 2
            state = np.where(fm == 0, 2, np.where(cap > 0.0, 1, 0))
            idx = [net.spring_names.index(s) for s in model.friction_springs]
            o_e = model.m + model.n + 1 + model.nu
            rate = dy[:, idx] - dy[:, o_e:o_e + model.n_fric]  # the slider's ds/dt
            coords["friction_spring"] = list(model.friction_springs)
            data |= {
                "friction_state": (("time", "friction_spring"), state,
                                 {"units": "1", "long_name": "0 open, 1 slipping, 2 locked"}),
                "slip_speed": (("time", "friction_spring"), np.where(fm == 0, 0.0, rate),
                               {"units": "rad/s", "long_name": "slip speed (of the slider)"}),
                "friction_capacity": (("time", "friction_spring"), cap,
                                      {"units": "N*m", "long_name": "kinetic capacity"}),
            }
        if model.n_curve:
            coords["curve_spring"] = list(model.curve_springs)
            data["curve_segment"] = (("time", "curve_spring"),
                                     modes[:, model.n_lash + model.n_fric:],
                                     {"units": "1", "long_name": "stage of the curve (0: first)"})
        data |= _ledger_variables(model, y)
        if model.driver is not None:
            data["driver_reaction"] = ("time", extra[:, 4], {
                "units": "N*m", "long_name": f"reaction torque of the driven node "
                                             f"{model.driver.node}"})
        data |= event_variables(model, events)
        if model.wheel_nodes:
            coords["wheel"] = list(model.wheel_nodes)
        clean = {k: (v if isinstance(v, int | float | str) else str(v))
                 for k, v in {**model.attrs, **attrs}.items()}
        clean = {k: (int(v) if isinstance(v, bool) else v) for k, v in clean.items()}
        out = cls(xr.Dataset(data, coords=coords, attrs=clean), model)
        out._solution = (y, modes, torque)  # in memory only: the states rates need
        return out

    def events(self) -> list[dict[str, Any]]:
        """The events as a list of ``{"time", "element", "kind"}`` (``--json``)."""
        ds = self.dataset
        if "event_time" not in ds:
            return []
        return [{"time": float(t), "element": str(e), "kind": str(k)} for t, e, k in
                zip(ds["event_time"].values, ds["event_element"].values,
                    ds["event_kind"].values, strict=True)]

    # -- access ---------------------------------------------------------------------------------
    @property
    def time(self) -> np.ndarray:
        return self.dataset["time"].values

    def spring_torque(self, spring: str) -> np.ndarray:
        """Torque [N*m] of ``spring`` per sample."""
        names = [str(s) for s in self.dataset["spring"].values]
        if spring not in names:
            raise ParameterError(f"no such spring; springs: {', '.join(names)}", key="spring",
                                 value=spring)
        return self.dataset["spring_torque"].sel(spring=spring).values

    def flow(self) -> Any:
        """The model's right-hand side around the samples
        (:class:`drivetrain.simulation.rates.Flow`): rates from the model, not from differences
        of samples. The full states come from the run (this process) or, for a saved result of
        a model without tire relaxation and friction elements, from the dataset.

        Raises
        ------
        ParameterError
            Without the model, or when the saved dataset does not hold every state.
        """
        from drivetrain.errors import ParameterError
        from drivetrain.simulation.rates import Flow

        model = self.model
        if model is None:
            raise ParameterError("the result has no model to evaluate", key="model")
        ds = self.dataset
        torque: TorqueInput | None = None
        modes: np.ndarray | None
        if self._solution is not None:
            y, modes, torque = self._solution
        elif (model.nu == 0 and model.n_fric == 0 and "gear" not in ds.data_vars
              and ds["twist"].shape[1] == model.m and ds["speed"].shape[1] == model.n):
            parts = [ds["twist"].values, ds["speed"].values,
                     (ds["vehicle_speed"].values[:, None] if "vehicle_speed" in ds
                      else np.zeros((self.time.size, 1)))]
            y = np.concatenate(parts, axis=1)
            modes = (ds["lash_contact"].values.astype(np.int64) if "lash_contact" in ds
                     else None)
        else:
            raise ParameterError("the saved result does not hold every state of one model "
                                 "(tread or friction states, or phases of several models)",
                                 key="model")
        return Flow(model, self.time, y, modes, torque, ds["engine_torque"].values)

    def shuffle(self, **kwargs: Any) -> Any:
        """Shuffle metrics of the longitudinal acceleration
        (:func:`drivetrain.analysis.shuffle.shuffle_metrics`), tip-in time from the attributes."""
        from drivetrain.analysis.shuffle import shuffle_metrics

        kwargs.setdefault("t_event", float(self.dataset.attrs.get("t_tip_s", 0.0)))
        return shuffle_metrics(self.time, self.dataset["acceleration"].values, **kwargs)

    def amplitude(self, variable: str = "spring_torque", settle: float | None = None,
                  **sel: Any) -> Any:
        """Half the peak-to-peak value after ``settle`` [s] (default: the manoeuvre's), per
        element of the remaining dimension (paper Figure 14: torque oscillation amplitude)."""
        settle = float(self.dataset.attrs.get("settle_s", 0.0) if settle is None else settle)
        data = self.dataset[variable].sel(**sel) if sel else self.dataset[variable]
        late = data.where(data["time"] >= settle, drop=True)
        return 0.5 * (late.max("time") - late.min("time"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the attributes and the shuffle metrics (or a note why there are none)
        (``drivetrain simulate tip-in --json``)."""
        from drivetrain.results import json_ready

        try:
            shuffle = self.shuffle().to_dict()
        except ParameterError as exc:
            shuffle = {"note": str(exc)}
        return json_ready({"attrs": dict(self.dataset.attrs), "shuffle": shuffle,
                           "events": self.events()})

    def summary(self) -> list[str]:
        a = self.dataset.attrs
        lines = [", ".join(f"{k}={a[k]}" for k in ("vehicle", "gear", "manoeuvre", "solver")
                           if k in a)]
        t = self.time
        lines.append(f"{t.size} samples, {t[0]:.3f}..{t[-1]:.3f} s; steps {a.get('n_steps')}, "
                     f"rejected {a.get('n_rejected')}, wall {a.get('wall_time_s', 0.0):.3g} s")
        if "acceleration" in self.dataset:
            acc = self.dataset["acceleration"].values
            lines.append(f"acceleration {acc.min():.3f}..{acc.max():.3f} m/s^2")
        return lines

    # -- plots ----------------------------------------------------------------------------------
    def plot(self, kind: str = "overview", ax: Any = None) -> Any:
        """A figure: ``"overview"`` (torque, acceleration, spring torques, slip),
        ``"acceleration"``, ``"torques"``, ``"speeds"`` or ``"slip"``."""
        import matplotlib.pyplot as plt

        ds = self.dataset
        t = self.time
        views = {"acceleration": self._plot_acceleration, "torques": self._plot_torques,
                 "speeds": self._plot_speeds, "slip": self._plot_slip,
                 "engine": self._plot_engine}
        if kind == "overview":
            fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
            for axis, name in zip(axes, ("engine", "acceleration", "torques", "slip"),
                                  strict=True):
                if name in ("acceleration", "slip") and "acceleration" not in ds:
                    name = "speeds"
                views[name](axis, t)
            axes[-1].set_xlabel("time [s]")
            fig.tight_layout()
            return fig
        if kind not in views:
            raise ValueError(f"unknown plot kind {kind!r}; use overview or {', '.join(views)}")
        if ax is None:
            fig, ax = plt.subplots(figsize=(8, 3.5))
        else:
            fig = ax.figure
        views[kind](ax, t)
        ax.set_xlabel("time [s]")
        return fig

    def _plot_engine(self, ax: Any, t: np.ndarray) -> None:
        ax.plot(t, self.dataset["engine_torque"].values, color="C3")
        ax.set_ylabel("engine torque [N m]")

    def _plot_acceleration(self, ax: Any, t: np.ndarray) -> None:
        ax.plot(t, self.dataset["acceleration"].values)
        ax.set_ylabel("acceleration [m/s²]")

    def _plot_torques(self, ax: Any, t: np.ndarray) -> None:
        for s in self.dataset["spring"].values:
            ax.plot(t, self.dataset["spring_torque"].sel(spring=s).values, label=str(s),
                    linewidth=0.9)
        ax.set_ylabel("spring torque [N m]")
        ax.legend(fontsize="x-small", ncol=4)

    def _plot_speeds(self, ax: Any, t: np.ndarray) -> None:
        for d in self.dataset["dof"].values:
            ax.plot(t, self.dataset["speed"].sel(dof=d).values * 30 / np.pi, label=str(d),
                    linewidth=0.9)
        ax.set_ylabel("speed [rpm]")
        ax.legend(fontsize="x-small", ncol=5)

    def _plot_slip(self, ax: Any, t: np.ndarray) -> None:
        if "wheel_slip" not in self.dataset:
            return
        for w in self.dataset["wheel"].values:
            ax.plot(t, 100 * self.dataset["wheel_slip"].sel(wheel=w).values, label=str(w))
        ax.set_ylabel("wheel slip [%]")
        ax.legend(fontsize="x-small")


EVENT_KINDS = {1: "contact closes", 2: "contact opens", 3: "stick", 4: "slip", 5: "knee",
               6: "phase switch"}
"""Names of the event kinds (:data:`drivetrain.simulation._kernels.EV_CLOSE` ...; 6: a phase
switch of :func:`drivetrain.simulation.phases.simulate_phases`)."""


def event_variables(model: DrivetrainModel,
                    events: tuple[np.ndarray, np.ndarray] | None) -> dict[str, Any]:
    """The dataset variables of the events (dimension ``event``; none without events)."""
    if events is None:
        return {}
    times, codes = np.asarray(events[0], dtype=float), np.asarray(events[1], dtype=np.int64)
    if times.size == 0:
        return {}
    names = model.mode_elements
    element = np.array([names[int(c)] for c in codes[:, 0]], dtype=object)
    kind = np.array([EVENT_KINDS.get(int(c), "unknown") for c in codes[:, 1]], dtype=object)
    return {"event_time": ("event", times, {"units": "s", "long_name": "time of the event"}),
            "event_element": ("event", element.astype(str),
                              {"long_name": "element (spring) of the event"}),
            "event_kind": ("event", kind.astype(str), {"long_name": "kind of the event"})}


def _ledger_variables(model: DrivetrainModel, y: np.ndarray) -> dict[str, Any]:
    """The energy-ledger states as dataset variables (none without a ledger)."""
    if not model.n_led:
        return {}
    o = model.ny - model.n_led
    nf = model.n_fric
    data: dict[str, Any] = {
        "input_work": ("time", y[:, o], {"units": "J", "long_name": (
            "work of the engine torque and of the driven node")}),
        "damper_dissipation": ("time", y[:, o + 1], {"units": "J", "long_name": (
            "dissipated by the dampers (friction elements' series dampers apart)")}),
        "external_dissipation": ("time", y[:, o + 2], {"units": "J", "long_name": (
            "work taken by the tires and the road (slip, drag, rolling, climbing)")}),
    }
    if nf:
        data |= {
            "slider_dissipation": (("time", "friction_spring"), y[:, o + 3:o + 3 + nf], {
                "units": "J", "long_name": "dissipated by the slider (breakaway jumps "
                                           "included)"}),
            "series_damper_dissipation": (("time", "friction_spring"),
                                          y[:, o + 3 + nf:o + 3 + 2 * nf], {
                "units": "J", "long_name": "dissipated by the series damper"}),
        }
    return data
