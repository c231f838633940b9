"""A saved sweep keeps the vehicle it was computed with (issue 17): it loads when the vehicle
file has moved, and when the file was edited it warns (path, hash then and now) and still uses the
values the data were computed with (before: a moved file failed to load, an edited one loaded
silently with the new values, c4 = 10119 although the data were computed with 3373)."""

from __future__ import annotations

import hashlib
import warnings

import numpy as np
import pytest

import drivetrain
from drivetrain.vehicles import load_vehicle
from drivetrain.vehicles.embedded import VehicleFileWarning

C4 = 'stiffness = "3373 N*m/rad"'


@pytest.fixture(scope="module")
def reference_text() -> str:
    path = load_vehicle("reference-6cyl").path
    assert path is not None
    text = path.read_text(encoding="utf-8")
    assert text.count(C4) == 1
    return text


def _sweep(vehicle: str):
    from drivetrain.sweep import run

    return run({"vehicle": vehicle, "seed": 2, "design": {"method": "sobol", "samples": 32},
                "parameters": {"c2": {"dist": "lognormal", "rel_sd": 0.1},
                               "c4": {"dist": "lognormal", "rel_sd": 0.1}},
                "evaluate": [{"kind": "modal", "use_case": "shuffle=1:1"}]})


@pytest.fixture
def saved(tmp_path, reference_text):
    car = tmp_path / "car" / "my-car.toml"
    car.parent.mkdir()
    car.write_text(reference_text, encoding="utf-8")
    result = _sweep(str(car))
    return car, result, result.to_netcdf(tmp_path / "sweep.nc")


def test_the_sweep_records_the_file_and_its_hash(saved):
    car, result, _ = saved
    embedded = result.embedded_vehicle
    assert embedded.path == str(car.absolute())
    assert embedded.sha256 == hashlib.sha256(car.read_bytes()).hexdigest()
    assert embedded.vehicle["c4"] == pytest.approx(3373.0)


def test_a_moved_vehicle_file_still_loads_with_the_values_computed_with(saved, tmp_path):
    car, result, path = saved
    car.rename(tmp_path / "elsewhere.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # moving is no reason to warn
        loaded = drivetrain.load_result(path)
    assert loaded == result
    assert loaded.problem.vehicle["c4"] == pytest.approx(3373.0)
    assert loaded.quantiles("shuffle") == result.quantiles("shuffle")
    assert loaded.local_prediction("shuffle") == result.local_prediction("shuffle")


def test_an_edited_vehicle_file_warns_and_the_stored_values_are_used(saved):
    car, result, path = saved
    car.write_text(car.read_text(encoding="utf-8").replace(C4, 'stiffness = "10119 N*m/rad"'),
                   encoding="utf-8")
    assert load_vehicle(car)["c4"] == pytest.approx(10119.0)  # the file really says otherwise
    then = result.embedded_vehicle.sha256
    now = hashlib.sha256(car.read_bytes()).hexdigest()
    with pytest.warns(VehicleFileWarning) as record:
        loaded = drivetrain.load_result(path)
    message = str(record[0].message)
    assert str(car.absolute()) in message and then[:12] in message and now[:12] in message
    assert "computed with" in message
    assert loaded.problem.vehicle["c4"] == pytest.approx(3373.0)
    assert loaded == result
    # the edit matters: the edited file's vehicle has other eigenfrequencies
    from drivetrain.modal import modal_analysis

    edited = modal_analysis(load_vehicle(car), 1).frequencies_hz
    kept = modal_analysis(loaded.problem.vehicle, 1).frequencies_hz
    assert not np.allclose(edited, kept, rtol=1e-3)
    assert loaded.local_prediction("shuffle") == result.local_prediction("shuffle")


def test_a_file_saved_before_vehicles_were_embedded_still_loads(saved, tmp_path):
    import xarray as xr

    _, result, path = saved
    with xr.open_dataset(path) as ds:
        old = ds.load()
    del old.attrs["state_embedded_vehicle"]
    old.to_netcdf(tmp_path / "old.nc")
    loaded = drivetrain.load_result(tmp_path / "old.nc")  # the vehicle read from its path
    np.testing.assert_array_equal(loaded.values("shuffle"), result.values("shuffle"))
    assert loaded.problem.vehicle["c4"] == pytest.approx(3373.0)


def test_a_relative_vehicle_path_loads_from_another_folder(tmp_path, monkeypatch, reference_text):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "my-car.toml").write_text(reference_text, encoding="utf-8")
    monkeypatch.chdir(tmp_path / "run")
    result = _sweep("my-car.toml")
    path = result.to_netcdf(tmp_path / "sweep.nc")
    (tmp_path / "other").mkdir()
    monkeypatch.chdir(tmp_path / "other")  # "my-car.toml" names no file here
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert drivetrain.load_result(path) == result
