"""Harmonic solution for every order and engine speed, peak refinement and superposition.

For order ``k`` at engine speed ``n`` [rpm] the excitation acts at
``Omega = k 2 pi n / 60`` and the steady response is the phasor solution of

.. math::  (C - \\Omega^2 M + i \\Omega D)\\, \\hat q = k_e \\hat F_k(n)

(chain) or :math:`(i\\Omega I - A)\\hat y = b \\hat F_k(n)` (linearised full model); the physical
signal is ``Re(q e^{i Omega t})``. Orders superpose linearly and phase-correctly in the crank
angle ``theta``: ``T(theta) = sum_k Re(T_k e^{i k theta})``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.response.excitation import Excitation

__all__ = ["evaluate", "peak_to_peak", "refine_peaks", "rpm_to_omega"]

GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def rpm_to_omega(orders: Sequence[float], rpm: np.ndarray) -> np.ndarray:
    """``Omega = k 2 pi n / 60`` [rad/s], shape ``(n_orders, n_rpm)``."""
    return np.outer(np.asarray(orders, dtype=float), np.asarray(rpm, dtype=float)) * math.pi / 30


def evaluate(system: Any, orders: Sequence[float], rpm: np.ndarray,
             excitation: Excitation) -> dict[str, np.ndarray]:
    """Phasors of every output for all orders and speeds.

    Returns
    -------
    dict
        ``omega`` (K, R); ``force`` (K, R) [N*m]; ``stiffness_torque``, ``damper_torque``
        (K, R, m) [N*m]; ``angle`` (K, R, n_inertias) [rad]; ``vehicle_speed`` (K, R) [m/s]
        (linearised boundary only); ``state`` (K, R, n or ny).
    """
    rpm = np.asarray(rpm, dtype=float)
    omega = rpm_to_omega(orders, rpm)
    force = excitation.phasors(list(orders), rpm)
    k, r = omega.shape
    w = omega.ravel()
    f = force.ravel()
    if system.boundary == "chain":
        state = system.solve(w, f)
        stiff, damp = system.spring_parts(w, state)
        angle = system.body_angles(state)
        vehicle = None
    else:
        rr = np.tile(rpm, k)
        state = system.solve(w, f, rr)
        stiff, damp = system.spring_parts(w, state)
        angle = system.body_angles(w, state)
        vehicle = system.vehicle_speed(state).reshape(k, r)
    out = {"omega": omega, "force": force, "state": state.reshape(k, r, -1),
           "stiffness_torque": stiff.reshape(k, r, -1), "damper_torque": damp.reshape(k, r, -1),
           "angle": angle.reshape(k, r, -1)}
    if vehicle is not None:
        out["vehicle_speed"] = vehicle
    return out


def _torque_amplitude(system: Any, order: np.ndarray, rpm: np.ndarray,
                      excitation: Excitation, orders: Sequence[float]) -> np.ndarray:
    """``|T|`` of every spring at pairs (order index, rpm), shape ``(P, m)``."""
    out = np.empty((rpm.size, len(system.network.springs)))
    for i, o in enumerate(orders):
        sel = order == i
        if not np.any(sel):
            continue
        res = evaluate(system, [o], rpm[sel], excitation)
        out[sel] = np.abs(res["stiffness_torque"][0] + res["damper_torque"][0])
    return out


def refine_peaks(system: Any, orders: Sequence[float], rpm: np.ndarray, amplitude: np.ndarray,
                 excitation: Excitation, *, iterations: int = 48) -> np.ndarray:
    """Engine speeds of the peaks of every spring torque, located by golden-section search.

    Candidates: every interior local maximum of ``amplitude`` (K, R, m) on the grid and every
    Campbell crossing ``n = 60 f_i / k`` of an undamped natural frequency inside the grid (a
    peak narrower than the grid spacing is found there). Each candidate is bracketed by its grid
    neighbours and maximised per spring (``iterations`` golden-section steps shrink the bracket
    by ``0.618**48 ~ 1e-10``), all brackets at once.

    Returns
    -------
    numpy.ndarray
        The peak speeds [rpm] (unsorted, possibly repeated).
    """
    rpm = np.asarray(rpm, dtype=float)
    if rpm.size < 3:
        return np.empty(0)
    lo_list, hi_list, order_list, spring_list = [], [], [], []
    m = amplitude.shape[2]
    for ki, order in enumerate(orders):
        for s in range(m):
            a = amplitude[ki, :, s]
            idx = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] >= a[2:]) & (a[1:-1] > 0)) + 1
            for i in idx:
                lo_list.append(rpm[i - 1])
                hi_list.append(rpm[i + 1])
                order_list.append(ki)
                spring_list.append(s)
        crossings = 60.0 * system.omega / (2.0 * math.pi) / order
        for c in crossings[(crossings > rpm[0]) & (crossings < rpm[-1])]:
            j = int(np.searchsorted(rpm, c))
            for s in range(m):
                lo_list.append(rpm[max(j - 1, 0)])
                hi_list.append(rpm[min(j, rpm.size - 1)] if rpm[min(j, rpm.size - 1)] > c
                               else rpm[min(j + 1, rpm.size - 1)])
                order_list.append(ki)
                spring_list.append(s)
    if not lo_list:
        return np.empty(0)
    lo = np.array(lo_list)
    hi = np.array(hi_list)
    oi = np.array(order_list)
    si = np.array(spring_list)
    rows = np.arange(lo.size)

    def value(x: np.ndarray) -> np.ndarray:
        return _torque_amplitude(system, oi, x, excitation, orders)[rows, si]

    x1 = hi - GOLDEN * (hi - lo)
    x2 = lo + GOLDEN * (hi - lo)
    f1, f2 = value(x1), value(x2)
    for _ in range(iterations):
        left = f1 >= f2  # the maximum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new_x1 = np.where(left, hi - GOLDEN * (hi - lo), x2)
        new_x2 = np.where(left, x1, lo + GOLDEN * (hi - lo))
        x1, x2 = new_x1, new_x2
        fresh = np.where(left, x1, x2)
        f_new = value(fresh)
        f1, f2 = np.where(left, f_new, f2), np.where(left, f1, f_new)
    best = 0.5 * (lo + hi)
    return best


def _base_order(orders: Sequence[float]) -> Fraction:
    """Greatest common divisor of the orders (rational, denominators up to 1000)."""
    fracs = [Fraction(float(o)).limit_denominator(1000) for o in orders]
    den = math.lcm(*(f.denominator for f in fracs))
    nums = [int(f * den) for f in fracs]
    return Fraction(math.gcd(*nums), den)


def _period(orders: Sequence[float]) -> float:
    """Common period [rad of crank angle] of all orders: ``2 pi / g``, ``g`` their greatest
    common divisor."""
    return 2.0 * math.pi / float(_base_order(orders))


def peak_to_peak(phasors: np.ndarray, orders: Sequence[float], *, per_period: int = 16,
                 newton: int = 3, backend: str = "numba") -> np.ndarray:
    """Peak-to-peak of ``s(theta) = sum_k Re(X_k e^{i k theta})`` over one common period
    (compiled kernel; the numpy reference with ``backend="numpy"``).

    The signal is sampled at ``per_period`` points per period of the highest order (spacing
    ``h``). Every local maximum of the samples within ``h^2/8 sum k^2 |X_k|`` of the largest
    (the bound of ``max s - max_j s(theta_j)``: the maximum lies within ``h/2`` of a sample and
    ``|s''| <= sum k^2 |X_k|``), and every such local minimum, is polished by ``newton`` Newton
    steps on ``s'(theta) = 0`` (``s' = sum Re(i k X_k e^{i k theta})``,
    ``s'' = -sum Re(k^2 X_k e^{i k theta})``): the extremes are exact, not sampled, even where
    two peaks of the signal are almost equally high.

    Parameters
    ----------
    phasors
        Shape ``(K, ...)``: the phasor of each order.

    Returns
    -------
    numpy.ndarray
        Shape ``(...)``. With one order it is ``2 |X|``.
    """
    phasors = np.asarray(phasors)
    if len(orders) == 1:
        return 2.0 * np.abs(phasors[0])
    k = np.asarray(orders, dtype=float)
    period = _period(orders)
    n = max(16, int(math.ceil(per_period * float(k.max()) * period / (2.0 * math.pi))))
    theta = np.arange(n) * (period / n)
    if backend == "numba":
        from drivetrain.response._kernels import peak_to_peak_kernel

        base = _base_order(orders)
        mult = np.array([round(Fraction(float(o)).limit_denominator(1000) / base)
                         for o in orders], dtype=np.int64)
        order = np.argsort(mult, kind="stable")
        cols = phasors.reshape(phasors.shape[0], -1)[order]  # (K, P), orders ascending
        arg = np.outer(k[order], theta)
        return peak_to_peak_kernel(np.ascontiguousarray(cols.real),
                                   np.ascontiguousarray(cols.imag), k[order], mult[order],
                                   float(base), np.cos(arg), np.sin(arg),
                                   np.cos(float(base) * theta), np.sin(float(base) * theta),
                                   period / n, newton).reshape(phasors.shape[1:])
    if backend != "numpy":
        raise ParameterError("unknown backend", key="backend", value=backend,
                             expected="'numba' or 'numpy'")
    flat = phasors.reshape(phasors.shape[0], -1).T  # (P, K)
    re, im = np.ascontiguousarray(flat.real), np.ascontiguousarray(flat.imag)
    sig = re @ np.cos(np.outer(k, theta)) - im @ np.sin(np.outer(k, theta))  # (P, N), BLAS
    h = period / n
    bound = h**2 / 8.0 * (np.abs(flat) @ k**2)  # max s - max_j s(theta_j) <= h^2/8 max|s''|
    before, after = np.roll(sig, 1, axis=1), np.roll(sig, -1, axis=1)
    hi, lo = sig.max(axis=1), sig.min(axis=1)
    top = (sig >= before) & (sig > after) & (sig >= (hi - bound)[:, None])
    bottom = (sig <= before) & (sig < after) & (sig <= (lo + bound)[:, None])
    rows, cols = np.nonzero(top | bottom)
    is_top = top[rows, cols]
    x = flat[rows]
    th = theta[cols]
    delta = np.zeros(rows.size)
    active = np.ones(rows.size, dtype=bool)
    for _ in range(newton):
        e = np.exp(1j * np.outer(th + delta, k))  # (C, K)
        d1 = np.real(np.sum(1j * k * x * e, axis=1))
        d2 = -np.real(np.sum(k**2 * x * e, axis=1))
        step = np.where(d2 != 0.0, d1 / np.where(d2 != 0.0, d2, 1.0), 0.0)
        # a step carrying the offset beyond one sample spacing has left the basin: stop there
        active &= (d2 != 0.0) & (np.abs(delta - step) < h)
        delta = np.where(active, delta - step, delta)
    value = np.real(np.sum(x * np.exp(1j * np.outer(th + delta, k)), axis=1))
    np.maximum.at(hi, rows[is_top], value[is_top])
    np.minimum.at(lo, rows[~is_top], value[~is_top])
    return (hi - lo).reshape(phasors.shape[1:])
