"""Synthetic tip-in signals with closed-form shuffle figures, for the measurement-comparison tests.

The acceleration is the step response of an underdamped second-order system switched on at
``t0``: ``a(t) = a_m (1 - exp(-s tau) (cos(w tau) + s / w sin(w tau)))``, ``tau = t - t0 >= 0``.
Its derivative is ``a_m (s^2 + w^2) / w exp(-s tau) sin(w tau)``, so the extrema lie exactly at
``w tau = k pi``: first maximum ``a_m (1 + e^{-s pi / w})``, first minimum
``a_m (1 - e^{-2 s pi / w})``, maxima one period ``2 pi / w`` apart whose excursions about
``a_m`` shrink by ``e^{-2 pi s / w}``. Hence the closed forms below.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from drivetrain.simulation import SimulationResult

SIGMA = 2.0  # decay rate s [1/s]
FREQ = 2.9  # damped frequency [Hz]
OMEGA = 2 * math.pi * FREQ
A_MEAN = 1.5  # level after the tip-in [m/s^2]
T0 = 0.5  # tip-in time [s]
G_N = 9.80665  # standard gravity [m/s^2] (CGPM 1901)

_E = math.exp(-SIGMA * math.pi / OMEGA)
PEAK_TO_PEAK = A_MEAN * (_E + _E**2)
# delta / sqrt(4 pi^2 + delta^2) with the log decrement delta = 2 pi s / w
DAMPING_RATIO = SIGMA / math.hypot(SIGMA, OMEGA)


def acceleration(t: np.ndarray, delay: float = 0.0) -> np.ndarray:
    """The synthetic acceleration [m/s^2], shown ``delay`` [s] late."""
    tau = np.asarray(t, dtype=float) - T0 - delay
    pos = np.clip(tau, 0.0, None)
    a = A_MEAN * (1 - np.exp(-SIGMA * pos) * (np.cos(OMEGA * pos)
                                               + SIGMA / OMEGA * np.sin(OMEGA * pos)))
    return np.where(tau >= 0.0, a, 0.0)


def simulation_result(duration: float = 3.0, dt: float = 1e-3) -> SimulationResult:
    """A :class:`SimulationResult` holding the synthetic acceleration (what result.nc holds)."""
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    ds = xr.Dataset({"acceleration": ("time", acceleration(t), {"units": "m/s^2"})},
                    coords={"time": ("time", t, {"units": "s"})}, attrs={"t_tip_s": T0})
    return SimulationResult(ds)


def write_csv(path, t: np.ndarray, values: np.ndarray, header: str, *, time_scale: float = 1.0,
              value_scale: float = 1.0, sep: str = ",") -> None:
    """Write ``time * time_scale`` and ``values * value_scale`` with a header line."""
    rows = (f"{x * time_scale:.9g}{sep}{y * value_scale:.12g}" for x, y in
            zip(t, values, strict=True))
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
