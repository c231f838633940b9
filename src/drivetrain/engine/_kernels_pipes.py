"""Numba kernels of the finite-volume pipes (reference: :mod:`.pipes`): MUSCL-Hancock with the
HLLC Riemann solver (Toro 2009, §14.4 and §10.4), wall friction and heat transfer, the cell
primitives, the advance of all pipes of the engine and the single-pipe run of the tests (array
layout of ``U``, ``W``: see :mod:`drivetrain.engine._kernels`, "Array conventions")."""

from __future__ import annotations

import math

import numpy as np

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import njit
from drivetrain.engine.constants import (
    COLBURN_FACTOR,
    REYNOLDS_LAMINAR,
    SUTHERLAND_MU_REF,
    SUTHERLAND_S,
    SUTHERLAND_T_REF,
)

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# finite-volume pipe: MUSCL-Hancock with HLLC (Toro 2009, §14.4 and §10.4); reference: pipes.py
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def limited_slope(dm, dp, limiter):
    """Slope limiter: 0 none (first order), 1 minmod, 2 van Leer (Toro 2009, §13.8 / §14.4)."""
    if limiter == 0:
        return 0.0
    if dm * dp <= 0.0:
        return 0.0
    if limiter == 1:
        return dm if abs(dm) < abs(dp) else dp
    return 2.0 * dm * dp / (dm + dp)


@njit(cache=True, inline="always")
def hllc_flux(rl, ul, pl, yl, el, cl, rr, ur, pr, yr, er, cr, F, face):
    """HLLC flux (Toro 2009, §10.4) with Davis wave speeds (Toro eq. 10.48); general EOS.

    ``e*`` are total energies per volume. Writes the flux ``rho u, rho u^2 + p, u (rho E + p),
    rho u Y`` into ``F[face]``.
    """
    sl = min(ul - cl, ur - cr)
    sr = max(ul + cl, ur + cr)
    if sl >= 0.0:
        F[face, 0] = rl * ul
        F[face, 1] = rl * ul * ul + pl
        F[face, 2] = ul * (el + pl)
        F[face, 3] = rl * ul * yl
        return
    if sr <= 0.0:
        F[face, 0] = rr * ur
        F[face, 1] = rr * ur * ur + pr
        F[face, 2] = ur * (er + pr)
        F[face, 3] = rr * ur * yr
        return
    ml = rl * (sl - ul)
    mr = rr * (sr - ur)
    ss = (pr - pl + ul * ml - ur * mr) / (ml - mr)
    if ss >= 0.0:
        fac = ml / (sl - ss)
        e_star = fac * (el / rl + (ss - ul) * (ss + pl / ml))
        F[face, 0] = rl * ul + sl * (fac - rl)
        F[face, 1] = rl * ul * ul + pl + sl * (fac * ss - rl * ul)
        F[face, 2] = ul * (el + pl) + sl * (e_star - el)
        F[face, 3] = rl * ul * yl + sl * (fac - rl) * yl
    else:
        fac = mr / (sr - ss)
        e_star = fac * (er / rr + (ss - ur) * (ss + pr / mr))
        F[face, 0] = rr * ur + sr * (fac - rr)
        F[face, 1] = rr * ur * ur + pr + sr * (fac * ss - rr * ur)
        F[face, 2] = ur * (er + pr) + sr * (e_star - er)
        F[face, 3] = rr * ur * yr + sr * (fac - rr) * yr


@njit(cache=True)
def sutherland_viscosity(t):
    """Dynamic viscosity of air, Sutherland's law (White 2006, Table 1-2: 1.716e-5 Pa s at
    273.15 K, S = 110.4 K)."""
    return SUTHERLAND_MU_REF * (SUTHERLAND_T_REF + SUTHERLAND_S) / (
        SUTHERLAND_T_REF * math.sqrt(SUTHERLAND_T_REF)) * t * math.sqrt(t) / (t + SUTHERLAND_S)


@njit(cache=True)
def fanning_friction(reynolds, roughness_term):
    """Fanning friction factor: laminar ``16/Re`` below Re = 2300; turbulent Haaland (1983)
    explicit approximation of Colebrook (within about 2 %),
    ``1/sqrt(f_D) = -1.8 log10[(eps/(3.7 D))^1.11 + 6.9/Re]``, ``f = f_D/4``.

    ``roughness_term`` is the per-pipe constant ``(eps/(3.7 D))^1.11``.
    """
    if reynolds < 1.0:
        reynolds = 1.0
    if reynolds < REYNOLDS_LAMINAR:
        return 16.0 / reynolds
    x = 1.8 * math.log10(roughness_term + 6.9 / reynolds)
    return 0.25 / (x * x)


@njit(cache=True, inline="always")
def gas_components(t, gas, tmid):
    """``cp`` and sensible ``h`` of the air and of the burned component at ``T``."""
    rng = 1 if t >= tmid else 0
    cp_a = gas[0, rng, 0] + t * (gas[0, rng, 1] + t * (gas[0, rng, 2] + t * (
        gas[0, rng, 3] + t * gas[0, rng, 4])))
    h_a = t * (gas[0, rng, 5] + t * (gas[0, rng, 6] + t * (gas[0, rng, 7] + t * (
        gas[0, rng, 8] + t * gas[0, rng, 9])))) + gas[0, rng, 10]
    cp_b = gas[1, rng, 0] + t * (gas[1, rng, 1] + t * (gas[1, rng, 2] + t * (
        gas[1, rng, 3] + t * gas[1, rng, 4])))
    h_b = t * (gas[1, rng, 5] + t * (gas[1, rng, 6] + t * (gas[1, rng, 7] + t * (
        gas[1, rng, 8] + t * gas[1, rng, 9])))) + gas[1, rng, 10]
    return cp_a, h_a, cp_b, h_b


@njit(cache=True, inline="always")
def primitives_from_conserved(U, W, i0, n, gas, rgas, tmid, t_tol):
    """Fill the primitives ``W`` of cells ``i0 .. i0+n-1`` from ``U``; returns max ``|u| + c``.

    The temperature follows from ``e(T, Y) = e`` by Newton's method started at the previous
    temperature ``W[i, 4]`` with the component energies and heats stored in ``W[i, 8:12]``; it
    stops when the last correction is below ``t_tol`` [K] (the engine uses 5 K: one iteration per
    step as a rule, whose remaining error ``cv' dT^2 / (2 cv)`` is below 0.01 K; validation runs
    use 1e-9 K). A non-positive density or temperature returns ``-1 - index``.
    """
    smax = 0.0
    ra = rgas[0]
    rb = rgas[1]
    for i in range(i0, i0 + n):
        rho = U[i, 0]
        if not (rho > 0.0):
            return -1.0 - i
        u = U[i, 1] / rho
        y = U[i, 3] / rho
        if y < 0.0:
            y = 0.0
        elif y > 1.0:
            y = 1.0
        e = U[i, 2] / rho - 0.5 * u * u
        t = W[i, 4]
        ea = W[i, 8]
        eb = W[i, 9]
        cva = W[i, 10]
        cvb = W[i, 11]
        cp_a = cva + ra
        cp_b = cvb + rb
        h_a = ea + ra * t
        h_b = eb + rb * t
        for _ in range(50):
            step = (e - ea - y * (eb - ea)) / (cva + y * (cvb - cva))
            t += step
            cp_a, h_a, cp_b, h_b = gas_components(t, gas, tmid)
            ea = h_a - ra * t
            eb = h_b - rb * t
            cva = cp_a - ra
            cvb = cp_b - rb
            if abs(step) <= t_tol:
                break
        if not (t > 0.0):
            return -1.0 - i
        r = ra + y * (rb - ra)
        cp = cp_a + y * (cp_b - cp_a)
        gam = cp / (cp - r)
        c = math.sqrt(gam * r * t)
        W[i, 0] = rho
        W[i, 1] = u
        W[i, 2] = rho * r * t
        W[i, 3] = y
        W[i, 4] = t
        W[i, 5] = gam
        W[i, 6] = c
        W[i, 7] = h_a + y * (h_b - h_a)
        W[i, 8] = ea
        W[i, 9] = eb
        W[i, 10] = cva
        W[i, 11] = cvb
        W[i, 12] = cp
        sm = abs(u) + c
        if sm > smax:
            smax = sm
    return smax


@njit(cache=True)
def init_cell_caloric(W, i0, n, gas, rgas, tmid):
    """Set the stored component energies and heats ``W[i, 8:12]`` at the guess ``W[i, 4]``."""
    for i in range(i0, i0 + n):
        t = W[i, 4]
        cp_a, h_a, cp_b, h_b = gas_components(t, gas, tmid)
        W[i, 8] = h_a - rgas[0] * t
        W[i, 9] = h_b - rgas[1] * t
        W[i, 10] = cp_a - rgas[0]
        W[i, 11] = cp_b - rgas[1]


@njit(cache=True, inline="always")
def face_energy_sound(W, i, rho, u, p, y, rgas):
    """Total energy per volume and sound speed of a reconstructed state of cell ``i``.

    The caloric equation of state is linearised about the cell temperature:
    ``e(T_f, Y_f) = e_a(T_i) + cv_a dT + Y_f (e_b(T_i) - e_a(T_i) + (cv_b - cv_a) dT)`` with
    ``dT = T_f - T_i`` and ``T_f = p/(rho R(Y_f))``; the sound speed uses the cell's ``gamma``.
    Both are exact for a calorically perfect gas.
    """
    t_f = p / (rho * (rgas[0] + y * (rgas[1] - rgas[0])))
    dt = t_f - W[i, 4]
    ea = W[i, 8] + W[i, 10] * dt
    eb = W[i, 9] + W[i, 11] * dt
    e = ea + y * (eb - ea)
    return rho * (e + 0.5 * u * u), math.sqrt(W[i, 5] * p / rho)


@njit(cache=True, inline="always")
def pipe_face_states(W, i0, n, dt, dx, limiter, WL, WR, rgas):
    """MUSCL-Hancock data reconstruction and half-step evolution in primitive variables.

    Toro (2009) §14.4: limited slopes ``Delta`` of ``rho, u, p, Y``; the cell state evolves by
    ``dt/2`` with the quasi-linear primitive equations
    ``rho_t + u rho_x + rho u_x = 0``, ``u_t + u u_x + p_x/rho = 0``,
    ``p_t + rho c^2 u_x + u p_x = 0``, ``Y_t + u Y_x = 0``; ``WL``/``WR`` get the evolved states at
    the left and right face of each cell as ``rho, u, p, Y, rho E, c``. End cells are first order
    (zero slope); a cell whose extrapolated density or pressure would not be positive falls back
    to first order.
    """
    half = 0.5 * dt / dx
    for i in range(i0, i0 + n):
        rho = W[i, 0]
        u = W[i, 1]
        p = W[i, 2]
        y = W[i, 3]
        if i == i0 or i == i0 + n - 1 or limiter == 0:
            dr = 0.0
            du = 0.0
            dp = 0.0
            dy = 0.0
        else:
            dr = limited_slope(rho - W[i - 1, 0], W[i + 1, 0] - rho, limiter)
            du = limited_slope(u - W[i - 1, 1], W[i + 1, 1] - u, limiter)
            dp = limited_slope(p - W[i - 1, 2], W[i + 1, 2] - p, limiter)
            dy = limited_slope(y - W[i - 1, 3], W[i + 1, 3] - y, limiter)
        gp = W[i, 5] * p
        rb = rho - half * (u * dr + rho * du)
        ub = u - half * (u * du + dp / rho)
        pb = p - half * (gp * du + u * dp)
        yb = y - half * u * dy
        if rb - 0.5 * abs(dr) <= 0.0 or pb - 0.5 * abs(dp) <= 0.0:
            rb, ub, pb, yb = rho, u, p, y
            dr = 0.0
            du = 0.0
            dp = 0.0
            dy = 0.0
        for side in range(2):
            sg = -0.5 if side == 0 else 0.5
            rf = rb + sg * dr
            uf = ub + sg * du
            pf = pb + sg * dp
            yf = yb + sg * dy
            if yf < 0.0:
                yf = 0.0
            elif yf > 1.0:
                yf = 1.0
            ef, cf = face_energy_sound(W, i, rf, uf, pf, yf, rgas)
            if side == 0:
                WL[i, 0] = rf
                WL[i, 1] = uf
                WL[i, 2] = pf
                WL[i, 3] = yf
                WL[i, 4] = ef
                WL[i, 5] = cf
            else:
                WR[i, 0] = rf
                WR[i, 1] = uf
                WR[i, 2] = pf
                WR[i, 3] = yf
                WR[i, 4] = ef
                WR[i, 5] = cf


@njit(cache=True, inline="always")
def pipe_interior_fluxes(WL, WR, F, i0, n, f0):
    """HLLC fluxes at the interior faces ``f0+1 .. f0+n-1`` of one pipe."""
    for j in range(1, n):
        a = i0 + j - 1
        b = i0 + j
        hllc_flux(WR[a, 0], WR[a, 1], WR[a, 2], WR[a, 3], WR[a, 4], WR[a, 5],
                  WL[b, 0], WL[b, 1], WL[b, 2], WL[b, 3], WL[b, 4], WL[b, 5], F, f0 + j)


@njit(cache=True, inline="always")
def pipe_update(U, W, F, i0, n, f0, dt, dx, diameter, wall_t, friction_mult, heat_mult,
                roughness_term, gas, rgas, tmid):
    """Conservative update of one pipe with wall friction and wall heat transfer.

    ``U_i += -dt/dx (F_{i+1/2} - F_{i-1/2}) + dt S_i`` with the sources per unit volume
    (paper eq. (2) with ``k_f = 2 f u|u| / D``, Fanning ``f``; Reynolds-Colburn analogy
    ``h = (f/2) rho |u| cp Pr^(-2/3)`` for the wall heat flux, ``Pr``: constants.py):

    ``S = [0, -rho k_f, 4 h (T_w - T) / D, 0]``.

    ``roughness_term = (eps/(3.7 D))^1.11`` (see :func:`fanning_friction`). Returns the heat flow
    *to the wall* integrated over the step per unit area of the pipe cross-section [J/m^2]
    (multiply by the area for joules).
    """
    lam = dt / dx
    q_wall = 0.0
    for j in range(n):
        i = i0 + j
        fl = f0 + j
        fr = fl + 1
        rho = W[i, 0]
        u = W[i, 1]
        t = W[i, 4]
        mom_src = 0.0
        heat_src = 0.0
        if friction_mult > 0.0 or heat_mult > 0.0:
            au = abs(u)
            re = rho * au * diameter / sutherland_viscosity(t)
            f = fanning_friction(re, roughness_term)
            mom_src = -friction_mult * rho * 2.0 * f * u * au / diameter
            if heat_mult > 0.0:
                cp = W[i, 12]
                hcoef = heat_mult * 0.5 * f * rho * au * cp * COLBURN_FACTOR
                heat_src = 4.0 * hcoef * (wall_t - t) / diameter
        U[i, 0] -= lam * (F[fr, 0] - F[fl, 0])
        U[i, 1] -= lam * (F[fr, 1] - F[fl, 1]) - dt * mom_src
        U[i, 2] -= lam * (F[fr, 2] - F[fl, 2]) - dt * heat_src
        U[i, 3] -= lam * (F[fr, 3] - F[fl, 3])
        q_wall -= dt * heat_src * dx
    return q_wall


@njit(cache=True, inline="always")
def wall_flux(W, i, side, F, face):
    """Reflecting wall at a pipe end: zero mass flux, face pressure ``p + s rho c u``."""
    p_face = W[i, 2] + side * W[i, 0] * W[i, 6] * W[i, 1]
    F[face, 0] = 0.0
    F[face, 1] = p_face
    F[face, 2] = 0.0
    F[face, 3] = 0.0


@njit(cache=True, inline="always")
def transmissive_flux(W, U, i, F, face):
    """Zero-gradient (transmissive) boundary: the physical flux of the end cell (Toro §6.3.3)."""
    rho = W[i, 0]
    u = W[i, 1]
    p = W[i, 2]
    F[face, 0] = rho * u
    F[face, 1] = rho * u * u + p
    F[face, 2] = u * (U[i, 2] + p)
    F[face, 3] = rho * u * W[i, 3]


@njit(cache=True)
def all_pipes_primitives(U, W, pipe_int, pipe_real, pipe_smax, gas, rgas, tmid, t_tol):
    """:func:`primitives_from_conserved` for every pipe; returns the smallest ``dx / (|u|+c)``
    or ``-1 - cell`` for a non-physical cell."""
    dt_min = 1e30
    for p in range(pipe_int.shape[0]):
        s = primitives_from_conserved(U, W, pipe_int[p, 0], pipe_int[p, 1], gas, rgas, tmid,
                                      t_tol)
        if s < 0.0:
            return s
        pipe_smax[p] = s
        d = pipe_real[p, 0] / s
        if d < dt_min:
            dt_min = d
    return dt_min


@njit(cache=True)
def all_pipes_advance(U, W, F, WL, WR, pipe_int, pipe_real, dt, limiter, gas, rgas, tmid):
    """MUSCL-Hancock/HLLC update of every pipe (boundary fluxes already in ``F``); returns the
    wall heat of the step [J]."""
    q = 0.0
    for p in range(pipe_int.shape[0]):
        i0 = pipe_int[p, 0]
        n = pipe_int[p, 1]
        f0 = pipe_int[p, 2]
        dx = pipe_real[p, 0]
        pipe_face_states(W, i0, n, dt, dx, limiter, WL, WR, rgas)
        pipe_interior_fluxes(WL, WR, F, i0, n, f0)
        q += pipe_real[p, 1] * pipe_update(U, W, F, i0, n, f0, dt, dx, pipe_real[p, 2],
                                           pipe_real[p, 3], pipe_real[p, 4], pipe_real[p, 5],
                                           pipe_real[p, 6], gas, rgas, tmid)
    return q


@njit(cache=True)
def run_single_pipe(U, W, dx, diameter, wall_t, friction_mult, heat_mult, roughness_term,
                    bc_left, bc_right, t_end, cfl, limiter, gas, rgas, tmid,
                    probe_cell, probe_every, probe_t, probe_p, max_steps, t_tol):
    """Advance one pipe with wall (0) or transmissive (1) ends to ``t_end`` (validation runs).

    Records ``(t, p[probe_cell])`` every ``probe_every`` steps into ``probe_t``/``probe_p``.
    Returns ``(t, steps, n_probe, status)``; status 0 ok, 1 non-physical state, 2 step limit.
    """
    n = U.shape[0]
    F = np.zeros((n + 1, 4))
    WL = np.zeros((n, 6))
    WR = np.zeros((n, 6))
    t = 0.0
    steps = 0
    n_probe = 0
    init_cell_caloric(W, 0, n, gas, rgas, tmid)
    smax = primitives_from_conserved(U, W, 0, n, gas, rgas, tmid, 1e-9)
    if smax < 0.0:
        return t, steps, n_probe, 1
    while t < t_end * (1.0 - 1e-14):
        if steps >= max_steps:
            return t, steps, n_probe, 2
        dt = cfl * dx / smax
        if t + dt > t_end:
            dt = t_end - t
        if bc_left == 0:
            wall_flux(W, 0, -1.0, F, 0)
        else:
            transmissive_flux(W, U, 0, F, 0)
        if bc_right == 0:
            wall_flux(W, n - 1, 1.0, F, n)
        else:
            transmissive_flux(W, U, n - 1, F, n)
        pipe_face_states(W, 0, n, dt, dx, limiter, WL, WR, rgas)
        pipe_interior_fluxes(WL, WR, F, 0, n, 0)
        pipe_update(U, W, F, 0, n, 0, dt, dx, diameter, wall_t, friction_mult, heat_mult,
                    roughness_term, gas, rgas, tmid)
        t += dt
        steps += 1
        smax = primitives_from_conserved(U, W, 0, n, gas, rgas, tmid, t_tol)
        if smax < 0.0:
            return t, steps, n_probe, 1
        if probe_every > 0 and steps % probe_every == 0 and n_probe < probe_t.shape[0]:
            probe_t[n_probe] = t
            probe_p[n_probe] = W[probe_cell, 2]
            n_probe += 1
    return t, steps, n_probe, 0
