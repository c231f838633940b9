"""Time offset between a measured and a simulated signal, by cross-correlation.

Both signals are interpolated linearly onto one uniform lattice ``t_k = t_ref,0 + k dt`` (``dt``
the finer of the two median sample steps), the reference over its span, the measurement over
its own. For every lag ``k`` (in samples) the normalised cross-correlation over the samples the
two share is

    r(k) = sum (x_i - xbar)(y_{i-k} - ybar) / sqrt(sum (x_i - xbar)^2 sum (y_{i-k} - ybar)^2),

the Pearson coefficient of the overlap (means and sums over the overlap only, so neither a
constant level nor the shrinking overlap biases the peak; all sums by FFT). Lags whose overlap is
shorter than ``min_overlap`` of the shorter signal are excluded. The peak ``k*`` is refined by
the vertex of the parabola through ``r(k*-1), r(k*), r(k*+1)``,

    delta = (r(k*-1) - r(k*+1)) / (2 (r(k*-1) - 2 r(k*) + r(k*+1))),

which locates the maximum of a smooth correlation to a small fraction of ``dt``. A measurement
``x(t) = y(t - d)`` delayed by ``d`` peaks at ``d = (k* + delta) dt + (t_x,0 - t_ref,0)``; the
shift that aligns it, added to the measured time, is ``-d``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivetrain.errors import ParameterError

__all__ = ["OffsetEstimate", "estimate_shift"]

MAX_GRID = 2**20


@dataclass(frozen=True)
class OffsetEstimate:
    """The result of :func:`estimate_shift`.

    Attributes
    ----------
    shift
        Add to the measured time to align it with the reference [s] (``-delay``).
    correlation
        The normalised cross-correlation at the peak (1 for the same shape).
    dt
        The lattice step [s] the correlation was computed on.
    """

    shift: float
    correlation: float
    dt: float

    @property
    def delay(self) -> float:
        """How much later the measurement shows the same event [s]."""
        return -self.shift


def _median_step(t: np.ndarray) -> float:
    return float(np.median(np.diff(t)))


def _overlap_sums(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
    """``n, Sx, Sy, Sxx, Syy, Sxy`` over the overlap of ``x`` and ``y`` shifted by each lag."""
    from scipy.signal import correlate

    ox, oy = np.ones_like(x), np.ones_like(y)

    def c(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return correlate(a, b, mode="full", method="fft")

    return (np.rint(c(ox, oy)), c(x, oy), c(ox, y), c(x * x, oy), c(ox, y * y), c(x, y))


def estimate_shift(t_ref: np.ndarray, y_ref: np.ndarray, t_meas: np.ndarray,
                   y_meas: np.ndarray, *, dt: float | None = None, min_overlap: float = 0.5,
                   max_shift: float | None = None) -> OffsetEstimate:
    """Shift of the measured time that best aligns ``y_meas`` with ``y_ref`` (module docstring).

    Parameters
    ----------
    t_ref, y_ref
        The reference (simulation) samples [s].
    t_meas, y_meas
        The measured samples [s], on their own time base.
    dt
        Lattice step [s]; default the finer median sample step (at most 2^20 lattice points).
    min_overlap
        Smallest overlap considered, as a fraction of the shorter signal.
    max_shift
        Largest ``|shift|`` considered [s]; default: any with enough overlap.

    Raises
    ------
    ParameterError
        If a signal is constant or no lag has enough overlap.
    """
    from scipy.signal import correlation_lags

    t_ref, y_ref = np.asarray(t_ref, dtype=float), np.asarray(y_ref, dtype=float)
    t_meas, y_meas = np.asarray(t_meas, dtype=float), np.asarray(y_meas, dtype=float)
    if dt is None:
        dt = min(_median_step(t_ref), _median_step(t_meas))
        span = max(t_ref[-1], t_meas[-1]) - min(t_ref[0], t_meas[0])
        dt = max(dt, span / MAX_GRID)
    n_ref = int(np.floor((t_ref[-1] - t_ref[0]) / dt + 1e-9)) + 1
    k0 = int(np.ceil((t_meas[0] - t_ref[0]) / dt - 1e-9))
    n_meas = int(np.floor((t_meas[-1] - t_ref[0]) / dt + 1e-9)) - k0 + 1
    if n_ref < 4 or n_meas < 4:
        raise ParameterError("too few samples to estimate the time offset", key="align",
                             value=(n_ref, n_meas))
    y = np.interp(t_ref[0] + dt * np.arange(n_ref), t_ref, y_ref)
    x = np.interp(t_ref[0] + dt * (k0 + np.arange(n_meas)), t_meas, y_meas)
    x, y = x - x.mean(), y - y.mean()
    n, sx, sy, sxx, syy, sxy = _overlap_sums(x, y)
    lags = correlation_lags(n_meas, n_ref, mode="full")
    with np.errstate(invalid="ignore", divide="ignore"):
        cov = sxy - sx * sy / n
        vx = sxx - sx**2 / n
        vy = syy - sy**2 / n
        r = cov / np.sqrt(vx * vy)
    floor_x = 1e-12 * float(np.sum(x * x))
    floor_y = 1e-12 * float(np.sum(y * y))
    valid = (n >= max(3.0, min_overlap * min(n_meas, n_ref))) & (vx > floor_x) & (vy > floor_y)
    shifts = -(lags + k0) * dt
    if max_shift is not None:
        valid &= np.abs(shifts) <= max_shift + 0.5 * dt
    if floor_x == 0.0 or floor_y == 0.0 or not np.any(valid):
        raise ParameterError("cannot estimate the time offset: a signal is constant or the "
                             "two do not overlap enough in time", key="align")
    r = np.where(valid, r, -np.inf)
    i = int(np.argmax(r))
    delta = 0.0
    if 0 < i < r.size - 1 and valid[i - 1] and valid[i + 1]:
        rm, r0, rp = r[i - 1], r[i], r[i + 1]
        curvature = rm - 2.0 * r0 + rp
        if curvature < 0.0:
            delta = float(np.clip(0.5 * (rm - rp) / curvature, -0.5, 0.5))
    delay = (lags[i] + delta + k0) * dt
    return OffsetEstimate(shift=-float(delay), correlation=float(r[i]), dt=float(dt))

