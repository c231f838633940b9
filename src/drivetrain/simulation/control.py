"""Discrete controllers in the time simulation: the engine torque computed at sample instants.

:func:`simulate_controlled` runs a manoeuvre as :func:`~drivetrain.simulation.simulate` does,
but at every sample instant ``t_k = k T_s`` a controller turns the manoeuvre's requested torque
and the measured speeds into the engine torque that acts over ``[t_k, t_k + T_s)`` (zero-order
hold, as an engine control unit's torque path); between the instants the compiled
error-controlled integrator steps on its own (the kernel call of
:class:`~drivetrain.simulation.solvers.CompiledSolver` for a callable torque, its step size
carried over).

:class:`SpeedDifferenceDamper` is the active shuffle damping ("anti-jerk") of the literature:
the torque request less ``K (omega_e - u omega_w)``, the speed difference between engine and
driven wheels through the overall ratio ``u`` - zero in steady driving and in rigid
acceleration, so it acts on the drivetrain's twist oscillation only - delivered after the
engine's torque delay of ``delay`` samples.
:func:`drivetrain.response.antijerk.design_speed_damper` picks ``K`` on the linearised
state-space model with python-control.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.simulation.protocols import Manoeuvre, System
    from drivetrain.simulation.result import SimulationResult
    from drivetrain.simulation.solvers import CompiledSolver

__all__ = ["Controller", "SpeedDifferenceDamper", "response_metrics", "simulate_controlled"]


class Controller(Protocol):
    """A discrete controller: ``update`` is called once per sample instant, in order."""

    sample_time: float

    def reset(self, request: float) -> None:
        """Start from steady driving under ``request`` [N*m]."""

    def update(self, t: float, request: float, signals: dict[str, float]) -> float:
        """The engine torque [N*m] over ``[t, t + sample_time)`` from the requested torque
        and the measured ``signals`` (``engine_speed``, ``wheel_speed`` [rad/s])."""


@dataclass
class SpeedDifferenceDamper:
    """``T = T_req - K (omega_e - u omega_w)``, delayed by ``delay`` samples.

    Parameters
    ----------
    gain
        ``K`` [N*m*s/rad].
    ratio
        ``u``: engine speed over the mean driven-wheel speed in the gear (overall ratio).
    sample_time
        ``T_s`` [s] (an engine control unit's torque path: 10 ms).
    delay
        The engine's torque delay [samples]: the torque commanded at ``t_k`` acts from
        ``t_(k + delay)``.
    """

    gain: float
    ratio: float
    sample_time: float = 0.01
    delay: int = 1
    _queue: list[float] = field(default_factory=list, init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_time) and self.sample_time > 0.0):
            raise ParameterError("must be positive", key="sample_time", value=self.sample_time,
                                 expected="s")
        if self.delay < 0:
            raise ParameterError("must not be negative", key="delay", value=self.delay,
                                 expected="samples")

    def reset(self, request: float) -> None:
        self._queue = [float(request)] * self.delay

    def update(self, t: float, request: float, signals: dict[str, float]) -> float:
        diff = signals["engine_speed"] - self.ratio * signals["wheel_speed"]
        self._queue.append(float(request) - self.gain * diff)
        return self._queue.pop(0)


def simulate_controlled(system: System, manoeuvre: Manoeuvre, controller: Controller,
                        solver: CompiledSolver | None = None) -> SimulationResult:
    """Run ``manoeuvre`` with the engine torque of ``controller`` (module docstring).

    Parameters
    ----------
    system
        A vehicle or a :class:`~drivetrain.simulation.model.DrivetrainModel`.
    manoeuvre
        Any manoeuvre with a torque table (``TipIn``, ``TipOut``): its torque is the request.
    controller
        The controller (:class:`Controller`).
    solver
        Default ``CompiledSolver()``.

    Returns
    -------
    SimulationResult
        With ``engine_torque`` the torque that acted (held over each sample interval).
    """
    from drivetrain.errors import SimulationError
    from drivetrain.simulation.result import SimulationResult
    from drivetrain.simulation.solvers import _STATUS, CompiledSolver
    from drivetrain.simulation.torque import TorqueInput

    solver = solver or CompiledSolver()
    prepared = manoeuvre.prepare(system)
    model = prepared.model
    if prepared.torque.function is not None:
        raise ParameterError("the requested torque must be a table", key="torque",
                             value=prepared.torque.source)
    kernel = solver._kernel()
    t_eval = np.ascontiguousarray(prepared.t_eval, dtype=float)
    t_end = float(t_eval[-1])
    ts = float(controller.sample_time)
    atol = np.ascontiguousarray(model.default_atol(solver.atol_torque, solver.atol_speed))
    bound = np.ascontiguousarray(model.bounds(solver.max_speed))
    y = np.ascontiguousarray(prepared.y0, dtype=float)
    h_max = solver.step_limit(model, y)
    modes = model.start_modes(y, 0.0)
    n_seg = max(1, int(math.ceil(t_end / ts - 1e-9)))
    edges = np.minimum(ts * np.arange(n_seg + 1), t_end)
    edges[-1] = t_end
    y_out = np.full((t_eval.size, model.ny), np.nan)
    modes_out = np.zeros((t_eval.size, model.n_modes), dtype=np.int64)
    controller.reset(float(prepared.torque(0.0)))
    applied: list[float] = []
    h = 0.0
    ws = model.slices()[1]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        w = y[ws]
        signals = {"engine_speed": float(model.engine_speed(y)),
                   "wheel_speed": float(np.mean(model.wheel_map @ w))}
        value = float(controller.update(float(a), float(prepared.torque(float(a))), signals))
        applied.append(value)
        lo = np.searchsorted(t_eval, a, side="left" if a == 0.0 else "right")
        hi = np.searchsorted(t_eval, b, side="right")
        args = model.kernel_args(np.array([a]), np.array([value]), 0.0)
        (y_seg, y, status, t_stop, bad, h, *_c, m_seg, modes, _n, _et, _ec) = kernel(
            y, float(a), float(b), np.ascontiguousarray(t_eval[lo:hi]), solver.rtol, atol, h,
            h_max, solver.max_steps, bound, *args, modes)
        if status != 0:
            raise SimulationError(f"the simulation diverged at t = {t_stop:.6g} s: "
                                  f"{_STATUS.get(int(status), 'failure')}; offending state: "
                                  f"{model.describe_state(int(bad))}")
        y_out[lo:hi] = y_seg
        modes_out[lo:hi] = m_seg
    # the held torque as a table: each value from t_k to just before t_(k+1)
    eps = 1e-9 * ts
    knots = np.ravel(np.column_stack([edges[:-1], edges[1:] - eps]))
    values = np.repeat(applied, 2)
    torque = TorqueInput.table(knots, values, source="<controller>")
    attrs = {**prepared.attrs, "controller": type(controller).__name__,
             "controller_sample_time_s": ts}
    return SimulationResult.from_solution(model, t_eval, y_out, torque, attrs,
                                          modes=modes_out)


def response_metrics(t: Any, acceleration: Any, t_event: float,
                     settle: float = 0.3) -> dict[str, float]:
    """First peak-to-peak and the time to 90 % of the requested acceleration of a tip-in
    (acceleration rises) or tip-out (falls).

    ``a_0``: the acceleration at ``t_event``; ``a_m``: the mean over the last ``settle``
    seconds (the acceleration the new torque asks for). ``t_90``: the first time after
    ``t_event`` at which ``a`` has covered 90 % of ``a_m - a_0`` (linear interpolation), less
    ``t_event``. ``peak_to_peak``: the first overshoot beyond ``a_m`` after ``t_90`` less the
    first undershoot after it (the first shuffle swing; 0 for a response that does not swing
    back).
    """
    t = np.asarray(t, dtype=float)
    a = np.asarray(acceleration, dtype=float)
    i0 = int(np.searchsorted(t, t_event))
    a0 = float(a[i0])
    am = float(np.mean(a[t >= t[-1] - settle]))
    sign = 1.0 if am >= a0 else -1.0
    x = sign * (a - a0)
    span = abs(am - a0)
    after = np.flatnonzero((t > t_event) & (x >= 0.9 * span))
    if after.size == 0:
        return {"t90": math.nan, "peak_to_peak": math.nan, "requested": am, "initial": a0}
    j = int(after[0])
    frac = (0.9 * span - x[j - 1]) / (x[j] - x[j - 1]) if x[j] != x[j - 1] else 0.0
    t90 = float(t[j - 1] + frac * (t[j] - t[j - 1]) - t_event)
    peak = trough = None
    for k in range(j + 1, x.size - 1):
        if peak is None and x[k] >= x[k - 1] and x[k] > x[k + 1] and x[k] > span:
            peak = k
        elif peak is not None and x[k] <= x[k - 1] and x[k] < x[k + 1]:
            trough = k
            break
    p2p = float(x[peak] - x[trough]) if peak is not None and trough is not None else 0.0
    return {"t90": t90, "peak_to_peak": p2p, "requested": am, "initial": a0}
