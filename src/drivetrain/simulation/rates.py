"""Rates and event times from the model's right-hand side, independent of the output sample rate.

Differences of output samples depend on the sample rate: a backlash closing puts a kink into the
spring torque and a jump into the jerk somewhere inside a sample interval, and a secant or a
central difference straddles it (the reference tip-out gave a torque rate of -1.06e5 N*m/s at
1 kHz output and -2.35e5 N*m/s at 50 kHz). Here every rate comes from the model itself:

* the rate of an output ``g(t, y)`` (a spring torque, the longitudinal acceleration) is its
  derivative along the flow, ``dg/dt = dg/dy f(t, y) + dg/dt|_y``, by a central difference along
  ``f``, ``(g(t + e, y + e f) - g(t - e, y - e f)) / (2 e)`` with ``e`` = :data:`FLOW_STEP`, in
  the element modes of the state. For the linear and the backlash law (``c z + d dz/dt``) this is
  ``c dz/dt + d d2z/dt2`` exactly (``g`` is linear in ``y``; round-off only); the jerk is
  ``da/dt = grad(a) . f`` of the tire and road-load law, with an error ``O(e^2)``;
* the state between two output samples is the solution of the right-hand side from the sample
  before, in that sample's modes, by the classical fourth-order Runge-Kutta method with steps of
  at most ``0.1 / rho`` (``rho`` the spectral radius of the Jacobian there: a local error of
  ``(0.1)^5 / 120`` relative per step), so no event may fall inside that interval;
* a backlash crossing (the contact opens, the gap is crossed, the new flank closes) is located
  on those local solutions with the integrator's own event functions (the margins ``g+``,
  ``g-`` of :func:`drivetrain.simulation._kernels.margins`: overlap and contact torque), by
  Brent's method to 1e-13 s.

The engine torque between the samples is the manoeuvre's torque input when the result still has
it (a result built by :meth:`SimulationResult.from_solution` in this process), else its sampled
values, linear in between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.simulation.torque import TorqueInput

if TYPE_CHECKING:
    from drivetrain.simulation.model import DrivetrainModel

__all__ = ["FLOW_STEP", "Flow", "LashCrossing"]

FLOW_STEP = 1e-7
"""Step ``e`` [s] of the central difference along the flow (truncation ``e^2 (2 pi f)^2 / 6``:
below 1e-6 relative up to 1 kHz content; round-off ``1e-16 |g| / e``)."""


@dataclass(frozen=True)
class LashCrossing:
    """A crossing of the backlash gap of one spring.

    Attributes
    ----------
    spring
        The lashed spring.
    flank_before, flank_after
        The flanks in contact before and after (+1 / -1).
    t_open, t_close
        The contact opens (the element torque reaches zero) and closes on the other flank [s].
    y_close
        The state at ``t_close``.
    modes_close
        The element modes just after the closing (the new flank in contact).
    """

    spring: str
    flank_before: int
    flank_after: int
    t_open: float
    t_close: float
    y_close: np.ndarray
    modes_close: np.ndarray


class Flow:
    """The model's right-hand side around the output samples of one run.

    Parameters
    ----------
    model
        The model of the run.
    t, y, modes
        Output times [s], states ``(N, ny)`` and element modes ``(N, n_modes)`` (None: those
        each state implies).
    torque
        The engine torque input of the run; None: a table of ``engine_torque`` (the sampled
        values, linear in between).
    engine_torque
        The sampled engine torque [N*m] (used without ``torque``).
    """

    def __init__(self, model: DrivetrainModel, t: np.ndarray, y: np.ndarray,
                 modes: np.ndarray | None, torque: TorqueInput | None = None,
                 engine_torque: np.ndarray | None = None) -> None:
        self.model = model
        self.t = np.ascontiguousarray(t, dtype=float)
        self.y = np.ascontiguousarray(y, dtype=float)
        self.modes = model.sample_modes(self.t, self.y, modes)
        if torque is None or torque.function is not None:
            if engine_torque is None:
                raise ParameterError("the engine torque is needed between the samples",
                                     key="engine_torque")
            torque = TorqueInput.table(self.t, np.asarray(engine_torque, dtype=float),
                                       source="<sampled engine torque>")
        self._args = model.kernel_args(*torque.kernel_table())
        self._rho: float | None = None

    # -- evaluations ----------------------------------------------------------------------------
    def evaluate(self, t: np.ndarray, y: np.ndarray, modes: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
        """``(f, tau)``: the right-hand side and the spring torques at the states ``y`` ``(K,
        ny)`` at times ``t`` in the element ``modes`` ``(K, n_modes)`` (compiled kernel)."""
        from drivetrain.simulation import _kernels

        # contiguous and writeable, as everywhere else: a read-only array (a dataset's values,
        # a broadcast) is another type to numba, and each type another compilation
        t = np.require(np.atleast_1d(t), dtype=float, requirements=("C", "W"))
        y = np.require(np.atleast_2d(y), dtype=float, requirements=("C", "W"))
        modes = np.require(np.broadcast_to(
            np.asarray(modes, dtype=np.int64).reshape(-1, self.model.n_modes)
            if self.model.n_modes else np.zeros((1, 0), dtype=np.int64),
            (t.size, self.model.n_modes)), dtype=np.int64, requirements=("C", "W"))
        dy, tau, _slip, _force, _extra = _kernels.outputs(  # type: ignore[call-arg]
            t, y, *self._args, modes)
        return dy, tau

    def rates(self, t: np.ndarray, y: np.ndarray, modes: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
        """``(dtau/dt (K, m), da/dt (K,))``: the rates of the spring torques [N*m/s] and of the
        longitudinal acceleration [m/s^3] along the flow (module docstring); the jerk is NaN
        without a vehicle."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        y = np.atleast_2d(np.asarray(y, dtype=float))
        nm = self.model.n_modes
        modes = (np.asarray(modes, dtype=np.int64).reshape(-1, nm) if nm
                 else np.zeros((t.size, 0), dtype=np.int64))
        if modes.shape[0] == 1 and t.size > 1:
            modes = np.repeat(modes, t.size, axis=0)
        f, _ = self.evaluate(t, y, modes)
        e = FLOW_STEP
        both_t = np.concatenate([t + e, t - e])
        both_y = np.concatenate([y + e * f, y - e * f])
        both_m = np.concatenate([modes, modes])
        df, dtau = self.evaluate(both_t, both_y, both_m)
        k = t.size
        tau_rate = (dtau[:k] - dtau[k:]) / (2 * e)
        iv = self.model.m + self.model.n
        jerk = ((df[:k, iv] - df[k:, iv]) / (2 * e) if self.model.has_vehicle
                else np.full(k, math.nan))
        return tau_rate, jerk

    def sample_rates(self, index: np.ndarray | slice | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`rates` at the output samples ``index`` (default: all), in their modes."""
        sel = slice(None) if index is None else index
        return self.rates(self.t[sel], self.y[sel], self.modes[sel])

    # -- local solutions ------------------------------------------------------------------------
    @property
    def rho(self) -> float:
        """Spectral radius of the Jacobian at the first sample [1/s] (the local step scale)."""
        if self._rho is None:
            from drivetrain.simulation.linearise import jacobian

            rho = float(np.max(np.abs(np.linalg.eigvals(jacobian(self.model, self.y[0])))))
            self._rho = rho if math.isfinite(rho) and rho > 0 else 1e4
        return self._rho

    def dense(self, t0: float, y0: np.ndarray, modes: np.ndarray, t1: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, y, f)`` at the nodes of the solution through ``(t0, y0)`` in fixed ``modes`` up
        to ``t1`` (RK4, steps of at most ``0.1 / rho``; ``t1`` may lie before ``t0``)."""
        span = float(t1) - float(t0)
        n = max(2, int(math.ceil(abs(span) * self.rho / 0.1)))
        h = span / n
        md = np.asarray(modes, dtype=np.int64).reshape(1, -1)
        y = np.asarray(y0, dtype=float).copy()
        ts = float(t0) + h * np.arange(n + 1)
        ys = np.empty((n + 1, y.size))
        fs = np.empty((n + 1, y.size))

        def f(t: float, x: np.ndarray) -> np.ndarray:
            return self.evaluate(np.array([t]), x[None, :], md)[0][0]

        for i in range(n):
            t = float(ts[i])
            k1 = f(t, y)
            ys[i], fs[i] = y, k1
            k2 = f(t + h / 2, y + h / 2 * k1)
            k3 = f(t + h / 2, y + h / 2 * k2)
            k4 = f(t + h, y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ys[n], fs[n] = y, f(float(ts[n]), y)
        return ts, ys, fs

    def advance(self, t0: float, y0: np.ndarray, modes: np.ndarray, t1: float) -> np.ndarray:
        """The state at ``t1`` of the solution through ``(t0, y0)`` in fixed ``modes``
        (:meth:`dense`)."""
        if float(t1) == float(t0):
            return np.asarray(y0, dtype=float).copy()
        return self.dense(t0, y0, modes, t1)[1][-1]

    def window(self, t_start: float, y_start: np.ndarray, modes_start: np.ndarray,
               t_end: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(t, y, modes)`` at the nodes of the local solution over ``[t_start, t_end]``: from
        the start state to the next sample, then every sample interval from its sample in its
        modes (RK4 as :meth:`dense`, all intervals at once); an interval whose backlash mode
        changes is split at its event (the margin's root, as :meth:`lash_crossing`) and
        continued in the new modes; one where a friction mode changes keeps its two samples
        only. At an event both sides are nodes (the same time, the old and the new modes)."""
        t, y, md = self.t, self.y, self.modes
        inside = np.flatnonzero((t > t_start) & (t <= t_end))
        if inside.size == 0:
            return (np.array([t_start]), np.asarray(y_start, dtype=float)[None, :],
                    np.asarray(modes_start, dtype=np.int64)[None, :])
        t0 = np.concatenate([[t_start], t[inside[:-1]]])
        y0 = np.concatenate([np.asarray(y_start, dtype=float)[None, :], y[inside[:-1]]])
        m0 = np.concatenate([np.asarray(modes_start, dtype=np.int64)[None, :], md[inside[:-1]]])
        t1 = t[inside]
        span = t1 - t0
        n = max(2, int(math.ceil(float(np.max(span)) * self.rho / 0.1)))
        h = (span / n)[:, None]
        nodes_t = t0[:, None] + (span / n)[:, None] * np.arange(n + 1)[None, :]
        nodes_y = np.empty((t0.size, n + 1, y.shape[1]))
        nodes_f = np.empty_like(nodes_y)
        cur = y0.copy()
        for i in range(n):
            tt = nodes_t[:, i]
            k1 = self.evaluate(tt, cur, m0)[0]
            nodes_y[:, i], nodes_f[:, i] = cur, k1
            k2 = self.evaluate(tt + h[:, 0] / 2, cur + h / 2 * k1, m0)[0]
            k3 = self.evaluate(tt + h[:, 0] / 2, cur + h / 2 * k2, m0)[0]
            k4 = self.evaluate(tt + h[:, 0], cur + h * k3, m0)[0]
            cur = cur + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        nodes_y[:, n], nodes_f[:, n] = cur, self.evaluate(t1, cur, m0)[0]
        nl = self.model.n_lash
        out_t: list[np.ndarray] = []
        out_y: list[np.ndarray] = []
        out_m: list[np.ndarray] = []
        for s in range(t0.size):
            m_end = md[inside[s]]
            changed = np.flatnonzero(m_end != m0[s])
            if changed.size == 0:
                out_t.append(nodes_t[s, :n])
                out_y.append(nodes_y[s, :n])
                out_m.append(np.repeat(m0[s][None, :], n, axis=0))
                continue
            if changed.size > 1 or changed[0] >= nl:
                out_t.append(nodes_t[s, :1])
                out_y.append(nodes_y[s, :1])
                out_m.append(m0[s][None, :])
                continue
            e = int(changed[0])
            k_sp = self.model.network.spring_names.index(self.model.lash_springs[e])
            before, after = int(m0[s][e]), int(m_end[e])
            flank, sign = (before, 1.0) if before != 0 else (after, -1.0)
            try:
                t_ev, y_ev = self._root_on(k_sp, flank, sign, nodes_t[s], nodes_y[s],
                                           nodes_f[s])
            except ParameterError:
                out_t.append(nodes_t[s, :1])
                out_y.append(nodes_y[s, :1])
                out_m.append(m0[s][None, :])
                continue
            keep = nodes_t[s] < t_ev
            new = m0[s].copy()
            new[e] = 0 if before != 0 else after
            ts2, ys2, _ = self.dense(t_ev, y_ev, new, float(t1[s]))
            out_t += [nodes_t[s, keep], np.array([t_ev]), ts2[:-1]]
            out_y += [nodes_y[s, keep], y_ev[None, :], ys2[:-1]]
            out_m += [np.repeat(m0[s][None, :], int(keep.sum()) + 1, axis=0),
                      np.repeat(new[None, :], ts2.size - 1, axis=0)]
        out_t.append(t1[-1:])
        out_y.append(y[inside[-1:]])
        out_m.append(md[inside[-1:]])
        return np.concatenate(out_t), np.concatenate(out_y), np.concatenate(out_m)

    def state_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(y, modes)`` at ``t`` from the sample before (in its modes; the caller makes sure
        no event lies between)."""
        k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 1))
        return self.advance(self.t[k], self.y[k], self.modes[k], t), self.modes[k]

    # -- backlash -------------------------------------------------------------------------------
    def _margin(self, spring: int, flank: int, y: np.ndarray) -> float:
        """The integrator's margin of ``flank`` (+1 / -1) of lashed ``spring``: ``min(overlap,
        overlap + (d/c) dz/dt)`` (positive exactly in contact on that flank)."""
        model = self.model
        sp = model.springs[spring]
        b = 0.5 * sp.lash
        z = float(y[spring])
        rate = float(model.G[spring] @ y[model.m:model.m + model.n])
        gap = flank * z - b
        return min(gap, gap + flank * sp.damping / sp.stiffness * rate)

    def _root_on(self, spring: int, flank: int, sign: float, ts: np.ndarray, ys: np.ndarray,
                 fs: np.ndarray) -> tuple[float, np.ndarray]:
        """The time at which ``sign * margin`` changes sign on the nodes ``(ts, ys, fs)`` of a
        local solution, and the state there: the cubic Hermite interpolant between the nodes
        (error ``O(h^4)``, far below the RK4 error at ``h <= 0.1 / rho``), Brent's method on
        it."""
        from scipy.optimize import brentq

        def state(s: float) -> np.ndarray:
            i = int(np.clip(np.searchsorted(ts, s, side="right") - 1, 0, ts.size - 2))
            h = ts[i + 1] - ts[i]
            u = (s - ts[i]) / h
            h00, h10 = (1 + 2 * u) * (1 - u) ** 2, u * (1 - u) ** 2
            h01, h11 = u * u * (3 - 2 * u), u * u * (u - 1)
            return h00 * ys[i] + h10 * h * fs[i] + h01 * ys[i + 1] + h11 * h * fs[i + 1]

        def g(s: float) -> float:
            return sign * self._margin(spring, flank, state(s))

        g0, g1 = g(float(ts[0])), g(float(ts[-1]))
        if g0 == 0.0:
            return float(ts[0]), np.asarray(ys[0], dtype=float)
        if g0 * g1 > 0:
            raise ParameterError(f"no margin crossing found between {ts[0]!r} and {ts[-1]!r} s",
                                 key="spring")
        root = float(brentq(g, float(ts[0]), float(ts[-1]), xtol=1e-13,
                            rtol=4 * np.finfo(float).eps))
        return root, state(root)

    def _root(self, spring: int, flank: int, sign: float, modes: np.ndarray,
              t0: float, y0: np.ndarray, t_end: float) -> tuple[float, np.ndarray]:
        """:meth:`_root_on` the solution through ``(t0, y0)`` in ``modes`` up to ``t_end``."""
        return self._root_on(spring, flank, sign, *self.dense(t0, y0, modes, t_end))

    def lash_crossing(self, spring: str, t_event: float = -math.inf) -> LashCrossing:
        """The first crossing of the gap of the lashed ``spring`` after ``t_event``: the contact
        on one flank opens, the other flank closes (module docstring).

        Raises
        ------
        ParameterError
            If the spring has no backlash in this model, or its gap is not crossed.
        """
        model = self.model
        if spring not in model.lash_springs:
            raise ParameterError("has no backlash in this run", key="spring", value=spring)
        e = model.lash_springs.index(spring)
        k_sp = model.network.spring_names.index(spring)
        flank = self.modes[:, e]
        start = int(np.searchsorted(self.t, t_event))
        nz = np.flatnonzero(flank[start:] != 0)
        if nz.size == 0:
            raise ParameterError("the backlash is never in contact after the event",
                                 key="spring", value=spring)
        first = start + int(nz[0])
        before = int(flank[first])
        other = np.flatnonzero(flank[first:] == -before)
        if other.size == 0:
            raise ParameterError("the backlash gap is not crossed: the contact never changes "
                                 "flank", key="spring", value=spring)
        k_new = first + int(other[0])  # first sample on the new flank
        k_open = first + int(np.flatnonzero(flank[first:k_new + 1] != before)[0]) - 1
        # the opening: on the old flank's solution from the last sample in contact
        t_open, y_open = self._root(k_sp, before, 1.0, self.modes[k_open],
                                    self.t[k_open], self.y[k_open], self.t[k_open + 1])
        gap_modes = self.modes[k_open].copy()
        gap_modes[e] = 0
        # the closing: on the gap's solution from the last sample in the gap (or the opening)
        k_gap = k_new - 1
        t0, y0 = ((t_open, y_open) if k_gap <= k_open else (self.t[k_gap], self.y[k_gap]))
        if k_gap > k_open:
            gap_modes = self.modes[k_gap].copy()
        t_close, y_close = self._root(k_sp, -before, -1.0, gap_modes, float(t0), y0,
                                      float(self.t[k_new]))
        new_modes = gap_modes.copy()
        new_modes[e] = -before
        return LashCrossing(spring, before, -before, t_open, t_close, y_close, new_modes)

