"""Parameter groups: the unknowns of palliation measures, trade-offs and Pareto fronts.

A group is one parameter or several tied ones that are varied by the same factor. The paper ties
the two sideshafts, "in order to contain the symmetry of the drivetrain" (§4.4, eq. (22c)); by
default elements of the same kind and the same ``group`` in the vehicle file whose values are
equal (symmetric pairs such as ``c7``/``c8``, ``j7``/``j8``) are tied.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from drivetrain.errors import ParameterError
from drivetrain.stored import stored_type
from drivetrain.vehicles import Vehicle

__all__ = [
    "ParameterGroup",
    "Ties",
    "group_of",
    "groups_from",
    "make_groups",
    "parse_group",
    "scaled_vehicle",
]

Ties = str | Sequence[Sequence[str]]
"""``"symmetric"`` (default), ``"none"``, or explicit tied groups such as ``[("c7", "c8")]``."""

_KINDS = ("inertia", "stiffness")


@stored_type
@dataclass(frozen=True)
class ParameterGroup:
    """Parameters varied together by one factor (all of one kind)."""

    names: tuple[str, ...]
    kind: str
    title: str = ""

    @property
    def label(self) -> str:
        """``"c7+c8"``."""
        return "+".join(self.names)

    def expression(self, factor: float, digits: int = 4) -> str:
        """Modification expression multiplying every member, e.g. ``"c7*=2, c8*=2"``."""
        return ", ".join(f"{n}*={factor:.{digits}g}" for n in self.names)


def parse_group(text: str) -> tuple[str, ...]:
    """``"c7+c8"`` -> ``("c7", "c8")``."""
    names = tuple(p.strip() for p in text.split("+") if p.strip())
    if not names:
        raise ParameterError("an empty parameter group", key="parameters", value=text)
    return names


def _kind(vehicle: Vehicle, name: str) -> str:
    base = name.split("[")[0]
    if base not in vehicle.info:
        raise ParameterError(f"unknown parameter; known: {', '.join(vehicle.parameter_names)}",
                             source=vehicle.path, key=name)
    kind = vehicle.info[base].kind
    if kind not in _KINDS:
        raise ParameterError("only inertias and stiffnesses move eigenfrequencies in eq. (19)",
                             key=name, expected="an inertia or a stiffness")
    return kind


def group_of(vehicle: Vehicle, names: Sequence[str]) -> ParameterGroup:
    """The group of tied ``names`` (one kind), titled by their common group or first title."""
    kinds = {_kind(vehicle, n) for n in names}
    if len(kinds) > 1:
        raise ParameterError("a tied group mixes inertias and stiffnesses", key="+".join(names))
    titles = [vehicle.info[n.split("[")[0]].title for n in names]
    group_names = {vehicle.info[n.split("[")[0]].group for n in names}
    title = group_names.pop() if len(group_names) == 1 and len(names) > 1 else titles[0]
    return ParameterGroup(tuple(names), kinds.pop(), title or "")


def make_groups(
    vehicle: Vehicle,
    elements: Iterable[str],
    *,
    ties: Ties = "symmetric",
    kinds: Iterable[str] = _KINDS,
    exclude: Iterable[str] = (),
) -> list[ParameterGroup]:
    """Candidate groups from ``elements`` (e.g. the elements of the simplified chain).

    Parameters
    ----------
    vehicle
        Gives kinds, groups and values.
    elements
        Element names to consider, in order.
    ties
        ``"symmetric"``: tie elements of the same kind and ``group`` with equal values;
        ``"none"``: every element alone; or explicit groups, e.g. ``[("c7", "c8")]`` (the other
        elements alone).
    kinds
        Kinds to keep (``"inertia"``, ``"stiffness"``).
    exclude
        Element names to leave out.
    """
    kinds = tuple(kinds)
    for kind in kinds:
        if kind not in _KINDS:
            raise ParameterError("unknown kind", key="kinds", value=kind,
                                 expected=" or ".join(_KINDS))
    excluded = set(exclude)
    names = [n for n in elements if n not in excluded and _kind(vehicle, n) in kinds]
    tied: list[tuple[str, ...]] = []
    if isinstance(ties, str):
        if ties == "symmetric":
            buckets: dict[tuple[Any, ...], list[str]] = {}
            for n in names:
                info = vehicle.info[n]
                if not info.group:
                    continue
                buckets.setdefault((info.kind, info.group, _rounded(vehicle.get(n))), []).append(n)
            tied = [tuple(b) for b in buckets.values() if len(b) > 1]
        elif ties != "none":
            raise ParameterError("unknown tie rule", key="ties", value=ties,
                                 expected="'symmetric', 'none' or a list of groups")
    else:
        tied = [tuple(t) for t in ties]
        seen: set[str] = set()
        for group in tied:
            for n in group:
                _kind(vehicle, n)
                if n in seen:
                    raise ParameterError("named in two tied groups", key=n)
                seen.add(n)
    member = {n: g for g in tied for n in g}
    out: list[ParameterGroup] = []
    done: set[tuple[str, ...]] = set()
    for n in names:
        group = member.get(n, (n,))
        if group in done:
            continue
        done.add(group)
        out.append(group_of(vehicle, group))
    return out


def groups_from(
    vehicle: Vehicle, parameters: Iterable[str | Sequence[str] | ParameterGroup]
) -> list[ParameterGroup]:
    """Groups from names (``"c2"``), tied labels (``"c7+c8"``), name tuples or groups; no
    element may appear twice."""
    out: list[ParameterGroup] = []
    seen: set[str] = set()
    for entry in parameters:
        if isinstance(entry, ParameterGroup):
            group = entry
        else:
            names = parse_group(entry) if isinstance(entry, str) else tuple(entry)
            group = group_of(vehicle, names)
        for name in group.names:
            if name in seen:
                raise ParameterError("named twice", key="parameters", value=name)
            seen.add(name)
        out.append(group)
    if not out:
        raise ParameterError("no parameters to vary", key="parameters")
    return out


def _rounded(value: float | tuple[float, ...]) -> tuple[float, ...]:
    values = value if isinstance(value, tuple) else (value,)
    return tuple(float(f"{v:.12g}") for v in values)


def scaled_vehicle(vehicle: Vehicle, factors: Mapping[ParameterGroup, float]) -> Vehicle:
    """``vehicle`` with every member of each group multiplied by its factor (per-gear values
    entry by entry)."""
    values: dict[str, Any] = {}
    for group, factor in factors.items():
        if not (math.isfinite(factor) and factor > 0):
            raise ParameterError("a factor must be positive", key=group.label, value=factor)
        for name in group.names:
            value = vehicle.get(name)
            values[name] = (tuple(v * factor for v in value) if isinstance(value, tuple)
                            else value * factor)
    return vehicle.with_values(values)
