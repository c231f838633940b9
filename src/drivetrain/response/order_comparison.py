"""A measured order cut against the model's forced response: the difference at each resonance
peak, and the parameters whose change would close it (issue 18, "Comparison").

Method
------
1. **Measured cut.** The order analysis (:func:`drivetrain.analysis.orders.order_analysis`) of
   the torsional channel gives the amplitude of the order over the windows' speeds. Its peaks are
   the interior local maxima of ``ln A`` with a prominence of at least ``prominence``
   (default 0.1: the peak stands 10.5 % above the higher of its two bases,
   :func:`scipy.signal.peak_prominences`; a peak cut by the record's edge without that drop on
   its edge side is not compared) and an amplitude of at least 1 % of the largest
   (:func:`scipy.signal.find_peaks`); the speed and amplitude of each are
   the vertex of the least-squares parabola through ``ln A`` of the windows within 3 % of the
   maximum (at least the three around it; exact for a Gaussian peak, second order for any).
2. **Prediction.** The forced response (:func:`drivetrain.response.forced_response`) of the
   same spring, gear and order over the measured speed range, peaks refined to their exact speed
   (``refine=True``); the windows' speeds are part of the grid, so that the prediction at every
   window is exact. Predicted peaks are found with the same prominence rule.
3. **Through the same windows.** A window of ``revs`` revolutions averages the order over the
   speeds it spans: for a slowly varying complex amplitude ``X(n)`` the windowed transform of
   ``Re(X e^{i k theta})`` is ``sum_m w_m X(n(theta_m)) / sum_m w_m`` (the demodulated order;
   its image at ``-k`` lies ``2 k`` orders away and is rejected), ``w`` the Hann window. The
   prediction is put through this average (:func:`window_speeds`: the speed over each window's
   angles from the windows' speeds, 64 angles per window), so that the smearing of a peak (its
   amplitude lowered by ~1-2 % on a 20-30 s run-up, more on a faster one) cancels between
   measurement and prediction. The measured peaks are compared with the peaks of this
   "prediction as tracked" (found and refined as the measured ones); the model's own peak (the
   nearest refined peak) is reported beside it and is where the sensitivities are taken.
   Matching: tracked peaks, largest first, take the measured peak nearest in speed that no
   other peak took, if it lies within ``match_within`` (relative) of it; the others are listed
   as measured only or predicted only. The differences are *measured minus predicted as
   tracked*: speed [rpm, %] and amplitude [N m, %].
4. **Parameters that close the gap** (first order). At the predicted peak ``n*`` the exact
   amplitude sensitivities (:func:`drivetrain.response.sensitivity.amplitude_sensitivities`)
   give ``S_A = d ln A* / d ln p``: since ``d|T|/dn = 0`` at a peak, the derivative of the peak
   amplitude is the derivative at fixed speed (envelope theorem). The peak speed moves by the
   implicit-function theorem on ``L(u, p) = ln |T|`` with ``u = ln n``: ``dL/du = 0`` at the
   peak, so ``S_n = d ln n* / d ln p = -(d S_A / du) / (d^2 L / du^2)``; the two speed
   derivatives are central differences (step ``h = 1e-4`` in ``u``, truncation ``O(h^2)``) of
   the exact ``S_A`` and of ``L``. A single parameter scaled by ``f = exp(x)`` changes, to first
   order, ``ln A*`` by ``S_A x`` and ``ln n*`` by ``S_n x``. With the gaps ``g_A = ln(A_m / A_p)``
   and ``g_n = ln(n_m / n_p)`` (measured against the prediction as tracked; the windows'
   smearing changes both sides alike, to first order):

   - the factor that alone closes the amplitude gap is ``exp(g_A / S_A)``, the one that closes
     the speed gap ``exp(g_n / S_n)``;
   - the factor that best closes both is the weighted least-squares ``x`` of
     ``(g_n - S_n x) / sigma_n`` and ``(g_A - S_A x) / sigma_A``, ``sigma_A`` = 2 % (the
     order-tracking accuracy, docs/validation.md) and ``sigma_n`` = 0.5 % (the measured peak
     speed); its residual ``chi = sqrt(r_n^2 + r_A^2)`` says how well that parameter alone
     explains the difference (``chi < 1``: within the measurement accuracy).

   The same fit with one factor for all matched peaks together names the parameters of the
   comparison as a whole (a stiffness moves every peak it takes part in, each by its own
   sensitivity: several peaks tell parameters apart that one peak cannot).
   Parameters are ranked by ``chi`` (smallest first; ties by the size of the change ``|x|``),
   those that would need a factor beyond 0.5..2 after all others:
   a parameter with a large ``|S_A|`` but no effect on the speed (a damper) cannot explain a
   shifted peak and is not named first. ``rank_by="amplitude"`` or ``"speed"`` ranks by
   ``|S_A|`` or ``|S_n|`` instead. All factors are first order: valid while ``|x|`` is small
   (a factor between about 0.7 and 1.4); re-compute the response with the factor applied to
   check it.

The amplitude comparison is only as good as the excitation given (``excitation``): with the
default flat ``100 N*m`` only the speed differences and the shape of the cut are meaningful.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.results import DatasetResult, json_ready

if TYPE_CHECKING:
    import xarray as xr

    from drivetrain.analysis.orders import OrderAnalysis
    from drivetrain.response.excitation import Excitation
    from drivetrain.vehicles import Vehicle

__all__ = ["SIGMA_AMPLITUDE", "SIGMA_SPEED", "OrderComparison", "model_runup",
           "order_comparison", "peak_sensitivities", "window_speeds"]

SIGMA_AMPLITUDE = 0.02
"""Relative accuracy of a measured order amplitude: the 2 % of the order tracking validated in
``tests/analysis/test_orders.py`` (docs/validation.md, "Order analysis of run-ups")."""
SIGMA_SPEED = 0.005
"""Relative accuracy of a measured peak speed (the windows' speed is within 0.2 %, the peak's
place on the window grid adds to it; ``tests/response/test_order_comparison.py`` checks 0.3 %
on the unmodified model)."""
SPEED_STEP = 1e-4
"""Step in ``ln n`` of the central differences of the peak-speed sensitivity."""
PEAK_TOP = 0.03
"""Windows within this of the maximum of ``ln A`` (3 %) take part in the fit of a peak's vertex:
a broad peak is located by many windows (averaging the noise), a sharp one by three."""
MAX_FACTOR = 2.0
"""A parameter that would need a factor beyond ``[1 / MAX_FACTOR, MAX_FACTOR]`` is ranked after
all that need less: a first-order extrapolation that far is not credible."""
SMALLEST_PEAK = 0.01
"""Peaks below this fraction of the cut's largest amplitude are not compared."""
GRID_POINTS = 1500
"""Default number of speeds of the predicted response over the measured range."""


def peak_sensitivities(system: Any, element: str, order: float, rpm: float,
                       excitation: Excitation | str | float,
                       parameters: Sequence[str] | None = None) -> dict[str, Any]:
    """Sensitivities of a resonance peak's amplitude and speed to every parameter.

    Parameters
    ----------
    system
        The linear system of the gear (``ForcedResponse.systems[gear]``).
    element
        Spring whose torque peaks.
    order
        Engine order [1/rev].
    rpm
        Speed of the peak [rpm] (a refined peak of the response).
    excitation
        The excitation of the response.
    parameters
        Parameter names (default: all of the system).

    Returns
    -------
    dict
        ``names``, ``kinds``, ``values``, ``amplitude`` [N*m] at the peak, ``d_ln_amplitude``
        (``d ln A* / d ln p``, exact) and ``d_ln_speed`` (``d ln n* / d ln p``, the exact
        amplitude sensitivities differentiated over speed; see the module docstring), arrays
        over the parameters; ``curvature`` = ``d^2 ln|T| / d (ln n)^2`` (negative at a peak).

    Raises
    ------
    ParameterError
        If ``rpm`` is not a maximum of the amplitude (the curvature is not negative).
    """
    from drivetrain.response.sensitivity import amplitude_sensitivities

    h = SPEED_STEP
    speeds = float(rpm) * np.exp(np.array([-h, 0.0, h]))
    sens = amplitude_sensitivities(system, element, order, speeds, excitation,
                                   parameters=parameters)
    s = sens.dataset["sensitivity"].values  # (P, 3)
    log_amp = np.log(sens.dataset["amplitude"].values)
    curvature = float((log_amp[2] - 2.0 * log_amp[1] + log_amp[0]) / h**2)
    if not curvature < 0.0:
        raise ParameterError(f"{rpm:.6g} rpm is not a peak of the {element} torque (curvature "
                             f"{curvature:.3g})", key="rpm", value=rpm)
    ds_du = (s[:, 2] - s[:, 0]) / (2.0 * h)
    return {"names": [str(p) for p in sens.dataset["parameter"].values],
            "kinds": [str(k) for k in sens.dataset["kind"].values],
            "values": sens.dataset["value"].values.astype(float),
            "amplitude": float(np.exp(log_amp[1])),
            "d_ln_amplitude": s[:, 1].copy(),
            "d_ln_speed": -ds_du / curvature,
            "curvature": curvature}


def window_speeds(measured: OrderAnalysis, points: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """Engine speed [rpm] at ``points`` angles across every window of an order analysis, and
    the Hann weights of those angles.

    The windows are equally spaced in crank angle (``hop`` samples of ``samples_per_rev`` per
    revolution, :func:`drivetrain.analysis.orders.order_analysis`); the speed over the angle is
    the windows' speeds interpolated linearly between their centres (extrapolated half a window
    at both ends of the record).

    Parameters
    ----------
    measured
        The order analysis.
    points
        Angles per window (the periodic Hann window sampled at ``points`` equal steps).

    Returns
    -------
    tuple of numpy.ndarray
        Speeds ``(window, points)`` [rpm] and weights ``(points,)``.
    """
    a = measured.dataset.attrs
    spr = int(a["samples_per_rev"])
    n_win = int(round(float(a["revs"]) * spr))
    hop = max(1, int(round(n_win * (1.0 - float(a["overlap"])))))
    rpm = np.asarray(measured.dataset["rpm"].values, dtype=float)
    centres = (np.arange(rpm.size) * hop + n_win // 2) / spr  # [rev]
    offsets = (np.arange(points) + 0.5) * (n_win / points) - n_win // 2  # [samples]
    u = centres[:, None] + offsets[None, :] / spr
    if rpm.size == 1:
        return np.full_like(u, rpm[0]), 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(points) + 0.5)
                                                            / points)
    speed = np.interp(u, centres, rpm)
    left, right = u < centres[0], u > centres[-1]
    slope0 = (rpm[1] - rpm[0]) / (centres[1] - centres[0])
    slope1 = (rpm[-1] - rpm[-2]) / (centres[-1] - centres[-2])
    speed = np.where(left, rpm[0] + slope0 * (u - centres[0]), speed)
    speed = np.where(right, rpm[-1] + slope1 * (u - centres[-1]), speed)
    weights = 0.5 - 0.5 * np.cos(2 * np.pi * (np.arange(points) + 0.5) / points)
    return np.maximum(speed, 1e-3 * float(rpm.min())), weights


def _peaks(amp: np.ndarray, prominence: float) -> np.ndarray:
    """Interior maxima of ``ln A`` with a prominence of at least ``prominence`` and an amplitude
    of at least :data:`SMALLEST_PEAK` of the largest."""
    from scipy.signal import find_peaks

    if amp.size < 3 or not np.any(amp > 0):
        return np.empty(0, dtype=int)
    top = float(np.max(amp))
    log_amp = np.log(np.maximum(amp, 1e-12 * top))
    idx, _ = find_peaks(log_amp, prominence=prominence,
                        height=math.log(SMALLEST_PEAK * top))
    return np.asarray(idx, dtype=int)


def _refine(rpm: np.ndarray, amp: np.ndarray, i: int) -> tuple[float, float]:
    """Least-squares parabola through ``ln A`` of the contiguous windows around the maximum
    ``i`` within :data:`PEAK_TOP` of it (at least the three around it): its vertex."""
    log_amp = np.log(np.maximum(amp, 1e-300))
    lo, hi = i, i
    floor = log_amp[i] - PEAK_TOP
    while lo > 0 and log_amp[lo - 1] >= floor:
        lo -= 1
    while hi < amp.size - 1 and log_amp[hi + 1] >= floor:
        hi += 1
    lo, hi = min(lo, i - 1), max(hi, i + 1)
    x, y = rpm[lo:hi + 1] - rpm[i], log_amp[lo:hi + 1]
    c2, c1, c0 = np.polyfit(x, y, 2)
    if not c2 < 0.0:
        return float(rpm[i]), float(amp[i])
    dx = float(np.clip(-c1 / (2.0 * c2), x[0], x[-1]))
    return float(rpm[i] + dx), float(math.exp(c0 + c1 * dx + c2 * dx * dx))


def _match(pred_rpm: Sequence[float], pred_amp: Sequence[float], meas_rpm: Sequence[float],
           within: float) -> list[tuple[int | None, int | None]]:
    """Pairs ``(predicted index, measured index)``, ``None`` for a side without a partner."""
    taken: set[int] = set()
    pairs: list[tuple[int | None, int | None]] = []
    for ip in sorted(range(len(pred_rpm)), key=lambda i: -pred_amp[i]):
        best, dist = None, math.inf
        for im, n in enumerate(meas_rpm):
            d = abs(math.log(n / pred_rpm[ip]))
            if im not in taken and d < dist:
                best, dist = im, d
        if best is not None and dist <= math.log1p(within):
            taken.add(best)
            pairs.append((ip, best))
        else:
            pairs.append((ip, None))
    pairs += [(None, im) for im in range(len(meas_rpm)) if im not in taken]

    def speed(pair: tuple[int | None, int | None]) -> float:
        return float(pred_rpm[pair[0]] if pair[0] is not None else meas_rpm[pair[1] or 0])

    return sorted(pairs, key=speed)


def _label_at(dataset: xr.Dataset, order: float, rpm: float) -> str:
    nat = dataset["natural_frequency"].values[0]
    labels = dataset["mode_label"].values[0]
    valid = np.isfinite(nat) & (nat > 0)
    if not np.any(valid):
        return ""
    f = order * rpm / 60.0
    j = int(np.argmin(np.where(valid, np.abs(np.log(f / np.where(valid, nat, 1.0))), np.inf)))
    return str(labels[j])


def _speed_grid(lo: float, hi: float, rpm: Any) -> np.ndarray:
    from drivetrain.response.api import _grid

    if rpm is None:
        return np.linspace(lo, hi, GRID_POINTS)
    grid = _grid(rpm)
    tol = 1e-6 * hi
    if grid[0] < lo - tol or grid[-1] > hi + tol:
        raise ParameterError(
            f"{grid[0]:.6g}..{grid[-1]:.6g} rpm lies outside the measured speeds "
            f"{lo:.6g}..{hi:.6g} rpm (the centres of the order-tracking windows)", key="rpm",
            value=rpm, expected=f"speeds within {lo:.0f}..{hi:.0f} rpm")
    if grid.size < 3:
        raise ParameterError("needs at least three speeds to find a peak", key="rpm", value=rpm)
    return grid


def order_comparison(
    measured: OrderAnalysis,
    vehicle: Vehicle,
    gear: int,
    *,
    element: str,
    order: str | float | None = None,
    excitation: str | float | Excitation = "100 N*m",
    damping: str | Any = None,
    boundary: str = "chain",
    rpm: Any = None,
    prominence: float = 0.1,
    match_within: float = 0.3,
    rank_by: str = "gap",
    parameters: Sequence[str] | None = None,
) -> OrderComparison:
    """The measured order cut against the predicted forced response of the same spring, gear
    and order: differences at each peak and the parameters that would close them.

    Parameters
    ----------
    measured
        Order analysis of the measured torsional channel (a torque [N*m] through ``element``).
    vehicle, gear
        The model and its engaged gear.
    element
        The spring whose torque was measured (e.g. ``"c7"``, a sideshaft).
    order
        The order of ``measured`` to compare, its label (``"1.5"``) or value; default the only
        one it holds.
    excitation, damping, boundary
        Of the forced response (:func:`drivetrain.response.forced_response`).
    rpm
        Speeds of the prediction (``"START:STOP:STEP"`` or numbers, inside the measured range);
        default 1500 speeds over the windows' speed range. The windows' speeds are added.
    prominence
        Smallest prominence of a peak in ``ln A`` (both cuts).
    match_within
        Largest relative speed distance of a matched pair of peaks.
    rank_by
        ``"gap"`` (default: how well a parameter alone explains both differences), ``"amplitude"``
        (``|d ln A* / d ln p|``) or ``"speed"`` (``|d ln n* / d ln p|``).
    parameters
        The parameters considered (default: every stiffness, inertia and damping parameter).

    Returns
    -------
    OrderComparison

    Raises
    ------
    ParameterError
        An order ``measured`` does not hold (or several without ``order``), a channel that is not
        a torque, an unknown spring, speeds outside the measurement, an unknown ``rank_by``.
    """
    from drivetrain.response import forced_response
    from drivetrain.units import parse_quantity

    if rank_by not in ("gap", "amplitude", "speed"):
        raise ParameterError("unknown ranking", key="rank_by", value=rank_by,
                             expected="'gap', 'amplitude' or 'speed'")
    if not (math.isfinite(prominence) and prominence > 0.0):
        raise ParameterError("must be positive", key="prominence", value=prominence,
                             expected="a prominence in ln A, e.g. 0.1")
    springs = list(vehicle.network(gear).spring_names)
    if element not in springs:
        raise ParameterError(f"no such spring; springs: {', '.join(springs)}", key="element",
                             value=element)
    labels = measured.labels
    if order is None:
        if len(labels) != 1:
            raise ParameterError(f"the order analysis holds the orders {', '.join(labels)}: "
                                 "name one", key="order", expected="one order")
        label = labels[0]
    else:
        orders = [float(o) for o in measured.dataset["order"].values]
        hits = [lab for lab, o in zip(labels, orders, strict=True)
                if lab == str(order) or (not isinstance(order, str) and abs(o - order) < 1e-9)
                or (isinstance(order, str) and _same(order, o))]
        if not hits:
            raise ParameterError(f"not in the order analysis; its orders are "
                                 f"{', '.join(labels)}", key="order", value=order)
        label = hits[0]
    k = float(measured.dataset["order"].values[labels.index(label)])
    unit = str(measured.dataset.attrs.get("unit", ""))
    try:
        to_nm = parse_quantity(f"1 {unit}", "N*m", key="unit")
    except ParameterError:
        raise ParameterError("is not a torque: the model predicts the torque through a spring",
                             key="channel", value=measured.dataset.attrs.get("channel", ""),
                             expected=f"a channel in N*m (it is in '{unit}')") from None
    m_rpm, m_amp, m_phase = measured.cut(label)
    m_amp = m_amp * to_nm
    lo, hi = float(np.min(m_rpm)), float(np.max(m_rpm))
    in_window, weights = window_speeds(measured)
    grid = np.union1d(np.union1d(_speed_grid(lo, hi, rpm), m_rpm),
                      np.linspace(float(in_window.min()), float(in_window.max()), GRID_POINTS))
    res = forced_response(vehicle, gear, orders=[k], excitation=excitation, damping=damping,
                          rpm=grid, boundary=boundary, refine=True, superpose=False)
    p_rpm = res.rpm
    p_amp = res.amplitude(element, k, gear)
    p_phase = res.dataset["torque_phase"].sel(gear=gear, order=k, spring=element).values
    # the prediction as the order tracking sees it: the Hann-weighted mean of the complex
    # amplitude over each window's angles (the demodulated order, its image rejected)
    x = p_amp * np.exp(1j * p_phase)
    xw = np.interp(in_window, p_rpm, x.real) + 1j * np.interp(in_window, p_rpm, x.imag)
    tracked = np.abs(xw @ weights) / float(weights.sum())
    at_window = np.interp(m_rpm, p_rpm, p_amp)  # the windows' speeds are grid points: exact
    # peaks: measured against the prediction as tracked (the same windows' smearing), each
    # with the true predicted peak nearest to it (where the sensitivities are taken)
    meas = [_refine(m_rpm, m_amp, int(i)) for i in _peaks(m_amp, prominence)]
    seen = [_refine(m_rpm, tracked, int(i)) for i in _peaks(tracked, prominence)]
    sel = (p_rpm >= float(in_window.min())) & (p_rpm <= float(in_window.max()))
    true = [(float(p_rpm[i]), float(p_amp[i]))
            for i in _peaks(np.where(sel, p_amp, 0.0), prominence) if sel[i]]
    pairs = _match([p[0] for p in seen], [p[1] for p in seen], [m[0] for m in meas],
                   match_within)
    system = res.systems[gear]
    exc = res.excitation
    assert exc is not None
    rows = []
    sens_rows: list[dict[str, Any] | None] = []
    names: list[str] = []
    kinds: list[str] = []
    values = np.empty(0)
    for ip, im in pairs:
        mr, ma = meas[im] if im is not None else (math.nan, math.nan)
        sr, sa = seen[ip] if ip is not None else (math.nan, math.nan)
        pr, pa = math.nan, math.nan
        if ip is not None and true:
            j = int(np.argmin([abs(math.log(t[0] / sr)) for t in true]))
            if abs(math.log(true[j][0] / sr)) <= math.log1p(match_within):
                pr, pa = true[j]
        label_at = _label_at(res.dataset, k, pr if math.isfinite(pr) else
                             (sr if math.isfinite(sr) else mr))
        rows.append((mr, ma, sr, sa, pr, pa, label_at))
        if not math.isfinite(pr):
            sens_rows.append(None)
            continue
        ps = peak_sensitivities(system, element, k, pr, exc, parameters)
        names, kinds, values = ps["names"], ps["kinds"], ps["values"]
        sens_rows.append(ps)
    if not names:  # no predicted peak: the parameter axis still names the parameters
        from drivetrain.response.sensitivity import parameter_derivatives

        names, kinds, vals, *_ = parameter_derivatives(system, parameters)
        values = np.asarray(vals, dtype=float)
    ds = _dataset(measured, label, k, m_rpm, m_amp, m_phase, at_window, tracked, p_rpm, p_amp,
                  p_phase, rows, sens_rows, names, kinds, values, rank_by)
    ds.attrs.update({
        "vehicle": vehicle.name, "gear": int(gear), "element": element, "order": k,
        "order_label": label, "damping": res.dataset.attrs["damping"],
        "excitation": res.dataset.attrs["excitation"], "boundary": boundary,
        "node": res.dataset.attrs.get("node", ""),
        "modifications": res.dataset.attrs.get("modifications", ""),
        "prominence": float(prominence), "match_within": float(match_within),
        "rank_by": rank_by, "sigma_amplitude": SIGMA_AMPLITUDE, "sigma_speed": SIGMA_SPEED,
        "first_order": "factors are first order in ln p: ln A* + S_A ln f, ln n* + S_n ln f",
    })
    return OrderComparison(ds)


def _same(text: str, value: float) -> bool:
    try:
        return abs(float(text) - value) < 1e-9
    except ValueError:
        return False


def _credible(factor: np.ndarray) -> np.ndarray:
    """Factors beyond 0.01..100 are no parameter change at all: NaN (``null`` in JSON)."""
    return np.where((factor > 0.01) & (factor < 100.0), factor, np.nan)


def _dataset(measured: OrderAnalysis, label: str, k: float, m_rpm: np.ndarray,
             m_amp: np.ndarray, m_phase: np.ndarray, at_window: np.ndarray,
             tracked: np.ndarray, p_rpm: np.ndarray,
             p_amp: np.ndarray, p_phase: np.ndarray, rows: list[tuple[Any, ...]],
             sens_rows: list[dict[str, Any] | None], names: list[str], kinds: list[str],
             values: np.ndarray, rank_by: str) -> xr.Dataset:
    import xarray as xr

    n_peaks, n_par = len(rows), len(names)
    mr, ma, tn, ta, pr, pa = (np.array([r[i] for r in rows], dtype=float) for i in range(6))
    mode = np.array([r[6] for r in rows], dtype=object)
    s_a = np.full((n_peaks, n_par), np.nan)
    s_n = np.full((n_peaks, n_par), np.nan)
    for i, ps in enumerate(sens_rows):
        if ps is not None:
            s_a[i], s_n[i] = ps["d_ln_amplitude"], ps["d_ln_speed"]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        g_a = np.log(ma / ta)  # measured against the prediction as tracked: like with like
        g_n = np.log(mr / tn)
        f_amp = _credible(np.exp(g_a[:, None] / s_a))
        f_speed = _credible(np.exp(g_n[:, None] / s_n))
        wa, wn = 1.0 / SIGMA_AMPLITUDE**2, 1.0 / SIGMA_SPEED**2
        x = (wn * s_n * g_n[:, None] + wa * s_a * g_a[:, None]) / (wn * s_n**2 + wa * s_a**2)
        x = np.where(np.isfinite(x), x, 0.0)
        r2 = (((g_n[:, None] - s_n * x) / SIGMA_SPEED) ** 2
              + ((g_a[:, None] - s_a * x) / SIGMA_AMPLITUDE) ** 2)
        chi = np.sqrt(r2)
        f_fit = np.where(np.isfinite(g_a)[:, None], np.exp(x), np.nan)
        # one factor for all matched peaks together (the same weighted least squares)
        ok = np.isfinite(g_a) & np.isfinite(g_n) & np.isfinite(pr)
        gn, ga, sn, sa = g_n[ok, None], g_a[ok, None], s_n[ok], s_a[ok]
        den = (wn * sn**2 + wa * sa**2).sum(axis=0)
        xj = np.where(den > 0, (wn * sn * gn + wa * sa * ga).sum(axis=0) / den, 0.0)
        chi_j = np.sqrt((((gn - sn * xj) / SIGMA_SPEED) ** 2
                         + ((ga - sa * xj) / SIGMA_AMPLITUDE) ** 2).sum(axis=0))
        f_joint = np.where(ok.any(), np.exp(xj), np.nan)

    def ranks(key_s_a: np.ndarray, key_s_n: np.ndarray, xx: np.ndarray,
              cc: np.ndarray) -> np.ndarray:
        if rank_by == "gap":
            beyond = np.abs(xx) > math.log(MAX_FACTOR)  # first order is not credible there
            order_ = np.lexsort((np.abs(xx), np.round(cc, 9), beyond))
        elif rank_by == "amplitude":
            order_ = np.argsort(-np.abs(key_s_a), kind="stable")
        else:
            order_ = np.argsort(-np.abs(key_s_n), kind="stable")
        out = np.zeros(n_par, dtype=np.int32)
        out[order_] = np.arange(1, n_par + 1)
        return out

    rank = np.zeros((n_peaks, n_par), dtype=np.int32)
    for i in range(n_peaks):
        if ok[i]:
            rank[i] = ranks(s_a[i], s_n[i], x[i], chi[i])
    joint_rank = (ranks(np.sqrt((sa**2).sum(axis=0)), np.sqrt((sn**2).sum(axis=0)), xj, chi_j)
                  if ok.any() else np.zeros(n_par, dtype=np.int32))
    a = measured.dataset.attrs
    pd_ = ("peak", "parameter")
    return xr.Dataset(
        {
            "measured_amplitude": ("window", m_amp, {"units": "N*m", "long_name":
                                   f"measured order {label} amplitude ({a.get('channel', '')})"}),
            "measured_phase": ("window", m_phase, {"units": "rad", "long_name":
                               "measured order phase (crank angle zero at the record's start)"}),
            "predicted_at_window": ("window", at_window, {"units": "N*m", "long_name":
                                    "predicted amplitude at the windows' speeds"}),
            "predicted_tracked": ("window", tracked, {"units": "N*m", "long_name":
                                  "prediction as the order tracking sees it (Hann-weighted "
                                  "over each window)"}),
            "predicted_amplitude": ("speed", p_amp, {"units": "N*m", "long_name":
                                    "predicted spring torque amplitude"}),
            "predicted_phase": ("speed", p_phase, {"units": "rad"}),
            "measured_peak_rpm": ("peak", mr, {"units": "rpm"}),
            "measured_peak_amplitude": ("peak", ma, {"units": "N*m"}),
            "predicted_peak_rpm": ("peak", pr, {"units": "rpm"}),
            "predicted_peak_amplitude": ("peak", pa, {"units": "N*m"}),
            "tracked_peak_rpm": ("peak", tn, {"units": "rpm", "long_name": "peak of the "
                                 "prediction as tracked"}),
            "tracked_peak_amplitude": ("peak", ta, {"units": "N*m"}),
            "speed_difference": ("peak", mr - tn, {"units": "rpm", "long_name": "measured "
                                 "minus predicted peak speed (both through the windows)"}),
            "amplitude_difference": ("peak", ma - ta, {"units": "N*m", "long_name": "measured "
                                     "minus predicted peak amplitude (both through the "
                                     "windows)"}),
            "mode_label": ("peak", mode),
            "d_ln_amplitude": (pd_, s_a, {"units": "1", "long_name": "d ln A* / d ln p (exact)"}),
            "d_ln_speed": (pd_, s_n, {"units": "1", "long_name": "d ln n* / d ln p"}),
            "d_amplitude": (pd_, pa[:, None] * s_a, {"units": "N*m", "long_name":
                            "change of the peak amplitude per relative change d ln p"}),
            "d_speed": (pd_, pr[:, None] * s_n, {"units": "rpm", "long_name":
                        "change of the peak speed per relative change d ln p"}),
            "amplitude_factor": (pd_, f_amp, {"units": "1", "long_name": "factor on p that "
                                 "alone closes the amplitude gap (first order)"}),
            "speed_factor": (pd_, f_speed, {"units": "1", "long_name": "factor on p that alone "
                             "closes the speed gap (first order)"}),
            "fit_factor": (pd_, f_fit, {"units": "1", "long_name": "factor on p that best "
                           "closes both gaps (first order, weighted least squares)"}),
            "fit_residual": (pd_, chi, {"units": "1", "long_name": "residual of the fit in "
                             "units of the measurement accuracy"}),
            "rank": (pd_, rank, {"long_name": "rank of the parameter at the peak (1: first; 0: "
                                 "no gap to close)"}),
            "joint_factor": ("parameter", f_joint, {"units": "1", "long_name": "factor on p that "
                             "best closes the gaps of all matched peaks (first order)"}),
            "joint_residual": ("parameter", chi_j, {"units": "1", "long_name": "residual of "
                               "the joint fit in units of the measurement accuracy"}),
            "joint_rank": ("parameter", joint_rank, {"long_name": "rank over all matched peaks "
                           "(1: first; 0: no matched peak)"}),
            "kind": ("parameter", np.array(kinds, dtype=object)),
            "value": ("parameter", np.asarray(values, dtype=float)),
        },
        coords={"window": np.arange(m_rpm.size),
                "measured_rpm": ("window", m_rpm, {"units": "rpm"}),
                "speed": np.arange(p_rpm.size),
                "rpm": ("speed", p_rpm, {"units": "rpm"}),
                "peak": np.arange(n_peaks),
                "parameter": np.array(names, dtype=object)},
        attrs={"channel": str(a.get("channel", "")),
               "speed_channel": str(a.get("speed_channel", "")),
               "revs": float(a.get("revs", 0.0)), "window_kind": str(a.get("window", "")),
               "enbw_orders": float(a.get("enbw_orders", 0.0))},
    )


class OrderComparison(DatasetResult):
    """A measured order cut over the predicted forced response (see
    :func:`order_comparison`).

    Dataset: over ``window`` the measured amplitude and phase and the prediction at the windows'
    speeds (``measured_rpm``); over ``speed`` (coordinate ``rpm``) the predicted amplitude and
    phase; over ``peak`` the measured and predicted peak speeds [rpm] and amplitudes [N*m]
    (NaN where a peak has no partner), their differences (measured minus predicted) and the
    mode label; over ``(peak, parameter)`` the sensitivities ``d_ln_amplitude``, ``d_ln_speed``
    (and per relative change in N*m and rpm), the first-order factors ``amplitude_factor``,
    ``speed_factor``, ``fit_factor``, the ``fit_residual`` and the ``rank``.
    """

    def peaks(self, top: int = 3) -> list[dict[str, Any]]:
        """Per peak: speeds, amplitudes, differences and the ``top`` named parameters.

        Parameters
        ----------
        top
            How many parameters to name per peak.

        Returns
        -------
        list of dict
            ``measured_rpm``, ``predicted_rpm`` (the model's peak), ``predicted_tracked_rpm``
            (the peak of the prediction seen through the same windows), the same three
            ``..._amplitude_nm``, ``speed_difference_rpm``/``_pct`` and
            ``amplitude_difference_nm``/``_pct`` (measured minus predicted as tracked: the
            windows' smearing cancels), ``mode_label``,
            ``matched`` and ``parameters`` (each ``name``, ``kind``, ``d_ln_amplitude``,
            ``d_amplitude_nm``, ``d_ln_speed``, ``d_speed_rpm``, ``amplitude_factor``,
            ``speed_factor``, ``fit_factor``, ``fit_residual``); ``None`` for what a peak
            without partner lacks.
        """
        d = self.dataset
        names = [str(p) for p in d["parameter"].values]
        out = []

        def num(v: Any) -> float | None:
            v = float(v)
            return v if math.isfinite(v) else None

        for i in range(d.sizes["peak"]):
            mr, pr = float(d["measured_peak_rpm"][i]), float(d["predicted_peak_rpm"][i])
            ma, pa = (float(d["measured_peak_amplitude"][i]),
                      float(d["predicted_peak_amplitude"][i]))
            sr, sa = float(d["tracked_peak_rpm"][i]), float(d["tracked_peak_amplitude"][i])
            rank = d["rank"].values[i]
            chosen = [int(j) for j in np.argsort(rank) if rank[j] > 0][:top]
            params = [{"name": names[j], "kind": str(d["kind"].values[j]),
                       **{key: num(d[var].values[i, j]) for key, var in (
                           ("d_ln_amplitude", "d_ln_amplitude"), ("d_amplitude_nm", "d_amplitude"),
                           ("d_ln_speed", "d_ln_speed"), ("d_speed_rpm", "d_speed"),
                           ("amplitude_factor", "amplitude_factor"),
                           ("speed_factor", "speed_factor"), ("fit_factor", "fit_factor"),
                           ("fit_residual", "fit_residual"))}} for j in chosen]
            out.append({"measured_rpm": num(mr), "predicted_rpm": num(pr),
                        "predicted_tracked_rpm": num(sr),
                        "speed_difference_rpm": num(mr - sr),
                        "speed_difference_pct": num(100.0 * (mr / sr - 1.0)),
                        "measured_amplitude_nm": num(ma), "predicted_amplitude_nm": num(pa),
                        "predicted_tracked_amplitude_nm": num(sa),
                        "amplitude_difference_nm": num(ma - sa),
                        "amplitude_difference_pct": num(100.0 * (ma / sa - 1.0)),
                        "mode_label": str(d["mode_label"].values[i]),
                        "matched": bool(math.isfinite(mr) and math.isfinite(sr)),
                        "parameters": params})
        return out

    def named_parameters(self, top: int = 3) -> list[dict[str, Any]]:
        """The ``top`` parameters that best close the gaps of all matched peaks together.

        Parameters
        ----------
        top
            How many to name.

        Returns
        -------
        list of dict
            ``name``, ``kind``, ``factor`` (first order) and ``residual`` (in units of the
            measurement accuracy; below about 1: this parameter alone explains the differences).
        """
        d = self.dataset
        rank = d["joint_rank"].values
        out = []
        for j in [int(j) for j in np.argsort(rank) if rank[j] > 0][:top]:
            f, r = float(d["joint_factor"].values[j]), float(d["joint_residual"].values[j])
            out.append({"name": str(d["parameter"].values[j]), "kind": str(d["kind"].values[j]),
                        "factor": f if math.isfinite(f) else None,
                        "residual": r if math.isfinite(r) else None})
        return out

    def to_dict(self, top: int = 3) -> dict[str, Any]:
        """JSON-ready: what was compared, ``peaks`` (see :meth:`peaks`), ``parameters`` (see
        :meth:`named_parameters`) and the method's notes.

        Parameters
        ----------
        top
            How many parameters to name per peak.

        Returns
        -------
        dict
        """
        a = self.dataset.attrs
        keys = ("vehicle", "gear", "element", "order", "order_label", "channel",
                "speed_channel", "damping", "excitation", "boundary", "rank_by",
                "sigma_amplitude", "sigma_speed", "first_order")
        rpm = self.dataset["measured_rpm"].values
        return {**{k: json_ready(a[k]) for k in keys},
                "rpm_range": [float(rpm.min()), float(rpm.max())],
                "peaks": self.peaks(top), "parameters": self.named_parameters(top)}

    def summary(self) -> list[str]:
        """Lines of ``repr``: what was compared and the difference at each peak."""
        a = self.dataset.attrs
        lines = [f"{a['channel']} (measured) against {a['element']} torque of {a['vehicle']}, "
                 f"gear {a['gear']}, order {a['order_label']} ({a['damping']}, "
                 f"{a['excitation']})"]
        for p in self.peaks(top=1):
            if not p["matched"]:
                which = "measured" if p["measured_rpm"] is not None else "predicted"
                rpm = p["measured_rpm"] if which == "measured" else p["predicted_tracked_rpm"]
                amp = p["measured_amplitude_nm" if which == "measured"
                        else "predicted_tracked_amplitude_nm"]
                lines.append(f"{which} only: peak {amp:.4g} N*m at {rpm:.0f} rpm")
                continue
            line = (f"peak {p['mode_label']}: {p['measured_rpm']:.0f} rpm measured, "
                    f"{p['predicted_tracked_rpm']:.0f} predicted "
                    f"({p['speed_difference_pct']:+.1f} %); {p['measured_amplitude_nm']:.4g} vs "
                    f"{p['predicted_tracked_amplitude_nm']:.4g} N*m "
                    f"({p['amplitude_difference_pct']:+.1f} %)")
            if p["parameters"] and p["parameters"][0]["fit_factor"] is not None:
                q = p["parameters"][0]
                line += f"; first: {q['name']} x{q['fit_factor']:.3g} (first order)"
            lines.append(line)
        named = self.named_parameters(3)
        if named:
            lines.append("all peaks together (first order): " + ", ".join(
                f"{q['name']} x{q['factor']:.3g} (residual {q['residual']:.2g})" for q in named
                if q["factor"] is not None and q["residual"] is not None))
        return lines

    def plot(self, ax: Any = None) -> Any:
        """The measured order cut over the predicted response, peaks and differences marked.

        Parameters
        ----------
        ax
            Axes to draw the amplitudes into (default: a new figure with a second panel of the
            relative difference).

        Returns
        -------
        matplotlib.figure.Figure
        """
        from drivetrain.plotting.order_comparison import order_comparison_figure

        return order_comparison_figure(self, ax=ax)


def model_runup(vehicle: Vehicle, gear: int, *, element: str, order: float,
                rpm: tuple[float, float], duration: float, sample_rate: float,
                excitation: str | float | Excitation = "100 N*m", damping: str | Any = None,
                mean: float = 0.0, noise: float = 0.0, seed: int = 0,
                points: int = 4000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A synthetic run-up whose order content is the model's own steady forced response.

    A linear run-up ``n(t) = n0 + (n1 - n0) t / duration`` with the crank angle in closed form
    ``theta = w0 t + alpha t^2 / 2``, and the torque of ``element``

    ``T(t) = mean + Re(X(n(t)) exp(i k theta(t))) + noise``,

    ``X`` the complex amplitude of the forced response (:func:`drivetrain.response.forced_response`,
    the phase of ``Re(X e^{i k theta})``), linearly interpolated in its real and imaginary parts
    from ``points`` speeds (quasi-stationary passage), white noise of standard deviation ``noise``
    (``numpy.random.default_rng(seed)``).

    Parameters
    ----------
    vehicle, gear, element, order
        Model, gear, spring and engine order.
    rpm
        ``(n0, n1)`` [rpm].
    duration, sample_rate
        [s], [Hz].
    excitation, damping
        Of the forced response.
    mean, noise
        Mean torque and noise standard deviation [N*m].
    seed
        Of the noise.
    points
        Speeds of the response, interpolated linearly in real and imaginary part (the
        reference's c7 torque over 500-2000 rpm: 8e-6 of the amplitude at the default 4000).

    Returns
    -------
    tuple of numpy.ndarray
        Time [s], engine speed [rpm], torque [N*m].
    """
    from drivetrain.response import forced_response

    n0, n1 = (float(v) for v in rpm)
    if not 0.0 < n0 < n1:
        raise ParameterError("needs 0 < n0 < n1", key="rpm", value=rpm, expected="rpm")
    t = np.arange(int(round(duration * sample_rate))) / float(sample_rate)
    speed = n0 + (n1 - n0) * t / duration
    w0, alpha = n0 * math.pi / 30.0, (n1 - n0) * math.pi / 30.0 / duration
    theta = w0 * t + 0.5 * alpha * t**2
    grid = np.linspace(n0, n1, points)
    res = forced_response(vehicle, gear, orders=[order], excitation=excitation, damping=damping,
                          rpm=grid, refine=False, superpose=False)
    amp = res.amplitude(element, order, gear)
    phase = res.dataset["torque_phase"].sel(gear=gear, order=float(order), spring=element).values
    x = amp * np.exp(1j * phase)
    xs = np.interp(speed, grid, x.real) + 1j * np.interp(speed, grid, x.imag)
    torque = mean + np.real(xs * np.exp(1j * order * theta))
    if noise > 0.0:
        torque = torque + np.random.default_rng(seed).normal(0.0, noise, t.size)
    return t, speed, torque
