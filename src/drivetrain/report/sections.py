"""The sections of the study report, one per step of the method of paper §4.

A section is any object with a ``key``, a ``title`` and ``run(context) -> SectionResult``
(:class:`StudySection`). :func:`default_sections` lists the methodology (§4.1-§4.4); later
sections (e.g. the time simulations of §4.5: tip-in shuffle, cyclic irregularity at 1000 rpm)
are added to that list without touching the others. Sections may share intermediate results
through ``context.shared``.
"""

from __future__ import annotations

from typing import Any, Protocol, cast

import numpy as np
import pandas as pd

from drivetrain.methodology.campbell import campbell, engine_orders, order_name
from drivetrain.methodology.groups import make_groups
from drivetrain.methodology.measures import Measure, MeasureRanking, rank_measures
from drivetrain.methodology.pareto import pareto_front
from drivetrain.methodology.sensitivities import use_case_sensitivities
from drivetrain.methodology.tradeoff import (
    TargetVariation,
    best_tradeoff,
    variation_for_targets,
)
from drivetrain.report.context import StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem
from drivetrain.report.paper_values import (
    PAPER_FREQUENCIES_HZ,
    PAPER_MEASURES,
    PAPER_SENSITIVITY_CLAIMS,
    PAPER_VEHICLE,
)
from drivetrain.sensitivity.prediction import compare_variation

__all__ = [
    "CampbellSection",
    "EigenfrequencySection",
    "HowMuchSection",
    "MeasuresSection",
    "ModificationsSection",
    "PaperComparisonSection",
    "SensitivitySection",
    "StudySection",
    "default_sections",
]

_Pair = tuple[float, float]  # a point of the first two use cases (the axes of the Pareto figure)


class StudySection(Protocol):
    """One part of the report."""

    key: str
    title: str

    def run(self, context: StudyContext) -> SectionResult: ...


def _is_paper(context: StudyContext) -> bool:
    return context.vehicle.name == PAPER_VEHICLE


class EigenfrequencySection:
    """Eigenfrequencies of the simplified chain (paper §4.1, eq. (8)-(13)) in every gear."""

    key = "eigenfrequencies"
    title = "Eigenfrequencies of the simplified drivetrain (§4.1)"

    def run(self, context: StudyContext) -> SectionResult:
        rows, label_rows = [], []
        for variant, car in context.variants.items():
            for gear in range(1, car.n_gears + 1):
                result = context.modal(variant, gear)
                row: dict[str, Any] = {"variant": variant, "gear": car.gear_names[gear - 1]}
                row |= {f"mode {i + 1} [Hz]": f for i, f in enumerate(result.frequencies_hz)}
                rows.append(row)
                if variant == "original":
                    label_rows.append({"gear": car.gear_names[gear - 1]}
                                      | {f"mode {i + 1}": lab
                                         for i, lab in enumerate(result.labels)})
        notes = [case.describe().replace(f"{case.name}: ", f"use case {case.name}: ")
                 for case in context.resolved]
        return SectionResult(
            self.key, self.title,
            paragraphs=["The undamped chain of paper eq. (8)-(10): rims fixed to the inertial "
                        "frame, tires, vehicle mass and damping dropped (§4.1). Modes are named "
                        "after the element groups holding most of their strain energy."],
            tables=[TableItem("frequencies", pd.DataFrame(rows), "Eigenfrequencies [Hz]",
                              "Undamped simplified chain (rims fixed), every variant and "
                              "gear; modes in ascending order."),
                    TableItem("mode_labels", pd.DataFrame(label_rows), "Mode labels",
                              "The element groups that hold most of each mode's strain energy "
                              "(original vehicle).")],
            notes=notes)


class SensitivitySection:
    """Sensitivity coefficients of the use cases: Figures 7-10 and the conflict map (§4.3)."""

    key = "sensitivities"
    title = "Sensitivities of the use cases (§4.2-4.3, Figures 7-10)"

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.plotting.conflict import conflict_map
        from drivetrain.plotting.interactive import (
            conflict_map_interactive,
            sensitivity_bars_interactive,
        )
        from drivetrain.plotting.sensitivity import sensitivity_bars

        sens = use_case_sensitivities(context.vehicle, list(context.use_cases.values()))
        context.shared["sensitivities"] = sens
        d = sens.dataset
        tables = []
        for i, case in enumerate(sens.use_cases):
            frame = pd.DataFrame({
                "element": sens.elements, "kind": d["kind"].values, "title": d["title"].values,
                "coefficient": d["coefficient"].values[i],
                "dlnf_dlnp": d["log_sensitivity"].values[i]})
            tables.append(TableItem(
                f"sensitivities_{case.name}", frame,
                f"Sensitivities of {case.name.replace('_', ' ')} ({context.gear_name(case.gear)},"
                f" mode {case.mode_number}, {case.frequency_hz:.2f} Hz)",
                "coefficient: phi (eq. (20)) of a stiffness, kappa (eq. (21)) of an inertia; "
                "d ln f / d ln p = phi/2 or -kappa/2 (eq. (19)).",
                headers={"coefficient": "coefficient phi or kappa"}))
        interactive = context.config.interactive
        figures = []
        for kind, numbers in (("inertia", "7 and 9"), ("stiffness", "8 and 10")):
            figures.append(FigureItem(
                f"sensitivity-{kind}", sensitivity_bars(sens, kind),
                f"Sensitivity of {'inertias' if kind == 'inertia' else 'stiffnesses'}",
                f"The paper's Figures {numbers} side by side: the coefficient of every "
                f"{kind} for each use case.",
                [sensitivity_bars_interactive(sens, kind)] if interactive else []))
        if len(sens.use_cases) >= 2:
            ranking_groups = make_groups(context.vehicle, sens.elements)
            figures.append(FigureItem(
                "conflict-map", conflict_map(sens, ranking_groups),
                "Conflict map",
                "Each parameter at (gain for the first use case, gain for the second) when "
                "raised; gain = sign(objective) d ln f / d ln p. Points near an axis and far "
                "from the origin are high for one use case and low for the other.",
                [conflict_map_interactive(sens, ranking_groups)] if interactive else []))
        notes = []
        for case in sens.use_cases:
            for kind in ("inertia", "stiffness"):
                top = sorted(sens.coefficients(case.name, kind).items(),
                             key=lambda kv: (-kv[1], kv[0]))[:3]
                notes.append(f"{case.name}, {kind}: " + ", ".join(f"{n} {v:.2f}" for n, v in top))
        return SectionResult(
            self.key, self.title,
            paragraphs=["phi_ki (eq. (20)) is the share of spring k in the strain energy of "
                        "mode i, kappa_li (eq. (21)) the share of inertia l in its kinetic "
                        "energy; eq. (19): a relative change dp/p moves ln f by phi/2 dp/p "
                        "(stiffness) or by -kappa/2 dp/p (inertia)."],
            tables=tables, figures=figures, notes=notes)


class ModificationsSection:
    """The stored modifications: exact re-solve against the first-order estimate (§4.4)."""

    key = "modifications"
    title = "Modifications: exact re-solve and first-order estimate (§4.4)"

    def run(self, context: StudyContext) -> SectionResult:
        rows = []
        vehicle = context.vehicle
        for variant, car in context.variants.items():
            if variant == "original":
                continue
            for case in context.resolved:
                d = compare_variation(vehicle, car, case.gear).dataset
                i = case.index
                exact, original = float(d["exact"][i]), float(d["original"][i])
                row = {
                    "modification": variant, "expression": "; ".join(car.applied),
                    "use_case": case.name, "original_hz": original, "exact_hz": exact,
                    "first_order_hz": float(d["predicted"][i]),
                    "first_order_error_hz": float(d["error"][i]),
                    "objective": case.objective, "achieved": bool(case.wanted(original, exact))}
                if _is_paper(context):
                    row["paper_hz"] = PAPER_FREQUENCIES_HZ.get((variant, case.name), np.nan)
                rows.append(row)
        if not rows:
            return SectionResult(self.key, self.title,
                                 paragraphs=["The vehicle file stores no modifications."])
        frame = pd.DataFrame(rows)
        notes = []
        for variant in frame["modification"].unique():
            part = frame[frame["modification"] == variant]
            moves = ", ".join(f"{r.use_case} {r.original_hz:.2f}->{r.exact_hz:.2f} Hz"
                              for r in part.itertuples())
            ok = "all wanted" if part["achieved"].all() else "NOT all wanted"
            notes.append(f"{variant}: {moves} ({ok})")
        return SectionResult(
            self.key, self.title,
            paragraphs=["Each stored modification (paper eq. (22), (23) for the reference "
                        "vehicle) re-solved exactly and estimated by eq. (19)."],
            tables=[TableItem("modifications", frame, "Modifications",
                              "exact re-solve: the modified chain solved again; eq. (19) "
                              "estimate: the first-order prediction from the original's "
                              "sensitivities.",
                              paper="§4.4 (column paper)" if _is_paper(context) else "",
                              digits={"paper_hz": 0})],
            notes=notes)


LEVER_ROWS = 6
"""Levers per use case shown on the page (all in the CSV file)."""

PAIR_ROWS = 10
"""Ranked pairs shown on the page besides the stored modifications' (all in the CSV file)."""


class MeasuresSection:
    """Automatic palliation measures: levers and pairs (§4.3-4.4)."""

    key = "measures"
    title = "Palliation measures: ranked levers and pairs (§4.3-4.4)"

    def run(self, context: StudyContext) -> SectionResult:
        sens = context.shared.get("sensitivities") or use_case_sensitivities(
            context.vehicle, list(context.use_cases.values()))
        ranking = rank_measures(context.vehicle, sensitivities=sens,
                                factor=context.config.factor)
        context.shared["ranking"] = ranking
        paragraphs = [
            "Levers: single parameter groups moved in the direction that helps one use case, "
            "ranked by their net first-order gain (sum over the use cases). Pairs: ranked by the "
            "balanced gain t* = max over unit log-steps x of the smallest use-case improvement "
            "(eq. (19)); t* > 0 solves the conflict to first order. Each measure is shown at its "
            f"nominal size (largest factor {context.config.factor:g}) by eq. (19) and by the "
            "exact re-solve."]
        levers, pairs = ranking.levers_table(), ranking.pairs_table()
        tables = [TableItem("measures_levers", levers[levers["rank"] <= LEVER_ROWS], "Levers",
                            f"The best {LEVER_ROWS} levers per use case.", full=levers),
                  TableItem("measures_pairs", pairs[(pairs["rank"] <= PAIR_ROWS)
                                                    | (pairs["stored as"] != "")],
                            "Ranked pairs", f"The best {PAIR_ROWS} pairs and those of the "
                            "stored modifications.", full=pairs)]
        notes = []
        if ranking.pairs:
            top = ranking.pairs[0]
            notes.append(f"best pair: {top.expression(3)} (t* = {top.score:.3f})")
        for m in ranking.pairs:
            if m.stored_as:
                notes.append(f"{m.stored_as} pair {m.label}: rank "
                             f"{ranking.pairs.index(m) + 1} of {len(ranking.pairs)}")
        return SectionResult(self.key, self.title, paragraphs, tables, notes=notes)


def _pairs_to_detail(ranking: MeasureRanking) -> list[Measure]:
    """The best pair and every pair that a stored modification uses, without repeats."""
    chosen: list[Measure] = []
    if ranking.pairs:
        chosen.append(ranking.pairs[0])
    for m in ranking.pairs:
        if m.stored_as and m not in chosen:
            chosen.append(m)
    return chosen


TARGET_MAX_FACTOR = 10.0
"""Bounds ``[1/F, F]`` of the factors that reach target frequencies."""

PARETO_ROWS = 9
"""Rows of a Pareto front shown on the page (the whole front is in its CSV file)."""


def _spread(n: int, k: int) -> list[int]:
    """``k`` indices spread evenly over ``range(n)``, both ends included."""
    if n <= k:
        return list(range(n))
    return sorted({round(i * (n - 1) / (k - 1)) for i in range(k)})


def _target_rows(label: str, fit: TargetVariation) -> list[dict[str, Any]]:
    """One row per use case of a fit to target frequencies."""
    d = fit.dataset
    answer = fit.modification(4) if fit.success else (
        (f"not reachable within x/{fit.max_factor:g}" if fit.limits
         else f"not reachable with {label}") + f" (closest: {fit.modification(4)})")
    rows = []
    for t, name in enumerate(d["target_name"].values):
        rows.append({"pair": label, "kind": "targets", "use_case": str(name),
                     "target [Hz]": float(d["target"].values[t]),
                     "achieved [Hz]": float(d["achieved"].values[t]),
                     "eq.19 step [Hz]": float(d["first_order"].values[t]),
                     "reached": bool(fit.success), "modification": answer,
                     "limited by": fit.limit_text().removeprefix("limited by ")})
    return rows


def _tradeoff_rows(label: str, trade: Any) -> list[dict[str, Any]]:
    d = trade.dataset
    return [{"pair": label, "kind": f"best trade-off within x/{d.attrs['max_factor']:g}",
             "use_case": str(name), "target [Hz]": np.nan,
             "achieved [Hz]": float(d["achieved"].values[u]), "eq.19 step [Hz]": np.nan,
             "reached": True, "modification": trade.expression(4), "limited by": ""}
            for u, name in enumerate(d["use_case"].values)]

class HowMuchSection:
    """How much to change: target frequencies, best trade-off and Pareto front (beyond §4.4)."""

    key = "how_much"
    title = "How much: magnitudes, trade-off and Pareto front (beyond §4.4)"

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.plotting.interactive import pareto_interactive
        from drivetrain.plotting.pareto import pareto_figure

        ranking: MeasureRanking | None = context.shared.get("ranking")
        if ranking is None or len(context.resolved) < 2 or not ranking.pairs:
            return SectionResult(self.key, self.title,
                                 paragraphs=["Needs two use cases and a ranked pair."])
        config = context.config
        targets = dict(config.targets) if config.targets is not None else {}
        if config.targets is None and _is_paper(context):
            targets = {case: hz for (variant, case), hz in PAPER_FREQUENCIES_HZ.items()
                       if variant == "mod1" and case in context.use_cases}
        cases = list(context.use_cases.values())
        rows, figures, tables, notes = [], [], [], []
        for number, measure in enumerate(_pairs_to_detail(ranking), start=1):
            groups = [g.names for g in measure.groups]
            label = measure.label
            if targets:
                fit = variation_for_targets(context.vehicle, targets, groups, use_cases=cases,
                                            max_factor=TARGET_MAX_FACTOR)
                rows += _target_rows(label, fit)
                notes.append(f"{label} to " + ", ".join(f"{k} {v:g} Hz" for k, v in
                                                       targets.items())
                             + f": {fit.answer(4)}")
            trade = best_tradeoff(context.vehicle, groups, use_cases=cases,
                                  max_factor=config.max_factor)
            rows += _tradeoff_rows(label, trade)
            if number > 2:
                continue
            front = pareto_front(context.vehicle, groups, use_cases=cases,
                                 max_factor=config.max_factor, points=config.pareto_points)
            # points of the first two use cases (the axes of the figure)
            marks: dict[str, tuple[float, float]] = {}
            for variant in context.variants:
                if variant == "original":
                    continue
                marks[variant] = cast(_Pair, tuple(float(context.modal(variant, c.gear)
                                                         .frequencies_hz[c.index])
                                                   for c in context.resolved[:2]))
            marks["best trade-off"] = cast(_Pair, tuple(float(v) for v in
                                                       trade.dataset["achieved"].values[:2]))
            target_point = (cast(_Pair, tuple(targets[c.name] for c in context.resolved[:2]))
                            if all(c.name in targets for c in context.resolved[:2]) else None)
            caption = (f"Exact frequencies of {front.dataset.sizes['variant']} variations of "
                       f"{label} within x/{config.max_factor:g}; no other variation is better "
                       "in both use cases than a point of the front.")
            figures.append(FigureItem(
                f"pareto-{number}", pareto_figure(front, marks=marks, targets=target_point),
                f"Pareto front of {label}", caption,
                [pareto_interactive(front)] if config.interactive else []))
            full = front.front()
            balanced = list(front.front_indices).index(front.balanced())
            shown = sorted({*_spread(len(full), PARETO_ROWS), balanced})
            tables.append(TableItem(
                f"pareto_{number}", full.iloc[shown],
                f"Pareto front of {label}",
                "Points spread evenly along the front, from the best for "
                f"{context.resolved[1].name.replace('_', ' ')} to the best for "
                f"{context.resolved[0].name.replace('_', ' ')}, and the balanced point; "
                "improvement = sign ln(f / f0), larger is better.",
                full=full))
        tables.insert(0, TableItem(
            "how_much", pd.DataFrame(rows), "How much to change",
            f"targets: the exact factors that reach the target frequencies within "
            f"x/{TARGET_MAX_FACTOR:g}, or 'not reachable' with the closest frequencies and the "
            "bound that limits them; eq. (19) step: where one linear step of the sensitivities "
            f"alone lands (exact re-solve). Best trade-off: within x/{config.max_factor:g}.",
            digits={"target_hz": 0}))
        return SectionResult(
            self.key, self.title,
            paragraphs=["The paper names the method's weakness: it shows which parameters to "
                        "change in which direction, 'but not how high the parameter variation "
                        "should be' (§4.4). The exact solver finds the factors that reach target "
                        "frequencies; the best trade-off maximises the smallest relative "
                        "improvement within bounds; the Pareto front shows every best "
                        "compromise."],
            tables=tables, figures=figures, notes=notes)


def _speed_range_note(speed: float, idle: float, top: float) -> str:
    """Where a resonance speed lies against the operating range, only when outside it."""
    if speed < idle:
        return f" (below idle, {idle:.0f} rpm)"
    if speed > top:
        return f" (above the maximum speed, {top:.0f} rpm)"
    return ""


def _crossing_notes(context: StudyContext, crossings: pd.DataFrame,
                    attrs: dict[str, Any]) -> list[str]:
    """One note per use case and variant: its mode's resonance speeds with every order, marked
    below idle or above the maximum speed only where that is so."""
    idle = float(attrs.get("idle_rpm", -np.inf))
    top = float(attrs.get("max_rpm", np.inf))
    notes = []
    for case in context.resolved:
        chosen = crossings[(crossings["gear"] == case.gear)
                           & (crossings["mode"] == case.mode_number)]
        for variant in dict.fromkeys(chosen["variant"]):
            rows = list(chosen[chosen["variant"] == variant].itertuples())
            where = [_speed_range_note(r.speed_rpm, idle, top) for r in rows]
            common = where[0] if len(set(where)) == 1 else ""  # say it once if it holds for all
            speeds = ", ".join(f"{order_name(r.order)} order {r.speed_rpm:.0f} rpm"
                               + ("" if common else w) for r, w in zip(rows, where, strict=True))
            notes.append(f"{variant}, {context.gear_name(case.gear)}, EF{case.mode_number} "
                         f"({case.name.replace('_', ' ')}): {speeds}{common}")
    return notes


class CampbellSection:
    """Campbell diagram of the use cases' gears with engine orders (Figure 11)."""

    key = "campbell"
    title = "Campbell diagram (Figure 11)"
    independent = True
    """Reads only the vehicle and the configuration: may run ahead in a second process
    (:mod:`drivetrain.report.run_ahead`)."""

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.plotting.campbell import campbell_figure
        from drivetrain.plotting.interactive import campbell_interactive

        config = context.config
        orders = engine_orders(context.vehicle, config.orders)
        gears = sorted({c.gear for c in context.resolved})
        result = campbell(context.vehicle, gears, variants=context.variants, orders=orders,
                          from_rpm=config.campbell_from_rpm, points=config.campbell_points)
        crossings = result.crossings()
        top = max(c.frequency_hz for c in context.resolved)
        low = 2.0 * top
        figures = [
            FigureItem("campbell", campbell_figure(result), "Campbell diagram",
                       "Every mode of every variant (line style) over engine speed with the "
                       "engine orders; circles mark resonances.",
                       [campbell_interactive(result, g) for g in gears]
                       if config.interactive else []),
            FigureItem("campbell-low", campbell_figure(result, max_frequency=low,
                                                       max_speed=60.0 * low / min(orders) * 1.2),
                       "Campbell diagram, low frequencies",
                       f"Zoom on 0-{low:.0f} Hz: the use cases' modes and the orders "
                       f"{', '.join(order_name(o) for o in orders)} (Figure 11)."),
        ]
        notes = _crossing_notes(context, crossings, result.dataset.attrs)
        paragraphs = [
            "The simplified chain has no speed-dependent terms, so its eigenfrequencies are "
            "horizontal lines; they are still solved on the speed grid with MAC tracking. No "
            "mode is dropped. The crossing speed of order k with a mode of frequency f is "
            "n = 60 f / k."]
        return SectionResult(self.key, self.title, paragraphs,
                             [TableItem("campbell_crossings", crossings, "Resonance speeds",
                                        "Engine speed n = 60 f / k at which order k excites "
                                        "each mode of frequency f.",
                                        digits={"order": 0})],
                             figures, notes)


class PaperComparisonSection:
    """The paper's published values beside ours (reference vehicle only)."""

    key = "paper"
    title = "The paper's values beside ours"

    def run(self, context: StudyContext) -> SectionResult:
        if not _is_paper(context):
            return SectionResult(self.key, self.title,
                                 paragraphs=["Only for the paper's vehicle (reference-6cyl)."])
        rows = []
        for (variant, case_name), paper in PAPER_FREQUENCIES_HZ.items():
            case = next((c for c in context.resolved if c.name == case_name), None)
            if case is None or variant not in context.variants:
                continue
            ours = float(context.modal(variant, case.gear).frequencies_hz[case.index])
            rows.append({"variant": variant, "use_case": case_name, "paper_hz": paper,
                         "ours_hz": ours, "difference_hz": ours - paper})
        tables = [TableItem("paper_comparison", pd.DataFrame(rows), "Eigenfrequencies",
                            "The paper's published frequencies (as printed) beside ours.",
                            paper="§3, §4.3, §4.4", digits={"paper_hz": 0})]
        sens = context.shared.get("sensitivities")
        if sens is not None:
            claims = []
            for (case_name, kind), names in PAPER_SENSITIVITY_CLAIMS.items():
                if case_name not in sens.dataset["use_case"].values:
                    continue
                ranked = sorted(sens.coefficients(case_name, kind).items(),
                                key=lambda kv: (-kv[1], kv[0]))
                ours_names = [n for n, _ in ranked[:len(names)]]
                claims.append({"use_case": case_name, "kind": kind,
                               "paper_most_sensitive": ", ".join(names),
                               "ours_most_sensitive": ", ".join(ours_names),
                               "ours_values": ", ".join(f"{n} {v:.3f}"
                                                        for n, v in ranked[:len(names)]),
                               "agree": set(ours_names) == set(names)})
            tables.append(TableItem("paper_sensitivity_claims", pd.DataFrame(claims),
                                    "Most sensitive elements",
                                    "The elements the paper names as most sensitive beside our "
                                    "largest coefficients of the same kind.",
                                    paper="§4.3, Figures 7-10"))
        ranking: MeasureRanking | None = context.shared.get("ranking")
        if ranking is not None:
            measures = []
            for name, moves in PAPER_MEASURES.items():
                found = next((m for m in ranking.pairs
                              if {g.label: d for g, d in zip(m.groups, m.directions,
                                                             strict=True)} == moves), None)
                measures.append({
                    "paper_measure": name,
                    "directions": ", ".join(f"{g} {d}" for g, d in moves.items()),
                    "our_rank": (ranking.pairs.index(found) + 1) if found else pd.NA,
                    "pairs_ranked": len(ranking.pairs),
                    "our_score": found.score if found else np.nan})
            frame = pd.DataFrame(measures).astype({"our_rank": "Int64"})
            tables.append(TableItem("paper_measures", frame,
                                    "The paper's measures in our ranking",
                                    "Rank of the paper's mod1/mod2 directions among our ranked "
                                    "pairs (empty: not among them).", paper="§4.4"))
        from drivetrain.report.verification import paper_amplitude_table

        amplitudes = paper_amplitude_table(context)
        if amplitudes is not None:
            tables.append(amplitudes)
        return SectionResult(self.key, self.title, tables=tables)


def default_sections() -> list[StudySection]:
    """The sections of the methodology (§4.1-4.4) and of its verification by time simulation
    (§4.5), in report order."""
    from drivetrain.report.response import ForcedResponseSection
    from drivetrain.report.scatter import ProductionScatterSection
    from drivetrain.report.verification import (
        CyclicIrregularitySection,
        DrivabilitySection,
        ShuffleVerificationSection,
    )

    return [EigenfrequencySection(), SensitivitySection(), ModificationsSection(),
            MeasuresSection(), HowMuchSection(), CampbellSection(),
            ShuffleVerificationSection(), DrivabilitySection(), CyclicIrregularitySection(),
            ForcedResponseSection(), ProductionScatterSection(), PaperComparisonSection()]
