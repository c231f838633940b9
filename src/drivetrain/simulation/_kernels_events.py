"""Compiled event glue of the integrators: the discrete modes of the non-linear springs
(backlash contact, Jenkins stick/slip, curve segment), their event functions, the event step
(locate the root on the dense output, switch the modes, cascade, log, restart) and the step
stops at predicted kinks. The integrators themselves are one driver
(:mod:`drivetrain.simulation._kernels_rk`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.simulation._kernels import (
    IP_CH_ANGLE,
    IP_CH_FRIC,
    IP_CH_PTR,
    IP_DAMPING,
    IP_FR_D,
    IP_FR_DOF,
    IP_FR_K,
    IP_FR_RATIO,
    IP_FR_SPRING,
    IP_KIND,
    IP_LASH_HALF,
    IP_M,
    IP_N,
    IP_N_CHAR,
    IP_N_FRIC,
    IP_N_LASH,
    IP_N_LED,
    IP_NU,
    IP_REF,
    IP_STIFFNESS,
    LAW_CURVE,
    LAW_LASH,
    LAW_LINEAR,
    drive_speed,
)
from drivetrain.simulation._kernels_rhs import (
    capacity,
    capacity_rate,
    evaluate,
    friction_torque,
    twist_rate,
)
from drivetrain.simulation._kernels_tableaux import interpolate

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# --------------------------------------------------------------------------------------------
# non-linear spring laws (backlash, Jenkins friction, torque-angle curve) and their events
#
# The discrete state of these elements is the integer array ``modes`` (one entry per backlash
# spring, then one per friction element, then one per torque-angle curve), frozen during a step
# and changed only at events (:func:`apply_events`): inside a step every law is smooth, and the
# event functions (:func:`margins`) are located on the dense output. The deflections ``e`` of
# the friction elements' series springs sit after the tread states of ``y``; the slider
# position is ``z - e`` (no law depends on it, so the twist of a slipping clutch may grow
# without bound).
# Backlash modes: 0 in the gap, +1 / -1 in contact on the positive / negative flank.
# Friction modes: 0 stuck, +1 / -1 slipping forward / backward.
# Curve modes: the segment (0 .. points - 2) whose line is the law, extended beyond its knees,
# so that a step that overshoots a knee stays smooth until the event cuts it there.
ZENO_EVENTS = 64
"""Consecutive events closer than the step floor after which a run stops (Zeno pile-up)."""
CASCADE = 16
"""Rounds of switching at one instant (a new mode whose margin is already negative switches
again at once) after which the modes are left as they are."""
EV_CLOSE, EV_OPEN, EV_STICK, EV_SLIP, EV_KNEE = 1, 2, 3, 4, 5
"""Kinds of the logged events: a backlash contact closes / opens, a friction element sticks /
starts to slip (or reverses), a curve passes a knee."""
@njit(cache=True)
def step_stop(t, y, dy, knot, modes, atol, ip, fp):
    """``knot`` or, if earlier, the predicted time of the next kink of a non-linear spring, so
    that no step straddles one: a backlash gap closing on the flank it approaches, a curve
    reaching the knee its twist approaches, and the end of an overlap in the gap of a backlash
    spring (the dashpot pulled the contact open while the twist still overlapped the flank;
    there the ledger's relaxation rate ``c (|z| - b) max(-sign(z) dz/dt, 0)`` and the strain the
    energy counts have a kink). The first two are events too; ending the step at the predicted
    time leaves the event a tiny last step, so the state at the event comes from a step, not
    from the dense output (whose error, ``O(h^4)`` for the cubic Hermite of RK4(3), each knee of
    a DMF stage would otherwise add to the energy). The prediction is linear in the twist rate
    and refined by the next step's; a distance below the twist's absolute tolerance ``atol_k``
    (or ``1e-9`` of the gap or the segment) is left to the event (a kink that close costs
    ``c atol_k^2``, below the tolerance's own energy)."""
    nl = ip[IP_N_LASH]
    nc = ip[IP_N_CHAR]
    if nl == 0 and nc == 0:
        return knot
    stop = knot
    nf = ip[IP_N_FRIC]
    o_kind = ip[IP_KIND]
    o_a = ip[IP_CH_ANGLE]
    for k in range(ip[IP_M]):
        kind = ip[o_kind + k]
        rate = dy[k]
        if kind == LAW_LASH:
            e = ip[ip[IP_REF] + k]
            if modes[e] != 0 or rate == 0.0:
                continue
            b = fp[ip[IP_LASH_HALF] + e]
            s = 1.0 if rate > 0.0 else -1.0
            floor = max(1e-9 * b, atol[k])
            over = abs(y[k]) - b
            away = -(1.0 if y[k] > 0.0 else -1.0) * rate
            if over > floor and away > 0.0:  # the end of a dashpot-opened overlap
                stop = min(stop, t + over / away)
            elif over < -floor:  # in the gap: the flank ahead
                stop = min(stop, t + (b - s * y[k]) / abs(rate))
        elif kind == LAW_CURVE:
            e = ip[ip[IP_REF] + k]
            lo = ip[ip[IP_CH_PTR] + e]
            last = ip[ip[IP_CH_PTR] + e + 1] - 2
            i = lo + modes[nl + nf + e]
            width = max(1e-9 * (fp[o_a + i + 1] - fp[o_a + i]), atol[k])
            if rate > 0.0 and i < last:
                dist = fp[o_a + i + 1] - y[k]
                if dist > width:
                    stop = min(stop, t + dist / rate)
            elif rate < 0.0 and i > lo:
                dist = y[k] - fp[o_a + i]
                if dist > width:
                    stop = min(stop, t - dist / rate)
    return stop


@njit(cache=True)
def _lash_gaps(k, e, y, rate, ip, fp):
    """``(g+, g-)``: positive exactly in contact on the positive / negative flank,
    ``g+ = min(z - b, (z - b) + (d/c) dz/dt)`` [rad] (overlap and torque both positive)."""
    b = fp[ip[IP_LASH_HALF] + e]
    r = fp[ip[IP_DAMPING] + k] / fp[ip[IP_STIFFNESS] + k] * rate
    z = y[k]
    gp = z - b
    gm = -z - b
    return min(gp, gp + r), min(gm, gm - r)


@njit(cache=True)
def _segment_margin(e, z, seg, ip, fp):
    """Distance [rad] of the twist ``z`` from the knees of segment ``seg`` of curve ``e``
    (positive inside; the end segments extend to infinity)."""
    lo = ip[ip[IP_CH_PTR] + e]
    last = ip[ip[IP_CH_PTR] + e + 1] - 2  # the last segment
    o_a = ip[IP_CH_ANGLE]
    i = lo + seg
    g = math.inf
    if seg > 0:
        g = z - fp[o_a + i]
    if seg < last - lo:
        g = min(g, fp[o_a + i + 1] - z)
    return g


@njit(cache=True)
def _friction_margin(j, t, y, rate, domega, md, ip, fp):
    """Event function of friction element ``j`` in mode ``md`` (positive while it holds).

    Stuck: ``T_s - |k_f e + d_f dz/dt|`` (static capacity ``T_s`` = ratio times the kinetic
    one). Slipping, the slider rate ``ds/dt = dz/dt - de/dt`` must keep the sign ``s``: with a
    series damper ``s ds/dt = (s (k_f e + d_f dz/dt) - T_k) / d_f``, so the margin is ``s (k_f e
    + d_f dz/dt) - T_k`` (the torque the element would carry stuck falls below the kinetic
    capacity: it sticks with its torque continuous); without a damper ``s dz/dt - (dT_k/dt) /
    k_f`` [rad/s]."""
    kf = fp[ip[IP_FR_K] + j]
    df = fp[ip[IP_FR_D] + j]
    e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
    cap = capacity(j, t, y, ip, fp)
    if md == 0:
        return fp[ip[IP_FR_RATIO] + j] * cap - abs(kf * e + df * rate)
    if df > 0.0:
        return md * (kf * e + df * rate) - cap
    return md * rate - capacity_rate(j, t, y, domega, ip, fp) / kf


@njit(cache=True)
def margins(t, y, dy, modes, ip, fp, g):
    """Event functions ``g`` of every mode at ``(t, y)`` with ``dy = f(t, y)`` (positive while
    the mode holds; an event is a change to negative): backlash in contact ``g+`` (or ``g-``,
    :func:`_lash_gaps`), in the gap ``-max(g+, g-)``; friction :func:`_friction_margin`; a curve
    the distance from the knees of its segment (:func:`_segment_margin`)."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    o_kind = ip[IP_KIND]
    o_ref = ip[IP_REF]
    wp = drive_speed(t, ip, fp)
    for k in range(m):
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            continue
        rate = twist_rate(k, y, ip, fp, wp)
        e = ip[o_ref + k]
        if kind == LAW_LASH:
            gp, gm = _lash_gaps(k, e, y, rate, ip, fp)
            md = modes[e]
            g[e] = gp if md > 0 else (gm if md < 0 else -max(gp, gm))
            continue
        if kind == LAW_CURVE:
            g[nl + nf + e] = _segment_margin(e, y[k], modes[nl + nf + e], ip, fp)
            j = ip[ip[IP_CH_FRIC] + e]
            if j < 0:
                continue
        else:
            j = e
        domega = dy[m + ip[ip[IP_FR_DOF] + j]]
        g[nl + j] = _friction_margin(j, t, y, rate, domega, modes[nl + j], ip, fp)


@njit(cache=True)
def start_modes(t, y, ip, fp, modes):
    """The modes of state ``y`` at ``t``: backlash in contact where ``g+`` or ``g-`` is positive;
    friction stuck where the stuck torque is within the static capacity, else slipping in the
    direction of the torque (of the twist rate for an open element); a curve in the segment
    of its twist."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    wp = drive_speed(t, ip, fp)
    for k in range(m):
        kind = ip[ip[IP_KIND] + k]
        e = ip[ip[IP_REF] + k]
        if kind == LAW_LASH:
            gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp, wp), ip, fp)
            modes[e] = 1 if gp > 0.0 else (-1 if gm > 0.0 else 0)
        elif kind == LAW_CURVE:
            lo = ip[ip[IP_CH_PTR] + e]
            hi = ip[ip[IP_CH_PTR] + e + 1] - 1
            o_a = ip[IP_CH_ANGLE]
            i = lo
            while i < hi - 1 and y[k] >= fp[o_a + i + 1]:
                i += 1
            modes[nl + nf + e] = i - lo
    for j in range(nf):
        k = ip[ip[IP_FR_SPRING] + j]
        rate = twist_rate(k, y, ip, fp, wp)
        modes[nl + j] = 0
        tau = friction_torque(j, t, y, rate, modes, ip, fp)
        cap = capacity(j, t, y, ip, fp)
        if abs(tau) > fp[ip[IP_FR_RATIO] + j] * cap or cap <= 0.0:
            s = tau if cap > 0.0 else rate
            modes[nl + j] = 1 if s >= 0.0 else -1


@njit(cache=True)
def _log_event(t, e, kind, log_t, log_ek, n_log):
    if n_log < log_t.shape[0]:
        log_t[n_log] = t
        log_ek[n_log, 0] = e
        log_ek[n_log, 1] = kind
    return n_log + 1


@njit(cache=True)
def apply_events(t, y, modes, g, armed, every, ip, fp, log_t, log_ek, n_log):
    """Switch every armed (``every``: every) element whose event function ``g`` is negative at
    ``(t, y)`` (``y`` just past the located root) and log it; returns ``(switched, n_log)``.

    Backlash: gap -> the flank of positive ``g``, contact -> gap. Curve: the neighbouring
    segment on the side the twist left. Friction: stuck -> slipping in the direction of the
    torque; a massless slider without a series damper jumps so that the spring carries the
    kinetic capacity, ``e = s T_k / k_f``, and the spring energy released, ``k_f (e_0^2 -
    e^2) / 2 = (T_s^2 - T_k^2) / (2 k_f)``, is booked as slider dissipation; with a series
    damper ``e`` is continuous (the damper takes the step of the torque from ``T_s`` to
    ``T_k``: a finite jump of the slider rate, no jump of ``e``). Slipping -> stuck with no
    change of state (the torque is continuous through the lock); an open element (``T_k = 0``)
    does not stick, its slip direction reverses."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    o_p = m + ip[IP_N] + 1 + ip[IP_NU]
    o_slider = o_p + nf + 3
    wp = drive_speed(t, ip, fp)
    count = 0
    for k in range(m):
        kind = ip[ip[IP_KIND] + k]
        e = ip[ip[IP_REF] + k]
        if kind == LAW_LASH:
            if not ((armed[e] or every) and g[e] < 0.0):
                continue
            count += 1
            if modes[e] != 0:
                modes[e] = 0
                n_log = _log_event(t, e, EV_OPEN, log_t, log_ek, n_log)
            else:
                gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp, wp), ip, fp)
                modes[e] = 1 if gp >= gm else -1
                n_log = _log_event(t, e, EV_CLOSE, log_t, log_ek, n_log)
        elif kind == LAW_CURVE:
            c = nl + nf + e
            if not ((armed[c] or every) and g[c] < 0.0):
                continue
            count += 1
            i = ip[ip[IP_CH_PTR] + e] + modes[c]
            modes[c] += -1 if y[k] < fp[ip[IP_CH_ANGLE] + i] else 1
            n_log = _log_event(t, c, EV_KNEE, log_t, log_ek, n_log)
    for j in range(nf):
        if not ((armed[nl + j] or every) and g[nl + j] < 0.0):
            continue
        count += 1
        k = ip[ip[IP_FR_SPRING] + j]
        kf = fp[ip[IP_FR_K] + j]
        cap = capacity(j, t, y, ip, fp)
        md = modes[nl + j]
        if md == 0:
            tau = friction_torque(j, t, y, twist_rate(k, y, ip, fp, wp), modes, ip, fp)
            s = 1 if tau >= 0.0 else -1
            modes[nl + j] = s
            if fp[ip[IP_FR_D] + j] <= 0.0:
                e0 = y[o_p + j]
                e1 = s * cap / kf
                y[o_p + j] = e1
                if ip[IP_N_LED] > 0:
                    y[o_slider + j] += 0.5 * kf * (e0 * e0 - e1 * e1)
            n_log = _log_event(t, nl + j, EV_SLIP, log_t, log_ek, n_log)
        elif cap > 0.0:
            modes[nl + j] = 0
            n_log = _log_event(t, nl + j, EV_STICK, log_t, log_ek, n_log)
        else:
            modes[nl + j] = -md
            n_log = _log_event(t, nl + j, EV_SLIP, log_t, log_ek, n_log)
    return count, n_log


@njit(cache=True)
def locate_event(dense, p, t, h, y, y_new, kk, k_end, modes, g0, g1, armed, ip, fp, y_ev,
                 dy_ev, g_ev):
    """After an accepted step ``[t, t + h]``: the event functions at its end (into ``g1``;
    ``k_end`` = f there) and, if an armed one (``g0 >= 0`` at the start) turned negative, the
    earliest root on the dense output, by the Illinois variant of regula falsi (Dahlquist &
    Bjorck, *Numerical Methods*, §6.2.2) to ``1e-12 max(1, |t|)`` in time.

    Returns -1 without an event, else ``theta`` in ``(0, 1]`` of the end of the final bracket
    on the far side of the root (every switched function is negative there); ``y_ev`` and
    ``g_ev`` hold the state and the event functions at that point."""
    ne = g0.shape[0]
    margins(t + h, y_new, k_end, modes, ip, fp, g1)
    found = False
    for e in range(ne):
        if armed[e] and g1[e] < 0.0:
            found = True
    if not found:
        return -1.0
    tol = 1e-12 * max(1.0, abs(t)) / h
    best = 1.0
    for e in range(ne):
        if not (armed[e] and g1[e] < 0.0):
            continue
        ta = 0.0
        tb = min(1.0, best)
        ga = g0[e]
        if tb < 1.0:  # the bracket ends at an earlier root: is this one before it?
            interpolate(dense, p, tb, h, y, y_new, kk, y_ev, dy_ev, True)
            margins(t + tb * h, y_ev, dy_ev, modes, ip, fp, g_ev)
            gb = g_ev[e]
            if gb >= 0.0:
                continue
        else:
            gb = g1[e]
        side = 0
        for _ in range(200):
            if tb - ta <= tol:
                break
            tc = (ta * gb - tb * ga) / (gb - ga)
            if not (ta < tc < tb):
                tc = 0.5 * (ta + tb)
            interpolate(dense, p, tc, h, y, y_new, kk, y_ev, dy_ev, True)
            margins(t + tc * h, y_ev, dy_ev, modes, ip, fp, g_ev)
            gc = g_ev[e]
            if gc < 0.0:
                tb = tc
                gb = gc
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                ta = tc
                ga = gc
                if side == 1:
                    gb *= 0.5
                side = 1
        best = tb
    if best < 1.0:
        interpolate(dense, p, best, h, y, y_new, kk, y_ev, dy_ev, True)
        margins(t + best * h, y_ev, dy_ev, modes, ip, fp, g_ev)
    else:
        for i in range(y.shape[0]):
            y_ev[i] = y_new[i]
        for e in range(ne):
            g_ev[e] = g1[e]
    return best


@njit(cache=True)
def switch_modes(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek, n_log):
    """The glue of both integrators at an event at ``(t, y)`` with the event functions ``g``
    there: switch (:func:`apply_events`), evaluate ``dy = f(t, y)`` in the new modes and the
    new event functions (into ``g``), and switch again at once while a new mode's function is
    already negative (a cascade at one instant: a contact crossed within the located root's
    tolerance, a slip that sticks at once; at most :data:`CASCADE` rounds); then arm every
    mode whose function is not negative. Returns ``(n_rhs, n_log)``."""
    ne = modes.shape[0]
    n_rhs = 0
    for rnd in range(CASCADE):
        n_sw, n_log = apply_events(t, y, modes, g, armed, rnd > 0, ip, fp, log_t, log_ek, n_log)
        evaluate(t, y, dy, ip, fp, tt, tv, period, work, modes)
        n_rhs += 1
        margins(t, y, dy, modes, ip, fp, g)
        again = False
        for e in range(ne):
            if g[e] < 0.0:
                again = True
        if not again or n_sw == 0:
            break
    for e in range(ne):
        armed[e] = g[e] >= 0.0
    return n_rhs, n_log


@njit(cache=True)
def start_switch(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek,
                 n_log):
    """The event functions at the start (``dy = f(t, y)`` given) and the arming of every
    mode; a start mode whose function is already negative (an undamped slider that would move
    against its slip direction) switches at once (:func:`switch_modes`). Returns
    ``(n_rhs, n_log)``."""
    ne = modes.shape[0]
    margins(t, y, dy, modes, ip, fp, g)
    bad = False
    for e in range(ne):
        armed[e] = True
        if g[e] < 0.0:
            bad = True
    if not bad:
        return 0, n_log
    return switch_modes(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek,
                        n_log)


@njit(cache=True)
def _log_room(log_t, log_ek, n_log, need):
    """The event log with room for ``need`` more entries (doubled when full)."""
    if n_log + need <= log_t.shape[0]:
        return log_t, log_ek
    size = max(2 * log_t.shape[0], n_log + need)
    new_t = np.empty(size)
    new_ek = np.zeros((size, 2), dtype=np.int64)
    for i in range(min(n_log, log_t.shape[0])):
        new_t[i] = log_t[i]
        new_ek[i, 0] = log_ek[i, 0]
        new_ek[i, 1] = log_ek[i, 1]
    return new_t, new_ek


@njit(cache=True)
def restart_at_event(t, t_acc, y, y_ev, g0, g_ev, k0, modes, armed, n_zeno, ip, fp, tt, tv,
                     period, work, log_t, log_ek, n_log):
    """The event step of the integrators, after :func:`locate_event` put a root at ``t_acc`` in
    the step from ``t`` (the step is truncated there): move to the state ``y_ev`` at the root
    (its event functions ``g_ev`` into ``g0``), count the event as a Zeno step when it advanced
    less than ``1e-12 max(1, |t|)``, and unless more than :data:`ZENO_EVENTS` came in a row
    switch the modes there (:func:`switch_modes`, ``k0`` = f at the new state in the new modes).

    Returns ``(n_zeno, zeno, n_rhs, log_t, log_ek, n_log)`` (``zeno``: stop the run; the log
    arrays grown if needed)."""
    n_zeno = n_zeno + 1 if t_acc - t <= 1e-12 * max(1.0, abs(t)) else 0
    for i in range(y.shape[0]):
        y[i] = y_ev[i]
    for e in range(g0.shape[0]):
        g0[e] = g_ev[e]
    if n_zeno > ZENO_EVENTS:
        return n_zeno, True, 0, log_t, log_ek, n_log
    log_t, log_ek = _log_room(log_t, log_ek, n_log, CASCADE * modes.shape[0])
    n_new, n_log = switch_modes(t_acc, y, k0, modes, g0, armed, ip, fp, tt, tv, period, work,
                                log_t, log_ek, n_log)
    return n_zeno, False, n_new, log_t, log_ek, n_log
