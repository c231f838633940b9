"""The engine mount: the powertrain block as a body that rolls on its mounts.

The block (engine and gearbox housing of a longitudinal RWD powertrain, rolling about the
crankshaft axis) is one more inertia node ``block`` of the torsional network, tied to the ground
(the body) by the roll stiffness and damping of the mounts. The engine torque acts between the
crank and the block (the gas torque's reaction), and the housed gear stages (the gearbox) sit in
the block's bearings: ``phi_in - phi_block = i (phi_out - phi_block)``
(:class:`~drivetrain.network.Gear` ``housing``), so the reaction ``(1 - i) tau_in`` of every
housed stage reaches the block and, through the mount, the chassis. In static equilibrium with
the wheels held, the mount carries ``T_eng + (i - 1) T_eng = i T_eng``: the output torque of the
housed stage (virtual work on the block).

With the drivetrain held, the block rocks at the hand formula ``f = sqrt(k_roll / J_block) / 2 pi``
(Powertrain rigid-body modes lie at 6-35 Hz, the roll mode is usually placed below about 11 Hz;
the mount roll stiffness of a set of mounts is ``k_roll = sum_i k_z,i y_i^2``).

Vehicle file (optional; without it every network is the old one)::

    [mount]
    block_inertia = "10 kg*m^2"        # roll inertia of the powertrain about the crank axis
    roll_stiffness = "47.8 kN*m/rad"
    roll_damping = "69 N*m*s/rad"
    housed = ["u3"]                    # gear stages in the block (default: none)
    node = "block"                     # node / inertia name (default "block")
    spring = "mount"                   # spring name (default "mount")
    title = "..."
    source = "..."
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.network import GROUND, Gear, Inertia, Network, Spring
from drivetrain.stored import stored_type

if TYPE_CHECKING:
    from drivetrain.network.elements import Element
    from drivetrain.vehicles.vehicle import ParameterInfo, Vehicle

__all__ = ["REFERENCE_MOUNT", "Mount", "engine_torque_map", "parse_mount",
           "with_mount"]

_KEYS = ("block_inertia", "roll_stiffness", "roll_damping", "housed", "node", "spring", "title",
         "source")


@stored_type
@dataclass(frozen=True)
class Mount:
    """The powertrain block on its mounts (SI values; module docstring).

    Parameters
    ----------
    block_inertia
        Roll inertia of the block about the crankshaft axis [kg*m^2].
    roll_stiffness, roll_damping
        Roll stiffness [N*m/rad] and damping [N*m*s/rad] of the mounts to the body.
    housed
        Names of the gear stages whose housing is the block.
    node, spring
        Name of the block's node (and inertia) and of the mount spring.
    title, source
        Description and where the values come from.
    """

    block_inertia: float
    roll_stiffness: float
    roll_damping: float = 0.0
    housed: tuple[str, ...] = ()
    node: str = "block"
    spring: str = "mount"
    title: str = ""
    source: str = ""

    @property
    def rocking_frequency(self) -> float:
        """``sqrt(k_roll / J_block) / 2 pi`` [Hz]: the rocking mode with the drivetrain held."""
        return math.sqrt(self.roll_stiffness / self.block_inertia) / (2 * math.pi)

    def parameters(self) -> tuple[dict[str, ParameterInfo], dict[str, float]]:
        """The mount's named parameters for the vehicle's namespace: the block inertia
        (``block``), the roll stiffness (``mount``) and damping (``mount.damping``), so that
        modifications, sensitivities and sweeps reach them like any element."""
        from drivetrain.vehicles.vehicle import ParameterInfo

        group = "powertrain mount"
        title = self.title or "powertrain block (roll about the crank axis)"
        info = {
            self.node: ParameterInfo(self.node, "inertia", "kg*m^2", title, group, self.source),
            self.spring: ParameterInfo(self.spring, "stiffness", "N*m/rad",
                                       "engine mounts (roll)", group, self.source),
            f"{self.spring}.damping": ParameterInfo(
                f"{self.spring}.damping", "damping", "N*m*s/rad", "damping of the engine mounts",
                group, self.source, positive=False),
        }
        values = {self.node: self.block_inertia, self.spring: self.roll_stiffness,
                  f"{self.spring}.damping": self.roll_damping}
        return info, values

    def with_values(self, values: Mapping[str, object]) -> Mount:
        """The mount with the values of its parameters taken from ``values`` (a vehicle's)."""
        def get(name: str, default: float) -> float:
            value = values.get(name, default)
            return float(value) if isinstance(value, int | float) else default

        return replace(self, block_inertia=get(self.node, self.block_inertia),
                       roll_stiffness=get(self.spring, self.roll_stiffness),
                       roll_damping=get(f"{self.spring}.damping", self.roll_damping))

    def apply(self, elements: Iterable[Element]) -> list[Element]:
        """The elements with the block, its mount spring and the housed stages."""
        out: list[Element] = []
        missing = set(self.housed)
        for element in elements:
            if isinstance(element, Gear) and element.name in missing:
                element = replace(element, housing=self.node)
                missing.discard(element.name)
            out.append(element)
        if missing:
            raise ParameterError(f"names no gear stage ({', '.join(sorted(missing))})",
                                 key="mount.housed", value=sorted(missing))
        out.append(Inertia(self.node, self.block_inertia, self.node,
                           self.title or "powertrain block (roll about the crank axis)"))
        out.append(Spring(self.spring, self.node, GROUND, self.roll_stiffness, self.roll_damping,
                          "engine mounts (roll)"))
        return out


REFERENCE_MOUNT = Mount(
    # estimate: a 3.0 l I6 with a 6-speed manual weighs about 250 kg; a roll radius of gyration
    # of about 0.2 m about the crank axis gives J = 250 * 0.2^2 = 10 kg*m^2
    block_inertia=10.0,
    # placed at 10.5 Hz, f = sqrt(k / J) / 2 pi -> k = 10 (2 pi 10.5)^2 = 43.5 kN*m/rad:
    # powertrain rigid-body modes lie at 6-35 Hz and the roll mode is usually kept below about
    # 11 Hz (Dirac Delta Consultants, "Rigid body modes"); issue 11 asks for 10-12 Hz
    roll_stiffness=43.5e3,
    # estimate: elastomer mounts with a loss factor of about 0.1, zeta = eta / 2 = 0.05,
    # d = 2 zeta sqrt(k J) = 66 N*m*s/rad
    roll_damping=66.0,
    housed=("u3",),
    title="powertrain block of the reference vehicle (engine and gearbox)",
    source="estimate: J = m r_g^2 (250 kg, 0.2 m); k for a 10.5 Hz roll mode; zeta 0.05",
)
"""Plausible mount of the reference vehicle (not in its file: the file's results stay the
paper's; add it with ``[mount]`` or :meth:`Mount.apply`)."""


def parse_mount(section: Mapping[str, Any] | None, source: str | Path | None = None, *,
                gears: Iterable[str] = (), names: Iterable[str] = ()) -> Mount | None:
    """The :class:`Mount` of a vehicle file's ``[mount]`` section (``None`` without one).

    Parameters
    ----------
    section
        The parsed section (quantities as strings with units).
    source
        The file, for error messages.
    gears
        Names of the gear stages of the file (``housed`` must name some of them).
    names
        Element names already used (the block and spring names must be new).

    Raises
    ------
    ParameterError
        On an unknown key, a missing or malformed quantity, an unknown gear or a name clash.
    """
    from drivetrain.io.toml_files import checked_section
    from drivetrain.units import parse_quantity

    if section is None:
        return None
    section = checked_section(section, "mount", _KEYS, ("block_inertia", "roll_stiffness"), source)
    inertia = parse_quantity(section["block_inertia"], "kg*m^2", source=source,
                             key="mount.block_inertia", positive=True)
    stiffness = parse_quantity(section["roll_stiffness"], "N*m/rad", source=source,
                               key="mount.roll_stiffness", positive=True)
    damping = parse_quantity(section.get("roll_damping", "0 N*m*s/rad"), "N*m*s/rad",
                             source=source, key="mount.roll_damping", nonnegative=True)
    housed = section.get("housed", [])
    if not isinstance(housed, list) or not all(isinstance(h, str) for h in housed):
        raise ParameterError("must be a list of gear names", source=source, key="mount.housed",
                             value=housed, expected='e.g. ["u3"]')
    known = set(gears)
    for name in housed:
        if name not in known:
            raise ParameterError(f"names no gear stage; gears: {', '.join(sorted(known))}",
                                 source=source, key="mount.housed", value=name)
    text = {k: section.get(k, d) for k, d in (("node", "block"), ("spring", "mount"),
                                             ("title", ""), ("source", ""))}
    for key, value in text.items():
        if not isinstance(value, str):
            raise ParameterError("must be a string", source=source, key=f"mount.{key}",
                                 value=value)
    used = set(names)
    for key in ("node", "spring"):
        if not text[key].isidentifier() or text[key] in used or text[key] == GROUND:
            raise ParameterError("must be a new element name (letters, digits, _)",
                                 source=source, key=f"mount.{key}", value=text[key])
    if text["node"] == text["spring"]:
        raise ParameterError("the block and the mount spring need different names",
                             source=source, key="mount.spring", value=text["spring"])
    return Mount(inertia, stiffness, damping, tuple(housed), text["node"], text["spring"],
                 text["title"], text["source"])


def with_mount(vehicle: Vehicle, mount: Mount | None) -> Vehicle:
    """A copy of ``vehicle`` with ``mount``, checked like a file's ``[mount]`` section.

    Parameters
    ----------
    vehicle
        The vehicle.
    mount
        The mount (``None``: the vehicle without one).

    Raises
    ------
    ParameterError
        If a housed stage does not exist, a name is taken, or the network is not valid.
    """
    from dataclasses import replace as replace_vehicle
    from types import MappingProxyType

    from drivetrain.network import NetworkError

    if vehicle.mount is not None:  # drop the old mount's parameters
        old, _ = vehicle.mount.parameters()
        vehicle = replace_vehicle(
            vehicle, mount=None,
            info=MappingProxyType({k: v for k, v in vehicle.info.items() if k not in old}),
            values=MappingProxyType({k: v for k, v in vehicle.values.items() if k not in old}))
    if mount is None:
        return vehicle
    gears = set(vehicle.topology.gears)
    for name in mount.housed:
        if name not in gears:
            raise ParameterError(f"names no gear stage; gears: {', '.join(sorted(gears))}",
                                 source=vehicle.path, key="mount.housed", value=name)
    used = set(vehicle.info) | set(vehicle.topology.inertia_nodes)
    for key, name in (("node", mount.node), ("spring", mount.spring)):
        if name in used or name == GROUND:
            raise ParameterError("must be a new element name", source=vehicle.path,
                                 key=f"mount.{key}", value=name)
    info, values = mount.parameters()
    new = replace_vehicle(vehicle, mount=mount,
                          info=MappingProxyType({**vehicle.info, **info}),
                          values=MappingProxyType({**vehicle.values, **values}))
    try:
        new.network(1)
    except NetworkError as exc:
        raise ParameterError(f"the mount does not fit the network: {exc}", source=vehicle.path,
                             key="mount") from None
    return new


def engine_torque_map(network: Network, torque_node: str, block: str | None) -> np.ndarray:
    """Generalised force of a unit engine torque on ``torque_node`` reacting on ``block``.

    ``K[crank] - K[block]``: the virtual work of the torque pair (``K[crank]`` alone without a
    block).

    Parameters
    ----------
    network
        The network.
    torque_node
        The node the engine torque drives (the crank).
    block
        The node that takes the reaction, or ``None``.
    """
    k = network.node_map(torque_node)
    return k - network.node_map(block) if block else k
