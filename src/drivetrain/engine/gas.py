"""Caloric properties of the engine gases: NASA-7 polynomials and two-component mixtures.

The working gas of the engine is represented by two *components* whose compositions are fixed:

* ``air`` -- dry air of the U.S. Standard Atmosphere 1976 (N2, O2, Ar, CO2), and
* ``burned`` -- the products of stoichiometric, complete combustion of the fuel
  ``C H_y O_z`` in that air (CO2, H2O, N2, Ar).

A gas state carries the *burned mass fraction* ``b`` (0 = fresh air, 1 = stoichiometric products).
Residual gas, exhaust gas and lean products (= stoichiometric products + excess air) are all exact
mixtures of the two components; rich products are approximated (see :mod:`.combustion`).
Dissociation is neglected; equilibrium changes the properties noticeably only above about 2000 K
(research note ``engine-tire-gasdynamics.md`` §2, Cantera check at 50 bar).

Species data are NASA 7-coefficient polynomials (two temperature ranges, common mid point
1000 K) from the GRI-Mech 3.0 thermodynamic data file ``thermo30.dat`` (Smith et al., GRI-Mech 3.0,
http://combustion.berkeley.edu/gri-mech/), the same data Cantera ships as ``gri30.yaml``; the
coefficients were read from the GRI-Mech 3.0 entries of the gdtk species database
(gdtk-uq/gdtk, ``src/gas/species-database/*.lua``). For a species ``i``

.. math::

    c_{p,i}/R_i = a_1 + a_2 T + a_3 T^2 + a_4 T^3 + a_5 T^4,\\qquad
    h_i/(R_i T) = a_1 + a_2 T/2 + a_3 T^2/3 + a_4 T^3/4 + a_5 T^4/5 + a_6/T,\\qquad
    s^\\circ_i/R_i = a_1 \\ln T + a_2 T + a_3 T^2/2 + a_4 T^3/3 + a_5 T^4/4 + a_7 .

Because these are linear in the coefficients, a mixture of fixed composition has mass-specific
coefficients ``c_k = sum_i Y_i R_i a_ik`` (J/(kg K)); a mixture of the two components with burned
fraction ``b`` has ``c = (1 - b) c_air + b c_burned`` and ``R = (1 - b) R_air + b R_burned``. The
enthalpy is *sensible*: each species' ``a_6`` is shifted so that ``h_i(298.15 K) = 0``; the chemical
energy of the fuel enters as its lower heating value when it burns.

>>> gas = GasModel.for_fuel(hydrogen_carbon=1.87)
>>> round(gas.afr_stoich, 2), round(float(gas.cp(300.0, 0.0)), 1)
(14.6, 1003.5)
>>> round(float(gas.gamma(1500.0, 1.0)), 3)
1.267
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drivetrain.stored import stored_type

R_UNIVERSAL = 8.314462618
"""Molar gas constant [J/(mol K)] (CODATA 2018, exact)."""

T_REFERENCE = 298.15
"""Reference temperature of the sensible enthalpy [K] (standard state)."""

T_MID = 1000.0
"""Common mid temperature of the GRI-Mech 3.0 polynomials of the species used here [K]."""

ATOMIC_MASS = {"C": 12.0107e-3, "H": 1.00794e-3, "O": 15.9994e-3, "N": 14.0067e-3,
               "Ar": 39.948e-3}
"""Standard atomic weights [kg/mol] (IUPAC 2005 values, as used by GRI-Mech / Cantera)."""

# NASA-7 coefficients [a1..a7] for T < 1000 K (first row) and T >= 1000 K (second row).
# Source: GRI-Mech 3.0 thermo30.dat (via gdtk-uq/gdtk species database, "data from GRIMECH 3.0").
SPECIES_NASA7: dict[str, tuple[float, tuple[tuple[float, ...], tuple[float, ...]]]] = {
    "N2": (28.0134e-3, (
        (3.298677, 1.4082404e-03, -3.963222e-06, 5.641515e-09, -2.444854e-12,
         -1020.8999, 3.950372),
        (2.92664, 1.4879768e-03, -5.68476e-07, 1.0097038e-10, -6.753351e-15,
         -922.7977, 5.980528))),
    "O2": (31.9988e-3, (
        (3.78245636, -2.99673416e-03, 9.84730201e-06, -9.68129509e-09, 3.24372837e-12,
         -1063.94356, 3.65767573),
        (3.28253784, 1.48308754e-03, -7.57966669e-07, 2.09470555e-10, -2.16717794e-14,
         -1088.45772, 5.45323129))),
    "AR": (39.948e-3, (
        (2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366),
        (2.5, 0.0, 0.0, 0.0, 0.0, -745.375, 4.366))),
    "CO2": (44.0095e-3, (
        (2.35677352, 8.98459677e-03, -7.12356269e-06, 2.45919022e-09, -1.43699548e-13,
         -48371.9697, 9.90105222),
        (3.85746029, 4.41437026e-03, -2.21481404e-06, 5.23490188e-10, -4.72084164e-14,
         -48759.166, 2.27163806))),
    "H2O": (18.01528e-3, (
        (4.19864056, -2.0364341e-03, 6.52040211e-06, -5.48797062e-09, 1.77197817e-12,
         -30293.7267, -0.849032208),
        (3.03399249, 2.17691804e-03, -1.64072518e-07, -9.7041987e-11, 1.68200992e-14,
         -30004.2971, 4.9667701))),
}

DRY_AIR_MOLE_FRACTIONS = {"N2": 0.78084, "O2": 0.209476, "AR": 0.00934, "CO2": 0.000314}
"""Dry air (U.S. Standard Atmosphere 1976, Table 3); normalised to 1 when used."""


def _sensible_coefficients(name: str) -> np.ndarray:
    """NASA-7 coefficients of one species with ``a6`` shifted so that ``h(298.15 K) = 0``."""
    _, (low, high) = SPECIES_NASA7[name]
    coeffs = np.array([low, high], dtype=float)
    t = T_REFERENCE
    a = coeffs[0]
    h_ref_over_r = (a[0] * t + a[1] * t**2 / 2 + a[2] * t**3 / 3 + a[3] * t**4 / 4
                    + a[4] * t**5 / 5 + a[5])
    coeffs[:, 5] -= h_ref_over_r
    return coeffs


def species_mixture(moles: dict[str, float]) -> tuple[np.ndarray, float]:
    """Mass-specific NASA-7 coefficients and gas constant of a fixed-composition mixture.

    Parameters
    ----------
    moles
        Amounts (any scale) of the species, e.g. ``{"CO2": 8, "H2O": 9, "N2": 47}``.

    Returns
    -------
    coefficients : ndarray, shape (2, 7)
        ``c_k = sum_i Y_i R_i a_ik`` for the two temperature ranges [J/(kg K), J/kg for c_6].
    gas_constant : float
        ``R = R_u / M_mix`` [J/(kg K)].
    """
    total = sum(moles.values())
    if total <= 0.0:
        raise ValueError("a mixture needs a positive amount of substance")
    molar_mass = sum(n / total * SPECIES_NASA7[s][0] for s, n in moles.items())
    coefficients = np.zeros((2, 7))
    for name, n in moles.items():
        m_i = SPECIES_NASA7[name][0]
        mass_fraction = n / total * m_i / molar_mass
        coefficients += mass_fraction * (R_UNIVERSAL / m_i) * _sensible_coefficients(name)
    return coefficients, R_UNIVERSAL / molar_mass


def air_moles() -> dict[str, float]:
    """Mole fractions of dry air, normalised."""
    total = sum(DRY_AIR_MOLE_FRACTIONS.values())
    return {k: v / total for k, v in DRY_AIR_MOLE_FRACTIONS.items()}


def stoichiometric_products(hydrogen_carbon: float, oxygen_carbon: float = 0.0
                            ) -> tuple[dict[str, float], float, float]:
    """Products of complete stoichiometric combustion of ``C H_y O_z`` in dry air.

    ``C H_y O_z + (1 + y/4 - z/2) O2 -> CO2 + y/2 H2O`` (Heywood 1988, ch. 3), with the N2, Ar and
    CO2 that accompany the oxygen in air.

    Returns
    -------
    products : dict
        Moles of product species per mole of ``C H_y O_z``.
    afr_stoich : float
        Stoichiometric air-fuel mass ratio.
    fuel_molar_mass : float
        Molar mass of ``C H_y O_z`` [kg/mol].
    """
    y, z = hydrogen_carbon, oxygen_carbon
    o2 = 1.0 + y / 4.0 - z / 2.0
    if o2 <= 0.0:
        raise ValueError("fuel needs oxygen to burn")
    air = air_moles()
    air_per_o2 = 1.0 / air["O2"]
    products = {
        "CO2": 1.0 + o2 * air_per_o2 * air["CO2"],
        "H2O": y / 2.0,
        "N2": o2 * air_per_o2 * air["N2"],
        "AR": o2 * air_per_o2 * air["AR"],
    }
    air_molar_mass = sum(f * SPECIES_NASA7[s][0] for s, f in air.items())
    fuel_molar_mass = ATOMIC_MASS["C"] + y * ATOMIC_MASS["H"] + z * ATOMIC_MASS["O"]
    afr = o2 * air_per_o2 * air_molar_mass / fuel_molar_mass
    return products, afr, fuel_molar_mass


def arrays_equal(a: object, b: object) -> bool:
    """Field-wise equality of two dataclass instances whose fields may be numpy arrays."""
    if type(a) is not type(b):
        return NotImplemented  # type: ignore[return-value]
    for name in a.__dataclass_fields__:  # type: ignore[attr-defined]
        if not a.__dataclass_fields__[name].compare:  # type: ignore[attr-defined]
            continue
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
            if not np.array_equal(np.asarray(x), np.asarray(y)):
                return False
        elif x != y:
            return False
    return True


@stored_type
@dataclass(frozen=True, eq=False)
class GasModel:
    """Two-component (air / stoichiometric products) ideal-gas model with NASA-7 properties.

    Parameters
    ----------
    coefficients
        Shape (2, 2, 7): [component (0 air, 1 burned), range (0: T < t_mid, 1: T >= t_mid), c_k].
    gas_constants
        Shape (2,): R of air and of burned gas [J/(kg K)].
    t_mid
        Temperature that separates the two polynomial ranges [K].
    afr_stoich
        Stoichiometric air-fuel mass ratio of the fuel.
    lower_heating_value
        Lower heating value of the fuel [J/kg].
    description
        What the components are.
    """

    coefficients: np.ndarray
    gas_constants: np.ndarray
    t_mid: float = T_MID
    afr_stoich: float = 14.6
    lower_heating_value: float = 44.0e6
    description: str = field(default="", compare=False)

    __eq__ = arrays_equal
    __hash__ = None  # type: ignore[assignment]

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def for_fuel(cls, hydrogen_carbon: float = 1.87, oxygen_carbon: float = 0.0,
                 lower_heating_value: float = 44.0e6) -> GasModel:
        """The engine gas for a fuel ``C H_y O_z`` burning in dry air."""
        air_c, air_r = species_mixture(air_moles())
        products, afr, _ = stoichiometric_products(hydrogen_carbon, oxygen_carbon)
        burned_c, burned_r = species_mixture(products)
        return cls(coefficients=np.stack([air_c, burned_c]),
                   gas_constants=np.array([air_r, burned_r]), t_mid=T_MID, afr_stoich=afr,
                   lower_heating_value=lower_heating_value,
                   description=f"dry air / stoichiometric products of CH{hydrogen_carbon:g}"
                               f"O{oxygen_carbon:g}")

    @classmethod
    def calorically_perfect(cls, gamma: float = 1.4, gas_constant: float = 287.05) -> GasModel:
        """A gas with constant ``cp = gamma R / (gamma - 1)`` (both components identical).

        Used by the validation tests whose exact solutions assume a constant ratio of heats
        (Sod shock tube, isentropic nozzle formula).
        """
        cp = gamma * gas_constant / (gamma - 1.0)
        c = np.zeros((2, 2, 7))
        c[:, :, 0] = cp
        c[:, :, 5] = -cp * T_REFERENCE
        return cls(coefficients=c, gas_constants=np.array([gas_constant, gas_constant]),
                   t_mid=T_MID, afr_stoich=14.6, lower_heating_value=44.0e6,
                   description=f"calorically perfect gas, gamma = {gamma:g}")

    # -- kernel arrays --------------------------------------------------------------------------
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, float]:
        """``(gas, rgas, t_mid)`` for the compiled kernels (packed layout, see ``_kernels``)."""
        packed = np.zeros((2, 2, 12))
        c = self.coefficients
        packed[..., 0:5] = c[..., 0:5]
        packed[..., 5:10] = c[..., 0:5] / np.arange(1.0, 6.0)
        packed[..., 10] = c[..., 5]
        packed[..., 11] = c[..., 6]
        return packed, np.array(self.gas_constants, dtype=float), float(self.t_mid)

    # -- mixture coefficients -------------------------------------------------------------------
    def _coefficients(self, temperature: np.ndarray, burned: np.ndarray) -> np.ndarray:
        t = np.asarray(temperature, dtype=float)
        b = np.clip(np.asarray(burned, dtype=float), 0.0, 1.0)
        rng = (t >= self.t_mid).astype(int)
        air = self.coefficients[0][rng]
        products = self.coefficients[1][rng]
        return air + b[..., None] * (products - air)

    def gas_constant(self, burned: float | np.ndarray = 0.0) -> np.ndarray:
        """``R = (1 - b) R_air + b R_burned`` [J/(kg K)]."""
        b = np.clip(np.asarray(burned, dtype=float), 0.0, 1.0)
        return self.gas_constants[0] + b * (self.gas_constants[1] - self.gas_constants[0])

    # -- properties -----------------------------------------------------------------------------
    def cp(self, temperature, burned=0.0) -> np.ndarray:
        """Specific heat at constant pressure [J/(kg K)]."""
        t, b = np.broadcast_arrays(np.asarray(temperature, float), np.asarray(burned, float))
        c = self._coefficients(t, b)
        return c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * (c[..., 3] + t * c[..., 4])))

    def h(self, temperature, burned=0.0) -> np.ndarray:
        """Sensible specific enthalpy, zero at 298.15 K [J/kg]."""
        t, b = np.broadcast_arrays(np.asarray(temperature, float), np.asarray(burned, float))
        c = self._coefficients(t, b)
        return t * (c[..., 0] + t * (c[..., 1] / 2 + t * (c[..., 2] / 3 + t * (
            c[..., 3] / 4 + t * c[..., 4] / 5)))) + c[..., 5]

    def u(self, temperature, burned=0.0) -> np.ndarray:
        """Sensible specific internal energy ``h - R T`` [J/kg]."""
        return self.h(temperature, burned) - self.gas_constant(burned) * np.asarray(temperature)

    def s0(self, temperature, burned=0.0) -> np.ndarray:
        """Standard-state specific entropy at 1 bar, mixing entropy excluded [J/(kg K)]."""
        t, b = np.broadcast_arrays(np.asarray(temperature, float), np.asarray(burned, float))
        c = self._coefficients(t, b)
        return (c[..., 0] * np.log(t) + t * (c[..., 1] + t * (c[..., 2] / 2 + t * (
            c[..., 3] / 3 + t * c[..., 4] / 4))) + c[..., 6])

    def cv(self, temperature, burned=0.0) -> np.ndarray:
        """Specific heat at constant volume [J/(kg K)]."""
        return self.cp(temperature, burned) - self.gas_constant(burned)

    def gamma(self, temperature, burned=0.0) -> np.ndarray:
        """Ratio of specific heats ``cp / (cp - R)``."""
        cp = self.cp(temperature, burned)
        return cp / (cp - self.gas_constant(burned))

    def sound_speed(self, temperature, burned=0.0) -> np.ndarray:
        """``c = sqrt(gamma R T)`` [m/s]."""
        return np.sqrt(self.gamma(temperature, burned) * self.gas_constant(burned)
                       * np.asarray(temperature))

    def temperature_from_u(self, u, burned=0.0, guess=600.0) -> np.ndarray:
        """Invert ``u(T) = u`` by Newton's method (``du/dT = cv > 0``) [K]."""
        return self._invert(self.u, self.cv, u, burned, guess)

    def temperature_from_h(self, h, burned=0.0, guess=600.0) -> np.ndarray:
        """Invert ``h(T) = h`` by Newton's method (``dh/dT = cp > 0``) [K]."""
        return self._invert(self.h, self.cp, h, burned, guess)

    @staticmethod
    def _invert(function, derivative, target, burned, guess) -> np.ndarray:
        target, burned = np.broadcast_arrays(np.asarray(target, float), np.asarray(burned, float))
        t = np.full(target.shape, float(guess)) if np.ndim(guess) == 0 else np.array(
            guess, dtype=float)
        for _ in range(50):
            step = (function(t, burned) - target) / derivative(t, burned)
            t = t - step
            if np.all(np.abs(step) <= 1e-10 * np.abs(t)):
                break
        return t
