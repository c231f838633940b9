"""Computed order tracking of run-ups: amplitude and phase of engine orders over engine speed.

Method (computed order tracking, COT; Fyfe & Munck, *Mech. Syst. Signal Process.* 11 (1997)
187-205; Brandt, *Noise and Vibration Analysis*, Wiley 2011, ch. 12):

1. **Crank phase.** The shaft angle is integrated from the speed channel,
   ``theta(t) = int_0^t omega dt`` (trapezoidal rule on the torsional channel's time base, the
   speed linearly interpolated onto it; exact for a piecewise linear speed), ``theta(t_0) = 0`` at
   the first sample of the torsional channel. A pulse channel (``pulses_per_rev`` rising edges
   per revolution, edge times interpolated linearly between samples at the mid level) gives
   ``theta = 2 pi k / pulses_per_rev`` at its ``k``-th edge, a cubic (PCHIP, monotone)
   interpolation in between (two edges extrapolated at each end of the record, at the
   intervals' ratio), shifted so that ``theta(t_0) = 0`` as well.
2. **Anti-alias low-pass.** The torsional channel is low-passed in the time domain before
   resampling: Butterworth, 8th order, applied forwards and backwards (``sosfiltfilt``: zero
   phase, squared magnitude) at ``f_c = f_max / 0.6``, ``f_max`` the highest analysed order at the
   highest speed; at ``f_max`` the loss is ``1 - 1/(1 + 0.6^16) = 0.03 %``. It is skipped when
   ``f_c`` is above 0.45 of the sample rate (the sampling itself band-limits the signal).
3. **Resampling** to ``samples_per_rev`` equal crank-angle increments (a power of two, at least
   32, chosen so that the angle-domain Nyquist order at the *lowest* speed lies above ``f_c``)
   by a cubic spline through the filtered samples, at the times ``t(theta)`` found by linear
   inversion of the (strictly increasing) crank phase.
4. **Angle-domain transform** over windows of ``revs`` revolutions (Hann window, overlap
   ``overlap``, default 75 %): the complex order amplitude
   ``X_k = 2 sum_n w_n x_n exp(-i k theta_n) / sum_n w_n`` (the coherent gain ``sum w / N = 0.5``
   of the Hann window is divided out, so that ``x = A cos(k theta + phi)`` reads ``|X_k| = A``,
   ``arg X_k = phi``), evaluated directly at each requested order (no bin rounding), and the
   spectrum of all orders ``m / revs`` (the colour map). The speed of a window is the mean
   speed over the one revolution around its angle centre (where the Hann window weighs most).

Resolution and bandwidth: the order resolution is ``1 / revs``; the Hann window's noise bandwidth
is ``1.5 / revs`` orders (``1.5 rpm / (60 revs)`` Hz at speed ``rpm``), its main lobe
``+-2 / revs``. Two orders closer than about ``2 / revs`` (and an order crossing a structural
resonance inside one window) are **not** separated by the windowed transform: their amplitudes
leak into each other (their beat shows up as a ripple over rpm). A Vold-Kalman filter, which
would separate crossing orders, is not implemented; increase ``revs`` instead (at the cost of
rpm resolution).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult

if TYPE_CHECKING:
    import xarray as xr

    from drivetrain.vehicles import Vehicle

__all__ = ["OrderAnalysis", "crank_phase", "order_analysis", "pulse_phase", "vold_kalman"]

LOWPASS_ORDER = 8
"""Order of the Butterworth anti-alias filter (applied forwards and backwards)."""
PASS_FRACTION = 0.6
"""Highest analysed frequency / filter cutoff: loss 1 - 1/(1 + 0.6^16) = 0.03 % there."""
HANN_ENBW = 1.5
"""Equivalent noise bandwidth of the Hann window [bins] (Harris, Proc. IEEE 66 (1978), Table 1)."""
MAX_SAMPLES_PER_REV = 4096


def crank_phase(t: np.ndarray, t_speed: np.ndarray, omega: np.ndarray, *,
                source: str | None = None, key: str = "speed channel") -> np.ndarray:
    """Crank angle [rad] at the times ``t``, integrated from the angular speed.

    Parameters
    ----------
    t
        Times of the torsional channel [s], strictly increasing.
    t_speed, omega
        The speed channel: times [s] and angular speed [rad/s].
    source, key
        For the error message.

    Returns
    -------
    numpy.ndarray
        ``theta(t)`` with ``theta(t[0]) = 0`` (trapezoidal rule).

    Raises
    ------
    ParameterError
        If the speed is not positive where the torsional channel has samples (naming the time),
        or the speed channel does not cover them.
    """
    t = np.asarray(t, dtype=float)
    _covers(t, np.asarray(t_speed, dtype=float), source, key)
    w = np.interp(t, t_speed, omega)
    bad = np.flatnonzero(w <= 0.0)
    if bad.size:
        i = int(bad[0])
        raise ParameterError(
            f"the speed is not positive at t = {t[i]:.6g} s ({w[i] * 30 / math.pi:.6g} rpm): "
            "order tracking needs a shaft turning one way", source=source, key=key,
            expected="a speed > 0 over the whole record")
    theta = np.empty_like(t)
    theta[0] = 0.0
    np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t), out=theta[1:])
    return theta


def pulse_phase(t: np.ndarray, t_pulse: np.ndarray, pulses: np.ndarray, pulses_per_rev: int, *,
                source: str | None = None, key: str = "speed channel") -> np.ndarray:
    """Crank angle [rad] at the times ``t`` from a pulse train (``pulses_per_rev`` per rev).

    Parameters
    ----------
    t
        Times of the torsional channel [s].
    t_pulse, pulses
        The pulse channel (any unit: edges are found at the mid level between its extremes).
    pulses_per_rev
        Rising edges per revolution.
    source, key
        For the error message.

    Returns
    -------
    numpy.ndarray
        ``theta(t)`` with ``theta(t[0]) = 0``.

    Raises
    ------
    ParameterError
        Fewer than two edges, edges that do not cover ``t``, or a gap between edges more than
        three times the previous one (a lost pulse or a stop: the time is named).
    """
    from scipy.interpolate import PchipInterpolator

    t = np.asarray(t, dtype=float)
    tp = np.asarray(t_pulse, dtype=float)
    p = np.asarray(pulses, dtype=float)
    level = 0.5 * (float(p.min()) + float(p.max()))
    up = np.flatnonzero((p[:-1] < level) & (p[1:] >= level))
    if up.size < 3:
        raise ParameterError(f"has {up.size} rising edges at the level {level:.6g}: not a "
                             "pulse train", source=source, key=key,
                             expected=f"{pulses_per_rev} pulses per revolution")
    frac = (level - p[up]) / (p[up + 1] - p[up])
    edges = tp[up] + frac * (tp[up + 1] - tp[up])
    gaps = np.diff(edges)
    jump = np.flatnonzero(gaps[1:] > 3.0 * gaps[:-1])
    if jump.size:
        i = int(jump[0]) + 1
        raise ParameterError(
            f"the pulses stop or one is lost at t = {edges[i]:.6g} s (a gap of {gaps[i]:.3g} s "
            f"after one of {gaps[i - 1]:.3g} s): the shaft angle cannot be tracked there",
            source=source, key=key, expected=f"{pulses_per_rev} pulses per revolution, evenly")
    # two edges extrapolated at each end (the record starts and ends between pulses)
    g0, g1 = gaps[0] * gaps[0] / gaps[1], gaps[-1] * gaps[-1] / gaps[-2]
    edges = np.concatenate([[edges[0] - 2 * g0, edges[0] - g0], edges,
                            [edges[-1] + g1, edges[-1] + 2 * g1]])
    _covers(t, edges, source, key)
    angle = 2.0 * math.pi * np.arange(-2, edges.size - 2) / pulses_per_rev
    theta = PchipInterpolator(edges, angle)(t)
    return np.asarray(theta - theta[0])


def vold_kalman(t: np.ndarray, values: np.ndarray, theta: np.ndarray, orders: Sequence[float],
                *, bandwidth_hz: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Envelopes of orders by a joint second-generation Vold-Kalman filter (2 poles).

    The signal is modelled as ``y(n) = sum_k x_k(n) exp(i k theta(n)) + noise`` with slowly
    varying complex envelopes ``x_k``: their second differences are small (structural equation
    ``x_k(n) - 2 x_k(n+1) + x_k(n+2) = eps``; Tuma 2005, eq. (3)). Minimising
    ``|y - sum_k c_k x_k|^2 + r^2 sum_k |D2 x_k|^2`` gives the sparse linear system
    ``(r^2 D2^T D2 + I) x_k + sum_{j != k} conj(c_k) c_j x_j = conj(c_k) y`` for all orders at once
    (the coupling terms are what separates close or crossing orders). The weight follows from the
    half-power bandwidth ``B`` of the filter, ``|H|^2 = 1 / (1 + r^2 (2 - 2 cos w)^2)`` = 1/2 at
    ``w = pi B / fs``: ``r = 1 / (2 - 2 cos(pi B / fs))``. The image of a real signal's order at
    ``-k`` lies ``2 k`` orders away and is rejected by the same low-pass.

    Parameters
    ----------
    t, values
        The torsional channel (evenly sampled).
    theta
        Crank angle at ``t`` [rad].
    orders
        Orders to separate.
    bandwidth_hz
        Half-power bandwidth of the filter [Hz]: the envelope follows amplitude changes slower
        than about this.

    Returns
    -------
    tuple of numpy.ndarray
        Amplitude and phase ``(K, N)`` per order and sample, ``x = A cos(k theta + phase)``.
        The first and last ``~fs / bandwidth_hz`` samples carry the filter's end transients.
    """
    from scipy import sparse
    from scipy.sparse.linalg import spsolve

    t = np.asarray(t, dtype=float)
    y = np.asarray(values, dtype=float) - float(np.mean(values))
    n = y.size
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0.0 < bandwidth_hz < fs / 4.0:
        raise ParameterError("must be positive and below a quarter of the sample rate",
                             key="bandwidth_hz", value=bandwidth_hz)
    r = 1.0 / (2.0 - 2.0 * math.cos(math.pi * bandwidth_hz / fs))
    d2 = sparse.diags([1.0, -2.0, 1.0], [0, 1, 2], shape=(n - 2, n))
    block = (r**2 * (d2.T @ d2) + sparse.identity(n)).astype(complex)
    carriers = [np.exp(1j * float(k) * np.asarray(theta, dtype=float)) for k in orders]
    rows = [[block if i == j else sparse.diags(np.conj(ci) * cj)
             for j, cj in enumerate(carriers)] for i, ci in enumerate(carriers)]
    rhs = np.concatenate([np.conj(c) * y for c in carriers])
    sol = spsolve(sparse.bmat(rows, format="csc"), rhs).reshape(len(carriers), n)
    return 2.0 * np.abs(sol), np.angle(sol)


def _covers(t: np.ndarray, t_ref: np.ndarray, source: str | None, key: str) -> None:
    if t_ref[0] > t[0] + 1e-9 or t_ref[-1] < t[-1] - 1e-9:
        raise ParameterError(
            f"covers {t_ref[0]:.6g}..{t_ref[-1]:.6g} s, the torsional channel "
            f"{t[0]:.6g}..{t[-1]:.6g} s", source=source, key=key,
            expected="a speed over the whole record")


def _samples_per_rev(f_c: float, rpm_min: float) -> int:
    need = 2.0 * f_c / (rpm_min / 60.0)
    spr = 32
    while spr < need:
        spr *= 2
    return spr


def order_analysis(
    t: np.ndarray,
    values: np.ndarray,
    theta: np.ndarray,
    orders: Sequence[float],
    *,
    revs: float = 8.0,
    overlap: float = 0.75,
    unit: str = "",
    labels: Sequence[str] | None = None,
    channel: str = "",
    speed_channel: str = "",
    max_spectrum_order: float | None = None,
) -> OrderAnalysis:
    """Amplitude and phase of engine orders over engine speed (computed order tracking).

    Parameters
    ----------
    t, values
        The torsional channel: times [s] (strictly increasing, evenly sampled) and samples.
    theta
        Crank angle at ``t`` [rad] (:func:`crank_phase` or :func:`pulse_phase`).
    orders
        Engine orders to track (positive).
    revs
        Window length in revolutions: order resolution ``1 / revs``.
    overlap
        Overlap of neighbouring windows, ``0 <= overlap < 1``.
    unit
        Unit of ``values`` (kept in the result).
    labels
        Names of the orders as the user wrote them (default ``f"{order:g}"``).
    channel, speed_channel
        Names for the result's attributes.
    max_spectrum_order
        Highest order kept in the spectrum (default: twice the highest tracked order).

    Returns
    -------
    OrderAnalysis
        See the module docstring for the method, window and bandwidth.

    Raises
    ------
    ParameterError
        Bad orders, window or overlap; a record shorter than one window (the minimum number of
        revolutions and duration are named); a sample rate too low for the highest order.
    """
    import xarray as xr
    from scipy.interpolate import CubicSpline
    from scipy.signal import butter, sosfiltfilt

    t = np.asarray(t, dtype=float)
    x = np.asarray(values, dtype=float)
    theta = np.asarray(theta, dtype=float)
    orders_arr = np.asarray([float(o) for o in orders])
    names = list(labels) if labels is not None else [f"{o:g}" for o in orders_arr]
    if orders_arr.size == 0 or np.any(~np.isfinite(orders_arr)) or np.any(orders_arr <= 0):
        raise ParameterError("name at least one positive order", key="orders",
                             value=list(orders), expected="orders > 0, e.g. 1.5 or 3")
    if not (math.isfinite(revs) and revs >= 1.0):
        raise ParameterError("must be at least one revolution", key="revs", value=revs,
                             expected="revolutions per window >= 1")
    if not 0.0 <= overlap < 1.0:
        raise ParameterError("must be in [0, 1)", key="overlap", value=overlap)
    if np.any(~np.isfinite(x)):
        i = int(np.flatnonzero(~np.isfinite(x))[0])
        raise ParameterError(f"has a gap (not a number) at t = {t[i]:.6g} s", key="channel",
                             expected="finite samples")
    total_revs = float(theta[-1] - theta[0]) / (2.0 * math.pi)
    duration = float(t[-1] - t[0])
    if total_revs < revs:
        mean_rpm = 60.0 * total_revs / duration if duration > 0 else 0.0
        need_s = revs * 60.0 / mean_rpm if mean_rpm > 0 else math.inf
        raise ParameterError(
            f"the record covers {total_revs:.3g} revolutions ({duration:.3g} s); a window of "
            f"{revs:g} revolutions (order resolution {1 / revs:.3g}) needs at least {revs:g} "
            f"revolutions, {need_s:.3g} s at its mean speed of {mean_rpm:.4g} rpm",
            key="revs", value=revs, expected=f"a record of at least {revs:g} revolutions")
    dt = np.diff(t)
    fs = 1.0 / float(np.median(dt))
    omega = np.diff(theta) / dt
    rpm_min = float(omega.min()) * 30.0 / math.pi
    rpm_max = float(omega.max()) * 30.0 / math.pi
    f_max = float(orders_arr.max()) * rpm_max / 60.0
    if f_max >= 0.45 * fs:
        raise ParameterError(
            f"order {orders_arr.max():g} at {rpm_max:.5g} rpm is {f_max:.5g} Hz, too close to the "
            f"Nyquist frequency {fs / 2:.5g} Hz of the channel", key="orders",
            value=names[int(np.argmax(orders_arr))],
            expected=f"orders below {0.45 * fs * 60 / rpm_max:.3g} for this sample rate")
    f_c = f_max / PASS_FRACTION
    lowpass: float | None = f_c if f_c < 0.45 * fs else None
    spr = _samples_per_rev(lowpass if lowpass is not None else fs / 2.0, rpm_min)
    if spr > MAX_SAMPLES_PER_REV:
        raise ParameterError(
            f"the speed ranges {rpm_min:.4g}..{rpm_max:.5g} rpm: {spr} samples per revolution "
            "would be needed to resample without aliasing at the lowest speed",
            key="speed channel", expected="a speed range of a run-up (max/min below ~50)")
    xf = x - float(np.mean(x))
    if lowpass is not None:
        sos = butter(LOWPASS_ORDER, lowpass, fs=fs, output="sos")
        xf = sosfiltfilt(sos, xf)
    xf = xf + float(np.mean(x))
    dtheta = 2.0 * math.pi / spr
    n_theta = int(math.floor((theta[-1] - theta[0]) / dtheta)) + 1
    grid = theta[0] + dtheta * np.arange(n_theta)
    t_grid = np.interp(grid, theta, t)
    y = CubicSpline(t, xf)(t_grid)

    n_win = int(round(revs * spr))
    hop = max(1, int(round(n_win * (1.0 - overlap))))
    starts = np.arange(0, n_theta - n_win + 1, hop)
    w = np.hanning(n_win + 1)[:-1]  # periodic Hann
    gain = float(w.sum())
    k_max = max_spectrum_order if max_spectrum_order is not None else 2.0 * orders_arr.max()
    # bin m is order m spr / n_win = m / revs
    n_bins = min(n_win // 2 + 1, int(math.floor(k_max * n_win / spr)) + 1)
    idx = starts[:, None] + np.arange(n_win)[None, :]
    seg = y[idx] * w[None, :]  # (window, n)
    spectrum = 2.0 * np.abs(np.fft.rfft(seg, axis=1)[:, :n_bins]) / gain
    spectrum[:, 0] /= 2.0
    th = grid[idx]
    amp = np.empty((orders_arr.size, starts.size))
    phase = np.empty_like(amp)
    for j, order in enumerate(orders_arr):
        z = 2.0 * np.sum(seg * np.exp(-1j * order * th), axis=1) / gain
        amp[j] = np.abs(z)
        phase[j] = np.angle(z)
    mid = starts + n_win // 2  # the angle centre of the window (the Hann window's weight)
    half = min(spr // 2, mid[0])
    rpm = 60.0 / (t_grid[mid + half] - t_grid[mid - half]) * (2 * half / spr)
    centre = t_grid[mid]
    bins = np.arange(n_bins) * spr / n_win
    win = np.arange(starts.size)
    ds = xr.Dataset(
        {
            "amplitude": (("order", "window"), amp, {"units": unit,
                                                    "long_name": "order amplitude"}),
            "phase": (("order", "window"), phase, {"units": "rad", "long_name":
                                                   "order phase (x = A cos(k theta + phase))"}),
            "spectrum": (("window", "order_bin"), spectrum, {"units": unit, "long_name":
                                                             "angle-domain amplitude spectrum"}),
        },
        coords={
            "order": ("order", orders_arr, {"units": "1"}),
            "window": ("window", win),
            "rpm": ("window", rpm, {"units": "rpm", "long_name":
                                    "speed at the window centre (mean over one revolution)"}),
            "time": ("window", centre, {"units": "s",
                                        "long_name": "time of the window's angle centre"}),
            "order_bin": ("order_bin", bins, {"units": "1"}),
            "label": ("order", np.asarray(names, dtype=str)),
        },
        attrs={
            "channel": channel,
            "speed_channel": speed_channel,
            "unit": unit,
            "window": "hann",
            "revs": float(revs),
            "overlap": float(overlap),
            "order_resolution": 1.0 / float(revs),
            "enbw_orders": HANN_ENBW / float(revs),
            "samples_per_rev": int(spr),
            "interpolation": "cubic spline at t(theta) (linear inversion of the crank phase)",
            "lowpass_hz": float(lowpass) if lowpass is not None else 0.0,
            "lowpass": (f"Butterworth order {LOWPASS_ORDER}, zero phase (sosfiltfilt)"
                        if lowpass is not None else "none (cutoff above 0.45 fs)"),
            "sample_rate_hz": float(fs),
        },
    )
    return OrderAnalysis(ds)


class OrderAnalysis(DatasetResult):
    """Order amplitudes and phases over engine speed, and the angle-domain spectrum.

    Dataset: ``amplitude`` (order, window) [channel unit], ``phase`` (order, window) [rad] with
    ``x = A cos(k theta + phase)``, ``spectrum`` (window, order_bin) [channel unit]; coordinates
    ``order``, ``label`` (the orders as written), ``rpm`` and ``time`` per window, ``order_bin``.
    Attributes state the window (``window``, ``revs``, ``overlap``), the order resolution
    (``order_resolution = 1/revs``), the bandwidth (``enbw_orders``), ``samples_per_rev``, the
    interpolation and the anti-alias low-pass.
    """

    @property
    def labels(self) -> list[str]:
        """The orders as the user wrote them."""
        return [str(v) for v in self.dataset["label"].values]

    def cut(self, label: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(rpm, amplitude, phase)`` of one order, by its label (e.g. ``"1.5"``).

        Parameters
        ----------
        label
            The order as written.

        Returns
        -------
        tuple of numpy.ndarray
            Speed [rpm], amplitude [channel unit] and phase [rad] per window.
        """
        j = self.labels.index(label)
        ds = self.dataset
        return (ds["rpm"].values, ds["amplitude"].values[j], ds["phase"].values[j])

    def summary(self) -> list[str]:
        """Lines of ``repr``: channel, speed range, window and the peak of each order."""
        ds = self.dataset
        a = ds.attrs
        rpm = ds["rpm"].values
        lines = [f"{a['channel']} over {a['speed_channel']}: {rpm.min():.0f}-{rpm.max():.0f} rpm, "
                 f"{ds.sizes['window']} windows",
                 f"window: {a['window']}, {a['revs']:g} revs, overlap {a['overlap']:g}, "
                 f"resolution {a['order_resolution']:.3g} orders, ENBW {a['enbw_orders']:.3g}"]
        for j, label in enumerate(self.labels):
            amp = ds["amplitude"].values[j]
            k = int(np.argmax(amp))
            lines.append(f"order {label}: peak {amp[k]:.4g} {a['unit']} at {rpm[k]:.0f} rpm")
        return lines

    def to_dict(self) -> dict[str, Any]:
        """``{"orders": {label: {"rpm", "amplitude", "phase_rad", "unit"}}, ...}`` plus the
        window attributes."""
        ds = self.dataset
        out: dict[str, Any] = {}
        for label in self.labels:
            rpm, amp, ph = self.cut(label)
            out[label] = {"rpm": rpm.tolist(), "amplitude": amp.tolist(),
                          "phase_rad": ph.tolist(), "unit": str(ds.attrs["unit"])}
        keys = ("channel", "speed_channel", "window", "revs", "overlap", "order_resolution",
                "enbw_orders", "samples_per_rev", "interpolation", "lowpass", "lowpass_hz")
        return {"orders": out, "analysis": {k: ds.attrs[k] for k in keys}}

    def campbell_lines(self, vehicle: Vehicle, gear: int) -> np.ndarray:
        """Eigenfrequencies [Hz] of the vehicle's model in ``gear`` (drivetrain's modal
        analysis), the horizontal lines of the Campbell diagram.

        Parameters
        ----------
        vehicle, gear
            The model and its gear.

        Returns
        -------
        numpy.ndarray
            Elastic eigenfrequencies [Hz], ascending.
        """
        from drivetrain.modal.analysis import modal_analysis

        return np.asarray(modal_analysis(vehicle, gear).frequencies_hz)

    def plot(self, kind: str = "map", *, vehicle: Vehicle | None = None,
             gear: int | None = None, max_frequency: float | None = None) -> Any:
        """The colour map over rpm and frequency (``kind="map"``) or the order cuts
        (``kind="cuts"``).

        Parameters
        ----------
        kind
            ``"map"`` or ``"cuts"``.
        vehicle, gear
            If given, the model's eigenfrequencies are drawn over the map (Campbell lines).
        max_frequency
            Upper frequency limit of the map [Hz].

        Returns
        -------
        matplotlib.figure.Figure
        """
        from drivetrain.plotting.orders import order_cuts_figure, order_map_figure

        if kind == "cuts":
            return order_cuts_figure(self)
        if kind != "map":
            raise ParameterError("is not a plot of an order analysis", key="kind", value=kind,
                                 expected="'map' or 'cuts'")
        lines = (self.campbell_lines(vehicle, gear)
                 if vehicle is not None and gear is not None else None)
        return order_map_figure(self, eigenfrequencies=None if lines is None else list(lines),
                                max_frequency=max_frequency)

    @classmethod
    def from_dataset(cls, dataset: xr.Dataset) -> OrderAnalysis:
        """Rebuild from a saved dataset.

        Parameters
        ----------
        dataset
            As saved.

        Returns
        -------
        OrderAnalysis
        """
        obj = super().from_dataset(dataset)
        assert isinstance(obj, OrderAnalysis)
        for name in ("amplitude", "phase", "spectrum", "rpm", "label"):
            obj.dataset[name]  # noqa: B018 - a KeyError names what the file lacks
        return obj
