"""The linear damped system of the forced response, assembled from the torsional network.

Two boundaries:

* ``"chain"`` - the simplified chain of paper §4.1 (rims fixed to the inertial frame, vehicle
  mass neglected; :meth:`Vehicle.network(gear).grounded(rims)`, i.e. :meth:`Vehicle.simplified`
  with its dampers kept), second-order form

  .. math::  (C - \\Omega^2 M + i \\Omega D)\\, \\hat q = \\hat F ;

* ``"linearised"`` - the full model (rims on tires, vehicle free) linearised about the steady
  state at each engine speed (:func:`drivetrain.simulation.linearise.jacobian`), first-order form
  ``dy/dt = A y + b T`` with ``y = [z, w, v]``, solved as
  :math:`(i\\Omega I - A)\\hat y = b\\hat T`.

Every matrix comes from the network maps (``M``, ``C``, ``D``, ``G``, ``K[node]``); none is
written here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import Network
from drivetrain.response.damping import DampingModel, modal_damping_matrix, parse_damping
from drivetrain.stored import stored_type

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["ChainSystem", "StateSpaceSystem", "chain_system", "linearised_system"]

RPM = math.pi / 30.0


def _labels(network: Network, groups: dict[str, str]) -> tuple[np.ndarray, list[str]]:
    """Undamped natural frequencies [rad/s] and energy-based labels (as
    :func:`drivetrain.modal.modal_analysis`, without building its dataset)."""
    omega, labels, _ = _modes(network, groups)
    return omega, labels


def _modes(network: Network, groups: dict[str, str], stiffness: np.ndarray | None = None
           ) -> tuple[np.ndarray, list[str], np.ndarray]:
    """:func:`_labels` and the mass-normalised undamped mode shapes (columns); ``stiffness``:
    the network's ``C`` if already assembled."""
    from drivetrain.modal.labels import mode_labels
    from drivetrain.modal.solve import eigh_generalized
    from drivetrain.sensitivity.coefficients import energy_fractions

    mass = network.mass_diagonal() if network.has_diagonal_mass else network.mass_matrix()
    c = network.stiffness_matrix() if stiffness is None else stiffness
    omega2, shapes = eigh_generalized(c, mass, network.rigid_body_modes)
    phi, kappa = energy_fractions(network.twist_map, network.inertia_map, network.stiffness,
                                  network.inertia, omega2, shapes)
    frequency = np.sqrt(omega2) / (2.0 * math.pi)
    labels = mode_labels(frequency, phi, kappa, network.spring_names, network.inertia_names,
                         groups)
    return 2.0 * math.pi * frequency, list(labels), shapes


def _extra_damping(network: Network, model: DampingModel, labels: list[str],
                   mass: np.ndarray | None = None,
                   stiffness: np.ndarray | None = None) -> np.ndarray:
    """Modal and Rayleigh damping matrices (the element dampers are added separately);
    ``mass``, ``stiffness``: the network's ``M``, ``C`` if already assembled."""
    m = network.mass_matrix() if mass is None else mass
    c = network.stiffness_matrix() if stiffness is None else stiffness
    d = np.zeros_like(m)
    if model.modal:
        d = d + modal_damping_matrix(m, c, model.mode_zetas(labels))
    if model.rayleigh is not None:
        alpha, beta = model.rayleigh
        d = d + alpha * m + beta * c
    return d


def spring_dampers(network: Network, model: DampingModel, element: np.ndarray) -> np.ndarray:
    """The damper in parallel with every spring, ``d_k + beta c_k`` [N*m*s/rad].

    Convention: the torque transmitted through spring ``k`` is ``(c_k + i Omega d'_k) g_k^T q``
    with every damping that acts across the spring: the element damper ``d_k`` and the
    stiffness-proportional Rayleigh part, since ``beta C = sum_k beta c_k g_k g_k^T`` is
    exactly a damper ``beta c_k`` across each spring. The mass-proportional Rayleigh part
    ``alpha M`` and modal damping act on the absolute motion of the inertias (a modal damping
    matrix is not a sum over springs): they change every amplitude but transmit no torque
    through a spring.
    """
    d = np.asarray(element, dtype=float).copy()
    if model.rayleigh is not None:
        d = d + model.rayleigh[1] * network.stiffness
    return d


def _check_damped(shapes: np.ndarray, damping: np.ndarray, labels: list[str],
                  omega: np.ndarray, model: DampingModel) -> None:
    """Refuse damping that leaves an undamped mode undamped: with ``D`` positive semidefinite,
    ``v^T D v = 0`` means ``D v = 0``, so ``v`` stays an undamped mode of the damped chain and
    its resonance amplitude is unbounded."""
    if not labels:
        return
    # modal damping ratio of the diagonal term, v^T D v / (2 omega), v mass-normalised; 1e-12
    # lies far above the round-off of this projection (~1e-16 of the largest 2 zeta omega)
    ratio = np.einsum("ji,jk,ki->i", shapes, damping, shapes) / (2.0 * np.maximum(omega, 1e-300))
    bad = [f"{i + 1} {labels[i]!r} ({omega[i] / (2 * math.pi):.4g} Hz)"
           for i in range(len(labels)) if omega[i] > 0.0 and not ratio[i] > 1e-12]
    if bad:
        raise ParameterError(f"mode {', '.join(bad)} is undamped under this damping (unbounded "
                             "amplitude at resonance): add a damping that acts on it",
                             key="damping", value=model.describe())


@stored_type
@dataclass(frozen=True)
class ChainSystem:
    """``M q'' + D q' + C q = k_e T(t)`` on the simplified chain.

    Attributes
    ----------
    network
        The chain with the vehicle file's dampers (used only if ``damping.elements``).
    node
        Node of the excitation torque (``k_e = K[node]``).
    damping
        The damping model.
    mass, stiffness, damping_matrix
        ``M``, ``C``, ``D`` (all parts of the damping model summed).
    force
        ``k_e``: generalised force of a unit torque at :attr:`node`.
    spring_damping
        The damper across every spring, ``d_k`` (with ``elements``) plus ``beta c_k`` (Rayleigh;
        see :func:`spring_dampers`): the damper part of the spring torque.
    omega, labels, zetas
        Undamped natural frequencies [rad/s], labels and modal damping ratios of the chain.
    attrs
        Descriptive attributes carried into results (vehicle, gear, damping).
    boundary
        ``"chain"``: the simplified chain of paper §4.1 (rims fixed).
    """

    network: Network
    node: str
    damping: DampingModel
    mass: np.ndarray
    stiffness: np.ndarray
    damping_matrix: np.ndarray
    force: np.ndarray
    spring_damping: np.ndarray
    omega: np.ndarray
    labels: list[str]
    zetas: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)
    boundary: str = "chain"

    @property
    def n(self) -> int:
        return self.network.n_dofs

    def dynamic_matrix(self, omega: np.ndarray) -> np.ndarray:
        """``Z = C - Omega^2 M + i Omega D``, shape ``(S, n, n)`` for ``S`` frequencies."""
        w = np.asarray(omega, dtype=float)[:, None, None]
        return self.stiffness - w**2 * self.mass + 1j * w * self.damping_matrix

    def solve(self, omega: np.ndarray, torque: np.ndarray, backend: str = "numba"
              ) -> np.ndarray:
        """Complex coordinate amplitudes ``q`` for torque phasors ``torque`` at ``omega``.

        Returns shape ``(S, n)``: ``q(t) = Re(q e^{i Omega t})``. ``backend="numba"``: the
        banded complex-symmetric kernel (:func:`~drivetrain.response._kernels.harmonic_solve`);
        ``"numpy"``: stacked :func:`numpy.linalg.solve` (the reference).
        """
        omega = np.ascontiguousarray(omega, dtype=float)
        torque = np.ascontiguousarray(np.broadcast_to(torque, omega.shape), dtype=complex)
        if backend == "numba":
            from drivetrain.response._kernels import harmonic_solve

            return harmonic_solve(self.mass, self.stiffness, self.damping_matrix, self.force,
                                  omega, torque, self.bandwidth)
        z = self.dynamic_matrix(omega)
        rhs = torque[:, None] * self.force
        return np.linalg.solve(z, rhs[..., None])[..., 0]

    @property
    def bandwidth(self) -> int:
        """Lower bandwidth of ``Z`` (union pattern of ``M``, ``C``, ``D``)."""
        pattern = (self.mass != 0) | (self.stiffness != 0) | (self.damping_matrix != 0)
        i, j = np.nonzero(pattern)
        return int(np.max(np.abs(i - j), initial=0))

    def spring_parts(self, omega: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stiffness and damper parts of every spring torque, ``c_k g_k^T q`` and
        ``i Omega d_k g_k^T q``, shape ``(S, m)`` each."""
        twist = q @ self.network.twist_map.T
        stiff = twist * self.network.stiffness
        damp = 1j * np.asarray(omega)[:, None] * twist * self.spring_damping
        return stiff, damp

    def body_angles(self, q: np.ndarray) -> np.ndarray:
        """Angle phasors of every inertia, shape ``(S, n_inertias)``."""
        return q @ self.network.inertia_map.T


def chain_system(system: Vehicle | Network, gear: int | None = None,
                 damping: str | DampingModel | None = None,
                 node: str | None = None) -> ChainSystem:
    """The simplified chain of ``system`` in ``gear`` with the chosen damping.

    Parameters
    ----------
    system
        A vehicle (then ``gear`` is required) or a network used as it is.
    gear
        Gear of the vehicle's chain (ignored for a network).
    damping
        A :class:`DampingModel` or its text (:func:`parse_damping`); default ``elements``.
    node
        Excitation node; default the vehicle's engine torque node (``[engine] torque_node``, the
        crankshaft), for a network its first inertia.
    """
    model = parse_damping(damping)
    if isinstance(system, Network):
        network, groups, attrs = system, {}, {}
        node = node or system.inertias[0].node
    else:
        if gear is None:
            raise ParameterError("a vehicle needs a gear", key="gear")
        system.check_gear(gear)
        network = system.network(gear).grounded(system.wheel_nodes)
        groups = system.groups()
        node = node or system.engine.torque_node
        attrs = {"vehicle": system.name, "gear": int(gear),
                 "modifications": "; ".join(system.applied)}
    force = network.node_map(node)
    if not np.any(force):
        raise ParameterError("the excitation node is fixed", key="node", value=node)
    mass, stiffness = network.mass_matrix(), network.stiffness_matrix()  # assembled once
    omega, labels, shapes = _modes(network, groups, stiffness)
    d_el = network.damping if model.elements else np.zeros(len(network.springs))
    d = network.damping_matrix(d_el) + _extra_damping(network, model, labels, mass, stiffness)
    zetas = model.mode_zetas(labels) if model.modal else np.zeros(len(labels))
    _check_damped(shapes, d, labels, omega, model)
    return ChainSystem(network=network, node=node, damping=model,
                       mass=mass, stiffness=stiffness,
                       damping_matrix=d, force=force,
                       spring_damping=spring_dampers(network, model, d_el), omega=omega,
                       labels=labels, zetas=zetas, attrs=attrs)


@stored_type
@dataclass(frozen=True)
class StateSpaceSystem:
    """The full model linearised about steady driving, ``dy/dt = A(n) y + b T``.

    ``A`` is the analytic Jacobian of the non-linear model at the steady state of each engine
    speed in :attr:`rpm_nodes`; between them its entries are interpolated linearly in engine
    speed (the tire slip stiffness and the air drag change smoothly with the vehicle speed).

    Attributes
    ----------
    model
        The :class:`~drivetrain.simulation.DrivetrainModel` that was linearised.
    node
        Node of the excitation torque.
    damping
        The damping model.
    rpm_nodes
        Engine speeds of the operating points [rpm].
    jacobians
        ``A`` at each of them, shape ``(len(rpm_nodes), ny, ny)``.
    input
        ``b``: the state derivative of a unit torque at :attr:`node`.
    spring_damping
        The damper across every spring (see :func:`spring_dampers`): the damper part of the
        spring torque.
    omega, labels, zetas
        Natural frequencies [rad/s], labels and damping ratios of the modes at the first
        operating point.
    attrs
        Descriptive attributes carried into results.
    boundary
        ``"linearised"``: the full model with tires and vehicle.
    """

    model: Any
    node: str
    damping: DampingModel
    rpm_nodes: np.ndarray
    jacobians: np.ndarray
    input: np.ndarray
    spring_damping: np.ndarray
    omega: np.ndarray
    labels: list[str]
    zetas: np.ndarray
    attrs: dict[str, Any] = field(default_factory=dict)
    boundary: str = "linearised"

    @property
    def network(self) -> Network:
        return self.model.network

    def jacobian_at(self, rpm: np.ndarray) -> np.ndarray:
        """``A`` at every engine speed, shape ``(S, ny, ny)`` (linear interpolation)."""
        rpm = np.asarray(rpm, dtype=float)
        nodes = self.rpm_nodes
        if nodes.size == 1:
            return np.broadcast_to(self.jacobians[0], (rpm.size, *self.jacobians.shape[1:]))
        i = np.clip(np.searchsorted(nodes, rpm) - 1, 0, nodes.size - 2)
        t = ((rpm - nodes[i]) / (nodes[i + 1] - nodes[i]))[:, None, None]
        return (1.0 - t) * self.jacobians[i] + t * self.jacobians[i + 1]

    def solve(self, omega: np.ndarray, torque: np.ndarray, rpm: np.ndarray) -> np.ndarray:
        """State phasors ``y`` (shape ``(S, ny)``) for torque phasors at ``omega``."""
        a = self.jacobian_at(rpm)
        ny = a.shape[-1]
        z = 1j * np.asarray(omega)[:, None, None] * np.eye(ny) - a
        rhs = np.asarray(torque, dtype=complex)[:, None] * self.input
        return np.linalg.solve(z, rhs[..., None])[..., 0]

    def spring_parts(self, omega: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        zs, ws, _ = self.model.slices()
        stiff = y[:, zs] * self.network.stiffness
        damp = (y[:, ws] @ self.network.twist_map.T) * self.spring_damping
        return stiff, damp

    def body_angles(self, omega: np.ndarray, y: np.ndarray) -> np.ndarray:
        _, ws, _ = self.model.slices()
        return (y[:, ws] @ self.network.inertia_map.T) / (1j * np.asarray(omega)[:, None])

    def vehicle_speed(self, y: np.ndarray) -> np.ndarray:
        return y[:, self.model.slices()[2]]


def linearised_system(vehicle: Vehicle, gear: int, damping: str | DampingModel | None = None,
                      node: str | None = None, rpm_nodes: Any = None,
                      torque: float | None = None) -> StateSpaceSystem:
    """The full model of ``vehicle`` in ``gear`` linearised at the steady states of
    ``rpm_nodes`` (default every 250 rpm from idle to the maximum speed).

    Parameters
    ----------
    vehicle
        The vehicle.
    gear
        Gear of the operating points.
    node
        Node of the excitation torque; default the engine torque node.
    rpm_nodes
        Engine speeds of the operating points [rpm] (a number, a list or an array).
    torque
        Mean engine torque of the operating point [N*m]; ``None``: the level-road load (the
        road grade is solved to hold the speed when given, as in :class:`SteadyPeriodic`).
    damping
        ``elements`` keeps the dampers of the vehicle file; modal damping acts on the undamped
        modes of the free network (its rigid-body mode undamped); the tires damp in any case.
    """
    from drivetrain.simulation.initial import steady_state
    from drivetrain.simulation.linearise import jacobian, linear_states
    from drivetrain.simulation.model import DrivetrainModel

    model_spec = parse_damping(damping)
    vehicle.check_gear(gear)
    model = DrivetrainModel.from_vehicle(vehicle, gear, damping=model_spec.elements)
    node = node or vehicle.engine.torque_node
    if rpm_nodes is None:
        lo = max(250.0, 250.0 * math.floor(vehicle.engine.idle_rpm / 250.0))
        rpm_nodes = np.arange(lo, vehicle.engine.max_rpm + 250.0, 250.0)
    nodes = np.unique(np.atleast_1d(np.asarray(rpm_nodes, dtype=float)))
    if np.any(nodes <= 0.0):
        raise ParameterError("engine speeds must be positive", key="rpm", value=nodes.min())
    free = model.network
    omega, labels = _labels(free, vehicle.groups())
    extra = _extra_damping(free.without_damping(), model_spec, labels)
    zs, ws, iv = model.slices()
    jacs = []
    cannot: list[str] = []
    assumed = ""
    for rpm in nodes:
        steady = steady_state(model, engine_speed=rpm * RPM, torque=torque)
        a = jacobian(steady.model, steady.y)
        a[ws, ws] -= steady.model.minv @ extra
        jacs.append(a)
        assumed, why = linear_states(steady.model, steady.y)
        if why != "none":
            cannot.append(f"{rpm:g} rpm: {why}")
    b = np.zeros(model.ny)
    # the engine torque acts as in the simulation (with a mount: between crank and block)
    force = model.k_eng if node == vehicle.engine.torque_node else free.node_map(node)
    b[ws] = model.minv @ force
    zetas = model_spec.mode_zetas(labels) if model_spec.modal else np.zeros(len(labels))
    attrs = {"vehicle": vehicle.name, "gear": int(gear),
             "modifications": "; ".join(vehicle.applied),
             "operating_torque": "road load" if torque is None else float(torque),
             "assumed_states": assumed, "not_linearisable": "; ".join(cannot) or "none"}
    return StateSpaceSystem(model=model, node=node, damping=model_spec, rpm_nodes=nodes,
                            jacobians=np.array(jacs), input=b,
                            spring_damping=spring_dampers(
                                free, model_spec, free.damping if model_spec.elements
                                else np.zeros(len(free.springs))),
                            omega=omega, labels=labels, zetas=zetas, attrs=attrs)
