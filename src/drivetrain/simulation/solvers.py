"""Solvers: the compiled Dormand-Prince integrator and the scipy baseline.

Both take a :class:`~drivetrain.simulation.model.DrivetrainModel`, a start state, a
:class:`~drivetrain.simulation.torque.TorqueInput` and the output times, and return the states at
those times. They are interchangeable (PyBaMM-style): a manoeuvre does not know which one runs it.

:class:`CompiledSolver`
    An adaptive explicit Runge-Kutta pair compiled with numba together with the right-hand side
    (:mod:`drivetrain.simulation._kernels`): ``method="rk43"`` (default), the classic RK4 with an
    embedded third-order FSAL error estimate and cubic Hermite dense output, or
    ``method="dopri5"``, Dormand-Prince 5(4) with PI control and its quartic dense output. The
    local error of every step is kept below ``rtol * |y_i| + atol_i`` in the RMS norm of Hairer
    et al.; steps end on the knots of a torque table and never exceed ``h_max``.

    Why RK4(3) by default: the step is limited by stability, not accuracy - the gearbox and
    crankshaft modes (500-830 Hz) are lightly damped, with eigenvalues near the imaginary axis,
    where classic RK4 is stable up to ``h |lambda| = 2.83`` with 4 new evaluations per step
    while DOPRI5 needs 6 and is already weakly unstable there (``|R(iy)| > 1`` for ``y > 1``).
    Measured on the 3 s reference tip-in at rtol 1e-6: 25 200 evaluations against 37 500, the
    same error against a tight DOP853 reference (4e-4 against 6e-4 rad/s), 1.9x faster
    (``benchmarks/bench_simulation.py``). A callable torque ``T(t, omega)`` is coupled
    explicitly: sampled at the start of each ``coupling_step`` and held over it (first order in
    the coupling step; use a table, or :class:`ScipySolver`, when that matters).
:class:`ScipySolver`
    :func:`scipy.integrate.solve_ivp` on the plain numpy right-hand side
    (:class:`~drivetrain.simulation.reference.ReferenceRHS`), the validation baseline.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from drivetrain.errors import ParameterError, SimulationError
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.torque import TorqueInput

__all__ = ["CompiledSolver", "ScipySolver", "SolverOutput"]

_STATUS = {1: "a state became non-finite", 2: "a state exceeded its divergence limit",
           3: "the step size fell below round-off", 4: "the step limit was reached",
           5: "the element modes switched without end at one instant (Zeno pile-up of events)"}


@dataclass
class SolverOutput:
    """States at the output times and the solver statistics."""

    t: np.ndarray
    y: np.ndarray
    stats: dict[str, Any] = field(default_factory=dict)
    modes: np.ndarray | None = None
    """The element modes at the output times (``(len(t), n_modes)``; None: from the states)."""
    event_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Times [s] of the logged events (switches of the element modes), ascending."""
    event_codes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), dtype=np.int64))
    """Per event the mode index (:attr:`DrivetrainModel.mode_elements`) and the kind
    (:data:`drivetrain.simulation._kernels.EV_CLOSE` ...)."""


def _raise_failure(model: DrivetrainModel, status: int, t_stop: float, index: int,
                   y: np.ndarray) -> None:
    what = model.describe_state(int(index))
    value = f" = {float(y[index]):.6g}" if index >= 0 else ""
    raise SimulationError(
        f"the simulation diverged at t = {t_stop:.6g} s: {_STATUS.get(status, 'failure')}; "
        f"offending state: {what}{value}")


@dataclass(frozen=True)
class CompiledSolver:
    """Compiled adaptive DOPRI5 (see the module docstring).

    Parameters
    ----------
    rtol
        Relative tolerance.
    atol_torque
        Absolute tolerance of the spring twists, expressed as spring torque [N*m]
        (``atol_z = atol_torque / c_k``).
    atol_speed
        Absolute tolerance of the speeds [rad/s] and of the vehicle speed [m/s].
    h_max
        Largest step [s].
    max_steps
        Limit of attempted steps.
    coupling_step
        Sampling interval [s] of a callable torque.
    max_speed
        Divergence limit of any speed [rad/s or m/s]; the run stops with an error beyond it.
    method
        ``"rk43"`` (default) or ``"dopri5"``.
    stability_factor
        The step is also capped at ``stability_factor / rho``, ``rho`` the spectral radius of the
        Jacobian at the start state. The lightly damped high drivetrain modes (up to ~800 Hz)
        have nearly imaginary eigenvalues, where DOPRI5's stability function exceeds 1 slightly
        (DOPRI5: ``|R(iy)| <= 1.15`` for ``y <= 2.5``, 1.44 at 3, 3.7 at 4; RK4: ``<= 1`` up to
        2.83, then growing). Without the cap, a quiescent
        phase (the steady state before a tip-in) lets the step grow far past that limit until
        amplified round-off trips the error test, which leaves tolerance-level noise; with it
        the run stays at round-off level and takes as many steps during a transient as the
        error control would anyway. ``None`` disables the cap; the default (negative) picks 2.7
        for RK4(3) (``|R(2.7i)| = 0.72``) and 2.5 for DOPRI5.
    """

    rtol: float = 1e-6
    atol_torque: float = 1e-3
    atol_speed: float = 1e-6
    h_max: float = 1e-2
    max_steps: int = 50_000_000
    coupling_step: float = 1e-4
    max_speed: float = 1e5
    stability_factor: float | None = -1.0
    method: str = "rk43"

    @property
    def name(self) -> str:
        return f"{self.method}-numba"

    def _kernel(self) -> Any:
        from drivetrain.simulation import _kernels

        if self.method == "rk43":
            return _kernels.integrate_rk43
        if self.method == "dopri5":
            return _kernels.integrate
        raise ParameterError("must be 'rk43' or 'dopri5'", key="method", value=self.method)

    def step_limit(self, model: DrivetrainModel, y0: np.ndarray) -> float:
        """``min(h_max, stability_factor / rho(J(y0)))`` [s]."""
        if self.stability_factor is None:
            return self.h_max
        from drivetrain.simulation.linearise import jacobian

        factor = self.stability_factor
        if factor < 0:  # the method's default
            factor = 2.7 if self.method == "rk43" else 2.5
        rho = float(np.max(np.abs(np.linalg.eigvals(jacobian(model, y0)))))
        return min(self.h_max, factor / rho) if rho > 0 else self.h_max

    def solve(self, model: DrivetrainModel, y0: np.ndarray, torque: TorqueInput,
              t_eval: np.ndarray, t0: float = 0.0) -> SolverOutput:
        integrate = self._kernel()
        t_eval = np.ascontiguousarray(t_eval, dtype=float)
        t_end = float(t_eval[-1])
        atol = np.ascontiguousarray(model.default_atol(self.atol_torque, self.atol_speed))
        bound = np.ascontiguousarray(model.bounds(self.max_speed))
        y = np.ascontiguousarray(y0, dtype=float)
        h_max = self.step_limit(model, y)
        modes = model.start_modes(y, t0)
        start = time.perf_counter()
        if torque.function is None:  # is_table
            tt, tv, period = torque.kernel_table()
            (y_out, y_end, status, t_stop, bad, _h, n_steps, n_rej, n_rhs, modes_out, _m,
             n_ev, ev_t, ev_c) = integrate(y, float(t0), t_end, t_eval, self.rtol, atol, 0.0,
                                           h_max, self.max_steps, bound,
                                           *model.kernel_args(tt, tv, period), modes)
            if status != 0:
                _raise_failure(model, status, t_stop, bad, y_end)
        else:
            y_out = np.full((t_eval.size, model.ny), np.nan)
            modes_out = np.zeros((t_eval.size, model.n_modes), dtype=np.int64)
            n_steps = n_rej = n_rhs = n_ev = 0
            times: list[np.ndarray] = []
            codes: list[np.ndarray] = []
            h = 0.0
            t = float(t0)
            n_seg = max(1, int(math.ceil((t_end - t) / self.coupling_step - 1e-9)))
            edges = t + (t_end - t) * np.arange(n_seg + 1) / n_seg
            edges[-1] = t_end  # the rounding of the product must not drop the last output
            for a, b in zip(edges[:-1], edges[1:], strict=True):
                value = float(torque.function(a, float(model.k_eng @ y[model.m:model.m + model.n])))
                lo = np.searchsorted(t_eval, a, side="left" if a == t0 else "right")
                hi = np.searchsorted(t_eval, b, side="right")
                seg_out = np.ascontiguousarray(t_eval[lo:hi])
                args = model.kernel_args(np.array([a]), np.array([value]), 0.0)
                (y_seg, y, status, t_stop, bad, h, s1, s2, s3, m_seg, modes, s4, e_t,
                 e_c) = integrate(y, float(a), float(b), seg_out, self.rtol, atol, h, h_max,
                                  self.max_steps, bound, *args, modes)
                times.append(e_t)
                codes.append(e_c)
                if status != 0:
                    _raise_failure(model, status, t_stop, bad, y)
                y_out[lo:hi] = y_seg
                modes_out[lo:hi] = m_seg
                n_ev += s4
                n_steps += s1
                n_rej += s2
                n_rhs += s3
            ev_t = np.concatenate(times) if times else np.zeros(0)
            ev_c = (np.concatenate(codes) if codes else np.zeros((0, 2), dtype=np.int64))
        wall = time.perf_counter() - start
        return SolverOutput(t_eval, y_out, {
            "solver": self.name, "rtol": self.rtol, "atol_torque": self.atol_torque,
            "atol_speed": self.atol_speed, "h_max": h_max, "n_steps": int(n_steps),
            "n_rejected": int(n_rej), "n_rhs": int(n_rhs), "n_events": int(n_ev),
            "wall_time_s": wall}, modes_out, np.asarray(ev_t, dtype=float),
            np.asarray(ev_c, dtype=np.int64).reshape(-1, 2))


@dataclass(frozen=True)
class ScipySolver:
    """:func:`scipy.integrate.solve_ivp` on the numpy reference right-hand side.

    ``atol`` follows the same per-component scaling as :class:`CompiledSolver`.
    """

    method: str = "RK45"
    rtol: float = 1e-6
    atol_torque: float = 1e-3
    atol_speed: float = 1e-6
    h_max: float = 1e-2
    max_speed: float = 1e5
    name: str = "scipy"

    def solve(self, model: DrivetrainModel, y0: np.ndarray, torque: TorqueInput,
              t_eval: np.ndarray, t0: float = 0.0) -> SolverOutput:
        from scipy.integrate import solve_ivp

        from drivetrain.simulation.reference import ReferenceRHS

        if model.n_modes:
            raise ParameterError(
                "the scipy baseline has no event handling for backlash and friction elements "
                f"({', '.join((*model.lash_springs, *model.friction_springs))}); use "
                "CompiledSolver", key="solver", value=self.name)
        fun = ReferenceRHS(model, torque)
        atol = model.default_atol(self.atol_torque, self.atol_speed)
        start = time.perf_counter()
        sol = solve_ivp(fun, (float(t0), float(t_eval[-1])), np.asarray(y0, dtype=float),
                        method=self.method, t_eval=t_eval, rtol=self.rtol, atol=atol,
                        max_step=self.h_max)
        wall = time.perf_counter() - start
        if not sol.success:
            t_stop = float(sol.t[-1]) if sol.t.size else float(t0)
            raise SimulationError(f"the simulation failed at t = {t_stop:.6g} s: {sol.message}")
        y = sol.y.T
        bound = model.bounds(self.max_speed)
        over = np.argwhere(~np.isfinite(y) | (np.abs(y) > bound))
        if over.size:
            i, j = over[0]
            _raise_failure(model, 2, float(t_eval[i]), int(j), y[i])
        return SolverOutput(t_eval, y, {
            "solver": f"scipy-{self.method}", "rtol": self.rtol, "atol_torque": self.atol_torque,
            "atol_speed": self.atol_speed, "h_max": self.h_max, "n_steps": int(sol.t.size),
            "n_rejected": -1, "n_rhs": int(sol.nfev), "wall_time_s": wall})
