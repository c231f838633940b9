"""Order spectrum of a crank-angle-resolved torque.

The torque is resampled linearly onto a uniform crank-angle grid over the last whole number of
four-stroke cycles (720 deg each) and Fourier transformed. With ``N`` samples over ``C`` cycles
(``2C`` revolutions) the FFT bin ``k`` is the order ``k / (2C)`` (per revolution); the single-sided
amplitude is ``2 |X_k| / N`` (``|X_0| / N`` for the mean). The firing order of a four-stroke
engine with ``z`` cylinders is ``z/2``: the 1.5th order dominates a three-cylinder, the 3rd a six.

>>> import numpy as np
>>> theta = np.linspace(0.0, 8 * np.pi, 2001)              # two cycles
>>> spec = order_spectrum(theta, 50.0 + 30.0 * np.sin(1.5 * theta), cylinders=3)
>>> round(spec.amplitude(1.5), 2), round(spec.amplitude(0.0), 2), spec.dominant()
(30.0, 50.0, 1.5)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from drivetrain.errors import ParameterError


@dataclass(frozen=True)
class OrderSpectrum:
    """Orders and single-sided amplitudes of a torque; iterating yields both.

    Attributes
    ----------
    orders
        Engine orders [1/rev], multiples of 1 / (2 cycles).
    amplitudes
        Single-sided amplitude of each order [N m] (the mean at order 0).
    cylinders
        Number of cylinders (the firing order is ``cylinders / 2``).
    cycles
        Whole four-stroke cycles analysed.
    """

    orders: np.ndarray
    amplitudes: np.ndarray
    cylinders: int
    cycles: int

    def __iter__(self):
        yield self.orders
        yield self.amplitudes

    @property
    def firing_order(self) -> float:
        """``z / 2`` for a four-stroke engine."""
        return self.cylinders / 2.0

    def amplitude(self, order: float) -> float:
        """Amplitude of the bin nearest to ``order``."""
        return float(self.amplitudes[int(np.argmin(np.abs(self.orders - order)))])

    def dominant(self, min_order: float = 0.25) -> float:
        """The order with the largest amplitude (the mean excluded)."""
        mask = self.orders >= min_order
        return float(self.orders[mask][int(np.argmax(self.amplitudes[mask]))])


def order_spectrum(crank_angle, torque, cylinders: int, *, cycles: int | None = None,
                   samples_per_cycle: int = 1440) -> OrderSpectrum:
    """Orders and amplitudes of ``torque(crank_angle)``.

    Parameters
    ----------
    crank_angle
        Increasing crank angle [rad].
    torque
        Torque at those angles [N m].
    cylinders
        Number of cylinders (for :attr:`OrderSpectrum.firing_order`).
    cycles
        Number of whole cycles to analyse (the last ones); default all whole cycles.
    samples_per_cycle
        Points of the uniform crank-angle resampling per cycle.
    """
    theta = np.asarray(crank_angle, dtype=float)
    values = np.asarray(torque, dtype=float)
    if theta.ndim != 1 or theta.shape != values.shape or theta.size < 8:
        raise ParameterError("crank angle and torque must be 1-D arrays of equal length >= 8")
    if np.any(np.diff(theta) <= 0.0):
        raise ParameterError("the crank angle must increase strictly")
    span = theta[-1] - theta[0]
    whole = int(math.floor(span / (4.0 * math.pi) + 1e-9))
    if whole < 1:
        raise ParameterError("need at least one whole cycle (720 deg) of data",
                             value=math.degrees(span), expected=">= 720 deg")
    n_cycles = whole if cycles is None else min(int(cycles), whole)
    n = samples_per_cycle * n_cycles
    grid = theta[-1] - 4.0 * math.pi * n_cycles + np.arange(n) * (4.0 * math.pi * n_cycles / n)
    resampled = np.interp(grid, theta, values)
    spectrum = np.fft.rfft(resampled)
    amplitudes = np.abs(spectrum) / n
    amplitudes[1:] *= 2.0
    if n % 2 == 0:
        amplitudes[-1] /= 2.0
    orders = np.arange(spectrum.size) / (2.0 * n_cycles)
    return OrderSpectrum(orders=orders, amplitudes=amplitudes, cylinders=int(cylinders),
                         cycles=n_cycles)
