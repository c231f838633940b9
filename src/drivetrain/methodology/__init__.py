"""The methodology of paper §4.3-4.4 as a tool: use cases, sensitivities side by side, palliation
measures (levers and pairs), how much to change, Pareto fronts and Campbell diagrams.

The public names are imported on first access (PEP 562), so that ``import
drivetrain.methodology.groups`` (a sweep worker) does not load the Campbell diagram's xarray or
the measures' scipy.optimize. Two public functions share their submodule's name (``campbell``,
``variants``); the package keeps the function under that name even after the submodule is
imported (the import system binds a loaded submodule to its package: :class:`_Package`).
"""

from __future__ import annotations

import sys
import types
from typing import TYPE_CHECKING, Any

from drivetrain._exports import lazy_exports

if TYPE_CHECKING:
    from drivetrain.methodology.campbell import (
        CampbellResult,
        ConstantChain,
        SpeedModel,
        campbell,
        engine_orders,
        order_name,
    )
    from drivetrain.methodology.groups import ParameterGroup, make_groups, scaled_vehicle
    from drivetrain.methodology.measures import (
        Measure,
        MeasureRanking,
        balanced_step,
        gain_matrix,
        rank_measures,
    )
    from drivetrain.methodology.pareto import ParetoFront, non_dominated, pareto_front
    from drivetrain.methodology.sensitivities import UseCaseSensitivities, use_case_sensitivities
    from drivetrain.methodology.tradeoff import TradeOff, best_tradeoff, variation_for_targets
    from drivetrain.methodology.use_cases import (
        ResolvedUseCase,
        default_use_cases,
        parse_use_case,
        resolve_use_cases,
        select_use_cases,
    )
    from drivetrain.methodology.variants import parse_named_modification, variants

# public name -> submodule that defines it
_SOURCE = {
    "CampbellResult": "campbell", "ConstantChain": "campbell", "SpeedModel": "campbell",
    "campbell": "campbell", "engine_orders": "campbell", "order_name": "campbell",
    "ParameterGroup": "groups", "make_groups": "groups", "scaled_vehicle": "groups",
    "Measure": "measures", "MeasureRanking": "measures", "balanced_step": "measures",
    "gain_matrix": "measures", "rank_measures": "measures",
    "ParetoFront": "pareto", "non_dominated": "pareto", "pareto_front": "pareto",
    "UseCaseSensitivities": "sensitivities", "use_case_sensitivities": "sensitivities",
    "TradeOff": "tradeoff", "best_tradeoff": "tradeoff", "variation_for_targets": "tradeoff",
    "ResolvedUseCase": "use_cases", "default_use_cases": "use_cases",
    "parse_use_case": "use_cases", "resolve_use_cases": "use_cases",
    "select_use_cases": "use_cases",
    "parse_named_modification": "variants", "variants": "variants",
}
# public functions named like their submodule
_SHADOWED = frozenset(name for name, module in _SOURCE.items() if name == module)

__getattr__, __dir__, __all__ = lazy_exports(__name__, _SOURCE)


class _Package(types.ModuleType):
    """This package's module type: binding submodule ``campbell`` (or ``variants``) to the
    package, as the import system does after loading it, binds the function of that name."""

    def __setattr__(self, name: str, value: Any) -> None:
        if (name in _SHADOWED and isinstance(value, types.ModuleType)
                and value.__name__ == f"{__name__}.{name}"):
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
