"""The study section "Production scatter" runs in a study, writes its tables and figures, and
its Sobol indices agree with their local prediction for the small default tolerances."""

from __future__ import annotations

import pandas as pd

from drivetrain.report import run_study
from drivetrain.report.scatter import DEFAULT_TOLERANCES, ProductionScatterSection
from drivetrain.report.sections import default_sections
from drivetrain.vehicles import load_vehicle


def test_section_in_default_list():
    assert "production_scatter" in [s.key for s in default_sections()]


def test_section_runs_and_writes(tmp_path):
    study = run_study(load_vehicle("reference-6cyl"), sections=[ProductionScatterSection()])
    study.write(tmp_path / "r")
    files = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"scatter_tolerances.csv", "scatter_frequencies.csv", "scatter_sobol.csv",
            "fig-scatter-sobol-shuffle.png"} <= files
    tol = pd.read_csv(tmp_path / "r" / "scatter_tolerances.csv").set_index("element")
    assert tol.loc["c4", "class"] == "elastomer"  # the rubber joint
    assert tol.loc["c2", "class"] == "dmf"
    assert set(tol["tolerance_pct"]) <= {100 * t for t in DEFAULT_TOLERANCES.values()}
    sobol = pd.read_csv(tmp_path / "r" / "scatter_sobol.csv")
    # the dominant elements: within 3 bootstrap half-widths of the eq. (19) prediction
    big = sobol[sobol["local_eq_19"] > 0.05]
    assert len(big) >= 2
    assert ((big["s1"] - big["local_eq_19"]).abs() < 3 * big["s1_conf"] + 0.01).all()
    assert any(n.startswith("production scatter: shuffle") for n in study.notes)
