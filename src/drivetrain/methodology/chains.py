"""The simplified chains of a vehicle, solved for batches of scaled variants.

Measures, trade-offs and Pareto fronts re-solve the exact eigenproblem (paper eq. (8)) for many
variations of a few parameter groups. The network of each gear is built once; a variant is its
stiffness and inertia vectors with the groups' members scaled, solved in a batch
(:func:`drivetrain.modal.eigh_generalized`, and the compiled
:func:`drivetrain.modal.modal_sweep` for large grids). This is the same eigenproblem as
``modal_analysis(vehicle.with_values(...), gear)``, without rebuilding the vehicle and its
network for every variant.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from drivetrain.methodology.groups import ParameterGroup
from drivetrain.modal import eigh_generalized, modal_sweep
from drivetrain.modal.energy import energy_fractions
from drivetrain.network import Network
from drivetrain.vehicles import Vehicle

__all__ = ["ChainSolution", "GearChains"]

_COMPILED_FROM = 2000
"""Batches at least this large go to the compiled kernel."""


@dataclass(frozen=True)
class ChainSolution:
    """Eigen-solution of a batch of variants of one gear's chain.

    ``frequency`` [Hz] (N, modes), ``shapes`` (N, dofs, modes) mass-normalised, ``mass`` the
    inertia matrices (N, dofs) diagonal or (N, dofs, dofs); with sensitivities ``phi``
    (N, springs, modes) and ``kappa`` (N, inertias, modes).
    """

    frequency: np.ndarray
    shapes: np.ndarray
    mass: np.ndarray
    phi: np.ndarray | None = None
    kappa: np.ndarray | None = None


class GearChains:
    """Simplified chains (paper §4.1) of ``vehicle`` in ``gears``, built once."""

    def __init__(self, vehicle: Vehicle, gears: Iterable[int]) -> None:
        self.vehicle = vehicle
        self.networks: dict[int, Network] = {int(g): vehicle.simplified(int(g)) for g in gears}

    def membership(self, gear: int,
                   groups: Sequence[ParameterGroup]) -> tuple[np.ndarray, np.ndarray]:
        """0/1 maps group -> springs ``(G, n_springs)`` and group -> inertias
        ``(G, n_inertias)`` of the gear's network (members not in the chain, e.g. rims, are
        ignored)."""
        network = self.networks[gear]
        springs, inertias = list(network.spring_names), list(network.inertia_names)
        s = np.zeros((len(groups), len(springs)))
        j = np.zeros((len(groups), len(inertias)))
        for g, group in enumerate(groups):
            for name in group.names:
                if name in springs:
                    s[g, springs.index(name)] = 1.0
                elif name in inertias:
                    j[g, inertias.index(name)] = 1.0
        return s, j

    def values(self, gear: int, groups: Sequence[ParameterGroup],
               log_factors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Stiffnesses ``(N, n_springs)`` and inertias ``(N, n_inertias)`` of the variants with
        group ``g`` scaled by ``exp(log_factors[:, g])``."""
        x = np.atleast_2d(np.asarray(log_factors, dtype=float))
        network = self.networks[gear]
        s_map, j_map = self.membership(gear, groups)
        return (network.stiffness[None, :] * np.exp(x @ s_map),
                network.inertia[None, :] * np.exp(x @ j_map))

    def solve(self, gear: int, groups: Sequence[ParameterGroup], log_factors: np.ndarray,
              *, sensitivities: bool = False) -> ChainSolution:
        """Exact eigen-solution of every variant (rows of ``log_factors``)."""
        network = self.networks[gear]
        c, j = self.values(gear, groups, log_factors)
        if len(c) >= _COMPILED_FROM:
            sweep = modal_sweep(network, c, j, sensitivities=sensitivities).dataset
            return ChainSolution(
                sweep["frequency"].values, sweep["shape"].values, sweep["mass"].values,
                sweep["phi"].values if sensitivities else None,
                sweep["kappa"].values if sensitivities else None)
        mass = network.mass_diagonal(j) if network.has_diagonal_mass else network.mass_matrix(j)
        omega2, shapes = eigh_generalized(network.stiffness_matrix(c), mass,
                                          network.rigid_body_modes)
        phi = kappa = None
        if sensitivities:
            phi, kappa = energy_fractions(network.twist_map, network.inertia_map, c, j, omega2,
                                          shapes)
        return ChainSolution(np.sqrt(omega2) / (2.0 * math.pi), shapes, mass, phi, kappa)
