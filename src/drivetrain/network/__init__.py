"""The torsional network: elements, assembly of M, C, D, twist maps, simplification."""

from drivetrain.network.elements import (
    GROUND,
    Differential,
    Friction,
    Gear,
    Ground,
    Inertia,
    Spring,
)
from drivetrain.network.network import Network, NetworkError

__all__ = [
    "GROUND",
    "Differential",
    "Friction",
    "Gear",
    "Ground",
    "Inertia",
    "Network",
    "NetworkError",
    "Spring",
]
