"""The study report as an NVH engineer reads it (issue 21): counts as integers, shares and
reductions in percent, readable headers, one unit style, no empty captions, Sobol estimator
noise clipped, the strongest measures each way."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st

import drivetrain
from drivetrain.methodology.shuffle_drivability import METRIC_UNITS
from drivetrain.plotting.response import LOG_DECADES, _log_floor, strongest_measures
from drivetrain.plotting.style import new_figure
from drivetrain.report.columns import format_column, human_header
from drivetrain.report.items import TableItem
from drivetrain.report.verification import drivability_table
from drivetrain.sweep.analysis import clipped_sobol

ROOT = Path(drivetrain.__file__).parent


# -- drivability table ----------------------------------------------------------------------------
def _drivability_frame() -> pd.DataFrame:
    rows = []
    for variant, lash in (("original", True), ("original (linear)", False)):
        row = {"variant": variant, "vehicle": "x", "elements": "non-linear" if lash else "linear"}
        row |= dict.fromkeys(METRIC_UNITS, 1.25)
        row |= {"impacts": 4.0 if lash else math.nan, "dmf_stage": 2.0,
                "dmf_friction_slipping": 0.3575, "equivalent_damping_ratio": 0.08695}
        rows.append(row)
    return pd.DataFrame(rows)


def test_drivability_counts_are_integers_and_shares_percent():
    frame, headers = drivability_table(_drivability_frame())
    table = TableItem("verification_drivability", frame, "t", "c", headers=headers)
    cells = {table.header(c): format_column(list(table.frame[c])) for c in table.frame.columns}
    assert cells["flank impacts in 50 ms"] == ["4", ""]  # not 4.000; empty without backlash
    assert cells["DMF stage reached"] == ["2", "2"]
    assert cells["DMF friction slipping [% of time]"][0] == "35.75"
    assert cells["equivalent damping ratio [%]"][0] == "8.695"
    for header in cells:  # words, not column names
        assert "_" not in header, header
    # the CSV names keep the unit token
    assert {"frequency_hz", "clunk_torque_nm", "dmf_friction_slipping_pct",
            "impacts"} <= set(table.data.columns)


# -- Sobol estimator noise ------------------------------------------------------------------------
def test_negative_first_order_and_total_below_first_are_clipped_and_named():
    raw = {"a": {"S1": -2e-6, "ST": 4.1e-6, "S1_conf": 1.3e-4, "ST_conf": 3e-7},
           "b": {"S1": 0.8461, "ST": 0.8440, "S1_conf": 0.055, "ST_conf": 0.040},
           "c": {"S1": 0.03, "ST": 0.04, "S1_conf": 0.01, "ST_conf": 0.002}}
    out = clipped_sobol(raw)
    assert out["a"]["S1"] == 0.0 and out["a"]["ST"] == 4.1e-6
    assert out["a"]["clipped"].startswith("S1 -2e-06") and out["a"]["noise"]
    assert out["b"]["ST"] == out["b"]["S1"] == 0.8461 and out["b"]["clipped"].startswith("ST")
    assert out["c"] == {**raw["c"], "clipped": "", "noise": True}


@settings(max_examples=200, deadline=None)
@given(st.floats(-0.2, 1.2), st.floats(-0.2, 1.2), st.floats(0.0, 0.1), st.floats(0.0, 0.1))
def test_clipped_indices_are_ordered_and_moved_only_when_outside(s1, st_, c1, ct):
    out = clipped_sobol({"p": {"S1": s1, "ST": st_, "S1_conf": c1, "ST_conf": ct}})["p"]
    assert 0.0 <= out["S1"] <= out["ST"] <= 1.0
    assert (out["S1"] == s1) == (0.0 <= s1 <= 1.0)
    assert bool(out["clipped"]) == ((out["S1"], out["ST"]) != (s1, st_))


# -- the strongest measures each way --------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-5.0, 5.0), min_size=0, max_size=60), st.integers(1, 12))
def test_strongest_measures_are_the_extremes_of_each_sign(change, top):
    down, up = strongest_measures(change, top)
    values = np.asarray(change, dtype=float)
    neg, pos = np.sort(values[values < 0]), np.sort(values[values > 0])[::-1]
    np.testing.assert_array_equal(values[down], neg[:top])
    np.testing.assert_array_equal(values[up], pos[:top])


# -- units and captions ---------------------------------------------------------------------------
def _report_sources() -> list[Path]:
    return sorted([*(ROOT / "report").glob("*.py"), *(ROOT / "plotting").glob("*.py")])


def test_one_unit_style_n_times_m_as_in_the_rest_of_the_project():
    assert human_header("amplitude_nm") == "amplitude [N*m]"
    assert human_header("stiffness_nm_rad") == "stiffness [N*m/rad]"
    assert human_header("amplitude [N m]") == "amplitude [N*m]"  # a given header is normalised
    project = sum(p.read_text(encoding="utf-8").count("N*m") for p in ROOT.rglob("*.py"))
    spaced = sum(len(re.findall(r"\bN m\b", p.read_text(encoding="utf-8")))
                 for p in ROOT.rglob("*.py"))
    assert project > spaced  # the style that dominates the project ...
    for path in _report_sources():  # ... is the report's only one
        assert not re.search(r"\bN m\b", path.read_text(encoding="utf-8")), path.name


def test_every_table_and_figure_of_the_report_has_a_caption():
    missing = []
    for path in sorted((ROOT / "report").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and getattr(node.func, "id", "") in (
                    "TableItem", "FigureItem"):
                caption = (node.args[3] if len(node.args) > 3 else
                           next((k.value for k in node.keywords if k.arg == "caption"), None))
                empty = caption is None or (isinstance(caption, ast.Constant)
                                            and not str(caption.value).strip())
                if empty:
                    missing.append(f"{path.name}:{node.lineno}")
    assert not missing, missing


# -- order cuts -----------------------------------------------------------------------------------
def test_an_antiresonance_notch_does_not_stretch_the_log_axis():
    # a resonance of 300 N*m and a notch to 1e-6 N*m: the panel shows four decades below the
    # peak; a cut that stays within them keeps matplotlib's limits
    rpm = np.arange(600.0, 7001.0, 10.0)  # holds 4000 rpm, the notch
    amp = 300.0 / (1.0 + ((rpm - 1500.0) / 80.0) ** 2) * np.abs(rpm - 4000.0) / 2500.0 + 1e-6
    assert amp.min() < 1e-5  # the notch
    fig = new_figure()
    ax = fig.subplots()
    ax.plot(rpm, amp)
    ax.set_yscale("log")
    _log_floor(ax)
    bottom, top = ax.get_ylim()
    assert bottom == amp.max() / 10.0**LOG_DECADES
    assert top >= amp.max()
    flat = new_figure().subplots()
    flat.plot(rpm, 10.0 + rpm / 1000.0)
    flat.set_yscale("log")
    before = flat.get_ylim()
    _log_floor(flat)
    assert flat.get_ylim() == before
