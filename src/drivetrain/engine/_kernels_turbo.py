"""Numba kernels of the turbocharger maps (reference: :mod:`.turbocharger`): compressor and
turbine map lookups, the isentropic enthalpy rise, and the implicit compressor mass flow into a
compliant volume (:func:`compressor_flow`)."""

from __future__ import annotations

import math

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import bracket, njit, table_interp
from drivetrain.engine._kernels_gas import gas_cp_h, gas_r

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


# ------------------------------------------------------------------------------------------------
# turbocharger maps (reference: turbocharger.py)
# ------------------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def compressor_line(j, pr, c_pr, c_m, c_eta, c_counts, surge_fall):
    n = c_counts[j]
    if pr <= c_pr[j, 0]:
        slope = (c_m[j, 1] - c_m[j, 0]) / (c_pr[j, 1] - c_pr[j, 0])
        return c_m[j, 0] + (pr - c_pr[j, 0]) * slope, c_eta[j, 0]
    if pr >= c_pr[j, n - 1]:
        fall = surge_fall * (c_pr[j, n - 1] - 1.0) + 1e-3
        f = 1.0 - (pr - c_pr[j, n - 1]) / fall
        if f < 0.0:
            f = 0.0
        return c_m[j, n - 1] * f, c_eta[j, n - 1]
    lo = bracket(pr, c_pr[j, :n])
    hi = lo + 1
    w = (pr - c_pr[j, lo]) / (c_pr[j, hi] - c_pr[j, lo])
    return (c_m[j, lo] + w * (c_m[j, hi] - c_m[j, lo]),
            c_eta[j, lo] + w * (c_eta[j, hi] - c_eta[j, lo]))


@njit(cache=True, inline="always")
def compressor_scaled_line(j, speed, pr, c_speeds, c_pr, c_m, c_eta, c_counts, surge_fall):
    x = speed / c_speeds[j]
    if x < 1e-3:
        x = 1e-3
    m, e = compressor_line(j, 1.0 + (pr - 1.0) / (x * x), c_pr, c_m, c_eta, c_counts,
                           surge_fall)
    return m * x, e


@njit(cache=True, inline="always")
def speed_lines(speed, speeds):
    """The two neighbouring speed lines ``j0 <= j1`` of a map and the weight ``w`` of ``j1``
    (linear in speed); below the first and above the last line that line alone (``w = 0``)."""
    n = speeds.shape[0]
    if speed <= speeds[0]:
        return 0, 0, 0.0
    if speed >= speeds[n - 1]:
        return n - 1, n - 1, 0.0
    j0 = 0
    while speeds[j0 + 1] <= speed:
        j0 += 1
    return j0, j0 + 1, (speed - speeds[j0]) / (speeds[j0 + 1] - speeds[j0])


@njit(cache=True, inline="always")
def compressor_lookup(speed, pr, c_speeds, c_pr, c_m, c_eta, c_counts, surge_fall):
    """Corrected mass flow and efficiency at corrected speed [rad/s] and pressure ratio: linear
    in speed between the two neighbouring speed lines, the end lines scaled beyond the map."""
    j0, j1, w = speed_lines(speed, c_speeds)
    m0, e0 = compressor_scaled_line(j0, speed, pr, c_speeds, c_pr, c_m, c_eta, c_counts,
                                    surge_fall)
    if j1 == j0:
        return m0, e0
    m1, e1 = compressor_scaled_line(j1, speed, pr, c_speeds, c_pr, c_m, c_eta, c_counts,
                                    surge_fall)
    return (1.0 - w) * m0 + w * m1, (1.0 - w) * e0 + w * e1


@njit(cache=True, inline="always")
def turbine_parabola(bsr, bsr_opt, eta_max):
    x = (bsr - bsr_opt) / bsr_opt
    return eta_max * (1.0 - x * x)


@njit(cache=True, inline="always")
def turbine_line(j, er, bsr, t_er, t_area, t_bsr, t_eta, t_counts, bsr_opt, eta_max):
    n = t_counts[j]
    area = table_interp(er, t_er[j, :n], t_area[j, :n])
    if bsr < t_bsr[j, 0] or bsr > t_bsr[j, n - 1]:
        # beyond the measured points: the parabola's change from the end point
        edge = 0 if bsr < t_bsr[j, 0] else n - 1
        eta = t_eta[j, edge] - (turbine_parabola(t_bsr[j, edge], bsr_opt, eta_max)
                                - turbine_parabola(bsr, bsr_opt, eta_max))
    else:
        eta = table_interp(bsr, t_bsr[j, :n], t_eta[j, :n])
    if eta < 0.0:
        eta = 0.0
    return area, eta


@njit(cache=True, inline="always")
def turbine_lookup(speed_red, er, t_speeds, t_er, t_area, t_bsr, t_eta, t_counts, t_refs):
    """Equivalent nozzle area [m^2] and efficiency at reduced speed [rad/s/sqrt(K)] and ER."""
    diameter = t_refs[0]
    r = t_refs[1]
    g = t_refs[2]
    cp = g * r / (g - 1.0)
    erq = er if er > 1.0 + 1e-9 else 1.0 + 1e-9
    cs = math.sqrt(2.0 * cp * (1.0 - math.exp(-(g - 1.0) / g * math.log(erq))))
    bsr = 0.5 * diameter * speed_red / cs
    j0, j1, w = speed_lines(speed_red, t_speeds)
    a0, e0 = turbine_line(j0, er, bsr, t_er, t_area, t_bsr, t_eta, t_counts, t_refs[3],
                          t_refs[4])
    if j1 == j0:
        return a0, e0
    a1, e1 = turbine_line(j1, er, bsr, t_er, t_area, t_bsr, t_eta, t_counts, t_refs[3],
                          t_refs[4])
    return (1.0 - w) * a0 + w * a1, (1.0 - w) * e0 + w * e1


@njit(cache=True, inline="always")
def isentropic_enthalpy_rise(t0, b, ratio, gas, rgas, tmid):
    """``h(T0 ratio^((g-1)/g)) - h(T0)`` with ``gamma`` at ``T0`` (ratio > 1 compression,
    < 1 expansion) [J/kg]."""
    r = gas_r(b, rgas)
    cp0, h0 = gas_cp_h(t0, b, gas, tmid)
    g = cp0 / (cp0 - r)
    ts = t0 * ratio ** ((g - 1.0) / g)
    _, hs = gas_cp_h(ts, b, gas, tmid)
    return hs - h0


# ------------------------------------------------------------------------------------------------
# the implicit compressor flow
# ------------------------------------------------------------------------------------------------


@njit(cache=True)
def compressor_flow(omega_tc, p01, t01, p_v, alpha, c_speeds, c_pr, c_m, c_eta, c_counts,
                    c_refs):
    """Implicit compressor mass flow into a volume with compliance ``alpha`` (Illinois method).

    Root of ``g(m) = m - mdot_map(PR(m))``, ``PR(m) = (p_v + alpha m) / p01``, in
    ``[0, mdot_map(PR(0))]``; one map lookup per evaluation (at ``m = 0``, at the upper end of the
    bracket, then at most 80 Illinois steps). Returns ``(mdot, PR, eta)``.
    """
    t_ref = c_refs[0]
    p_ref = c_refs[1]
    fall = c_refs[2]
    sq = math.sqrt(t01 / t_ref)
    speed = omega_tc / sq
    scale = (p01 / p_ref) / sq
    x = 0.0
    lo = 0.0
    flo = 0.0
    hi = 0.0
    fhi = 0.0
    side = 0
    pr = p_v / p01
    e = 0.0
    for it in range(82):
        pr = (p_v + alpha * x) / p01
        mx, e = compressor_lookup(speed, pr, c_speeds, c_pr, c_m, c_eta, c_counts, fall)
        if it == 0:
            m_hi = mx * scale
            if m_hi <= 0.0:
                return 0.0, p_v / p01, e
            flo = -m_hi
            hi = m_hi
            x = hi
            continue
        fx = x - mx * scale
        if it == 1:
            fhi = fx
            if fhi <= 0.0:
                break
        else:
            if fx > 0.0:
                hi = x
                fhi = fx
                if side == 1:
                    flo *= 0.5
                side = 1
            elif fx < 0.0:
                lo = x
                flo = fx
                if side == -1:
                    fhi *= 0.5
                side = -1
            else:
                break
            if hi - lo <= 1e-12 * hi or it == 81:
                break
        x = (lo * fhi - hi * flo) / (fhi - flo)
    return x, pr, e
