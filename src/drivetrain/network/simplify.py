"""The simplification of paper §4.1, as an operation on a network.

"The crank drive is simplified as part of the crankshaft inertia. [...] the error caused by
attaching the vehicle mass to the inertial frame is small. Furthermore, the tires are neglected and
the rims are also fixed to the inertial frame. [...] damping effects are neglected for the
sensitivity analysis."

The full network carries no tires and no vehicle mass (they are non-linear elements of the time
simulation, attached to the rim nodes), so the simplification is: fix the rim nodes, drop the
dampers. The result is the undamped linear chain ``M x'' + C x = 0`` of paper eq. (8).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

from drivetrain.network.elements import Ground, Inertia, Spring
from drivetrain.network.network import Network, NetworkError

__all__ = ["simplify"]


def simplify(network: Network, fixed_nodes: Sequence[str]) -> Network:
    """Fix ``fixed_nodes`` (the rims) to the inertial frame and remove all damping.

    Parameters
    ----------
    network
        The full torsional network (rims free).
    fixed_nodes
        Nodes in road contact: the rims of the driven wheels.

    Returns
    -------
    Network
        The linear chain of paper eq. (8)-(10); inertias on the fixed nodes are dropped.
    """
    # one construction (equal to network.grounded(fixed_nodes).without_damping())
    fixed = set(fixed_nodes)
    unknown = fixed - set(network.nodes)
    if unknown:
        raise NetworkError(f"unknown node '{sorted(unknown)[0]}'")
    elements = []
    for element in network.elements:
        if isinstance(element, Inertia) and element.node in fixed:
            continue
        if isinstance(element, Spring) and element.damping != 0.0:
            element = replace(element, damping=0.0)
        elements.append(element)
    return Network([*elements, *(Ground(n) for n in fixed_nodes)])
