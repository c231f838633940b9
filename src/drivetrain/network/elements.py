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

from drivetrain.stored import stored_type

GROUND = "ground"
"""Name of the node that is always fixed to the inertial frame."""


@stored_type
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


@stored_type
@dataclass(frozen=True)
class Friction:
    """A Coulomb slider of a :class:`Spring`: with the spring in series (a Jenkins element:
    clutch, brake) or, with its own series stiffness, in parallel (DMF arc-spring friction).

    Stuck, the slider holds and the (series) spring carries ``k (z - p) + d dz/dt`` up to the
    static capacity ``static_ratio * T_k``; slipping, it transmits ``s T_k`` (``s`` the slip
    direction). The kinetic capacity is ``T_k(t, omega) = table(t) + kappa omega^2``: a table
    over time (piecewise linear, held beyond its ends; e.g. a clutch engagement) plus the
    centrifugal growth of arc-spring friction with the speed ``omega`` of ``speed_node``.

    Parameters
    ----------
    capacity
        Kinetic capacity [N*m] at ``times`` (one entry: constant).
    times
        Times [s] of the capacity table, ascending (same length as ``capacity``).
    static_ratio
        Static over kinetic capacity [1], >= 1.
    series
        True: the slider is in series with the spring (its stiffness and damping are the locked
        compliance; the linear analyses see the locked clutch). False: in parallel, through the
        series stiffness ``stiffness`` (the linear analyses ignore it: slipping at the
        amplitudes of a modal analysis is not assumed, the fitted value stays the spring's).
    stiffness
        Series stiffness of a parallel friction branch [N*m/rad].
    kappa
        Centrifugal coefficient [N*m*s^2/rad^2].
    speed_node
        Node whose speed sets ``kappa omega^2`` (the DMF primary side).
    """

    capacity: tuple[float, ...] = (0.0,)
    times: tuple[float, ...] = (0.0,)
    static_ratio: float = 1.0
    series: bool = True
    stiffness: float = 0.0
    kappa: float = 0.0
    speed_node: str = ""


@stored_type
@dataclass(frozen=True)
class Spring:
    """A torsional spring-damper between nodes ``a`` and ``b``.

    Its twist is ``phi_a - phi_b`` and it transmits the torque
    ``tau = stiffness * twist + damping * d(twist)/dt``, acting with ``-tau`` on ``a`` and
    ``+tau`` on ``b``. Optional non-linear laws (the time simulation only; the linear analyses
    use ``stiffness`` and ``damping``, the *linear value*: contact engaged, clutch locked, the
    stage around zero twist):

    * ``lash`` > 0: a dead zone ``|z| <= lash / 2`` without torque; in contact
      ``max(c (z - b) + d dz/dt, 0)`` for ``z > b`` and ``min(c (z + b) + d dz/dt, 0)`` for
      ``z < -b``, ``b = lash / 2`` (Modelica ``ElastoBacklash2``: no tension in contact);
    * ``curve_angle`` / ``curve_torque``: a piecewise-linear torque-angle curve ``T_s(z)``
      replacing ``c z`` (stages, end stop; extended with its end slopes);
    * ``friction``: a Coulomb slider (:class:`Friction`).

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
    lash
        Total backlash angle [rad].
    curve_angle, curve_torque
        Points of the torque-angle curve [rad], [N*m] (angles ascending).
    friction
        A friction element in series or in parallel.
    """

    name: str
    a: str
    b: str
    stiffness: float
    damping: float = 0.0
    title: str = ""
    lash: float = 0.0
    curve_angle: tuple[float, ...] = ()
    curve_torque: tuple[float, ...] = ()
    friction: Friction | None = None

    @property
    def is_linear(self) -> bool:
        """No backlash, curve or friction: the law is ``c z + d dz/dt`` in the simulation too."""
        return self.lash == 0.0 and not self.curve_angle and self.friction is None

    @property
    def linear_state(self) -> str:
        """The state whose linear value ``stiffness`` the linear analyses assume."""
        parts = []
        if self.lash > 0.0:
            parts.append("backlash contact engaged")
        if self.curve_angle:
            parts.append("stage around zero twist")
        if self.friction is not None:
            parts.append("clutch locked" if self.friction.series else "friction branch ignored")
        return ", ".join(parts) or "linear"


@stored_type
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


@stored_type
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


@stored_type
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
