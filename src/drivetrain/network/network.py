"""The torsional network: the single source of truth for the mechanics.

From a list of elements (:mod:`drivetrain.network.elements`) the network derives, once, the
kinematics of the rigid constraints (gears, differentials, ground):

.. math::  \\varphi_\\text{nodes} = K\\, q ,

with ``q`` the generalised coordinates (the angles of the inertia nodes that remain free), and from
it everything the linear and the non-linear analyses need:

* the twist of every spring as a linear map of the coordinates, ``twist_k = g_k^T q`` with
  ``g_k = K[a_k] - K[b_k]``;
* the stiffness matrix :math:`C = \\sum_k c_k g_k g_k^T` (paper eq. (9) for the paper's chain),
  the damping matrix :math:`D = \\sum_k d_k g_k g_k^T`;
* the inertia matrix :math:`M = \\sum_l j_l h_l h_l^T` with ``h_l = K[node_l]``; it is
  ``diag(j)`` (paper eq. (10)) when every inertia sits on its own coordinate;
* the generalised force of a torque applied at any node (``K[node]``), and the torque of every
  spring from ``q`` and ``dq/dt``.

The constraint kinematics is solved by propagation: every constraint with one unknown node fixes
that node; a constraint whose nodes are all known but not satisfied identically (e.g. an ideal gear
between two inertias) eliminates one coordinate (its inertia is then referred through the gear).
Coefficients are products of the given ratios, so the paper's matrices come out exactly.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from drivetrain.errors import DrivetrainError
from drivetrain.network.elements import (
    GROUND,
    Differential,
    Element,
    Gear,
    Ground,
    Inertia,
    Spring,
)

__all__ = ["Network", "NetworkError", "exact_rank"]


_KINEMATICS: dict[tuple, tuple[tuple[str, ...], np.ndarray]] = {}
"""Solved constraint kinematics by topology and ratios (a small memo, cleared when full)."""
_RANKS: dict[tuple, int] = {}
"""Exact ranks of twist maps by their bytes."""


def exact_rank(matrix: np.ndarray) -> int:
    """Rank of a float matrix in exact arithmetic (each entry is the fraction it represents).

    Gaussian elimination over :class:`fractions.Fraction`, so no tolerance decides what is zero.
    Meant for the small, sparse twist maps of a drivetrain (tens of rows).
    """
    from fractions import Fraction

    rows = [{j: Fraction(float(x)) for j, x in enumerate(row) if x != 0.0} for row in matrix]
    rows = [r for r in rows if r]
    rank = 0
    n_cols = matrix.shape[1] if matrix.ndim == 2 else 0
    for col in range(n_cols):
        pivot = next((i for i in range(rank, len(rows)) if col in rows[i]), None)
        if pivot is None:
            continue
        rows[rank], rows[pivot] = rows[pivot], rows[rank]
        head = rows[rank]
        for i in range(rank + 1, len(rows)):
            factor = rows[i].get(col)
            if factor is None:
                continue
            factor = factor / head[col]
            row = rows[i]
            for j, value in head.items():
                updated = row.get(j, 0) - factor * value
                if updated:
                    row[j] = updated
                else:
                    row.pop(j, None)
        rank += 1
    return rank


class NetworkError(DrivetrainError, ValueError):
    """The elements do not form a valid network (duplicate names, undetermined massless nodes,
    unknown nodes, inconsistent constraints)."""


@dataclass(frozen=True)
class _Constraint:
    """A homogeneous linear relation ``sum(coefficients * phi[nodes]) = 0`` of a rigid element."""

    element: str
    nodes: tuple[str, ...]
    coefficients: tuple[float, ...]


def _constraints_of(element: Element) -> list[_Constraint]:
    if isinstance(element, Gear):
        if element.housing and element.housing != GROUND:
            # phi_in - phi_h = ratio (phi_out - phi_h): phi_in - ratio phi_out + (ratio - 1) phi_h
            return [_Constraint(element.name, (element.input, element.output, element.housing),
                                (1.0, -element.ratio, element.ratio - 1.0))]
        # phi_input - ratio * phi_output = 0
        return [_Constraint(element.name, (element.input, element.output), (1.0, -element.ratio))]
    if isinstance(element, Differential):
        # 2 phi_carrier - phi_left - phi_right = 0, paper eq. (7)
        return [
            _Constraint(
                element.name, (element.carrier, element.left, element.right), (2.0, -1.0, -1.0)
            )
        ]
    return []


class Network:
    """A torsional network of inertias, springs-dampers, gears, differentials and ground.

    Parameters
    ----------
    elements
        The elements; names must be unique. Nodes are created by naming them. The node
        ``"ground"`` is fixed.
    driven
        Fixed nodes whose motion a simulation imposes (a rig's driver,
        :class:`drivetrain.simulation.driver.PrescribedMotion`): a spring between them and
        other fixed nodes is allowed (its twist is the imposed motion).

    Attributes
    ----------
    inertias, springs, gears, differentials, grounds
        The elements of each kind, in the given order.
    dofs
        Names of the nodes whose angles are the generalised coordinates ``q``, in the order of the
        inertias that define them.
    kinematics
        ``K``, shape ``(n_nodes, n_dofs)``: node angles as linear maps of ``q``.

    Examples
    --------
    Two inertias on a spring, one of them on a second spring to ground:

    >>> from drivetrain.network import Inertia, Spring, Network
    >>> net = Network([Inertia("j1", 2.0), Inertia("j2", 1.0),
    ...                Spring("c1", "j1", "j2", 100.0), Spring("c2", "j2", "ground", 50.0)])
    >>> net.stiffness_matrix()
    array([[ 100., -100.],
           [-100.,  150.]])
    """

    def __init__(self, elements: Iterable[Element], *, driven: Iterable[str] = ()) -> None:
        self.elements: tuple[Element, ...] = tuple(elements)
        self.driven = tuple(driven)
        self._check_names()
        self.inertias = tuple(e for e in self.elements if isinstance(e, Inertia))
        self.springs = tuple(e for e in self.elements if isinstance(e, Spring))
        self.gears = tuple(e for e in self.elements if isinstance(e, Gear))
        self.differentials = tuple(e for e in self.elements if isinstance(e, Differential))
        self.grounds = tuple(e for e in self.elements if isinstance(e, Ground))
        self._check_values()
        self.nodes: tuple[str, ...] = self._collect_nodes()
        self._node_index = {node: i for i, node in enumerate(self.nodes)}
        self.dofs, self.kinematics = self._solve_kinematics()
        self._check_springs_connected()

    # -- construction ---------------------------------------------------------------------------
    def _check_names(self) -> None:
        seen: set[str] = set()
        for element in self.elements:
            if isinstance(element, Ground):
                continue
            if not element.name:
                raise NetworkError(f"an element has no name: {element!r}")
            if element.name in seen:
                raise NetworkError(f"element name '{element.name}' is used twice")
            seen.add(element.name)

    def _check_values(self) -> None:
        for inertia in self.inertias:
            if not math.isfinite(inertia.inertia) or inertia.inertia <= 0.0:
                raise NetworkError(
                    f"inertia '{inertia.name}' = {float(inertia.inertia)!r} kg*m^2 must be "
                    "positive"
                )
        for spring in self.springs:
            if not math.isfinite(spring.stiffness) or spring.stiffness <= 0.0:
                raise NetworkError(
                    f"spring '{spring.name}' stiffness = {float(spring.stiffness)!r} N*m/rad "
                    "must be positive"
                )
            if not math.isfinite(spring.damping) or spring.damping < 0.0:
                raise NetworkError(
                    f"spring '{spring.name}' damping = {float(spring.damping)!r} N*m*s/rad "
                    "must not be negative"
                )
            if spring.a == spring.b:
                raise NetworkError(f"spring '{spring.name}' connects node '{spring.a}' to itself")
        for gear in self.gears:
            if not math.isfinite(gear.ratio) or gear.ratio == 0.0:
                raise NetworkError(
                    f"gear '{gear.name}' ratio = {float(gear.ratio)!r} must be non-zero")
            if gear.housing in (gear.input, gear.output):
                raise NetworkError(
                    f"gear '{gear.name}' is housed in its own shaft node '{gear.housing}'")

    def _collect_nodes(self) -> tuple[str, ...]:
        nodes: dict[str, None] = {GROUND: None}
        for element in self.elements:
            if isinstance(element, Inertia):
                nodes[element.node] = None
            elif isinstance(element, Spring):
                nodes[element.a] = None
                nodes[element.b] = None
            elif isinstance(element, Gear):
                nodes[element.input] = None
                nodes[element.output] = None
                if element.housing:
                    nodes[element.housing] = None
            elif isinstance(element, Differential):
                nodes[element.carrier] = None
                nodes[element.left] = None
                nodes[element.right] = None
            elif isinstance(element, Ground):
                nodes[element.node] = None
        return tuple(nodes)

    def _solve_kinematics(self) -> tuple[tuple[str, ...], np.ndarray]:
        # The kinematics depend on the topology and the ratios only: variants that change
        # stiffnesses or inertias share it (read-only).
        key = (self.nodes, tuple(i.node for i in self.inertias),
               tuple(g.node for g in self.grounds),
               tuple((e.input, e.output, e.ratio, e.housing) for e in self.gears),
               tuple((e.carrier, e.left, e.right) for e in self.differentials),
               tuple(type(e).__name__ for e in self.elements if isinstance(e, Gear | Differential)))
        cached = _KINEMATICS.get(key)
        if cached is not None:
            return cached
        dofs, kinematics = self._propagate_constraints()
        kinematics.flags.writeable = False
        if len(_KINEMATICS) >= 256:
            _KINEMATICS.clear()
        _KINEMATICS[key] = (dofs, kinematics)
        return dofs, kinematics

    def _propagate_constraints(self) -> tuple[tuple[str, ...], np.ndarray]:
        grounded = {GROUND} | {g.node for g in self.grounds}
        candidates: list[str] = []
        for inertia in self.inertias:
            if inertia.node not in grounded and inertia.node not in candidates:
                candidates.append(inertia.node)
        n_cand = len(candidates)
        expr: dict[str, np.ndarray] = {node: np.zeros(n_cand) for node in grounded}
        for i, node in enumerate(candidates):
            expr[node] = np.eye(n_cand)[i]
        eliminated: list[int] = []
        pending = [c for e in self.elements for c in _constraints_of(e)]
        progress = True
        while pending and progress:
            progress = False
            for constraint in list(pending):
                unknown = [n for n in constraint.nodes if n not in expr]
                if len(unknown) > 1:
                    continue
                pending.remove(constraint)
                progress = True
                if len(unknown) == 1:
                    target = unknown[0]
                    total = np.zeros(n_cand)
                    a_target = 0.0
                    for node, coef in zip(constraint.nodes, constraint.coefficients, strict=True):
                        if node == target:
                            a_target += coef
                        else:
                            total = total + coef * expr[node]
                    expr[target] = -total / a_target
                    continue
                residual = np.zeros(n_cand)
                for node, coef in zip(constraint.nodes, constraint.coefficients, strict=True):
                    residual = residual + coef * expr[node]
                scale = max(abs(c) for c in constraint.coefficients)
                if np.max(np.abs(residual), initial=0.0) <= 1e-12 * scale:
                    continue
                # All nodes known: the constraint ties coordinates together. Eliminate the last
                # coordinate it involves, q_k = -(sum_{i != k} r_i q_i) / r_k.
                k = int(np.flatnonzero(np.abs(residual) > 1e-12 * scale)[-1])
                substitution = -residual / residual[k]
                substitution[k] = 0.0
                for node in expr:
                    expr[node] = expr[node] + expr[node][k] * substitution
                    expr[node][k] = 0.0
                eliminated.append(k)
        if pending:
            nodes = sorted({n for c in pending for n in c.nodes if n not in expr})
            raise NetworkError(
                "massless node(s) "
                + ", ".join(f"'{n}' ({self._users(n)})" for n in nodes)
                + " not determined by the gears and differentials: give one of them an inertia "
                "or connect it rigidly to a node that has one"
            )
        undetermined = [n for n in self.nodes if n not in expr]
        if undetermined:
            raise NetworkError(
                "; ".join(f"{self._users(n)} node '{n}', which is no inertia and is not fixed "
                          "by a gear, differential or ground (an unknown node? a node between "
                          "springs needs an inertia)" for n in undetermined)
                + f"; nodes with an inertia: {', '.join(self.inertia_nodes)}"
            )
        keep = [i for i in range(n_cand) if i not in eliminated]
        kinematics = np.array([expr[node][keep] for node in self.nodes]).reshape(
            len(self.nodes), len(keep)
        )
        return tuple(candidates[i] for i in keep), kinematics

    @property
    def inertia_nodes(self) -> tuple[str, ...]:
        """Nodes that carry an inertia, in the order of :attr:`inertias`."""
        return tuple(dict.fromkeys(i.node for i in self.inertias))

    def _users(self, node: str) -> str:
        """``"spring 'c4' joins"``: the elements that name ``node``, for error messages."""
        users = []
        for element in self.elements:
            if isinstance(element, Spring) and node in (element.a, element.b):
                users.append(f"spring '{element.name}'")
            elif isinstance(element, Gear) and node in (element.input, element.output):
                users.append(f"gear '{element.name}'")
            elif isinstance(element, Gear) and node == element.housing:
                users.append(f"the housing of gear '{element.name}'")
            elif isinstance(element, Differential) and node in (
                    element.carrier, element.left, element.right):
                users.append(f"differential '{element.name}'")
        if not users:
            return "no element uses"
        verb = "joins" if len(users) == 1 else "join"
        return f"{' and '.join(users)} {verb}"

    def _check_springs_connected(self) -> None:
        if not self.springs:
            return
        idle = [k for k in np.flatnonzero(~self.twist_map.any(axis=1))
                if not {self.springs[int(k)].a, self.springs[int(k)].b} & set(self.driven)]
        if len(idle):
            spring = self.springs[int(idle[0])]
            raise NetworkError(
                f"spring '{spring.name}' has no twist: both ends are fixed or rigidly tied")

    # -- kinematics -----------------------------------------------------------------------------
    @property
    def n_dofs(self) -> int:
        """Number of generalised coordinates."""
        return len(self.dofs)

    def node_map(self, node: str) -> np.ndarray:
        """Row of ``K``: the angle of ``node`` as a linear map of ``q``; the generalised force
        of a unit torque applied at ``node`` (virtual work)."""
        try:
            return self.kinematics[self._node_index[node]].copy()
        except KeyError:
            known = ", ".join(self.nodes)
            raise NetworkError(f"unknown node '{node}'; nodes are {known}") from None

    @cached_property
    def rigid_body_modes(self) -> int:
        """Number of rigid-body modes (``w = 0``), from the topology alone.

        ``C = G^T diag(c) G`` with every ``c_k > 0`` has the null space of the twist map ``G``,
        so the count is ``n_dofs - rank(G)``, whatever the stiffness and inertia values. ``G``
        holds exact products of the gear ratios (``0, +-1`` for plain springs), and its rank is
        computed exactly, by Gaussian elimination over the rationals (every float is a
        fraction). For springs and grounds alone it is the number of connected groups of
        inertias that no spring path ties to ground. Nothing here looks at eigenvalues, so an
        elastic mode, however low, is never mistaken for a rigid-body mode.
        """
        g = self.twist_map
        key = (g.shape, g.tobytes())
        rank = _RANKS.get(key)
        if rank is None:
            rank = exact_rank(g)
            if len(_RANKS) >= 256:
                _RANKS.clear()
            _RANKS[key] = rank
        return self.n_dofs - rank

    def floating_inertias(self, anchor: str) -> tuple[str, ...]:
        """Inertias that no chain of springs, gears and differentials joins to node ``anchor``.

        Ground does not join anything (two islands both sprung to ground are still apart).
        The test is a graph search over the elements, no numbers are involved.
        """
        neighbours: dict[str, set[str]] = {node: set() for node in self.nodes}
        for element in self.elements:
            if isinstance(element, Spring):
                group: tuple[str, ...] = (element.a, element.b)
            elif isinstance(element, Gear):
                group = (element.input, element.output, *((element.housing,) if
                                                          element.housing else ()))
            elif isinstance(element, Differential):
                group = (element.carrier, element.left, element.right)
            else:
                continue
            members = [n for n in group if n != GROUND]
            for n in members:
                neighbours[n].update(m for m in members if m != n)
        if anchor not in neighbours:
            raise NetworkError(f"unknown node '{anchor}'")
        seen = {anchor}
        stack = [anchor]
        while stack:
            for nxt in neighbours[stack.pop()]:
                if nxt not in seen:
                    seen.add(nxt)
                    stack.append(nxt)
        return tuple(i.name for i in self.inertias if i.node not in seen)

    @cached_property
    def twist_map(self) -> np.ndarray:
        """``G``, shape ``(n_springs, n_dofs)``: ``twist = G @ q`` (row ``k`` is ``g_k``)."""
        rows = [self.node_map(s.a) - self.node_map(s.b) for s in self.springs]
        return np.array(rows).reshape(len(self.springs), self.n_dofs)

    @cached_property
    def inertia_map(self) -> np.ndarray:
        """``H``, shape ``(n_inertias, n_dofs)``: the speed of inertia ``l`` is ``H[l] @ dq``."""
        rows = [self.node_map(i.node) for i in self.inertias]
        return np.array(rows).reshape(len(self.inertias), self.n_dofs)

    @cached_property
    def has_diagonal_mass(self) -> bool:
        """True if every inertia moves with a single coordinate, so that ``M`` is diagonal."""
        return bool(np.all(np.count_nonzero(self.inertia_map, axis=1) <= 1))

    # -- parameters -----------------------------------------------------------------------------
    @property
    def stiffness(self) -> np.ndarray:
        """Spring stiffnesses ``c_k`` [N*m/rad], in the order of :attr:`springs`."""
        return np.array([s.stiffness for s in self.springs])

    @property
    def damping(self) -> np.ndarray:
        """Spring damping coefficients ``d_k`` [N*m*s/rad]."""
        return np.array([s.damping for s in self.springs])

    @property
    def inertia(self) -> np.ndarray:
        """Inertias ``j_l`` [kg*m^2], in the order of :attr:`inertias`."""
        return np.array([i.inertia for i in self.inertias])

    @property
    def spring_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.springs)

    @property
    def inertia_names(self) -> tuple[str, ...]:
        return tuple(i.name for i in self.inertias)

    # -- matrices -------------------------------------------------------------------------------
    @cached_property
    def spring_outer(self) -> np.ndarray:
        """``g_k g_k^T`` for every spring, shape ``(n_springs, n, n)``: ``C = sum_k c_k P_k``."""
        g = self.twist_map
        return np.einsum("ki,kj->kij", g, g)

    @cached_property
    def inertia_outer(self) -> np.ndarray:
        """``h_l h_l^T`` for every inertia, shape ``(n_inertias, n, n)``."""
        h = self.inertia_map
        return np.einsum("li,lj->lij", h, h)

    def stiffness_matrix(self, stiffness: np.ndarray | None = None) -> np.ndarray:
        """``C = sum_k c_k g_k g_k^T`` (paper eq. (9)).

        Parameters
        ----------
        stiffness
            Stiffnesses, shape ``(n_springs,)`` or ``(..., n_springs)`` for a batch of variants;
            default: the network's own.

        Returns
        -------
        numpy.ndarray
            Shape ``(..., n_dofs, n_dofs)``.
        """
        c = self.stiffness if stiffness is None else np.asarray(stiffness, dtype=float)
        return np.tensordot(c, self.spring_outer, axes=(-1, 0))

    def damping_matrix(self, damping: np.ndarray | None = None) -> np.ndarray:
        """``D = sum_k d_k g_k g_k^T``, shape ``(..., n_dofs, n_dofs)``."""
        d = self.damping if damping is None else np.asarray(damping, dtype=float)
        return np.tensordot(d, self.spring_outer, axes=(-1, 0))

    def mass_matrix(self, inertia: np.ndarray | None = None) -> np.ndarray:
        """``M = sum_l j_l h_l h_l^T`` (paper eq. (10): ``diag(j)`` for the paper's chain).

        Parameters
        ----------
        inertia
            Inertias, shape ``(n_inertias,)`` or ``(..., n_inertias)``; default: the network's own.
        """
        j = self.inertia if inertia is None else np.asarray(inertia, dtype=float)
        return np.tensordot(j, self.inertia_outer, axes=(-1, 0))

    def mass_diagonal(self, inertia: np.ndarray | None = None) -> np.ndarray:
        """Diagonal of ``M`` for a network with :attr:`has_diagonal_mass`, shape ``(..., n)``."""
        if not self.has_diagonal_mass:
            raise NetworkError("the mass matrix of this network is not diagonal")
        j = self.inertia if inertia is None else np.asarray(inertia, dtype=float)
        return j @ self.inertia_map**2

    # -- torques --------------------------------------------------------------------------------
    def spring_torques(self, q: np.ndarray, dq: np.ndarray | None = None) -> np.ndarray:
        """Torque of every spring-damper, ``tau_k = c_k g_k^T q + d_k g_k^T dq`` [N*m].

        ``q`` and ``dq`` may carry leading batch/time axes: shape ``(..., n_dofs)``.
        """
        tau = (np.asarray(q) @ self.twist_map.T) * self.stiffness
        if dq is not None:
            tau = tau + (np.asarray(dq) @ self.twist_map.T) * self.damping
        return tau

    def node_angles(self, q: np.ndarray) -> np.ndarray:
        """Angles of all nodes, shape ``(..., n_nodes)``."""
        return np.asarray(q) @ self.kinematics.T

    # -- derived networks -----------------------------------------------------------------------
    def with_values(self, values: Mapping[str, float]) -> Network:
        """A copy with new values: inertia, stiffness or gear ratio, keyed by element name.

        A spring's damping is addressed as ``"<spring>.damping"``.
        """
        remaining = dict(values)
        new: list[Element] = []
        for element in self.elements:
            if isinstance(element, Ground):
                new.append(element)
                continue
            if isinstance(element, Inertia) and element.name in remaining:
                element = replace(element, inertia=float(remaining.pop(element.name)))
            elif isinstance(element, Spring):
                if element.name in remaining:
                    element = replace(element, stiffness=float(remaining.pop(element.name)))
                if f"{element.name}.damping" in remaining:
                    damping = float(remaining.pop(f"{element.name}.damping"))
                    element = replace(element, damping=damping)
            elif isinstance(element, Gear) and element.name in remaining:
                element = replace(element, ratio=float(remaining.pop(element.name)))
            new.append(element)
        if remaining:
            raise NetworkError(f"no such element value: {', '.join(sorted(remaining))}")
        return Network(new)

    def grounded(self, nodes: Sequence[str]) -> Network:
        """A copy with ``nodes`` fixed to the inertial frame; inertias on them are dropped."""
        for node in nodes:
            if node not in self._node_index:
                raise NetworkError(f"unknown node '{node}'")
        fixed = set(nodes)
        kept = [e for e in self.elements if not (isinstance(e, Inertia) and e.node in fixed)]
        return Network([*kept, *(Ground(n) for n in nodes)], driven=self.driven)

    def without_damping(self) -> Network:
        """A copy with every damper removed (paper §4.1: damping neglected)."""
        return Network(
            [replace(e, damping=0.0) if isinstance(e, Spring) else e for e in self.elements]
        )

    def element(self, name: str) -> Element:
        """The element called ``name``."""
        for element in self.elements:
            if not isinstance(element, Ground) and element.name == name:
                return element
        raise NetworkError(f"no element '{name}'")

    def __repr__(self) -> str:
        return (
            f"<Network: {self.n_dofs} dofs ({', '.join(self.dofs)}), "
            f"{len(self.springs)} springs, {len(self.gears)} gears, "
            f"{len(self.differentials)} differentials>"
        )
