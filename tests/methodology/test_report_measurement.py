"""The study's measurement section (``drivetrain study --measurement``): a measured tip-in of the
reference with hidden c7, c8 x 1.3 and c4.damping x 0.7 (examples/data/make_tipin.py) updates
the model, and the section says what that changes (checked against modal analyses of the
hidden vehicle itself, computed here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.modal import modal_analysis
from drivetrain.report import run_study
from drivetrain.report.context import StudyConfig
from drivetrain.report.measurement import MeasurementSection, default_parameters
from methodology.support import reference

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "data" / "make_tipin.py"
runner = CliRunner()


@pytest.fixture(scope="module")
def tipin(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tipin")
    subprocess.run([sys.executable, str(SCRIPT), str(folder)], check=True, capture_output=True,
                   timeout=300)
    return folder / "tipin.csv"


def test_default_parameter_is_the_largest_shuffle_fraction():
    """In 1st gear the rubber joint c4 holds the largest share of the shuffle's strain energy
    (phi; the two sideshafts share theirs equally, so they would be tied)."""
    car = reference()
    modes = modal_analysis(car, 1)
    phi = dict(zip(modes.network.spring_names, modes.phi[:, 0], strict=True))
    assert default_parameters(car, 1) == [max(phi, key=lambda n: phi[n])]
    assert abs(phi["c7"] - phi["c8"]) < 1e-12


@pytest.mark.slow
def test_section_updates_the_model_and_states_the_changes(tipin):
    car = reference()
    config = StudyConfig(measurement=str(tipin), measurement_channel="acceleration",
                         measurement_parameters=("c7+c8",), formats=("png",),
                         interactive=False)
    study = run_study(car, config=config, sections=[MeasurementSection()])
    section = study.section("measurement")
    names = [t.name for t in section.tables]
    assert names == ["measurement_signals", "measurement_parameters", "measurement_modes",
                     "measurement_frequencies", "measurement_levers"]
    tables = study.tables
    (row,) = tables["measurement_parameters"].to_dict("records")
    # c4.damping (x 0.7 hidden) is not fitted here: the stiffness within 1 %, not its interval
    assert abs(row["factor"] / 1.3 - 1) < 0.01
    # the updated frequencies are those of the hidden stiffness (independent modal analysis)
    hidden = car.modify("c7*=1.3, c8*=1.3")
    freq = tables["measurement_frequencies"]
    shuffle = freq[(freq["variant"] == "original") & (freq["use_case"] == "shuffle")]
    exact = modal_analysis(hidden, 1).frequencies_hz[0]
    assert abs(float(shuffle["updated_hz"].iloc[0]) / exact - 1) < 0.005
    signals = tables["measurement_signals"].set_index("metric")
    f = signals.loc["shuffle frequency"]
    assert abs(f["updated"] / f["measured"] - 1) < abs(f["prior"] / f["measured"] - 1)
    assert any(n.startswith("measurement: c7+c8 x1.2") or n.startswith("measurement: c7+c8 x1.3")
               for n in section.notes)
    assert {"identified", "prior model (linearised)", "updated model (linearised)"} <= set(
        tables["measurement_modes"]["source"])


@pytest.mark.parametrize(("args", "needles"), [
    (["--channel", "speed"], ["--channel", "speed", "acceleration"]),
    (["-p", "c99"], ["-p", "c99"]),
    (["--measurement-gear", "9"], ["--measurement-gear", "9"]),
])
def test_bad_measurement_flags_exit_2_before_the_study(tipin, tmp_path, args, needles):
    out = tmp_path / "report"
    result = runner.invoke(app, ["study", "--out", str(out), "--measurement", str(tipin),
                                 *args])
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and all(n in lines[0] for n in needles), result.output
    assert not out.exists()
