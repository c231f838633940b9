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
    # estimator noise is not shown as data: 0 <= S1 <= ST <= 1, what was moved is named
    assert (sobol["s1"] >= 0).all() and (sobol["st"] >= sobol["s1"]).all()
    assert (sobol["st"] <= 1).all()
    moved = sobol["clipped"].fillna("")
    assert moved.str.len().gt(0).any()
    section = study.section("production_scatter")
    index = next(t for t in section.tables if t.name == "scatter_sobol")
    assert "ln f" in index.title and "clipped" in index.caption
    freq = next(t for t in section.tables if t.name == "scatter_frequencies")
    headers = [freq.header(c) for c in freq.frame.columns]
    assert {"q05 [Hz]", "q95 [Hz]", "outside +-5 % [%]"} <= set(headers)
    back = pd.read_csv(tmp_path / "r" / "scatter_frequencies.csv")
    assert {"q05_hz", "q95_hz", "outside_band_pct"} <= set(back.columns)
    assert not {"5_hz", "95_hz", "outside_+_5_pct"} & set(back.columns)
    # one convention: the table, the figure and the note are all of ln f
    for fig in section.figures:
        assert "ln f" in fig.title and "ln f" in fig.caption
        assert fig.figure.axes[0].get_ylabel().startswith("share of var(ln ")
        assert fig.figure.axes[0].get_ylim()[0] == 0.0
