"""The non-linear elements of the reference vehicle file (DMF arc-spring stages with friction,
clutch on c3, final-drive backlash): the linear analyses and the paper calibration unchanged,
the simulation with them active, the bad-input errors of the vehicle file."""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.simulation import CompiledSolver, DrivetrainModel, TipIn, simulate
from drivetrain.simulation.initial import steady_state
from drivetrain.simulation.linearise import linearise
from drivetrain.simulation.torque import TorqueInput
from drivetrain.vehicles import load_vehicle
from drivetrain.vehicles.loader import vehicle_from_dict


@pytest.fixture(scope="module")
def plain():
    return load_vehicle("reference-6cyl")


@pytest.fixture(scope="module")
def full(plain):
    return plain.with_nonlinear_elements()


def _data() -> dict:
    path = resources.files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"
    return tomllib.loads(path.read_text(encoding="utf-8"))


def test_the_linear_analyses_see_the_fitted_chain(plain, full):
    for gear in range(1, plain.n_gears + 1):
        for a, b in ((plain.network(gear), full.network(gear)),
                     (plain.simplified(gear), full.simplified(gear))):
            np.testing.assert_array_equal(a.stiffness, b.stiffness)
            np.testing.assert_array_equal(a.damping, b.damping)
            np.testing.assert_array_equal(a.mass_matrix(), b.mass_matrix())
    # the DMF's first stage is the fitted c2 = 844.4 N*m/rad (the paper-table calibration)
    c2 = next(s for s in full.network(1).springs if s.name == "c2")
    a, t = np.array(c2.curve_angle), np.array(c2.curve_torque)
    i = int(np.flatnonzero(a == 0.0)[0])
    assert (t[i + 1] - t[i]) / (a[i + 1] - a[i]) == pytest.approx(844.4, rel=1e-12)
    assert (t[i] - t[i - 1]) / (a[i] - a[i - 1]) == pytest.approx(844.4, rel=1e-12)
    assert full.linear_state == ("c2: stage around zero twist, friction branch ignored; "
                                 "c3: clutch locked; c6: backlash contact engaged; "
                                 "tire: relaxation ignored (the linearised slip of eq. (4))")
    assert plain.linear_state == "all springs linear"


def test_a_modification_scales_the_curve_with_the_stiffness(full):
    soft = full.modify("c2*=0.5")
    c2 = next(s for s in soft.network(1).springs if s.name == "c2")
    ref = next(s for s in full.network(1).springs if s.name == "c2")
    np.testing.assert_allclose(c2.curve_torque, 0.5 * np.array(ref.curve_torque), rtol=1e-15)


@pytest.mark.parametrize("method", ["rk43", "dopri5"])
def test_tip_in_with_all_elements(full, method):
    res = simulate(full, TipIn(gear=1, vehicle_speed=5.0, torque=150.0, duration=2.0),
                   CompiledSolver(method=method))
    ds = res.dataset
    # clutch (c3) locked throughout: its torque is far below 1.2 x 600 N*m; the final drive
    # stays on its drive flank; the DMF friction branch slips and sticks
    state = ds["friction_state"].sel(friction_spring="c3").values
    assert np.all(state == 2)
    assert np.all(ds["lash_contact"].sel(lash_spring="c6").values == 1)
    dmf = ds["friction_state"].sel(friction_spring="c2").values
    assert {1, 2} <= set(np.unique(dmf))
    # the DMF friction torque never exceeds its (static = kinetic here) capacity
    model = res.model
    z = ds["twist"].sel(spring="c2").values
    c2 = model.springs[model.network.spring_names.index("c2")]
    curve = np.interp(z, c2.curve_angle, c2.curve_torque)  # inside the end stops
    assert np.all(np.abs(z) < c2.curve_angle[-1])
    tau_d = c2.damping * model.G[model.network.spring_names.index("c2")] @ ds["speed"].values.T
    branch = ds["spring_torque"].sel(spring="c2").values - curve - tau_d
    cap = ds["friction_capacity"].sel(friction_spring="c2").values
    assert np.all(np.abs(branch) <= cap * (1 + 1e-9) + 1e-9)
    assert res.dataset.attrs["n_events"] < 40


@pytest.mark.parametrize("method", ["rk43", "dopri5"])
def test_tip_out_crosses_the_backlash_without_chattering(full, method):
    model = DrivetrainModel.from_vehicle(full, 2)
    steady = steady_state(model, vehicle_speed=10.0, torque=120.0)
    torque = TorqueInput.step(0.1, 120.0, -60.0, 0.02)
    out = CompiledSolver(method=method).solve(steady.model, steady.y, torque,
                                              np.linspace(0.0, 1.0, 1001))
    contact = out.modes[:, 0]
    assert contact[0] == 1 and -1 in contact  # from the drive to the coast flank
    first_gap = int(np.argmax(contact == 0))
    assert first_gap > 100  # after the tip-out
    # a handful of impacts, not a cascade of events, and no collapse of the step (the log
    # names the element of every event: c6 is mode 0; the DMF's stage knees and friction
    # switches are events too)
    assert int(np.sum(out.event_codes[:, 0] == 0)) < 60
    assert out.stats["n_rejected"] < 0.1 * out.stats["n_steps"]


def test_linearise_states_its_assumptions(full):
    full = full.with_nonlinear_elements("c2", "c3", "c6")  # the springs, no tire relaxation
    model = DrivetrainModel.from_vehicle(full, 1)
    steady = steady_state(model, vehicle_speed=5.0)
    lin = linearise(steady.model, steady.y)
    assert "c6: backlash contact engaged" in lin.dataset.attrs["assumed_states"]
    assert lin.dataset.attrs["not_linearisable"] == "none"
    # the same frequencies as the linear model (contact engaged, clutch locked, stage 1)
    plain_model = DrivetrainModel.from_vehicle(full.linear_elements(), 1)
    plain_lin = linearise(plain_model, steady_state(plain_model, vehicle_speed=5.0).y)
    np.testing.assert_allclose(lin.frequencies_hz, plain_lin.frequencies_hz, rtol=1e-9)
    y = steady.y.copy()
    y[model.network.spring_names.index("c6")] = 0.0  # the middle of the gap
    inside = linearise(steady.model, y)
    assert inside.dataset.attrs["not_linearisable"] == "c6 (inside the backlash gap)"


@pytest.mark.parametrize(("edit", "key"), [
    (lambda d: d["springs"]["c2"]["characteristic"].__setitem__(
        "torque", ["0 N*m", "300 N*m", "1031.63 N*m", "3649.6 N*m"]), "characteristic.torque"),
    (lambda d: d["springs"]["c3"]["clutch"].__setitem__("engagement", [0.0, 1.5]),
     "clutch.engagement"),
    (lambda d: d["springs"]["c2"].__setitem__("lash", "0.1 deg"), "c2.lash"),
    (lambda d: d["springs"]["c6"].__setitem__("lash", "0.1 kg"), "c6.lash"),
    (lambda d: d["springs"]["c2"]["characteristic"].__setitem__("friction_node", "nowhere"),
     "friction_node"),
])
def test_bad_element_data_is_refused_naming_the_key(edit, key):
    data = _data()
    edit(data)
    with pytest.raises(ParameterError) as info:
        vehicle_from_dict(data, source="car.toml").with_nonlinear_elements()
    text = str(info.value)
    assert "car.toml" in text and key in text and "\n" not in text
