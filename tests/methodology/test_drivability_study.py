"""The engine-driven tip-in with the non-linear elements (issue 11) and its study section:
the non-linear comparison differs from the linear one where the physics says it must, the
computed explanation agrees with the data, the section renders and its CSV round-trips."""

import math
import tomllib
from dataclasses import replace
from types import MappingProxyType

import numpy as np
import pandas as pd
import pytest

from drivetrain.methodology.verification import verify_shuffle
from drivetrain.report.study import run_study
from drivetrain.report.verification import DrivabilitySection
from drivetrain.simulation import TipIn, TorqueInput, simulate
from drivetrain.vehicles import load_vehicle
from methodology.support import REFERENCE_FILE
from methodology.test_verification import FakeEngine

CAR = load_vehicle("reference-6cyl")
FILE = tomllib.loads(REFERENCE_FILE.read_text(encoding="utf-8"))
KNEE_DEG = float(FILE["springs"]["c2"]["characteristic"]["angle"][1].split()[0])


def _overrun_engine():
    # drag torque -20 N*m at pedal 0 (overrun), about 150 N*m after the tip-in
    return FakeEngine(before=-20.0, gain=170.0, slope=0.3)


@pytest.fixture(scope="module")
def fake():
    return verify_shuffle(CAR, _overrun_engine(), pedal_from=0.0, t_tip=0.25, duration=1.6,
                          nonlinear=True)


def _first_swing(t, a, t_tip, period):
    """First maximum after the tip-in (within one period of the rise) and the lowest value in
    the period after it: computed here by plain arg-max / arg-min, without refinement."""
    rise = (t >= t_tip) & (t <= t_tip + 1.5 * period)
    k = np.flatnonzero(rise)[np.argmax(a[rise])]
    after = (t >= t[k]) & (t <= t[k] + period)
    return a[k] - a[after].min()


def test_a_modified_vehicle_keeps_the_laws_and_scales_the_dmf_curve():
    nl = CAR.with_nonlinear_elements()
    mod1 = nl.modify("mod1")
    assert sorted(mod1.nonlinear) == sorted(nl.nonlinear)
    c2 = {s.name: s for s in nl.network(1).springs}["c2"]
    m2 = {s.name: s for s in mod1.network(1).springs}["c2"]
    assert m2.curve_angle == c2.curve_angle
    np.testing.assert_allclose(m2.curve_torque, 0.5 * np.asarray(c2.curve_torque), rtol=1e-12)
    assert m2.friction == c2.friction  # the friction branch is not a stiffness: unchanged
    # the modified linear vehicle with the laws switched on is the same vehicle
    other = {s.name: s for s in CAR.modify("mod1").with_nonlinear_elements().network(1).springs}
    assert other["c2"] == m2


def test_the_backlash_gap_is_crossed_only_with_the_lash_active(fake):
    d = fake.dataset
    t = d["time"].values
    elements = d["elements"].values
    contact = d["first_contact_time"].values
    assert np.all(np.isfinite(contact[elements == "non-linear"]))
    assert np.all(np.isnan(contact[elements == "linear"]))
    for i, run in enumerate(d["variant"].values):
        torque = d["lash_torque"].values[i]
        zero = (t > 0.25) & (torque == 0.0)  # free flight: exactly no torque in the gap
        if elements[i] == "linear":
            assert not zero.any(), run
            continue
        assert zero.sum() >= 2, run
        # the contact on the drive flank starts where the torque leaves the gap positive
        first_positive = t[np.flatnonzero((t > t[zero][0]) & (torque > 0.0))[0]]
        assert abs(first_positive - contact[i]) <= 1.5e-3, run


def test_dmf_friction_lowers_the_first_peak_and_adds_damping(fake):
    """A second, simpler simulation: the same engine torque, only the DMF curve active, with
    and without its arc-spring friction (a Jenkins branch dissipates 4 T_f A per cycle)."""
    d = fake.dataset
    torque = TorqueInput.table(d["time"].values, d["engine_torque"].values)
    with_friction = CAR.with_nonlinear_elements("c2")
    laws = dict(with_friction.nonlinear)
    laws["c2"] = {k: v for k, v in laws["c2"].items() if k != "friction"}
    without = replace(with_friction, nonlinear=MappingProxyType(laws))
    omega = 1500.0 * math.pi / 30.0
    runs = [simulate(car, TipIn(gear=1, engine_speed=omega, torque=torque, t_tip=0.25,
                                duration=1.6)) for car in (with_friction, without)]
    peaks = [float(r["acceleration"].values.max()) for r in runs]
    assert peaks[0] < peaks[1]
    assert runs[0].shuffle().damping_ratio > runs[1].shuffle().damping_ratio


def test_the_explanation_agrees_with_the_data(fake):
    d = fake.dataset
    t = d["time"].values
    text = fake.explanation()
    names = [str(v) for v in d["variant"].values]
    ptp = {}
    for i, run in enumerate(names):
        period = 1.0 / float(d["frequency"].values[i])
        ptp[run] = _first_swing(t, d["acceleration"].values[i], 0.25, period)
        np.testing.assert_allclose(float(d["first_peak_to_peak"].values[i]), ptp[run],
                                   rtol=2e-3, err_msg=run)
        twist = np.degrees(d["dmf_twist"].values[i][t >= 0.25].max())
        assert float(d["dmf_stage"].values[i]) == (1 if twist <= KNEE_DEG else 2), run
    for line in text:
        for name in ("mod1", "mod2"):
            if not line.startswith(f"{name} against original"):
                continue
            diff = ptp[name] / ptp["original"] - 1.0
            assert ("no amplitude difference" in line) == (abs(diff) < 0.01)
            assert f"{100 * diff:+.1f} %" in line or abs(diff) < 0.0015
            i = names.index(name)
            stage = int(d["dmf_stage"].values[i])
            assert f"reaches stage {stage}" in line or "stays on stage" in line
            if "stays locked" in line:
                assert float(d["clutch_slipping"].values[i]) == 0.0
                assert float(d["clutch_peak_torque"].values[i]) < 720.0  # 1.2 x 600 N*m
    # mod2 changes only linear springs, and the text says so; mod1 changes the DMF
    assert any(line.startswith("mod2 against") and "only springs without non-linear laws"
               in line for line in text)
    assert not any(line.startswith("mod1 against") and "only springs without" in line
                   for line in text)


class _FakeDrivability(DrivabilitySection):
    def run(self, context):
        context.shared["engine"] = _overrun_engine()
        return super().run(context)


def test_the_section_renders_and_its_csv_round_trips(tmp_path):
    study = run_study(CAR, sections=[_FakeDrivability()])
    section = study.section("verification_drivability")
    assert section.title == "Drivability with non-linear elements"
    table = section.tables[0]
    for column in ("frequency_hz", "first_peak_to_peak_m_s2", "clunk_jerk_m_s3",
                   "clunk_torque_nm", "first_contact_time_s", "dmf_max_twist_deg"):
        assert column in table.data.columns
    assert table.header("first_peak_to_peak_m_s2") == "first peak-to-peak [m/s^2]"
    assert table.data["impacts"].dtype.name == "Int64"
    folder = study.write(tmp_path / "report")
    back = pd.read_csv(folder / "verification_drivability.csv")
    assert list(back.columns) == list(table.data.columns)
    for column in table.data.columns:
        if table.data[column].dtype.kind == "f":
            np.testing.assert_allclose(back[column].values, table.data[column].values,
                                       rtol=1e-5, equal_nan=True)
        elif table.data[column].dtype.name == "Int64":  # counts: integers, empty for NA
            np.testing.assert_array_equal(back[column].to_numpy(dtype=float),
                                          table.data[column].to_numpy(dtype=float,
                                                                      na_value=np.nan))
        else:
            assert list(back[column]) == list(table.data[column])
    assert (folder / "fig-verification-drivability.png").stat().st_size > 1000
    page = (folder / "report.html").read_text(encoding="utf-8")
    assert "Drivability with non-linear elements" in page
    assert any("against original" in p for p in section.paragraphs)


@pytest.mark.slow
def test_engine_driven_tip_in_from_overrun_shows_the_physics():
    from drivetrain.engine import load_engine

    result = verify_shuffle(CAR, load_engine("three-cylinder"), pedal_from=0.0, t_tip=0.25,
                            duration=1.6, nonlinear=True)
    d = result.dataset
    assert d.attrs["coupling_residual"] <= 2e-3
    table = result.drivability().set_index("variant")
    for name in ("original", "mod1", "mod2"):
        # the backlash of the final drive is crossed (a tip-in from overrun)
        assert math.isfinite(table.loc[name, "first_contact_time"])
        # the tire relaxation makes the tire a lagging spring: the shuffle is lower than linear
        assert table.loc[name, "frequency"] < table.loc[f"{name} (linear)", "frequency"]
        # the clutch transmits the tip-in locked (capacity 1.2 x 600 N*m)
        assert table.loc[name, "clutch_slipping"] == 0.0
    # mod1 raises the shuffle frequency (paper eq. (22)) and lowers the first swing
    assert table.loc["mod1", "frequency"] > table.loc["original", "frequency"]
    assert table.loc["mod1", "first_peak_to_peak"] < table.loc["original", "first_peak_to_peak"]


def test_the_non_linear_verification_saves_and_loads(fake, tmp_path):
    from drivetrain.results import load_result

    back = load_result(fake.to_netcdf(tmp_path / "drivability.nc"))
    assert back.explanation() == fake.explanation()
    pd.testing.assert_frame_equal(back.drivability(), fake.drivability())
    assert back.to_dict()["drivability"][0]["variant"] == "original"
