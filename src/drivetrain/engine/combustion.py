"""Combustion: Wiebe (Vibe) burn law, fuel mass from the trapped air and lambda.

Wiebe function (I. I. Vibe 1970; the form used by STAR-CCM+ "Specified Burn Rate", Ferguson &
Kirkpatrick and OpenWAM ``TCilindro``), normalised here so that all fuel burns within the
duration ``dphi`` after the start ``phi_0``:

.. math::

    x_b(\\phi) = \\frac{1 - \\exp[-a\\,\\xi^{m+1}]}{1 - \\exp(-a)},\\qquad
    \\xi = \\frac{\\phi-\\phi_0}{\\Delta\\phi}\\in[0,1],

    \\frac{dx_b}{d\\phi} = \\frac{a(m+1)}{\\Delta\\phi}\\,\\xi^{m}\\,
                           \\frac{\\exp[-a\\,\\xi^{m+1}]}{1-\\exp(-a)}.

With ``a = 6.908`` the unnormalised function reaches 99.9 % at ``xi = 1`` (the usual
definition of the burn duration), so the normalisation changes the curve by 0.1 %.

Fuel per cycle and cylinder ``m_f = m_air / (lambda AFR_st)`` with the air (unburned part) trapped
at intake valve closing; heat release ``dQ = eta_c LHV m_f dx_b``, with ``eta_c = 1`` for
``lambda >= 1`` and ``eta_c = lambda`` for rich mixtures (oxygen-limited; the rich products are
counted as burned gas -- an approximation, CO and H2 are not tracked). Burned gas produced per kg of
fuel: ``1 + AFR_st`` for ``lambda >= 1`` (the excess air stays air), ``1 + lambda AFR_st`` for
``lambda < 1``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type


@stored_type
@dataclass(frozen=True)
class Wiebe:
    """Wiebe burn law: start ``start`` [deg after firing TDC, may be negative], duration [deg],
    efficiency parameter ``a`` and shape ``m``."""

    start: float
    duration: float
    a: float = 6.908
    m: float = 2.0

    def burned_fraction(self, phi_deg) -> np.ndarray:
        """``x_b(phi)`` (normalised; 0 before the start, 1 after the end)."""
        xi = np.clip((np.asarray(phi_deg, dtype=float) - self.start) / self.duration, 0.0, 1.0)
        return (1.0 - np.exp(-self.a * xi ** (self.m + 1.0))) / (1.0 - np.exp(-self.a))

    def burn_rate(self, phi_deg) -> np.ndarray:
        """``dx_b/dphi`` [1/deg]."""
        xi = (np.asarray(phi_deg, dtype=float) - self.start) / self.duration
        inside = (xi >= 0.0) & (xi <= 1.0)
        xc = np.clip(xi, 0.0, 1.0)
        rate = (self.a * (self.m + 1.0) / self.duration * xc**self.m
                * np.exp(-self.a * xc ** (self.m + 1.0)) / (1.0 - np.exp(-self.a)))
        return np.where(inside, rate, 0.0)


def fuel_mass(trapped_air: float, air_fuel_equivalence: float, afr_stoich: float) -> float:
    """Fuel per cycle ``m_f = m_air / (lambda AFR_st)`` [kg]."""
    return trapped_air / (air_fuel_equivalence * afr_stoich)


def combustion_efficiency(air_fuel_equivalence: float) -> float:
    """Fraction of ``LHV`` released: 1 when lean or stoichiometric, ``lambda`` when rich."""
    return min(1.0, air_fuel_equivalence)


def burned_gas_per_fuel(air_fuel_equivalence: float, afr_stoich: float) -> float:
    """kg of burned-gas component produced per kg of fuel burned."""
    return 1.0 + min(1.0, air_fuel_equivalence) * afr_stoich
