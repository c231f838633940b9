"""State-space models of the drivetrain for control design and other tools.

:func:`state_space` returns ``dx/dt = A x + B u, y = C x + D u`` as a python-control
:class:`control.StateSpace` with named inputs, outputs and states (or a
:class:`scipy.signal.StateSpace`), from the same matrices as the forced response
(:mod:`drivetrain.response.system`), so the two can never disagree:

* ``boundary="chain"``: the simplified chain of paper §4.1 (rims fixed), ``M q'' + D q' + C q =
  sum_j k_j u_j`` in first-order form with ``x = [q, q']``::

      A = [[0, I], [-M^-1 C, -M^-1 D]],   B = [[0], [M^-1 k_j]]

  (``M``, ``C``, ``D``, ``k_j = K[node_j]`` from :func:`~drivetrain.response.system.chain_system`);
* ``boundary="linearised"``: the full model with tires and vehicle linearised about steady
  driving at ``operating_rpm`` (:func:`~drivetrain.response.system.linearised_system`, the
  analytic Jacobian of :func:`drivetrain.simulation.linearise.jacobian`), ``x = [z, w, v, ...]``
  the deviations from that steady state (the energy-ledger states, which feed back on nothing,
  are dropped).

python-control allows no ``.`` in a signal name: there ``j2.speed`` reads ``j2_speed``
(:func:`control_name`); the exported files (:func:`save_state_space`) keep the names as written.

An output named by a spring is its torque, stiffness plus damper part ``c_k g_k^T q + d'_k
g_k^T q'`` (``d'_k`` the element damper plus the Rayleigh part across the spring, see
:func:`~drivetrain.response.system.spring_dampers`), as the forced response reports it.

>>> from drivetrain.vehicles import load_vehicle
>>> sys = state_space(load_vehicle("reference-6cyl"), 1, outputs=["c7", "j2.speed"])
>>> sys.ninputs, sys.noutputs, sys.nstates, sys.output_labels
(1, 2, 16, ['c7', 'j2_speed'])
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.response.damping import DampingModel
    from drivetrain.vehicles import Vehicle

__all__ = ["LinearModel", "control_name", "linear_model", "save_state_space", "state_space"]

FORMATS = (".npz", ".mat", ".json")
"""File types :func:`save_state_space` writes."""


@dataclass(frozen=True)
class LinearModel:
    """The matrices of a state-space model and the names and units of its signals.

    Attributes
    ----------
    a, b, c, d
        ``A`` (nx, nx), ``B`` (nx, nu), ``C`` (ny, nx), ``D`` (ny, nu).
    inputs, outputs, states
        Names of the signals.
    input_units, output_units, state_units
        Their SI units.
    attrs
        Vehicle, gear, boundary, damping, operating point.
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    inputs: list[str]
    outputs: list[str]
    states: list[str]
    input_units: list[str]
    output_units: list[str]
    state_units: list[str]
    attrs: dict[str, Any] = field(default_factory=dict)

    def to_control(self) -> Any:
        """The python-control :class:`control.StateSpace`.

        python-control allows no ``.`` in a signal name: ``j2.speed`` becomes ``j2_speed``
        (:func:`control_name`); every other name is kept.
        """
        import control

        labels = {}
        for kind, names in (("input", self.inputs), ("output", self.outputs),
                            ("state", self.states)):
            labels[kind] = [control_name(n) for n in names]
            if len(set(labels[kind])) < len(names):
                raise ParameterError(f"two {kind}s have the same python-control name",
                                     key=f"{kind}s", value=labels[kind])
        name = f"{self.attrs.get('vehicle', 'drivetrain')}-gear{self.attrs.get('gear', '')}"
        return control.ss(self.a, self.b, self.c, self.d, inputs=labels["input"],
                          outputs=labels["output"], states=labels["state"], name=name)

    def to_scipy(self) -> Any:
        """The :class:`scipy.signal.StateSpace` (without names: scipy has none)."""
        from scipy.signal import StateSpace

        return StateSpace(self.a, self.b, self.c, self.d)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the matrices as nested lists, names, units and attributes."""
        return {"A": self.a.tolist(), "B": self.b.tolist(), "C": self.c.tolist(),
                "D": self.d.tolist(), "inputs": list(self.inputs),
                "outputs": list(self.outputs), "states": list(self.states),
                "input_units": list(self.input_units),
                "output_units": list(self.output_units),
                "state_units": list(self.state_units), "attrs": dict(self.attrs)}


def control_name(name: str) -> str:
    """The python-control label of a signal: ``.`` (not allowed there) becomes ``_``.

    >>> control_name("j2.speed")
    'j2_speed'
    """
    return name.replace(".", "_")


class _Signals:
    """The signals a system offers: name -> (row over the state, row over the inputs, unit)."""

    def __init__(self) -> None:
        self.rows: dict[str, tuple[np.ndarray, str]] = {}

    def add(self, name: str, row: np.ndarray, unit: str) -> None:
        self.rows[name] = (np.asarray(row, dtype=float), unit)


def _pick(names: Sequence[str] | str | None, valid: Sequence[str], default: Sequence[str],
          key: str, what: str) -> list[str]:
    if names is None:
        return list(default)
    chosen = [names] if isinstance(names, str) else [str(n) for n in names]
    if not chosen:
        raise ParameterError(f"no {what} chosen", key=key, value=chosen,
                             expected=f"some of {', '.join(valid)}")
    for n in chosen:
        if n not in valid:
            raise ParameterError(f"no such {what}; valid {what}s: {', '.join(valid)}",
                                 key=key, value=n)
    twice = [n for n in chosen if chosen.count(n) > 1]
    if twice:
        raise ParameterError(f"{what} given twice", key=key, value=twice[0])
    return chosen


def _moving_nodes(network: Any) -> list[str]:
    return [nd for nd in network.nodes if np.any(network.node_map(nd))]


def linear_model(vehicle: Vehicle, gear: int, *, boundary: str = "chain",
                 damping: str | DampingModel | None = None,
                 inputs: Sequence[str] | str | None = None,
                 outputs: Sequence[str] | str | None = None,
                 operating_rpm: float = 2000.0,
                 operating_torque: float | None = None) -> LinearModel:
    """The matrices of :func:`state_space` with the names and units of the signals.

    Parameters
    ----------
    vehicle
        The vehicle.
    gear
        The engaged gear.
    boundary
        ``"chain"`` or ``"linearised"`` (see :func:`state_space`).
    damping
        See :func:`~drivetrain.response.damping.parse_damping`; default ``elements``.
    inputs, outputs
        Signal names (see :func:`state_space`).
    operating_rpm, operating_torque
        Operating point of the linearised boundary [rpm], [N*m].

    Returns
    -------
    LinearModel
    """
    from drivetrain.response.damping import parse_damping
    from drivetrain.response.system import chain_system, linearised_system

    if boundary not in ("chain", "linearised"):
        raise ParameterError("unknown boundary", key="boundary", value=boundary,
                             expected="'chain' or 'linearised'")
    vehicle.check_gear(gear)
    model = parse_damping(damping)
    attrs: dict[str, Any] = {"vehicle": vehicle.name, "gear": int(gear), "boundary": boundary,
                             "damping": model.describe(),
                             "modifications": "; ".join(vehicle.applied)}
    sig_in: dict[str, tuple[np.ndarray, str]] = {}
    sig_out = _Signals()
    v_index = -1
    if boundary == "chain":
        chain = chain_system(vehicle, gear, model)
        net = chain.network
        n = net.n_dofs
        mass = chain.mass
        # x = [q, q']: A = [[0, I], [-M^-1 C, -M^-1 D]]
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n] = -np.linalg.solve(mass, chain.stiffness)
        a[n:, n:] = -np.linalg.solve(mass, chain.damping_matrix)

        def force_row(k: np.ndarray) -> np.ndarray:
            b = np.zeros(2 * n)
            b[n:] = np.linalg.solve(mass, k)
            return b

        sig_in["engine_torque"] = (force_row(chain.force), "N*m")
        nodes = _moving_nodes(net)
        for nd in nodes:
            sig_in[f"{nd}.torque"] = (force_row(net.node_map(nd)), "N*m")
        g = net.twist_map
        zero = np.zeros(n)
        for k, s in enumerate(net.spring_names):
            sig_out.add(s, np.concatenate([net.stiffness[k] * g[k],
                                           chain.spring_damping[k] * g[k]]), "N*m")
            sig_out.add(f"{s}.twist", np.concatenate([g[k], zero]), "rad")
        sig_out.add("engine_speed", np.concatenate([zero, chain.force]), "rad/s")
        for nd in nodes:
            km = net.node_map(nd)
            sig_out.add(f"{nd}.speed", np.concatenate([zero, km]), "rad/s")
            sig_out.add(f"{nd}.angle", np.concatenate([km, zero]), "rad")
        states = [f"angle_{d}" for d in net.dofs] + [f"speed_{d}" for d in net.dofs]
        state_units = ["rad"] * n + ["rad/s"] * n
        default_out = list(net.spring_names)
    else:
        if not (math.isfinite(operating_rpm) and operating_rpm > 0.0):
            raise ParameterError("must be positive", key="operating_rpm", value=operating_rpm,
                                 expected="rpm")
        system = linearised_system(vehicle, gear, model, None, [float(operating_rpm)],
                                   operating_torque)
        dm = system.model
        net = dm.network
        keep = dm.m + dm.n + 1 + dm.nu + dm.n_fric  # without the energy ledger
        full = system.jacobians[0]
        if dm.n_led and np.any(full[:keep, keep:]):
            raise ParameterError("the energy ledger feeds back on the dynamics",
                                 key="boundary", value=boundary)  # pragma: no cover
        a = full[:keep, :keep].copy()
        zs, ws, iv = dm.slices()

        def force_row(k: np.ndarray) -> np.ndarray:
            b = np.zeros(keep)
            b[ws] = dm.minv @ k
            return b

        sig_in["engine_torque"] = (system.input[:keep].copy(), "N*m")
        nodes = _moving_nodes(net)
        for nd in nodes:
            sig_in[f"{nd}.torque"] = (force_row(net.node_map(nd)), "N*m")

        def on_speeds(row: np.ndarray) -> np.ndarray:
            out = np.zeros(keep)
            out[ws] = row
            return out

        g = net.twist_map
        for k, s in enumerate(net.spring_names):
            row = on_speeds(system.spring_damping[k] * g[k])
            row[k] += net.stiffness[k]
            sig_out.add(s, row, "N*m")
            tw = np.zeros(keep)
            tw[k] = 1.0
            sig_out.add(f"{s}.twist", tw, "rad")
        sig_out.add("engine_speed", on_speeds(dm.k_eng), "rad/s")
        for nd in nodes:
            sig_out.add(f"{nd}.speed", on_speeds(net.node_map(nd)), "rad/s")
        sig_out.add("wheel_speed", on_speeds(dm.wheel_map.mean(axis=0)), "rad/s")
        ev = np.zeros(keep)
        ev[iv] = 1.0
        sig_out.add("vehicle_speed", ev, "m/s")
        v_index = iv
        states = dm.state_names[:keep]
        state_units = dm.state_units[:keep]
        default_out = [*net.spring_names, "vehicle_acceleration"]
        attrs |= {"operating_rpm": float(operating_rpm),
                  "operating_torque": system.attrs["operating_torque"],
                  "assumed_states": system.attrs["assumed_states"],
                  "not_linearisable": system.attrs["not_linearisable"]}
    valid_in = list(sig_in)
    chosen_in = _pick(inputs, valid_in, ["engine_torque"], "inputs", "input")
    bmat = np.column_stack([sig_in[i][0] for i in chosen_in])
    valid_out = list(sig_out.rows) + (["vehicle_acceleration"] if boundary == "linearised"
                                      else [])
    chosen_out = _pick(outputs, valid_out, default_out, "outputs", "output")
    crow, drow, units = [], [], []
    for o in chosen_out:
        if o == "vehicle_acceleration":  # dv/dt, a row of the state equation itself
            iv = v_index  # only offered with the linearised boundary
            crow.append(a[iv])
            drow.append(bmat[iv])
            units.append("m/s^2")
        else:
            row, unit = sig_out.rows[o]
            crow.append(row)
            drow.append(np.zeros(len(chosen_in)))
            units.append(unit)
    return LinearModel(a=a, b=bmat, c=np.array(crow), d=np.array(drow), inputs=chosen_in,
                       outputs=chosen_out, states=list(states),
                       input_units=[sig_in[i][1] for i in chosen_in], output_units=units,
                       state_units=list(state_units), attrs=attrs)


def state_space(vehicle: Vehicle, gear: int, *, boundary: str = "chain",
                damping: str | DampingModel | None = None,
                inputs: Sequence[str] | str | None = None,
                outputs: Sequence[str] | str | None = None,
                operating_rpm: float = 2000.0, operating_torque: float | None = None,
                form: str = "control") -> Any:
    """The linear drivetrain of ``vehicle`` in ``gear`` as a state-space model.

    Parameters
    ----------
    vehicle
        The vehicle.
    gear
        The engaged gear.
    boundary
        ``"chain"`` (the simplified chain of paper §4.1, rims fixed; default) or
        ``"linearised"`` (the full model with tires and vehicle about steady driving).
    damping
        See :func:`~drivetrain.response.damping.parse_damping`; default ``elements``.
    inputs
        Input torques [N*m]: ``"engine_torque"`` (on the engine torque node, against the block
        with a mount, as the simulation applies it) and ``"NODE.torque"`` for every moving node.
        Default ``["engine_torque"]``.
    outputs
        ``"SPRING"`` (its torque [N*m], stiffness plus damper part), ``"SPRING.twist"`` [rad],
        ``"NODE.speed"`` [rad/s], ``"engine_speed"`` [rad/s]; chain: ``"NODE.angle"`` [rad];
        linearised: ``"wheel_speed"`` (mean of the driven rims) [rad/s], ``"vehicle_speed"``
        [m/s], ``"vehicle_acceleration"`` [m/s^2]. Default: every spring torque (linearised:
        and the vehicle acceleration).
    operating_rpm, operating_torque
        Linearised boundary: engine speed [rpm] and mean engine torque [N*m] of the steady
        state (default: the level-road load).
    form
        ``"control"`` (a :class:`control.StateSpace`, default) or ``"scipy"``
        (:class:`scipy.signal.StateSpace`, without names).

    Returns
    -------
    control.StateSpace or scipy.signal.StateSpace

    Raises
    ------
    ParameterError
        An unknown input or output (the message lists the valid ones), a gear that does not
        exist, an unknown boundary or form.
    """
    if form not in ("control", "scipy"):
        raise ParameterError("unknown form", key="form", value=form,
                             expected="'control' or 'scipy'")
    lin = linear_model(vehicle, gear, boundary=boundary, damping=damping, inputs=inputs,
                       outputs=outputs, operating_rpm=operating_rpm,
                       operating_torque=operating_torque)
    return lin.to_control() if form == "control" else lin.to_scipy()


def save_state_space(model: LinearModel, path: str | Path) -> Path:
    """Write ``model`` atomically to ``path`` by its suffix.

    ``.npz`` (NumPy: arrays ``A``, ``B``, ``C``, ``D``, the names and units as string arrays,
    ``attrs`` as JSON text), ``.mat`` (MATLAB 5: the same variables, for ``ss(A, B, C, D)``),
    ``.json`` (:meth:`LinearModel.to_dict`).
    """
    from drivetrain.io.atomic import atomic_write_bytes, atomic_write_text

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ParameterError("unknown file type", key="out", value=str(path),
                             expected=", ".join(FORMATS))
    if suffix == ".json":
        return atomic_write_text(path, json.dumps(model.to_dict(), indent=2) + "\n")
    arrays: dict[str, Any] = {"A": model.a, "B": model.b, "C": model.c, "D": model.d}
    for key in ("inputs", "outputs", "states", "input_units", "output_units", "state_units"):
        arrays[key] = np.array(getattr(model, key), dtype=str)
    arrays["attrs"] = np.array(json.dumps(model.attrs))
    buffer = io.BytesIO()
    if suffix == ".npz":
        np.savez(buffer, **arrays)  # type: ignore[arg-type]
    else:
        from scipy.io import savemat

        arrays = {k: (v.astype(object) if v.dtype.kind == "U" and v.ndim else v)
                  for k, v in arrays.items()}
        savemat(buffer, arrays)
    return atomic_write_bytes(path, buffer.getvalue())
