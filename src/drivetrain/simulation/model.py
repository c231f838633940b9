"""The non-linear drivetrain-vehicle model, assembled from the torsional network.

The mechanics come from :class:`drivetrain.network.Network` only - its twist map ``G``, mass matrix
``M``, stiffness and damping per spring and the node maps of the engine node and of the rims - so
the simulation can never disagree with the modal analysis about the chain. Added here are the
non-linear elements of paper §2.2 that are not torsional: the tires (:mod:`drivetrain.tires`) and
the longitudinal vehicle (:mod:`drivetrain.chassis`).

State vector (twist coordinates): ``y = [z (m spring twists), w (n generalised speeds), v,
u (tread deflections, with tire relaxation), e (the deflection of the series spring of every
friction element), the energy ledger (with non-linear elements or a driven node:
:data:`drivetrain.simulation._kernels.LEDGER`)]``. Build one by name with
:meth:`DrivetrainModel.state`.
The twists replace the absolute angles ``q`` (``z = G q``, ``dz/dt = G w``): the dynamics depend
on the angles only through the twists, the absolute angles grow without bound on the road, and
the error control then acts on the quantity that matters, the spring deflection.

Equations (paper Figure 1, eq. (3)-(7); ``M``, ``G``, ``k_e``, ``h_i`` from the network)::

    dz/dt       = G w
    M dw/dt     = -G^T (c z + d G w) + k_e T_eng - sum_i h_i r F_i
    m_eq dv/dt  = sum_i F_i - F_drag - F_roll - W sin(theta)

with ``c z + d G w`` replaced by the law of a non-linear spring (backlash, clutch, torque-angle
curve, :class:`drivetrain.network.Spring`); their discrete modes (contact, stuck / slipping)
switch at events located by the integrators (:mod:`drivetrain.simulation._kernels`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.chassis import LongitudinalVehicle
from drivetrain.errors import ParameterError
from drivetrain.network import Network
from drivetrain.stored import stored_type
from drivetrain.tires import MagicFormula

if TYPE_CHECKING:
    from drivetrain.simulation.driver import PrescribedMotion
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


def _model_args(model: DrivetrainModel) -> dict[str, Any]:
    """The keyword arguments that rebuild an equal model (how a result file stores it)."""
    return {"network": model.network, "torque_node": model.torque_node,
            "wheel_nodes": model.wheel_nodes, "tire": model.tire, "vehicle": model.vehicle,
            "wheel_radius": model.radius, "slip_speed_floor": model.floor, "attrs": model.attrs}


@stored_type(args=_model_args)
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
    relaxation_length
        Tire relaxation length ``sigma`` [m]; 0 (default): the instantaneous slip of eq. (4).
        Positive: a tread deflection state per tire, ``du/dt = (r omega - v) - |v| u / sigma``,
        the slip ``u / sigma`` (Pacejka's transient slip, denominator ``|v|``)
        (:func:`drivetrain.simulation._kernels.relaxed_slip`).
    low_speed_damping
        Damping time ``tau`` [s] of the tread deflection at low speed (with relaxation).
    low_speed
        Speed ``V_low`` [m/s] below which the low-speed damping fades in.
    attrs
        Descriptive attributes carried into results (vehicle name, gear, ...).
    reaction_node
        Node that takes the engine torque's reaction (the powertrain block on its mounts,
        :mod:`drivetrain.vehicles.mount`); ``None``: the reaction goes to the inertial frame.
    driver
        A node whose speed is imposed (:class:`~drivetrain.simulation.driver.PrescribedMotion`,
        a component rig); the node is fixed in the network and the twists of its springs move
        with it; its reaction torque is reported.

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> model = DrivetrainModel.from_vehicle(load_vehicle("reference-6cyl"), gear=1)
    >>> model.ny, model.state_names[0], model.state_names[-1]
    (19, 'twist_c1', 'vehicle_speed')
    >>> full = DrivetrainModel.from_vehicle(
    ...     load_vehicle("reference-6cyl").with_nonlinear_elements(), gear=1)
    >>> full.ny, full.lash_springs, full.friction_springs, full.state_names[-1]
    (30, ('c6',), ('c2', 'c3'), 'dissipation_series_damper_c3')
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
        relaxation_length: float = 0.0,
        low_speed_damping: float = 0.04,
        low_speed: float = 1.0,
        reaction_node: str | None = None,
        driver: PrescribedMotion | None = None,
    ) -> None:
        self.driver = driver
        self.drive_map = np.zeros(len(network.springs))
        if driver is not None:
            self.drive_map = driver.check(network)
            from drivetrain.network import Ground, Inertia

            kept = [e for e in network.elements
                    if not (isinstance(e, Inertia | Ground) and e.node == driver.node)]
            network = Network([*kept, Ground(driver.node)], driven=(driver.node,))
        self.network = network
        self.torque_node = torque_node
        self.reaction_node = reaction_node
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
        self.relaxation = (float(relaxation_length), float(low_speed_damping),
                           float(low_speed))
        if not (relaxation_length >= 0.0 and low_speed_damping >= 0.0 and low_speed > 0.0):
            raise ParameterError("the relaxation length and low-speed damping must not be "
                                 "negative, the low speed must be positive",
                                 key="relaxation_length", value=self.relaxation,
                                 expected="m, s, m/s")
        self.nu = len(self.wheel_nodes) if relaxation_length > 0.0 else 0
        self.m = len(network.springs)
        self.n = network.n_dofs
        self.springs = network.springs
        self._nonlinear = _NonLinear(network)
        self.n_fric = len(self._nonlinear.friction)
        self.n_lash = len(self._nonlinear.lash)
        self.n_curve = len(self._nonlinear.curve)
        self.n_led = (3 + 2 * self.n_fric if (self._nonlinear.any or driver is not None)
                      else 0)
        self.ny = self.m + self.n + 1 + self.nu + self.n_fric + self.n_led
        self.k_eng = network.node_map(torque_node)
        if not np.any(self.k_eng):
            raise ParameterError("the engine torque node is fixed", key="torque_node",
                                 value=torque_node)
        if reaction_node is not None:
            # the gas torque acts between crank and block: the virtual work of the torque pair
            # is T (delta phi_crank - delta phi_block), so k_e = K[crank] - K[block]
            if reaction_node not in network.nodes:
                raise ParameterError("not a node of the network", key="reaction_node",
                                     value=reaction_node)
            self.k_eng = self.k_eng - network.node_map(reaction_node)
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
        mount = getattr(vehicle, "mount", None)
        reaction = mount.node if mount is not None else None
        if reaction is not None:
            attrs["mount"] = reaction
        if rims == "fixed":
            return cls(network, vehicle.engine.torque_node, attrs=attrs, reaction_node=reaction)
        chassis, tire = vehicle.chassis, vehicle.tire
        if chassis is None or tire is None:
            raise ParameterError("the vehicle file has no [chassis] or [tire] section",
                                 source=vehicle.path, key="chassis")
        road = LongitudinalVehicle.from_chassis(chassis, n_driven=len(vehicle.wheel_nodes),
                                                grade=grade, speed_floor=tire.slip_speed_floor)
        relax = vehicle.tire_relaxation()
        return cls(network, vehicle.engine.torque_node, vehicle.wheel_nodes,
                   MagicFormula(tire.b), road, wheel_radius=chassis.wheel_radius,
                   slip_speed_floor=tire.slip_speed_floor, attrs=attrs, reaction_node=reaction,
                   relaxation_length=relax.get("relaxation_length", 0.0),
                   low_speed_damping=relax.get("low_speed_damping", 0.04),
                   low_speed=relax.get("low_speed", 1.0))

    def with_grade(self, grade: float) -> DrivetrainModel:
        """The same model on another road grade [rad]."""
        if self.vehicle is None:
            raise ParameterError("a model without a vehicle has no road", key="grade")
        from dataclasses import replace

        return DrivetrainModel(self.network, self.torque_node, self.wheel_nodes, self.tire,
                               replace(self.vehicle, grade=float(grade)),
                               wheel_radius=self.radius, slip_speed_floor=self.floor,
                               attrs={**self.attrs, "grade_rad": float(grade)},
                               relaxation_length=self.relaxation[0],
                               low_speed_damping=self.relaxation[1],
                               low_speed=self.relaxation[2], reaction_node=self.reaction_node,
                               driver=self.driver)

    def with_network(self, network: Network, **attrs: Any) -> DrivetrainModel:
        """The same tires, road, tire relaxation, engine node and engine-torque reaction on
        another network (a phase of a gear shift); the reaction is kept when the network still
        has the block node.

        Parameters
        ----------
        network
            The new network.
        **attrs
            Attributes to add or replace.
        """
        reaction = self.reaction_node if self.reaction_node in network.nodes else None
        driver = (self.driver if self.driver is not None and self.driver.node in network.nodes
                  else None)
        return DrivetrainModel(network, self.torque_node, self.wheel_nodes, self.tire,
                               self.vehicle, wheel_radius=self.radius,
                               slip_speed_floor=self.floor, attrs={**self.attrs, **attrs},
                               relaxation_length=self.relaxation[0],
                               low_speed_damping=self.relaxation[1],
                               low_speed=self.relaxation[2], reaction_node=reaction,
                               driver=driver)

    # -- layout ---------------------------------------------------------------------------------
    @property
    def state_names(self) -> list[str]:
        return ([f"twist_{s}" for s in self.network.spring_names]
                + [f"speed_{d}" for d in self.network.dofs] + ["vehicle_speed"]
                + [f"tread_{w}" for w in self.wheel_nodes[:self.nu]]
                + [f"deflection_{self.springs[k].name}" for k in self._nonlinear.friction]
                + self.ledger_names)

    @property
    def ledger_names(self) -> list[str]:
        """Names of the energy-ledger states [J] (empty without non-linear elements and
        driver): :data:`drivetrain.simulation._kernels.LEDGER`, then per friction element
        ``dissipation_slider_<spring>`` and ``dissipation_series_damper_<spring>``."""
        if not self.n_led:
            return []
        from drivetrain.simulation._kernels import LEDGER

        names = self.friction_springs
        return ([*LEDGER] + [f"dissipation_slider_{s}" for s in names]
                + [f"dissipation_series_damper_{s}" for s in names])

    @property
    def state_units(self) -> list[str]:
        return (["rad"] * self.m + ["rad/s"] * self.n + ["m/s"] + ["m"] * self.nu
                + ["rad"] * self.n_fric + ["J"] * self.n_led)

    @property
    def lash_springs(self) -> tuple[str, ...]:
        """Names of the springs with backlash (the order of their modes)."""
        return tuple(self.springs[k].name for k in self._nonlinear.lash)

    @property
    def friction_springs(self) -> tuple[str, ...]:
        """Names of the springs with a friction element (the order of their modes and
        deflection states)."""
        return tuple(self.springs[k].name for k in self._nonlinear.friction)

    @property
    def n_modes(self) -> int:
        """Entries of the discrete mode array: one per backlash spring, one per friction
        element, one per torque-angle curve (its segment)."""
        return self.n_lash + self.n_fric + self.n_curve

    @property
    def curve_springs(self) -> tuple[str, ...]:
        """Names of the springs with a torque-angle curve (the order of their modes)."""
        return tuple(self.springs[k].name for k in self._nonlinear.curve)

    @property
    def mode_elements(self) -> tuple[str, ...]:
        """The spring of every entry of the mode array (backlash, friction, curve)."""
        return (*self.lash_springs, *self.friction_springs, *self.curve_springs)

    def state(self, *, twist: dict[str, float] | None = None,
              speed: dict[str, float] | None = None, slider: dict[str, float] | None = None,
              deflection: dict[str, float] | None = None, vehicle_speed: float = 0.0,
              tread: dict[str, float] | None = None) -> np.ndarray:
        """A state vector built by name (everything not named is zero).

        Parameters
        ----------
        twist
            Spring name -> twist ``z`` [rad].
        speed
            Generalised coordinate (inertia) name -> speed [rad/s].
        slider
            Friction spring name -> slider position ``s`` [rad]: the series spring's
            deflection is ``e = z - s`` (a stuck clutch from ``s = 0`` carries ``k z``).
        deflection
            Friction spring name -> series-spring deflection ``e`` [rad] directly (exclusive
            with ``slider`` for the same spring).
        vehicle_speed
            [m/s].
        tread
            Wheel node -> tread deflection [m] (with tire relaxation).

        Examples
        --------
        >>> from drivetrain.network import Friction, Inertia, Network, Spring
        >>> net = Network([Inertia("j", 1.0), Spring("k", "j", "ground", 100.0,
        ...                friction=Friction(capacity=(5.0,)))])
        >>> y = DrivetrainModel(net, "j").state(twist={"k": 0.04}, speed={"j": 2.0},
        ...                                     slider={"k": 0.01})
        >>> [round(float(v), 6) for v in y[:4]]
        [0.04, 2.0, 0.0, 0.03]
        """
        y = np.zeros(self.ny)
        names = self.state_names
        for group, values, prefix, keys in (
                ("twist", twist, "twist_", self.network.spring_names),
                ("speed", speed, "speed_", self.network.dofs),
                ("deflection", deflection, "deflection_", self.friction_springs),
                ("tread", tread, "tread_", self.wheel_nodes[:self.nu])):
            for key, value in (values or {}).items():
                if key not in keys:
                    raise ParameterError(f"names no {group} state; expected one of "
                                         f"{', '.join(keys) or '(none)'}", key=group, value=key)
                y[names.index(prefix + key)] = float(value)
        for key, value in (slider or {}).items():
            if key not in self.friction_springs:
                raise ParameterError("names no friction element; expected one of "
                                     f"{', '.join(self.friction_springs) or '(none)'}",
                                     key="slider", value=key)
            if deflection and key in deflection:
                raise ParameterError("give the slider position or the deflection, not both",
                                     key="slider", value=key)
            z = y[self.network.spring_names.index(key)]
            y[names.index("deflection_" + key)] = z - float(value)
        if self.has_vehicle:
            y[self.m + self.n] = float(vehicle_speed)
        return y

    def sample_modes(self, t: np.ndarray, y: np.ndarray,
                     modes: np.ndarray | None = None) -> np.ndarray:
        """The element modes at the samples ``(t, y)`` as the kernels take them: ``modes``
        recorded by the integrator when it has the right shape, else those each state implies
        (:meth:`start_modes`); int64, C-contiguous, shape ``(len(t), n_modes)``."""
        if modes is None or np.shape(modes) != (t.size, self.n_modes):
            modes = np.array([self.start_modes(yk, tk) for tk, yk in zip(t, y, strict=True)],
                             dtype=np.int64).reshape(t.size, self.n_modes)
        return np.ascontiguousarray(modes, dtype=np.int64)

    def start_modes(self, y: np.ndarray, t: float = 0.0) -> np.ndarray:
        """The element modes of state ``y`` at time ``t``
        (:func:`drivetrain.simulation._kernels.start_modes`)."""
        from drivetrain.simulation import _kernels

        modes = np.zeros(self.n_modes, dtype=np.int64)
        if self.n_modes:
            ip, fp = self.packed
            _kernels.start_modes(float(t), np.ascontiguousarray(y, dtype=float), ip, fp, modes)
        return modes

    def twists_from_torques(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z, e)``: the static twists and friction deflections that carry the spring torques
        ``tau`` at rest (no twist rate): ``z = tau / c``, shifted by ``sign(tau) lash / 2`` for
        backlash (zero torque: the middle of the gap), the inverse of the curve, the stuck
        clutch ``e = z``; a parallel friction branch unloaded (``e = 0``)."""
        tau = np.asarray(tau, dtype=float)
        z = tau / self.stiffness
        e = np.zeros(self.n_fric)
        nl = self._nonlinear
        for k in nl.lash:
            z[k] = z[k] + np.sign(tau[k]) * 0.5 * self.springs[k].lash
        for i, k in enumerate(nl.curve):
            lo, hi = nl.blocks["ch_ptr"][i:i + 2]
            z[k] = _curve_inverse(nl.blocks["ch_angle"][lo:hi], nl.blocks["ch_torque"][lo:hi],
                                  float(tau[k]))
        for j, k in enumerate(nl.friction):
            if self.springs[k].friction.series:  # type: ignore[union-attr]
                e[j] = z[k]
        return z, e

    def describe_state(self, index: int) -> str:
        """A readable name of state ``index``."""
        if index < 0:
            return "(no single state)"
        if index < self.m:
            return f"twist of spring {self.network.spring_names[index]} [rad]"
        if index < self.m + self.n:
            return f"speed of {self.network.dofs[index - self.m]} [rad/s]"
        if index == self.m + self.n:
            return "vehicle speed [m/s]"
        if index <= self.m + self.n + self.nu:
            wheel = self.wheel_nodes[index - self.m - self.n - 1]
            return f"tread deflection of the tire on {wheel} [m]"
        k = index - self.m - self.n - 1 - self.nu
        if k < self.n_fric:
            return f"deflection of friction element {self.friction_springs[k]} [rad]"
        return f"energy ledger {self.state_names[index]} [J]"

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
        nl = self._nonlinear
        sizes = {"m": self.m, "n": self.n, "nw": len(self.wheel_nodes),
                 "mass_diag": int(self.mass_diag), "has_vehicle": int(self.has_vehicle),
                 "nnz": int(self.csr.val.size), "nnz_w": int(wcsr.val.size),
                 "n_lash": len(nl.lash), "n_fric": len(nl.friction), "n_char": len(nl.curve),
                 "n_cap": int(nl.blocks["cap_t"].size),
                 "n_curve": int(nl.blocks["ch_angle"].size), "nu": self.nu,
                 "n_led": self.n_led,
                 "n_drv": len(self.driver.times) if self.driver is not None else 0,
                 "n_harm": len(self.driver.harmonics) if self.driver is not None else 0}
        tire = (dict(zip(TIRE_FIELDS, self.tire.b, strict=True)) if self.tire is not None
                else dict.fromkeys(TIRE_FIELDS, 0.0))
        vehicle = (self.vehicle.kernel_parameters() if self.vehicle is not None
                   else dict.fromkeys(VEHICLE_FIELDS, 0.0))
        fixed = {**tire, **vehicle, "radius": self.radius, "slip_speed_floor": self.floor,
                 "relaxation_length": self.relaxation[0],
                 "low_speed_damping": self.relaxation[1], "low_speed": self.relaxation[2],
                 "drive_period": self.driver.period if self.driver is not None else 0.0}
        drv = self.driver
        drive = {"drv_t": np.asarray(drv.times if drv else (), dtype=float),
                 "drv_v": np.asarray(drv.speeds if drv else (), dtype=float),
                 "drv_map": self.drive_map if drv else np.zeros(0),
                 "drv_h": np.asarray([(a * 2.0 * np.pi * f, 2.0 * np.pi * f, ph)
                                      for a, f, ph in (drv.harmonics if drv else ())],
                                     dtype=float)}
        blocks = {"g_ptr": self.csr.ptr, "g_idx": self.csr.idx, "gt_ptr": csc.ptr,
                  "gt_idx": csc.idx, "w_ptr": wcsr.ptr, "w_idx": wcsr.idx,
                  "g_val": self.csr.val, "gt_val": csc.val, "stiffness": self.stiffness,
                  "damping": self.damping, "minv": self.minv, "k_eng": self.k_eng,
                  "wheel_map": self.wheel_map, "w_val": wcsr.val, **nl.blocks, **drive}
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

    def rhs(self, t: float, y: np.ndarray, torque: Any,
            modes: np.ndarray | None = None) -> np.ndarray:
        """The compiled right-hand side ``f(t, y)`` for a table torque (tests, Jacobians), in
        the element ``modes`` (default: :meth:`start_modes` of ``y``)."""
        from drivetrain.simulation import _kernels

        tt, tv, period = torque.kernel_table()
        y = np.ascontiguousarray(y, dtype=float)
        modes = self.start_modes(y, t) if modes is None else np.asarray(modes, dtype=np.int64)
        # the dispatcher's __call__ is typed without the unpacked packed arguments
        return _kernels.rhs(float(t), y, *self.kernel_args(tt, tv, period),  # type: ignore[call-arg]
                            modes)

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
        nl = self._nonlinear
        if nl.any:
            stiff = np.where(nl.linear_mask, self.stiffness, 0.0)
        else:
            stiff = self.stiffness
        e = 0.5 * np.einsum("...i,ij,...j->...", w, self.M, w) + 0.5 * np.sum(
            stiff * z**2, axis=-1)
        if nl.any:
            e = e + self.nonlinear_strain_energy(y)
        if self.vehicle is not None:  # has_vehicle
            e = e + 0.5 * self.vehicle.equivalent_mass * y[..., self.m + self.n] ** 2
        return e

    def nonlinear_strain_energy(self, y: np.ndarray) -> np.ndarray:
        """Strain energy [J] of the non-linear springs: backlash ``c (|z| - b)^2 / 2`` outside
        the gap (the stored energy of the contact spring; the dashpot-only separation of
        ``ElastoBacklash2`` is counted as stored, see the docs), the integral of the curve,
        ``k_f e^2 / 2`` of every friction spring."""
        y = np.asarray(y, dtype=float)
        nl = self._nonlinear
        out = np.zeros(y.shape[:-1])
        for k in nl.lash:
            b = 0.5 * self.springs[k].lash
            over = np.maximum(np.abs(y[..., k]) - b, 0.0)
            out = out + 0.5 * self.stiffness[k] * over**2
        for i, k in enumerate(nl.curve):
            lo, hi = nl.blocks["ch_ptr"][i:i + 2]
            out = out + _curve_energy(nl.blocks["ch_angle"][lo:hi],
                                      nl.blocks["ch_torque"][lo:hi], y[..., k])
        o_e = self.m + self.n + 1 + self.nu
        for j, k in enumerate(nl.friction):
            kf = self.springs[k].stiffness if self.springs[k].friction.series else (  # type: ignore[union-attr]
                self.springs[k].friction.stiffness)  # type: ignore[union-attr]
            out = out + 0.5 * kf * y[..., o_e + j] ** 2
        return out

    def default_atol(self, torque_tol: float = 1e-3, speed_tol: float = 1e-6) -> np.ndarray:
        """Absolute tolerances: twists ``torque_tol / c_k`` [rad] (a spring torque to
        ``torque_tol`` N*m), speeds ``speed_tol`` [rad/s], vehicle speed ``speed_tol`` [m/s],
        friction deflections ``torque_tol / k_f`` (with a series damper at most
        ``speed_tol d_f / k_f``), the energy ledger not controlled (``inf``)."""
        kf = self._nonlinear.blocks["fr_k"]
        df = self._nonlinear.blocks["fr_d"]
        # a slipping element with a series damper moves its slider at ds/dt = dz/dt - (s T_k -
        # k_f e) / d_f: e to speed_tol d_f / k_f keeps that rate to speed_tol
        atol_e = np.where(df > 0.0, np.minimum(torque_tol / kf, speed_tol * df / kf),
                          torque_tol / kf)
        # the ledger is integrated, not error-controlled (its rates follow from the states)
        return np.concatenate([torque_tol / self.stiffness, np.full(self.n, speed_tol),
                               [speed_tol], np.full(self.nu, 1e-3 * speed_tol),
                               atol_e, np.full(self.n_led, np.inf)])

    def bounds(self, max_speed: float = 1e5, max_twist: float = 10.0) -> np.ndarray:
        """Divergence limits of ``|y|``: twists [rad], speeds [rad/s], vehicle speed [m/s]."""
        twist = np.full(self.m, max_twist)
        for k in self._nonlinear.friction:
            if self.springs[k].friction.series:  # type: ignore[union-attr]
                twist[k] = np.inf  # a slipping clutch: the twist grows, its law needs only e
        return np.concatenate([twist, np.full(self.n, max_speed), [max_speed],
                               np.full(self.nu, max_twist), np.full(self.n_fric, max_twist),
                               np.full(self.n_led, np.inf)])

    def __repr__(self) -> str:
        extra = f", tires on {', '.join(self.wheel_nodes)}" if self.wheel_nodes else ", rims fixed"
        return f"<DrivetrainModel {self.ny} states ({self.network!r}{extra})>"


def _curve_inverse(angle: np.ndarray | Sequence[float], torque: np.ndarray | Sequence[float],
                   tau: float) -> float:
    """The twist at which the piecewise-linear curve (extended with its end slopes) carries
    ``tau`` (the curve rises monotonically: checked when the model is built)."""
    a = np.asarray(angle, dtype=float)
    t = np.asarray(torque, dtype=float)
    if tau <= t[0]:
        return float(a[0] + (tau - t[0]) * (a[1] - a[0]) / (t[1] - t[0]))
    if tau >= t[-1]:
        return float(a[-1] + (tau - t[-1]) * (a[-1] - a[-2]) / (t[-1] - t[-2]))
    return float(np.interp(tau, t, a))


def _curve_energy(angle: np.ndarray | Sequence[float], torque: np.ndarray | Sequence[float],
                  z: np.ndarray) -> np.ndarray:
    """``int_0^z T_s(x) dx`` of the piecewise-linear curve extended with its end slopes (exact:
    the integral up to the segment's start point plus that of the segment's line)."""
    a = np.asarray(angle, dtype=float)
    t = np.asarray(torque, dtype=float)
    z = np.asarray(z, dtype=float)
    slope = np.diff(t) / np.diff(a)
    at_points = np.concatenate([[0.0], np.cumsum(0.5 * (t[1:] + t[:-1]) * np.diff(a))])

    def integral(x: np.ndarray) -> np.ndarray:  # from a[0] to x
        i = np.clip(np.searchsorted(a, x, side="right") - 1, 0, a.size - 2)
        d = x - a[i]
        return at_points[i] + t[i] * d + 0.5 * slope[i] * d * d

    return integral(z) - integral(np.zeros(()))


class _NonLinear:
    """The non-linear springs of a network and their kernel blocks
    (:data:`drivetrain.simulation._kernels.IP_BLOCKS`, ``FP_BLOCKS``)."""

    def __init__(self, network: Network) -> None:
        from drivetrain.simulation._kernels import LAW_CLUTCH, LAW_CURVE, LAW_LASH, LAW_LINEAR

        springs = network.springs
        m = len(springs)
        kind = np.full(m, LAW_LINEAR, dtype=np.int64)
        ref = np.full(m, -1, dtype=np.int64)
        self.lash: list[int] = []
        self.friction: list[int] = []
        self.curve: list[int] = []
        half: list[float] = []
        fr_k: list[float] = []
        fr_d: list[float] = []
        fr_ratio: list[float] = []
        fr_kappa: list[float] = []
        fr_dof: list[int] = []
        cap_ptr = [0]
        cap_t: list[float] = []
        cap_v: list[float] = []
        ch_ptr = [0]
        ch_fric: list[int] = []
        ch_a: list[float] = []
        ch_t: list[float] = []
        for k, s in enumerate(springs):
            if s.is_linear:
                continue
            if s.lash < 0.0 or not np.isfinite(s.lash):
                raise ParameterError("must be non-negative", key=f"{s.name}.lash", value=s.lash,
                                     expected="rad")
            if s.lash > 0.0 and (s.curve_angle or s.friction is not None):
                raise ParameterError("backlash combines only with a linear spring",
                                     key=f"{s.name}.lash", value=s.lash)
            fr = s.friction
            if fr is not None:
                j = len(self.friction)
                self.friction.append(k)
                if fr.series and s.curve_angle:
                    raise ParameterError("a series (clutch) friction element needs a linear "
                                         "spring", key=f"{s.name}.friction", value=fr)
                kf = s.stiffness if fr.series else fr.stiffness
                if not kf > 0.0:
                    raise ParameterError("a parallel friction branch needs a positive series "
                                         "stiffness", key=f"{s.name}.friction.stiffness",
                                         value=kf, expected="N*m/rad")
                times = np.asarray(fr.times, dtype=float)
                caps = np.asarray(fr.capacity, dtype=float)
                if (times.size != caps.size or times.size == 0 or np.any(np.diff(times) <= 0.0)
                        or np.any(caps < 0.0) or not np.all(np.isfinite(caps))):
                    raise ParameterError("the capacity table needs ascending times and as many "
                                         "non-negative capacities", key=f"{s.name}.capacity",
                                         value=(fr.times, fr.capacity), expected="s, N*m")
                if not fr.static_ratio >= 1.0:
                    raise ParameterError("must be at least 1", key=f"{s.name}.static_ratio",
                                         value=fr.static_ratio)
                fr_k.append(kf)
                fr_d.append(s.damping if fr.series else 0.0)
                fr_ratio.append(float(fr.static_ratio))
                dof, scale = 0, 0.0
                if fr.kappa != 0.0:
                    nmap = network.node_map(fr.speed_node)
                    nz = np.flatnonzero(nmap)
                    if nz.size != 1:
                        raise ParameterError("the friction speed node must move with one "
                                             "coordinate (an inertia node)",
                                             key=f"{s.name}.friction.speed_node",
                                             value=fr.speed_node)
                    dof, scale = int(nz[0]), float(nmap[nz[0]])
                fr_dof.append(dof)
                fr_kappa.append(float(fr.kappa) * scale * scale)
                cap_t.extend(times.tolist())
                cap_v.extend(caps.tolist())
                cap_ptr.append(len(cap_t))
                if fr.series:
                    kind[k] = LAW_CLUTCH
                    ref[k] = j
            if s.lash > 0.0:
                kind[k] = LAW_LASH
                ref[k] = len(self.lash)
                self.lash.append(k)
                half.append(0.5 * s.lash)
            if s.curve_angle or (fr is not None and not fr.series):
                # a parallel friction branch on a linear spring: the curve of that line
                a = np.asarray(s.curve_angle or (-1.0, 1.0), dtype=float)
                t = np.asarray(s.curve_torque or (-s.stiffness, s.stiffness), dtype=float)
                if a.size != t.size or a.size < 2 or np.any(np.diff(a) <= 0.0) or np.any(
                        np.diff(t) <= 0.0):
                    raise ParameterError("the torque-angle curve needs at least two points, "
                                         "angles and torques both ascending",
                                         key=f"{s.name}.curve", value=(s.curve_angle,
                                                                      s.curve_torque))
                kind[k] = LAW_CURVE
                ref[k] = len(self.curve)
                self.curve.append(k)
                ch_a.extend(a.tolist())
                ch_t.extend(t.tolist())
                ch_ptr.append(len(ch_a))
                ch_fric.append(self.friction.index(k) if fr is not None else -1)
        self.any = bool(self.lash or self.friction or self.curve)
        self.linear_mask = kind == LAW_LINEAR
        i64 = np.int64
        self.blocks = {
            "kind": kind, "ref": ref, "fr_spring": np.array(self.friction, dtype=i64),
            "cap_ptr": np.array(cap_ptr, dtype=i64), "ch_ptr": np.array(ch_ptr, dtype=i64),
            "ch_fric": np.array(ch_fric, dtype=i64), "lash_half": np.array(half, dtype=float),
            "fr_k": np.array(fr_k, dtype=float), "fr_d": np.array(fr_d, dtype=float),
            "fr_ratio": np.array(fr_ratio, dtype=float),
            "fr_kappa": np.array(fr_kappa, dtype=float),
            "fr_dof": np.array(fr_dof, dtype=i64),
            "cap_t": np.array(cap_t, dtype=float), "cap_v": np.array(cap_v, dtype=float),
            "ch_angle": np.array(ch_a, dtype=float), "ch_torque": np.array(ch_t, dtype=float)}
