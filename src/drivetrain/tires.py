"""Longitudinal tire force: Pacejka & Bakker magic formula with load-dependent coefficients.

Paper eq. (3)-(4):

.. math::

    F_\\text{tire} = s \\cdot \\beta(F^\\text{tire}_\\text{load}), \\qquad
    s = \\frac{r\\,\\omega_\\text{tire} - v_\\text{vehicle}}{r\\,\\omega_\\text{tire}} .

``beta`` is the secant of the magic-formula curve, ``beta = F(s, F_z) / s``; the force itself is
the Pacejka & Bakker (1992) pure longitudinal-slip formula with coefficients that depend on the
tire load ``F_z`` (in kN; slip ``kappa`` in percent; force in N):

.. math::

    C &= b_0, \\qquad D = (b_1 F_z + b_2) F_z, \\qquad
    BCD = (b_3 F_z^2 + b_4 F_z)\\, e^{-b_5 F_z}, \\qquad B = BCD / (C D), \\\\
    E &= b_6 F_z^2 + b_7 F_z + b_8, \\qquad S_h = b_9 F_z + b_{10}, \\qquad
    S_v = b_{11} F_z + b_{12}, \\\\
    x &= \\kappa + S_h, \\qquad \\phi = B x - E (B x - \\arctan B x), \\qquad
    F = D \\sin(C \\arctan \\phi) + S_v .

``BCD`` is the slip stiffness at zero slip (N per percent slip), ``D`` the peak force.
Source: H. B. Pacejka, E. Bakker, "The magic formula tyre model", Vehicle System Dynamics 21
(suppl.), 1992, pp. 1-18; coefficient layout as in :class:`drivetrain.vehicles.schema.TireSection`.

Slip regularisation
-------------------
Eq. (4) divides by the wheel's circumferential speed ``r omega``, which vanishes at standstill.
The denominator is bounded from below by the *slip speed floor* ``v_s`` (vehicle file
``tire.slip_speed_floor``, default 0.5 m/s):

.. math::  s = \\frac{r\\omega - v}{\\max(|r\\omega|, v_s)} .

Above ``v_s`` this is exactly eq. (4); below it the tire acts as a linear damper
``F ~ BCD*100/v_s * (r omega - v)`` instead of a singular one, so a slow or stopping wheel does not
divide by zero. The stiffness of the slip "damper" (largest ``d F / d omega``) is then bounded by
``100 * BCD * r / v_s``, which keeps the explicit integrator's step size finite at low speed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivetrain.stored import stored_type

__all__ = ["MagicFormula", "regularised_slip", "slip_derivatives"]


@stored_type
@dataclass(frozen=True)
class MagicFormula:
    """The Pacejka-Bakker longitudinal magic formula with coefficients ``b0..b12``.

    Parameters
    ----------
    b
        The 13 coefficients (see the module docstring; ``F_z`` in kN, slip in percent, force in N).

    Examples
    --------
    The slip stiffness at 4 kN of the default passenger-car set is about 129 kN per unit slip:

    >>> from drivetrain.vehicles import load_vehicle
    >>> mf = MagicFormula(load_vehicle("reference-6cyl").tire.b)
    >>> round(float(mf.slip_stiffness(4000.0)) / 1000, 1)
    128.8
    """

    b: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.b) != 13:
            raise ValueError(f"the magic formula needs 13 coefficients b0..b12, got {len(self.b)}")
        if not self.b[0] > 0.0:
            raise ValueError(f"shape factor C = b0 = {self.b[0]} must be positive")

    def coefficients(self, load: np.ndarray | float) -> dict[str, np.ndarray]:
        """``B, C, D, E, Sh, Sv`` at the tire load ``load`` [N] (``D`` and ``Sv`` in N)."""
        b = self.b
        fz = np.asarray(load, dtype=float) / 1000.0
        d = (b[1] * fz + b[2]) * fz
        bcd = (b[3] * fz**2 + b[4] * fz) * np.exp(-b[5] * fz)
        with np.errstate(divide="ignore", invalid="ignore"):
            big_b = np.where(fz > 0.0, bcd / (b[0] * d), 0.0)
        return {
            "B": big_b, "C": np.full_like(fz, b[0]), "D": d, "BCD": bcd,
            "E": b[6] * fz**2 + b[7] * fz + b[8], "Sh": b[9] * fz + b[10],
            "Sv": b[11] * fz + b[12],
        }

    def slip_stiffness(self, load: np.ndarray | float) -> np.ndarray:
        """``dF/ds`` at zero slip [N per unit slip] = ``100 * BCD`` (slip in percent)."""
        return 100.0 * self.coefficients(load)["BCD"]

    def peak_force(self, load: np.ndarray | float) -> np.ndarray:
        """``D + Sv`` [N], the largest force of the curve."""
        c = self.coefficients(load)
        return c["D"] + c["Sv"]

    def force(self, slip: np.ndarray | float, load: np.ndarray | float) -> np.ndarray:
        """Longitudinal force [N] at slip ``slip`` (unit slip, not percent) and load ``load`` [N].

        A non-positive load carries no force.
        """
        return self.force_and_derivatives(slip, load)[0]

    def beta(self, slip: np.ndarray | float, load: np.ndarray | float) -> np.ndarray:
        """Paper eq. (3): ``beta = F / s`` (the slip stiffness ``100*BCD`` at ``s = 0``)."""
        s = np.asarray(slip, dtype=float)
        f = self.force(s, load)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(s != 0.0, f / np.where(s != 0.0, s, 1.0),
                            self.slip_stiffness(load))

    def force_and_derivatives(
        self, slip: np.ndarray | float, load: np.ndarray | float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Force [N] and its partial derivatives ``dF/ds`` [N] and ``dF/dF_z`` [1].

        The derivatives are analytic (chain rule through ``B, D, E, S_h, S_v``); they feed the
        linearisation (:mod:`drivetrain.simulation.linearise`).
        """
        s = np.asarray(slip, dtype=float)
        fz = np.asarray(load, dtype=float) / 1000.0
        s, fz = np.broadcast_arrays(s, fz)
        pos = fz > 1e-12
        force, df_ds, df_dfz = _formula(s, np.where(pos, fz, 1.0), self.b, np.exp, np.arctan,
                                        np.sin, np.cos)
        zero = np.zeros_like(force)
        return np.where(pos, force, zero), np.where(pos, df_ds, zero), np.where(pos, df_dfz, zero)

    def force_scalar(self, slip: float, load: float) -> tuple[float, float, float]:
        """:meth:`force_and_derivatives` for one slip and load, with :mod:`math` (fast for the
        reference right-hand side, which calls it per tire)."""
        fz = load / 1000.0
        if fz <= 1e-12:
            return 0.0, 0.0, 0.0
        return _formula(slip, fz, self.b, math.exp, math.atan, math.sin, math.cos)

    def slip_at_force(self, force: float, load: float) -> float:
        """The slip (unit) on the rising branch at which the tire transmits ``force`` [N].

        Raises
        ------
        ValueError
            If ``|force|`` exceeds the peak force of the curve at this load (the tire would spin).
        """
        from scipy.optimize import brentq

        if force == 0.0 and self.b[10] == 0.0 and self.b[12] == 0.0 and self.b[11] == 0.0:
            return 0.0
        peak_slip = self._peak_slip(load, np.sign(force) or 1.0)
        f_peak = float(self.force(peak_slip, load))
        if abs(force) > abs(f_peak):
            raise ValueError(
                f"a tire force of {force:.1f} N exceeds the peak force {f_peak:.1f} N at a load "
                f"of {load:.1f} N: the wheel would spin (reduce the torque or raise the load)")
        lo, hi = (0.0, peak_slip) if peak_slip > 0 else (peak_slip, 0.0)
        fun = lambda sl: float(self.force(sl, load)) - force  # noqa: E731
        if fun(lo) * fun(hi) > 0.0:  # shifted curves: widen around zero
            lo, hi = -abs(peak_slip), abs(peak_slip)
        return float(brentq(fun, lo, hi, xtol=1e-15, rtol=1e-14, maxiter=200))

    def _peak_slip(self, load: float, direction: float) -> float:
        """Slip of the force maximum (``direction`` +1) or minimum (-1), by a fine scan."""
        grid = direction * np.linspace(0.0, 1.0, 4001)
        f = direction * self.force(grid, load)
        return float(grid[int(np.argmax(f))])


def regularised_slip(
    omega: np.ndarray | float, speed: np.ndarray | float, radius: float, floor: float
) -> np.ndarray:
    """Paper eq. (4) with the denominator bounded below: ``(r w - v) / max(|r w|, v_s)``.

    Parameters
    ----------
    omega
        Wheel speed [rad/s].
    speed
        Vehicle speed [m/s].
    radius
        Rolling radius [m].
    floor
        Slip-speed floor ``v_s`` [m/s]: the denominator never falls below it, so the slip stays
        finite at standstill.

    Returns
    -------
    numpy.ndarray
        Longitudinal slip [1].
    """
    rw = radius * np.asarray(omega, dtype=float)
    return (rw - np.asarray(speed, dtype=float)) / np.maximum(np.abs(rw), floor)


def slip_derivatives(
    omega: np.ndarray | float, speed: np.ndarray | float, radius: float, floor: float
) -> tuple[np.ndarray, np.ndarray]:
    """``ds/domega`` [s/rad] and ``ds/dv`` [s/m] of :func:`regularised_slip`.

    Parameters
    ----------
    omega
        Wheel speed [rad/s].
    speed
        Vehicle speed [m/s].
    radius
        Rolling radius [m].
    floor
        Slip-speed floor ``v_s`` [m/s].
    """
    rw = radius * np.asarray(omega, dtype=float)
    v = np.asarray(speed, dtype=float)
    above = np.abs(rw) > floor
    den = np.maximum(np.abs(rw), floor)
    # above the floor: s = (rw - v)/|rw|, d/dw = r/|rw| - (rw - v) r sign(rw)/rw^2
    ds_dw = np.where(above, radius / den - (rw - v) * radius * np.sign(rw) / den**2,
                     radius / floor)
    ds_dv = -1.0 / den
    return ds_dw, ds_dv


def _formula(s, fz, b, exp, atan, sin, cos):
    """Force [N], ``dF/ds`` [N] and ``dF/dF_z`` [1] of the Pacejka & Bakker curve at slip ``s``
    (unit) and load ``fz`` [kN] > 0, for floats (``math``) or arrays (``numpy``) alike."""
    c = b[0]
    d = (b[1] * fz + b[2]) * fz
    dd = 2.0 * b[1] * fz + b[2]
    ex = exp(-b[5] * fz)
    bcd = (b[3] * fz**2 + b[4] * fz) * ex
    dbcd = (2.0 * b[3] * fz + b[4]) * ex - b[5] * bcd
    big_b = bcd / (c * d)
    dbig_b = (dbcd * d - bcd * dd) / (c * d * d)
    e = b[6] * fz**2 + b[7] * fz + b[8]
    de = 2.0 * b[6] * fz + b[7]
    x = 100.0 * s + b[9] * fz + b[10]
    bx = big_b * x
    atan_bx = atan(bx)
    phi = bx - e * (bx - atan_bx)
    psi = c * atan(phi)
    sin_psi = sin(psi)
    force = d * sin_psi + b[11] * fz + b[12]
    common = d * cos(psi) * c / (1.0 + phi * phi)
    q = (1.0 - e) + e / (1.0 + bx * bx)  # d(phi)/d(bx)
    df_ds = 100.0 * common * big_b * q
    df_dfz = (dd * sin_psi + common * (x * q * dbig_b - (bx - atan_bx) * de + big_b * q * b[9])
              + b[11]) / 1000.0
    return force, df_ds, df_dfz
