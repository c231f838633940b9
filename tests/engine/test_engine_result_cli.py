"""EngineResult (xarray with units, netCDF, plots, drivetrain interface) and the CLI group."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import typer
import xarray as xr
from typer.testing import CliRunner

import drivetrain

ROOT = Path(drivetrain.__file__).resolve().parent


@pytest.mark.slow
def test_dataset_has_si_units_and_drivetrain_interface(tip_in_three):
    r = tip_in_three
    ds = r.dataset
    for name in ("torque", "intake_manifold_pressure", "cylinder_pressure", "turbo_speed",
                 "compressor_mass_flow", "burned_fraction", "cylinder_temperature", "imep"):
        assert "units" in ds[name].attrs, name
    assert ds["torque"].attrs["units"] == "N*m"
    assert ds["intake_manifold_pressure"].attrs["units"] == "Pa"
    assert ds["cylinder_pressure"].dims == ("time", "cylinder")
    t, torque = r.torque_series()
    assert np.array_equal(t, r.time) and np.array_equal(torque, r.torque)
    torque[0] = 1e9  # a copy: the result is unchanged
    assert r.torque[0] != 1e9
    assert np.all(np.diff(r.crank_angle) > 0)
    assert np.allclose(np.diff(np.degrees(r.crank_angle)), 1.0)  # uniform crank-angle grid
    xb = ds["burned_fraction"].values
    assert xb.min() >= -1e-12 and xb.max() <= 1.0 + 1e-9
    assert "torque" in repr(r) and "three-cylinder" in repr(r)


@pytest.mark.slow
def test_netcdf_roundtrip(tip_in_three, tmp_path):
    path = tip_in_three.to_netcdf(tmp_path / "r.nc")
    back = xr.open_dataset(path)
    np.testing.assert_array_equal(back["torque"].values, tip_in_three.torque)
    assert back["turbo_speed"].attrs["units"] == "rad/s"
    assert back.attrs["engine"] == "three-cylinder"
    back.close()


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["torque", "manifold", "turbo", "pressure", "pv", "spectrum"])
def test_plots_return_figures(tip_in_three, kind):
    from matplotlib.figure import Figure

    fig = tip_in_three.plot(kind)
    assert isinstance(fig, Figure)
    assert fig.axes


@pytest.mark.slow
def test_unknown_plot_kind(tip_in_three):
    with pytest.raises(ValueError, match="unknown plot kind"):
        tip_in_three.plot("nope")


def _engine_cli() -> typer.Typer:
    # load the command module by path, so that the test does not depend on the other CLI groups
    spec = importlib.util.spec_from_file_location("engine_cmd_under_test",
                                                  ROOT / "cli" / "engine_cmd.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    app = typer.Typer()
    module.register(app)
    return app


@pytest.mark.slow
def test_cli_tip_in_and_steady(tmp_path):
    app = _engine_cli()
    runner = CliRunner()
    out = tmp_path / "tip"
    res = runner.invoke(app, ["engine", "tip-in", "three-cylinder", "--speed", "2000rpm",
                              "--duration", "0.8", "--t-tip", "0.3", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["engine"] == "three-cylinder"
    for name in ("engine.nc", "torque.csv", "summary.json", "torque.png", "manifold.png"):
        assert (out / name).is_file(), name
    torque = np.loadtxt(out / "torque.csv", delimiter=",", skiprows=1)
    assert torque.shape[1] == 2 and torque.shape[0] == summary["samples"]
    res = runner.invoke(app, ["engine", "steady", "three-cylinder", "--speed", "1000 rpm",
                              "--cycles", "2", "--out", str(tmp_path / "st"), "--json"])
    assert res.exit_code == 0, res.output
    summary = json.loads(res.stdout)
    assert summary["dominant_order"] == pytest.approx(1.5)
    assert (tmp_path / "st" / "spectrum.csv").is_file()


def test_cli_reports_user_errors(tmp_path):
    runner = CliRunner()
    app = _engine_cli()
    res = runner.invoke(app, ["engine", "tip-in", str(tmp_path / "missing.toml"), "--out",
                              str(tmp_path / "x")])
    assert res.exit_code == 2
    assert "no such file or built-in engine" in res.output
    res = runner.invoke(app, ["engine", "steady", "--speed", "1000 kg", "--out",
                              str(tmp_path / "y")])
    assert res.exit_code == 2
    assert "wrong dimension" in res.output
    assert not (tmp_path / "y").exists()
