"""One-dimensional finite-volume pipes: mass, momentum with wall friction (paper eq. (2)), energy.

Each pipe of constant cross-section ``A`` is divided into ``n`` cells of length ``dx``. The
conserved variables per unit volume ``U = [rho, rho u, rho E, rho Y]`` (``E = e + u^2/2``,
sensible internal energy ``e`` of the two-component gas of :mod:`.gas`, burned mass fraction
``Y``) obey

.. math::

    \\partial_t U + \\partial_x F(U) = S,\\qquad
    F = [\\rho u,\\ \\rho u^2 + p,\\ u(\\rho E + p),\\ \\rho u Y],\\qquad
    S = [0,\\ -\\rho k_f,\\ \\dot q_w,\\ 0],

which for constant ``A`` is paper eq. (2) (``d(rho A w)/dt + d(rho A w^2)/dx + d(pA)/dx =
-rho A k_f``) plus mass, energy and species conservation. Friction: ``k_f = 2 f u|u| / D`` with the
Fanning factor ``f`` (laminar ``16/Re``, turbulent Haaland 1983); wall heat by the
Reynolds-Colburn analogy.

Scheme: MUSCL-Hancock (Toro 2009, "Riemann Solvers and Numerical Methods for Fluid Dynamics",
3rd ed., §14.4; primitive-variable version) with the HLLC approximate Riemann solver (Toro §10.4)
and Davis wave-speed estimates; slope limiters minmod or van Leer. Second order in space and time
for smooth flow; the time step follows the CFL condition ``dt = CFL dx / max(|u| + c)``.

This module holds the plain numpy reference of the scheme (vectorised over cells) and
:func:`simulate_pipe`, which runs a single pipe with wall or transmissive ends through either the
compiled kernel (``drivetrain.engine._kernels``) or this reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.engine import _kernels as K
from drivetrain.engine.constants import (
    COLBURN_FACTOR,
    REYNOLDS_LAMINAR,
    SUTHERLAND_MU_REF,
    SUTHERLAND_S,
    SUTHERLAND_T_REF,
)
from drivetrain.engine.gas import GasModel

LIMITERS = {"none": 0, "minmod": 1, "vanleer": 2}
BOUNDARIES = {"wall": 0, "transmissive": 1}


# ------------------------------------------------------------------------------------------------
# numpy reference of the scheme
# ------------------------------------------------------------------------------------------------


def conserved_from_primitive(rho, u, p, y, gas: GasModel) -> np.ndarray:
    """``U = [rho, rho u, rho E, rho Y]`` from primitive profiles (arrays of one length)."""
    rho, u, p, y = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (rho, u, p, y)))
    r = gas.gas_constant(y)
    t = p / (rho * r)
    e = gas.h(t, y) - r * t
    return np.stack([rho, rho * u, rho * (e + 0.5 * u * u), rho * y], axis=1)


def component_caloric(t: np.ndarray, gas: GasModel) -> np.ndarray:
    """``[e_air, e_burned, cv_air, cv_burned]`` at ``T`` (columns 8..11 of ``W``)."""
    ra, rb = gas.gas_constants
    return np.stack([gas.h(t, 0.0) - ra * t, gas.h(t, 1.0) - rb * t, gas.cp(t, 0.0) - ra,
                     gas.cp(t, 1.0) - rb], axis=-1)


def primitives_reference(U: np.ndarray, W_prev: np.ndarray, gas: GasModel,
                         t_tol: float) -> np.ndarray:
    """Cell primitives ``W`` (13 columns, see ``_kernels``) from ``U`` (numpy reference).

    Newton's method on ``e(T, Y) = e`` from the previous temperature and stored component
    energies, each cell stopping once its last correction is at most ``t_tol`` [K].
    """
    ra, rb = gas.gas_constants
    rho = U[:, 0]
    u = U[:, 1] / rho
    y = np.clip(U[:, 3] / rho, 0.0, 1.0)
    e = U[:, 2] / rho - 0.5 * u * u
    t = W_prev[:, 4].copy()
    cal = W_prev[:, 8:12].copy()
    active = np.ones(t.shape, dtype=bool)
    for _ in range(50):
        ea, eb, cva, cvb = cal[active].T
        ya = y[active]
        step = (e[active] - ea - ya * (eb - ea)) / (cva + ya * (cvb - cva))
        t[active] += step
        cal[active] = component_caloric(t[active], gas)
        done = np.abs(step) <= t_tol
        idx = np.nonzero(active)[0]
        active[idx[done]] = False
        if not active.any():
            break
    r = ra + y * (rb - ra)
    cp = (cal[:, 2] + ra) + y * ((cal[:, 3] + rb) - (cal[:, 2] + ra))
    gam = cp / (cp - r)
    h_a = cal[:, 0] + ra * t
    h_b = cal[:, 1] + rb * t
    return np.column_stack([rho, u, rho * r * t, y, t, gam, np.sqrt(gam * r * t),
                            h_a + y * (h_b - h_a), cal, cp])


def initial_primitives(U: np.ndarray, t_guess: np.ndarray, gas: GasModel) -> np.ndarray:
    """Exact primitives (Newton to 1e-9 K) from a temperature guess."""
    W = np.zeros((U.shape[0], 13))
    W[:, 4] = t_guess
    W[:, 8:12] = component_caloric(np.asarray(t_guess, dtype=float), gas)
    return primitives_reference(U, W, gas, 1e-9)


def _limited(dm: np.ndarray, dp: np.ndarray, limiter: int) -> np.ndarray:
    if limiter == 0:
        return np.zeros_like(dm)
    same = dm * dp > 0.0
    if limiter == 1:
        out = np.where(np.abs(dm) < np.abs(dp), dm, dp)
    else:
        with np.errstate(divide="ignore", invalid="ignore"):
            out = 2.0 * dm * dp / (dm + dp)
    return np.where(same, out, 0.0)


def _face_energy_sound(W: np.ndarray, state: np.ndarray, gas: GasModel):
    """Linearised caloric EOS about each cell's temperature (see ``_kernels.face_energy_sound``)."""
    rho, u, p, y = state.T
    t_f = p / (rho * gas.gas_constant(y))
    dt = t_f - W[:, 4]
    ea = W[:, 8] + W[:, 10] * dt
    eb = W[:, 9] + W[:, 11] * dt
    e = ea + y * (eb - ea)
    return rho * (e + 0.5 * u * u), np.sqrt(W[:, 5] * p / rho)


def face_states_reference(W: np.ndarray, dt: float, dx: float, limiter: int, gas: GasModel):
    """MUSCL-Hancock evolved face states ``(WL, WR)``: ``rho, u, p, Y, rho E, c`` per cell."""
    n = W.shape[0]
    prim = W[:, 0:4]
    slopes = np.zeros((n, 4))
    if limiter and n > 2:
        slopes[1:-1] = _limited(prim[1:-1] - prim[:-2], prim[2:] - prim[1:-1], limiter)
    rho, u, p, y = prim.T
    dr, du, dp, dy = slopes.T
    half = 0.5 * dt / dx
    rb = rho - half * (u * dr + rho * du)
    ub = u - half * (u * du + dp / rho)
    pb = p - half * (W[:, 5] * p * du + u * dp)
    yb = y - half * u * dy
    bad = (rb - 0.5 * np.abs(dr) <= 0.0) | (pb - 0.5 * np.abs(dp) <= 0.0)
    evolved = np.stack([rb, ub, pb, yb], axis=1)
    evolved[bad] = prim[bad]
    slopes[bad] = 0.0
    out = []
    for sign in (-0.5, 0.5):
        state = evolved + sign * slopes
        state[:, 3] = np.clip(state[:, 3], 0.0, 1.0)
        energy, sound = _face_energy_sound(W, state, gas)
        out.append(np.column_stack([state, energy, sound]))
    return out[0], out[1]


def hllc_reference(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """HLLC fluxes (Toro §10.4, Davis wave speeds) for arrays of ``rho, u, p, Y, rho E, c``."""
    rl, ul, pl, yl, el, cl = left.T
    rr, ur, pr, yr, er, cr = right.T
    sl = np.minimum(ul - cl, ur - cr)
    sr = np.maximum(ul + cl, ur + cr)
    ml = rl * (sl - ul)
    mr = rr * (sr - ur)
    ss = (pr - pl + ul * ml - ur * mr) / (ml - mr)
    fl = np.stack([rl * ul, rl * ul * ul + pl, ul * (el + pl), rl * ul * yl], axis=1)
    fr = np.stack([rr * ur, rr * ur * ur + pr, ur * (er + pr), rr * ur * yr], axis=1)
    facl = ml / (sl - ss)
    facr = mr / (sr - ss)
    estl = facl * (el / rl + (ss - ul) * (ss + pl / ml))
    estr = facr * (er / rr + (ss - ur) * (ss + pr / mr))
    fsl = fl + sl[:, None] * np.stack([facl - rl, facl * ss - rl * ul, estl - el,
                                       (facl - rl) * yl], axis=1)
    fsr = fr + sr[:, None] * np.stack([facr - rr, facr * ss - rr * ur, estr - er,
                                       (facr - rr) * yr], axis=1)
    flux = np.where((ss >= 0.0)[:, None], fsl, fsr)
    flux = np.where((sl >= 0.0)[:, None], fl, flux)
    return np.where((sr <= 0.0)[:, None], fr, flux)


def roughness_term(relative_roughness: float) -> float:
    """``(eps/(3.7 D))^1.11`` of the Haaland formula."""
    return (relative_roughness / 3.7) ** 1.11


def fanning_friction_factor(reynolds, relative_roughness=0.0) -> np.ndarray:
    """Fanning friction factor: laminar ``16/Re`` below Re = 2300, Haaland (1983) above."""
    re = np.maximum(np.asarray(reynolds, dtype=float), 1.0)
    x = 1.8 * np.log10(roughness_term(relative_roughness) + 6.9 / re)
    return np.where(re < REYNOLDS_LAMINAR, 16.0 / re, 0.25 / (x * x))


def sutherland_viscosity(t) -> np.ndarray:
    """Dynamic viscosity of air [Pa s] (White 2006, Table 1-2)."""
    t = np.asarray(t, dtype=float)
    return (SUTHERLAND_MU_REF * (t / SUTHERLAND_T_REF) ** 1.5 * (SUTHERLAND_T_REF + SUTHERLAND_S)
            / (t + SUTHERLAND_S))


def update_reference(U: np.ndarray, W: np.ndarray, F: np.ndarray, dt: float, dx: float,
                     diameter: float, wall_temperature: float, friction_mult: float,
                     heat_mult: float, relative_roughness: float, gas: GasModel):
    """Conservative update with friction and wall-heat sources; returns ``(U_new, q_wall)``."""
    rho, u, t = W[:, 0], W[:, 1], W[:, 4]
    src = np.zeros_like(U)
    if friction_mult > 0.0 or heat_mult > 0.0:
        au = np.abs(u)
        f = fanning_friction_factor(rho * au * diameter / sutherland_viscosity(t),
                                    relative_roughness)
        src[:, 1] = -friction_mult * rho * 2.0 * f * u * au / diameter
        if heat_mult > 0.0:
            cp = W[:, 12]
            h = heat_mult * 0.5 * f * rho * au * cp * COLBURN_FACTOR
            src[:, 2] = 4.0 * h * (wall_temperature - t) / diameter
    new = U - dt / dx * (F[1:] - F[:-1]) + dt * src
    return new, float(-np.sum(dt * src[:, 2] * dx))


def boundary_flux_reference(W: np.ndarray, U: np.ndarray, kind: int, side: int) -> np.ndarray:
    """Wall (0) or transmissive (1) face flux of the end cell on ``side`` (-1 left, +1 right)."""
    i = 0 if side < 0 else -1
    rho, u, p, y = W[i, 0], W[i, 1], W[i, 2], W[i, 3]
    if kind == 0:
        return np.array([0.0, p + side * rho * W[i, 6] * u, 0.0, 0.0])
    return np.array([rho * u, rho * u * u + p, u * (U[i, 2] + p), rho * u * y])


# ------------------------------------------------------------------------------------------------
# single-pipe simulation (validation)
# ------------------------------------------------------------------------------------------------


@dataclass
class PipeSolution:
    """Final state of a single-pipe run.

    Attributes
    ----------
    x : cell centres [m];  U : conserved state;  W : primitives (see module doc)
    t : time reached [s];  steps : number of time steps
    probe_t, probe_p : pressure history of the probe cell [s], [Pa]
    """

    x: np.ndarray
    U: np.ndarray
    W: np.ndarray
    t: float
    steps: int
    dx: float
    area: float
    probe_t: np.ndarray
    probe_p: np.ndarray

    @property
    def rho(self) -> np.ndarray:
        return self.W[:, 0]

    @property
    def u(self) -> np.ndarray:
        return self.W[:, 1]

    @property
    def p(self) -> np.ndarray:
        return self.W[:, 2]

    @property
    def temperature(self) -> np.ndarray:
        return self.W[:, 4]

    def mass(self) -> float:
        """Total mass in the pipe [kg]."""
        return float(np.sum(self.U[:, 0]) * self.dx * self.area)

    def energy(self) -> float:
        """Total (sensible internal + kinetic) energy in the pipe [J]."""
        return float(np.sum(self.U[:, 2]) * self.dx * self.area)


def simulate_pipe(rho, u, p, y=0.0, *, length: float, t_end: float, gas: GasModel,
                  diameter: float = 0.05, bc: tuple[str, str] = ("wall", "wall"),
                  cfl: float = 0.9, limiter: str = "vanleer", friction: float = 0.0,
                  heat_transfer: float = 0.0, wall_temperature: float = 300.0,
                  relative_roughness: float = 0.0, backend: str = "kernel",
                  probe_cell: int = 0, probe_every: int = 0, max_steps: int = 10_000_000,
                  t_tol: float = 1e-9) -> PipeSolution:
    """Run one constant-area pipe from the given primitive profiles to ``t_end``.

    Parameters
    ----------
    rho, u, p, y
        Initial cell values (arrays of the cell count, or scalars broadcast to it via ``rho``).
    length, diameter
        Pipe length and diameter [m].
    bc
        End conditions ``"wall"`` (reflecting) or ``"transmissive"`` (zero gradient).
    friction, heat_transfer
        Multipliers of wall friction and wall heat transfer (0 switches them off).
    backend
        ``"kernel"`` (numba) or ``"reference"`` (numpy).
    probe_cell, probe_every
        Record the probe cell's pressure every ``probe_every`` steps (0: never).
    t_tol
        Newton tolerance of the cell temperatures [K].
    """
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    n = rho.size
    u, p, y = (np.broadcast_to(np.asarray(a, dtype=float), (n,)).copy() for a in (u, p, y))
    dx = length / n
    area = np.pi * diameter**2 / 4.0
    U = conserved_from_primitive(rho, u, p, y, gas)
    W = np.zeros((n, 13))
    W[:, 4] = p / (rho * gas.gas_constant(y))
    lim = LIMITERS[limiter]
    bl, br = BOUNDARIES[bc[0]], BOUNDARIES[bc[1]]
    n_probe_max = 0 if probe_every <= 0 else 1_000_000
    probe_t = np.zeros(max(n_probe_max, 1))
    probe_p = np.zeros(max(n_probe_max, 1))
    if backend == "kernel":
        gas_arr, rgas, tmid = gas.kernel_arrays()
        t, steps, n_probe, status = K.run_single_pipe(
            U, W, dx, diameter, wall_temperature, friction, heat_transfer,
            roughness_term(relative_roughness),
            bl, br, t_end, cfl, lim, gas_arr, rgas, tmid, probe_cell, probe_every,
            probe_t, probe_p, max_steps, t_tol)
        if status != 0:
            raise RuntimeError(f"pipe run failed with status {status} at t = {t:.6g} s")
    elif backend == "reference":
        t, steps, n_probe = 0.0, 0, 0
        W = initial_primitives(U, W[:, 4], gas)
        while t < t_end * (1.0 - 1e-14):
            smax = float(np.max(np.abs(W[:, 1]) + W[:, 6]))
            dt = min(cfl * dx / smax, t_end - t)
            F = np.zeros((n + 1, 4))
            F[0] = boundary_flux_reference(W, U, bl, -1)
            F[-1] = boundary_flux_reference(W, U, br, +1)
            wl, wr = face_states_reference(W, dt, dx, lim, gas)
            F[1:-1] = hllc_reference(wr[:-1], wl[1:])
            U, _ = update_reference(U, W, F, dt, dx, diameter, wall_temperature, friction,
                                    heat_transfer, relative_roughness, gas)
            t += dt
            steps += 1
            W = primitives_reference(U, W, gas, t_tol)
            if probe_every > 0 and steps % probe_every == 0:
                probe_t[n_probe] = t
                probe_p[n_probe] = W[probe_cell, 2]
                n_probe += 1
            if steps >= max_steps:
                raise RuntimeError("step limit reached")
    else:
        raise ValueError(f"unknown backend {backend!r}")
    x = (np.arange(n) + 0.5) * dx
    return PipeSolution(x=x, U=U, W=W, t=float(t), steps=int(steps), dx=dx, area=area,
                        probe_t=probe_t[:n_probe].copy(), probe_p=probe_p[:n_probe].copy())
