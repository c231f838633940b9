"""Modes and damping from a ringing signal (a tip-in's shuffle, a free decay): the matrix pencil.

Method
------
The matrix pencil method of Hua & Sarkar (1990), "Matrix pencil method for estimating parameters
of exponentially damped/undamped sinusoids in noise", IEEE Trans. ASSP 38(5), 814-824, in the
SVD ("total least squares") form of Sarkar & Pereira (1995), IEEE Antennas Propag. Mag. 37(1),
48-55. The samples ``y_k = y(t_0 + k dt)`` are modelled as a sum of ``M`` complex exponentials

.. math::

    y_k = \\sum_{i=1}^{M} c_i z_i^k, \\qquad z_i = e^{s_i\\,dt}, \\qquad
    s_i = -\\zeta_i \\omega_{n,i} \\pm i\\,\\omega_{n,i}\\sqrt{1-\\zeta_i^2}
    \\qquad \\text{(Hua \\& Sarkar eq. 1)}

The Hankel matrix ``Y[r, j] = y_{r+j}`` (``N - L`` rows, ``L + 1`` columns, pencil parameter
``L``) has rank ``M`` without noise. With ``V`` its ``M`` dominant right singular vectors (here:
the eigenvectors of the Gram matrix ``Y^T Y``), ``V_1`` = ``V`` without its last row and
``V_2`` = ``V`` without its first, the poles are the eigenvalues of the pencil

.. math::

    V_1^{+} V_2 \\qquad \\text{(Sarkar \\& Pereira eq. 22)}

and ``s_i = ln(z_i) / dt``: damped frequency ``f = Im(s) / 2 pi``, damping ratio
``zeta = -Re(s) / |s|``. The complex amplitudes ``c_i`` follow by linear least squares on the
Vandermonde system of the original samples (eq. 24); a mode pair ``c, conj(c)`` is the real
signal ``A exp(-zeta omega_n t) cos(omega_d t + phi)``, ``A = 2|c|``, ``phi = arg c`` (``t`` from
the start time).

Offset and step
    A tip-in's step and the offset are not subtracted: a constant is an extra pole at ``z = 1``
    (zero frequency), a slow drift one or two real poles near it; the pencil fits them with the
    modes and they are dropped from the list of modes (only poles with ``Im z > 0`` inside the
    band are modes). So the record must start after the step's rise (``start``).
Band and decimation
    Only poles inside ``band = (lo, hi)`` Hz are modes. When ``hi`` is far below the sampling
    rate the signal is low-pass filtered by a linear-phase FIR (Hamming window, ``20 q + 1``
    taps, cut-off at 0.8 of the new Nyquist frequency, ``2 hi``) and decimated by ``q`` (new
    rate about ``5 hi``). An FIR filter maps a sum of exponentials to a sum of the same
    exponentials (only the ``c_i`` change), so the poles are kept exactly; only the filter's
    fully overlapped ("valid") samples are used. Amplitudes are fitted on the original samples.
Model order
    The criterion: ``M`` is the number of singular values of ``Y`` above the optimal hard
    threshold of Gavish & Donoho (2014), "The optimal hard threshold for singular values is
    4/sqrt(3)", IEEE Trans. Inf. Theory 60(8), 5040-5053, eq. (5) for unknown noise:
    ``omega(beta) median(sigma_k)``, ``omega = 0.56 beta^3 - 0.95 beta^2 + 1.82 beta + 1.43``,
    ``beta = C / R`` the aspect ratio (capped at ``max_order``; without noise: the singular
    values above ``1e-6 sigma_1``, the rounding of the Gram matrix). The stabilisation diagram
    gives the poles of every order 1..``2 M + 4``; a pole is *stable* when a pole within 1 % in
    frequency and 10 % in damping ratio exists at the next two orders (over-fitting keeps the
    true poles, under-fitting moves them). The modes are the stable in-band poles of order ``M``
    whose energy over the record ``sum_k (2 Re c_i z_i^k)^2`` is at least :data:`DETECTION`
    times the residual variance.
Confidence intervals
    Residual bootstrap (Efron & Tibshirani 1993, §9.5): ``B`` records ``y* = y_hat + r*``, ``r*``
    drawn with replacement from the residuals ``r = y - y_hat`` (valid for white noise), each
    identified at order ``M``; the mode nearest to each identified mode (in ``s``) gives the
    percentile interval (2.5 %, 97.5 %) of frequency and damping ratio. Seeded: the same input
    gives the same intervals.

Limits (tested in tests/simulation/test_identification.py, written in
docs/guide/identification.md): at least :data:`MIN_SAMPLES` samples and about 1.5 periods of the
lowest mode (one period loses it); two modes ``0.75 / T`` apart (``T`` the record length) are
resolved, ``0.3 / T`` apart are not; the dominant mode stays within 0.5 % and 10 % down to 10 dB
SNR, a mode 10 dB weaker is lost near 5 dB.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult, json_ready

__all__ = ["DETECTION", "MIN_SAMPLES", "ModalIdentification", "identify_modes",
           "matrix_pencil_poles"]

MIN_SAMPLES = 64
"""Fewest samples after the start time that :func:`identify_modes` accepts."""

DETECTION = 25.0
"""Least energy of a mode over the record, in residual variances (a matched-filter SNR of 14 dB,
an amplitude of five noise deviations): weaker stable poles are noise, not modes."""

MAX_PENCIL = 100  # columns of the Hankel matrix (pencil parameter L), at most
_STABLE_DF = 0.01  # relative frequency change of a stable pole between orders
_STABLE_DZ = 0.10  # relative damping-ratio change (or 0.002 absolute)


def hankel_gram(y: np.ndarray, cols: int) -> np.ndarray:
    """``H^T H`` of the Hankel matrix ``H[r, i] = y[r + i]`` (``R = N - cols + 1`` rows) in
    ``O(N cols)``: the first row ``G[0, d] = sum_r y[r] y[r + d]`` by ``cols`` dot products, then
    each diagonal by the recursion ``G[i + 1, j + 1] = G[i, j] + y[R + i] y[R + j] - y[i] y[j]``
    (one row enters the window, one leaves), instead of the ``O(N cols^2)`` product.

    Examples
    --------
    >>> from numpy.lib.stride_tricks import sliding_window_view
    >>> y = np.sin(0.3 * np.arange(50.0))
    >>> h = sliding_window_view(y, 7)
    >>> bool(np.allclose(hankel_gram(y, 7), h.T @ h, rtol=1e-12, atol=1e-12))
    True
    """
    from numpy.lib.stride_tricks import sliding_window_view

    y = np.ascontiguousarray(y, dtype=float)
    rows = y.size - cols + 1
    if cols == 1 or rows * cols < 20_000:  # small: the plain product is quicker
        h = sliding_window_view(y, cols)
        return np.asarray(h.T @ h)
    first = np.correlate(y[:rows + cols - 1], y[:rows], mode="valid")  # G[0, d], d < cols
    # P[i, d] = sum_{k < i} (y[R + k] y[R + k + d] - y[k] y[k + d]): what the window gained
    # along diagonal d after i steps (a cumulative sum down the rows of two lag products)
    pad = np.zeros(cols - 1)
    enter = y[rows:]  # y[R], ..., y[N - 1]: cols - 1 values
    leave = y[:cols - 1]
    lag_in = sliding_window_view(np.concatenate([enter, pad]), cols)[:cols - 1]
    lag_out = sliding_window_view(np.concatenate([leave, pad]), cols)[:cols - 1]
    steps = enter[:, None] * lag_in - leave[:, None] * lag_out
    gained = np.vstack([np.zeros((1, cols)), np.cumsum(steps, axis=0)])
    i, d = np.triu_indices(cols)
    d = d - i
    gram = np.empty((cols, cols))
    upper = first[d] + gained[i, d]
    gram[i, i + d] = upper
    gram[i + d, i] = upper
    return gram


def _hankel_basis(y: np.ndarray, cols: int, top: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Singular values (descending) and right singular vectors of the Hankel matrix of ``y``
    (all, or the ``top`` dominant ones)."""
    from scipy.linalg import eigh

    gram = hankel_gram(y, cols)
    subset = None if top is None else [cols - top, cols - 1]
    lam, vec = eigh(gram, subset_by_index=subset)
    lam = lam[::-1]
    vec = vec[:, ::-1]
    return np.sqrt(np.maximum(lam, 0.0)), vec


def _pencil(vec: np.ndarray, order: int) -> np.ndarray:
    """Poles ``z`` of the pencil of the first ``order`` singular vectors (Sarkar & Pereira
    eq. 22)."""
    v = vec[:, :order]
    a = np.linalg.lstsq(v[:-1], v[1:], rcond=None)[0]
    return np.asarray(np.linalg.eigvals(a), dtype=complex)


def matrix_pencil_poles(y: np.ndarray, dt: float, order: int, *,
                        pencil: int | None = None) -> np.ndarray:
    """Continuous poles ``s`` [1/s] of ``order`` exponentials fitted to ``y`` (the matrix pencil).

    Parameters
    ----------
    y
        Equally spaced samples.
    dt
        Sampling interval [s].
    order
        Number of exponentials (a real mode is two, a constant offset one).
    pencil
        Pencil parameter ``L`` (default ``min(N // 3, 100)``).

    Returns
    -------
    numpy.ndarray
        ``s = ln(z) / dt``, complex, unsorted.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(200) * 0.01
    >>> y = np.exp(-0.5 * t) * np.cos(2 * np.pi * 3 * t)
    >>> s = matrix_pencil_poles(y, 0.01, 2)
    >>> round(float(np.max(s.imag)) / (2 * np.pi), 6)
    3.0
    """
    y = np.asarray(y, dtype=float)
    cols = (pencil or min(y.size // 3, MAX_PENCIL)) + 1
    _, vec = _hankel_basis(y, cols)
    return np.log(_pencil(vec, order).astype(complex)) / dt


def _modes_of(s: np.ndarray, band: tuple[float, float]) -> np.ndarray:
    """Indices of the poles that are modes: upper half plane, in the band, 0 < zeta < 1."""
    f = s.imag / (2 * np.pi)
    zeta = -s.real / np.maximum(np.abs(s), 1e-300)
    keep = (s.imag > 0) & (f >= band[0]) & (f <= band[1]) & (zeta > 0) & (zeta < 1)
    return np.flatnonzero(keep)


def _stable(s: np.ndarray, nxt: list[np.ndarray]) -> np.ndarray:
    """For each pole of ``s``: whether a close pole exists in each of ``nxt``."""
    out = np.ones(s.size, dtype=bool)
    f = s.imag / (2 * np.pi)
    zeta = -s.real / np.maximum(np.abs(s), 1e-300)
    for other in nxt:
        fo = other.imag / (2 * np.pi)
        zo = -other.real / np.maximum(np.abs(other), 1e-300)
        for i in range(s.size):
            ok = ((np.abs(fo - f[i]) <= _STABLE_DF * abs(f[i]))
                  & (np.abs(zo - zeta[i]) <= np.maximum(_STABLE_DZ * abs(zeta[i]), 0.002)))
            out[i] &= bool(np.any(ok))
    return out


def _decimation(fs: float, hi: float, n: int) -> int:
    q = max(1, int(fs // (5.0 * hi)))
    while q > 1 and (n - 20 * q) // q < MIN_SAMPLES:
        q -= 1
    return q


def _decimate(y: np.ndarray, q: int) -> np.ndarray:
    """Linear-phase FIR low-pass and every ``q``-th sample of the fully overlapped part."""
    if q == 1:
        return y
    from scipy.signal import firwin, oaconvolve

    taps = firwin(20 * q + 1, 0.8 / q, window="hamming")
    return np.asarray(oaconvolve(y, taps, mode="valid")[::q])


class ModalIdentification(DatasetResult):
    """Modes identified in a ringing signal, with the stabilisation diagram.

    Variables (coordinate ``mode``, by ascending frequency): ``frequency`` (damped, Hz),
    ``damping_ratio``, ``amplitude`` (the channel's unit, at the start time), ``phase`` (rad),
    ``frequency_ci`` and ``damping_ci`` (``mode``, ``bound``: 2.5 % and 97.5 % bootstrap
    percentiles). The stabilisation diagram (dimension ``pole``): ``pole_order``,
    ``pole_frequency``, ``pole_damping``, ``pole_stable`` (1 stable, 0 not); ``singular_value``
    (dimension ``sv``) of the Hankel matrix. Attributes: ``channel``, ``unit``, ``start``,
    ``band_low``/``band_high`` (Hz), ``order`` (the chosen model order), ``order_criterion``,
    ``sampling_rate`` and ``decimation``, ``n_samples``, ``bootstrap`` and ``seed``,
    ``method``.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 4, 0.005)
    >>> y = 1.0 + np.exp(-0.02 * 2 * np.pi * 3 * t) * np.cos(2 * np.pi * 3 * t)
    >>> ident = identify_modes(t, y, band=(1.0, 20.0), bootstrap=20)
    >>> [round(float(f), 6) for f in ident.frequencies_hz]
    [3.0]
    >>> [round(float(z), 6) for z in ident.damping_ratios]  # 0.02 / sqrt(1 + 0.02**2)
    [0.019996]
    """

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Damped frequencies [Hz] of the modes."""
        return np.asarray(self.dataset["frequency"].values)

    @property
    def damping_ratios(self) -> np.ndarray:
        """Damping ratios of the modes."""
        return np.asarray(self.dataset["damping_ratio"].values)

    @property
    def amplitudes(self) -> np.ndarray:
        """Amplitudes of the modes at the start time (the channel's unit)."""
        return np.asarray(self.dataset["amplitude"].values)

    def dominant(self) -> int:
        """Index of the mode of the largest amplitude.

        Returns
        -------
        int
            A position along ``mode``; :class:`ValueError` if no mode was found.
        """
        if not self.frequencies_hz.size:
            raise ValueError("no mode identified")
        return int(np.argmax(self.amplitudes))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``{"channel": ..., "modes": [{"frequency_hz", "damping_ratio",
        "amplitude", "phase_rad", "frequency_ci_hz", "damping_ci"}], ...}`` (an interval
        without bootstrap is ``[null, null]``)."""
        ds = self.dataset
        modes = []
        for i in range(ds.sizes["mode"]):
            modes.append({
                "frequency_hz": float(ds["frequency"][i]),
                "damping_ratio": float(ds["damping_ratio"][i]),
                "amplitude": float(ds["amplitude"][i]),
                "phase_rad": float(ds["phase"][i]),
                "frequency_ci_hz": [_number(v) for v in ds["frequency_ci"][i].values],
                "damping_ci": [_number(v) for v in ds["damping_ci"][i].values],
            })
        attrs = ds.attrs
        return json_ready({
            "channel": attrs["channel"], "unit": attrs["unit"], "modes": modes,
            "start_s": attrs["start"], "end_s": attrs["end"],
            "band_hz": [attrs["band_low"], attrs["band_high"]],
            "model_order": attrs["order"], "order_criterion": attrs["order_criterion"],
            "sampling_rate_hz": attrs["sampling_rate"], "decimation": attrs["decimation"],
            "method": attrs["method"], "bootstrap": attrs["bootstrap"], "seed": attrs["seed"],
        })

    def summary(self) -> list[str]:
        ds = self.dataset
        lines = [f"channel {ds.attrs['channel']} {ds.attrs['start']:g}..{ds.attrs['end']:g} s, "
                 f"band "
                 f"{ds.attrs['band_low']:g}..{ds.attrs['band_high']:g} Hz, order "
                 f"{ds.attrs['order']}"]
        for i in range(ds.sizes["mode"]):
            fl, fh = ds["frequency_ci"][i].values
            zl, zh = ds["damping_ci"][i].values
            lines.append(f"{float(ds['frequency'][i]):9.4f} Hz [{fl:.4f}, {fh:.4f}]  zeta "
                         f"{float(ds['damping_ratio'][i]):.4f} [{zl:.4f}, {zh:.4f}]  amplitude "
                         f"{float(ds['amplitude'][i]):.4g} {ds.attrs['unit']}")
        if not ds.sizes["mode"]:
            lines.append("no stable mode in the band")
        return lines

    def plot(self, fig: Any = None) -> Any:
        """The stabilisation diagram: frequency and damping ratio of the poles over the model
        order, stable poles filled, the chosen order and the modes marked
        (:func:`drivetrain.plotting.identification.stabilisation_figure`).

        Parameters
        ----------
        fig
            A matplotlib figure to draw into (default: a new one).

        Returns
        -------
        matplotlib.figure.Figure
            The figure.
        """
        from drivetrain.plotting.identification import stabilisation_figure

        return stabilisation_figure(self, fig)


def _number(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _check(t: np.ndarray, y: np.ndarray, start: float | None, end: float | None,
           band: tuple[float, float] | None) -> tuple[np.ndarray, np.ndarray, float,
                                                      tuple[float, float]]:
    if t.ndim != 1 or t.shape != y.shape:
        raise ParameterError("time and values must be 1-D of one length", key="values")
    bad = ~np.isfinite(y) | ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise ParameterError(f"not a number at t = {t[i]:g} s (sample {i}): fill or cut the gap",
                             key="values")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ParameterError("the time must increase strictly", key="time")
    if start is not None:
        if not math.isfinite(start) or start >= t[-1]:
            raise ParameterError(f"after the end of the record ({t[0]:g}..{t[-1]:g} s)",
                                 key="start", value=start, expected="s")
        keep = t >= start
        t, y = t[keep], y[keep]
    if end is not None:
        if not math.isfinite(end) or (start is not None and end <= start):
            raise ParameterError("must be after the start", key="end", value=end, expected="s")
        keep = t <= end
        t, y = t[keep], y[keep]
    if t.size < MIN_SAMPLES:
        raise ParameterError(f"the record has {t.size} samples after the start; at least "
                             f"{MIN_SAMPLES} are needed", key="start",
                             value=start if start is not None else t[0])
    dt = np.diff(t)
    step = float(np.median(dt))
    if np.max(np.abs(dt - step)) > 0.01 * step:
        raise ParameterError("the samples are not equally spaced (within 1 %)", key="time")
    fs = 1.0 / step
    if band is None:
        band = (2.0 / (t[-1] - t[0]), 0.4 * fs)
    lo, hi = float(band[0]), float(band[1])
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0 or lo >= hi:
        raise ParameterError("needs 0 <= LO < HI", key="band", value=f"{band[0]:g}:{band[1]:g}",
                             expected="Hz")
    if hi > 0.5 * fs:
        raise ParameterError(f"HI above the Nyquist frequency {0.5 * fs:g} Hz", key="band",
                             value=f"{band[0]:g}:{band[1]:g}", expected="Hz")
    return t, y, step, (lo, hi)


def _order(sv: np.ndarray, rows: int, max_order: int) -> int:
    beta = sv.size / rows  # aspect ratio of the Hankel matrix (columns / rows <= 1)
    omega = 0.56 * beta**3 - 0.95 * beta**2 + 1.82 * beta + 1.43  # Gavish & Donoho eq. (5)
    edge = max(omega * float(np.median(sv)),
               1e-6 * float(sv[0]))  # noise-free: the rounding of the Gram matrix (sqrt(eps))
    return int(min(max(int(np.sum(sv > edge)), 1), max_order))


def identify_modes(t: Any, values: Any, *, start: float | None = None,
                   end: float | None = None, band: tuple[float, float] | None = None,
                   order: int | None = None,
                   max_order: int = 40, bootstrap: int = 100, seed: int = 0,
                   channel: str = "signal", unit: str = "") -> ModalIdentification:
    """Frequencies, damping ratios and amplitudes of the modes of a ringing signal.

    The matrix pencil (Hua & Sarkar 1990; see the module docstring for the equations, the
    order criterion and the bootstrap).

    Parameters
    ----------
    t, values
        Time [s] (equally spaced within 1 %) and samples.
    start
        First time [s] used (after a tip-in's rise); default the first sample.
    end
        Last time [s] used; default the last sample.
    band
        ``(lo, hi)`` [Hz] of the modes; default ``(2 / T, 0.4 fs)``.
    order
        Model order (number of exponentials); default the noise-edge criterion.
    max_order
        Largest order the criterion may choose.
    bootstrap
        Bootstrap records for the confidence intervals (0: none, intervals NaN).
    seed
        Seed of the bootstrap.
    channel, unit
        Name and unit of the signal (recorded).

    Returns
    -------
    ModalIdentification
        The modes and the stabilisation diagram.

    Raises
    ------
    ParameterError
        NaN samples, a start after the end, fewer than :data:`MIN_SAMPLES` samples, a band with
        ``lo >= hi`` or above the Nyquist frequency.
    """
    import xarray as xr

    t, y, dt, band = _check(np.asarray(t, dtype=float), np.asarray(values, dtype=float), start,
                            end, band)
    fs = 1.0 / dt
    q = _decimation(fs, band[1], y.size)
    yd = _decimate(y, q)
    dtd = dt * q
    cols = min(yd.size // 3, MAX_PENCIL) + 1
    rows = yd.size - cols + 1
    sv, vec = _hankel_basis(yd, cols)
    m = order if order is not None else _order(sv, rows, min(max_order, cols - 4))
    if not 1 <= m <= cols - 4:
        raise ParameterError(f"must be 1..{cols - 4} for this record", key="order", value=m)
    top = min(2 * m + 4, cols - 2)  # >= m + 2: the stability check of order m
    zs = {k: _pencil(vec, k) for k in range(1, top + 1)}
    ss = {k: np.log(z.astype(complex)) / dtd for k, z in zs.items()}

    # stabilisation diagram
    p_order, p_f, p_z, p_st = [], [], [], []
    for k in range(1, top + 1):
        idx = _modes_of(ss[k], band)
        nxt = [ss[j] for j in (k + 1, k + 2) if j in ss]
        st = _stable(ss[k][idx], nxt) if len(nxt) == 2 else np.zeros(idx.size, dtype=bool)
        p_order += [k] * idx.size
        p_f += list(ss[k][idx].imag / (2 * np.pi))
        p_z += list(-ss[k][idx].real / np.abs(ss[k][idx]))
        p_st += list(st)

    s_all = ss[m]
    idx = _modes_of(s_all, band)
    stable = _stable(s_all[idx], [ss[j] for j in (m + 1, m + 2)])
    modes = idx[stable]
    modes = modes[np.argsort(s_all[modes].imag)]
    # amplitudes on the original samples: every pole of order m (offset and drift included)
    tau = t - t[0]
    # a growing (noise) pole's column is scaled to 1 at the end, not at the start: no overflow
    vander = np.exp(np.outer(tau, s_all) - np.where(s_all.real > 0, tau[-1], 0.0) * s_all)
    c = np.linalg.lstsq(vander, y.astype(complex), rcond=None)[0]
    fitted = (vander @ c).real
    resid = y - fitted
    # detection: a mode's energy over the record at least DETECTION x the residual variance
    energy = np.array([np.sum((2 * c[i] * vander[:, i]).real ** 2) for i in modes])
    modes = modes[energy >= DETECTION * max(float(np.var(resid)), 1e-300)]

    f_ci = np.full((modes.size, 2), np.nan)
    z_ci = np.full((modes.size, 2), np.nan)
    if bootstrap > 0 and modes.size:
        rng = np.random.default_rng(seed)
        s_nom = s_all[modes]
        samples = np.empty((bootstrap, modes.size), dtype=complex)
        for b in range(bootstrap):
            yb = fitted + rng.choice(resid, size=resid.size, replace=True)
            _, vb = _hankel_basis(_decimate(yb, q), cols, m)
            sb = np.log(_pencil(vb, m).astype(complex)) / dtd
            sb = sb[sb.imag > 0] if np.any(sb.imag > 0) else sb
            samples[b] = sb[np.argmin(np.abs(sb[None, :] - s_nom[:, None]), axis=1)]
        f_b = samples.imag / (2 * np.pi)
        z_b = -samples.real / np.abs(samples)
        f_ci = np.percentile(f_b, [2.5, 97.5], axis=0).T
        z_ci = np.percentile(z_b, [2.5, 97.5], axis=0).T

    sm = s_all[modes]
    ds = xr.Dataset(
        {
            "frequency": ("mode", sm.imag / (2 * np.pi), {"units": "Hz",
                                                          "long_name": "damped frequency"}),
            "damping_ratio": ("mode", -sm.real / np.abs(sm) if sm.size else np.zeros(0),
                              {"units": "1"}),
            "amplitude": ("mode", 2 * np.abs(c[modes]), {"units": unit}),
            "phase": ("mode", np.angle(c[modes]), {"units": "rad"}),
            "frequency_ci": (("mode", "bound"), f_ci, {"units": "Hz"}),
            "damping_ci": (("mode", "bound"), z_ci, {"units": "1"}),
            "pole_order": ("pole", np.asarray(p_order, dtype=np.int64)),
            "pole_frequency": ("pole", np.asarray(p_f, dtype=float), {"units": "Hz"}),
            "pole_damping": ("pole", np.asarray(p_z, dtype=float), {"units": "1"}),
            "pole_stable": ("pole", np.asarray(p_st, dtype=np.int8)),
            "singular_value": ("sv", sv),
        },
        coords={"mode": np.arange(1, modes.size + 1), "bound": [0.025, 0.975]},
        attrs={
            "channel": channel, "unit": unit, "start": float(t[0]), "end": float(t[-1]),
            "band_low": band[0], "band_high": band[1], "order": int(m),
            "order_criterion": ("given" if order is not None else
                                "singular values above the Gavish-Donoho threshold"),
            "sampling_rate": fs, "decimation": int(q), "n_samples": int(y.size),
            "bootstrap": int(bootstrap), "seed": int(seed),
            "method": "matrix pencil (Hua & Sarkar 1990), residual bootstrap",
        },
    )
    return ModalIdentification(ds)

