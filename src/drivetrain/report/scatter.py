"""Report section "Production scatter": how the use cases' frequencies scatter over production
tolerances of every stiffness and inertia of the chain, and which tolerance matters most.

Every element of the simplified chain (paper §4.1) scatters log-normally and independently
(left and right sideshafts are separate parts, so they are not tied here). A tolerance ``+-T``
is read as two standard deviations of ``ln p`` (about 95 % of the parts within it):
``rel_sd = T / 2``. The default tolerances are ASSUMPTIONS (no measured scatter of the reference
vehicle's parts is available); they follow common engineering practice and should be replaced
by the supplier's figures:

* elastomer parts (rubber joint, flex disc): +-15 % (rubber stiffness scatters with compound
  and vulcanisation; the issue's figure for rubber joints);
* DMF arc springs: +-10 % (the issue's figure for DMF springs);
* steel shafts, gear meshes and the crankshaft: +-5 % (diameter, shear modulus, mesh stiffness);
* inertias of machined or cast parts: +-3 %.

A Saltelli design (first and total order Sobol indices, bootstrap confidence) is evaluated with
the compiled modal kernel; the first-order indices of ``ln f`` are shown beside their local
prediction ``(s_k sigma_k)^2 / sum_j (s_j sigma_j)^2`` from phi/kappa (paper eq. (19)). For
tolerances this small the two agree: the frequencies are nearly log-linear in the parameters
over the scatter, and interactions are negligible (ST ~ S1).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from drivetrain.report.context import StudyContext
from drivetrain.report.items import FigureItem, SectionResult, TableItem
from drivetrain.sweep.analysis import clipped_sobol

__all__ = ["DEFAULT_TOLERANCES", "ProductionScatterSection", "default_tolerances"]

DEFAULT_TOLERANCES: dict[str, float] = {
    "elastomer": 0.15, "dmf": 0.10, "stiffness": 0.05, "inertia": 0.03}
"""Tolerance +-T (two standard deviations of ln p) by class of part; assumptions, see above."""

BAND = 0.05
"""The target band of the report: +-5 % about the nominal frequency (an assumption)."""

BASE_SAMPLES = 2048


def _class_of(context: StudyContext, name: str) -> str:
    info = context.vehicle.info[name]
    text = f"{info.group} {info.title}".lower()
    if info.kind == "inertia":
        return "inertia"
    if "rubber" in text or "flex" in text or "elastomer" in text:
        return "elastomer"
    if "dmf" in text or "dual-mass" in text or "arc spring" in text:
        return "dmf"
    return "stiffness"


def default_tolerances(context: StudyContext) -> dict[str, float]:
    """Element of the use cases' chains -> tolerance +-T (fraction)."""
    out: dict[str, float] = {}
    for case in context.resolved:
        network = context.modal("original", case.gear).network
        for name in (*network.spring_names, *network.inertia_names):
            if name in context.vehicle.info:
                out.setdefault(name, DEFAULT_TOLERANCES[_class_of(context, name)])
    return out


class ProductionScatterSection:
    """Scatter of the use cases' frequencies over production tolerances; Sobol indices."""

    key = "production_scatter"
    title = "Production scatter: frequency spread and the tolerances that matter"
    independent = True
    """Reads only the vehicle and the configuration: may run ahead in a second process
    (:mod:`drivetrain.report.run_ahead`)."""

    def run(self, context: StudyContext) -> SectionResult:
        from drivetrain.sweep import run

        tolerances = default_tolerances(context)
        cases = [f"{c.name}={c.gear}:{c.mode_number}" for c in context.resolved]
        spec = {"vehicle": str(context.vehicle.path or context.vehicle.name), "seed": 1,
                "design": {"method": "saltelli", "samples": BASE_SAMPLES},
                "parameters": {n: {"dist": "lognormal", "rel_sd": t / 2}
                               for n, t in tolerances.items()},
                "evaluate": [{"kind": "modal", "use_case": cases}]}
        if context.vehicle.applied:
            spec["modify"] = "; ".join(context.vehicle.applied)
        result = run(spec)
        tol = pd.DataFrame([{"element": n, "title": context.vehicle.info[n].title,
                             "class": _class_of(context, n), "tolerance [%]": 100 * t,
                             "sd of ln p": t / 2} for n, t in tolerances.items()])
        rows, index_rows, figures, notes = [], [], [], []
        n_clipped = 0
        for case in context.resolved:
            f0 = case.frequency_hz
            q = result.quantiles(case.name)
            share = result.share_outside(case.name, f0 * (1 - BAND), f0 * (1 + BAND))
            rows.append({"use case": case.name, "nominal [Hz]": f0,
                         "mean [Hz]": result.mean(case.name), "q05 [Hz]": q["0.05"],
                         "median [Hz]": q["0.5"], "q95 [Hz]": q["0.95"],
                         "outside_band_pct": 100 * share})
            si = clipped_sobol(result.sobol(case.name, log=True))
            local = result.local_prediction(case.name) or {}
            for name, v in si.items():
                n_clipped += bool(v["clipped"])
                index_rows.append({"use case": case.name, "element": name,
                                   "s1": v["S1"], "st": v["ST"], "s1_conf": v["S1_conf"],
                                   "st_conf": v["ST_conf"],
                                   "local_eq_19": local.get(name, float("nan")),
                                   "clipped": v["clipped"]})
            top = max(si, key=lambda k: si[k]["S1"])
            notes.append(f"production scatter: {case.name} 5-95 % {q['0.05']:.3f}-"
                         f"{q['0.95']:.3f} Hz, {100 * share:.1f} % outside +-"
                         f"{100 * BAND:.0f} %; largest share of the variance of ln f: {top} "
                         f"(S1 {si[top]['S1']:.2f})")
            figures.append(FigureItem(f"scatter-sobol-{case.name}",
                                      _sobol_figure(result, case.name),
                                      f"Sobol indices of ln f, {case.name}",
                                      "First-order (S1) and total (ST) indices of ln f with "
                                      "95 % bootstrap intervals beside the local prediction "
                                      "from phi and kappa (eq. (19)); estimator noise clipped "
                                      "(0 <= S1 <= ST)."))
        band = f"+-{100 * BAND:.0f} %"
        tables = [
            TableItem("scatter_tolerances", tol, "Assumed production tolerances",
                      "Log-normal, independent; tolerance = 2 standard deviations of ln p. "
                      "Assumptions, not measured data (see the text)."),
            TableItem("scatter_frequencies", pd.DataFrame(rows),
                      "Scatter of the use cases' frequencies",
                      f"Saltelli design, {result.dataset.sizes['sample']} evaluations of the "
                      "exact eigenproblem (eq. (8)); q05, q95: the 5 % and 95 % quantiles; "
                      f"outside: the share of the samples outside {band} of the nominal "
                      "frequency.",
                      headers={"outside_band_pct": f"outside {band} [%]"}),
            TableItem("scatter_sobol", pd.DataFrame(index_rows),
                      "Sobol indices of ln f and their local prediction",
                      "S1/ST of ln f with 95 % bootstrap half-widths (SALib); local: (s sigma)^2 "
                      "/ sum (s sigma)^2, s = phi/2 or -kappa/2. Estimator noise is not data: "
                      "a negative S1 is shown as 0 and an ST below S1 as S1 (clipped: the raw "
                      f"estimate and its half-width; {n_clipped} entries).",
                      headers={"s1": "S1", "st": "ST", "s1_conf": "S1 +- (95 %)",
                               "st_conf": "ST +- (95 %)", "local_eq_19": "local (eq. 19)",
                               "clipped": "clipped (raw estimate)"}),
        ]
        paragraphs = [
            "Every stiffness and inertia of the chain scatters independently within an assumed "
            "production tolerance (elastomer +-15 %, DMF arc springs +-10 %, steel parts "
            "+-5 %, inertias +-3 %; each +-T is two standard deviations of ln p). The "
            "first-order Sobol index of an element is the share of the variance of ln f it "
            "explains alone; the total index adds its interactions. For small scatter the "
            "paper's linearisation (eq. (19)) predicts them from phi and kappa: where the two "
            "differ, the frequency is non-linear over the tolerance or the parameters "
            "interact."]
        return SectionResult(self.key, self.title, paragraphs, tables, figures, notes)


def _sobol_figure(result: Any, name: str) -> Any:
    return result.plot(name, kind="sobol")
