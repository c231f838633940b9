"""The public names of a package, each declared once: ``name -> submodule``, imported on first use.

Every package of ``drivetrain`` re-exports the public names of its submodules, most of them
lazily (PEP 562), so that ``import drivetrain.x`` stays light (no xarray, scipy.optimize or
matplotlib before they are needed). :func:`lazy_exports` builds the three hooks of such a package
from one table: ``__getattr__`` (imports the submodule on first access and caches the value in
the package), ``__dir__`` and ``__all__``. ``tests/docs/test_public_surface.py`` checks that every
name resolves, that the static imports under ``TYPE_CHECKING`` (for type checkers and editors)
name exactly the table, and that every public module has a page in the API reference.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, sources: Mapping[str, str]) -> tuple[
        Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` of ``package`` from its table of public names.

    Parameters
    ----------
    package
        The package's ``__name__``.
    sources
        Public name -> the module that defines it: a submodule relative to the package
        (``"solvers"``) or an absolute module path (``"drivetrain.results"``).

    Returns
    -------
    tuple
        The module-level ``__getattr__(name)``, ``__dir__()`` and the sorted ``__all__``.

    Examples
    --------
    >>> getattr_, dir_, all_ = lazy_exports("drivetrain.simulation", {"TipIn": "manoeuvres"})
    >>> all_, getattr_("TipIn").__name__
    (['TipIn'], 'TipIn')
    """
    table = dict(sources)

    def __getattr__(name: str) -> Any:
        where = table.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        target = where if where.startswith("drivetrain") else f"{package}.{where}"
        value = getattr(importlib.import_module(target), name)
        sys.modules[package].__dict__[name] = value  # later lookups skip this hook
        return value

    def __dir__() -> list[str]:
        return sorted(set(sys.modules[package].__dict__) | set(table))

    return __getattr__, __dir__, sorted(table)
