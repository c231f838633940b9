"""Report sections of the simulative verification (paper §4.5): the measures of §4.4 checked
with the detailed models - the thermodynamic engine driving the non-linear drivetrain and vehicle.

The engine is the one named in :attr:`StudyConfig.engine` (default for the paper's vehicle: the
three-cylinder derived from its six-cylinder, as in §4.5; for other vehicles the sections are
skipped unless an engine is named).
"""

from __future__ import annotations

import math

import pandas as pd

from drivetrain.report.context import StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem
from drivetrain.report.paper_values import (
    PAPER_CYCLIC_IRREGULARITY_RPM,
    PAPER_TORQUE_AMPLITUDE_NM,
    PAPER_VEHICLE,
)

__all__ = ["CyclicIrregularitySection", "DrivabilitySection", "ShuffleVerificationSection",
           "study_engine"]


_METRIC_UNITS = {
    "frequency": "frequency [Hz]", "peak_to_peak": "peak_to_peak [m/s^2]",
    "rise_time": "rise_time [s]", "initial_jerk": "initial_jerk [m/s^3]",
    "decay_time": "decay_time [s]", "mean_acceleration": "mean_acceleration [m/s^2]",
}
"""Units of the shuffle metrics (:meth:`ShuffleVerification.metrics`) for the table headers."""


def _percent(metrics: pd.DataFrame) -> pd.DataFrame:
    """The shuffle metrics with the relative peak-to-peak and the damping ratio in percent."""
    out = metrics.copy()
    for name in ("peak_to_peak_relative", "damping_ratio"):
        if name in out:
            out[name] = 100.0 * out[name].astype(float)
    return out.rename(columns={"peak_to_peak_relative": "peak-to-peak / mean rise [%]",
                               "damping_ratio": "damping ratio [%]"})


def study_engine(context: StudyContext):  # -> Engine | None
    """The engine of the verification (loaded once per study), or ``None`` to skip it."""
    if "engine" in context.shared:
        return context.shared["engine"]
    name = context.config.engine
    if name is None and context.vehicle.name == PAPER_VEHICLE:
        name = "three-cylinder"
    engine = None
    if name and context.config.simulate:
        from drivetrain.engine import load_engine

        engine = load_engine(name)
    context.shared["engine"] = engine
    return engine


def _skipped(key: str, title: str) -> SectionResult:
    return SectionResult(key, title, paragraphs=[
        "Skipped: no engine model was named for this vehicle (study option --engine)."])


def _shuffle_case(context: StudyContext):
    return next((c for c in context.resolved if c.objective == "raise"), context.resolved[0])


def _ci_case(context: StudyContext):
    return next((c for c in context.resolved if c.objective == "lower"), context.resolved[-1])


class ShuffleVerificationSection:
    """Tip-in shuffle of the original and the modified drivetrains (Figures 12, 13, 15)."""

    key = "verification_shuffle"
    title = "Verification: shuffle after a tip-in (§4.5, Figures 12, 13, 15)"

    def run(self, context: StudyContext) -> SectionResult:
        engine = study_engine(context)
        if engine is None:
            return _skipped(self.key, self.title)
        from drivetrain.methodology.verification import verify_shuffle
        from drivetrain.plotting.verification import engine_torque_figure, shuffle_figure

        case = _shuffle_case(context)
        result = verify_shuffle(context.vehicle, engine, variants=context.variants,
                                gear=case.gear, engine_speed_rpm=context.config.tip_in_rpm)
        context.shared["verification_shuffle"] = result
        metrics = result.metrics()
        metrics["decay_time"] = 1.0 / (2.0 * math.pi * metrics["frequency"]
                                       * metrics["damping_ratio"])
        d = result.dataset
        paragraphs = [
            f"Engine '{engine.name}' at {d.attrs['engine_speed_rpm']:.0f} rpm in "
            f"{context.gear_name(case.gear)}, pedal from part load to full at 0.5 s; the engine "
            f"runs at the crank speed of the drivetrain (fixed-point coupling, "
            f"{d.attrs['coupling_passes']} passes, last change "
            f"{100 * d.attrs['coupling_residual']:.2f} %). Every variant is driven by the same "
            "cycle-mean engine torque, so the differences are the drivetrain's.",
            "The full model (tires, vehicle mass, damping) rings at a higher shuffle frequency "
            "than the simplified chain of §4.1, whose rims are fixed; the measures keep their "
            "direction. The decay time 1/(2 pi f zeta) is the time in which the oscillation "
            "falls to 1/e: what the driver feels as a quick decline (§3)."]
        return SectionResult(
            self.key, self.title, paragraphs=paragraphs,
            tables=[TableItem("verification_shuffle", _percent(metrics).rename(
                columns=_METRIC_UNITS),
                              "Shuffle metrics of the tip-in",
                              "peak-to-peak of the first oscillation, also in percent of the "
                              "mean acceleration rise; damping ratio from the logarithmic "
                              "decrement; decay time 1/(2 pi f zeta).",
                              paper="§4.5, Figures 13, 15")],
            figures=[FigureItem("verification-torque", engine_torque_figure(result),
                                "Engine torque of the tip-in (Figure 12)",
                                "Crank-angle resolved torque of the thermodynamic engine (grey) "
                                "and the torque that drives every variant."),
                     FigureItem("verification-shuffle", shuffle_figure(result),
                                "Vehicle acceleration after the tip-in (Figures 13, 15)",
                                "Longitudinal acceleration of every variant under the same "
                                "engine torque.")],
            notes=[f"tip-in {row.variant}: shuffle {row.frequency:.2f} Hz, first "
                   f"peak-to-peak {100 * row.peak_to_peak_relative:.0f} % of the mean, decay "
                   f"time {row.decay_time:.2f} s" for row in metrics.itertuples()])


DRIVABILITY_TIP = 0.25
"""Tip-in time [s] of the drivability comparison: the steady start is exact, the engine's
trailing cycle mean needs one working cycle (80 ms at 1500 rpm) before it."""

DRIVABILITY_DURATION = 1.6
"""Simulated time [s]: three shuffle maxima after the tip-in at 2.7-3.3 Hz, the last half a
period before the end (the decay ratio and the decrement; 2.0 s gives the same metrics to
0.1 %)."""

DRIVABILITY_PASSES = 4
"""Cap of the engine-drivetrain coupling passes (the non-linear original converges in 3 to a
crank-speed change of 5e-4)."""

_DRIVABILITY_COLUMNS: dict[str, tuple[str, str, float]] = {
    # metric: (CSV name, page header, scale)
    "frequency": ("frequency_hz", "shuffle frequency [Hz]", 1.0),
    "first_peak_to_peak": ("first_peak_to_peak_m_s2", "first peak-to-peak [m/s^2]", 1.0),
    "decay_ratio": ("decay_ratio", "decay ratio x2/x1", 1.0),
    "equivalent_damping_ratio": ("equivalent_damping_ratio_pct",
                                 "equivalent damping ratio [%]", 100.0),
    "clunk_jerk": ("clunk_jerk_m_s3", "clunk: peak jerk [m/s^3]", 1.0),
    "clunk_torque": ("clunk_torque_nm", "clunk: contact torque [N*m]", 1.0),
    "first_contact_time": ("first_contact_time_s", "first contact, drive flank [s]", 1.0),
    "impacts": ("impacts", "flank impacts in 50 ms", 1.0),
    "dmf_max_twist": ("dmf_max_twist_deg", "DMF largest twist [deg]", 1.0),
    "dmf_stage": ("dmf_stage", "DMF stage reached", 1.0),
    "dmf_friction_slipping": ("dmf_friction_slipping_pct", "DMF friction slipping [% of time]",
                              100.0),
    "clutch_peak_torque": ("clutch_peak_torque_nm", "clutch peak torque [N*m]", 1.0),
}
"""Table columns of the drivability section: metric -> (CSV name with its unit token, the
header shown, the factor to that unit: shares and damping ratios in percent)."""

_DRIVABILITY_COUNTS = ("impacts", "dmf_stage")
"""Metrics that count (shown as integers)."""


def drivability_table(table: pd.DataFrame) -> tuple[pd.DataFrame, dict[str, str]]:
    """``(frame, headers)``: the drivability metrics (:meth:`ShuffleVerification.drivability`)
    with their CSV names, counts as integers, shares and damping ratios in percent, and the
    page header of every column."""
    out = table[["variant", "elements"]].copy()
    headers = {"variant": "variant", "elements": "active elements"}
    for metric, (name, header, scale) in _DRIVABILITY_COLUMNS.items():
        values = table[metric].astype(float) * scale
        out[name] = (values.round().astype("Int64") if metric in _DRIVABILITY_COUNTS
                     else values)
        headers[name] = header
    return out, headers


class DrivabilitySection:
    """The engine-driven tip-in with backlash, DMF curve and friction, clutch and tire
    relaxation: original and modifications against their linear runs (issue 11)."""

    key = "verification_drivability"
    title = "Drivability with non-linear elements"

    def run(self, context: StudyContext) -> SectionResult:
        engine = study_engine(context)
        if engine is None:
            return _skipped(self.key, self.title)
        if not context.vehicle.available_nonlinear:
            return SectionResult(self.key, self.title, paragraphs=[
                "Skipped: the vehicle file describes no non-linear elements."])
        from drivetrain.methodology.verification import verify_shuffle
        from drivetrain.plotting.verification import drivability_figure

        case = _shuffle_case(context)
        result = verify_shuffle(context.vehicle, engine, variants=context.variants,
                                gear=case.gear, engine_speed_rpm=context.config.tip_in_rpm,
                                pedal_from=0.0, t_tip=DRIVABILITY_TIP,
                                duration=DRIVABILITY_DURATION, nonlinear=True,
                                max_passes=DRIVABILITY_PASSES)
        context.shared["verification_drivability"] = result
        d = result.dataset
        table, headers = drivability_table(result.drivability())
        paragraphs = [
            f"Engine '{engine.name}' at {d.attrs['engine_speed_rpm']:.0f} rpm in "
            f"{context.gear_name(case.gear)}, pedal from 0 (overrun: the engine's drag torque, "
            "the road grade solved so that it holds the speed) to full at "
            f"{DRIVABILITY_TIP:g} s, so that the torque of the final drive reverses and its "
            f"backlash is crossed. Active: {d.attrs['nonlinear_elements']}. The engine runs at "
            "the crank speed of the non-linear original (fixed-point coupling, "
            f"{d.attrs['coupling_passes']} passes, last change "
            f"{100 * d.attrs['coupling_residual']:.2f} %); every variant runs under that "
            "torque with the elements and linear (dashed).",
            "First peak-to-peak: the first swing, from the first maximum over one shuffle "
            "period; decay ratio: second over first maximum about the running mean of one "
            "period; clunk: the largest jerk and torque in 50 ms after the backlash closing "
            "(for a linear run, at the same torque reversal); stage: the DMF curve's stage "
            "reached by the largest twist.",
            *result.explanation()]
        return SectionResult(
            self.key, self.title, paragraphs=paragraphs,
            tables=[TableItem("verification_drivability", table,
                              "Drivability metrics of the tip-in from overrun",
                              "Non-linear: the vehicle file's elements active; linear: every "
                              "spring linear, same engine torque. Clunk: the largest jerk and "
                              "contact torque in 50 ms after the backlash closing; impacts: "
                              "contact entries on the drive flank in that window; DMF friction "
                              "slipping: share of the time after the tip-in; empty: the metric "
                              "does not apply to the run.", headers=headers)],
            figures=[FigureItem("verification-drivability", drivability_figure(result),
                                "Tip-in from overrun with the non-linear elements",
                                "Vehicle acceleration and final-drive torque; circles: the "
                                "backlash closed on the drive flank.")],
            notes=[f"drivability {row.variant}: first peak-to-peak "
                   f"{row.first_peak_to_peak_m_s2:.3f} m/s^2, {row.frequency_hz:.2f} Hz"
                   for row in table.itertuples()])


class CyclicIrregularitySection:
    """Torque oscillations at 1000 rpm in 5th gear (Figures 14, 16)."""

    key = "verification_cyclic_irregularity"
    title = "Verification: cyclic irregularity at 1000 rpm (§4.5, Figures 14, 16)"

    def run(self, context: StudyContext) -> SectionResult:
        engine = study_engine(context)
        if engine is None:
            return _skipped(self.key, self.title)
        from drivetrain.methodology.verification import verify_cyclic_irregularity
        from drivetrain.plotting.verification import amplitude_bars, cyclic_irregularity_figure

        case = _ci_case(context)
        result = verify_cyclic_irregularity(context.vehicle, engine, variants=context.variants,
                                            gear=case.gear,
                                            engine_speed_rpm=PAPER_CYCLIC_IRREGULARITY_RPM)
        context.shared["verification_cyclic_irregularity"] = result
        amplitudes = result.amplitudes().reset_index()
        d = result.dataset
        order = engine.cylinders / 2.0
        paragraphs = [
            f"Engine '{engine.name}' at full load and {d.attrs['engine_speed_rpm']:.0f} rpm in "
            f"{context.gear_name(case.gear)}: its firing order {order:g} excites "
            f"{order * d.attrs['engine_speed_rpm'] / 60:.1f} Hz, above the "
            f"{context.modal('original', case.gear).frequencies_hz[case.index]:.1f} Hz mode "
            "of the use case; moving that mode down moves it away from the excitation. The "
            "crank-angle resolved torque of one cycle repeats; amplitudes are half the "
            f"peak-to-peak torque after {d.attrs['settle_s']:g} s of settling.",
            f"Figure 14/16 show the shaft {result.shaft} "
            f"({context.vehicle.info[result.shaft].title}); the table lists every shaft."]
        notes = [f"cyclic irregularity {name}: {result.shaft} amplitude "
                 f"{float(d['amplitude'].sel(variant=name, spring=result.shaft)):.0f} N*m"
                 for name in d["variant"].values]
        return SectionResult(
            self.key, self.title, paragraphs=paragraphs,
            tables=[TableItem("verification_cyclic_irregularity",
                              amplitudes.rename(columns=lambda c: c if c in ("variant", "index")
                                                else f"{c} [N*m]"),
                              "Torque amplitude of every shaft [N*m]",
                              "Half the peak-to-peak torque after settling, every variant.",
                              paper="§4.5, Figures 14, 16")],
            figures=[FigureItem("verification-cyclic-irregularity",
                                cyclic_irregularity_figure(result),
                                f"Torque of {result.shaft} at 1000 rpm (Figures 14, 16)",
                                "The last engine cycles at steady speed, every variant, with its "
                                "amplitude in the legend."),
                     FigureItem("verification-amplitudes", amplitude_bars(result),
                                "Torque amplitude of every shaft",
                                "Half the peak-to-peak torque of each shaft, every variant.")],
            notes=notes)


def paper_amplitude_table(context: StudyContext) -> TableItem | None:
    """The paper's 70 -> 30 N*m (Figure 14) beside ours, if the verification ran."""
    result = context.shared.get("verification_cyclic_irregularity")
    if result is None:
        return None
    rows = []
    for variant, paper in PAPER_TORQUE_AMPLITUDE_NM.items():
        if variant not in result.dataset["variant"].values:
            continue
        ours = float(result.dataset["amplitude"].sel(variant=variant, spring=result.shaft))
        rows.append({"variant": variant, "shaft": result.shaft, "paper_nm": paper,
                     "ours_nm": ours})
    frame = pd.DataFrame(rows)
    if len(frame) == 2:
        for who in ("paper", "ours"):
            amp = frame[f"{who}_nm"]
            frame[f"{who} reduction [%]"] = 100.0 * (1.0 - amp / amp.iloc[0])
    return TableItem("paper_cyclic_irregularity", frame,
                     "Torque oscillation at 1000 rpm (paper: a drivetrain shaft, Figure 14)",
                     "Amplitude: half the peak-to-peak torque; reduction: against the original, "
                     "in percent.", paper="§4.5, Figure 14", digits={"paper_nm": 0})
