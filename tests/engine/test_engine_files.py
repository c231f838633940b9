"""Engine files through the vehicles' machinery: the pydantic schema reproduces every parameter of
the built-in six-cylinder as computed independently from the TOML text (a hand-written table of
unit factors, not pint), errors in the vehicles' ParameterError style, the registry (data
folder, derived three-cylinder, entry-point group ``drivetrain.engines``, in-memory cache), and
the engine speed at the API in rad/s or with units."""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.engine import load_parameters, manoeuvres, parameters
from drivetrain.engine.gas import GasModel
from drivetrain.engine.parameters import BUILTIN_FILES, DATA_DIR
from drivetrain.engine.turbocharger import CompressorMap, TurbineMap
from drivetrain.errors import ParameterError
from drivetrain.io.toml_files import Registry

SIX_FILE = BUILTIN_FILES["six-cylinder"]
TEXT = SIX_FILE.read_text(encoding="utf-8")
DATA = tomllib.loads(TEXT)

# SI factor of every unit written in six-cylinder.toml, by definition (BIPM SI brochure; bar =
# 1e5 Pa, l = 1e-3 m^3, rpm = 2 pi / 60 rad/s, deg = pi / 180 rad).
FACTORS = {
    "mm": 1e-3, "cm": 1e-2, "m": 1.0, "kg": 1.0, "bar": 1e5, "kPa": 1e3, "MJ/kg": 1e6, "K": 1.0,
    "bar*s/m": 1e5, "bar*s^2/m^2": 1e5, "l": 1e-3, "W": 1.0, "kg*m^2": 1.0, "cm^2": 1e-4,
    "mm^2": 1e-6, "s": 1.0, "1/bar": 1e-5, "1/(bar*s)": 1e-5, "kg/s": 1.0, "kg/m^3": 1.0,
    "rpm": math.pi / 30.0,
}
DEG = math.pi / 180.0


def si(text: str, *, angle_in_deg: bool = False) -> float:
    """``"84 mm"`` -> 0.084 with the table above; ``"7 deg"`` -> rad (or deg if asked)."""
    number, unit = text.split(" ", 1)
    if unit == "deg":
        return float(number) if angle_in_deg else float(number) * DEG
    return float(number) * FACTORS[unit]


def pipe(name: str) -> dict:
    p = DATA["pipes"][name]
    return {"length": si(p["length"]), "diameter": si(p["diameter"]),
            "wall_temperature": si(p["wall_temperature"]),
            "friction": p.get("friction_multiplier", 1.0),
            "heat_transfer": p.get("heat_transfer_multiplier", 1.0), "roughness": 0.0,
            "cells": p.get("cells", 0)}


def valves(name: str) -> dict:
    v = DATA[name]
    return {"count": v["count"], "diameter": si(v["diameter"]), "max_lift": si(v["max_lift"]),
            "opens": si(v["opens"], angle_in_deg=True) % 720.0,
            "closes": si(v["closes"], angle_in_deg=True) % 720.0,
            "profile_exponent": v["profile_exponent"], "lift_ratio": tuple(v["lift_ratio"]),
            "cd_forward": tuple(v["cd_forward"]), "cd_reverse": tuple(v["cd_reverse"])}


def expected_six() -> dict:
    """Every field of the six-cylinder's EngineParameters, from the TOML text."""
    g, c, f, w, fr = (DATA[k] for k in ("geometry", "combustion", "fuel", "wall_heat_transfer",
                                       "friction"))
    vol, ic, th, tc, bc, num = (DATA[k] for k in ("volumes", "intercooler", "throttle",
                                                 "turbocharger", "boost_control", "numerics"))
    return {
        "name": "six-cylinder", "description": DATA["meta"]["description"],
        "source": str(SIX_FILE), "cylinders": 6, "firing_order": (1, 5, 3, 6, 2, 4),
        "crank": {"bore": 0.084, "stroke": si(g["stroke"]), "rod_length": si(g["connecting_rod"]),
                  "compression_ratio": 10.2, "oscillating_mass": 0.65},
        "crankcase_pressure": 1e5,
        "intake_valves": valves("intake_valves"), "exhaust_valves": valves("exhaust_valves"),
        "combustion": {
            "wiebe": {"start": -15.0, "duration": 55.0, "a": c["wiebe_a"], "m": c["wiebe_m"]},
            "start_retard_per_pressure": 6.0 / 1e5,  # deg per bar -> deg per Pa
            "retard_reference_pressure": 1e5, "air_fuel_equivalence": 1.0},
        # the gas model of the fuel as written, built by its own constructor
        "gas": GasModel.for_fuel(hydrogen_carbon=f["hydrogen_carbon_ratio"],
                                 oxygen_carbon=f["oxygen_carbon_ratio"],
                                 lower_heating_value=44.0e6),
        "wall_heat": {"head_area_factor": w["head_area_factor"],
                      "piston_area_factor": w["piston_area_factor"], "head_temperature": 500.0,
                      "piston_temperature": 550.0, "liner_temperature": 420.0,
                      "polytropic_exponent": w["polytropic_exponent"], "multiplier": 1.0},
        "friction": {"constant": 0.4e5, "peak_pressure_factor": fr["peak_pressure_factor"],
                     "speed_factor": 0.06e5, "speed_squared_factor": 0.0009e5},
        "ambient_pressure": 101325.0, "ambient_temperature": 298.15,
        "air_filter_loss": 3000.0, "air_filter_reference_flow": 0.25,
        "compressor_outlet_volume": si(vol["compressor_outlet"]),
        "intercooler": {"effectiveness": ic["effectiveness"], "coolant_temperature": 303.0,
                        "pressure_loss": 1e4, "reference_mass_flow": 0.25,
                        "reference_density": 2.0},
        "intercooler_outlet_volume": si(vol["intercooler_outlet"]),
        "charge_pipe": pipe("charge"),
        "throttle": {"diameter": 0.068, "closed_angle": si(th["closed_angle"]),
                     "leakage_area": si(th["leakage_area"]),
                     "opening_points": tuple(th["opening"]),
                     "discharge_coefficients": tuple(th["discharge_coefficient"]),
                     "pedal_points": tuple(th["pedal"]),
                     "opening_for_pedal": tuple(th["pedal_opening"]), "time_constant": 0.03},
        "plenum_volume": 2.0e-3, "intake_runner": pipe("intake_runner"),
        "exhaust_runner": pipe("exhaust_runner"),
        "exhaust_path_cylinders": ((1, 2, 3), (4, 5, 6)),
        "collector_volume": si(vol["exhaust_collector"]), "exhaust_path": pipe("exhaust_path"),
        "turbine_outlet_volume": si(vol["turbine_outlet"]), "downpipe": pipe("downpipe"),
        "tail_effective_area": 17e-4,
        "turbocharger": {
            "compressor": CompressorMap.from_csv(DATA_DIR / tc["compressor_map"]),
            "turbine": TurbineMap.from_csv(DATA_DIR / tc["turbine_map"]),
            "inertia": 3.5e-5, "friction_power": 200.0,
            "reference_speed": 100000 * math.pi / 30, "initial_speed": 18000 * math.pi / 30,
            "minimum_speed": 5000 * math.pi / 30, "wastegate_area": 5e-4,
            "controller": {"proportional_gain": 3e-5, "integral_gain": 8e-5,
                           "feedforward": 0.0, "time_constant": 0.05, "pedal_start": 0.6,
                           "speed_points": tuple(si(s) for s in bc["speed"]),
                           "target_pressure": tuple(si(p) for p in bc["target_pressure"])}},
        "numerics": {"cell_length": 0.075, "cfl": num["cfl"], "max_crank_step": 2 * DEG,
                     "output_step": 1 * DEG, "limiter": "vanleer"},
        "sources": tuple(DATA["meta"]["sources"]),
    }


def assert_matches(actual: object, expected: object, where: str) -> None:
    """``actual`` equals ``expected`` field by field (every field of every dataclass compared;
    floats to 1e-14 relative, the rounding of the unit conversion; arrays exactly)."""
    if isinstance(expected, dict):
        fields = {f.name for f in dataclasses.fields(actual)}
        assert fields == set(expected), f"{where}: fields {fields ^ set(expected)} not compared"
        for name, value in expected.items():
            assert_matches(getattr(actual, name), value, f"{where}.{name}")
    elif dataclasses.is_dataclass(expected):
        assert type(actual) is type(expected), where
        assert_matches(actual, {f.name: getattr(expected, f.name)
                                for f in dataclasses.fields(expected)}, where)
    elif isinstance(expected, np.ndarray):
        assert actual.dtype == expected.dtype and np.array_equal(actual, expected), where
    elif isinstance(expected, tuple):
        assert isinstance(actual, tuple) and len(actual) == len(expected), where
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_matches(a, e, f"{where}[{i}]")
    elif isinstance(expected, float):
        assert isinstance(actual, float), f"{where}: {type(actual).__name__}"
        assert actual == pytest.approx(expected, rel=1e-14, abs=0.0), where
    else:
        assert type(actual) is type(expected) and actual == expected, (where, actual, expected)


def test_six_cylinder_equals_the_toml_text_field_by_field():
    assert_matches(load_parameters("six-cylinder"), expected_six(), "six")


def test_three_cylinder_is_listed_loadable_and_cached():
    assert parameters.builtin_engines()[:2] == ("six-cylinder", "three-cylinder")
    three = load_parameters("three-cylinder")
    assert three.cylinders == 3 and three.name == "three-cylinder"
    # parsed built-ins are handed out again from the in-memory cache
    assert load_parameters("six-cylinder") is load_parameters("six-cylinder")


def test_the_between_process_cache_round_trips_and_survives_damage(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(parameters, "_PARSED", {})
    fresh = load_parameters("six-cylinder")
    folder = tmp_path / "drivetrain" / "engines"
    entries = list(folder.glob("six-cylinder-*.pickle"))
    assert len(entries) == 1
    monkeypatch.setattr(parameters, "_PARSED", {})
    cached = load_parameters("six-cylinder")
    assert cached is not fresh and cached == fresh
    assert_matches(cached, expected_six(), "six")  # against the TOML text, read another way
    entries[0].write_bytes(b"damaged")
    monkeypatch.setattr(parameters, "_PARSED", {})
    assert load_parameters("six-cylinder") == fresh
    # another content of the file or of a map it reads gives another entry: never stale
    path = BUILTIN_FILES["six-cylinder"]
    raw = path.read_bytes()
    key = parameters._disk_cache_file(path, raw)
    assert key != parameters._disk_cache_file(path, raw.replace(b"84", b"85", 1))
    real = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda p: real(p) + b"\n"
                        if p.name == "turbine-map.csv" else real(p))
    assert parameters._disk_cache_file(path, raw) != key


def test_a_user_engine_file_is_never_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    user = _copy(tmp_path)
    assert parameters._disk_cache_file(user, user.read_bytes()) is None
    load_parameters(user)
    assert not (tmp_path / "cache" / "drivetrain" / "engines").exists()


def test_a_cached_engine_loads_without_pint_in_a_fresh_process(tmp_path):
    import os
    import subprocess
    import sys

    code = ("import sys\nfrom drivetrain.engine import load_engine\n"
            "load_engine('three-cylinder')\nprint('pint' in sys.modules)\n")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    env.pop("DRIVETRAIN_NO_CACHE", None)
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True, env=env).stdout.split()[-1] for _ in range(2)]
    assert runs == ["True", "False"]  # parsed with pint once, then from the cache


def _copy(tmp_path: Path, old: str = "", new: str = "", name: str = "engine.toml") -> Path:
    text = TEXT.replace('"compressor-map.csv"', f'"{DATA_DIR / "compressor-map.csv"}"')
    text = text.replace('"turbine-map.csv"', f'"{DATA_DIR / "turbine-map.csv"}"')
    if old:
        text, n = re.subn(old, new, text, count=1, flags=re.M)
        assert n == 1, old
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("old, new, key, value, expected, reason", [
    # the vehicles' wording for unknown and missing keys, at the dotted key of a nested table
    (r'^length = "0.5 m"', 'lenght = "0.5 m"', "pipes.charge.lenght", "0.5 m", None,
     "unknown key (check the spelling)"),
    (r"^compression_ratio = 10.2", "compression_ratio = 45", "geometry.compression_ratio", 45,
     "a number within 1.5 .. 40", "outside the physical range 1.5 .. 40"),
    (r"^cfl = 0.95", "cfl = 1.5", "numerics.cfl", 1.5, "a number within -inf .. 1",
     "outside the physical range"),
    (r'^pressure = "101.325 kPa"', 'pressure = "101.325 kg"', "ambient.pressure", "101.325 kg",
     "Pa", "wrong dimension"),
    (r'^reference_speed = "100000 rpm"', 'reference_speed = "100000 N*m"',
     "turbocharger.reference_speed", "100000 N*m", "rad/s", "wrong dimension"),
    (r'^connecting_rod = "144.35 mm"', 'connecting_rod = "40 mm"', "geometry.connecting_rod",
     "40 mm", None, "longer than the crank radius"),
    (r'^limiter = "vanleer"', 'limiter = "superbee"', "numerics.limiter", "superbee", None,
     "'vanleer'"),
    (r"^path_cylinders = .*$", "path_cylinders = [[1, 2, 3], [4, 5]]",
     "exhaust.path_cylinders", [[1, 2, 3], [4, 5]], "non-empty lists naming each cylinder 1..6 "
     "once", "must split the cylinders 1..6 into paths"),
    (r"^cylinders = 6", "cylinders = true", "geometry.cylinders", True, None, "integer"),
    (r'^speed = \["800 rpm"', 'speed = ["800 N"', "boost_control.speed", None, "rad/s",
     "entry 0 ('800 N'): wrong dimension"),
    (r'^compressor_map = .*$', 'compressor_map = "no-such-map.csv"',
     "turbocharger.compressor_map", "no-such-map.csv", "a CSV map file", "no such map file"),
])
def test_errors_name_file_key_value_unit_and_reason(tmp_path, old, new, key, value, expected,
                                                    reason):
    path = _copy(tmp_path, old, new)
    with pytest.raises(ParameterError) as info:
        load_parameters(path)
    err = info.value
    assert err.source == str(path) and err.key == key
    if value is not None:
        assert err.value == value
    if expected is not None:
        assert err.expected == expected
    assert reason in err.reason
    message = str(err)
    assert message.startswith(f"{path}: key '{key}'") and "\n" not in message


@pytest.mark.parametrize("content, reason", [
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", "not a UTF-8 text file (byte 0x89 at offset 0)"),
    ("[meta]\nname = 'Motor für Prüfstand'\n".encode("latin-1"), "not a UTF-8 text file"),
    (b"[meta]\x00\n", "not a text file (it contains NUL bytes)"),
])
def test_binary_and_non_utf8_files_are_refused_in_one_line(tmp_path, content, reason):
    path = tmp_path / "engine.toml"
    path.write_bytes(content)
    with pytest.raises(ParameterError) as info:
        load_parameters(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and reason in message and "engine file" in message
    assert "\n" not in message


def test_folder_and_unknown_name(tmp_path):
    with pytest.raises(ParameterError, match="is a folder, not an? engine file"):
        load_parameters(tmp_path)
    with pytest.raises(ParameterError) as info:
        load_parameters("five-cylinder")
    assert str(info.value).startswith(
        "unknown engine 'five-cylinder'; known: six-cylinder, three-cylinder")


class _EntryPoint:
    def __init__(self, name: str, path: Path) -> None:
        self.name, self.path = name, path

    def load(self) -> str:
        return str(self.path)


def test_entry_point_engines_are_listed_and_loaded_by_name(tmp_path, monkeypatch):
    path = _copy(tmp_path, r'^name = "six-cylinder"', 'name = "rig-engine"', name="rig.toml")
    path.write_text(path.read_text().replace('intake_plenum = "2.0 l"', 'intake_plenum = "3 l"'))
    from importlib import metadata

    real = metadata.entry_points

    def entry_points(**kw):
        if kw.get("group") == parameters.ENTRY_POINT_GROUP:
            return [_EntryPoint("rig-engine", path)]
        return real(**kw)

    monkeypatch.setattr(metadata, "entry_points", entry_points)
    monkeypatch.setattr(parameters, "REGISTRY", Registry(
        "engine", "drivetrain.engine", parameters.ENTRY_POINT_GROUP, derived=("three-cylinder",)))
    assert parameters.builtin_engines() == ("six-cylinder", "three-cylinder", "rig-engine")
    rig = load_parameters("rig-engine")
    assert rig.name == "rig-engine" and rig.plenum_volume == pytest.approx(3e-3, rel=1e-15)
    assert load_parameters("rig-engine") is rig  # cached like the package's own


# ------------------------------------------------------------------------------------------------
# engine speed at the API: rad/s, or a quantity with units; speed_rpm deprecated
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("make", [manoeuvres.tip_in, manoeuvres.steady])
def test_speed_rpm_still_works_with_a_deprecation_warning(make):
    with pytest.warns(DeprecationWarning, match="speed_rpm") as record:
        old = make(speed_rpm=2000.0)
    assert record[0].filename == __file__  # the warning points at the caller's line
    assert old.speeds == make(speed="2000 rpm").speeds
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        make(speed=209.0)  # no warning on the new way
        make()


@settings(max_examples=40, deadline=None)
@given(rpm=st.floats(min_value=100.0, max_value=20000.0, allow_nan=False))
def test_speed_with_units_equals_rad_s_by_definition(rpm):
    omega = rpm * 2.0 * math.pi / 60.0
    for make in (manoeuvres.tip_in, manoeuvres.steady):
        by_units = make(speed=f"{rpm!r} rpm").speeds[0]
        assert by_units == pytest.approx(omega, rel=1e-14)
        assert make(speed=omega).speeds[0] == omega
        from drivetrain.units import registry

        assert make(speed=registry().Quantity(rpm, "rpm")).speeds[0] == pytest.approx(
            omega, rel=1e-14)


def test_engine_methods_take_speed_in_rad_s_or_with_units(monkeypatch):
    from drivetrain.engine import Engine, load_engine

    seen = []
    monkeypatch.setattr(Engine, "simulate", lambda self, m, **kw: seen.append(m) or m)
    engine = load_engine("three-cylinder")
    engine.tip_in(speed="1500 rpm", duration=1.0)
    engine.steady(speed=1500 * math.pi / 30, cycles=2)
    with pytest.warns(DeprecationWarning) as record:
        engine.tip_in(speed_rpm=1500, duration=1.0)
    assert record[0].filename == __file__
    with pytest.raises(ParameterError, match="either"):
        engine.steady(1500, speed="1500 rpm")
    assert [m.speeds[0] for m in seen] == pytest.approx([1500 * math.pi / 30] * 3, rel=1e-14)
    with pytest.raises(ParameterError, match="rad/s"):
        engine.steady(speed="1500 N*m")


@pytest.mark.parametrize("typed, rpm", [("2000", 2000.0), ("2000 rpm", 2000.0),
                                        ("2000rpm", 2000.0), ("209.4 rad/s", 209.4 * 30 / math.pi)])
def test_cli_speed_bare_number_is_rpm(typed, rpm):
    from drivetrain.cli.engine_cmd import _speed

    assert _speed(typed, "--speed") == pytest.approx(rpm * 2 * math.pi / 60, rel=1e-14)


def test_cli_speed_errors_name_the_flag():
    from drivetrain.cli.engine_cmd import _speed

    with pytest.raises(ParameterError) as info:
        _speed("1000 kg", "--speed")
    assert info.value.key == "--speed" and "wrong dimension" in info.value.reason
