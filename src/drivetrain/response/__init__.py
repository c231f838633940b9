"""Forced response: the steady oscillation amplitude of every shaft over engine speed, per order
and gear, and its exact sensitivities to every stiffness, inertia and damping parameter.

Examples
--------
>>> from drivetrain.vehicles import load_vehicle
>>> from drivetrain.response import forced_response
>>> res = forced_response(load_vehicle("reference-6cyl"), 5, orders=1.5, damping="zeta=0.05",
...                       rpm="800:1200:100", refine=False)
>>> res.to_dict()["rpm"]
[800.0, 900.0, 1000.0, 1100.0, 1200.0]
"""

from drivetrain.response.api import DEFAULT_RPM, forced_response, order_cut
from drivetrain.response.damping import (
    DampingModel,
    modal_damping_derivative,
    modal_damping_matrix,
    parse_damping,
)
from drivetrain.response.excitation import (
    EngineExcitation,
    Excitation,
    FlatExcitation,
    TableExcitation,
    order_coefficients,
    parse_excitation,
)
from drivetrain.response.result import ForcedResponse
from drivetrain.response.statespace import LinearModel, linear_model, state_space
from drivetrain.response.system import (
    ChainSystem,
    StateSpaceSystem,
    chain_system,
    linearised_system,
)

__all__ = [
    "DEFAULT_RPM", "ChainSystem", "DampingModel", "EngineExcitation", "Excitation",
    "FlatExcitation", "ForcedResponse", "LinearModel", "StateSpaceSystem", "TableExcitation",
    "chain_system", "forced_response", "linear_model", "linearised_system",
    "modal_damping_derivative", "modal_damping_matrix", "order_coefficients", "order_cut",
    "parse_damping",
    "parse_excitation", "state_space",
]
