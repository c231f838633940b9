"""The FMI 2.0 co-simulation slave: the compiled non-linear simulation behind pythonfmu.

One instance holds a :class:`~drivetrain.simulation.model.DrivetrainModel` built at the end of
initialisation from the vehicle of the FMU's resources with the parameters the master set, and
the state of the compiled integrator (states, element modes, step size). Every ``do_step``
integrates from the communication point ``t`` to ``t + dt`` with the inputs held (FMI 2.0
co-simulation: no input interpolation), by the same kernel call and the same error control as
:class:`~drivetrain.simulation.solvers.CompiledSolver` with a callable torque sampled every
``coupling_step = dt`` - so the FMU and ``simulate`` give the same result for the same input.

This module imports pythonfmu at import time (its base class); :mod:`drivetrain.fmu` does not.
"""

from __future__ import annotations

import json
import math
import uuid
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

from drivetrain.fmu.interface import CONFIG_FILE, UNIT_BASES, interface_of
from drivetrain.simulation.control import SpeedDifferenceDamper

__all__ = ["DrivetrainSlave", "pin"]

_PINNED: list[dict[str, Any]] = []


def pin(namespace: dict[str, Any]) -> None:
    """Keep a reference to the FMU entry script's namespace (see the script's comment)."""
    _PINNED.append(namespace)


class DrivetrainSlave(Fmi2Slave):
    """The drivetrain as an FMI 2.0 co-simulation slave (see the module docstring).

    Parameters
    ----------
    **kwargs
        As pythonfmu passes them (``instance_name``, ``resources``, ...).
    """

    author = "drivetrain"
    description = ("Non-linear vehicle drivetrain (torsional network, tires, longitudinal "
                   "vehicle) with its own error-controlled integrator")

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        from drivetrain.vehicles import load_vehicle

        resources = Path(self.resources or ".")
        config = json.loads((resources / CONFIG_FILE).read_text(encoding="utf-8"))
        source = config["vehicle"]
        if config.get("vehicle_file"):
            source = str(resources / config["vehicle_file"])
        vehicle = load_vehicle(source)
        if config.get("modify"):
            vehicle = vehicle.modify(config["modify"])
        self._vehicle = vehicle
        self._config = config
        # deterministic: the same build gives the same model description
        self.guid = uuid.uuid5(uuid.NAMESPACE_URL, "drivetrain-fmu:" + json.dumps(
            config, sort_keys=True) + (resources / CONFIG_FILE).read_text(encoding="utf-8"))
        self._gear = int(config["gear"])
        self._units: dict[str, str] = {}
        spec = interface_of(vehicle, self._gear, config.get("nonlinear"))
        self._spec = spec
        self._values: dict[str, float] = {p.name: p.start for p in spec.parameters}
        self._values["initial_vehicle_speed"] = float(config["initial_vehicle_speed"])
        self._inputs: dict[str, float] = {s.name: s.start for s in spec.inputs}
        self._inputs["engine_torque"] = float(config["engine_torque"])
        self._outputs: dict[str, float] = {s.name: 0.0 for s in spec.outputs}
        self._t0 = 0.0
        self._state: dict[str, Any] | None = None
        for sig in spec.inputs:
            self._register(sig.name, sig.unit, Fmi2Causality.input, None, self._inputs,
                           sig.description)
        for sig in spec.outputs:
            self._register(sig.name, sig.unit, Fmi2Causality.output, None, self._outputs,
                           sig.description)
        for par in [*spec.parameters]:
            self._register(par.name, par.unit, Fmi2Causality.parameter, Fmi2Variability.fixed,
                           self._values, par.description)
        self._register("initial_vehicle_speed", "m/s", Fmi2Causality.parameter,
                       Fmi2Variability.fixed, self._values,
                       "vehicle speed of the steady state the run starts from")
        # the anti-jerk controller inside (drivetrain.simulation.control.SpeedDifferenceDamper)
        ctl = config.get("anti_jerk", {})
        for name, unit, start, text in (
                ("anti_jerk.gain", "N*m*s/rad", ctl.get("gain", 0.0),
                 "K of T = T_req - K (omega_e - u omega_w); 0: no controller"),
                ("anti_jerk.ratio", "1", ctl.get("ratio", 1.0),
                 "u: engine over driven-wheel speed in the gear"),
                ("anti_jerk.sample_time", "s", ctl.get("sample_time", 0.01),
                 "sample time of the controller"),
                ("anti_jerk.delay", "1", ctl.get("delay", 1), "torque delay [samples]")):
            self._values[name] = float(start)
            self._register(name, unit, Fmi2Causality.parameter, Fmi2Variability.fixed,
                           self._values, text)

    def _register(self, name: str, unit: str, causality: Any, variability: Any,
                  store: dict[str, float], description: str) -> None:
        def get() -> float:
            return float(store[name])

        def put(value: float) -> None:
            store[name] = float(value)

        self._units[name] = unit
        self.register_variable(Real(name, causality=causality, variability=variability,
                                    description=description, getter=get,
                                    setter=None if causality == Fmi2Causality.output else put),
                               nested=False)

    # -- FMI ------------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        self._t0 = float(start_time)

    def exit_initialization_mode(self) -> None:
        """Build the model with the parameters set and start from its steady state at
        ``initial_vehicle_speed`` under the engine torque input (as ``TipIn`` starts: the road
        grade that holds the speed under that torque is solved)."""
        from drivetrain.simulation import CompiledSolver, DrivetrainModel, steady_state

        vehicle = self._vehicle.with_values(self._spec.vehicle_values(self._values))
        vehicle = self._spec.activate(vehicle)
        from drivetrain.fmu.interface import clutch_springs

        model = DrivetrainModel.from_vehicle(vehicle, self._gear)
        steady = steady_state(model, vehicle_speed=self._values["initial_vehicle_speed"],
                              torque=self._inputs["engine_torque"])
        solver = CompiledSolver(**self._config.get("solver", {}))
        run, y = steady.model, np.ascontiguousarray(steady.y, dtype=float)
        groups = {"clutch": clutch_springs(vehicle, self._gear)}
        self._brakes = vehicle.brakes if "brake_torque" in self._inputs else None
        if self._brakes is not None:
            from drivetrain.vehicles.brakes import braked_model

            # fully applied in the table, scaled by brake_torque / max_torque; the released
            # brakes start untwisted and unloaded (as BrakeStop starts)
            run = braked_model(steady.model, self._brakes, [0.0], [1.0])
            names = steady.model.state_names
            y = np.ascontiguousarray([steady.y[names.index(n)] if n in names else 0.0
                                      for n in run.state_names], dtype=float)
            groups["brake"] = [n for n in run.network.spring_names if n.startswith("brake_")]
        self._solver = solver
        self._capacity = _CapacityScale(run, groups)
        self._set_factors()
        self._base_model = run
        self._grade0 = float(steady.grade)
        self._grade_in = float(self._inputs.get("grade", 0.0))
        self._state = {
            "model": run, "y": y, "h": 0.0, "t": self._t0,
            "modes": self._capacity.modes(run, self._t0, y),
            "h_max": solver.step_limit(run, y),
            "atol": np.ascontiguousarray(run.default_atol(solver.atol_torque,
                                                          solver.atol_speed)),
            "bound": np.ascontiguousarray(run.bounds(solver.max_speed))}
        self._applied = float(self._inputs["engine_torque"])
        self._controller: SpeedDifferenceDamper | None = None
        gain = self._values.get("anti_jerk.gain", 0.0)
        if gain != 0.0:
            self._controller = SpeedDifferenceDamper(
                gain, self._values["anti_jerk.ratio"], self._values["anti_jerk.sample_time"],
                int(round(self._values["anti_jerk.delay"])))
            self._controller.reset(self._applied)
        self._update_outputs()

    def _set_factors(self) -> str:
        """The capacity factors from the inputs; a message for a bad input value."""
        engagement = float(self._inputs.get("clutch_engagement", 1.0))
        if not (math.isfinite(engagement) and engagement >= 0.0):
            return f"clutch_engagement = {engagement!r}: must be finite and >= 0 [1]"
        self._capacity.factors["clutch"] = engagement
        if self._brakes is not None:
            brake = float(self._inputs.get("brake_torque", 0.0))
            if not (math.isfinite(brake) and brake >= 0.0):
                return f"brake_torque = {brake!r}: must be finite and >= 0 [N*m]"
            self._capacity.factors["brake"] = brake / self._brakes.max_torque
        return ""

    def do_step(self, current_time: float, step_size: float) -> bool:
        from drivetrain.errors import DrivetrainError
        from drivetrain.simulation.solvers import _STATUS

        st = self._state
        if st is None:
            return False
        grade = float(self._inputs.get("grade", 0.0))
        if grade != self._grade_in:  # a new road: the model on the grade held from now on
            st["model"] = self._base_model.with_grade(self._grade0 + grade)
            self._grade_in = grade
        model = st["model"]
        kernel = self._solver._kernel()
        a, b = float(current_time), float(current_time) + float(step_size)
        before = dict(self._capacity.factors)
        bad = self._set_factors()
        if bad:
            self.log(bad)
            return False
        if self._capacity.factors != before:
            st["modes"] = self._capacity.slip_where_exceeded(model, a, st["y"], st["modes"])
        request = float(self._inputs["engine_torque"])
        for lo, hi, sample in self._segments(a, b):
            if self._controller is None:
                self._applied = request
            elif sample:  # an instant of the controller's raster
                w = st["y"][model.slices()[1]]
                self._applied = float(self._controller.update(lo, request, {
                    "engine_speed": float(model.engine_speed(st["y"])),
                    "wheel_speed": float(np.mean(model.wheel_map @ w))}))
            args = self._capacity.args(model, np.array([lo]), np.array([self._applied]))
            try:
                (_out, y, status, t_stop, bad, h, *_counts, modes, _n, _et, _ec) = kernel(
                    st["y"], lo, hi, np.array([hi]), self._solver.rtol, st["atol"], st["h"],
                    st["h_max"], self._solver.max_steps, st["bound"], *args, st["modes"])
            except DrivetrainError as exc:  # pragma: no cover - the kernel reports by status
                self.log(str(exc))
                return False
            if status != 0:
                self.log(f"the simulation diverged at t = {t_stop:.6g} s: "
                         f"{_STATUS.get(int(status), 'failure')} "
                         f"({model.describe_state(int(bad))})")
                return False
            st.update(y=np.ascontiguousarray(y), h=float(h), modes=modes, t=hi)
        self._update_outputs()
        return True

    def _segments(self, a: float, b: float) -> list[tuple[float, float, bool]]:
        """``[a, b]`` cut at the controller's sample instants ``t0 + k T_s``: ``(lo, hi,
        lo is an instant)``; without a controller the whole step."""
        if self._controller is None:
            return [(a, b, False)]
        ts = self._controller.sample_time
        k0 = math.ceil((a - self._t0) / ts - 1e-9)
        cuts = [self._t0 + k * ts for k in range(k0, math.ceil((b - self._t0) / ts - 1e-9))]
        points = [a, *[c for c in cuts if c > a + 1e-12 * ts], b]
        starts = {round((c - self._t0) / ts) for c in cuts}
        out = []
        for lo, hi in zip(points[:-1], points[1:], strict=True):
            k = (lo - self._t0) / ts
            out.append((lo, hi, abs(k - round(k)) < 1e-9 and round(k) in starts))
        return out

    def _update_outputs(self) -> None:
        from drivetrain.simulation import _kernels

        st = self._state
        assert st is not None
        model = st["model"]
        t = np.array([st["t"]])
        y = st["y"][None, :]
        value = float(self._applied)
        dy, tau, _slip, _force, _extra = _kernels.outputs(  # type: ignore[call-arg]
            t, y, *self._capacity.args(model, t, np.array([value])),
            np.ascontiguousarray(st["modes"][None, :], dtype=np.int64))
        zs, ws, iv = model.slices()
        w = st["y"][ws]
        out = self._outputs
        out["engine_speed"] = float(model.engine_speed(st["y"]))
        out["wheel_speed"] = float(np.mean(model.wheel_map @ w))
        out["vehicle_speed"] = float(st["y"][iv])
        out["vehicle_acceleration"] = float(dy[0, iv])
        for k, name in enumerate(model.network.spring_names):
            if f"{name}.torque" not in out:  # the brakes: not springs of the vehicle file
                continue
            out[f"{name}.torque"] = float(tau[0, k])
            out[f"{name}.twist"] = float(st["y"][k])

    # -- model description ----------------------------------------------------------------------
    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description plus the SI units of every variable (``unit`` and
        the ``UnitDefinitions`` with their base-unit exponents) and the ``InitialUnknowns``
        (the outputs, computed at initialisation) that FMI 2.0 requires."""
        root = super().to_xml(model_options or {})
        root.attrib.pop("generationDateAndTime", None)  # optional; the build is deterministic
        units = sorted(set(self._units.values()))
        defs = Element("UnitDefinitions")
        for unit in units:
            node = SubElement(defs, "Unit", name=unit)
            SubElement(node, "BaseUnit", {k: str(v) for k, v in UNIT_BASES[unit].items()})
        children = list(root)
        at = next(i for i, c in enumerate(children) if c.tag == "CoSimulation") + 1
        root.insert(at, defs)
        variables = root.find("ModelVariables")
        assert variables is not None
        outputs = []
        for i, sv in enumerate(variables.findall("ScalarVariable")):
            name = sv.get("name", "")
            real = sv.find("Real")
            if real is not None and name in self._units:
                real.set("unit", self._units[name])
            if sv.get("causality") == "output":
                outputs.append(i + 1)
        structure = root.find("ModelStructure")
        assert structure is not None
        if outputs:
            initial = SubElement(structure, "InitialUnknowns")
            for index in outputs:
                SubElement(initial, "Unknown", index=str(index))
        return root


class _CapacityScale:
    """Friction capacities driven by inputs: the model's packed float array with the capacity
    table of every element of a group (the clutch: its file capacity times
    ``clutch_engagement``; the brakes: ``max_torque`` times ``brake_torque / max_torque``)
    scaled by the group's factor, the rest unchanged."""

    def __init__(self, model: Any, groups: dict[str, list[str]]) -> None:
        from drivetrain.simulation import _kernels

        ip, fp = model.packed
        offset = int(ip[_kernels.IP_G_VAL + _kernels.FP_BLOCKS.index("cap_v")])
        ptr = model.kernel_parameters()[2]["cap_ptr"]
        fric = list(model.friction_springs)
        self.entries: dict[str, np.ndarray] = {}
        self.base: dict[str, np.ndarray] = {}
        for group, names in groups.items():
            idx = [np.arange(ptr[fric.index(n)], ptr[fric.index(n) + 1]) for n in names]
            entries = (np.concatenate(idx) if idx else np.zeros(0)).astype(np.int64) + offset
            self.entries[group] = entries
            self.base[group] = fp[entries].copy()
        self.factors = dict.fromkeys(groups, 1.0)
        self._cache: tuple[Any, tuple[float, ...], np.ndarray] | None = None

    def fp(self, model: Any) -> np.ndarray:
        _, fp = model.packed
        key = tuple(self.factors.values())
        if all(f == 1.0 for f in key):
            return fp
        if self._cache is None or self._cache[0] is not fp or self._cache[1] != key:
            scaled = fp.copy()
            for group, entries in self.entries.items():
                scaled[entries] = self.base[group] * self.factors[group]
            self._cache = (fp, key, np.ascontiguousarray(scaled))
        return self._cache[2]

    def args(self, model: Any, tt: np.ndarray, tv: np.ndarray) -> tuple[Any, ...]:
        ip, _, t, v, period = model.kernel_args(tt, tv, 0.0)
        return ip, self.fp(model), t, v, period

    def modes(self, model: Any, t: float, y: np.ndarray) -> np.ndarray:
        """The modes state ``y`` implies under the scaled capacities
        (:func:`drivetrain.simulation._kernels.start_modes`)."""
        from drivetrain.simulation import _kernels

        ip, _ = model.packed
        fresh = np.zeros(model.n_modes, dtype=np.int64)
        if fresh.size:
            _kernels.start_modes(float(t), np.ascontiguousarray(y), ip, self.fp(model), fresh)
        return fresh

    def slip_where_exceeded(self, model: Any, t: float, y: np.ndarray,
                            modes: np.ndarray) -> np.ndarray:
        """A stuck element whose torque now exceeds its (lowered) static capacity slips in
        the direction of its torque; the others keep their mode (a slipping element sticks at
        its event)."""
        fresh = self.modes(model, t, y)
        out = modes.copy()
        lo, hi = model.n_lash, model.n_lash + model.n_fric
        stuck = (out[lo:hi] == 0) & (fresh[lo:hi] != 0)
        out[lo:hi] = np.where(stuck, fresh[lo:hi], out[lo:hi])
        return np.ascontiguousarray(out, dtype=np.int64)
