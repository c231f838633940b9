"""The study's measurement section (``drivetrain study --measurement FILE``): measured against
predicted, identified against model modes, the updated parameters and what they change in the
method's conclusions.

Steps, on a measured tip-in in ``config.measurement_gear``:

1. Model updating in the time domain (:func:`drivetrain.sensitivity.updating.update_model`):
   the chosen factors (default: the stiffness whose exact energy fraction ``phi`` in the
   shuffle of that gear is largest, springs of equal ``phi`` tied, e.g. ``c7+c8``), with 95 %
   intervals and the identifiability warnings.
2. Measured against predicted: RMS residual and the shuffle metrics
   (:func:`drivetrain.analysis.shuffle.shuffle_metrics`: frequency, first peak-to-peak, decay)
   of the measurement, the prior and the updated model, on the measured time base.
3. Identified against model modes: the matrix pencil (:func:`drivetrain.analysis.
   identification.identify_modes`) on the measurement from 0.05 s to 0.7 s after its tip-in,
   beside the damped modes of the linearised prior and updated model at the middle of that
   record (:func:`drivetrain.simulation.linearise.linearise`).
4. What changes: the use cases' eigenfrequencies of the simplified chain (§4.1) and their three
   strongest levers (§4.3), for the prior and the updated vehicle, every variant.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from drivetrain.errors import ParameterError
from drivetrain.report.context import StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem

__all__ = ["MeasurementSection", "default_parameters"]

RECORD = (0.05, 0.7)
"""Identification record after the measured tip-in [s]: past the ramp, before the damping has
grown much (a longer record of a tip-in splits the shuffle, see docs/validation.md)."""


def default_parameters(vehicle: Any, gear: int) -> list[str]:
    """The stiffness of the largest energy fraction ``phi`` in the first elastic mode of
    ``gear`` (springs of the same ``phi`` to 1e-9 tied: ``["c7+c8"]``)."""
    from drivetrain.modal import modal_analysis

    modes = modal_analysis(vehicle, gear)
    phi = modes.phi[:, 0]
    names = list(modes.network.spring_names)
    best = float(np.max(phi))
    tied = [n for n, v in zip(names, phi, strict=True) if abs(v - best) <= 1e-9 * best
            and n in vehicle.info]
    return ["+".join(tied)]


def _metrics(t: np.ndarray, y: np.ndarray, t_event: float) -> dict[str, float]:
    from drivetrain.analysis.shuffle import shuffle_metrics

    try:
        m = shuffle_metrics(t, y, t_event)
    except ParameterError:
        return {"frequency": math.nan, "peak_to_peak": math.nan, "damping_ratio": math.nan}
    return {"frequency": float(m.frequency), "peak_to_peak": float(m.peak_to_peak),
            "damping_ratio": float(m.damping_ratio)}


class MeasurementSection:
    """Measured against predicted, identified against model modes, the updated parameters."""

    key = "measurement"
    title = "Measurement: model updating and what it changes"

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.io.measurements import load_measurement
        from drivetrain.sensitivity.updating import update_model

        config = context.config
        car = context.vehicle
        if config.measurement is None:
            raise ParameterError("the measurement section needs a measurement",
                                 key="measurement")
        channels = load_measurement(config.measurement)
        name = config.measurement_channel or next(iter(channels))
        if name not in channels:
            raise ParameterError(f"no channel '{name}'; channels are {', '.join(channels)}",
                                 source=config.measurement, key="channel", value=name)
        gear = config.measurement_gear
        car.check_gear(gear)
        parameters = list(config.measurement_parameters) or default_parameters(car, gear)
        fit = update_model(car, channels[name], parameters, gear=gear,
                           variable=config.measurement_variable)
        context.shared["measurement_update"] = fit
        updated = fit.apply(car)
        d = fit.dataset
        unit = str(d.attrs["unit"])
        t = d["time"].values
        t_event = float(d.attrs["t_tip_s"]) - float(d.attrs["shift_s"])  # measured time
        tables = [self._signals(fit, t, t_event, unit), self._factors(fit)]
        modes = self._modes(fit, channels[name], t_event, car, updated, gear)
        if modes is not None:
            tables.append(modes)
        tables += self._conclusions(context, updated)
        figure = fit.plot()
        paragraphs = [
            f"The tip-in in {context.gear_name(gear)} of '{name}' "
            f"({d.attrs['measurement']}) fitted in the time domain: factors of "
            f"{', '.join(fit.factors)} and the time shift by least squares against the "
            "compiled non-linear simulation, 95 % intervals from the Jacobian at the optimum "
            "scaled by the residual variance.",
            f"RMS residual {float(d.attrs['prior_rms']):.4g} {unit} with the prior, "
            f"{fit.residual:.4g} {unit} updated; the factors: "
            + ", ".join(f"{p} x{f:.4f} ({lo:.4f}..{hi:.4f})" for (p, f), (lo, hi) in
                        zip(fit.factors.items(), fit.intervals.values(), strict=True)) + "."]
        notes = [f"measurement: {p} x{f:.4f} (95 % {lo:.4f}..{hi:.4f})"
                 for (p, f), (lo, hi) in zip(fit.factors.items(), fit.intervals.values(),
                                             strict=True)]
        notes += [f"measurement: {w}" for w in fit.warnings]
        return SectionResult(
            self.key, self.title, paragraphs=paragraphs, tables=tables,
            figures=[FigureItem("measurement-fit", figure, "Measured, prior and updated model",
                                f"'{name}' against the simulated {d.attrs['variable']} of the "
                                "prior (dashed) and of the updated vehicle, on the measured "
                                "time base.")],
            notes=notes)

    @staticmethod
    def _signals(fit: Any, t: np.ndarray, t_event: float, unit: str) -> TableItem:
        d = fit.dataset
        rows = []
        got = {k: _metrics(t, d[k].values, t_event) for k in ("measured", "prior", "fitted")}
        for key, label, u in (("frequency", "shuffle frequency", "Hz"),
                              ("peak_to_peak", "first peak-to-peak", unit),
                              ("damping_ratio", "damping ratio (decay)", "1")):
            rows.append({"metric": label, "unit": u, "measured": got["measured"][key],
                         "prior": got["prior"][key], "updated": got["fitted"][key]})
        rows.append({"metric": "RMS residual", "unit": unit, "measured": math.nan,
                     "prior": float(d.attrs["prior_rms"]), "updated": fit.residual})
        return TableItem("measurement_signals", pd.DataFrame(rows),
                         "Measured against predicted",
                         "Shuffle metrics of the measured signal, the prior and the updated "
                         "model over the fit window; RMS residual against the measurement.")

    @staticmethod
    def _factors(fit: Any) -> TableItem:
        rows = []
        for (p, f), (lo, hi) in zip(fit.factors.items(), fit.intervals.values(), strict=True):
            row: dict[str, Any] = {"parameter": p, "factor": f, "ci low": lo, "ci high": hi}
            row |= {f"correlation {q}": r for q, r in fit.correlations[p].items()}
            rows.append(row)
        return TableItem("measurement_parameters", pd.DataFrame(rows), "Updated parameters",
                         "Fitted factors (new / prior) with their 95 % intervals and the "
                         "correlations between the estimates.")

    @staticmethod
    def _modes(fit: Any, channel: Any, t_event: float, car: Any, updated: Any, gear: int
               ) -> TableItem | None:
        from drivetrain.analysis.identification import identify_modes
        from drivetrain.sensitivity.updating import _linearised
        from drivetrain.simulation import CompiledSolver, TipIn, simulate

        start, end = t_event + RECORD[0], t_event + RECORD[1]
        if end > channel.time[-1]:
            return None
        ch = channel.to(str(fit.dataset.attrs["unit"]))
        try:
            ident = identify_modes(ch.time, ch.values, start=start, end=end, band=(1.0, 20.0),
                                   bootstrap=50, seed=0)
        except (ParameterError, ValueError):
            return None
        t_tip = float(fit.dataset.attrs["t_tip_s"])
        middle = t_tip + 0.5 * (RECORD[0] + RECORD[1])
        rows = []
        for label, vehicle in (("prior", car), ("updated", updated)):
            run = simulate(vehicle, TipIn(gear=gear, vehicle_speed=5.0,
                                          duration=t_tip + RECORD[1] + 0.1),
                           CompiledSolver(rtol=1e-8))
            lin = _linearised(run, middle)
            for i, f in enumerate(lin.frequencies_hz):
                if 1.0 <= f <= 20.0:
                    rows.append({"source": f"{label} model (linearised)", "mode": lin.labels[i],
                                 "frequency [Hz]": float(f),
                                 "damping ratio": float(lin.damping_ratios[i]),
                                 "ci low [Hz]": math.nan, "ci high [Hz]": math.nan})
        ci = ident.dataset["frequency_ci"].values
        for i, f in enumerate(ident.frequencies_hz):
            rows.append({"source": "identified", "mode": f"mode {i + 1}",
                         "frequency [Hz]": float(f),
                         "damping ratio": float(ident.damping_ratios[i]),
                         "ci low [Hz]": float(ci[i, 0]), "ci high [Hz]": float(ci[i, 1])})
        return TableItem("measurement_modes", pd.DataFrame(rows),
                         "Identified against model modes",
                         f"Matrix pencil on the measurement {RECORD[0]:g}..{RECORD[1]:g} s after "
                         "its tip-in (1-20 Hz, 95 % bootstrap intervals) beside the damped modes "
                         "of the linearised prior and updated model in the middle of that "
                         "record.")

    @staticmethod
    def _conclusions(context: StudyContext, updated: Any) -> list[TableItem]:
        from drivetrain.methodology.sensitivities import use_case_sensitivities
        from drivetrain.methodology.variants import variants as make_variants
        from drivetrain.modal import modal_analysis

        cases = list(context.use_cases.values())
        after = make_variants(updated, context.config.modifications)
        rows = []
        for variant in context.variants:
            if variant not in after:
                continue
            for case in context.resolved:
                f0 = float(context.modal(variant, case.gear).frequencies_hz[case.index])
                f1 = float(modal_analysis(after[variant], case.gear).frequencies_hz[case.index])
                rows.append({"variant": variant, "use case": case.name,
                             "prior [Hz]": f0, "updated [Hz]": f1,
                             "change [%]": 100.0 * (f1 / f0 - 1.0)})
        levers = []
        before_sens = use_case_sensitivities(context.vehicle, cases)
        after_sens = use_case_sensitivities(updated, cases)
        for case in context.resolved:
            top = []
            for sens in (before_sens, after_sens):
                coeff = sens.coefficients(case.name)
                order = sorted(coeff, key=lambda n: -abs(coeff[n]))[:3]
                top.append(", ".join(f"{n} ({coeff[n]:.3f})" for n in order))
            levers.append({"use case": case.name, "prior levers": top[0],
                           "updated levers": top[1],
                           "same order": "yes" if [s.split(" ")[0] for s in top[0].split(", ")]
                           == [s.split(" ")[0] for s in top[1].split(", ")] else "no"})
        return [TableItem("measurement_frequencies", pd.DataFrame(rows),
                          "Use-case frequencies, prior and updated",
                          "Eigenfrequency of each use case's mode on the simplified chain "
                          "(§4.1), every variant, with the prior and with the updated values."),
                TableItem("measurement_levers", pd.DataFrame(levers),
                          "Strongest levers, prior and updated",
                          "The three largest sensitivity coefficients (phi, kappa; §4.3) of each "
                          "use case before and after the update: does the ranking that "
                          "chooses the measures change?")]
