"""``drivetrain response`` (JSON keys, files, exit code 2), excitation tables with units, the
order coefficients of an engine torque and the on-disk spectrum cache."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.errors import ParameterError
from drivetrain.response import TableExcitation, order_coefficients
from drivetrain.response.cache import cached_engine_coefficients, parameter_hash
from drivetrain.response.excitation import EngineExcitation

runner = CliRunner()


def test_cli_json_keys_and_values():
    res = runner.invoke(app, ["response", "--gear", "5", "--order", "1.5", "--excitation",
                              "100 N*m", "--damping", "zeta=0.05", "--rpm", "600:6000:10",
                              "--element", "c7", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert {"rpm", "orders", "gears", "response", "peaks"} <= set(data)
    assert data["orders"] == [1.5] and data["gears"] == [5]
    amp = data["response"]["5"]["1.5"]["amplitude_nm"]
    assert list(amp) == ["c7"]
    assert len(amp["c7"]) == len(data["rpm"])
    assert data["rpm"][0] == 600.0 and data["rpm"][-1] == 6000.0
    assert all(set(p) >= {"element", "rpm", "amplitude_nm", "mode_label"} for p in data["peaks"])
    # the highest peak is the DMF resonance crossed by the 1.5th order: 60 f / 1.5 rpm
    top = max(data["peaks"], key=lambda p: p["amplitude_nm"])
    assert top["mode_label"] == "DMF"
    from drivetrain.modal import modal_analysis
    from drivetrain.vehicles import load_vehicle

    f = modal_analysis(load_vehicle("reference-6cyl"), 5).frequencies_hz[1]
    assert top["rpm"] == pytest.approx(60 * f / 1.5, rel=0.02)  # damped peak near the crossing


def test_cli_pure_modal_amplitude_is_the_stiffness_torque():
    res = runner.invoke(app, ["response", "--order", "1.5", "--damping", "zeta=0.05",
                              "--rpm", "1000:1000:1", "--json", "--no-refine"])
    data = json.loads(res.stdout)
    from drivetrain.response import chain_system
    from drivetrain.vehicles import load_vehicle

    system = chain_system(load_vehicle("reference-6cyl"), 5, "zeta=0.05")
    w = 1.5 * 1000 * math.pi / 30
    q = np.linalg.solve(system.stiffness - w**2 * system.mass + 1j * w * system.damping_matrix,
                        100.0 * system.force)
    c7 = system.network.spring_names.index("c7")
    expect = system.network.stiffness[c7] * abs(system.network.twist_map[c7] @ q)
    assert data["response"]["5"]["1.5"]["amplitude_nm"]["c7"][0] == pytest.approx(expect,
                                                                                 rel=1e-12)


def test_cli_writes_files(tmp_path):
    out = tmp_path / "resp"
    res = runner.invoke(app, ["response", "--order", "1.5", "--rpm", "600:3000:50",
                              "--element", "c7", "-o", str(out)])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == [".drivetrain-output", "map_c7.png", "order_cuts.png", "response.json",
                     "response.nc"]
    import xarray as xr

    with xr.open_dataset(out / "response.nc") as ds:
        assert ds["torque_amplitude"].attrs["units"] == "N*m"


@pytest.mark.parametrize("args", [["--damping", "zeta=2"], ["--rpm", "a:b"],
                                  ["--element", "c99"], ["--excitation", "100 kg"],
                                  ["--boundary", "free"], ["--gear", "9"]])
def test_cli_bad_input_exits_2_with_one_line(args):
    res = runner.invoke(app, ["response", *args])
    assert res.exit_code == 2
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1


def test_csv_table_with_units(tmp_path):
    path = tmp_path / "exc.csv"
    path.write_text("order,speed [rpm],amplitude [kN*m],phase [deg]\n"
                    "1.5,1000,0.12,30\n1.5,2000,0.08,90\n3,1000,0.05,0\n3,2000,0.05,0\n")
    table = TableExcitation.from_file(path)
    ph = table.phasors([1.5], np.array([1000.0, 1500.0, 2000.0]))[0]
    assert ph[0] == pytest.approx(120.0 * np.exp(1j * math.radians(30)), rel=1e-12)
    assert abs(ph[1]) == pytest.approx(100.0, rel=1e-12)
    assert np.angle(ph[1]) == pytest.approx(math.radians(60), rel=1e-12)
    with pytest.raises(ParameterError, match="order 2"):
        table.phasors([2.0], np.array([1000.0]))


def test_toml_table_and_load_interpolation(tmp_path):
    path = tmp_path / "exc.toml"
    path.write_text('[[order]]\norder = 1.5\nload = 0.5\nspeed = ["1000 rpm", "2000 rpm"]\n'
                    'amplitude = ["50 N*m", "50 N*m"]\nphase = ["0 deg", "0 deg"]\n'
                    '[[order]]\norder = 1.5\nload = 1.0\nspeed = ["1000 rpm", "2000 rpm"]\n'
                    'amplitude = ["150 N*m", "150 N*m"]\nphase = ["0 deg", "0 deg"]\n')
    table = TableExcitation.from_file(path, load=0.75)
    assert abs(table.phasors([1.5], np.array([1500.0]))[0, 0]) == pytest.approx(100.0)
    with pytest.raises(ParameterError, match="several loads"):
        TableExcitation.from_file(path)


def test_table_errors_name_the_file(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("order,speed,amplitude [N*m]\n1.5,1000,3\n")
    with pytest.raises(ParameterError, match="bad.csv.*unit"):
        TableExcitation.from_file(path)


def test_order_coefficients_of_a_known_signal():
    theta = np.linspace(3.0, 3.0 + 3 * 4 * np.pi, 30001)
    torque = 80.0 + 30.0 * np.cos(1.5 * theta + 0.3) + 5.0 * np.cos(3 * theta - 1.0)
    coef = order_coefficients(theta, torque, [0.0, 1.5, 3.0])
    np.testing.assert_allclose(coef, [80.0, 30.0 * np.exp(0.3j), 5.0 * np.exp(-1.0j)],
                               rtol=1e-5, atol=1e-5)
    from drivetrain.engine import order_spectrum

    spec = order_spectrum(theta, torque, 3)
    assert abs(coef[1]) == pytest.approx(spec.amplitude(1.5), rel=1e-9)


@dataclass(frozen=True)
class _Params:
    name: str
    scale: float
    table: np.ndarray


class _Run:
    def __init__(self, rpm, scale):
        self.crank_angle = np.linspace(0.0, 12 * np.pi, 4001)
        self.torque = scale * rpm / 1000 * np.cos(1.5 * self.crank_angle)


class _FakeEngine:
    """Stands in for the thermodynamic engine: a known torque, and a call counter."""

    def __init__(self, scale=10.0):
        self.parameters = _Params("fake", scale, np.arange(3.0))
        self.name = "fake"
        self.calls = 0

    def steady(self, speed, pedal, cycles):
        self.calls += 1
        return _Run(speed * 30.0 / np.pi, self.parameters.scale * pedal)  # speed in rad/s


def test_engine_spectrum_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("DRIVETRAIN_CACHE_DIR", str(tmp_path))
    engine = _FakeEngine()
    grid = np.array([1000.0, 2000.0])
    first = cached_engine_coefficients(engine, [1.5], grid, 1.0, 3)
    assert engine.calls == 2
    second = cached_engine_coefficients(engine, [1.5], grid, 1.0, 3)
    assert engine.calls == 2  # read from disk
    np.testing.assert_array_equal(first, second)
    np.testing.assert_allclose(np.abs(first[0]), [10.0, 20.0], rtol=1e-4)  # resampling
    assert len(list((tmp_path / "spectra").glob("*.nc"))) == 1
    other = _FakeEngine(scale=11.0)
    cached_engine_coefficients(other, [1.5], grid, 1.0, 3)
    assert other.calls == 2  # other parameters, other key
    exc = EngineExcitation(engine, grid_rpm=grid)
    assert abs(exc.phasors([1.5], np.array([1500.0]))[0, 0]) == pytest.approx(15.0, rel=1e-4)
    assert parameter_hash(engine.parameters) != parameter_hash(other.parameters)


def test_engine_spectrum_of_edited_engine_code_is_computed_again(tmp_path, monkeypatch):
    # the key holds the engine model's source: spectra of the old code are never returned
    monkeypatch.setenv("DRIVETRAIN_CACHE_DIR", str(tmp_path))
    engine = _FakeEngine()
    grid = np.array([1000.0])
    cached_engine_coefficients(engine, [1.5], grid, 1.0, 3)
    cached_engine_coefficients(engine, [1.5], grid, 1.0, 3)
    assert engine.calls == 1
    import drivetrain.response.cache as cache

    edited = hashlib.sha256(b"an edited engine model").hexdigest()
    assert cache.engine_source_key() != edited
    monkeypatch.setattr(cache, "engine_source_key", lambda: edited)
    cached_engine_coefficients(engine, [1.5], grid, 1.0, 3)
    assert engine.calls == 2
    assert len(list((tmp_path / "spectra").glob("*.nc"))) == 2


def test_cli_linearised_boundary_and_modification():
    args = ["response", "--order", "1.5", "--rpm", "1000:1000:1", "--json", "--element",
            "c7", "--boundary", "linearised"]
    orig = json.loads(runner.invoke(app, args).stdout)
    mod1 = json.loads(runner.invoke(app, [*args, "--modify", "mod1"]).stdout)
    assert orig["boundary"] == "linearised"
    # paper mod1 lowers the 1000 rpm sideshaft torque of the 1.5th order (§4.5, Figure 14)
    def c7(data):
        return data["response"]["5"]["1.5"]["amplitude_nm"]["c7"][0]

    assert c7(mod1) < 0.8 * c7(orig)


def test_engine_excitation_from_text():
    from drivetrain.response import parse_excitation

    exc = parse_excitation("engine:three-cylinder:0.5")
    assert isinstance(exc, EngineExcitation)
    assert exc.pedal == 0.5 and exc.engine.cylinders == 3
    with pytest.raises(ParameterError):
        parse_excitation("engine:three-cylinder:2")
