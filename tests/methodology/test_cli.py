"""The methodology commands: each runs on the reference vehicle and on a user file, writes to a
chosen folder, and fails with a clear one-line message and exit code 2 on bad input."""

import json

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.methodology import rank_measures
from methodology.support import frequencies, reference, write_user_vehicle

runner = CliRunner()
WIDE = {"COLUMNS": "200"}


def run(*args):
    return runner.invoke(app, list(args), env=WIDE)


@pytest.fixture(scope="module")
def user_file(tmp_path_factory):
    return write_user_vehicle(tmp_path_factory.mktemp("user"))


@pytest.mark.parametrize("command, words", [
    ("sensitivity", ["Figures 7-10", "kappa", "phi", "--use-case", "--out"]),
    ("measures", ["pair", "--target", "--pareto", "eq. 19", "--out"]),
    ("campbell", ["Figure 11", "order", "--gear", "60 f / order", "--out"]),
    ("study", ["report.html", "Campbell", "--out", "same files"]),
    ("calibrate", ["--target", "--out"]),
])
def test_help_explains_each_command(command, words):
    result = run(command, "--help")
    assert result.exit_code == 0
    text = " ".join(result.stdout.split())
    for word in words:
        assert word in text, word


def test_sensitivity_on_the_reference(tmp_path):
    result = run("sensitivity", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert [c["name"] for c in data["use_cases"]] == ["shuffle", "cyclic_irregularity"]
    c2 = next(e for e in data["elements"] if e["name"] == "c2")
    assert c2["coefficient"]["cyclic_irregularity"] > 0.5
    written = run("sensitivity", "-o", str(tmp_path / "s"), "--format", "svg")
    assert written.exit_code == 0, written.output
    names = {p.name for p in (tmp_path / "s").iterdir()}
    assert {"sensitivity-inertia.svg", "sensitivity-stiffness.svg", "conflict-map.svg",
            "sensitivity.html", "sensitivities.csv", "sensitivities.json",
            ".drivetrain-output"} == names
    assert "kappa" in run("sensitivity").stdout


def test_sensitivity_on_a_user_file_with_cli_use_cases(user_file):
    result = run("sensitivity", str(user_file), "-u", "shuffle", "-u", "idle=3:2:lower",
                 "--json")
    assert result.exit_code == 0, result.output
    cases = json.loads(result.stdout)["use_cases"]
    assert [(c["name"], c["gear"]) for c in cases] == [("shuffle", 2), ("idle", 3)]


def test_measures_on_the_reference_with_how_much_and_pareto(tmp_path):
    result = run("measures", "--pair", "c7+c8, c2", "-t", "shuffle=2.8 Hz",
                 "-t", "cyclic_irregularity=15.5", "--pareto", "--points", "15", "--json",
                 "-o", str(tmp_path / "m"), "--format", "png")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["pairs"][1]["stored_as"] == "mod1" or data["pairs"][0]["stored_as"] == "mod1"
    how = data["how_much"]
    assert how["reached"]
    modified = reference().modify(how["expression"])
    assert frequencies(modified, 1)[0] == pytest.approx(2.8, abs=1e-5)
    assert frequencies(modified, 5)[1] == pytest.approx(15.5, abs=1e-5)
    assert data["best_tradeoff"]["smallest_improvement"] > 0
    names = {p.name for p in (tmp_path / "m").iterdir()}
    assert {"levers.csv", "pairs.csv", "measures.json", "how-much.csv", "pareto-front.csv",
            "pareto-front.png", "conflict-map.png", ".drivetrain-output"} == names


def test_measures_tables_for_people():
    result = run("measures", "-n", "3")
    assert result.exit_code == 0, result.output
    for text in ("levers for shuffle", "pairs", "mod1", "c7*=2"):
        assert text in result.stdout


def test_measures_on_a_user_file(user_file):
    result = run("measures", str(user_file), "--kind", "stiffness", "--json", "-n", "50")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert [c["gear"] for c in data["use_cases"]] == [2, 6]
    from drivetrain.vehicles import load_vehicle

    expected = rank_measures(load_vehicle(user_file), kinds=("stiffness",))
    assert [p["measure"] for p in data["pairs"]] == [m.label for m in expected.pairs]


def test_campbell_on_the_reference(tmp_path):
    result = run("campbell", "-g", "1", "-g", "5", "--order", "1.5", "--from-rpm", "0",
                 "--json", "-o", str(tmp_path / "c"), "--format", "svg")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["orders"] == [3.0, 1.5] and data["gears"] == [1, 5]
    assert data["variants"] == ["original", "mod1", "mod2"]
    assert all(len(data["modes"]["original"][g]) == 8 for g in ("1", "5"))
    row = next(r for r in data["crossings"] if r["variant"] == "original" and r["gear"] == 5
               and r["mode"] == 2 and r["order"] == 1.5)
    assert row["speed_rpm"] == pytest.approx(40 * frequencies(reference(), 5)[1])
    names = {p.name for p in (tmp_path / "c").iterdir()}
    assert names == {"campbell.svg", "campbell.html", "crossings.csv", "campbell.json",
                     ".drivetrain-output"}
    table = run("campbell")
    assert table.exit_code == 0 and "resonance speeds" in table.stdout


def test_campbell_on_a_user_file_with_every_gear_and_a_variant(user_file):
    result = run("campbell", str(user_file), "-g", "all", "-v", "stiff: c4*=2", "--json")
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["gears"] == [1, 2, 3, 4, 5, 6]
    assert data["variants"] == ["original", "soft", "stiff"]


@pytest.mark.slow
def test_study_on_a_user_file(user_file, tmp_path):
    result = run("study", str(user_file), "-o", str(tmp_path / "r"), "--format", "svg",
                 "--no-interactive", "-t", "shuffle=4.2 Hz", "-t", "boom=15 Hz")
    assert result.exit_code == 0, result.output
    folder = tmp_path / "r"
    assert "report written" in result.stdout
    assert (folder / "report.html").exists() and not (folder / "interactive.html").exists()
    assert not list(folder.glob("*.png"))
    assert (folder / "modifications.csv").read_text().count("soft") == 2
    assert "only for the paper" in (folder / "summary.md").read_text().lower()


def test_calibrate_on_a_user_file_writes_the_figure(user_file, tmp_path):
    result = run("calibrate", "--vehicle", str(user_file), "-t", "gear=2, mode=1, f=4.2 Hz",
                 "-p", "c7+c8", "--json", "-o", str(tmp_path / "fit"))
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["success"]
    names = {p.name for p in (tmp_path / "fit").iterdir()}
    assert {"fit.png", "fit.svg", "fit.pdf", "fit.json", "fitted-values.toml"} <= names


@pytest.mark.parametrize("command", ["sensitivity", "measures", "campbell", "study"])
def test_missing_file(command, tmp_path):
    result = run(command, str(tmp_path / "none.toml"), "-o", str(tmp_path / "out"))
    assert result.exit_code == 2 and "no such file" in result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("args, fragment", [
    (["sensitivity", "-m", "c2*0.5"], "cannot read assignment"),
    (["measures", "-m", "c77*=2"], "unknown parameter 'c77'"),
    (["campbell", "-v", "bad: c2*0.5"], "cannot read assignment"),
    (["campbell", "-v", "c2/=0"], "division by zero"),
    (["study", "-v", "x: c7=5"], "a bare number is ambiguous"),
])
def test_bad_modification(args, fragment):
    result = run(*args)
    assert result.exit_code == 2 and fragment in result.output, result.output


@pytest.mark.parametrize("args, fragment", [
    (["campbell", "-g", "9"], "gear 9 does not exist"),
    (["campbell", "-g", "fifth"], "a gear is a number or 'all'"),
    (["sensitivity", "-u", "x=7:1:raise"], "gear 7 does not exist"),
    (["measures", "-u", "x=1:12:raise", "-u", "shuffle"], "mode 12 does not exist"),
    (["sensitivity", "-u", "x=1:banana:raise"], "no mode labelled like 'banana'"),
    (["sensitivity", "-u", "x=1:1:up"], "unknown objective"),
    (["measures", "--pair", "c7+c8, c99"], "c99"),
    (["measures", "-t", "judder=3 Hz", "--pair", "c2"], "no such use case"),
    (["measures", "-t", "shuffle=3 kg", "--pair", "c2"], "shuffle"),
    (["campbell", "--from-rpm", "9000"], "speed range"),
    (["sensitivity", "--format", "gif"], "unknown figure format"),
])
def test_bad_gear_mode_and_options(args, fragment):
    result = run(*args)
    assert result.exit_code == 2, result.output
    assert fragment in result.output
    assert "Traceback" not in result.output


def test_a_named_modification_on_the_command_line():
    named = json.loads(run("sensitivity", "-m", "mod3: c2*=0.5, c7*=2, c8=c7", "--json").stdout)
    stored = json.loads(run("sensitivity", "-m", "mod1", "--json").stdout)
    assert named["modifications"] == stored["modifications"] == ["c2*=0.5, c7*=2, c8=c7"]
    assert named["use_cases"] == stored["use_cases"]
