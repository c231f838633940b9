"""The FMI 2.0 co-simulation FMU (``drivetrain export fmu``) against the native simulation.

* FMPy's ``validate_fmu`` reports nothing; the model description declares every variable's SI
  unit and the interface of the issue;
* FMPy runs it (in a process of its own, ``fmu_runner.py``); the outputs equal the native
  ``simulate`` of the same input (a torque held over each communication step: a callable torque
  with ``coupling_step`` equal to the step) to 1e-6;
* communication steps of 1 ms to 50 ms give the same result within the integrator's tolerance;
* a constant engine torque on a changed grade: once the shuffle has decayed the sideshaft torques
  satisfy d'Alembert on the chain's inertias (rigid motion);
* parameters the master sets take effect: the run equals the native run of the vehicle with those
  values; a start without the package names what is missing.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest

pytest.importorskip("pythonfmu")
pytest.importorskip("fmpy")

from drivetrain.fmu import build_fmu  # noqa: E402
from drivetrain.simulation import CompiledSolver, TipIn, TorqueInput, simulate  # noqa: E402
from drivetrain.vehicles import load_vehicle  # noqa: E402

RUNNER = Path(__file__).with_name("fmu_runner.py")
CAR = load_vehicle("reference-6cyl")
V0, T0, T1, SWITCH, END = 5.0, 20.0, 150.0, 0.1, 1.0
STEPS = (0.001, 0.005, 0.01, 0.025, 0.05)
OUTPUTS = ["engine_speed", "wheel_speed", "vehicle_speed", "vehicle_acceleration", "c7.torque",
           "c8.torque", "c7.twist"]


def torque_step(t, omega=0.0):
    return T0 if t < SWITCH - 1e-9 else T1


# T0 until 0.0995 s, T1 from 0.1 s: FMPy samples it at the communication points, all of which
# lie outside the ramp between (a table without repeated times: no input event)
TORQUE_INPUT = {"engine_torque": [[0.0, T0], [0.0995, T0], [SWITCH, T1], [END, T1]]}


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fmu")
    base = build_fmu("reference-6cyl", 1, folder / "car.fmu", initial_vehicle_speed=V0)
    return {"base": base, "folder": folder}


@pytest.fixture(scope="module")
def runs(fmus):
    """Every FMPy run of this module, in one process."""
    spec = [{"fmu": str(fmus["base"]), "step": dt, "stop": END, "input": TORQUE_INPUT,
             "outputs": OUTPUTS} for dt in STEPS]
    spec.append({"fmu": str(fmus["base"]), "step": 0.005, "stop": END, "input": TORQUE_INPUT,
                 "outputs": OUTPUTS, "start_values": {"c7": 7260.0, "c8": 7260.0, "j2": 0.2,
                                                      "initial_vehicle_speed": 8.0}})
    # constant torque, then 2 % downhill more: the car accelerates as one body
    spec.append({"fmu": str(fmus["base"]), "step": 0.01, "stop": 4.0,
                 "input": {"engine_torque": [[0.0, 100.0], [0.495, 100.0], [0.5, 100.0],
                                           [4.0, 100.0]],
                           "grade": [[0.0, 0.0], [0.495, 0.0], [0.5, -0.02], [4.0, -0.02]]},
                 "outputs": OUTPUTS, "start_values": {"initial_vehicle_speed": 10.0}})
    # the anti-jerk controller inside, switched on by the master (a 10 ms raster, 5 ms steps)
    hold = float(TipIn(gear=1, vehicle_speed=V0).prepare(CAR).steady.torque)
    spec.append({"fmu": str(fmus["base"]), "step": 0.005, "stop": 1.5,
                 "input": {"engine_torque": [[0.0, hold], [0.5, hold], [0.52, 150.0],
                                             [1.5, 150.0]]},
                 "outputs": OUTPUTS, "start_values": {"anti_jerk.gain": 5.0}})
    spec.append({"fmu": str(fmus["base"]), "step": 0.01, "stop": 0.05, "block": "drivetrain",
                 "input": TORQUE_INPUT, "outputs": ["engine_speed"]})
    folder = fmus["folder"]
    (folder / "spec.json").write_text(json.dumps(spec))
    done = subprocess.run([sys.executable, str(RUNNER), str(folder / "spec.json"),
                           str(folder / "out.npz")], capture_output=True, text=True,
                          timeout=600, check=False)
    assert (folder / "out.npz").is_file(), done.stderr[-3000:]
    data = dict(np.load(folder / "out.npz"))
    return [{k.split("_", 1)[1]: v for k, v in data.items() if k.startswith(f"run{i}_")}
            for i in range(len(spec))]


def native(step, vehicle=CAR, v0=V0, function=torque_step, duration=END):
    return simulate(vehicle, TipIn(gear=1, vehicle_speed=v0,
                                   torque=TorqueInput.from_callable(function),
                                   duration=duration, sample_rate=1.0 / step),
                    CompiledSolver(coupling_step=step))


def _compare(run, sim, tol=1e-6):
    pairs = {"engine_speed": sim.dataset["engine_speed"].values,
             "vehicle_speed": sim.dataset["vehicle_speed"].values,
             "vehicle_acceleration": sim.dataset["acceleration"].values,
             "c7.torque": sim.spring_torque("c7"), "c8.torque": sim.spring_torque("c8"),
             "c7.twist": sim.dataset["twist"].sel(spring="c7").values}
    np.testing.assert_allclose(run["time"], sim.time, atol=1e-9)
    for name, ref in pairs.items():
        err = np.max(np.abs(run[name] - ref))
        assert err <= tol * max(np.max(np.abs(ref)), 1e-3), (name, err)


def test_model_description_validates_and_declares_the_interface(fmus):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus["base"])) == []
    md = read_model_description(str(fmus["base"]))
    var = {v.name: v for v in md.modelVariables}
    for name, causality, unit in [
            ("engine_torque", "input", "N*m"), ("grade", "input", "rad"),
            ("engine_speed", "output", "rad/s"), ("wheel_speed", "output", "rad/s"),
            ("vehicle_speed", "output", "m/s"), ("vehicle_acceleration", "output", "m/s^2"),
            ("c7.torque", "output", "N*m"), ("c7.twist", "output", "rad"),
            ("j2", "parameter", "kg*m^2"), ("c7", "parameter", "N*m/rad"),
            ("c7.damping", "parameter", "N*m*s/rad"), ("c3", "parameter", "N*m/rad"),
            ("initial_vehicle_speed", "parameter", "m/s")]:
        assert var[name].causality == causality and var[name].unit == unit, name
    assert var["c7"].variability == "fixed"
    assert float(var["c3"].start) == CAR.values["c3"][0]  # the value of the engaged gear
    springs = CAR.network(1).spring_names
    assert all(f"{s}.torque" in var and f"{s}.twist" in var for s in springs)
    assert {u.name for u in md.unitDefinitions} >= {"N*m", "rad/s", "m/s^2", "kg*m^2"}


def test_the_build_is_deterministic(fmus, tmp_path):
    again = build_fmu("reference-6cyl", 1, tmp_path / "again.fmu", initial_vehicle_speed=V0)
    with zipfile.ZipFile(fmus["base"]) as a, zipfile.ZipFile(again) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
    assert Path(again).read_bytes() == Path(fmus["base"]).read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("step", [0.001, 0.05])
def test_fmu_equals_native_simulation(runs, step):
    run = runs[STEPS.index(step)]
    assert str(run["error"]) == "", run["log"]
    _compare(run, native(step))


@pytest.mark.slow
def test_communication_steps_agree_within_the_tolerance(runs):
    ref = runs[0]
    for i, step in enumerate(STEPS[1:], start=1):
        run = runs[i]
        idx = np.searchsorted(ref["time"], run["time"] - 1e-9)
        np.testing.assert_allclose(ref["time"][idx], run["time"], atol=1e-9)
        for name in ("engine_speed", "vehicle_acceleration", "c7.torque"):
            scale = np.max(np.abs(ref[name]))
            # the integrator's rtol 1e-6, restarted at every communication point (measured: 3e-8)
            assert np.max(np.abs(run[name] - ref[name][idx])) < 1e-6 * scale, (step, name)


@pytest.mark.slow
def test_parameters_set_by_the_master_take_effect(runs):
    run = runs[len(STEPS)]
    assert str(run["error"]) == "", run["log"]
    assert run["vehicle_speed"][0] == pytest.approx(8.0, abs=1e-9)
    tuned = CAR.with_values({"c7": 7260.0, "c8": 7260.0, "j2": 0.2})
    _compare(run, native(0.005, vehicle=tuned, v0=8.0))
    default = runs[STEPS.index(0.005)]
    assert np.max(np.abs(run["c7.torque"] - default["c7.torque"])) > 10.0


@pytest.mark.slow
def test_sideshaft_torques_satisfy_dalembert_on_a_constant_torque(runs):
    """Rigid motion after the shuffle has decayed: the sideshafts carry the engine torque
    through the ratio less the inertia torque of every body upstream of them,
    ``tau_c7 + tau_c8 = T u - J_up a_w``, ``J_up = 2 E_kin / w_w^2`` of the inertias but the
    rims in the rigid-body motion (every speed in proportion to the wheel speed)."""
    from drivetrain.simulation import DrivetrainModel, steady_state

    run = runs[len(STEPS) + 1]
    assert str(run["error"]) == "", run["log"]
    model = DrivetrainModel.from_vehicle(CAR, 1)
    steady = steady_state(model, vehicle_speed=10.0, torque=100.0)
    net = model.network
    zs, ws, iv = model.slices()
    body = net.inertia_map @ steady.y[ws]
    w_wheel = float(np.mean(model.wheel_map @ steady.y[ws]))
    rims = [net.inertia_names.index(w) for w in CAR.wheel_nodes]
    keep = np.ones(body.size, dtype=bool)
    keep[rims] = False
    j_up = float(np.sum(net.inertia[keep] * body[keep] ** 2)) / w_wheel**2
    ratio = float(model.engine_speed(steady.y)) / w_wheel
    t = run["time"]
    late = t > 3.0
    alpha = np.gradient(run["wheel_speed"], t)
    lhs = (run["c7.torque"] + run["c8.torque"])[late]
    rhs = (100.0 * ratio - j_up * alpha)[late]
    inertia_term = np.max(np.abs(j_up * alpha[late]))
    assert inertia_term > 0.5  # the car does accelerate
    assert np.max(np.abs(lhs - rhs)) < 0.02 * inertia_term + 1e-3 * 100.0 * ratio
    # before the grade changes: the steady state carries T u exactly
    early = t < 0.45
    np.testing.assert_allclose((run["c7.torque"] + run["c8.torque"])[early], 100.0 * ratio,
                               rtol=1e-6)


@pytest.mark.slow
def test_the_anti_jerk_controller_inside_equals_the_native_closed_loop(runs, fmus):
    """``anti_jerk.gain`` set by the master: the FMU (5 ms communication steps) runs the
    controller on its own 10 ms raster and equals ``simulate_controlled`` with the same
    controller (1e-6)."""
    from fmpy import read_model_description

    from drivetrain.simulation.control import SpeedDifferenceDamper, simulate_controlled

    run = runs[len(STEPS) + 2]
    assert str(run["error"]) == "", run["log"]
    md = {v.name: v for v in read_model_description(str(fmus["base"])).modelVariables}
    ratio = float(md["anti_jerk.ratio"].start)
    assert float(md["anti_jerk.gain"].start) == 0.0 and md["anti_jerk.gain"].unit == "N*m*s/rad"
    tip = TipIn(gear=1, vehicle_speed=V0, torque=150.0, duration=1.5, sample_rate=200.0)
    sim = simulate_controlled(CAR, tip, SpeedDifferenceDamper(5.0, ratio, 0.01, 1))
    _compare(run, sim)
    # and it damps: the swing after the tip-in is far smaller than without the controller
    t = run["time"]
    late = t > 0.7
    open_loop = simulate(CAR, tip).dataset["acceleration"].values
    assert np.ptp(run["vehicle_acceleration"][late]) < 0.3 * np.ptp(open_loop[late])


@pytest.mark.slow
def test_a_start_without_the_package_names_what_is_missing(runs):
    run = runs[-1]
    assert "Failed to instantiate" in str(run["error"])
    log = str(run["log"])
    assert "this FMU runs the Python package 'drivetrain'" in log
    assert "No module named 'drivetrain" in log


def test_model_description_of_a_nonlinear_build(tmp_path):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = build_fmu("reference-6cyl", 2, tmp_path / "nl.fmu", nonlinear="c6",
                     initial_vehicle_speed=8.0)
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        config = json.loads(z.read("resources/drivetrain_fmu.json"))
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    assert config["nonlinear"] == "c6" and config["gear"] == 2
    assert root.get("modelName") == "Drivetrain"
    md = read_model_description(str(path))
    c3 = next(v for v in md.modelVariables if v.name == "c3")
    assert float(c3.start) == CAR.values["c3"][1]


# -- drivetrain export fmu ----------------------------------------------------------------------

def _export(args, cwd, monkeypatch):
    from typer.testing import CliRunner

    from drivetrain.cli import app

    monkeypatch.chdir(cwd)
    return CliRunner().invoke(app, ["export", "fmu", *args])


def test_export_fmu_writes_a_valid_fmu(tmp_path, monkeypatch):
    from fmpy.validation import validate_fmu

    res = _export(["--gear", "2", "--nonlinear", "c6", "--speed", "8", "-o", "car.fmu"],
                  tmp_path, monkeypatch)
    assert res.exit_code == 0, res.output
    assert "wrote car.fmu" in res.output
    assert validate_fmu(str(tmp_path / "car.fmu")) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["car.fmu"]


@pytest.mark.parametrize("args, words", [
    (["--gear", "9"], "key '--gear' = 9: gear 9 does not exist"),
    (["--nonlinear", "c99"], "key '--nonlinear' = 'c99':"),
    (["--speed", "-3"], "key '--speed' = -3.0: must be positive"),
    (["-o", "car.zip"], "key '--out' = 'car.zip': unknown file type (expected .fmu)"),
    (["nosuchcar"], "unknown vehicle 'nosuchcar'"),
])
def test_export_fmu_bad_input_exits_2_with_one_line(tmp_path, monkeypatch, args, words):
    argv = args if "-o" in args else [*args, "-o", "car.fmu"]
    res = _export(argv, tmp_path, monkeypatch)
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], res.output
    assert list(tmp_path.iterdir()) == []


def test_export_fmu_without_pythonfmu_says_what_is_missing(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pythonfmu", None)  # import pythonfmu -> ImportError
    res = _export(["-o", "car.fmu"], tmp_path, monkeypatch)
    assert res.exit_code == 2
    assert res.output.strip().splitlines() == [
        "error: building an FMU needs the Python package 'pythonfmu', which cannot be "
        "imported: install it (pip install pythonfmu)"]
    assert list(tmp_path.iterdir()) == []


# -- a clutch element: the clutch_engagement input ----------------------------------------------

@pytest.fixture(scope="module")
def clutch_runs(fmus):
    """The FMU with the clutch c3 active: engagement 1 throughout, and 0.15 from 0.3 s."""
    folder = fmus["folder"]
    path = build_fmu("reference-6cyl", 1, folder / "clutch.fmu", nonlinear="c3",
                     initial_vehicle_speed=V0)
    times = [0.0, 0.0995, 0.1, 0.2995, 0.3, END]
    torque = [T0, T0, T1, T1, T1, T1]
    spec = [{"fmu": str(path), "step": 0.005, "stop": END, "outputs": OUTPUTS + ["c3.torque"],
             "input": {"engine_torque": [list(p) for p in zip(times, torque, strict=True)],
                       "clutch_engagement": [[t, e] for t, e in zip(
                           times, engagement, strict=True)]}}
            for engagement in ([1.0] * 6, [1.0, 1.0, 1.0, 1.0, 0.15, 0.15])]
    (folder / "clutch.json").write_text(json.dumps(spec))
    done = subprocess.run([sys.executable, str(RUNNER), str(folder / "clutch.json"),
                           str(folder / "clutch.npz")], capture_output=True, text=True,
                          timeout=600, check=False)
    assert (folder / "clutch.npz").is_file(), done.stderr[-3000:]
    data = dict(np.load(folder / "clutch.npz"))
    return path, [{k.split("_", 1)[1]: v for k, v in data.items() if k.startswith(f"run{i}_")}
                  for i in range(len(spec))]


@pytest.mark.slow
def test_clutch_fmu_equals_native_simulation_with_its_events(clutch_runs):
    """The non-linear clutch (a Jenkins element with stick and slip events) fully engaged:
    the FMU equals the native run of the same vehicle."""
    from fmpy import read_model_description

    path, runs_ = clutch_runs
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert names["clutch_engagement"].causality == "input" and names[
        "clutch_engagement"].unit == "1"
    run = runs_[0]
    assert str(run["error"]) == "", run["log"]
    _compare(run, native(0.005, vehicle=CAR.with_nonlinear_elements("c3")))


@pytest.mark.slow
def test_a_lowered_engagement_makes_the_clutch_slip_at_its_kinetic_capacity(clutch_runs):
    """Engagement 0.15 under 150 N*m: the clutch never carries more than its static capacity
    1.2 x 0.15 x 600 N*m; once the shuffle has let it break away for good it slips at its
    kinetic capacity 0.15 x 600 N*m (Coulomb) while the engine flares against the wheels."""
    _, runs_ = clutch_runs
    full, low = runs_
    t = low["time"]
    before = t < 0.3 - 1e-9
    np.testing.assert_allclose(low["c3.torque"][before], full["c3.torque"][before], rtol=1e-12)
    after = t > 0.3
    assert np.max(np.abs(low["c3.torque"][after])) <= 1.2 * 0.15 * 600.0 * (1 + 1e-6)
    slip = t > 0.5
    np.testing.assert_allclose(low["c3.torque"][slip], 0.15 * 600.0, rtol=1e-3)
    ratio_low = low["engine_speed"] / low["wheel_speed"]
    ratio_full = full["engine_speed"] / full["wheel_speed"]
    assert ratio_low[-1] > ratio_full[-1] + 2.0  # the engine runs away from the gearbox


# -- wheel brakes: the brake_torque input -------------------------------------------------------

BRAKES = '''
[brakes]
max_torque = "1500 N*m"
pad_stiffness = "200 kN*m/rad"
pad_damping = "632 N*m*s/rad"
static_to_kinetic = 1.2
source = "test values"
'''


@pytest.fixture(scope="module")
def brake_run(fmus):
    """A vehicle file with [brakes] (the FMU carries the file): steady 15 m/s in 2nd gear, from
    0.3 s no engine torque and 600 N*m on each braked rim."""
    from drivetrain.simulation import DrivetrainModel, steady_state

    folder = fmus["folder"]
    car_file = folder / "braked.toml"
    reference = Path(load_vehicle("reference-6cyl").path)
    car_file.write_text(reference.read_text(encoding="utf-8") + BRAKES, encoding="utf-8")
    path = build_fmu(str(car_file), 2, folder / "braked.fmu", initial_vehicle_speed=15.0)
    car = load_vehicle(car_file)
    hold = steady_state(DrivetrainModel.from_vehicle(car, 2), vehicle_speed=15.0).torque
    times = [0.0, 0.295, 0.3, 3.0]
    spec = [{"fmu": str(path), "step": 0.01, "stop": 3.0, "outputs": OUTPUTS,
             "input": {"engine_torque": [[t, v] for t, v in zip(times, [hold, hold, 0.0, 0.0],
                                                                 strict=True)],
                       "brake_torque": [[t, v] for t, v in zip(times, [0.0, 0.0, 600.0, 600.0],
                                                                strict=True)]}}]
    (folder / "brake.json").write_text(json.dumps(spec))
    done = subprocess.run([sys.executable, str(RUNNER), str(folder / "brake.json"),
                           str(folder / "brake.npz")], capture_output=True, text=True,
                          timeout=600, check=False)
    assert (folder / "brake.npz").is_file(), done.stderr[-3000:]
    data = dict(np.load(folder / "brake.npz"))
    return car, path, {k.split("_", 1)[1]: v for k, v in data.items() if k.startswith("run0_")}


@pytest.mark.slow
def test_brakes_decelerate_the_car_as_one_body(brake_run):
    """Released brakes: the steady state holds (no acceleration). Braked with ``T_b`` per rim
    and no engine torque, once the shuffle has decayed the car decelerates as one rigid body,
    ``a = -(n T_b / r + F_road(v)) / (m_eq + J_eq / r^2)`` (:mod:`drivetrain.simulation.braking`),
    ``F_road`` the road load at the speed reached (the level-road torque that holds it, through
    the ratio)."""
    from fmpy import read_model_description

    from drivetrain.simulation import DrivetrainModel, steady_state
    from drivetrain.simulation.braking import rigid_rim_inertia

    car, path, run = brake_run
    names = {v.name: v for v in read_model_description(str(path)).modelVariables}
    assert names["brake_torque"].causality == "input" and names["brake_torque"].unit == "N*m"
    assert str(run["error"]) == "", run["log"]
    t = run["time"]
    assert np.max(np.abs(run["vehicle_acceleration"][t < 0.29])) < 1e-6
    model = DrivetrainModel.from_vehicle(car, 2)
    r = model.radius
    m_eq = model.vehicle.equivalent_mass
    j_eq = rigid_rim_inertia(model)
    n = len(car.brakes.rims or car.wheel_nodes)
    for ti in (2.0, 2.5, 3.0):
        i = int(np.argmin(np.abs(t - ti)))
        v = float(run["vehicle_speed"][i])
        steady = steady_state(model, vehicle_speed=v)
        ratio = float(model.engine_speed(steady.y)) / float(np.mean(model.wheel_map @ steady.y[
            model.slices()[1]]))
        road = steady.torque * ratio / r
        expected = -(n * 600.0 / r + road) / (m_eq + j_eq / r**2)
        # the average over the last shuffle period (about 0.2 s) removes its residue
        window = (t > ti - 0.2) & (t <= ti)
        assert np.mean(run["vehicle_acceleration"][window]) == pytest.approx(expected, rel=0.02)
