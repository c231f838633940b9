"""Numba kernels of the orifice flow and of the pipe-end / volume coupling (reference:
:mod:`.orifice`): the isentropic nozzle and the flow through a pipe's end face."""

from __future__ import annotations

import math

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import njit

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# orifice flow and the pipe-end / volume coupling (reference: orifice.py)
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def orifice_constants(gam):
    """``(pi*, choke factor, sqrt(2 g/(g-1)), 1/g)`` of the isentropic nozzle for ``gamma``."""
    lg = math.log(2.0 / (gam + 1.0))
    crit = math.exp(gam / (gam - 1.0) * lg)
    choke = math.sqrt(gam) * math.exp((gam + 1.0) / (2.0 * (gam - 1.0)) * lg)
    return crit, choke, math.sqrt(2.0 * gam / (gam - 1.0)), 1.0 / gam


@njit(cache=True, inline="always")
def orifice_flow_c(base, p_up, p_dn, crit, choke, kk, inv_gam):
    """Isentropic nozzle flow with precomputed constants, ``base = Cd A / sqrt(R T0)`` (see
    :func:`orifice_flow`)."""
    if base <= 0.0 or p_up <= 0.0 or p_dn >= p_up:
        return 0.0, 0.0, 0.0
    ratio = p_dn / p_up
    if ratio < 0.0:
        ratio = 0.0
    if ratio <= crit:
        return base * p_up * choke, base * choke, 0.0
    a = math.exp(inv_gam * math.log(ratio))
    term = a * a - ratio * a
    if term <= 0.0:
        return 0.0, 0.0, 0.0
    phi = math.sqrt(term)
    f = base * p_up * kk * phi
    # d phi / d ratio = [(2/g) a^2/ratio - ((g+1)/g) a] / (2 phi)
    dphi = (2.0 * inv_gam * a * a / ratio - (1.0 + inv_gam) * a) / (2.0 * phi)
    return f, base * kk * (phi - ratio * dphi), base * kk * dphi


@njit(cache=True)
def orifice_flow(cda, p_up, t_up, p_dn, gam, r):
    """Isentropic nozzle mass flow with choking, and its derivatives (Heywood 1988, App. C).

    Returns ``(mdot, d mdot/d p_up, d mdot/d p_dn)``; zero flow for ``p_dn >= p_up``.
    """
    crit, choke, kk, inv_gam = orifice_constants(gam)
    if cda <= 0.0 or t_up <= 0.0:
        return 0.0, 0.0, 0.0
    return orifice_flow_c(cda / math.sqrt(r * t_up), p_up, p_dn, crit, choke, kk, inv_gam)


@njit(cache=True, inline="always")
def face_flow_bound(cda, area, rho, drive, resistance, dynamic_head):
    """Incompressible root, an upper bound of the compressible face flow (see orifice.py)."""
    if drive <= 0.0 or cda <= 0.0:
        return 0.0
    a = 1.0 - (cda / area) ** 2 if dynamic_head else 1.0
    if a < 0.0:
        a = 0.0
    b = 2.0 * rho * cda * cda * resistance
    c = 2.0 * rho * cda * cda * drive
    return 2.0 * c / (b + math.sqrt(b * b + 4.0 * a * c))


@njit(cache=True)
def face_flow(cda, area, compressible, p_star, z, rho_p, t0_p, gam_p, r_p,
              p_v, t_v, gam_v, r_v, alpha_v, q_guess):
    """Implicit orifice flow out of a pipe end into a 0D volume (negative: into the pipe).

    Safeguarded Newton iteration on ``g(q) = q - mdot_orifice(p_up(q), p_dn(q))`` in the bracket
    ``[0, q_incompressible]`` (see :func:`drivetrain.engine.orifice.face_flow_reference`),
    started from ``q_guess`` (the previous step's flow of the link) when it lies in the bracket,
    else from the bracket's upper end; regula falsi when Newton leaves the bracket.
    """
    if cda > area:
        cda = area
    if cda <= 0.0:
        return 0.0
    outflow = p_star >= p_v
    if outflow:
        rho_b = max(rho_p, p_star / (r_p * t0_p))
        if not compressible:
            return face_flow_bound(cda, area, rho_p, p_star - p_v, z + alpha_v, True)
        hi = face_flow_bound(cda, area, rho_b, p_star - p_v, z + alpha_v, True)
    else:
        rho_v = p_v / (r_v * t_v)
        hi = face_flow_bound(cda, area, rho_v, p_v - p_star, z + alpha_v, False)
        if not compressible:
            return -hi
    if hi <= 0.0:
        return 0.0
    lo = 0.0
    g_lo = 0.0
    have_lo = False
    g_hi = 0.0
    q = hi
    guess = q_guess if outflow else -q_guess
    if 0.0 < guess < hi:
        q = guess
    inv2ra2 = 1.0 / (2.0 * rho_p * area * area)
    crit, choke, kk, inv_gam = orifice_constants(gam_p if outflow else gam_v)
    base = cda / math.sqrt(r_p * t0_p) if outflow else cda / math.sqrt(r_v * t_v)
    for _ in range(60):
        if outflow:
            p_up = p_star - z * q + q * q * inv2ra2
            p_dn = p_v + alpha_v * q
            f, dfu, dfd = orifice_flow_c(base, p_up, p_dn, crit, choke, kk, inv_gam)
            dg = 1.0 - (dfu * (-z + 2.0 * q * inv2ra2) + dfd * alpha_v)
        else:
            p_up = p_v - alpha_v * q
            p_dn = p_star + z * q
            f, dfu, dfd = orifice_flow_c(base, p_up, p_dn, crit, choke, kk, inv_gam)
            dg = 1.0 - (dfu * (-alpha_v) + dfd * z)
        g = q - f
        if g > 0.0:
            hi = q
            g_hi = g
        else:
            lo = q
            g_lo = g
            have_lo = True
        if abs(g) <= 1e-13 * q or hi - lo <= 1e-13 * hi:
            break
        q_new = q - g / dg if dg > 0.0 else -1.0
        if not (lo < q_new < hi):
            # Newton left the bracket (kink at choking, non-convex residual): regula falsi
            if have_lo:
                q_new = lo - g_lo * (hi - lo) / (g_hi - g_lo)
                if not (lo < q_new < hi):
                    q_new = 0.5 * (lo + hi)
            else:
                q_new = 0.5 * (lo + hi)
        elif abs(q_new - q) <= 1e-7 * q:
            # quadratic convergence: the remaining relative error is of order (1e-7)^2
            q = q_new
            break
        q = q_new
    return q if outflow else -q
