"""Flags: errors name the flag (not the built-in vehicle file), bare numbers take the documented
unit, and the command line starts without the heavy libraries."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.cli._common import flag_quantity
from drivetrain.errors import ParameterError

runner = CliRunner()


@pytest.mark.parametrize("args, flag", [
    (["modal", "--gear", "9"], "'--gear' = 9"),
    (["campbell", "-g", "9"], "'--gear' = 9"),
    (["sensitivity", "-u", "x=7:1:raise"], "'--use-case x' = 7"),
    (["measures", "-u", "x=8:1:raise"], "'--use-case x' = 8"),
    (["simulate", "tip-in", "--gear", "9"], "'--gear' = 9"),
    (["simulate", "steady", "--gear", "0"], "'--gear' = 0"),
    (["simulate", "linearise", "--gears", "1,9"], "'--gears' = '1,9'"),
    (["verify", "--shuffle-gear", "7"], "'--shuffle-gear' = 7"),
    (["verify", "--ci-gear", "7"], "'--ci-gear' = 7"),
    (["calibrate", "-t", "gear=9, mode=1, f=3 Hz", "-p", "c7"], "'--target'"),
    (["measures", "--pair", "c7+c8, c99"], "'--pair' = 'c7+c8, c99'"),
    (["measures", "--exclude", "zz"], "'--exclude' = 'zz'"),
    (["measures", "--tie", "c7+zz"], "'--tie' = 'c7+zz'"),
])
def test_a_bad_flag_is_named_and_the_built_in_file_is_not_blamed(args, flag):
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    line = result.output.strip()
    assert len(line.splitlines()) == 1 and flag in line, line
    assert ".toml" not in line  # the vehicle file was not wrong


def test_a_file_error_still_names_the_file(tmp_path):
    from importlib import resources

    text = (resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml").read_text()
    bad = tmp_path / "car.toml"
    bad.write_text(text.replace('value = "0.2157 kg*m^2"', 'value = "0.2157 N*m"', 1))
    result = runner.invoke(app, ["modal", str(bad)])
    assert result.exit_code == 2 and "car.toml" in result.output


@pytest.mark.parametrize("text, unit, bare, expected", [
    ("150", "N*m", "N*m", 150.0),
    ("0.15 kN*m", "N*m", "N*m", 150.0),
    ("2000", "rad/s", "rpm", 2000 * 2 * math.pi / 60),  # 1 rpm = 2 pi / 60 rad/s
    ("2000rpm", "rad/s", "rpm", 2000 * 2 * math.pi / 60),
    ("18", "m/s", "km/h", 5.0),  # 18 km/h = 18 / 3.6 m/s
    ("1e3", "N*m", "N*m", 1000.0),
    ("2.8", "Hz", "Hz", 2.8),
])
def test_a_bare_number_takes_the_documented_unit(text, unit, bare, expected):
    assert flag_quantity(text, unit, "--x", bare=bare) == pytest.approx(expected, rel=1e-12)


def test_a_bare_number_without_a_documented_unit_is_refused():
    with pytest.raises(ParameterError, match="--speed"):
        flag_quantity("18", "m/s", "--speed")
    with pytest.raises(ParameterError, match="--step"):
        flag_quantity("150 kg", "N*m", "--step", bare="N*m")


def test_a_bare_engine_speed_on_the_command_line_is_rpm():
    bare = runner.invoke(app, ["simulate", "linearise", "--gears", "1", "--engine-speed", "1500",
                               "--json"])
    unit = runner.invoke(app, ["simulate", "linearise", "--gears", "1", "--engine-speed",
                               "157.07963267948966 rad/s", "--json"])  # 1500 rpm
    assert bare.exit_code == 0 and unit.exit_code == 0, bare.output + unit.output
    a, b = json.loads(bare.stdout), json.loads(unit.stdout)
    assert [r["f_detailed"] for r in a] == pytest.approx([r["f_detailed"] for r in b],
                                                         rel=1e-9)


HEAVY = ("numpy", "scipy", "xarray", "pandas", "matplotlib", "pint", "numba", "plotly",
         "asammdf", "netCDF4", "rich", "pydantic")


def _imported_after(code: str) -> set[str]:
    probe = (f"import atexit, json, sys\n"
             f"atexit.register(lambda: print(json.dumps(sorted({{m.split('.')[0] for m in "
             f"sys.modules}} & set({list(HEAVY)!r})))))\n{code}\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          timeout=120)
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_importing_the_cli_imports_no_heavy_library():
    assert _imported_after("import drivetrain.cli") == set()


@pytest.mark.parametrize("argv", [["--help"], ["modal", "--help"], ["simulate", "--help"],
                                  ["engine", "--help"]])
def test_help_imports_no_numerical_library(argv):
    # typer itself needs pydantic (and rich for its help) from 0.2x on; the numerics stay out
    code = (f"import sys\nsys.argv = ['drivetrain', *{argv!r}]\nfrom drivetrain.cli import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass")
    numerics = {"numpy", "scipy", "xarray", "pandas", "matplotlib", "pint", "numba", "plotly",
                "asammdf", "netCDF4"}
    assert _imported_after(code) & numerics == set()
