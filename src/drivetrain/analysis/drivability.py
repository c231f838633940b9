"""Drivability metrics of load reversals, launches and gear shifts: pure post-processing.

Every function takes sampled signals (``t`` strictly increasing, SI units) and returns a frozen
dataclass with ``to_dict()`` and a readable ``str``, like
:class:`~drivetrain.analysis.shuffle.ShuffleMetrics`. The ``*_of`` helpers read the signals from a
:class:`~drivetrain.simulation.SimulationResult`. Nothing here integrates or compiles.

Definitions (``a(t)`` longitudinal acceleration [m/s^2], jerk ``j = da/dt`` [m/s^3] by central
differences, :func:`numpy.gradient` with second-order edges, optionally after the zero-phase
low-pass of :func:`drivetrain.analysis.filtering.lowpass`, as SAE 2016-01-1681 filters jerk):

Clunk (:func:`clunk_metrics`)
    A load reversal drives the torque ``T(t)`` of a lashed spring through zero; inside the
    backlash it carries nothing, and the *closing* is the first time after the zero crossing at
    which ``|T|`` exceeds ``contact_threshold`` with the new sign (linear interpolation; or the
    time given). The clunk is the largest ``|j|`` in ``[t_close, t_close + window]`` (signed
    value and time) and the extreme torque in the same window (the contact torque peak), with
    the torque rate ``dT/dt`` at the closing.
First peak-to-peak (:func:`first_peak_to_peak`)
    ``max a - min a`` over ``[t_event, t_event + T_shuffle]`` (one shuffle period after the
    excitation); ``T_shuffle`` given, or the spacing of the first two maxima.
Decay (:func:`decay_metrics`)
    The maxima ``x_k`` of ``a - level`` after ``t_start`` (parabola-refined, prominence at least
    ``min_prominence`` of the range): decay ratio ``r = x_2 / x_1`` and its mean over all
    successive pairs, logarithmic decrement ``delta = ln(x_1 / x_{n+1}) / n``, and the
    equivalent damping ratio of a linear oscillator ``zeta = delta / sqrt(4 pi^2 + delta^2)``
    (inverse of ``delta = 2 pi zeta / sqrt(1 - zeta^2)``, ``r = exp(-delta)``).
Launch (:func:`launch_metrics`)
    Clutch energy ``E = int T_c (w_in - w_out) dt`` [J] (the friction work: trapezoid rule, exact
    for a piecewise-linear integrand) and the peak slip power; judder amplitude: half the
    peak-to-peak of ``a`` band-passed to 5-20 Hz (take-up judder band: Centea, Rahnejat and
    Menday, Appl. Math. Modelling 25 (2001)) after the launch transient ``t_settle``, 4th-order
    Butterworth run forward and backward (unit gain at the geometric band centre).
Shift (:func:`shift_metrics`)
    With the transmitted torque ``T(t)`` (e.g. the propshaft torque) and its levels before
    ``T_0`` (mean over ``baseline_window`` before ``t_start``) and after ``T_1`` (mean over the
    last ``baseline_window``): the interruption starts when ``|T|`` first falls below
    ``interruption_fraction * |T_0|`` (default 10 %), the re-engagement is the first time after
    that at which ``T`` reaches ``engagement_fraction`` (default 90 %) of ``T_1``; shift time =
    their difference. Peak jerk: the largest ``|j|`` between ``t_start`` and the end.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.simulation.result import SimulationResult

__all__ = [
    "JUDDER_BAND_HZ",
    "ClunkMetrics",
    "DecayMetrics",
    "LaunchMetrics",
    "ShiftMetrics",
    "clunk_metrics",
    "clunk_of",
    "clunk_spring",
    "damping_ratio_from_decrement",
    "decay_metrics",
    "first_peak_to_peak",
    "jerk",
    "judder_amplitude",
    "launch_metrics",
    "shift_metrics",
    "shift_of",
]

JUDDER_BAND_HZ = (5.0, 20.0)
"""Take-up judder band [Hz] (Centea, Rahnejat, Menday, Appl. Math. Modelling 25 (2001))."""


class _Metrics:
    """``to_dict`` of the metric dataclasses (floats, NaN kept) and their units."""

    UNITS: ClassVar[dict[str, str]] = {}

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}  # type: ignore[call-overload]


# -- input checks -------------------------------------------------------------------------------
def _series(t: Any, y: Any, name: str, min_size: int = 3) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape or t.size < min_size:
        raise ParameterError(f"time and {name} must be 1-D arrays of equal length >= {min_size}",
                             key=name, value=y.shape, expected=f"shape ({t.size},)")
    if np.any(np.diff(t) <= 0):
        raise ParameterError("time is not strictly increasing", key="t")
    if not np.all(np.isfinite(y)):
        raise ParameterError(f"{name} has non-finite samples", key=name)
    return t, y


def _positive(value: float, key: str, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ParameterError("must be positive", key=key, value=value, expected=unit)
    return value


def jerk(t: Any, acceleration: Any, *, lowpass_hz: float | None = None) -> np.ndarray:
    """``da/dt`` [m/s^3] by central differences (second-order one-sided at the ends).

    Parameters
    ----------
    t, acceleration
        Samples [s], [m/s^2].
    lowpass_hz
        Optional zero-phase low-pass cutoff [Hz] applied first.
    """
    t, a = _series(t, acceleration, "acceleration")
    if lowpass_hz is not None:
        from drivetrain.analysis.filtering import lowpass

        a = lowpass(t, a, lowpass_hz, name="acceleration")
    return np.gradient(a, t, edge_order=2)


def _refine(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Vertex of the parabola through samples ``i-1, i, i+1``."""
    if i <= 0 or i >= y.size - 1:
        return float(t[i]), float(y[i])
    x = t[i - 1:i + 2] - t[i]
    coef = np.polyfit(x, y[i - 1:i + 2], 2)
    if coef[0] == 0.0:
        return float(t[i]), float(y[i])
    xv = -coef[1] / (2 * coef[0])
    if abs(xv) > max(abs(x[0]), abs(x[2])):
        return float(t[i]), float(y[i])
    return float(t[i] + xv), float(np.polyval(coef, xv))


def _first_crossing(t: np.ndarray, s: np.ndarray, start: int = 0) -> float:
    """First time at or after sample ``start`` where ``s`` goes from < 0 to >= 0 (linear)."""
    idx = np.flatnonzero((s[start:-1] < 0) & (s[start + 1:] >= 0))
    if idx.size == 0:
        return math.nan
    k = int(idx[0]) + start
    return float(t[k] + (t[k + 1] - t[k]) * (-s[k]) / (s[k + 1] - s[k]))


def damping_ratio_from_decrement(delta: float) -> float:
    """``zeta = delta / sqrt(4 pi^2 + delta^2)``, the inverse of ``delta = 2 pi zeta /
    sqrt(1 - zeta^2)`` (logarithmic decrement of a linear viscously damped oscillator).

    Parameters
    ----------
    delta
        Logarithmic decrement (NaN gives NaN).
    """
    return delta / math.sqrt(4 * math.pi**2 + delta**2) if math.isfinite(delta) else math.nan


# -- clunk --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ClunkMetrics(_Metrics):
    """Clunk of a load reversal (module docstring).

    Attributes
    ----------
    t_reversal
        Zero crossing of the torque [s]: start of the free flight through the backlash.
    t_closing
        Backlash closed [s]: contact with the new sign.
    gap_time
        ``t_closing - t_reversal`` [s].
    peak_jerk, peak_jerk_time
        Largest ``|da/dt|`` after the closing (signed) [m/s^3], and when [s].
    peak_torque, peak_torque_time
        Extreme torque after the closing (signed) [N*m], and when [s].
    torque_rate
        ``dT/dt`` just after the closing [N*m/s] (:func:`clunk_of`: from the model's
        right-hand side; :func:`clunk_metrics` on signals: the secant over the sample interval
        holding it).
    """

    UNITS: ClassVar[dict[str, str]] = {
        "t_reversal": "s",
        "t_closing": "s",
        "gap_time": "s",
        "peak_jerk": "m/s^3",
        "peak_jerk_time": "s",
        "peak_torque": "N*m",
        "peak_torque_time": "s",
        "torque_rate": "N*m/s",
    }
    """Unit of every field (``signal``: the unit of the analysed signal)."""

    t_reversal: float
    t_closing: float
    gap_time: float
    peak_jerk: float
    peak_jerk_time: float
    peak_torque: float
    peak_torque_time: float
    torque_rate: float

    def __str__(self) -> str:
        return (f"clunk: backlash closed at {self.t_closing:.4f} s ({self.gap_time * 1000:.1f} ms "
                f"after the reversal), peak jerk {self.peak_jerk:.1f} m/s^3 at "
                f"{self.peak_jerk_time:.4f} s, contact torque {self.peak_torque:.1f} N*m")


def clunk_metrics(
    t: Any,
    acceleration: Any,
    torque: Any | None = None,
    *,
    t_event: float | None = None,
    t_closing: float | None = None,
    window: float = 0.05,
    contact_threshold: float = 1.0,
    lowpass_hz: float | None = None,
    jerk_signal: Any | None = None,
    torque_rate_signal: Any | None = None,
) -> ClunkMetrics:
    """Peak jerk and contact torque at the backlash closing of a load reversal.

    Parameters
    ----------
    t, acceleration
        Samples [s], [m/s^2].
    torque
        Torque of the lashed element [N*m] (same samples); required unless ``t_closing`` is
        given (then the torque metrics are NaN without it).
    t_event
        Search for the reversal from here on [s] (default: the first sample).
    t_closing
        The closing time [s] when known (e.g. the contact event of the integrator).
    window
        Length [s] after the closing searched for the peaks.
    contact_threshold
        ``|T|`` [N*m] that counts as contact after the zero crossing.
    lowpass_hz
        Optional zero-phase low-pass cutoff [Hz] of the acceleration before differentiating.
    jerk_signal, torque_rate_signal
        The jerk [m/s^3] and the torque rate [N*m/s] at the samples when known (from the
        model's right-hand side: :meth:`drivetrain.simulation.rates.Flow.sample_rates`); then
        the jerk is not differentiated and the torque rate at the closing is interpolated
        linearly between the samples instead of the secant.

    Raises
    ------
    ParameterError
        If neither torque nor closing time is given, or the torque does not reverse.
    """
    t, a = _series(t, acceleration, "acceleration")
    window = _positive(window, "window", "s")
    j = (jerk(t, a, lowpass_hz=lowpass_hz) if jerk_signal is None
         else _series(t, jerk_signal, "jerk_signal")[1])
    t0 = float(t[0]) if t_event is None else float(t_event)
    tau = None
    if torque is not None:
        _, tau = _series(t, torque, "torque")
    t_rev = math.nan
    if t_closing is None:
        if tau is None:
            raise ParameterError("give the torque of the lashed element or the closing time",
                                 key="torque")
        start = int(np.searchsorted(t, t0))
        before = tau[start]
        if before == 0.0:
            nz = np.flatnonzero(tau[start:] != 0.0)
            if nz.size == 0:
                raise ParameterError("the torque is zero throughout", key="torque")
            before = tau[start + int(nz[0])]
        sign = 1.0 if before > 0 else -1.0
        # reversal: first crossing of zero from the sign before; closing: |T| reaches the
        # threshold with the new sign
        t_rev = _first_crossing(t, -sign * tau, start)
        if not math.isfinite(t_rev):
            raise ParameterError("the torque does not change sign after t_event", key="torque",
                                 value=f"sign {sign:+.0f} throughout")
        k_rev = int(np.searchsorted(t, t_rev))
        t_closing = _first_crossing(t, -sign * tau - contact_threshold, max(k_rev - 1, 0))
        if not math.isfinite(t_closing):
            raise ParameterError("the backlash does not close: |torque| never reaches the "
                                 "contact threshold with the new sign", key="contact_threshold",
                                 value=contact_threshold, expected="N*m")
    elif tau is not None:
        start = int(np.searchsorted(t, t0))
        sign = 1.0 if tau[start] >= 0 else -1.0
        t_rev = _first_crossing(t, -sign * tau, start)
    t_closing = float(t_closing)
    sel = np.flatnonzero((t >= t_closing) & (t <= t_closing + window))
    if sel.size == 0:
        raise ParameterError("no samples after the closing", key="t_closing", value=t_closing)
    kj = int(sel[np.argmax(np.abs(j[sel]))])
    if tau is not None:
        kt = int(sel[np.argmax(np.abs(tau[sel]))])
        peak_t, peak_tau = _refine(t, tau, kt)
        # secant slope of the sample interval holding the closing (one-sided: the torque has a
        # kink at the contact, a central difference would straddle it)
        kc = min(max(int(np.searchsorted(t, t_closing, side="right")) - 1, 0), t.size - 2)
        if torque_rate_signal is None:
            rate = float((tau[kc + 1] - tau[kc]) / (t[kc + 1] - t[kc]))
        else:
            rate = float(np.interp(t_closing, t, _series(t, torque_rate_signal,
                                                          "torque_rate_signal")[1]))
    else:
        peak_t = peak_tau = rate = math.nan
    return ClunkMetrics(t_reversal=t_rev, t_closing=t_closing, gap_time=t_closing - t_rev,
                        peak_jerk=float(j[kj]), peak_jerk_time=float(t[kj]),
                        peak_torque=peak_tau, peak_torque_time=peak_t, torque_rate=rate)


# -- shuffle: first peak-to-peak and decay -------------------------------------------------------
def _maxima(t: np.ndarray, y: np.ndarray, min_prominence: float) -> np.ndarray:
    from scipy.signal import find_peaks

    span = float(np.ptp(y)) if y.size else 0.0
    idx, _ = find_peaks(y, prominence=min_prominence * span) if span > 0 else (np.array([]), {})
    return np.asarray(idx, dtype=int)


def first_peak_to_peak(t: Any, acceleration: Any, t_event: float, *,
                       period: float | None = None, min_prominence: float = 0.02) -> float:
    """``max a - min a`` over one shuffle period ``[t_event, t_event + period]`` [m/s^2].

    Parameters
    ----------
    t, acceleration
        Samples [s], [m/s^2].
    t_event
        Time of the excitation [s].
    period
        Shuffle period [s]; default: the spacing of the first two maxima after ``t_event``.
    min_prominence
        Minimum prominence of those maxima, relative to the range after ``t_event``.
    """
    t, a = _series(t, acceleration, "acceleration")
    if period is None:
        after = t >= t_event
        ta, aa = t[after], a[after]
        peaks = _maxima(ta, aa, min_prominence)
        if peaks.size < 2:
            raise ParameterError("no shuffle period: fewer than two maxima after the event",
                                 key="acceleration", value=f"{peaks.size} maxima")
        period = _refine(ta, aa, int(peaks[1]))[0] - _refine(ta, aa, int(peaks[0]))[0]
    period = _positive(period, "period", "s")
    sel = (t >= t_event) & (t <= t_event + period)
    if np.count_nonzero(sel) < 3:
        raise ParameterError("fewer than three samples in the first period", key="period",
                             value=period, expected="s")
    ta, aa = t[sel], a[sel]
    i_max, i_min = int(np.argmax(aa)), int(np.argmin(aa))
    return _refine(ta, aa, i_max)[1] - _refine(ta, aa, i_min)[1]


@dataclass(frozen=True)
class DecayMetrics(_Metrics):
    """Decay of an oscillation about ``level`` (module docstring).

    Attributes
    ----------
    level
        The level the oscillation decays to (unit of the signal).
    n_peaks
        Number of maxima used.
    first_peak_time
        Time of the first maximum [s].
    period
        Mean spacing of the maxima [s].
    decay_ratio
        ``x_2 / x_1``.
    mean_decay_ratio
        Geometric mean of ``x_{k+1} / x_k``: ``exp(-log_decrement)``.
    log_decrement
        ``ln(x_1 / x_{n+1}) / n``.
    damping_ratio
        Equivalent viscous damping ratio ``delta / sqrt(4 pi^2 + delta^2)``.
    """

    UNITS: ClassVar[dict[str, str]] = {
        "level": "signal",
        "n_peaks": "1",
        "first_peak_time": "s",
        "period": "s",
        "decay_ratio": "1",
        "mean_decay_ratio": "1",
        "log_decrement": "1",
        "damping_ratio": "1",
    }
    """Unit of every field (``signal``: the unit of the analysed signal)."""

    level: float
    n_peaks: int
    first_peak_time: float
    period: float
    decay_ratio: float
    mean_decay_ratio: float
    log_decrement: float
    damping_ratio: float

    def to_dict(self) -> dict[str, float]:
        out = super().to_dict()
        out["n_peaks"] = int(self.n_peaks)
        return out

    def __str__(self) -> str:
        return (f"decay ratio {self.decay_ratio:.3f} (mean {self.mean_decay_ratio:.3f} over "
                f"{self.n_peaks} peaks), log decrement {self.log_decrement:.4f}, damping ratio "
                f"{self.damping_ratio:.4f}, period {self.period * 1000:.1f} ms")


def decay_metrics(t: Any, signal: Any, t_start: float | None = None, *,
                  level: float | None = None, max_peaks: int | None = None,
                  min_prominence: float = 0.02) -> DecayMetrics:
    """Decay ratio, logarithmic decrement and equivalent damping ratio of the maxima.

    Parameters
    ----------
    t, signal
        Samples (any unit).
    t_start
        Only maxima after this time [s] (default: all).
    level
        The level the oscillation decays to (default: the mean of the last tenth of the samples
        after ``t_start``).
    max_peaks
        Use only the first ``max_peaks`` maxima.
    min_prominence
        Minimum prominence of the maxima, relative to the range of ``signal - level``.
    """
    t, y = _series(t, signal, "signal")
    sel = t >= (t[0] if t_start is None else t_start)
    ts, ys = t[sel], y[sel]
    if level is None:
        level = float(np.mean(ys[int(0.9 * ys.size):]))
    x = ys - level
    peaks = _maxima(ts, x, min_prominence)
    if max_peaks is not None:
        peaks = peaks[:max_peaks]
    refined = [_refine(ts, x, int(i)) for i in peaks]
    refined = [(tp, xp) for tp, xp in refined if xp > 0]
    if len(refined) < 2:
        raise ParameterError("fewer than two maxima above the level: no decay to measure",
                             key="signal", value=f"{len(refined)} maxima")
    tp = np.array([r[0] for r in refined])
    xp = np.array([r[1] for r in refined])
    n = xp.size - 1
    delta = math.log(xp[0] / xp[-1]) / n
    return DecayMetrics(level=float(level), n_peaks=int(xp.size), first_peak_time=float(tp[0]),
                        period=float((tp[-1] - tp[0]) / n), decay_ratio=float(xp[1] / xp[0]),
                        mean_decay_ratio=math.exp(-delta), log_decrement=delta,
                        damping_ratio=damping_ratio_from_decrement(delta))


# -- launch -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class LaunchMetrics(_Metrics):
    """Clutch energy and judder of a launch (module docstring).

    Attributes
    ----------
    clutch_energy
        Friction work ``int T_c w_slip dt`` [J].
    peak_slip_power
        Largest ``|T_c w_slip|`` [W].
    slip_end_time
        Last sample with ``|slip speed| > slip_tolerance`` [s] (NaN: never slipping).
    judder_amplitude
        Half the peak-to-peak of the band-passed acceleration [m/s^2] (NaN without it).
    judder_band_low, judder_band_high
        The band [Hz].
    """

    UNITS: ClassVar[dict[str, str]] = {
        "clutch_energy": "J",
        "peak_slip_power": "W",
        "slip_end_time": "s",
        "judder_amplitude": "m/s^2",
        "judder_band_low": "Hz",
        "judder_band_high": "Hz",
    }
    """Unit of every field (``signal``: the unit of the analysed signal)."""

    clutch_energy: float
    peak_slip_power: float
    slip_end_time: float
    judder_amplitude: float
    judder_band_low: float
    judder_band_high: float

    def __str__(self) -> str:
        return (f"launch: clutch energy {self.clutch_energy / 1000:.2f} kJ, peak slip power "
                f"{self.peak_slip_power / 1000:.1f} kW, judder amplitude "
                f"{self.judder_amplitude:.4f} m/s^2 ({self.judder_band_low:g}-"
                f"{self.judder_band_high:g} Hz)")


def judder_amplitude(t: Any, acceleration: Any, t_settle: float, *,
                     band: tuple[float, float] = JUDDER_BAND_HZ,
                     t_end: float | None = None) -> float:
    """Half the peak-to-peak of the band-passed acceleration in ``[t_settle, t_end]`` [m/s^2].

    Parameters
    ----------
    t, acceleration
        Samples [s], [m/s^2].
    t_settle
        Start of the window [s] (after the launch transient).
    band
        Pass band [Hz], default :data:`JUDDER_BAND_HZ`.
    t_end
        End of the window [s] (default below).

    The whole record is filtered (zero-phase 4th-order Butterworth band-pass, odd extension of
    three periods of the lower band edge at both ends), then cut. The filter rings for about two
    periods of the lower band edge at the record's ends (measured: 16 % excess amplitude on a
    pure 10 Hz sine in the last 0.4 s for 5-20 Hz), so ``t_end`` defaults to ``2 / band[0]``
    before the last sample, and the record should start that much before ``t_settle``.
    """
    from scipy.signal import butter, sosfiltfilt

    t, a = _series(t, acceleration, "acceleration", min_size=16)
    lo, hi = (_positive(band[0], "band", "Hz"), _positive(band[1], "band", "Hz"))
    dt = float(np.median(np.diff(t)))
    if not lo < hi < 0.5 / dt:
        raise ParameterError("the band must be increasing and below the Nyquist frequency",
                             key="band", value=band, expected=f"lo < hi < {0.5 / dt:.6g} Hz")
    uniform = bool(np.all(np.abs(np.diff(t) - dt) <= 1e-6 * dt))
    grid = t if uniform else t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    values = a if uniform else np.interp(grid, t, a)
    sos = butter(4, [lo, hi], btype="bandpass", fs=1.0 / dt, output="sos")
    padlen = min(values.size - 1, int(round(3.0 / (lo * dt))))
    filtered = sosfiltfilt(sos, values, padtype="odd", padlen=padlen)
    end = grid[-1] - 2.0 / lo if t_end is None else float(t_end)
    sel = (grid >= t_settle) & (grid <= end)
    if np.count_nonzero(sel) < 2:
        raise ParameterError("no samples after the launch transient", key="t_settle",
                             value=t_settle, expected=f"< {end:.6g} s")
    return 0.5 * float(np.ptp(filtered[sel]))


def launch_metrics(t: Any, clutch_torque: Any, slip_speed: Any, acceleration: Any | None = None,
                   *, t_settle: float | None = None, band: tuple[float, float] = JUDDER_BAND_HZ,
                   slip_tolerance: float = 1e-3) -> LaunchMetrics:
    """Clutch energy ``int T_c w_slip dt`` and judder amplitude of a launch.

    Parameters
    ----------
    t
        Sample times [s].
    clutch_torque, slip_speed
        Transmitted clutch torque [N*m] and slip speed ``w_in - w_out`` [rad/s].
    acceleration
        Vehicle acceleration [m/s^2] for the judder amplitude (NaN without it).
    t_settle
        Start of the judder window [s] (default: the end of slip, ``slip_end_time``); it ends
        ``2 / band[0]`` before the last sample (:func:`judder_amplitude`).
    band
        Judder band [Hz].
    slip_tolerance
        ``|slip speed|`` [rad/s] below which the clutch counts as closed.
    """
    t, tc = _series(t, clutch_torque, "clutch_torque")
    _, ws = _series(t, slip_speed, "slip_speed")
    power = tc * ws
    energy = float(np.trapezoid(power, t))
    slipping = np.flatnonzero(np.abs(ws) > slip_tolerance)
    slip_end = float(t[slipping[-1]]) if slipping.size else math.nan
    amp = math.nan
    if acceleration is not None:
        start = t_settle if t_settle is not None else (slip_end if slipping.size else t[0])
        amp = judder_amplitude(t, acceleration, float(start), band=band)
    return LaunchMetrics(clutch_energy=energy, peak_slip_power=float(np.max(np.abs(power))),
                         slip_end_time=slip_end, judder_amplitude=amp,
                         judder_band_low=float(band[0]), judder_band_high=float(band[1]))


# -- shift --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ShiftMetrics(_Metrics):
    """Shift time between the torque interruption and the re-engagement, and peak jerk.

    Attributes
    ----------
    torque_before, torque_after
        Levels of the transmitted torque before and after the shift [N*m].
    t_interruption, t_engagement
        Interruption and re-engagement times [s] (thresholds below).
    shift_time
        ``t_engagement - t_interruption`` [s].
    peak_jerk, peak_jerk_time
        Largest ``|da/dt|`` after the start (signed) [m/s^3], and when [s].
    interruption_fraction, engagement_fraction
        The thresholds, relative to the levels before and after.
    """

    UNITS: ClassVar[dict[str, str]] = {
        "torque_before": "N*m",
        "torque_after": "N*m",
        "t_interruption": "s",
        "t_engagement": "s",
        "shift_time": "s",
        "peak_jerk": "m/s^3",
        "peak_jerk_time": "s",
        "interruption_fraction": "1",
        "engagement_fraction": "1",
    }
    """Unit of every field (``signal``: the unit of the analysed signal)."""

    torque_before: float
    torque_after: float
    t_interruption: float
    t_engagement: float
    shift_time: float
    peak_jerk: float
    peak_jerk_time: float
    interruption_fraction: float
    engagement_fraction: float

    def __str__(self) -> str:
        return (f"shift time {self.shift_time * 1000:.0f} ms (torque below "
                f"{self.interruption_fraction:.0%} of {self.torque_before:.1f} N*m at "
                f"{self.t_interruption:.3f} s, back to {self.engagement_fraction:.0%} of "
                f"{self.torque_after:.1f} N*m at {self.t_engagement:.3f} s), peak jerk "
                f"{self.peak_jerk:.1f} m/s^3")


def shift_metrics(t: Any, torque: Any, acceleration: Any, t_start: float, *,
                  baseline_window: float = 0.05, interruption_fraction: float = 0.1,
                  engagement_fraction: float = 0.9, torque_after: float | None = None,
                  lowpass_hz: float | None = None) -> ShiftMetrics:
    """Shift time and peak jerk of a gear shift starting at ``t_start`` (module docstring).

    Parameters
    ----------
    t
        Sample times [s].
    torque
        The transmitted torque [N*m] (e.g. propshaft or gearbox output torque).
    acceleration
        Vehicle acceleration [m/s^2].
    baseline_window
        Averaging window [s] of the torque levels before ``t_start`` and at the end.
    interruption_fraction, engagement_fraction
        Thresholds relative to the levels before and after (in ``(0, 1)``).
    torque_after
        The torque level after the shift [N*m] (default: the mean over the last window).
    t_start
        Start of the shift [s] (before the torque ramp-down).
    lowpass_hz
        Optional zero-phase low-pass cutoff [Hz] of the acceleration before the jerk.
    """
    t, tau = _series(t, torque, "torque")
    _, a = _series(t, acceleration, "acceleration")
    for key, value in (("interruption_fraction", interruption_fraction),
                       ("engagement_fraction", engagement_fraction)):
        if not 0.0 < value < 1.0:
            raise ParameterError("must lie strictly between 0 and 1", key=key, value=value)
    baseline_window = _positive(baseline_window, "baseline_window", "s")
    pre = (t >= t_start - baseline_window) & (t < t_start)
    t0 = float(np.mean(tau[pre])) if np.any(pre) else float(tau[0])
    t1 = (float(np.mean(tau[t >= t[-1] - baseline_window])) if torque_after is None
          else float(torque_after))
    if t0 == 0.0 or t1 == 0.0:
        raise ParameterError("the torque before and after the shift must not be zero",
                             key="torque", value=(t0, t1), expected="N*m != 0")
    start = int(np.searchsorted(t, t_start))
    t_int = _first_crossing(t, interruption_fraction * abs(t0) - np.abs(tau), start)
    if not math.isfinite(t_int):
        raise ParameterError("the torque is never interrupted", key="interruption_fraction",
                             value=interruption_fraction)
    k = int(np.searchsorted(t, t_int))
    sign = 1.0 if t1 > 0 else -1.0
    t_eng = _first_crossing(t, sign * tau - engagement_fraction * abs(t1), max(k - 1, 0))
    if not math.isfinite(t_eng):
        raise ParameterError("the torque does not come back after the interruption",
                             key="engagement_fraction", value=engagement_fraction)
    j = jerk(t, a, lowpass_hz=lowpass_hz)
    sel = np.flatnonzero(t >= t_start)
    kj = int(sel[np.argmax(np.abs(j[sel]))])
    return ShiftMetrics(torque_before=t0, torque_after=t1, t_interruption=t_int,
                        t_engagement=t_eng, shift_time=t_eng - t_int, peak_jerk=float(j[kj]),
                        peak_jerk_time=float(t[kj]),
                        interruption_fraction=float(interruption_fraction),
                        engagement_fraction=float(engagement_fraction))


# -- from simulation results --------------------------------------------------------------------
def clunk_spring(result: SimulationResult, t_event: float | None = None) -> str:
    """The lashed element whose clunk :func:`clunk_of` measures by default.

    Rule: of the run's springs with backlash, those whose gap is crossed after ``t_event`` (the
    contact changes flank); of these the one that closes *last* - the driveline carries torque
    again only when its last gap has closed, and that closing is the clunk. A spring whose gap
    is not crossed is never chosen (a torque reversal without a closing has no clunk).

    Parameters
    ----------
    result
        A simulation result with its model.
    t_event
        Look for crossings after this time [s] (default: the attribute ``t_tip_s``).

    Raises
    ------
    ParameterError
        If no spring of the run has backlash, or no gap is crossed.
    """
    model = getattr(result, "model", None)
    lashed = tuple(model.lash_springs) if model is not None else ()
    if not lashed:
        raise ParameterError("no element of this run has backlash: there is no clunk to "
                             "measure", key="spring", value="(none with lash)")
    t0 = float(result.dataset.attrs.get("t_tip_s", result.time[0]) if t_event is None
               else t_event)
    flow = result.flow()
    closes = {}
    for name in lashed:
        try:
            closes[name] = flow.lash_crossing(name, t0).t_close
        except ParameterError:
            continue
    if not closes:
        raise ParameterError("the backlash gap is not crossed after the load step: no clunk",
                             key="spring", value=", ".join(lashed))
    return max(closes, key=lambda n: closes[n])


def _clunk_from_flow(result: SimulationResult, spring: str, t_event: float,
                     window: float) -> ClunkMetrics:
    """:class:`ClunkMetrics` from the model's right-hand side (:class:`drivetrain.simulation.
    rates.Flow`): opening and closing of the gap located with the integrator's event functions,
    the torque rate and the jerk along the flow on the nodes of the local solution over the
    window (:meth:`~drivetrain.simulation.rates.Flow.window`), their peaks refined by a
    parabola through the neighbouring nodes."""
    window = _positive(window, "window", "s")
    flow = result.flow()
    cross = flow.lash_crossing(spring, t_event)
    k_sp = result.model.network.spring_names.index(spring)  # type: ignore[union-attr]
    tc = cross.t_close
    ts, ys, ms = flow.window(tc, cross.y_close, cross.modes_close, tc + window)
    rate, _ = flow.rates(ts[:1], ys[:1], ms[:1])
    fs, taus = flow.evaluate(ts, ys, ms)
    tau = taus[:, k_sp]

    def peak(values: np.ndarray, of_state: Any) -> tuple[float, float]:
        """The extreme node, refined on the cubic Hermite interpolant of the state between
        its neighbours (same modes, no event between) by a bounded scalar search."""
        from scipy.optimize import minimize_scalar

        i = int(np.argmax(np.abs(values)))
        if not (0 < i < ts.size - 1 and ts[i - 1] < ts[i] < ts[i + 1]
                and np.array_equal(ms[i - 1], ms[i]) and np.array_equal(ms[i], ms[i + 1])):
            return float(ts[i]), float(values[i])

        def state(s: float) -> np.ndarray:
            j = i - 1 if s < ts[i] else i
            h = ts[j + 1] - ts[j]
            u = (s - ts[j]) / h
            return ((1 + 2 * u) * (1 - u) ** 2 * ys[j] + u * (1 - u) ** 2 * h * fs[j]
                    + u * u * (3 - 2 * u) * ys[j + 1] + u * u * (u - 1) * h * fs[j + 1])

        sign = 1.0 if values[i] >= 0 else -1.0
        best = minimize_scalar(lambda s: -sign * of_state(s, state(s), ms[i]),
                               bounds=(float(ts[i - 1]), float(ts[i + 1])), method="bounded",
                               options={"xatol": 1e-12 * max(1.0, float(ts[i]))})
        value = float(of_state(float(best.x), state(float(best.x)), ms[i]))
        return (float(best.x), value) if abs(value) >= abs(values[i]) else (
            float(ts[i]), float(values[i]))

    def torque_at(s: float, y: np.ndarray, md: np.ndarray) -> float:
        return float(flow.evaluate(np.array([s]), y[None, :], md[None, :])[1][0, k_sp])

    def jerk_at(s: float, y: np.ndarray, md: np.ndarray) -> float:
        return float(flow.rates(np.array([s]), y[None, :], md[None, :])[1][0])

    jt = jv = math.nan
    if result.model.has_vehicle:  # type: ignore[union-attr]
        jt, jv = peak(flow.rates(ts, ys, ms)[1], jerk_at)
    pt, pv = peak(tau, torque_at)
    return ClunkMetrics(t_reversal=cross.t_open, t_closing=tc, gap_time=tc - cross.t_open,
                        peak_jerk=jv, peak_jerk_time=jt, peak_torque=pv, peak_torque_time=pt,
                        torque_rate=float(rate[0, k_sp]))


def clunk_of(result: SimulationResult, spring: str | None = None, **kwargs: Any
             ) -> ClunkMetrics:
    """The clunk of a result: the load reversal across the backlash of ``spring``.

    For a spring with backlash in the run (and the default arguments otherwise) everything comes
    from the model, not from differences of the output samples, so the numbers do not depend on
    the sample rate: the contact opening (``t_reversal``) and the closing on the other flank
    (``t_closing``) are located on the local solution with the integrator's event functions, the
    torque rate at the closing is ``dT/dt = c dz/dt + d d2z/dt2`` just after it and the jerk is
    ``da/dt`` along the flow (:mod:`drivetrain.simulation.rates`); the peaks in ``window`` after
    the closing are refined on the local solution. For any other spring (or with
    ``t_closing``, ``contact_threshold`` or ``lowpass_hz`` given) the signals go to
    :func:`clunk_metrics`, with the jerk and the torque rate at the samples from the
    right-hand side where the result has its model (not with ``lowpass_hz``).

    Parameters
    ----------
    result
        A simulation result with an acceleration.
    spring
        The lashed spring (its torque). Default: :func:`clunk_spring` (the lashed spring whose
        gap is crossed and closes last).
    **kwargs
        Passed on; ``t_event`` defaults to the attribute ``t_tip_s`` (the load step).

    Raises
    ------
    ParameterError
        Without a spring given, if no spring of the run has backlash or no gap is crossed.
    """
    kwargs.setdefault("t_event", float(result.dataset.attrs.get("t_tip_s", result.time[0])))
    if spring is None:
        spring = clunk_spring(result, kwargs["t_event"])
    model = getattr(result, "model", None)
    signal_only = {"t_closing", "contact_threshold", "lowpass_hz"} & set(kwargs)
    if model is not None and spring in model.lash_springs and not signal_only:
        return _clunk_from_flow(result, spring, float(kwargs["t_event"]),
                                float(kwargs.get("window", 0.05)))
    if model is not None and "lowpass_hz" not in kwargs:
        # a spring without backlash: the signals, with the rates from the right-hand side at
        # the samples (a saved result without every state: differences of the samples)
        try:
            flow = result.flow()
        except ParameterError:
            flow = None
        if flow is not None:
            tau_rate, jerk_rhs = flow.sample_rates()
            kwargs.setdefault("torque_rate_signal",
                              tau_rate[:, model.network.spring_names.index(spring)])
            if model.has_vehicle:
                kwargs.setdefault("jerk_signal", jerk_rhs)
    return clunk_metrics(result.time, result["acceleration"].values,
                         result.spring_torque(spring), **kwargs)


def shift_of(result: SimulationResult, spring: str, **kwargs: Any) -> ShiftMetrics:
    """:func:`shift_metrics` of a result: the torque of ``spring`` and the acceleration.

    Parameters
    ----------
    result
        A simulation result (e.g. of :class:`~drivetrain.simulation.shifts.GearShift`).
    spring
        The spring whose torque is the transmitted torque (e.g. the propshaft).
    **kwargs
        Passed on; ``t_start`` defaults to the attribute ``t_shift_s``.
    """
    t_start = float(kwargs.pop("t_start", result.dataset.attrs.get("t_shift_s", 0.0)))
    return shift_metrics(result.time, result.spring_torque(spring),
                         result["acceleration"].values, t_start, **kwargs)
