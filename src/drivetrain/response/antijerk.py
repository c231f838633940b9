"""The anti-jerk gain designed on the state-space model (python-control).

:func:`design_speed_damper` chooses the gain ``K`` of
:class:`~drivetrain.simulation.control.SpeedDifferenceDamper` on the full model linearised at
steady driving (:func:`~drivetrain.response.statespace.linear_model`), discretised with the
zero-order hold at the controller's sample time, with its torque delay in series; the
closed-loop poles ``z`` map to ``s = ln(z) / T_s`` and the shuffle's damping ratio
``zeta = -Re(s) / |s|``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivetrain.simulation.control import SpeedDifferenceDamper

__all__ = ["DamperDesign", "design_speed_damper"]


@dataclass(frozen=True)
class DamperDesign:
    """The anti-jerk gain chosen on the linear model, and the closed loop it gives.

    Attributes
    ----------
    gain
        ``K`` [N*m*s/rad].
    ratio
        ``u`` of the gear.
    sample_time, delay
        As :class:`SpeedDifferenceDamper`.
    open_loop_zeta, closed_loop_zeta
        Damping ratio of the shuffle without and with the controller.
    shuffle_hz
        Damped shuffle frequency of the closed loop [Hz].
    poles
        Closed-loop poles, continuous equivalents ``ln(z) / T_s`` [1/s].
    gains, zetas
        The gains scanned and the shuffle damping each gives.
    """

    gain: float
    ratio: float
    sample_time: float
    delay: int
    open_loop_zeta: float
    closed_loop_zeta: float
    shuffle_hz: float
    poles: np.ndarray
    gains: np.ndarray
    zetas: np.ndarray

    def controller(self) -> SpeedDifferenceDamper:
        """The controller with the chosen gain."""
        return SpeedDifferenceDamper(self.gain, self.ratio, self.sample_time, self.delay)

    def summary(self) -> list[str]:
        return [f"K = {self.gain:.4g} N*m*s/rad (T_s {self.sample_time * 1e3:g} ms, delay "
                f"{self.delay} samples): shuffle zeta {self.open_loop_zeta:.3f} -> "
                f"{self.closed_loop_zeta:.3f} at {self.shuffle_hz:.3f} Hz"]


def _shuffle_zeta(poles_z: np.ndarray, ts: float, near_hz: float) -> tuple[float, float,
                                                                         np.ndarray]:
    z = poles_z.astype(complex)
    s = np.log(z[np.abs(z) > 1e-12]) / ts  # the delay's poles at z = 0 are no mode
    osc = s[(s.imag > 0.0) & (s.imag / (2 * math.pi) < 0.45 / ts)]
    if osc.size == 0:
        return math.nan, math.nan, s
    i = int(np.argmin(np.abs(osc.imag / (2 * math.pi) - near_hz)))
    return float(-osc[i].real / abs(osc[i])), float(osc[i].imag / (2 * math.pi)), s


def design_speed_damper(vehicle: Any, gear: int, *, vehicle_speed: float = 5.0,
                        sample_time: float = 0.01, delay: int = 1,
                        gains: Any = None, target_zeta: float = 0.5) -> DamperDesign:
    """The gain ``K`` of :class:`SpeedDifferenceDamper` for a shuffle damping of
    ``target_zeta``.

    The full model linearised at steady driving at ``vehicle_speed`` (the
    :func:`~drivetrain.response.state_space` model, input ``engine_torque``, outputs
    ``engine_speed - u wheel_speed``) is discretised with the zero-order hold at ``T_s``
    (``control.c2d``), the torque delay ``z^-delay`` put in series, and the loop closed with
    every gain of ``gains`` (default 0-60 N*m*s/rad). The damping ratio of the closed-loop
    shuffle pole (the one nearest the open-loop shuffle frequency) is evaluated where every
    closed-loop pole lies inside the unit circle; the smallest gain that reaches
    ``target_zeta`` is chosen (a larger gain buys little damping for much more torque
    activity and less robustness), else the gain of the largest damping.
    """
    import control

    from drivetrain.response.statespace import linear_model
    from drivetrain.simulation.initial import steady_state
    from drivetrain.simulation.model import DrivetrainModel

    model = DrivetrainModel.from_vehicle(vehicle, gear)
    steady = steady_state(model, vehicle_speed=vehicle_speed)
    rpm = float(model.engine_speed(steady.y)) * 30.0 / math.pi
    ratio = float(model.engine_speed(steady.y)) / float(
        np.mean(model.wheel_map @ steady.y[model.slices()[1]]))
    lin = linear_model(vehicle, gear, boundary="linearised", operating_rpm=rpm,
                       outputs=["engine_speed", "wheel_speed"])
    c = lin.c[0] - ratio * lin.c[1]
    plant = control.ss(lin.a, lin.b, c[None, :], np.zeros((1, 1)))
    pz = control.c2d(plant, sample_time, method="zoh")
    loop = pz
    if delay:
        den = np.zeros(delay + 1)
        den[0] = 1.0
        loop = control.series(control.tf([1.0], den, sample_time), pz)
    open_poles = np.linalg.eigvals(lin.a)
    shuffle = open_poles[(open_poles.imag > 0)]
    shuffle = shuffle[np.argmin(shuffle.imag)]  # the lowest oscillatory mode
    zeta0 = float(-shuffle.real / abs(shuffle))
    f0 = float(shuffle.imag / (2 * math.pi))
    grid = np.linspace(0.0, 60.0, 121) if gains is None else np.asarray(gains, dtype=float)
    zetas = []
    for k in grid:
        poles_z = np.asarray(control.feedback(loop, k).poles())
        stable = bool(np.all(np.abs(poles_z) < 1.0))
        zetas.append(_shuffle_zeta(poles_z, sample_time, f0)[0] if stable else math.nan)
    zetas_arr = np.array(zetas)
    reach = np.flatnonzero(zetas_arr >= target_zeta)
    best = int(reach[0]) if reach.size else int(np.nanargmax(zetas_arr))
    closed = control.feedback(loop, grid[best])
    zeta, freq, poles = _shuffle_zeta(np.asarray(closed.poles()), sample_time, f0)
    return DamperDesign(gain=float(grid[best]), ratio=ratio, sample_time=sample_time,
                        delay=delay, open_loop_zeta=zeta0, closed_loop_zeta=zeta,
                        shuffle_hz=freq, poles=poles, gains=grid, zetas=zetas_arr)
