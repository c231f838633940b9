"""Elements of a torsional network.

A network is a set of *nodes* (shaft angles) joined by elements:

* :class:`Inertia` - a rotational inertia on a node; inertia nodes become degrees of freedom;
* :class:`Spring` - a torsional spring with an optional viscous damper between two nodes;
* :class:`Gear` - an ideal, massless gear ratio ``phi_input = ratio * phi_output`` (relative to
  an optional rotating ``housing`` node);
* :class:`Differential` - an ideal open differential ``2 phi_carrier = phi_left + phi_right``
  (paper eq. (7));
* :class:`Ground` - a node fixed to the inertial frame.

The node named :data:`GROUND` always exists and is fixed. All values are SI: kg*m^2, N*m/rad,
N*m*s/rad. An inertia is referred to the speed of its own node (paper §2.2: "All inertias are
corrected according to the gear ratio for the equivalent degree of freedom").
"""

from __future__ import annotations

from dataclasses import dataclass

GROUND = "ground"
"""Name of the node that is always fixed to the inertial frame."""


@dataclass(frozen=True)
class Inertia:
    """A rotational inertia ``inertia`` [kg*m^2] on ``node`` (default: the element's name).

    Parameters
    ----------
    name
        Element name (``"j3"``), used by modifications and in results.
    inertia
        Moment of inertia [kg*m^2], referred to the speed of its node.
    node
        The node it sits on (default ``name``).
    title
        Description for tables and legends.
    """

    name: str
    inertia: float
    node: str = ""
    title: str = ""

    def __post_init__(self) -> None:
        if not self.node:
            object.__setattr__(self, "node", self.name)


@dataclass(frozen=True)
class Spring:
    """A torsional spring-damper between nodes ``a`` and ``b``.

    Its twist is ``phi_a - phi_b`` and it transmits the torque
    ``tau = stiffness * twist + damping * d(twist)/dt``, acting with ``-tau`` on ``a`` and
    ``+tau`` on ``b``.

    Parameters
    ----------
    name
        Element name (``"c2"``).
    a, b
        The two nodes it joins.
    stiffness
        Torsional stiffness [N*m/rad].
    damping
        Viscous damping [N*m*s/rad].
    title
        Description for tables and legends.
    """

    name: str
    a: str
    b: str
    stiffness: float
    damping: float = 0.0
    title: str = ""


@dataclass(frozen=True)
class Gear:
    """An ideal, massless, rigid gear stage: ``phi_input = ratio * phi_output``.

    By virtual work the torques are ``tau_output = ratio * tau_input`` (lossless).

    A *housed* stage (``housing`` names a node, e.g. the powertrain block on its mounts) has
    its shafts in bearings of a rotating housing: the ratio holds for the angles relative to it,
    ``phi_input - phi_housing = ratio * (phi_output - phi_housing)``. Virtual work with
    ``tau_output = ratio * tau_input`` then puts ``(1 - ratio) * tau_input`` on the housing, the
    reaction of the stage (the three torques sum to zero). An open differential needs no
    housing: ``2 (phi_c - phi_h) = (phi_l - phi_h) + (phi_r - phi_h)`` is eq. (7) again, so it
    exerts no torque on its case; the final-drive stage before it carries the axle reaction.

    Parameters
    ----------
    name
        Element name (``"u3"``).
    input, output
        The nodes on the input and output side.
    ratio
        Gear ratio [1], ``phi_input / phi_output``.
    title
        Description for tables and legends.
    housing
        Node of the housing the stage sits in (default ``""``: the inertial frame).
    """

    name: str
    input: str
    output: str
    ratio: float
    title: str = ""
    housing: str = ""


@dataclass(frozen=True)
class Differential:
    """An ideal open differential, paper eq. (7): ``2 phi_carrier = phi_left + phi_right``.

    By virtual work, each output carries half the carrier torque. (The printed paper eq. (6),
    ``T_in = T_out/2``, has the factor on the wrong side: with eq. (7) and conservation of power
    ``T_in * w_in = T_l * w_l + T_r * w_r`` the outputs carry ``T_out = T_in / 2``.)

    Parameters
    ----------
    name
        Element name.
    carrier
        The carrier (input) node.
    left, right
        The two output nodes.
    title
        Description for tables and legends.
    """

    name: str
    carrier: str
    left: str
    right: str
    title: str = ""


@dataclass(frozen=True)
class Ground:
    """Fix ``node`` to the inertial frame.

    Parameters
    ----------
    node
        The node to fix.
    """

    node: str


Element = Inertia | Spring | Gear | Differential | Ground
