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
from drivetrain.response.excitation import Excitation, FlatExcitation

__all__ = ["amplitude_slope", "evaluate", "output_fields", "peak_to_peak", "peak_to_peak_parts",
           "refine_peaks", "rpm_to_omega"]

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


def output_fields(systems: dict[int, Any], orders: Sequence[float], rpm: np.ndarray,
                  excitation: Excitation, *, backend: str = "numba") -> dict[str, np.ndarray]:
    """Amplitude and phase of every output of every gear, as the result stores them.

    Returns
    -------
    dict
        The fields of :data:`~drivetrain.response._kernels_chain_outputs.SPRING_FIELDS`, shape
        ``(G, K, R, m)``, and of :data:`~drivetrain.response._kernels_chain_outputs.BODY_FIELDS`,
        shape ``(G, K, R, b)``; ``omega``, ``force`` (K, R); ``spring_torque_re``,
        ``spring_torque_im`` (K, G, m, R): the spring torque phasors, order-major, for
        :func:`peak_to_peak_parts`; ``vehicle_speed`` (G, K, R) for the linearised boundary.
        ``backend="numba"``: chains in one compiled pass per gear
        (:func:`~drivetrain.response._kernels_chain_outputs.chain_outputs`); ``"numpy"`` (and any
        linearised system): :func:`evaluate` per gear, then amplitude and phase (the
        reference).
    """
    from drivetrain.response._kernels_chain_outputs import BODY_FIELDS, SPRING_FIELDS
    from drivetrain.response._polar_kernels import polar

    rpm = np.asarray(rpm, dtype=float)
    gears = list(systems)
    omega = rpm_to_omega(orders, rpm)
    force = excitation.phasors(list(orders), rpm)
    first = systems[gears[0]]
    n_g, n_k, n_r = len(gears), len(orders), rpm.size
    m, n_b = len(first.network.spring_names), len(first.network.inertia_names)
    if backend == "numba" and all(s.boundary == "chain" for s in systems.values()):
        from drivetrain.response._kernels_chain_outputs import chain_outputs, sparse_rows

        springs = np.empty((len(SPRING_FIELDS), n_g, m, n_k, n_r))
        bodies = np.empty((len(BODY_FIELDS), n_g, n_b, n_k, n_r))
        total_re = np.empty((n_k, n_g, m, n_r))
        total_im = np.empty((n_k, n_g, m, n_r))
        w = np.ascontiguousarray(omega)
        f = np.ascontiguousarray(force, dtype=complex)
        for i, g in enumerate(gears):
            s = systems[g]
            chain_outputs(s.mass, s.stiffness, s.damping_matrix, s.force, w, f, s.bandwidth,
                          *sparse_rows(s.network.twist_map), *sparse_rows(s.network.inertia_map),
                          np.ascontiguousarray(s.network.stiffness, dtype=float),
                          np.ascontiguousarray(s.spring_damping, dtype=float), i, springs,
                          bodies, total_re, total_im)
        # views in the result's order (gear, order, rpm, spring | body): no copy
        out = dict(zip(SPRING_FIELDS, springs.transpose(0, 1, 3, 4, 2), strict=True))
        out.update(zip(BODY_FIELDS, bodies.transpose(0, 1, 3, 4, 2), strict=True))
        out.update(omega=omega, force=force, spring_torque_re=total_re,
                   spring_torque_im=total_im)
        return out
    if backend not in ("numba", "numpy"):
        raise ParameterError("unknown backend", key="backend", value=backend,
                             expected="'numba' or 'numpy'")
    results = [evaluate(systems[g], orders, rpm, excitation) for g in gears]
    stiff = np.stack([r["stiffness_torque"] for r in results])
    damp = np.stack([r["damper_torque"] for r in results])
    total = stiff + damp
    angle_amp, angle_phase = polar(np.stack([r["angle"] for r in results]))
    w = omega[None, :, :, None]
    out = {}
    for name, z in (("torque", total), ("stiffness_torque", stiff), ("damper_torque", damp)):
        out[f"{name}_amplitude"], out[f"{name}_phase"] = polar(z)
    out.update(angle_amplitude=angle_amp, angle_phase=angle_phase,
               speed_amplitude=angle_amp * w, acceleration_amplitude=angle_amp * w**2,
               omega=omega, force=force,
               spring_torque_re=np.ascontiguousarray(total.real.transpose(1, 0, 3, 2)),
               spring_torque_im=np.ascontiguousarray(total.imag.transpose(1, 0, 3, 2)))
    if first.boundary == "linearised":
        out["vehicle_speed"] = np.stack([r["vehicle_speed"] for r in results])
    return out


def amplitude_slope(system: Any, orders: np.ndarray | Sequence[float], rpm: np.ndarray,
                    excitation: Excitation) -> tuple[np.ndarray, np.ndarray]:
    """Torque amplitude ``|T|`` of every spring and its slope ``d|T|/dn`` [N*m/rpm] at pairs
    (order, engine speed), shapes ``(P, m)``.

    Chain: exact, ``d|T|/dn = Re(conj(T) T') / |T|`` with ``T = (c_k + i Omega d_k) g_k^T q``,
    ``T' = i Omega' d_k g_k^T q + (c_k + i Omega d_k) g_k^T q'`` and ``q'`` from the same
    factorisation (:func:`~drivetrain.response._kernels.harmonic_solve_slope`); the excitation's
    own slope ``dF/dn`` by a central difference of its phasors (exact for a flat or linearly
    interpolated one between its knots). Linearised boundary: central differences of ``|T|``
    (step ``1e-6 n``).
    """
    order = np.asarray(orders, dtype=float)
    rpm = np.asarray(rpm, dtype=float)
    uniq, inv = np.unique(order, return_inverse=True)

    def phasors(x: np.ndarray) -> np.ndarray:
        out = np.empty(x.size, dtype=complex)
        for i, o in enumerate(uniq):
            sel = inv == i
            out[sel] = excitation.phasors([float(o)], x[sel])[0]
        return out

    h = 1e-6 * np.maximum(rpm, 1.0)
    f = phasors(rpm)
    w = order * rpm * (math.pi / 30.0)
    dw = order * (math.pi / 30.0)
    if system.boundary != "chain":
        def amp(x: np.ndarray) -> np.ndarray:
            wx = order * x * (math.pi / 30.0)
            stiff, damp = system.spring_parts(wx, system.solve(wx, phasors(x), x))
            return np.abs(stiff + damp)

        return amp(rpm), (amp(rpm + h) - amp(rpm - h)) / (2.0 * h)[:, None]
    df = (phasors(rpm + h) - phasors(rpm - h)) / (2.0 * h)
    from drivetrain.response._kernels import harmonic_solve_slope

    q, dq = harmonic_solve_slope(system.mass, system.stiffness, system.damping_matrix,
                                 system.force, np.ascontiguousarray(w),
                                 np.ascontiguousarray(dw), f, df, system.bandwidth)
    g = system.network.twist_map
    c = system.network.stiffness
    d = system.spring_damping
    tw, dtw = q @ g.T, dq @ g.T
    coef = c + 1j * w[:, None] * d
    t = coef * tw
    dt = 1j * dw[:, None] * d * tw + coef * dtw
    a = np.abs(t)
    slope = np.real(np.conj(t) * dt) / np.where(a > 0.0, a, 1.0)
    return a, slope


def refine_peaks(system: Any, orders: Sequence[float], rpm: np.ndarray,
                 excitation: Excitation, *, rtol: float = 1e-10,
                 iterations: int = 60) -> np.ndarray:
    """Engine speeds of the peaks of every spring torque between grid speeds.

    The slope ``d|T|/dn`` (:func:`amplitude_slope`) is evaluated on the grid and at every
    Campbell crossing ``n = 60 f_i / k`` of an undamped natural frequency inside it (so that a
    peak narrower than the grid spacing is bracketed too). Wherever it changes sign from
    positive to negative between two neighbouring speeds, the first and last grid intervals
    included, a maximum lies in between: its speed is the root of the slope, found by the
    Illinois variant of regula falsi (superlinear, the bracket kept), all brackets at once, to
    ``rtol`` relative. A maximum on the grid's edge needs no refinement: the amplitude is largest
    at the edge itself (:meth:`ForcedResponse.peaks` flags it).

    Returns
    -------
    numpy.ndarray
        The peak speeds [rpm] (unsorted, possibly repeated).
    """
    rpm = np.asarray(rpm, dtype=float)
    if rpm.size < 2:
        return np.empty(0)
    pts = [rpm]
    for order in orders:
        crossings = 60.0 * system.omega / (2.0 * math.pi) / order
        pts.append(crossings[(crossings > rpm[0]) & (crossings < rpm[-1])])
    grid = np.unique(np.concatenate(pts))
    k = len(orders)
    order_of = np.repeat(np.asarray(orders, dtype=float), grid.size)
    if system.boundary == "chain" and type(excitation) is FlatExcitation:  # exact: F constant
        from drivetrain.response._kernels import refine_chain

        return refine_chain(system.mass, system.stiffness, system.damping_matrix, system.force,
                            system.network.twist_map, system.network.stiffness,
                            system.spring_damping, order_of, np.tile(grid, k),
                            np.full(order_of.size, complex(excitation.amplitude)),
                            system.bandwidth, rtol, iterations)
    _, slope = amplitude_slope(system, order_of, np.tile(grid, k), excitation)
    slope = slope.reshape(k, grid.size, -1)
    ki, ii, si = np.nonzero((slope[:, :-1, :] > 0.0) & (slope[:, 1:, :] < 0.0))
    if ki.size == 0:
        return np.empty(0)
    lo, hi = grid[ii], grid[ii + 1]
    s_lo, s_hi = slope[ki, ii, si], slope[ki, ii + 1, si]
    o = np.asarray(orders, dtype=float)[ki]
    rows = np.arange(ki.size)
    side = np.zeros(ki.size, dtype=np.int8)  # which end moved last: -1 lo, +1 hi
    x = 0.5 * (lo + hi)
    active = np.ones(ki.size, dtype=bool)
    for _ in range(iterations):
        sel = np.flatnonzero(active)
        if sel.size == 0:
            break
        x_new = lo[sel] - s_lo[sel] * (hi[sel] - lo[sel]) / (s_hi[sel] - s_lo[sel])
        x_new = np.clip(x_new, lo[sel], hi[sel])
        _, sl = amplitude_slope(system, o[sel], x_new, excitation)
        s_new = sl[rows[: sel.size], si[sel]]
        up = s_new > 0.0
        # Illinois: halve the stale end's slope when the same end moved twice
        stale_hi = up & (side[sel] == -1)
        stale_lo = ~up & (side[sel] == 1)
        s_hi[sel[stale_hi]] *= 0.5
        s_lo[sel[stale_lo]] *= 0.5
        lo[sel[up]], s_lo[sel[up]] = x_new[up], s_new[up]
        hi[sel[~up]], s_hi[sel[~up]] = x_new[~up], s_new[~up]
        side[sel] = np.where(up, -1, 1)
        done = (np.abs(x_new - x[sel]) <= rtol * x_new) | (s_new == 0.0) | (
            hi[sel] - lo[sel] <= rtol * x_new)
        x[sel] = x_new
        active[sel[done]] = False
    return x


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


def peak_to_peak(phasors: np.ndarray, orders: Sequence[float], *, per_period: int = 8,
                 newton: int = 12, backend: str = "numba") -> np.ndarray:
    """Peak-to-peak of ``s(theta) = sum_k Re(X_k e^{i k theta})`` over one common period
    (compiled kernel; the numpy reference with ``backend="numpy"``).

    The signal is sampled at ``per_period`` points per period of the highest order (spacing
    ``h``). Every local maximum of the samples within ``h^2/8 sum k^2 |X_k|`` of the largest
    (the bound of ``max s - max_j s(theta_j)``: the maximum lies within ``h/2`` of a sample and
    ``|s''| <= sum k^2 |X_k|``), and every such local minimum, is polished by ``newton``
    safeguarded Newton steps on ``s'(theta) = 0`` (``s' = sum Re(i k X_k e^{i k theta})``,
    ``s'' = -sum Re(k^2 X_k e^{i k theta})``), kept within one spacing of the sample: a step is
    taken only if it makes the value more extreme, otherwise it is halved; where ``s''`` has
    the wrong sign the step goes half a spacing uphill. The value is therefore always a value
    of the signal and never less extreme than the sample, and flat extremes (``s''`` near 0,
    where plain Newton overshoots) are found too, not only regular ones. The compiled kernel
    (:func:`~drivetrain.response._kernels_peak_to_peak.peak_to_peak_kernel`) takes bounded Halley
    steps instead and closes a candidate by the second-order Taylor value of its last step
    where the Lagrange remainder bound is below ``1e-16 sum |X_k|``: the same extremes to
    round-off with about half the evaluations.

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
    if backend == "numba":
        return peak_to_peak_parts(phasors.real, phasors.imag, orders, per_period=per_period,
                                  newton=newton)
    k = np.asarray(orders, dtype=float)
    period = _period(orders)
    n = max(16, int(math.ceil(per_period * float(k.max()) * period / (2.0 * math.pi))))
    theta = np.arange(n) * (period / n)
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
    sg = np.where(top[rows, cols], 1.0, -1.0)  # the maxima of sg s are sought
    x = flat[rows]
    th = theta[cols]

    def derivatives(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``sg s``, ``sg s'``, ``sg s''`` at ``theta_j + delta``."""
        e = x * np.exp(1j * np.outer(th + delta, k))  # (C, K)
        return (sg * np.real(e.sum(axis=1)), -sg * np.imag(e @ k),
                -sg * np.real(e @ k**2))

    delta = np.zeros(rows.size)
    value, d1, d2 = derivatives(delta)
    scale = np.ones(rows.size)
    for _ in range(newton):
        step = np.where(d2 < 0.0, -d1 / np.where(d2 < 0.0, d2, -1.0), np.copysign(h / 2, d1))
        trial = np.clip(delta + scale * step, -h, h)
        v, t1, t2 = derivatives(trial)
        better = v >= value
        delta = np.where(better, trial, delta)
        value = np.where(better, v, value)
        d1 = np.where(better, t1, d1)
        d2 = np.where(better, t2, d2)
        scale = np.where(better, 1.0, 0.5 * scale)
    is_top = sg > 0.0
    np.maximum.at(hi, rows[is_top], value[is_top])
    np.minimum.at(lo, rows[~is_top], -value[~is_top])
    return (hi - lo).reshape(phasors.shape[1:])


def peak_to_peak_parts(real: np.ndarray, imag: np.ndarray, orders: Sequence[float], *,
                       per_period: int = 8, newton: int = 12) -> np.ndarray:
    """:func:`peak_to_peak` (compiled kernel) of the phasors ``real + i imag``, each shape
    ``(K, ...)``, given as their parts (no complex array is formed or copied when the parts are
    contiguous and the orders ascending)."""
    from drivetrain.response._kernels_peak_to_peak import peak_to_peak_kernel

    shape = np.shape(real)[1:]
    if len(orders) == 1:
        return 2.0 * np.hypot(real[0], imag[0])
    k = np.asarray(orders, dtype=float)
    period = _period(orders)
    n = max(16, int(math.ceil(per_period * float(k.max()) * period / (2.0 * math.pi))))
    theta = np.arange(n) * (period / n)
    base = _base_order(orders)
    mult = np.array([round(Fraction(float(o)).limit_denominator(1000) / base)
                     for o in orders], dtype=np.int64)
    order = np.argsort(mult, kind="stable")
    re = np.reshape(real, (len(orders), -1))
    im = np.reshape(imag, (len(orders), -1))
    if np.any(np.diff(mult) < 0):  # the kernel raises the rotation through ascending powers
        re, im = re[order], im[order]
    k, mult = k[order], mult[order]
    arg = np.outer(k, theta)
    return peak_to_peak_kernel(np.ascontiguousarray(re, dtype=float),
                               np.ascontiguousarray(im, dtype=float), k, mult, float(base),
                               np.cos(arg), np.sin(arg), np.cos(float(base) * theta),
                               np.sin(float(base) * theta), period / n, newton).reshape(shape)
