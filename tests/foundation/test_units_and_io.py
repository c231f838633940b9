"""Unit parsing and atomic output."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.io import atomic_output_dir, atomic_write_text
from drivetrain.units import format_quantity, parse_quantity


@pytest.mark.parametrize("text, unit, expected", [
    ("12 kN*m/rad", "N*m/rad", 12e3),
    ("1 N*m/deg", "N*m/rad", 180 / math.pi),
    ("1200 kg*cm^2", "kg*m^2", 0.12),
    ("1000 rpm", "rad/s", 1000 * 2 * math.pi / 60),
    ("1.5 t", "kg", 1500.0),
    ("1 rev/s", "rad/s", 2 * math.pi),
    ("0.5 kHz", "Hz", 500.0),
    ("3 1/s", "rad/s", 3.0),  # the radian is the coherent unit of angle
])
def test_conversions(text, unit, expected):
    assert parse_quantity(text, unit) == pytest.approx(expected, rel=1e-12)


@given(st.floats(1e-6, 1e9))
def test_format_round_trips(value):
    assert parse_quantity(format_quantity(value, "N*m/rad", digits=17), "N*m/rad") == value


@pytest.mark.parametrize("text, unit", [
    ("33.3 Hz", "rad/s"), ("0.5 kHz", "rad/s"), ("10 rad/s", "Hz"), ("2 Hz", "rpm"),
    ("600 rpm", "Hz"),
])
def test_hertz_for_a_rotation_is_refused_not_guessed(text, unit):
    """pint converts 33.3 Hz to 33.3 rad/s (radian dimensionless, hertz 1/s); a rotation at
    1 Hz turns at 2 pi rad/s, so the conversion is ambiguous and must be refused."""
    with pytest.raises(ParameterError, match="ambiguous"):
        parse_quantity(text, unit, key="speed")


def test_errors_name_key_value_and_unit():
    with pytest.raises(ParameterError) as exc:
        parse_quantity("3 m", "kg", source="f.toml", key="chassis.mass")
    message = str(exc.value)
    for part in ("f.toml", "chassis.mass", "3 m", "kg"):
        assert part in message
    with pytest.raises(ParameterError, match="boolean"):
        parse_quantity(True, "")


def test_atomic_file_write_replaces_whole_file(tmp_path):
    path = atomic_write_text(tmp_path / "a.txt", "one")
    atomic_write_text(path, "two")
    assert path.read_text() == "two"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]  # no temporary left


def test_outputs_get_normal_permissions(tmp_path):
    import os

    mask = os.umask(0o022)
    try:
        path = atomic_write_text(tmp_path / "a.txt", "x")
        with atomic_output_dir(tmp_path / "folder") as tmp:
            (tmp / "b.txt").write_text("y")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "folder").stat().st_mode & 0o777 == 0o755


def test_failed_run_leaves_the_old_folder_and_no_temporary(tmp_path):
    target = tmp_path / "report"
    with atomic_output_dir(target) as tmp:
        (tmp / "x.txt").write_text("good")
    with pytest.raises(RuntimeError), atomic_output_dir(target) as tmp:
        (tmp / "x.txt").write_text("half")
        raise RuntimeError("simulated failure")
    assert (target / "x.txt").read_text() == "good"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]
