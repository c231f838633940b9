"""Report section "Forced response": how large the oscillation is at every engine speed.

Order cuts of the sideshaft and DMF spring torques in the use cases' gears for every variant
(simplified chain with the vehicle file's dampers, 100 N*m per order on the engine node), the
palliation measures ranked by the exact change of an amplitude target beside their
frequency-based rank, and the comparison of the linearised full model's forced response with
the time simulation of §4.5 (when it ran).
"""

from __future__ import annotations

import pandas as pd

from drivetrain.report.context import StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem

__all__ = ["ForcedResponseSection"]

EXCITATION = "100 N*m"
DAMPING = "elements"


def _shafts(context: StudyContext) -> list[str]:
    """The sideshaft (a spring on a rim) and the DMF spring (largest phi of the cyclic
    irregularity use case, or the second spring)."""
    car = context.vehicle
    wheels = set(car.wheel_nodes)
    springs = list(car.topology.springs)
    side = next((n for n, (a, b) in car.topology.springs.items() if a in wheels or b in wheels),
                springs[-1])
    dmf = next((n for n in springs if "dmf" in (car.info[n].group + car.info[n].title).lower()),
               springs[min(1, len(springs) - 1)])
    return [side, dmf]


_MEASURE_COLUMNS = {
    "label": "measure", "expression": "expression", "kind": "kind",
    "frequency_rank": "rank by frequency", "frequency_score": "frequency score",
    "amplitude": "amplitude [N*m]", "change": "change [%]",
    "predicted_change": "first-order change [%]", "stored_as": "stored as",
}
"""Columns of the amplitude ranking -> the report's words and units (changes in percent)."""


def _measure_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """The amplitude ranking with the report's columns: changes in percent, ranks as integers,
    readable headers (:data:`_MEASURE_COLUMNS`)."""
    out = frame[[c for c in _MEASURE_COLUMNS if c in frame.columns]].copy()
    for c in ("change", "predicted_change"):
        if c in out:
            out[c] = 100.0 * out[c].astype(float)
    if "frequency_rank" in out:
        out["frequency_rank"] = out["frequency_rank"].astype("Int64")
    return out.rename(columns=_MEASURE_COLUMNS)


class ForcedResponseSection:
    """Forced response: order cuts, amplitude-based measure ranking, §4.5 comparison."""

    key = "forced_response"
    title = "Forced response: torque amplitude over engine speed"

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.plotting.response import measure_bars, strongest_measures, variant_cuts
        from drivetrain.response import forced_response
        from drivetrain.response.sensitivity import AmplitudeTarget, rank_by_amplitude

        car = context.vehicle
        gears = sorted({c.gear for c in context.resolved})
        shafts = _shafts(context)
        orders = sorted({car.engine.firing_order, *car.engine.extra_orders})
        results = {name: forced_response(v, gears, orders=orders, excitation=EXCITATION,
                                         damping=DAMPING)
                   for name, v in context.variants.items()}
        figures = [FigureItem("forced-response-cuts",
                              variant_cuts(results, shafts, gears),
                              "Order cuts of the shaft torques",
                              f"Torque amplitude of {', '.join(shafts)} per engine order over "
                              f"engine speed ({EXCITATION} per order on the engine node, the "
                              "vehicle file's dampers, simplified chain). Colour, width and "
                              "markers: the variant (the original widest and drawn first, so a "
                              "variant that coincides with it shows as markers on its line); "
                              "line style: the order; dotted verticals: Campbell crossings of "
                              "the original's modes; each panel shows four decades below its "
                              "largest amplitude.")]
        peak_rows = []
        for name, res in results.items():
            for p in res.peaks(shafts):
                peak_rows.append({"variant": name, **p})
        tables = [TableItem("forced_response_peaks", pd.DataFrame(peak_rows),
                            "Resonance peaks of the shaft torques",
                            "Engine speed [rpm], excitation frequency [Hz] and torque amplitude "
                            "[N*m] of every local maximum, with the label of the nearest mode.")]
        notes: list[str] = []
        paragraphs = [
            "The steady response to each engine order solves (C - Omega^2 M + i Omega D) q = "
            "k_e F with Omega = k 2 pi n / 60 on the simplified chain; the grid is refined at "
            "every peak (golden-section search), so no resonance is under-sampled."]
        case = next((c for c in context.resolved if c.objective == "lower"), None)
        ranking = context.shared.get("ranking")
        if case is not None and case.gear in gears:
            order = min(orders)
            lo = max(car.engine.idle_rpm, 900.0)
            target = AmplitudeTarget(shafts[0], order, case.gear, (lo, max(lo, 1500.0)),
                                     damping=DAMPING, excitation=EXCITATION, points=31)
            amp_rank = rank_by_amplitude(car, target, ranking=ranking)
            full = _measure_frame(amp_rank.table().reset_index(drop=True))
            down, up = strongest_measures(full["change [%]"].to_numpy() / 100.0)
            shown = full.iloc[down + up].reset_index(drop=True)
            n_all = len(full)
            tables.append(TableItem(
                "forced_response_measures", shown,
                f"Measures ranked by the amplitude target: {amp_rank.dataset.attrs['target']}",
                f"The {len(down)} largest reductions and {len(up)} largest increases of the "
                f"{n_all} measures (all in forced_response_measures.csv). Amplitude: the band "
                f"maximum of the {target.element} torque under {EXCITATION} per order; change: "
                "exact relative change of that maximum; first-order change: predicted from the "
                "exact amplitude sensitivities; rank by frequency: the measure's rank in the "
                "frequency-based ranking of §4.4.", full=full))
            figures.append(FigureItem(
                "forced-response-measures",
                measure_bars(amp_rank, note=f"{n_all} measures in all: "
                             "forced_response_measures.csv"),
                "Measures by amplitude change",
                f"Exact change of the band maximum of the {target.element} torque (order "
                f"{order:g}, {target.rpm[0]:.0f}-{target.rpm[1]:.0f} rpm, "
                f"{context.gear_name(case.gear)}) by the {len(down)} strongest reductions and "
                f"{len(up)} strongest increases, beside the first-order prediction; each panel "
                "has its own scale."))
            best = full.iloc[0]
            notes.append(f"forced response: best measure for {target.element} "
                         f"(order {order:g}, {target.rpm[0]:.0f}-{target.rpm[1]:.0f} rpm, "
                         f"{context.gear_name(case.gear)}): {best['expression']} "
                         f"{best['change [%]']:+.0f} % (frequency rank "
                         f"{int(best['rank by frequency'])})")
        comparison = self._time_comparison(context)
        if comparison is not None:
            tables.append(TableItem("forced_response_vs_time", comparison.table(),
                                    "Forced response of the linearised full model beside the "
                                    "time simulation (§4.5)",
                                    "Torque amplitude of the firing order from the linearised "
                                    "model beside the time simulation's, every variant.",
                                    paper="§4.5, Figure 14"))
            for line in comparison.summary()[1:]:
                notes.append(f"forced response vs time simulation, {line}")
            paragraphs.append(
                "The linearised full model (tires and vehicle free, steady state under the "
                "cycle-mean engine torque) driven by the engine's firing order alone predicts "
                "the time simulation's amplitude; the superposition of all orders gives the "
                "peak-to-peak. mod1 lowers the use case's mode further below the excitation "
                "(ratio r = f_exc / f_mode rises), where the response is mass-controlled: the "
                "single-mode amplification 1/|1 - r^2 + 2 i zeta r| falls, and the softer DMF "
                "spring carries less of the remaining twist.")
        return SectionResult(self.key, self.title, paragraphs, tables, figures, notes)

    @staticmethod
    def _time_comparison(context: StudyContext):
        time = context.shared.get("verification_cyclic_irregularity")
        engine = context.shared.get("engine")
        if time is None or engine is None:
            return None
        from drivetrain.response.verification import compare_with_time_simulation

        d = time.dataset
        shaft = time.shaft
        amps = {str(v): float(d["amplitude"].sel(variant=v, spring=shaft))
                for v in d["variant"].values}
        case = next((c for c in context.resolved if c.objective == "lower"),
                    context.resolved[-1])
        return compare_with_time_simulation(
            context.vehicle, engine, variants=context.variants, gear=int(d.attrs["gear"]),
            engine_speed_rpm=float(d.attrs["engine_speed_rpm"]), pedal=float(d.attrs["pedal"]),
            shaft=shaft, mode=case.mode_number, time_amplitudes=amps)
