"""Drivability metrics of the engine-driven tip-in with the non-linear elements, and the computed
explanation of the differences between the variants (paper §4.5 extended by issue 11).

Per run (:func:`run_metrics`), all from the simulation result, nothing assumed:

* shuffle frequency ``f`` (:meth:`SimulationResult.shuffle`);
* first peak-to-peak: the first swing, ``max a - min a`` over one shuffle period ``1/f`` from the
  first maximum of ``a`` after the tip-in (:func:`drivetrain.analysis.drivability.
  first_peak_to_peak` with ``t_event`` = that maximum);
* decay ratio ``x_2 / x_1`` and the equivalent damping ratio ``zeta = delta / sqrt(4 pi^2 +
  delta^2)`` of the maxima of ``a - a_bar``, ``a_bar`` the running mean over one shuffle period
  (a boxcar of one period removes a sinusoid of that period and keeps a linear trend exactly:
  the engine torque still rises with the turbocharger, so a constant level would bias the
  decrement) (:func:`drivetrain.analysis.drivability.decay_metrics`);
* clunk at the torque reversal of the lashed spring (:func:`drivetrain.analysis.drivability.
  clunk_of`: peak jerk and contact torque in 50 ms after the closing, from the model's
  right-hand side); for a run without backlash the same numbers at the same torque reversal
  (no gap: the closing is the reversal; the jerk along the flow at the samples);
* first contact on the new flank (``lash_contact`` changes sign) and the number of contact
  entries on it in the clunk window (impacts: the flank bounces);
* the DMF curve: the largest twist against the first knee of the curve (stage reached);
* friction elements: the share of samples slipping after the tip-in, the largest torque of a
  clutch against its static capacity.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.simulation.result import SimulationResult
    from drivetrain.vehicles import Vehicle

__all__ = ["CLUNK_WINDOW", "METRIC_UNITS", "explain", "run_metrics", "springs_of"]

CLUNK_WINDOW = 0.05
"""Window [s] after the backlash closing searched for the clunk peaks."""

SAME = 0.01
"""Relative difference of the first peak-to-peak below which two variants count as equal."""

METRIC_UNITS = {
    "frequency": "Hz", "first_peak_to_peak": "m/s^2", "decay_ratio": "1",
    "equivalent_damping_ratio": "1", "clunk_jerk": "m/s^3", "clunk_torque": "N*m",
    "first_contact_time": "s", "impacts": "1", "dmf_max_twist": "deg", "dmf_knee": "deg",
    "dmf_stage": "1", "dmf_friction_slipping": "1", "dmf_friction_limit": "N*m",
    "clutch_peak_torque": "N*m", "clutch_static_capacity": "N*m", "clutch_slipping": "1",
}
"""The per-run metrics and their units (dataset variables of the same names)."""


def springs_of(vehicle: Vehicle) -> dict[str, str]:
    """The springs the explanation looks at: ``lash`` (the first lashed spring), ``curve`` (the
    first spring with a torque-angle curve: the DMF), ``clutch`` (the first series friction),
    each ``""`` when the vehicle has none (of the *available* laws: a linear reference run is
    measured at the same springs)."""
    out = {"lash": "", "curve": "", "clutch": ""}
    laws = vehicle.nonlinear or vehicle.available_nonlinear
    for name, law in laws.items():
        if name == "tire":
            continue
        if law.get("lash") and not out["lash"]:
            out["lash"] = name
        if law.get("curve_angle") and not out["curve"]:
            out["curve"] = name
        friction = law.get("friction")
        if friction is not None and friction.get("series") and not out["clutch"]:
            out["clutch"] = name
    return out


def _detrended(t: np.ndarray, a: np.ndarray, period: float) -> np.ndarray:
    """``a`` minus its running mean over one period (centred boxcar, shortened at the ends)."""
    dt = float(np.median(np.diff(t)))
    half = max(1, int(round(0.5 * period / dt)))
    c = np.concatenate([[0.0], np.cumsum(a)])
    i = np.arange(a.size)
    lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, a.size)
    return a - (c[hi] - c[lo]) / (hi - lo)


def run_metrics(result: SimulationResult, vehicle: Vehicle, t_tip: float,
                springs: dict[str, str]) -> dict[str, float]:
    """The metrics of :data:`METRIC_UNITS` of one tip-in run (module docstring); NaN where a
    metric does not apply (no such element, no lash crossing, too few maxima)."""
    from drivetrain.analysis.drivability import clunk_of, decay_metrics, first_peak_to_peak

    out = dict.fromkeys(METRIC_UNITS, math.nan)
    d = result.dataset
    t = result.time
    a = d["acceleration"].values
    f = float(result.shuffle().frequency)
    out["frequency"] = f
    period = 1.0 / f if f > 0 else math.nan
    after = t >= t_tip
    if math.isfinite(period):
        x = _detrended(t, a, period)
        inside = t <= t[-1] - 0.5 * period  # the running mean is whole there
        try:
            decay = decay_metrics(t[inside], x[inside], t_tip, level=0.0, max_peaks=4,
                                  min_prominence=0.05)
            out["decay_ratio"] = decay.decay_ratio
            out["equivalent_damping_ratio"] = decay.damping_ratio
            # the first swing starts at the first maximum of the acceleration itself
            start = decay.first_peak_time
            sel = (t >= start - 0.25 * period) & (t <= start + 0.25 * period)
            t_peak = float(t[sel][np.argmax(a[sel])])
            out["first_peak_to_peak"] = first_peak_to_peak(t, a, t_peak, period=period)
        except ParameterError:
            pass
    lash = springs["lash"]
    if lash:
        closing = math.nan
        try:
            # from the model's right-hand side: the lashed run's gap located with the event
            # functions, the linear run's jerk along the flow at the same torque reversal
            clunk = clunk_of(result, lash, t_event=t_tip, window=CLUNK_WINDOW)
            out["clunk_jerk"] = clunk.peak_jerk
            out["clunk_torque"] = clunk.peak_torque
            if result.model is not None and lash in result.model.lash_springs:
                closing = clunk.t_closing  # located with the integrator's event functions
        except ParameterError:
            pass
        if "lash_contact" in d and lash in d["lash_spring"].values:
            contact = d["lash_contact"].sel(lash_spring=lash).values
            start_flank = contact[np.searchsorted(t, t_tip)]
            if start_flank != 0:
                new = np.flatnonzero(after & (contact == -start_flank))
                if new.size:
                    out["first_contact_time"] = (closing if t[new[0] - 1] <= closing
                                                 <= t[new[0]] else float(t[new[0]]))
                    window = (t >= t[new[0]]) & (t <= t[new[0]] + CLUNK_WINDOW)
                    flank = (contact == -start_flank).astype(int)
                    entries = np.flatnonzero(np.diff(flank) == 1) + 1
                    out["impacts"] = float(np.count_nonzero(window[entries]))
    curve = springs["curve"]
    if curve:
        z = d["twist"].sel(spring=curve).values[after]
        angles = np.asarray(vehicle.available_nonlinear[curve]["curve_angle"], dtype=float)
        knees = angles[angles > 0.0]
        zmax = float(np.max(z))
        out["dmf_max_twist"] = math.degrees(zmax)
        if knees.size > 1:  # the last segment is extended with its slope: no knee at its end
            out["dmf_knee"] = math.degrees(float(knees[0]))
            out["dmf_stage"] = float(1 + np.count_nonzero(knees[:-1] < zmax))
        out |= _friction(d, curve, after, "dmf_friction_slipping", "dmf_friction_limit")
    clutch = springs["clutch"]
    if clutch:
        out["clutch_peak_torque"] = float(np.max(np.abs(result.spring_torque(clutch)[after])))
        law = (vehicle.nonlinear or vehicle.available_nonlinear)[clutch]["friction"]
        out["clutch_static_capacity"] = float(max(law["capacity"]) * law["static_ratio"])
        out["clutch_slipping"] = _friction(d, clutch, after, "s", "l")["s"]
    return out


def _friction(d: Any, spring: str, after: np.ndarray, share: str, limit: str
              ) -> dict[str, float]:
    """Share of the samples after the tip-in with the slider slipping, mean kinetic limit."""
    if "friction_state" not in d or spring not in d["friction_spring"].values:
        return {share: math.nan, limit: math.nan}
    state = d["friction_state"].sel(friction_spring=spring).values[after]
    cap = d["friction_capacity"].sel(friction_spring=spring).values[after]
    return {share: float(np.mean(state == 1)), limit: float(np.mean(cap))}


# -- the explanation ----------------------------------------------------------------------------
def _changed(original: Vehicle, variant: Vehicle) -> list[str]:
    """Names of the parameters whose values differ."""
    return sorted(n for n, v in variant.values.items() if original.values.get(n) != v)


def _pct(new: float, old: float) -> float:
    return 100.0 * (new / old - 1.0)


def explain(metrics: dict[str, dict[str, float]], vehicles: dict[str, Vehicle],
            linear: dict[str, str], springs: dict[str, str],
            alone: dict[str, dict[str, float]] | None = None) -> list[str]:
    """Sentences that say where the variants differ and why, each from the numbers.

    Parameters
    ----------
    metrics
        Variant -> :func:`run_metrics` of the non-linear runs (the first is the original), and
        of the linear reference runs under the keys ``linear.values()``.
    vehicles
        Variant -> vehicle (the non-linear ones).
    linear
        Variant -> the name of its linear reference run (may be empty).
    springs
        :func:`springs_of`.
    alone
        Element -> :func:`run_metrics` of the original with that element alone active: which
        element makes the difference to the linear run.
    """
    names = [n for n in vehicles]
    base = names[0]
    m0 = metrics[base]
    lines = []
    for name in names:
        m = metrics[name]
        ref = metrics.get(linear.get(name, ""))
        if ref is None:
            continue
        parts = [f"{name}: first peak-to-peak {m['first_peak_to_peak']:.3f} m/s^2 with the "
                 f"non-linear elements, {ref['first_peak_to_peak']:.3f} m/s^2 linear "
                 f"({_pct(m['first_peak_to_peak'], ref['first_peak_to_peak']):+.1f} %); "
                 f"shuffle {ref['frequency']:.2f} -> {m['frequency']:.2f} Hz"]
        if math.isfinite(m["first_contact_time"]):
            parts.append(f"the backlash of {springs['lash']} closes on the drive flank at "
                         f"{m['first_contact_time']:.3f} s with {m['impacts']:.0f} impact(s) in "
                         f"{1000 * CLUNK_WINDOW:.0f} ms")
        if math.isfinite(m["clunk_jerk"]) and math.isfinite(ref["clunk_jerk"]):
            rise = _pct(abs(m["clunk_jerk"]), abs(ref["clunk_jerk"]))
            parts.append(f"clunk jerk {m['clunk_jerk']:.1f} m/s^3, {rise:+.1f} % against "
                         f"the same torque reversal without backlash ({ref['clunk_jerk']:.1f} "
                         "m/s^3)"
                         + (": the impacts barely reach the body acceleration"
                            if abs(rise) < 5.0 else ""))
        curve = springs["curve"]
        if curve and math.isfinite(ref["dmf_max_twist"]) and ref["dmf_stage"] != m["dmf_stage"]:
            parts.append(f"the linear run twists {curve} to {ref['dmf_max_twist']:.1f} deg "
                         f"(beyond the knee at {m['dmf_knee']:.0f} deg: stage "
                         f"{ref['dmf_stage']:.0f} had the curve been active), with the elements "
                         f"{m['dmf_max_twist']:.1f} deg (stage {m['dmf_stage']:.0f})")
        lines.append("; ".join(parts) + ".")
        if name == base and alone and ref is not None:
            lines.append(f"{base}, one element at a time (same torque): " + ", ".join(
                f"{e} alone {_pct(v['first_peak_to_peak'], ref['first_peak_to_peak']):+.1f} % "
                f"first peak-to-peak, {v['frequency']:.2f} Hz" for e, v in alone.items())
                + f" (linear {ref['frequency']:.2f} Hz).")
    for name in names[1:]:
        m = metrics[name]
        changed = _changed(vehicles[base], vehicles[name])
        diff = _pct(m["first_peak_to_peak"], m0["first_peak_to_peak"])
        same = abs(diff) < 100 * SAME
        head = (f"{name} against {base} (changes {', '.join(changed) or 'nothing'}): first "
                f"peak-to-peak {diff:+.1f} %" + (" (no amplitude difference: below "
                                                  f"{100 * SAME:.0f} %)" if same else ""))
        why = [f"shuffle frequency {m0['frequency']:.2f} -> {m['frequency']:.2f} Hz "
               f"({_pct(m['frequency'], m0['frequency']):+.1f} %), decay ratio "
               f"{m0['decay_ratio']:.3f} -> {m['decay_ratio']:.3f}"]
        curve = springs["curve"]
        if curve:
            stage0, stage = m0["dmf_stage"], m["dmf_stage"]
            touched = any(c == curve or c.startswith(f"{curve}.") for c in changed)
            where = (f"{curve} reaches stage {stage:.0f} (largest twist {m['dmf_max_twist']:.1f}"
                     f" deg, first knee {m['dmf_knee']:.0f} deg; {base}: stage {stage0:.0f}, "
                     f"{m0['dmf_max_twist']:.1f} deg)")
            if touched and stage == 1 and stage0 == 1:
                why.append(where + ": the tip-in stays on the first stage, so the scaled curve "
                           "acts as the linear stiffness and its stages do not shape the peak")
            elif stage > stage0:
                why.append(where + ": the stiffer stage limits the twist of the first peak")
            elif touched:
                why.append(where)
            elif not touched:
                why.append(f"{curve} is not modified and stays on stage {stage:.0f}")
            s0, s1 = m0["dmf_friction_slipping"], m["dmf_friction_slipping"]
            if math.isfinite(s1):
                why.append(f"the arc-spring friction slips {100 * s1:.0f} % of the time after "
                           f"the tip-in ({base}: {100 * s0:.0f} %) at a limit of "
                           f"{m['dmf_friction_limit']:.1f} N*m")
        clutch = springs["clutch"]
        if clutch and math.isfinite(m["clutch_peak_torque"]):
            locked = m["clutch_slipping"] == 0.0
            why.append(f"the clutch {clutch} " + (
                f"stays locked (peak {m['clutch_peak_torque']:.0f} N*m below its static "
                f"capacity {m['clutch_static_capacity']:.0f} N*m), so it does not shape the "
                "tip-in" if locked else
                f"slips {100 * m['clutch_slipping']:.0f} % of the time (peak "
                f"{m['clutch_peak_torque']:.0f} N*m, capacity "
                f"{m['clutch_static_capacity']:.0f} N*m): it limits the transmitted torque"))
        nonlinear_changed = [c for c in changed
                             if c.split(".")[0] in vehicles[name].nonlinear]
        if not nonlinear_changed:
            why.append("the modification changes only springs without non-linear laws "
                       f"({', '.join(changed)}): the laws are the original's, the difference "
                       "comes from the changed linear stiffnesses")
        lines.append(head + ": " + "; ".join(why) + ".")
    return lines

