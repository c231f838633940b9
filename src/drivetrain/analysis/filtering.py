"""Zero-phase low-pass filter of sampled signals (measurement comparison, shuffle metrics).

A Butterworth low-pass of order ``n`` (default 4) with cutoff ``f_c``,
``|H(f)|^2 = 1 / (1 + (f / f_c)^(2 n))``, is run forward and backward
(:func:`scipy.signal.sosfiltfilt`, second-order sections): the phase cancels, so the filter moves
no peak in time, and the magnitude is applied twice, ``|H(f)|^2``: -6.02 dB (a factor 1/2) at
``f_c``, ``-40 n`` dB per decade above it. At ``f = f_c / 5`` the amplitude loss is
``1 - |H|^2 ~ (1/5)^(2 n)`` (2.6e-6 for ``n = 4``), so a cutoff a few times the shuffle frequency
leaves the shuffle untouched and removes the higher drivetrain modes and sensor noise. The
digital filter (bilinear transform, cutoff pre-warped) follows the same law with ``f / f_c``
replaced by ``tan(pi f / f_s) / tan(pi f_c / f_s)``, ``f_s`` the sampling rate.

Non-uniform samples are interpolated linearly onto a uniform grid (the median step), filtered
and interpolated back.
"""

from __future__ import annotations

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["DEFAULT_ORDER", "lowpass"]

DEFAULT_ORDER = 4


def lowpass(t: np.ndarray, y: np.ndarray, cutoff_hz: float, *, order: int = DEFAULT_ORDER,
            name: str = "signal") -> np.ndarray:
    """``y(t)`` low-passed at ``cutoff_hz`` with zero phase (module docstring).

    Parameters
    ----------
    t, y
        Samples [s] (strictly increasing) and values.
    cutoff_hz
        Cutoff frequency [Hz], below the Nyquist frequency of the samples.
    order
        Order of the Butterworth filter (applied twice: forward and backward).
    name
        What ``y`` is, for the error message.

    Raises
    ------
    ParameterError
        If the cutoff is not positive or not below the Nyquist frequency, or there are too few
        samples for the filter's edge padding.
    """
    from scipy.signal import butter, sosfiltfilt

    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (np.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise ParameterError("the low-pass cutoff must be a positive frequency", key="lowpass",
                             value=cutoff_hz, expected="Hz > 0")
    steps = np.diff(t)
    dt = float(np.median(steps))
    nyquist = 0.5 / dt
    if cutoff_hz >= nyquist:
        raise ParameterError(
            f"the low-pass cutoff is not below the Nyquist frequency {nyquist:.6g} Hz of the "
            f"{name} (sampled every {dt:.6g} s)", key="lowpass", value=cutoff_hz,
            expected=f"< {nyquist:.6g} Hz")
    uniform = bool(np.all(np.abs(steps - dt) <= 1e-6 * dt))
    grid = t if uniform else t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    values = y if uniform else np.interp(grid, t, y)
    sos = butter(order, cutoff_hz, fs=1.0 / dt, output="sos")
    padlen = 3 * (2 * len(sos) + 1)
    if values.size <= padlen:
        raise ParameterError(f"too few samples ({values.size}) to low-pass the {name}",
                             key="lowpass", value=cutoff_hz, expected=f"> {padlen} samples")
    out = sosfiltfilt(sos, values, padlen=padlen)
    return out if uniform else np.interp(t, grid, out)
