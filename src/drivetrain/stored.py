"""The types a result file may contain: an explicit registry, filled where the types are defined.

A result file is data. :func:`drivetrain.load_result` decodes a tagged JSON object
(``{"__dataclass__": "drivetrain.network.elements:Spring", "fields": {...}}``) only if its tag is
the name of a type registered here with :func:`stored_type`, and then calls nothing but that
registered class with the decoded fields: it never imports a module the file names, never walks
an attribute path, never calls anything else. Result classes (subclasses of
:class:`drivetrain.results.DatasetResult`) register themselves in :mod:`drivetrain.results` the
same way.

Registration happens when the defining module is imported. So that a file can be read in a fresh
process, :data:`MODULES` lists, statically, the package's own modules that register types or result
classes; a tag of one of these modules imports that module (the package's code, chosen from this
list) before the name is looked up. A tag of any other module is unknown.

This module imports nothing heavy: every module that defines a stored type imports it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

__all__ = ["MODULES", "StoredType", "lookup", "registered", "stored_type", "type_name"]

T = TypeVar("T", bound=type)

MODULES: dict[str, str] = {m: m for m in (
    # the modules of the package that register stored types or result classes (checked by
    # tests/results/test_result_file_security.py against what importing the package registers)
    "drivetrain.analysis.comparison",
    "drivetrain.analysis.orders",
    "drivetrain.analysis.identification",
    "drivetrain.chassis.longitudinal",
    "drivetrain.engine.combustion",
    "drivetrain.engine.crank_drive",
    "drivetrain.engine.friction",
    "drivetrain.engine.gas",
    "drivetrain.engine.model",
    "drivetrain.engine.parameters",
    "drivetrain.engine.result",
    "drivetrain.engine.throttle",
    "drivetrain.engine.turbocharger",
    "drivetrain.engine.valves",
    "drivetrain.methodology.campbell",
    "drivetrain.methodology.groups",
    "drivetrain.methodology.measures",
    "drivetrain.methodology.pareto",
    "drivetrain.methodology.sensitivities",
    "drivetrain.methodology.tradeoff",
    "drivetrain.methodology.use_cases",
    "drivetrain.methodology.verification",
    "drivetrain.modal.analysis",
    "drivetrain.network.elements",
    "drivetrain.response.damping",
    "drivetrain.response.excitation",
    "drivetrain.response.order_comparison",
    "drivetrain.response.result",
    "drivetrain.response.sensitivity",
    "drivetrain.response.system",
    "drivetrain.response.verification",
    "drivetrain.results",
    "drivetrain.sensitivity.fitting",
    "drivetrain.sensitivity.prediction",
    "drivetrain.sensitivity.updating",
    "drivetrain.simulation.linearise",
    "drivetrain.simulation.model",
    "drivetrain.simulation.result",
    "drivetrain.sweep.result",
    "drivetrain.tires",
    "drivetrain.vehicles.brakes",
    "drivetrain.vehicles.embedded",
    "drivetrain.vehicles.mount",
    "drivetrain.vehicles.vehicle",
)}
"""Module name -> the same name: the only modules a tag can cause to be imported."""


@dataclass(frozen=True)
class StoredType:
    """A type a result file may contain.

    Attributes
    ----------
    name
        Its tag in the file, ``module:QualName`` where it is defined.
    cls
        The class; decoding calls it, and nothing else, with the decoded arguments.
    args
        For a class that is no dataclass: the keyword arguments that rebuild an equal object
        (written as ``{"__object__": name, "args": ...}``); ``None`` for a dataclass, written
        with its ``init`` fields (``{"__dataclass__": name, "fields": ...}``).
    """

    name: str
    cls: type
    args: Callable[[Any], dict[str, Any]] | None = None


_BY_NAME: dict[str, StoredType] = {}
_BY_CLASS: dict[type, StoredType] = {}


def type_name(cls: type) -> str:
    """``module:QualName`` of a class: its default tag (the one files written so far carry).

    Parameters
    ----------
    cls
        A class.

    Returns
    -------
    str
        E.g. ``"drivetrain.network.elements:Spring"``.
    """
    return f"{cls.__module__}:{cls.__qualname__}"


def stored_type(cls: T | None = None, *,
                args: Callable[[Any], dict[str, Any]] | None = None) -> Any:
    """Class decorator: allow instances of the class in result files.

    Put it outermost (above ``@dataclass``), so that the class registered is the final one.

    Parameters
    ----------
    cls
        A dataclass (stored by its ``init`` fields), or any class together with ``args``.
    args
        For a class that is no dataclass: ``obj -> keyword arguments`` that rebuild an equal
        object with ``cls(**kwargs)``.

    Returns
    -------
    type or callable
        The class, unchanged (or, called with ``args`` only, the decorator).
    """
    def register(klass: T) -> T:
        entry = StoredType(type_name(klass), klass, args)
        if entry.name in _BY_NAME and _BY_NAME[entry.name].cls is not klass:
            raise RuntimeError(f"two stored types are named {entry.name}")
        _BY_NAME[entry.name] = entry
        _BY_CLASS[klass] = entry
        return klass

    return register if cls is None else register(cls)


def registered(cls: type) -> StoredType | None:
    """The registration of exactly this class (not of a base class), or ``None``.

    Parameters
    ----------
    cls
        The type of a value to be written.

    Returns
    -------
    StoredType or None
        How it is written, ``None`` if it may not be.
    """
    return _BY_CLASS.get(cls)


def import_defining_module(name: str) -> bool:
    """Import the package module of a tag ``module:QualName`` if it is one of :data:`MODULES`.

    Parameters
    ----------
    name
        A tag read from a file.

    Returns
    -------
    bool
        Whether a module was imported (the tag's module is in :data:`MODULES`); nothing is
        imported otherwise.
    """
    module = MODULES.get(name.partition(":")[0])
    if module is None:
        return False
    importlib.import_module(module)  # a name of the static table above, not the file's text
    return True


def lookup(name: str) -> StoredType | None:
    """The stored type tagged ``name``, importing its defining package module if needed.

    Parameters
    ----------
    name
        The tag as read from the file.

    Returns
    -------
    StoredType or None
        ``None`` for a name that is not registered (then nothing was imported or called but
        possibly one module of :data:`MODULES`).
    """
    if name not in _BY_NAME:
        import_defining_module(name)
    return _BY_NAME.get(name)


def all_registered() -> dict[str, StoredType]:
    """A copy of the registry by name (for tests and documentation)."""
    return dict(_BY_NAME)
