"""The report section "Forced response" runs in a study and writes its tables and figures."""

from __future__ import annotations

import numpy as np

from drivetrain.report import run_study
from drivetrain.report.response import ForcedResponseSection
from drivetrain.report.sections import MeasuresSection, default_sections
from drivetrain.vehicles import load_vehicle


def test_section_in_default_list_after_campbell():
    keys = [s.key for s in default_sections()]
    assert keys.index("forced_response") > keys.index("campbell")


def test_section_runs_and_writes(tmp_path):
    study = run_study(load_vehicle("reference-6cyl"),
                      sections=[MeasuresSection(), ForcedResponseSection()])
    study.write(tmp_path / "r")
    files = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"forced_response_peaks.csv", "forced_response_measures.csv",
            "fig-forced-response-cuts.png"} <= files
    import pandas as pd

    measures = pd.read_csv(tmp_path / "r" / "forced_response_measures.csv")
    # ranked by the exact change, best (most negative) first
    assert np.all(np.diff(measures["change"].to_numpy()) >= 0)
    assert measures["change"].iloc[0] < 0
    assert any("forced response: best measure" in n for n in study.notes)
