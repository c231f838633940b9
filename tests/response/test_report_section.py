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
    # the whole ranking in the CSV, ranked by the exact change in percent, best first
    assert np.all(np.diff(measures["change_pct"].to_numpy()) >= 0)
    assert measures["change_pct"].iloc[0] < 0
    assert any("forced response: best measure" in n for n in study.notes)
    section = study.section("forced_response")
    table = next(t for t in section.tables if t.name == "forced_response_measures")
    assert len(table.data) == len(measures) > 20
    # the page: the ten largest reductions and increases, found here by sorting the CSV
    change = measures["change_pct"].to_numpy()
    down = np.sort(change[change < 0])[:10]
    up = np.sort(change[change > 0])[::-1][:10]
    np.testing.assert_allclose(table.frame["change_pct"].to_numpy(), np.r_[down, up],
                               rtol=1e-5)  # the CSV: 6 digits
    headers = [table.header(c) for c in table.frame.columns]
    assert {"change [%]", "first-order change [%]", "amplitude [N*m]",
            "rank by frequency"} <= set(headers)
    assert not any("_" in h for h in headers)
    assert table.frame["rank_by_frequency"].dtype.name == "Int64"
    # the figure: at most ten exact bars each way, in percent, no raw column names
    fig = next(f for f in section.figures if f.name == "forced-response-measures")
    exact = [float(b.get_width()) for ax in fig.figure.axes for c in ax.containers
             if c.get_label() == "exact" for b in c]
    assert len(exact) <= 20
    np.testing.assert_allclose(sorted(exact), sorted(np.r_[down, up]), rtol=1e-5)
    texts = [t.get_text() for t in fig.figure.findobj(lambda a: hasattr(a, "get_text"))]
    assert not any(raw in t for t in texts for raw in ("predicted_change", "frequency_rank"))
    assert all("[%]" in ax.get_xlabel() for ax in fig.figure.axes)
    assert fig.caption and all(t.caption for t in section.tables)
    height = fig.figure.get_size_inches()[1]
    assert height < 6.0  # 82 bars made it 26 inches


def test_order_cuts_keep_coinciding_variants_visible(tmp_path):
    # mod2 does not change c2: its c2 curves coincide with the original's and must not hide
    # them: the original is wider and drawn below, the later variants carry markers
    from drivetrain.plotting.response import variant_line

    lines = [variant_line(i, 3) for i in range(3)]
    assert lines[0]["linewidth"] > lines[1]["linewidth"] > lines[2]["linewidth"]
    assert lines[0]["zorder"] < lines[1]["zorder"] < lines[2]["zorder"]
    assert "marker" not in lines[0] and lines[1]["marker"] != lines[2]["marker"]
    assert len({ln["color"] for ln in lines}) == 3
