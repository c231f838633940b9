"""The compiled embedded Runge-Kutta driver: one integrator over a Butcher tableau
(:mod:`drivetrain.simulation._kernels_tableaux`), with the event step of
:mod:`drivetrain.simulation._kernels_events` and the right-hand side of
:mod:`drivetrain.simulation._kernels_rhs`.

Error norm and step-size control after Hairer, Norsett & Wanner, *Solving Ordinary Differential
Equations I*, 2nd ed., §II.4: the RMS of the local error estimate scaled by ``atol + rtol
max(|y_n|, |y_{n+1}|)``, local extrapolation (the higher-order solution is propagated), the PI
controller of the code DOPRI5 (``beta = 0.04``) for Dormand-Prince 5(4) and the plain
controller (``beta = 0``) for RK4(3). Steps end exactly on the knots of the torque table and of
the driven node's speed table (their piecewise-linear kinks, :func:`next_stop`) and on the
predicted kinks of the non-linear springs (:func:`step_stop`), and never exceed ``h_max``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.simulation._kernels import (
    STATUS_BOUND,
    STATUS_MAX_STEPS,
    STATUS_NONFINITE,
    STATUS_OK,
    STATUS_STEP_TOO_SMALL,
    STATUS_ZENO,
    next_stop,
)
from drivetrain.simulation._kernels_events import (
    CASCADE,
    locate_event,
    restart_at_event,
    start_switch,
    step_stop,
)
from drivetrain.simulation._kernels_rhs import evaluate, new_work
from drivetrain.simulation._kernels_tableaux import (
    COMBINE_RK4,
    DP5_A,
    DP5_AT_END,
    DP5_B,
    DP5_C,
    DP5_CONTROL,
    DP5_E,
    DP5_KIND,
    DP5_P,
    METHOD_DOPRI5,
    METHOD_RK43,
    RK43_A,
    RK43_AT_END,
    RK43_B,
    RK43_C,
    RK43_CONTROL,
    RK43_D,
    RK43_E,
    RK43_KIND,
    RK43_P,
    interpolate,
)

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


@njit(cache=True, inline="always")
def _first_nonfinite(y):
    """Index of the first non-finite entry of ``y``, -1 if there is none."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return i
    return -1


@njit(cache=True)
def _error_norm(err, y0, y1, rtol, atol, n_err):
    """RMS of ``err / (atol + rtol max(|y0|, |y1|))`` over the ``n_err`` error-controlled
    components (an infinite ``atol``, the energy ledger, contributes nothing)."""
    s = 0.0
    ny = err.shape[0]
    for i in range(ny):
        sc = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        r = err[i] / sc
        s += r * r
    return math.sqrt(s / n_err)


@njit(cache=True)
def _n_controlled(atol):
    n = 0
    for i in range(atol.shape[0]):
        if math.isfinite(atol[i]):
            n += 1
    return max(n, 1)


@njit(cache=True, inline="always")
def drive(method, y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp,
          tt, tv, period, modes0):
    """Integrate from ``t0`` to ``t_end`` with the embedded pair ``method``
    (:data:`~drivetrain.simulation._kernels_tableaux.METHOD_DOPRI5` or ``METHOD_RK43``); dense
    output at ``t_out`` (ascending, inside ``[t0, t_end]``), starting in the element modes
    ``modes0`` (:func:`~drivetrain.simulation._kernels_events.start_modes`).

    A step: the stages ``k_s = f(t + c_s h, y + h sum_j a_sj k_j)`` (the zero entries of ``A``
    skipped), the solution and the error estimate from the weights, the FSAL stage
    ``f(t + h, y_{n+1})`` (the first stage of the next step), the error norm
    (:func:`_error_norm`) and the controller of the tableau.

    Events (non-linear springs, :func:`~drivetrain.simulation._kernels_events.margins`): after
    an accepted step whose end turned an event function negative, the root is located on the
    dense output (:func:`~drivetrain.simulation._kernels_events.locate_event`), the step
    truncated there, the modes switched
    (:func:`~drivetrain.simulation._kernels_events.restart_at_event`), and the integration
    restarts with the step size of the truncated step (no collapse of the step). More than
    ``ZENO_EVENTS`` events in a row, each advancing less than ``1e-12 max(1, |t|)``, stop the
    run with :data:`STATUS_ZENO`. Components with an infinite ``atol`` (the energy ledger) are
    integrated but not error-controlled.

    Parameters
    ----------
    bound
        Per-component limit of ``|y|``; exceeding it (or a non-finite value) stops the run.

    Returns
    -------
    y_out (len(t_out), ny), y_end, status, t_stop, i_bad, h_last, n_steps, n_rejected, n_rhs,
    modes_out (len(t_out), n_modes), modes_end, n_events, event_times (n_log,),
    event_codes (n_log, 2: mode index, kind ``EV_CLOSE`` ...)
    """
    if method == METHOD_RK43:
        c = RK43_C
        a = RK43_A
        b = RK43_B
        w_err = RK43_E
        p = RK43_P
        at_end = RK43_AT_END
        alpha, beta, reject_exponent, fac_max = RK43_CONTROL
        combine, dense = RK43_KIND
    else:
        c = DP5_C
        a = DP5_A
        b = DP5_B
        w_err = DP5_E
        p = DP5_P
        at_end = DP5_AT_END
        alpha, beta, reject_exponent, fac_max = DP5_CONTROL
        combine, dense = DP5_KIND
    classic = combine == COMBINE_RK4
    ns = c.shape[0]
    last = ns - 1  # the FSAL stage
    ny = y0.shape[0]
    n_out = t_out.shape[0]
    y_out = np.full((n_out, ny), np.nan)
    ne = modes0.shape[0]
    modes = modes0.copy()
    modes_out = np.zeros((n_out, ne), dtype=np.int64)
    g0 = np.empty(ne)
    g1 = np.empty(ne)
    g_ev = np.empty(ne)
    armed = np.zeros(ne, dtype=np.bool_)
    y_ev = np.empty(ny)
    dy_ev = np.empty(ny)
    log_t = np.empty(64 + CASCADE * ne if ne > 0 else 0)
    log_ek = np.zeros((log_t.shape[0], 2), dtype=np.int64)
    n_log = 0
    n_err = _n_controlled(atol)
    n_ev = 0
    n_zeno = 0
    k = np.zeros((ns, ny))
    y = y0.copy()
    y_new = np.empty(ny)
    y_stage = np.empty(ny)
    err = np.empty(ny)
    work = new_work(ip)
    t = t0
    n_rhs = 0
    n_steps = 0
    n_rej = 0
    i_out = 0
    while i_out < n_out and t_out[i_out] <= t0:
        for i in range(ny):
            y_out[i_out, i] = y[i]
        for e in range(ne):
            modes_out[i_out, e] = modes[e]
        i_out += 1
    evaluate(t, y, k[0], ip, fp, tt, tv, period, work, modes)
    n_rhs += 1
    if ne > 0:
        n_new, n_log = start_switch(t, y, k[0], modes, g0, armed, ip, fp, tt, tv, period, work,
                                    log_t, log_ek, n_log)
        n_rhs += n_new
    for i in range(ny):
        if not math.isfinite(k[0, i]):
            return (y_out, y, STATUS_NONFINITE, t, i, 0.0, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev, log_t[:0], log_ek[:0])
    # initial step (Hairer's HINIT, simplified)
    h = h_init
    if h <= 0.0:
        d0 = 0.0
        d1 = 0.0
        for i in range(ny):
            sc = atol[i] + rtol * abs(y[i])
            d0 += (y[i] / sc) ** 2
            d1 += (k[0, i] / sc) ** 2
        d0 = math.sqrt(d0 / n_err)
        d1 = math.sqrt(d1 / n_err)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, h_max, 1e-3)
    h_min = 1e-14 * max(1.0, abs(t_end))
    err_old = 1e-4
    rejected = False
    knot = next_stop(t, tt, period, ip, fp)
    status = STATUS_OK
    i_bad = -1
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if h > h_max:
            h = h_max
        t_stop = min(t_end, step_stop(t, y, k[0], knot, modes, atol, ip, fp))
        hit = False
        h_prop = h
        if t + h * (1.0 + 1e-10) >= t_stop:
            h = t_stop - t
            hit = True
        t_new = t_stop if hit else t + h
        # stages
        for s in range(1, last):
            if classic:
                # the classic family: stage s takes the previous slope only (A's subdiagonal is
                # c), y + (c_s h) k_{s-1}; the general sum would run over the zeros of the row
                hc = c[s] * h
                for i in range(ny):
                    y_stage[i] = y[i] + hc * k[s - 1, i]
            else:
                for i in range(ny):
                    acc = 0.0
                    for j in range(s):
                        acc += a[s, j] * k[j, i]
                    y_stage[i] = y[i] + h * acc
            evaluate(t_new if at_end[s] else t + c[s] * h, y_stage, k[s], ip, fp, tt, tv,
                     period, work, modes)
        # the solution, the FSAL stage at it, the error estimate
        if classic:
            sixth = h / 6.0
            for i in range(ny):
                y_new[i] = y[i] + sixth * (k[0, i] + 2.0 * (k[1, i] + k[2, i]) + k[3, i])
        else:
            for i in range(ny):
                acc = 0.0
                for j in range(last):
                    acc += b[j] * k[j, i]
                y_new[i] = y[i] + h * acc
        evaluate(t_new, y_new, k[last], ip, fp, tt, tv, period, work, modes)
        n_rhs += last
        if classic:
            hd = h * RK43_D
            for i in range(ny):
                err[i] = hd * (k[4, i] - k[3, i])
        else:
            for i in range(ny):
                acc = 0.0
                for j in range(ns):
                    acc += w_err[j] * k[j, i]
                err[i] = h * acc
        en = _error_norm(err, y, y_new, rtol, atol, n_err)
        if not math.isfinite(en):
            n_rej += 1
            h *= 0.1
            rejected = True
            if h < h_min:
                status = STATUS_NONFINITE
                i_bad = _first_nonfinite(y_new)
                break
            continue
        if en <= 1.0:
            theta_ev = -1.0
            if ne > 0:
                theta_ev = locate_event(dense, p, t, h, y, y_new, k, k[last], modes, g0, g1,
                                        armed, ip, fp, y_ev, dy_ev, g_ev)
            t_acc = t_new if theta_ev < 0.0 else (t_new if theta_ev >= 1.0 else t + theta_ev * h)
            # accepted: dense output, then advance
            while i_out < n_out and t_out[i_out] <= t_acc:
                interpolate(dense, p, (t_out[i_out] - t) / h, h, y, y_new, k, y_out[i_out],
                            dy_ev, False)
                for e in range(ne):
                    modes_out[i_out, e] = modes[e]
                i_out += 1
            if theta_ev >= 0.0:
                # truncate the step at the event, switch, restart from there
                n_ev += 1
                n_zeno, zeno, n_new, log_t, log_ek, n_log = restart_at_event(
                    t, t_acc, y, y_ev, g0, g_ev, k[0], modes, armed, n_zeno, ip, fp, tt, tv,
                    period, work, log_t, log_ek, n_log)
                t = t_acc
                n_steps += 1
                if zeno:
                    status = STATUS_ZENO
                    break
                n_rhs += n_new
                if t >= knot:
                    knot = next_stop(t, tt, period, ip, fp)
                h = h_prop
                rejected = False
                continue
            for i in range(ny):
                y[i] = y_new[i]
                k[0, i] = k[last, i]
            for e in range(ne):
                g0[e] = g1[e]
            t = t_new
            n_steps += 1
            for i in range(ny):
                if not math.isfinite(y[i]):
                    status = STATUS_NONFINITE
                    i_bad = i
                    break
                if abs(y[i]) > bound[i]:
                    status = STATUS_BOUND
                    i_bad = i
                    break
            if status != STATUS_OK:
                break
            for e in range(ne):
                armed[e] = g0[e] >= 0.0
            if hit:
                knot = next_stop(t, tt, period, ip, fp)
            # PI controller (Hairer: alpha = 0.2 - 0.75 beta; beta = 0 the plain one)
            en_ = max(en, 1e-10)
            fac = 0.9 * en_ ** (-alpha) * err_old ** beta
            fac = min(max(fac, 0.2), 1.0 if rejected else fac_max)
            err_old = max(en, 1e-4)
            h_next = h * fac
            if hit and h_next < h_prop:
                h_next = h_prop  # a step shortened to a knot says little about the next one
            h = h_next
            rejected = False
        else:
            n_rej += 1
            h *= max(0.2, 0.9 * en ** (-reject_exponent))
            rejected = True
            if h < h_min:
                status = STATUS_STEP_TOO_SMALL
                break
    n_keep = min(n_log, log_t.shape[0])
    return (y_out, y, status, t, i_bad, h, n_steps, n_rej, n_rhs, modes_out, modes, n_ev,
            log_t[:n_keep].copy(), log_ek[:n_keep].copy())


@njit(cache=True)
def integrate(y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp, tt,
              tv, period, modes0):
    """:func:`drive` with Dormand-Prince 5(4), its PI controller and quartic dense output
    (``drive`` is inlined: the method is a constant here, and its tableau is folded into the
    machine code as in a hand-written integrator)."""
    return drive(METHOD_DOPRI5, y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps,
                 bound, ip, fp, tt, tv, period, modes0)


@njit(cache=True)
def integrate_rk43(y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp,
                   tt, tv, period, modes0):
    """:func:`drive` with the classic RK4 and its embedded third-order FSAL estimate
    (``err = h d (k5 - k4)``, ``d = 1/6``: ``O(h^4)``, a conservative bound of the fourth-order
    solution's error), cubic Hermite dense output and the plain controller
    ``h_new = h min(5, max(0.2, 0.9 err^(-1/4)))``. On the imaginary axis ``|R(iy)| <= 1`` for
    ``y <= 2 sqrt(2)``: the lightly damped high modes are never amplified, unlike DOPRI5's weak
    instability there. Events located on the Hermite interpolant."""
    return drive(METHOD_RK43, y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps,
                 bound, ip, fp, tt, tv, period, modes0)
