"""Longitudinal vehicle dynamics and the axle load of paper eq. (5).

Equation of motion of the vehicle (point mass ``m`` on a road of grade angle ``theta``, the
non-driven wheels rolling freely without slip, so their spin inertia ``J_f`` adds
``J_f / r^2`` to the translational mass):

.. math::

    m_\\text{eq}\\,\\dot v = F_x - F_\\text{drag}(v) - F_\\text{roll}(v) - W \\sin\\theta,
    \\qquad m_\\text{eq} = m + J_f / r^2,

with the driving force ``F_x`` (sum of the driven tires' forces), aerodynamic drag
``F_drag = 1/2 rho c_d A v |v|``, rolling resistance ``F_roll = c_r W cos(theta) sgn_s(v)``
(``sgn_s(v) = v / max(|v|, v_s)``, a sign regularised below the slip speed floor so that standing
still is smooth) and the weight ``W = m g``.

Axle load (paper eq. (5), Figure 2): the moment balance about the front contact point of the
accelerated vehicle. With the d'Alembert force ``m a`` and the drag acting at the height ``h`` of
the centre of mass and the ground forces at ground level,

.. math::

    F^\\text{rear}_\\text{load}\\,(l_f + l_r) = W\\cos\\theta\\, l_f
        + h\\,\\big(m\\,\\dot v + F_\\text{drag} + W\\sin\\theta\\big) .

Inserting the equation of motion gives the rear load as an affine function of the driving force,

.. math::

    F^\\text{rear}_\\text{load} = \\frac{W\\cos\\theta\\, l_f
        + h\\big[\\tfrac{m}{m_\\text{eq}}(F_x - F_\\text{roll})
        + (1 - \\tfrac{m}{m_\\text{eq}})(F_\\text{drag} + W\\sin\\theta)\\big]}{l_f + l_r},

which is exactly paper eq. (5), ``(F_tire h + F_gravity l_f)/(l_f + l_r)``, for a level road,
no rolling resistance and massless free wheels. The front load is ``W cos(theta) - F_rear``
(aerodynamic lift and the pitch moment of the wheels' spin are neglected). Each driven tire
carries ``F_load / n_driven`` (paper: ``F_rear = 2 F_tire_load``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.stored import stored_type

if TYPE_CHECKING:
    from drivetrain.vehicles.vehicle import Chassis

__all__ = ["LongitudinalVehicle"]


@stored_type
@dataclass(frozen=True)
class LongitudinalVehicle:
    """Longitudinal vehicle data in SI units (see the module docstring for the equations).

    Parameters
    ----------
    mass
        ``m`` [kg], the whole vehicle.
    cg_height, cg_to_front_axle, cg_to_rear_axle
        ``h``, ``l_f``, ``l_r`` [m] (paper Figure 2).
    wheel_radius
        ``r`` [m], rolling radius of all wheels.
    drag_area, air_density
        ``c_d A`` [m^2] and ``rho`` [kg/m^3].
    rolling_resistance
        ``c_r`` [1].
    gravity
        ``g`` [m/s^2].
    free_wheel_inertia
        Spin inertia of *all* non-driven wheels together [kg*m^2].
    driven_axle
        ``"rear"`` or ``"front"``.
    n_driven
        Number of driven wheels (tires) on the driven axle.
    grade
        Road grade angle ``theta`` [rad], positive uphill.
    speed_floor
        ``v_s`` [m/s] of the regularised sign of the rolling resistance.
    """

    mass: float
    cg_height: float
    cg_to_front_axle: float
    cg_to_rear_axle: float
    wheel_radius: float
    drag_area: float
    air_density: float
    rolling_resistance: float
    gravity: float
    free_wheel_inertia: float
    driven_axle: str = "rear"
    n_driven: int = 2
    grade: float = 0.0
    speed_floor: float = 0.5

    def __post_init__(self) -> None:
        if self.driven_axle not in ("rear", "front"):
            raise ParameterError("must be 'rear' or 'front'", key="driven_axle",
                                 value=self.driven_axle)
        if not -0.5 * math.pi < self.grade < 0.5 * math.pi:
            raise ParameterError("must be an angle between -90 and 90 degrees", key="grade",
                                 value=self.grade, expected="rad")
        for name in ("mass", "cg_height", "cg_to_front_axle", "cg_to_rear_axle", "wheel_radius",
                     "gravity", "speed_floor"):
            if not getattr(self, name) > 0.0:
                raise ParameterError("must be positive", key=name, value=getattr(self, name))

    @classmethod
    def from_chassis(cls, chassis: Chassis, *, n_driven: int = 2, grade: float = 0.0,
                     speed_floor: float = 0.5) -> LongitudinalVehicle:
        """From a :class:`drivetrain.vehicles.vehicle.Chassis`; two free wheels of
        ``front_wheel_inertia`` each."""
        c = chassis
        return cls(
            mass=c.mass, cg_height=c.cg_height, cg_to_front_axle=c.cg_to_front_axle,
            cg_to_rear_axle=c.cg_to_rear_axle, wheel_radius=c.wheel_radius,
            drag_area=c.drag_area, air_density=c.air_density,
            rolling_resistance=c.rolling_resistance, gravity=c.gravity,
            free_wheel_inertia=2.0 * c.front_wheel_inertia, driven_axle=c.driven_axle,
            n_driven=n_driven, grade=grade, speed_floor=speed_floor)

    # -- derived constants -------------------------------------------------------------------
    @property
    def wheelbase(self) -> float:
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def weight(self) -> float:
        """``W = m g`` [N]."""
        return self.mass * self.gravity

    @property
    def equivalent_mass(self) -> float:
        """``m_eq = m + J_f / r^2`` [kg]."""
        return self.mass + self.free_wheel_inertia / self.wheel_radius**2

    # -- forces --------------------------------------------------------------------------------
    def drag(self, speed: np.ndarray | float) -> np.ndarray:
        """Aerodynamic drag ``1/2 rho c_d A v |v|`` [N]."""
        v = np.asarray(speed, dtype=float)
        return 0.5 * self.air_density * self.drag_area * v * np.abs(v)

    def rolling(self, speed: np.ndarray | float) -> np.ndarray:
        """Rolling resistance ``c_r W cos(theta) v / max(|v|, v_s)`` [N]."""
        v = np.asarray(speed, dtype=float)
        return (self.rolling_resistance * self.weight * math.cos(self.grade)
                * v / np.maximum(np.abs(v), self.speed_floor))

    def climbing(self) -> float:
        """Grade resistance ``W sin(theta)`` [N]."""
        return self.weight * math.sin(self.grade)

    def road_load(self, speed: np.ndarray | float) -> np.ndarray:
        """Sum of the driving resistances [N]."""
        return self.drag(speed) + self.rolling(speed) + self.climbing()

    def acceleration(self, driving_force: np.ndarray | float,
                     speed: np.ndarray | float) -> np.ndarray:
        """``dv/dt`` [m/s^2] from the equation of motion."""
        return (np.asarray(driving_force, dtype=float) - self.road_load(speed)) / (
            self.equivalent_mass)

    def load_coefficients(self, speed: float) -> tuple[float, float]:
        """``(A, B)`` with driven-axle load ``= A + B F_x`` (eq. (5) generalised, see module)."""
        ratio = self.mass / self.equivalent_mass
        w_cos = self.weight * math.cos(self.grade)
        rest = (1.0 - ratio) * (float(self.drag(speed)) + self.climbing())
        rear_a = (w_cos * self.cg_to_front_axle
                  + self.cg_height * (rest - ratio * float(self.rolling(speed)))) / self.wheelbase
        rear_b = self.cg_height * ratio / self.wheelbase
        if self.driven_axle == "rear":
            return rear_a, rear_b
        return w_cos - rear_a, -rear_b

    def axle_loads(self, driving_force: np.ndarray | float,
                   speed: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Front and rear axle loads [N], paper eq. (5) generalised (module docstring)."""
        fx = np.asarray(driving_force, dtype=float)
        v = np.asarray(speed, dtype=float)
        ratio = self.mass / self.equivalent_mass
        w_cos = self.weight * math.cos(self.grade)
        rear = (w_cos * self.cg_to_front_axle + self.cg_height * (
            ratio * (fx - self.rolling(v))
            + (1.0 - ratio) * (self.drag(v) + self.climbing()))) / self.wheelbase
        return w_cos - rear, rear

    def driven_axle_load(self, driving_force: np.ndarray | float,
                         speed: np.ndarray | float) -> np.ndarray:
        """Load of the driven axle [N]."""
        front, rear = self.axle_loads(driving_force, speed)
        return rear if self.driven_axle == "rear" else front

    def kernel_parameters(self) -> dict[str, float]:
        """The parameters and derived constants by name, as the compiled kernel reads them
        (names: :data:`drivetrain.simulation._kernels.VEHICLE_FIELDS`)."""
        return {
            "mass": self.mass, "equivalent_mass": self.equivalent_mass, "weight": self.weight,
            "grade": self.grade, "cg_height": self.cg_height,
            "cg_to_front_axle": self.cg_to_front_axle, "cg_to_rear_axle": self.cg_to_rear_axle,
            "drag_factor": self.air_density * self.drag_area,
            "rolling_resistance": self.rolling_resistance, "speed_floor": self.speed_floor,
            "rear_driven": 1.0 if self.driven_axle == "rear" else 0.0,
            "n_driven": float(self.n_driven),
            "weight_normal": self.weight * math.cos(self.grade),
            "weight_grade": self.weight * math.sin(self.grade),
            "inv_equivalent_mass": 1.0 / self.equivalent_mass,
            "mass_ratio": self.mass / self.equivalent_mass,
            "inv_wheelbase": 1.0 / self.wheelbase, "inv_n_driven": 1.0 / self.n_driven,
        }
