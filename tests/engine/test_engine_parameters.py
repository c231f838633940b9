"""Engine files: the built-in six-cylinder, the programmatic three-cylinder derivation (paper
§4.5), and clear ParameterErrors (file, key, value, unit, reason) for wrong files."""

from __future__ import annotations

import math
import re

import pytest

from drivetrain.engine import (
    builtin_engines,
    derive_three_cylinder,
    load_engine,
    load_parameters,
    manoeuvres,
)
from drivetrain.engine.parameters import BUILTIN_FILES, DATA_DIR
from drivetrain.errors import ParameterError

SIX = load_parameters("six-cylinder")


def test_builtin_six_cylinder_values_from_the_research_note():
    assert builtin_engines() == ("six-cylinder", "three-cylinder")
    assert SIX.cylinders == 6
    assert SIX.firing_order == (1, 5, 3, 6, 2, 4)
    assert SIX.crank.bore == pytest.approx(0.084)
    assert SIX.crank.stroke == pytest.approx(0.0896)
    assert SIX.crank.compression_ratio == pytest.approx(10.2)
    assert SIX.intake_valves.diameter == pytest.approx(0.032)
    assert SIX.exhaust_path_cylinders == ((1, 2, 3), (4, 5, 6))
    assert SIX.sources  # documented


def test_three_cylinder_is_derived_not_a_file():
    assert "three-cylinder" not in BUILTIN_FILES
    three = derive_three_cylinder(SIX)
    assert three == load_parameters("three-cylinder")
    assert three.cylinders == 3 and three.exhaust_paths == 1
    assert three.firing_order == (1, 3, 2)
    assert three.displacement == pytest.approx(SIX.displacement / 2)
    # common parts halved (paper: throttle cross section, intake manifold volume, ...)
    assert math.pi / 4 * three.throttle.diameter**2 == pytest.approx(
        0.5 * math.pi / 4 * SIX.throttle.diameter**2)
    assert three.plenum_volume == pytest.approx(SIX.plenum_volume / 2)
    assert three.charge_pipe.area == pytest.approx(SIX.charge_pipe.area / 2)
    assert three.downpipe.area == pytest.approx(SIX.downpipe.area / 2)
    assert three.turbocharger.inertia == pytest.approx(SIX.turbocharger.inertia / 2)
    c3, c6 = three.turbocharger.compressor, SIX.turbocharger.compressor
    assert c3.lookup(c6.speeds[2], 1.3)[0] == pytest.approx(0.5 * c6.lookup(c6.speeds[2], 1.3)[0])
    # per-cylinder parts unchanged
    assert three.intake_runner == SIX.intake_runner and three.crank == SIX.crank
    # the remaining cylinders keep even 240 deg firing intervals
    engine = load_engine("three-cylinder")
    offsets = sorted(math.degrees(o) for o in engine.layout.cyl_offset)
    assert offsets == pytest.approx([0.0, 240.0, 480.0])


def test_derivation_from_an_engine_object():
    from drivetrain.engine import Engine, six_cylinder

    three = derive_three_cylinder(six_cylinder())
    assert isinstance(three, Engine) and three.cylinders == 3
    assert three.parameters == load_parameters("three-cylinder")


def test_derivation_needs_two_paths():
    with pytest.raises(ParameterError, match="two exhaust paths"):
        derive_three_cylinder(derive_three_cylinder(SIX))


def _variant(tmp_path, pattern, replacement, count=1):
    text = BUILTIN_FILES["six-cylinder"].read_text()
    text = text.replace('"compressor-map.csv"', f'"{DATA_DIR / "compressor-map.csv"}"')
    text = text.replace('"turbine-map.csv"', f'"{DATA_DIR / "turbine-map.csv"}"')
    new, n = re.subn(pattern, replacement, text, count=count, flags=re.M)
    assert n == count
    path = tmp_path / "engine.toml"
    path.write_text(new)
    return path


@pytest.mark.parametrize("pattern, replacement, key, reason", [
    (r'^bore = "84 mm"', 'bore = "84 mm"\nbor = "84 mm"', "geometry.bor", "unknown key"),
    (r'^bore = "84 mm".*$', "", "geometry.bore", "missing key"),
    (r'^bore = "84 mm"', 'bore = "84 kg"', "geometry.bore", "wrong dimension"),
    (r'^bore = "84 mm"', 'bore = "-84 mm"', "geometry.bore", "must be positive"),
    (r'^bore = "84 mm"', 'bore = "inf mm"', "geometry.bore", "must be finite"),
    (r'^bore = "84 mm"', "bore = 84", "geometry.bore", "without unit"),
    (r'^volume_typo_never_matches|^intake_plenum = "2.0 l"', 'intake_plenum = "2.0 bar"',
     "volumes.intake_plenum", "wrong dimension"),
    (r"^firing_order = \[1, 5, 3, 6, 2, 4\]", "firing_order = [1, 5, 3, 6, 2, 2]",
     "geometry.firing_order", "permutation"),
    (r'^cd_forward = \[0.0, 0.13', "cd_forward = [0.0, 1.13", "intake_valves.cd_forward",
     "must not exceed 1"),
    (r'^length = "0.35 m"', 'length = "0 m"', "pipes.intake_runner.length", "must be positive"),
])
def test_wrong_engine_files_raise_clear_errors(tmp_path, pattern, replacement, key, reason):
    path = _variant(tmp_path, pattern, replacement)
    with pytest.raises(ParameterError) as info:
        load_parameters(path)
    message = str(info.value)
    assert info.value.key == key
    assert str(path) in message
    assert reason in message


def test_error_names_value_and_expected_unit(tmp_path):
    path = _variant(tmp_path, r'^stroke = "89.6 mm"', 'stroke = "89.6 kPa"')
    with pytest.raises(ParameterError) as info:
        load_parameters(path)
    assert info.value.value == "89.6 kPa"
    assert info.value.expected == "m"
    assert "89.6 kPa" in str(info.value)


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ParameterError, match="no such file or built-in engine"):
        load_parameters(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[geometry\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_parameters(bad)


def test_user_file_loads_and_overrides(tmp_path):
    path = _variant(tmp_path, r'^intake_plenum = "2.0 l"', 'intake_plenum = "3.5 l"')
    par = load_parameters(path)
    assert par.plenum_volume == pytest.approx(3.5e-3)
    assert par.source == str(path)


@pytest.mark.parametrize("make", [manoeuvres.tip_in, manoeuvres.steady])
def test_manoeuvre_speed_in_rad_s_or_with_units(make):
    omega = 1750.0 * math.pi / 30.0  # rpm -> rad/s by definition
    with pytest.warns(DeprecationWarning, match="speed_rpm"):
        by_rpm = make(speed_rpm=1750.0)
    assert by_rpm.speeds == (pytest.approx(omega, rel=1e-15),)
    assert make(speed=omega).speeds == by_rpm.speeds
    assert make(speed="1750 rpm").speeds[0] == pytest.approx(omega, rel=1e-14)
    assert make(speed="183.2595714594046 rad/s").speeds[0] == pytest.approx(omega, rel=1e-14)
    with pytest.raises(ParameterError, match="rad/s"):
        make(speed="1750 N*m")
    with pytest.raises(ParameterError, match="either"):
        make(speed=omega, speed_rpm=1750.0)
    with pytest.raises(ParameterError, match="positive"):
        make(speed=-omega)
