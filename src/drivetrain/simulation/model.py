"""The non-linear drivetrain-vehicle model, assembled from the torsional network.

The mechanics come from :class:`drivetrain.network.Network` only - its twist map ``G``, mass matrix
``M``, stiffness and damping per spring and the node maps of the engine node and of the rims - so
the simulation can never disagree with the modal analysis about the chain. Added here are the
non-linear elements of paper §2.2 that are not torsional: the tires (:mod:`drivetrain.tires`) and
the longitudinal vehicle (:mod:`drivetrain.chassis`).

State vector (twist coordinates): ``y = [z (m spring twists), w (n generalised speeds), v]``.
The twists replace the absolute angles ``q`` (``z = G q``, ``dz/dt = G w``): the dynamics depend
on the angles only through the twists, the absolute angles grow without bound on the road, and
the error control then acts on the quantity that matters, the spring deflection.

Equations (paper Figure 1, eq. (3)-(7); ``M``, ``G``, ``k_e``, ``h_i`` from the network)::

    dz/dt       = G w
    M dw/dt     = -G^T (c z + d G w) + k_e T_eng - sum_i h_i r F_i
    m_eq dv/dt  = sum_i F_i - F_drag - F_roll - W sin(theta)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.chassis import LongitudinalVehicle
from drivetrain.errors import ParameterError
from drivetrain.network import Network
from drivetrain.tires import MagicFormula

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["DrivetrainModel"]


@dataclass(frozen=True)
class _Csr:
    ptr: np.ndarray
    idx: np.ndarray
    val: np.ndarray


def _csr(matrix: np.ndarray) -> _Csr:
    ptr = [0]
    idx: list[int] = []
    val: list[float] = []
    for row in matrix:
        nz = np.flatnonzero(row)
        idx.extend(int(i) for i in nz)
        val.extend(float(row[i]) for i in nz)
        ptr.append(len(idx))
    return _Csr(np.array(ptr, dtype=np.int64), np.array(idx, dtype=np.int64),
                np.array(val, dtype=float))


class DrivetrainModel:
    """A torsional network with engine torque, tires on the rims and a longitudinal vehicle.

    Parameters
    ----------
    network
        The torsional network (rims free for a vehicle on the road; any network works).
    torque_node
        Node on which the engine torque acts (paper: the crankshaft ``j2``).
    wheel_nodes
        Rim nodes in road contact; each gets a tire. Empty: no tires, no road.
    tire
        The magic formula of the driven tires (required with ``wheel_nodes``).
    vehicle
        The longitudinal vehicle (required with ``wheel_nodes``).
    wheel_radius, slip_speed_floor
        ``r`` [m] and ``v_s`` [m/s] of eq. (4) and its regularisation
        (:func:`drivetrain.tires.regularised_slip`).
    attrs
        Descriptive attributes carried into results (vehicle name, gear, ...).

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> model = DrivetrainModel.from_vehicle(load_vehicle("reference-6cyl"), gear=1)
    >>> model.ny, model.state_names[0], model.state_names[-1]
    (19, 'twist_c1', 'vehicle_speed')
    """

    def __init__(
        self,
        network: Network,
        torque_node: str,
        wheel_nodes: Sequence[str] = (),
        tire: MagicFormula | None = None,
        vehicle: LongitudinalVehicle | None = None,
        *,
        wheel_radius: float | None = None,
        slip_speed_floor: float = 0.5,
        attrs: dict[str, Any] | None = None,
    ) -> None:
        self.network = network
        self.torque_node = torque_node
        self.wheel_nodes = tuple(wheel_nodes)
        self.tire = tire
        self.vehicle = vehicle
        self.attrs = dict(attrs or {})
        if self.wheel_nodes and (tire is None or vehicle is None):
            raise ParameterError("tires need a magic formula and a vehicle", key="wheel_nodes",
                                 value=self.wheel_nodes)
        self.radius = float(wheel_radius if wheel_radius is not None else (
            vehicle.wheel_radius if vehicle is not None else 1.0))
        self.floor = float(slip_speed_floor)
        if not self.floor > 0.0:
            raise ParameterError("must be positive", key="slip_speed_floor", value=self.floor,
                                 expected="m/s")
        self.m = len(network.springs)
        self.n = network.n_dofs
        self.ny = self.m + self.n + 1
        self.k_eng = network.node_map(torque_node)
        if not np.any(self.k_eng):
            raise ParameterError("the engine torque node is fixed", key="torque_node",
                                 value=torque_node)
        self.wheel_map = np.array([network.node_map(w) for w in self.wheel_nodes],
                                  dtype=float).reshape(len(self.wheel_nodes), self.n)
        self.G = network.twist_map
        self.csr = _csr(self.G)
        self.stiffness = network.stiffness
        self.damping = network.damping
        self.M = network.mass_matrix()
        self.mass_diag = bool(network.has_diagonal_mass)
        self.minv = np.ascontiguousarray(np.linalg.inv(self.M))
        self.has_vehicle = vehicle is not None
        self._packed: tuple[np.ndarray, np.ndarray] | None = None

    # -- construction from a vehicle ------------------------------------------------------------
    @classmethod
    def from_vehicle(cls, vehicle: Vehicle, gear: int, *, grade: float = 0.0, rims: str = "free",
                     damping: bool = True) -> DrivetrainModel:
        """The full model of a :class:`~drivetrain.vehicles.Vehicle` in ``gear``.

        Parameters
        ----------
        grade
            Road grade angle [rad].
        rims
            ``"free"``: rims on tires, vehicle on the road (paper §2.2). ``"fixed"``: rims fixed
            to the inertial frame, no tires (the simplified chain of §4.1 with damping).
        damping
            Keep the per-spring damping of the vehicle file.
        """
        network = vehicle.network(gear)
        attrs = {"vehicle": vehicle.name, "gear": int(gear), "rims": rims,
                 "modifications": "; ".join(vehicle.applied), "grade_rad": float(grade)}
        if rims == "fixed":
            network = network.grounded(vehicle.wheel_nodes)
        elif rims != "free":
            raise ParameterError("must be 'free' or 'fixed'", key="rims", value=rims)
        if not damping:
            network = network.without_damping()
        attrs["damping"] = int(bool(damping))
        if rims == "fixed":
            return cls(network, vehicle.engine.torque_node, attrs=attrs)
        chassis, tire = vehicle.chassis, vehicle.tire
        if chassis is None or tire is None:
            raise ParameterError("the vehicle file has no [chassis] or [tire] section",
                                 source=vehicle.path, key="chassis")
        road = LongitudinalVehicle.from_chassis(chassis, n_driven=len(vehicle.wheel_nodes),
                                                grade=grade, speed_floor=tire.slip_speed_floor)
        return cls(network, vehicle.engine.torque_node, vehicle.wheel_nodes,
                   MagicFormula(tire.b), road, wheel_radius=chassis.wheel_radius,
                   slip_speed_floor=tire.slip_speed_floor, attrs=attrs)

    def with_grade(self, grade: float) -> DrivetrainModel:
        """The same model on another road grade [rad]."""
        if self.vehicle is None:
            raise ParameterError("a model without a vehicle has no road", key="grade")
        from dataclasses import replace

        return DrivetrainModel(self.network, self.torque_node, self.wheel_nodes, self.tire,
                               replace(self.vehicle, grade=float(grade)),
                               wheel_radius=self.radius, slip_speed_floor=self.floor,
                               attrs={**self.attrs, "grade_rad": float(grade)})

    # -- layout ---------------------------------------------------------------------------------
    @property
    def state_names(self) -> list[str]:
        return ([f"twist_{s}" for s in self.network.spring_names]
                + [f"speed_{d}" for d in self.network.dofs] + ["vehicle_speed"])

    @property
    def state_units(self) -> list[str]:
        return ["rad"] * self.m + ["rad/s"] * self.n + ["m/s"]

    def describe_state(self, index: int) -> str:
        """A readable name of state ``index``."""
        if index < 0:
            return "(no single state)"
        if index < self.m:
            return f"twist of spring {self.network.spring_names[index]} [rad]"
        if index < self.m + self.n:
            return f"speed of {self.network.dofs[index - self.m]} [rad/s]"
        return "vehicle speed [m/s]"

    def slices(self) -> tuple[slice, slice, int]:
        """``(twists, speeds, vehicle speed index)`` in ``y``."""
        return slice(0, self.m), slice(self.m, self.m + self.n), self.m + self.n

    def kernel_parameters(self) -> tuple[dict[str, int], dict[str, float],
                                         dict[str, np.ndarray]]:
        """``(sizes, fixed, blocks)`` by name for :func:`drivetrain.simulation._kernels.pack`:
        the sizes, the tire coefficients ``b0..b12``, the vehicle
        (:meth:`LongitudinalVehicle.kernel_parameters`, zeros without one), the wheel, and the
        network's matrices (``G`` and ``G^T`` and the wheel map as CSR)."""
        from drivetrain.simulation._kernels import TIRE_FIELDS, VEHICLE_FIELDS

        csc = _csr(self.G.T)
        wcsr = _csr(self.wheel_map)
        sizes = {"m": self.m, "n": self.n, "nw": len(self.wheel_nodes),
                 "mass_diag": int(self.mass_diag), "has_vehicle": int(self.has_vehicle),
                 "nnz": int(self.csr.val.size), "nnz_w": int(wcsr.val.size)}
        tire = (dict(zip(TIRE_FIELDS, self.tire.b, strict=True)) if self.tire is not None
                else dict.fromkeys(TIRE_FIELDS, 0.0))
        vehicle = (self.vehicle.kernel_parameters() if self.vehicle is not None
                   else dict.fromkeys(VEHICLE_FIELDS, 0.0))
        fixed = {**tire, **vehicle, "radius": self.radius, "slip_speed_floor": self.floor}
        blocks = {"g_ptr": self.csr.ptr, "g_idx": self.csr.idx, "gt_ptr": csc.ptr,
                  "gt_idx": csc.idx, "w_ptr": wcsr.ptr, "w_idx": wcsr.idx,
                  "g_val": self.csr.val, "gt_val": csc.val, "stiffness": self.stiffness,
                  "damping": self.damping, "minv": self.minv, "k_eng": self.k_eng,
                  "wheel_map": self.wheel_map, "w_val": wcsr.val}
        return sizes, fixed, blocks

    @property
    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """``(ip, fp)``: the model packed into one integer and one float array for the compiled
        kernels (layout: :func:`drivetrain.simulation._kernels.pack`)."""
        if self._packed is None:
            from drivetrain.simulation._kernels import pack

            self._packed = pack(*self.kernel_parameters())
        return self._packed

    def kernel_args(self, tt: np.ndarray, tv: np.ndarray, period: float) -> tuple[Any, ...]:
        """The model and excitation arguments of the compiled kernels, in their order."""
        ip, fp = self.packed
        return (ip, fp, np.ascontiguousarray(tt, dtype=float),
                np.ascontiguousarray(tv, dtype=float), float(period))

    def rhs(self, t: float, y: np.ndarray, torque: Any) -> np.ndarray:
        """The compiled right-hand side ``f(t, y)`` for a table torque (tests, Jacobians)."""
        from drivetrain.simulation import _kernels

        tt, tv, period = torque.kernel_table()
        return _kernels.rhs(float(t), np.ascontiguousarray(y, dtype=float),
                            *self.kernel_args(tt, tv, period))

    # -- physics helpers ------------------------------------------------------------------------
    def engine_speed(self, y: np.ndarray) -> np.ndarray:
        """Speed of the torque node [rad/s]."""
        return np.asarray(y)[..., self.m:self.m + self.n] @ self.k_eng

    def energy(self, y: np.ndarray) -> np.ndarray:
        """Kinetic energy of the drivetrain and the vehicle plus the strain energy [J].

        ``E = 1/2 w^T M w + 1/2 sum_k c_k z_k^2 + 1/2 m_eq v^2`` (the vehicle term only with a
        vehicle). Without damping, tires and road load it is conserved.
        """
        y = np.asarray(y, dtype=float)
        z = y[..., :self.m]
        w = y[..., self.m:self.m + self.n]
        e = 0.5 * np.einsum("...i,ij,...j->...", w, self.M, w) + 0.5 * np.sum(
            self.stiffness * z**2, axis=-1)
        if self.vehicle is not None:  # has_vehicle
            e = e + 0.5 * self.vehicle.equivalent_mass * y[..., -1] ** 2
        return e

    def default_atol(self, torque_tol: float = 1e-3, speed_tol: float = 1e-6) -> np.ndarray:
        """Absolute tolerances: twists ``torque_tol / c_k`` [rad] (a spring torque to
        ``torque_tol`` N*m), speeds ``speed_tol`` [rad/s], vehicle speed ``speed_tol`` [m/s]."""
        return np.concatenate([torque_tol / self.stiffness, np.full(self.n, speed_tol),
                               [speed_tol]])

    def bounds(self, max_speed: float = 1e5, max_twist: float = 10.0) -> np.ndarray:
        """Divergence limits of ``|y|``: twists [rad], speeds [rad/s], vehicle speed [m/s]."""
        return np.concatenate([np.full(self.m, max_twist), np.full(self.n, max_speed),
                               [max_speed]])

    def __repr__(self) -> str:
        extra = f", tires on {', '.join(self.wheel_nodes)}" if self.wheel_nodes else ", rims fixed"
        return f"<DrivetrainModel {self.ny} states ({self.network!r}{extra})>"
