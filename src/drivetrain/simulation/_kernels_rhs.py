"""Compiled right-hand side ``f(t, y)`` of the drivetrain (the physics of
:mod:`drivetrain.simulation._kernels`, whose module docstring gives the equations and the packed
layout): the road and tire forces (paper eq. (3)-(5)), the spring laws (linear, backlash,
Jenkins friction, torque-angle curve) in their frozen modes, the energy-ledger rates and
:func:`evaluate`. The readable numpy version is :mod:`drivetrain.simulation.reference`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.simulation._kernels import (
    IP_CAP_PTR,
    IP_CAP_T,
    IP_CAP_V,
    IP_CH_ANGLE,
    IP_CH_FRIC,
    IP_CH_PTR,
    IP_CH_TORQUE,
    IP_DAMPING,
    IP_DRV_MAP,
    IP_FR_D,
    IP_FR_DOF,
    IP_FR_K,
    IP_FR_KAPPA,
    IP_FR_SPRING,
    IP_G_IDX,
    IP_G_PTR,
    IP_G_VAL,
    IP_GT_IDX,
    IP_GT_PTR,
    IP_GT_VAL,
    IP_HAS_VEHICLE,
    IP_K_ENG,
    IP_KIND,
    IP_LASH_HALF,
    IP_M,
    IP_MASS_DIAG,
    IP_MINV,
    IP_N,
    IP_N_DRV,
    IP_N_FRIC,
    IP_N_LASH,
    IP_N_LED,
    IP_NU,
    IP_NW,
    IP_REF,
    IP_STIFFNESS,
    IP_W_IDX,
    IP_W_PTR,
    IP_W_VAL,
    LAW_CLUTCH,
    LAW_LASH,
    LAW_LINEAR,
    O_TIRE,
    V_CG_HEIGHT,
    V_CG_TO_FRONT_AXLE,
    V_DRAG_FACTOR,
    V_INV_EQUIVALENT_MASS,
    V_INV_N_DRIVEN,
    V_INV_WHEELBASE,
    V_MASS_RATIO,
    V_REAR_DRIVEN,
    V_ROLLING_RESISTANCE,
    V_SPEED_FLOOR,
    V_WEIGHT_GRADE,
    V_WEIGHT_NORMAL,
    W_LOW_SPEED,
    W_LOW_SPEED_DAMPING,
    W_RADIUS,
    W_RELAXATION_LENGTH,
    W_SLIP_SPEED_FLOOR,
    drive_speed,
    torque_at,
)

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


@njit(cache=True, inline="always")
def road_terms(v, fp):
    """Drag, rolling resistance, climbing force [N] and the load coefficients (A, B) of the
    driven axle, ``F_load = A + B F_x`` (:mod:`drivetrain.chassis.longitudinal`)."""
    drag = 0.5 * fp[V_DRAG_FACTOR] * v * abs(v)
    w_cos = fp[V_WEIGHT_NORMAL]
    roll = fp[V_ROLLING_RESISTANCE] * w_cos * v / max(abs(v), fp[V_SPEED_FLOOR])
    climb = fp[V_WEIGHT_GRADE]
    ratio = fp[V_MASS_RATIO]
    h = fp[V_CG_HEIGHT]
    rear_a = (w_cos * fp[V_CG_TO_FRONT_AXLE]
              + h * ((1.0 - ratio) * (drag + climb) - ratio * roll)) * fp[V_INV_WHEELBASE]
    rear_b = h * ratio * fp[V_INV_WHEELBASE]
    if fp[V_REAR_DRIVEN] > 0.5:
        return drag, roll, climb, rear_a, rear_b
    return drag, roll, climb, w_cos - rear_a, -rear_b


@njit(cache=True, inline="always")
def mf_load_terms(load, fp, o_b):
    """Load-dependent terms of the magic formula at tire load ``load`` [N]:
    ``(fz, D, dD, B, dB, E, dE)`` with ``fz`` in kN and derivatives per kN; ``fp[o_b + i]`` is
    the coefficient ``b_i`` (:data:`TIRE_FIELDS`)."""
    fz = load / 1000.0
    c = fp[o_b]
    d = (fp[o_b + 1] * fz + fp[o_b + 2]) * fz
    dd = 2.0 * fp[o_b + 1] * fz + fp[o_b + 2]
    ex = math.exp(-fp[o_b + 5] * fz)
    bcd = (fp[o_b + 3] * fz * fz + fp[o_b + 4] * fz) * ex
    dbcd = (2.0 * fp[o_b + 3] * fz + fp[o_b + 4]) * ex - fp[o_b + 5] * bcd
    bb = bcd / (c * d)
    dbb = (dbcd * d - bcd * dd) / (c * d * d)
    e = fp[o_b + 6] * fz * fz + fp[o_b + 7] * fz + fp[o_b + 8]
    de = 2.0 * fp[o_b + 6] * fz + fp[o_b + 7]
    return fz, d, dd, bb, dbb, e, de


@njit(cache=True, inline="always")
def mf_slip_terms(s, fz, d, dd, bb, dbb, e, de, c, b9, b10, b11, b12):
    """Force [N], dF/ds [N], dF/dF_z [1] from the load terms of :func:`mf_load_terms`."""
    x = 100.0 * s + b9 * fz + b10
    bx = bb * x
    atan_bx = math.atan(bx)
    phi = bx - e * (bx - atan_bx)
    psi = c * math.atan(phi)
    sin_psi = math.sin(psi)
    force = d * sin_psi + b11 * fz + b12
    # cos(psi) from sin(psi): |psi| < C pi / 2 and cos < 0 only beyond pi/2
    cos_psi = math.sqrt(max(1.0 - sin_psi * sin_psi, 0.0))
    if abs(psi) > 0.5 * math.pi:
        cos_psi = -cos_psi
    common = d * cos_psi * c / (1.0 + phi * phi)
    q = (1.0 - e) + e / (1.0 + bx * bx)
    dphi_dx = bb * q
    df_ds = 100.0 * common * dphi_dx
    df_dfz = (dd * sin_psi + common * (x * q * dbb - (bx - atan_bx) * de + dphi_dx * b9)
              + b11) / 1000.0
    return force, df_ds, df_dfz


@njit(cache=True)
def magic_formula(s, load, b):
    """Force [N], dF/ds [N], dF/dF_z [1] of the Pacejka-Bakker formula (see drivetrain.tires);
    ``b`` the 13 coefficients."""
    if load <= 1e-9:
        return 0.0, 0.0, 0.0
    fz, d, dd, bb, dbb, e, de = mf_load_terms(load, b, 0)
    return mf_slip_terms(s, fz, d, dd, bb, dbb, e, de, b[0], b[9], b[10], b[11], b[12])


@njit(cache=True, inline="always")
def tread_rate(rw, v, u, fp):
    """``du/dt = (r omega - v) - |v| u / sigma``: the tread deflection ``u = sigma kappa'`` of
    the first-order relaxation of the slip (Pacejka, *Tyre and Vehicle Dynamics*, ch. 7/8:
    ``sigma dkappa'/dt + |V_x| kappa' = -V_sx``); at standstill the tread is a spring."""
    return (rw - v) - abs(v) * u / fp[W_RELAXATION_LENGTH]


@njit(cache=True)
def relaxed_slip(rw, v, u, fp):
    """The slip that enters the magic formula with relaxation: ``(u + tau f(|v|) du/dt) /
    sigma``; the damping of the tread deflection rate fades in below the low speed ``V_low``
    with ``f = (1 + cos(pi |v| / V_low)) / 2`` (the MF-Tyre low-speed damping, which makes the
    tire a damped spring at standstill; ``VXLOW = 1 m/s`` in MF tire files)."""
    du = tread_rate(rw, v, u, fp)
    av = abs(v)
    low = fp[W_LOW_SPEED]
    fade = 0.5 * (1.0 + math.cos(math.pi * av / low)) if av < low else 0.0
    return (u + fp[W_LOW_SPEED_DAMPING] * fade * du) / fp[W_RELAXATION_LENGTH]


@njit(cache=True, inline="always")
def tire_forces(y, ip, fp, work):
    """Slips, forces and the driven-axle load with eq. (5) solved by Newton's method.

    All driven tires carry the same load ``F_load / n_driven``, so the load terms of the formula
    are evaluated once per iteration. Newton converges quadratically (the load enters the force
    only weakly: ``|g''/2g'|`` is about 1e-6 per N for passenger-car tires); the iteration stops
    when the correction is below ``1e-4 (1 + F_load)`` N and the forces are then moved to the
    corrected load to first order, which leaves an error of second order in that correction
    (below 1e-6 N). Inside the integrator the previous solution (``work`` slot after the
    extras) is the starting guess, so one iteration usually suffices; a fresh ``work`` filled
    with NaN starts from the load without tire forces. The result agrees with the exact root to
    far below the integration tolerance either way.

    Writes per tire into ``work`` (slip, force, dF/ds, dF/dF_z at offsets ``m + n``,
    ``m + n + nw``, ...); returns ``(axle_load, total_force, g')`` with
    ``g' = 1 - B sum(dF/dF_z) / n_driven`` at the solution.
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    radius = fp[W_RADIUS]
    floor = fp[W_SLIP_SPEED_FLOOR]
    w_slip = m + n
    w_f = w_slip + nw
    w_fs = w_f + nw
    w_fz = w_fs + nw
    v = y[m + n]
    p_w = ip[IP_W_PTR]
    i_w = ip[IP_W_IDX]
    o_w = ip[IP_W_VAL]
    for i in range(nw):
        om = 0.0
        for p in range(ip[p_w + i], ip[p_w + i + 1]):
            om += fp[o_w + p] * y[m + ip[i_w + p]]
        rw = radius * om
        if ip[IP_NU] > 0:
            work[w_slip + i] = relaxed_slip(rw, v, y[m + n + 1 + i], fp)
        else:
            work[w_slip + i] = (rw - v) / max(abs(rw), floor)
    drag, roll, climb, a_load, b_load = road_terms(v, fp)
    work[m + n + 4 * nw + 5] = drag + roll + climb
    inv_nd = fp[V_INV_N_DRIVEN]
    c = fp[O_TIRE]
    b9 = fp[O_TIRE + 9]
    b10 = fp[O_TIRE + 10]
    b11 = fp[O_TIRE + 11]
    b12 = fp[O_TIRE + 12]
    w_last = m + n + 4 * nw + 4
    load = work[w_last]
    if not load > 0.0:  # cold start (NaN or no load yet): the load without the tire forces
        load = max(a_load, 0.0)
    gp = 1.0
    for _ in range(30):
        total = 0.0
        dsum = 0.0
        if load * inv_nd > 1e-9:
            fz, d, dd, bb, dbb, e, de = mf_load_terms(load * inv_nd, fp, O_TIRE)
            for i in range(nw):
                if i > 0 and work[w_slip + i] == work[w_slip + i - 1]:
                    # the same slip (a symmetric axle): the same numbers, bit for bit
                    f = work[w_f + i - 1]
                    fs = work[w_fs + i - 1]
                    fzz = work[w_fz + i - 1]
                else:
                    f, fs, fzz = mf_slip_terms(work[w_slip + i], fz, d, dd, bb, dbb, e, de, c,
                                               b9, b10, b11, b12)
                work[w_f + i] = f
                work[w_fs + i] = fs
                work[w_fz + i] = fzz
                total += f
                dsum += fzz
        else:
            for i in range(nw):
                work[w_f + i] = 0.0
                work[w_fs + i] = 0.0
                work[w_fz + i] = 0.0
        g = load - a_load - b_load * total
        gp = 1.0 - b_load * dsum * inv_nd
        new = load - g / gp
        if new < 0.0:
            new = 0.0
        step = new - load
        if abs(step) <= 1e-4 * (1.0 + abs(load)):
            total = 0.0
            for i in range(nw):
                work[w_f + i] += work[w_fz + i] * step * inv_nd
                total += work[w_f + i]
            work[w_last] = new
            return new, total, gp
        load = new
    total = 0.0
    for i in range(nw):
        total += work[w_f + i]
    work[w_last] = load
    return load, total, gp


@njit(cache=True)
def twist_rate(k, y, ip, fp, wp):
    """``dz_k/dt = (G w)_k + d_k omega_p`` of spring ``k`` (``wp`` = :func:`drive_speed`)."""
    m = ip[IP_M]
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    rate = 0.0
    for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
        rate += fp[o_val + p] * y[m + ip[p_idx + p]]
    if ip[IP_N_DRV] > 0:
        rate += fp[ip[IP_DRV_MAP] + k] * wp
    return rate


@njit(cache=True, inline="always")
def capacity(j, t, y, ip, fp):
    """Kinetic capacity [N*m] of friction element ``j``: its table at ``t`` (piecewise linear,
    held beyond the ends) plus ``kappa omega^2`` (arc-spring friction grows with the
    centrifugal force, ``omega`` the speed of the coordinate ``fr_dof``)."""
    lo = ip[ip[IP_CAP_PTR] + j] + ip[IP_CAP_T]
    hi = ip[ip[IP_CAP_PTR] + j + 1] + ip[IP_CAP_T] - 1
    dv = ip[IP_CAP_V] - ip[IP_CAP_T]  # the values sit at this offset from their times
    if t <= fp[lo]:
        cap = fp[lo + dv]
    elif t >= fp[hi]:
        cap = fp[hi + dv]
    else:
        i = lo
        while fp[i + 1] <= t:  # short tables (an engagement ramp): a linear search
            i += 1
        cap = fp[i + dv] + (fp[i + 1 + dv] - fp[i + dv]) * (t - fp[i]) / (fp[i + 1] - fp[i])
    om = y[ip[IP_M] + ip[ip[IP_FR_DOF] + j]]
    return cap + fp[ip[IP_FR_KAPPA] + j] * om * om


@njit(cache=True, inline="always")
def capacity_rate(j, t, y, domega, ip, fp):
    """``dT_k/dt`` [N*m/s] of friction element ``j``: the slope of its table at ``t`` (the
    right-hand slope at a knot, 0 beyond the ends) plus ``2 kappa omega domega/dt``."""
    lo = ip[ip[IP_CAP_PTR] + j] + ip[IP_CAP_T]
    hi = ip[ip[IP_CAP_PTR] + j + 1] + ip[IP_CAP_T] - 1
    dv = ip[IP_CAP_V] - ip[IP_CAP_T]
    slope = 0.0
    if hi > lo and fp[lo] <= t < fp[hi]:
        i = lo
        while fp[i + 1] <= t:
            i += 1
        slope = (fp[i + 1 + dv] - fp[i + dv]) / (fp[i + 1] - fp[i])
    om = y[ip[IP_M] + ip[ip[IP_FR_DOF] + j]]
    return slope + 2.0 * fp[ip[IP_FR_KAPPA] + j] * om * domega


@njit(cache=True)
def friction_torque(j, t, y, rate, modes, ip, fp):
    """Torque of Jenkins element ``j``: stuck ``k_f e + d_f dz/dt`` (the slider holds, the
    series spring and damper carry it), slipping ``s T_k(t, omega)``."""
    md = modes[ip[IP_N_LASH] + j]
    if md == 0:
        e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
        return fp[ip[IP_FR_K] + j] * e + fp[ip[IP_FR_D] + j] * rate
    return md * capacity(j, t, y, ip, fp)


@njit(cache=True, inline="always")
def deflection_rate(j, t, y, rate, domega, md, ip, fp):
    """``de/dt`` of the series spring of friction element ``j`` in mode ``md``.

    Stuck: ``dz/dt`` (the slider holds). Slipping, the slider moves so that the element torque
    is the kinetic capacity: with a series damper ``k_f e + d_f de/dt = s T_k`` gives
    ``de/dt = (s T_k - k_f e) / d_f``; without one ``e = s T_k / k_f`` and ``de/dt = s
    (dT_k/dt) / k_f`` (:func:`capacity_rate`, ``domega`` the acceleration of the coordinate
    whose speed sets ``kappa omega^2``)."""
    if md == 0:
        return rate
    kf = fp[ip[IP_FR_K] + j]
    df = fp[ip[IP_FR_D] + j]
    if df > 0.0:
        e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
        return (md * capacity(j, t, y, ip, fp) - kf * e) / df
    return md * capacity_rate(j, t, y, domega, ip, fp) / kf


@njit(cache=True, inline="always")
def spring_torque(k, kind, t, y, rate, modes, ip, fp):
    """Torque of a non-linear spring ``k`` (law ``kind`` != :data:`LAW_LINEAR`).

    Backlash (Modelica ``ElastoBacklash2``, no tension in contact): ``c (z - b) + d dz/dt`` on the
    positive flank, ``c (z + b) + d dz/dt`` on the negative one, zero in the gap; the contact
    ends when that torque reaches zero (:func:`margins`). Clutch: :func:`friction_torque`.
    Curve: the line of the segment of its mode (the knees are events), plus ``d dz/dt`` plus the
    parallel friction element. The friction law is written out here rather than calling
    :func:`friction_torque` (each call of a compiled function with array arguments costs
    reference counting on the hot path)."""
    e = ip[ip[IP_REF] + k]
    z = y[k]
    if kind == LAW_LASH:
        md = modes[e]
        if md == 0:
            return 0.0
        b = fp[ip[IP_LASH_HALF] + e]
        return fp[ip[IP_STIFFNESS] + k] * (z - md * b) + fp[ip[IP_DAMPING] + k] * rate
    nl = ip[IP_N_LASH]
    o_e = ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU]
    if kind == LAW_CLUTCH:
        md = modes[nl + e]
        if md == 0:
            return fp[ip[IP_FR_K] + e] * y[o_e + e] + fp[ip[IP_FR_D] + e] * rate
        return md * capacity(e, t, y, ip, fp)
    i = ip[ip[IP_CH_PTR] + e] + modes[nl + ip[IP_N_FRIC] + e]
    o_a = ip[IP_CH_ANGLE]
    o_t = ip[IP_CH_TORQUE]
    a0 = fp[o_a + i]
    t0 = fp[o_t + i]
    tau = (t0 + (fp[o_t + i + 1] - t0) * (z - a0) / (fp[o_a + i + 1] - a0)
           + fp[ip[IP_DAMPING] + k] * rate)
    j = ip[ip[IP_CH_FRIC] + e]
    if j >= 0:
        md = modes[nl + j]
        if md == 0:
            tau += fp[ip[IP_FR_K] + j] * y[o_e + j] + fp[ip[IP_FR_D] + j] * rate
        else:
            tau += md * capacity(j, t, y, ip, fp)
    return tau


# --------------------------------------------------------------------------------------------
# right-hand side
@njit(cache=True, inline="always")
def ledger_rates(t, y, dy, ip, fp, work, modes, t_eng, reaction, wp, resist):
    """Rates [W] of the energy-ledger states (:data:`LEDGER`) into ``dy``.

    Input: ``T_eng (k_e . w) + R omega_p`` (``R`` the reaction torque of the driven node).
    Dampers: ``d (dz/dt)^2`` of linear springs, curves and backlash in contact; in the gap of a
    backlash spring whose twist still overlaps the flank (the dashpot pulled the contact open),
    the strain ``c (|z| - b)^2 / 2`` the energy counts relaxes through the dashpot:
    ``c (|z| - b) max(-sign(z) dz/dt, 0)`` (the true motion overlaps in the gap only while it
    moves away from the flank: it closes again before it turns back; a step that overshoots
    a closing flank before the event cuts it must not book the overshoot, or the dense output
    of the ledger, a polynomial through that stage, is off by about ``c b_over dz/dt h``).
    External: ``sum_i F_i (r omega_i - v)`` of the tires plus ``(F_drag + F_roll + W
    sin(theta)) v``. Friction element ``j``: its slider
    ``T (dz/dt - de/dt)`` (0 stuck), its series damper ``d_f (de/dt)^2``. With ``dE/dt`` of
    :meth:`DrivetrainModel.energy` these close ``input = dE/dt + sum of dissipations``."""
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    o_e = m + n + 1 + ip[IP_NU]
    o_l = o_e + nf
    o_ke = ip[IP_K_ENG]
    p_in = reaction * wp
    we = 0.0
    for j in range(n):
        we += fp[o_ke + j] * y[m + j]
    p_in += t_eng * we
    p_d = 0.0
    o_kind = ip[IP_KIND]
    o_d = ip[IP_DAMPING]
    for k in range(m):
        kind = ip[o_kind + k]
        if kind == LAW_CLUTCH:
            continue
        rate = dy[k]
        if kind == LAW_LASH:
            e = ip[ip[IP_REF] + k]
            if modes[e] != 0:
                p_d += fp[o_d + k] * rate * rate
            else:
                over = abs(y[k]) - fp[ip[IP_LASH_HALF] + e]
                away = -(1.0 if y[k] > 0.0 else -1.0) * rate
                if over > 0.0 and away > 0.0:
                    p_d += fp[ip[IP_STIFFNESS] + k] * over * away
        else:
            p_d += fp[o_d + k] * rate * rate
    for j in range(nf):
        k = ip[ip[IP_FR_SPRING] + j]
        md = modes[nl + j]
        de = dy[o_e + j]
        dy[o_l + 3 + nf + j] = fp[ip[IP_FR_D] + j] * de * de
        dy[o_l + 3 + j] = 0.0 if md == 0 else md * capacity(j, t, y, ip, fp) * (dy[k] - de)
    p_x = 0.0
    if nw > 0:
        radius = fp[W_RADIUS]
        p_w = ip[IP_W_PTR]
        i_w = ip[IP_W_IDX]
        o_w = ip[IP_W_VAL]
        v = y[m + n]
        for i in range(nw):
            om = 0.0
            for p in range(ip[p_w + i], ip[p_w + i + 1]):
                om += fp[o_w + p] * y[m + ip[i_w + p]]
            p_x += work[m + n + nw + i] * (radius * om - v)
    if ip[IP_HAS_VEHICLE] != 0:
        p_x += resist * y[m + n]
    dy[o_l] = p_in
    dy[o_l + 1] = p_d
    dy[o_l + 2] = p_x


@njit(cache=True)
def evaluate(t, y, dy, ip, fp, tt, tv, period, work, modes):
    """Right-hand side ``dy = f(t, y)`` and the derived quantities, in the discrete ``modes``
    of the non-linear springs.

    ``work`` layout: spring torques (m), generalised forces (n), then per tire slip, force,
    dF/ds, dF/dF_z (nw each), then ``[T_eng, axle_load, total_force, dv/dt]``, the last axle
    load, the road load, the reaction torque of the driven node. The deflections ``e`` of the
    friction springs follow :func:`deflection_rate`; the ledger :func:`ledger_rates`.
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    w_gen = m
    w_x = m + n + 4 * nw
    n_drv = ip[IP_N_DRV]
    wp = drive_speed(t, ip, fp) if n_drv > 0 else 0.0
    o_dm = ip[IP_DRV_MAP]
    # spring torques and twist rates
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    o_c = ip[IP_STIFFNESS]
    o_d = ip[IP_DAMPING]
    o_kind = ip[IP_KIND]
    reaction = 0.0
    for k in range(m):
        rate = 0.0
        for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
            rate += fp[o_val + p] * y[m + ip[p_idx + p]]
        if n_drv > 0:
            rate += fp[o_dm + k] * wp
        dy[k] = rate
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            work[k] = fp[o_c + k] * y[k] + fp[o_d + k] * rate
        else:
            work[k] = spring_torque(k, kind, t, y, rate, modes, ip, fp)
        if n_drv > 0:
            reaction += fp[o_dm + k] * work[k]
    nl = ip[IP_N_LASH]
    nu = ip[IP_NU]
    # generalised forces: engine torque minus G^T tau (gather over the columns of G)
    t_eng = torque_at(t, tt, tv, period)
    q_ptr = ip[IP_GT_PTR]
    q_idx = ip[IP_GT_IDX]
    o_valt = ip[IP_GT_VAL]
    o_ke = ip[IP_K_ENG]
    for j in range(n):
        acc_j = fp[o_ke + j] * t_eng
        for p in range(ip[q_ptr + j], ip[q_ptr + j + 1]):
            acc_j -= fp[o_valt + p] * work[ip[q_idx + p]]
        work[w_gen + j] = acc_j
    load = 0.0
    total = 0.0
    acc = 0.0
    resist = 0.0
    if nw > 0:
        load, total, _ = tire_forces(y, ip, fp, work)
        radius = fp[W_RADIUS]
        p_w = ip[IP_W_PTR]
        i_w = ip[IP_W_IDX]
        o_w = ip[IP_W_VAL]
        for i in range(nw):
            rf = radius * work[m + n + nw + i]
            for p in range(ip[p_w + i], ip[p_w + i + 1]):
                work[w_gen + ip[i_w + p]] -= fp[o_w + p] * rf
            if ip[IP_NU] > 0:
                om = 0.0
                for p in range(ip[p_w + i], ip[p_w + i + 1]):
                    om += fp[o_w + p] * y[m + ip[i_w + p]]
                dy[m + n + 1 + i] = tread_rate(radius * om, y[m + n], y[m + n + 1 + i], fp)
    if ip[IP_HAS_VEHICLE] != 0:
        if nw > 0:
            resist = work[m + n + 4 * nw + 5]  # from tire_forces, same state
        else:
            drag, roll, climb, _, _ = road_terms(y[m + n], fp)
            resist = drag + roll + climb
        acc = (total - resist) * fp[V_INV_EQUIVALENT_MASS]
    dy[m + n] = acc
    o_minv = ip[IP_MINV]
    if ip[IP_MASS_DIAG] != 0:
        for j in range(n):
            dy[m + j] = fp[o_minv + j * n + j] * work[w_gen + j]
    else:
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += fp[o_minv + i * n + j] * work[w_gen + j]
            dy[m + i] = s
    # friction deflections after the accelerations (the undamped slip rate uses d omega/dt)
    nf = ip[IP_N_FRIC]
    if nf > 0:
        o_e = m + n + 1 + nu
        for j in range(nf):
            md = modes[nl + j]
            rate = dy[ip[ip[IP_FR_SPRING] + j]]
            if md == 0:
                dy[o_e + j] = rate
            else:
                dy[o_e + j] = deflection_rate(j, t, y, rate, dy[m + ip[ip[IP_FR_DOF] + j]], md,
                                              ip, fp)
    if ip[IP_N_LED] > 0:
        ledger_rates(t, y, dy, ip, fp, work, modes, t_eng, reaction, wp, resist)
    work[w_x] = t_eng
    work[w_x + 1] = load
    work[w_x + 2] = total
    work[w_x + 3] = acc
    work[w_x + 6] = reaction


@njit(cache=True)
def work_size(ip):
    """Spring torques, generalised forces, 4 per tire, 4 extras, the last axle load, the road
    load of the current state, the reaction torque of the driven node."""
    return ip[IP_M] + ip[IP_N] + 4 * ip[IP_NW] + 7


@njit(cache=True)
def new_work(ip):
    """A fresh work array (NaN: the axle-load iteration starts cold)."""
    return np.full(work_size(ip), np.nan)


@njit(cache=True)
def rhs(t, y, ip, fp, tt, tv, period, modes):
    """``f(t, y)`` as a new array (for tests and Jacobians; the integrator works in place)."""
    dy = np.empty_like(y)
    evaluate(t, y, dy, ip, fp, tt, tv, period, new_work(ip), modes)
    return dy
