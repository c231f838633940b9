"""Wheel brakes: a Jenkins friction element from each braked rim to ground.

A brake is the clutch element of :mod:`drivetrain.simulation._kernels` between a rim node and
``ground``: the pad and caliper compliance (``pad_stiffness``, ``pad_damping``) in series with a
Coulomb slider whose kinetic capacity is the brake torque ``f(t) T_max`` (``f`` a normalised
brake application over time, ``T_max`` the section's ``max_torque`` per rim), the static one
``static_to_kinetic`` times that. The brakes are not part of :meth:`Vehicle.network`: a released
brake carries nothing, so the linear analyses (modal analysis, sensitivities, forced response)
never see them; :func:`braked_model` adds them to a simulation model for a manoeuvre.

Vehicle file (optional)::

    [brakes]
    max_torque = "1500 N*m"            # per braked rim, kinetic
    pad_stiffness = "200 kN*m/rad"     # pad and caliper compliance at the rim
    pad_damping = "630 N*m*s/rad"      # optional, default 0
    static_to_kinetic = 1.2            # optional, default 1
    rims = ["j9", "j10"]               # optional, default: the rims in road contact
    source = "..."

Only rims of the torsional network can carry a brake: the free front wheels of a rear-driven
car are lumped into the vehicle's equivalent mass (:mod:`drivetrain.chassis`), their brakes
are not modelled.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import GROUND, Friction, Network, Spring
from drivetrain.stored import stored_type

if TYPE_CHECKING:
    from drivetrain.simulation.model import DrivetrainModel

__all__ = ["Brakes", "braked_model", "parse_brakes"]

_KEYS = ("max_torque", "pad_stiffness", "pad_damping", "static_to_kinetic", "rims", "title",
         "source")


@stored_type
@dataclass(frozen=True)
class Brakes:
    """The wheel brakes (SI values; module docstring).

    Parameters
    ----------
    max_torque
        Kinetic brake torque per rim at full application [N*m].
    pad_stiffness, pad_damping
        Pad and caliper compliance at the rim [N*m/rad], [N*m*s/rad].
    static_to_kinetic
        Static over kinetic friction [1], >= 1.
    rims
        Braked rim nodes (empty: the rims in road contact).
    title, source
        Description and where the values come from.
    """

    max_torque: float
    pad_stiffness: float
    pad_damping: float = 0.0
    static_to_kinetic: float = 1.0
    rims: tuple[str, ...] = ()
    title: str = ""
    source: str = ""

    def springs(self, rims: Sequence[str], times: Sequence[float] | np.ndarray,
                application: Sequence[float] | np.ndarray) -> list[Spring]:
        """One brake spring ``brake_<rim>`` per rim to ground with the capacity
        ``application(t) * max_torque`` (``application`` in [0, 1] at ``times`` [s])."""
        t = np.asarray(times, dtype=float)
        f = np.asarray(application, dtype=float)
        if (t.ndim != 1 or t.shape != f.shape or t.size == 0 or np.any(np.diff(t) <= 0)
                or not np.all(np.isfinite(f)) or np.any((f < 0) | (f > 1))):
            raise ParameterError("the brake application needs ascending times and as many "
                                 "values in [0, 1]", key="brake_application",
                                 value=(list(times), list(application)), expected="s, 1")
        friction = Friction(capacity=tuple(float(x) for x in f * self.max_torque),
                            times=tuple(float(x) for x in t),
                            static_ratio=float(self.static_to_kinetic))
        return [Spring(f"brake_{rim}", rim, GROUND, self.pad_stiffness, self.pad_damping,
                       self.title or f"brake on {rim}", friction=friction)
                for rim in (self.rims or rims)]


def braked_model(model: DrivetrainModel, brakes: Brakes,
                 times: Sequence[float] | np.ndarray,
                 application: Sequence[float] | np.ndarray) -> DrivetrainModel:
    """``model`` with the brakes on its rims, applied along ``application(t)`` in [0, 1].

    Raises
    ------
    ParameterError
        If a braked rim is no node of the model's network.
    """
    rims = brakes.rims or model.wheel_nodes
    missing = [r for r in rims if r not in model.network.nodes]
    if missing or not rims:
        raise ParameterError("names no rim of the network", key="brakes.rims",
                             value=missing or list(rims),
                             expected="nodes of " + ", ".join(model.wheel_nodes))
    springs = brakes.springs(rims, times, application)
    return model.with_network(Network([*model.network.elements, *springs]),
                              brakes=", ".join(rims))


def parse_brakes(section: Mapping[str, Any] | None, source: str | Path | None = None, *,
                 nodes: Iterable[str] = (), wheels: Iterable[str] | None = None
                 ) -> Brakes | None:
    """The :class:`Brakes` of a vehicle file's ``[brakes]`` section (``None`` without one).

    Parameters
    ----------
    section
        The parsed section (quantities as strings with units).
    source
        The file, for error messages.
    nodes
        Inertia nodes of the file (``rims`` must name some of them).
    wheels
        The rims of the file (inertias with ``wheel = ...``); given, ``rims`` must name some of
        them: a brake acts between a rim and the body, never on a shaft or the crankshaft.

    Raises
    ------
    ParameterError
        On an unknown key, a missing or malformed quantity or an unknown rim.
    """
    from drivetrain.io.toml_files import checked_section
    from drivetrain.units import parse_quantity

    if section is None:
        return None
    section = checked_section(section, "brakes", _KEYS, ("max_torque", "pad_stiffness"), source)
    torque = parse_quantity(section["max_torque"], "N*m", source=source,
                            key="brakes.max_torque", positive=True)
    stiffness = parse_quantity(section["pad_stiffness"], "N*m/rad", source=source,
                               key="brakes.pad_stiffness", positive=True)
    damping = parse_quantity(section.get("pad_damping", "0 N*m*s/rad"), "N*m*s/rad",
                             source=source, key="brakes.pad_damping", nonnegative=True)
    ratio = section.get("static_to_kinetic", 1.0)
    if isinstance(ratio, bool) or not isinstance(ratio, int | float) or not ratio >= 1.0:
        raise ParameterError("must be a number >= 1", source=source,
                             key="brakes.static_to_kinetic", value=ratio)
    rims = section.get("rims", [])
    if not isinstance(rims, list) or not all(isinstance(r, str) for r in rims):
        raise ParameterError("must be a list of rim nodes", source=source, key="brakes.rims",
                             value=rims, expected='e.g. ["j9", "j10"]')
    known = set(nodes)
    for rim in rims:
        if known and rim not in known:
            raise ParameterError(f"names no inertia node; nodes: {', '.join(sorted(known))}",
                                 source=source, key="brakes.rims", value=rim)
    if wheels is not None:
        rim_nodes = list(wheels)
        for rim in rims:
            if rim not in rim_nodes:
                where = (f"the rims are {', '.join(rim_nodes)}" if rim_nodes else
                         "the file marks no inertia as a rim")
                raise ParameterError(
                    f"is no rim: a brake acts between a wheel's rim and the body, on the "
                    f"inertias marked with wheel = \"...\"; {where}", source=source,
                    key="brakes.rims", value=rim,
                    expected="rim nodes" + (f", e.g. {rim_nodes[0]!r}" if rim_nodes else ""))
    text = {k: section.get(k, "") for k in ("title", "source")}
    for key, value in text.items():
        if not isinstance(value, str):
            raise ParameterError("must be a string", source=source, key=f"brakes.{key}",
                                 value=value)
    return Brakes(float(torque), float(stiffness), float(damping), float(ratio), tuple(rims),
                  text["title"], text["source"])
