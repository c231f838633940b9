"""Simulation against measurement (paper Figure 5): units, time alignment, overlay, error figures.

Steps, in this order:

1. Units. The measured channel is converted with pint to the unit of the simulated variable
   (its ``units`` attribute, SI); a channel of another dimension is refused
   (:meth:`drivetrain.io.measurements.Channel.to`; a channel without a unit is taken as SI and
   the notes say so).
2. Optional low-pass (``lowpass_hz``): the same zero-phase Butterworth filter on both signals
   (:func:`drivetrain.analysis.filtering.lowpass`, order 4 applied forward and backward); the
   offset, the figures and the stored signals are then those of the filtered signals.
3. Time offset. The shift that aligns the measurement, added to its time, is estimated by
   normalised cross-correlation with sub-sample parabolic refinement
   (:func:`drivetrain.analysis.alignment.estimate_shift`) and always reported; it is applied
   when ``align`` (the default) unless ``shift`` is given, which overrides it.
4. The shifted measurement is interpolated linearly onto the simulation's time samples inside the
   common span, and the figures below are computed.

Error figures (unit: that of the simulated variable):

``rms_error``, ``max_error``
    ``sqrt(mean((sim - meas)^2))`` and ``max |sim - meas|`` over the common span;
``frequency_sim``, ``frequency_meas``, ``frequency_error``
    Shuffle frequency of both (:func:`drivetrain.analysis.shuffle.shuffle_metrics`, both from the
    simulation's tip-in time) and the relative difference ``f_sim / f_meas - 1``;
``amplitude_sim``, ``amplitude_meas``, ``amplitude_error``
    First peak-to-peak amplitude of the shuffle oscillation and ``pp_sim / pp_meas - 1``;
``damping_sim``, ``damping_meas``, ``damping_error``
    The decay: damping ratio ``zeta = delta / sqrt(4 pi^2 + delta^2)`` from the logarithmic
    decrement ``delta`` of the first two maxima, and ``zeta_sim / zeta_meas - 1``.

Warnings (:class:`ComparisonWarning`, also kept in :attr:`MeasurementComparison.warnings`): an
offset larger than one shuffle period (the match may be a neighbouring cycle or another event), an
offset seen by the cross-correlation but not applied (more than 5 % of a period off), a weak
correlation (below 0.5) at the best alignment, and a measurement sampled more coarsely than a
quarter of the shuffle period (often a time column in ms without a unit, read as seconds).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.io.measurements import Channel
from drivetrain.results import DatasetResult

__all__ = ["ComparisonWarning", "MeasurementComparison", "compare_to_measurement"]

_METRICS = (  # (key, label, metric of ShuffleMetrics, unit or None for the signal's unit)
    ("frequency", "shuffle frequency", "frequency", "Hz"),
    ("amplitude", "first peak-to-peak", "peak_to_peak", None),
    ("damping", "damping ratio (decay)", "damping_ratio", "1"),
)
MISALIGNED_FRACTION = 0.05
"""An unapplied offset beyond this fraction of a shuffle period is warned about (18 degrees)."""
WEAK_CORRELATION = 0.5


class ComparisonWarning(UserWarning):
    """The comparison ran but its figures may not mean what they seem (see the message)."""


class MeasurementComparison(DatasetResult):
    """Simulated and measured signal on the simulation time, the offset used, the units and the
    figures in ``attrs`` (see the module docstring)."""

    @property
    def figures(self) -> dict[str, float]:
        """The error figures and metrics of both signals (module docstring)."""
        keys = ["rms_error", "max_error"] + [f"{k}_{s}" for k, *_ in _METRICS
                                             for s in ("sim", "meas", "error")]
        return {k: float(self.dataset.attrs[k]) for k in keys if k in self.dataset.attrs}

    @property
    def shift(self) -> float:
        """The shift added to the measured time [s]."""
        return float(self.dataset.attrs["shift_s"])

    @property
    def warnings(self) -> list[str]:
        text = str(self.dataset.attrs.get("warnings", ""))
        return [line for line in text.split("\n") if line]

    @property
    def notes(self) -> list[str]:
        text = str(self.dataset.attrs.get("notes", ""))
        return [line for line in text.split("\n") if line]

    def to_dict(self) -> dict[str, Any]:
        """Offset, units, figures, notes and warnings (JSON-ready)."""
        a = self.dataset.attrs
        keys = ("variable", "unit", "measured_channel", "measured_unit", "measurement",
                "shift_s", "shift_source", "shift_estimated_s", "correlation", "lowpass_hz",
                "lowpass_order")
        out: dict[str, Any] = {k: a[k] for k in keys if k in a}
        for k, v in out.items():
            if isinstance(v, np.generic):
                out[k] = v.item()
        return out | self.figures | {"notes": self.notes, "warnings": self.warnings}

    def table(self) -> Any:
        """The metrics of both signals and their difference as a :class:`pandas.DataFrame`
        (index: metric; columns simulated, measured, difference (relative), unit)."""
        import pandas as pd

        a = self.dataset.attrs
        rows = []
        for key, label, _attr, unit in _METRICS:
            if f"{key}_sim" not in a:
                continue
            rows.append({"metric": label, "simulated": float(a[f"{key}_sim"]),
                         "measured": float(a[f"{key}_meas"]),
                         "difference": float(a[f"{key}_error"]),
                         "unit": a.get("unit", "") if unit is None else unit})
        for key, label in (("rms_error", "RMS error"), ("max_error", "max error")):
            rows.append({"metric": label, "simulated": math.nan, "measured": math.nan,
                         "difference": float(a[key]), "unit": a.get("unit", "")})
        return pd.DataFrame(rows).set_index("metric")

    def summary(self) -> list[str]:
        a = self.dataset.attrs
        unit = a.get("unit", "")
        stated = a.get("measured_unit", "") or "none"
        lines = [f"{a.get('variable', '')} [{unit or '-'}] against '{a.get('measured_channel')}'"
                 f" of {a.get('measurement')} (unit in the file: {stated})"]
        lines.append(_offset_line(a))
        if "lowpass_hz" in a:
            lines.append(f"low-pass {float(a['lowpass_hz']):.6g} Hz on both (Butterworth order "
                         f"{a.get('lowpass_order')}, forward and backward: zero phase)")
        for key, label, _attr, m_unit in _METRICS:
            if f"{key}_sim" in a:
                u = unit if m_unit is None else m_unit
                u = "" if u == "1" else f" {u}"
                lines.append(f"{label}: simulated {float(a[f'{key}_sim']):.4g}{u}, measured "
                             f"{float(a[f'{key}_meas']):.4g}{u}, difference "
                             f"{float(a[f'{key}_error']) * 100:+.1f} %")
        if "shuffle_note" in a:
            lines.append(f"shuffle metrics: {a['shuffle_note']}")
        lines.append(f"RMS error {float(a['rms_error']):.4g} {unit}, max error "
                     f"{float(a['max_error']):.4g} {unit}")
        lines += [f"note: {n}" for n in self.notes]
        lines += [f"warning: {w}" for w in self.warnings]
        return lines

    def plot(self, ax: Any = None) -> Any:
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(8, 3.5))
        else:
            fig = ax.figure
        ds = self.dataset
        unit = ds["simulated"].attrs.get("units", "")
        ax.plot(ds["time"], ds["measured"], color="0.3", label="measurement (shifted "
                f"{self.shift:+.4g} s)")
        ax.plot(ds["time"], ds["simulated"], color="C0", label="simulation")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{ds.attrs.get('variable', '')} [{unit}]")
        f = self.figures
        ax.set_title(f"RMS error {f.get('rms_error', math.nan):.3g} {unit}", fontsize="small")
        ax.legend(fontsize="small")
        return fig


def _offset_line(a: Any) -> str:
    shift = float(a["shift_s"])
    source = a.get("shift_source", "")
    line = f"time offset: {shift:+.6g} s added to the measured time ({source})"
    if "shift_estimated_s" in a and source != "cross-correlation":
        line += (f"; cross-correlation estimate {float(a['shift_estimated_s']):+.6g} s "
                 "(not applied)")
    if "correlation" in a:
        line += f"; correlation {float(a['correlation']):.3f}"
    return line


def _simulated(simulation: Any, variable: str) -> tuple[np.ndarray, np.ndarray, str, float]:
    if isinstance(simulation, tuple):
        t, y = (np.asarray(a, dtype=float) for a in simulation)
        return t, y, "", 0.0
    ds = simulation.dataset
    if variable not in ds:
        raise ParameterError(f"the simulation has no variable '{variable}'; variables are "
                             f"{', '.join(map(str, ds.data_vars))}", key="variable",
                             value=variable)
    data = ds[variable]
    if data.dims != ("time",):
        raise ParameterError(f"'{variable}' is not one signal over time (dimensions "
                             f"{', '.join(map(str, data.dims))})", key="variable",
                             value=variable, expected="a variable over 'time' only")
    return (np.asarray(ds["time"].values, dtype=float), np.asarray(data.values, dtype=float),
            str(data.attrs.get("units", "")), float(ds.attrs.get("t_tip_s", 0.0)))


def compare_to_measurement(simulation: Any, measured: Channel | tuple[Any, Any], *,
                           variable: str = "acceleration", t_event: float | None = None,
                           shift: float | None = None, align: bool = True,
                           lowpass_hz: float | None = None, max_shift: float | None = None,
                           **shuffle_kwargs: Any) -> MeasurementComparison:
    """Compare a simulated variable with a measured channel (module docstring).

    Parameters
    ----------
    simulation
        A :class:`~drivetrain.simulation.SimulationResult` or ``(t, values)``.
    measured
        A :class:`~drivetrain.io.measurements.Channel` (converted to the simulated variable's
        unit) or ``(t, values)`` (taken to be in that unit).
    variable
        The variable of the simulation result (1-D over time).
    t_event
        Tip-in time for the shuffle figures (default: the simulation's ``t_tip_s``).
    shift
        Added to the measured time [s]; overrides the estimate.
    align
        Apply the cross-correlation estimate of the shift (when ``shift`` is not given).
    lowpass_hz
        Cutoff [Hz] of the zero-phase low-pass applied to both signals.
    max_shift
        Largest ``|shift|`` [s] the estimate may take.
    **shuffle_kwargs
        Passed to :func:`~drivetrain.analysis.shuffle.shuffle_metrics`.

    Warns
    -----
    ComparisonWarning
        See the module docstring.
    """
    from drivetrain.analysis.alignment import estimate_shift
    from drivetrain.analysis.filtering import DEFAULT_ORDER, lowpass
    from drivetrain.analysis.shuffle import shuffle_metrics

    t_sim, y_sim, unit, event = _simulated(simulation, variable)
    t_event = event if t_event is None else float(t_event)
    if isinstance(measured, Channel):
        stated = measured.unit
        ch = measured.to(unit) if unit else measured
        notes = list(ch.notes)
        if not unit and stated:
            notes.append(f"the simulation states no unit: '{ch.name}' compared in {stated}")
    else:
        tm, ym = (np.asarray(a, dtype=float) for a in measured)
        stated = unit
        ch = Channel("measured", tm, ym, unit, "<array>")
        notes = []
    attrs: dict[str, Any] = {"variable": variable, "unit": unit, "measured_channel": ch.name,
                             "measured_unit": stated, "measurement": ch.source}
    if lowpass_hz is not None:
        y_sim = lowpass(t_sim, y_sim, lowpass_hz, name="simulation")
        ch = Channel(ch.name, ch.time, lowpass(ch.time, ch.values, lowpass_hz,
                                               name=f"measurement '{ch.name}'"),
                     ch.unit, ch.source, ch.notes)
        attrs |= {"lowpass_hz": float(lowpass_hz), "lowpass_order": DEFAULT_ORDER}
    estimate = None
    try:
        estimate = estimate_shift(t_sim, y_sim, ch.time, ch.values, max_shift=max_shift)
        attrs |= {"shift_estimated_s": estimate.shift, "correlation": estimate.correlation}
    except ParameterError as exc:
        if shift is None and align:
            raise
        notes.append(f"no offset estimate: {exc.reason}")
    if shift is not None:
        used, source = float(shift), "given"
    elif align and estimate is not None:
        used, source = estimate.shift, "cross-correlation"
    else:
        used, source = 0.0, "none: alignment off"
    attrs |= {"shift_s": used, "shift_source": source}
    ch = ch.shifted(used)
    y_meas = ch.resample(t_sim)
    inside = np.isfinite(y_meas)
    if np.count_nonzero(inside) < 8:
        raise ParameterError(
            f"the measurement ({ch.time[0]:.6g}..{ch.time[-1]:.6g} s after the shift "
            f"{used:+.6g} s) and the simulation ({t_sim[0]:.6g}..{t_sim[-1]:.6g} s) share fewer "
            f"than 8 samples in time{_time_unit_hint(ch)}",
            source=None if ch.source == "<array>" else ch.source, key="measured")
    err = y_sim[inside] - y_meas[inside]
    attrs |= {"rms_error": float(np.sqrt(np.mean(err**2))),
              "max_error": float(np.max(np.abs(err)))}
    period = math.nan
    try:
        ms = shuffle_metrics(t_sim, y_sim, t_event, **shuffle_kwargs)
        period = 1.0 / ms.frequency
        mm = shuffle_metrics(t_sim[inside], y_meas[inside], t_event, **shuffle_kwargs)
        for key, _label, name, _unit in _METRICS:
            vs, vm = float(getattr(ms, name)), float(getattr(mm, name))
            attrs |= {f"{key}_sim": vs, f"{key}_meas": vm, f"{key}_error": vs / vm - 1.0}
    except ParameterError as exc:
        attrs["shuffle_note"] = str(exc)
    found = _warnings(used, estimate, period, ch)
    for message in found:
        warnings.warn(message, ComparisonWarning, stacklevel=2)
    attrs |= {"notes": "\n".join(notes), "warnings": "\n".join(found)}
    ds = xr.Dataset(
        {"simulated": ("time", y_sim, {"units": unit}),
         "measured": ("time", y_meas, {"units": unit}),
         "error": ("time", y_sim - y_meas, {"units": unit})},
        coords={"time": ("time", t_sim, {"units": "s"})}, attrs=attrs)
    return MeasurementComparison(ds)


def _time_unit_hint(ch: Channel) -> str:
    if any(n.endswith("taken as s (SI)") for n in ch.notes):
        return ("; its time column states no unit and was read in seconds (if it is in ms, "
                "name it 'time [ms]')")
    return ""


def _warnings(used: float, estimate: Any, period: float, ch: Channel) -> list[str]:
    found = []
    hint = _time_unit_hint(ch)
    step = float(np.median(np.diff(ch.time)))
    if math.isfinite(period) and step > 0.25 * period:
        found.append(f"the measurement is sampled every {step:.4g} s, more than a quarter of "
                     f"the shuffle period ({period:.4g} s): it cannot resolve the oscillation"
                     f"{hint}")
    if math.isfinite(period) and abs(used) > period:
        found.append(f"the time offset {used:+.4g} s exceeds one shuffle period "
                     f"({period:.4g} s): check that both show the same event{hint}")
    if estimate is not None:
        off = estimate.shift - used
        if math.isfinite(period) and abs(off) > MISALIGNED_FRACTION * period:
            found.append(f"the cross-correlation puts the measurement {off:+.4g} s from the "
                         f"shift used ({used:+.4g} s), {abs(off) / period:.2f} shuffle periods: "
                         "the figures compare different instants (align, or check --shift)")
        if estimate.correlation < WEAK_CORRELATION:
            found.append(f"the signals correlate weakly ({estimate.correlation:.2f}) at the best "
                         "alignment: they may not show the same manoeuvre")
    return found
