"""State-space models (``drivetrain.response.state_space``) against independent solutions.

* frequency response ``C (i w I - A)^-1 B + D``: equal to the forced response and to a harmonic
  solve ``(K - w^2 M + i w C) q = k_e`` built here from the network's matrices, to 1e-10;
* step response: equal to the compiled non-linear time integration of the same model (the chain
  with rims fixed: exactly linear, so to the integrator's tolerance), and for the linearised
  boundary to a small torque step on the full model from its steady state (an O(step) error,
  halved with the step);
* bad input: unknown names list the valid ones, an unknown gear is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.response import forced_response
from drivetrain.response.statespace import linear_model, state_space
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")


def freqresp(sys, omega):
    """``C (i w I - A)^-1 B + D`` of every output for the first input, shape (S, p)."""
    a, b, c, d = (np.asarray(x) for x in (sys.A, sys.B, sys.C, sys.D))
    out = []
    for w in omega:
        x = np.linalg.solve(1j * w * np.eye(a.shape[0]) - a, b[:, 0])
        out.append(c @ x + d[:, 0])
    return np.array(out)


def harmonic_solve(gear, damping_elements, omega):
    """Spring torques of a unit engine torque on the chain, from the network's matrices."""
    net = CAR.network(gear).grounded(CAR.wheel_nodes)
    m, k = net.mass_matrix(), net.stiffness_matrix()
    c = net.damping_matrix() if damping_elements else 0.0 * m
    f = net.node_map(CAR.engine.torque_node)
    g, ck, dk = net.twist_map, net.stiffness, net.damping
    out = []
    for w in omega:
        q = np.linalg.solve(k - w**2 * m + 1j * w * c, f)
        out.append((ck + 1j * w * dk) * (g @ q))
    return np.array(out)


@pytest.mark.parametrize("gear", [1, 5])
def test_chain_frequency_response_equals_forced_response_and_harmonic_solve(gear):
    orders = [1.5, 3.0]
    rpm = np.array([700.0, 1300.0, 2500.0, 5200.0])
    res = forced_response(CAR, gear, orders=orders, rpm=rpm, excitation="1 N*m", refine=False)
    ds = res.dataset.isel(gear=0)
    springs = [str(s) for s in ds["spring"].values]
    sys = state_space(CAR, gear, outputs=springs)
    assert sys.output_labels == springs
    for i, o in enumerate(orders):
        omega = o * rpm * math.pi / 30
        h = freqresp(sys, omega)
        phasor = (ds["torque_amplitude"].isel(order=i).values
                  * np.exp(1j * ds["torque_phase"].isel(order=i).values))
        scale = np.max(np.abs(phasor))
        assert np.max(np.abs(h - phasor)) < 1e-10 * scale
        ref = harmonic_solve(gear, True, omega)
        assert np.max(np.abs(h - ref)) < 1e-10 * np.max(np.abs(ref))
    # python-control's own evaluation agrees with the matrices
    w = 2 * math.pi * 12.0
    np.testing.assert_allclose(np.asarray(sys(1j * w))[:, 0], freqresp(sys, [w])[0],
                               rtol=1e-12)


def test_chain_modal_damping_and_speed_outputs():
    """Modal damping (no element dampers): the spring torques follow the forced response; the
    crank speed is ``i w`` times its angle (both outputs of the same state)."""
    rpm = np.array([900.0, 1800.0])
    res = forced_response(CAR, 3, orders=[1.5], rpm=rpm, excitation="1 N*m", refine=False,
                          damping="zeta=0.05")
    ds = res.dataset.isel(gear=0, order=0)
    sys = state_space(CAR, 3, damping="zeta=0.05", outputs=["c7", "j2.speed", "j2.angle"])
    omega = 1.5 * rpm * math.pi / 30
    h = freqresp(sys, omega)
    phasor = (ds["torque_amplitude"].sel(spring="c7").values
              * np.exp(1j * ds["torque_phase"].sel(spring="c7").values))
    np.testing.assert_allclose(h[:, 0], phasor, rtol=1e-10)
    np.testing.assert_allclose(h[:, 1], 1j * omega * h[:, 2], rtol=1e-12)


def test_linearised_frequency_response_equals_forced_response():
    rpm0 = 2000.0
    orders = [0.25, 1.5, 3.0]
    res = forced_response(CAR, 3, orders=orders, rpm=[rpm0], boundary="linearised",
                          operating_rpm=[rpm0], excitation="1 N*m", refine=False)
    ds = res.dataset.isel(gear=0, rpm=0)
    springs = [str(s) for s in ds["spring"].values]
    sys = state_space(CAR, 3, boundary="linearised", operating_rpm=rpm0, outputs=springs)
    omega = np.array(orders) * rpm0 * math.pi / 30
    h = freqresp(sys, omega)
    phasor = ds["torque_amplitude"].values * np.exp(1j * ds["torque_phase"].values)
    assert np.max(np.abs(h - phasor)) < 1e-10 * np.max(np.abs(phasor))


def test_linearised_matrix_is_the_derivative_of_the_compiled_model():
    """``A`` against central differences of the compiled right-hand side at the steady state
    (independent of the analytic Jacobian), ``B`` against the difference in the torque."""
    from drivetrain.simulation import DrivetrainModel, TorqueInput, steady_state

    lin = linear_model(CAR, 2, boundary="linearised", operating_rpm=1500.0)
    model = DrivetrainModel.from_vehicle(CAR, 2)
    steady = steady_state(model, engine_speed=1500.0 * math.pi / 30)
    t0 = steady.torque
    y0 = steady.y

    def f(y, torque=t0):
        return steady.model.rhs(0.0, y, TorqueInput.constant(torque))

    cols = []
    for i in range(y0.size):
        h = 1e-6 * max(abs(y0[i]), 1e-3)
        e = np.zeros(y0.size)
        e[i] = h
        cols.append((f(y0 + e) - f(y0 - e)) / (2 * h))
    fd = np.array(cols).T
    scale = np.max(np.abs(lin.a), axis=1, keepdims=True)
    assert np.max(np.abs(fd - lin.a) / scale) < 1e-6
    db = (f(y0, t0 + 1.0) - f(y0, t0 - 1.0)) / 2.0
    np.testing.assert_allclose(lin.b[:, 0], db, rtol=1e-9, atol=1e-12 * np.max(np.abs(db)))


def test_chain_step_response_equals_time_integration():
    """A torque step on the chain at rest (rims fixed, linear springs): the compiled integrator
    at rtol 1e-10 against the exact step response of the state-space model."""
    import control

    from drivetrain.simulation import CompiledSolver, DrivetrainModel, TorqueInput

    torque = 50.0
    model = DrivetrainModel.from_vehicle(CAR, 1, rims="fixed")
    t = np.linspace(0.0, 0.4, 401)
    out = CompiledSolver(rtol=1e-10, atol_torque=1e-9, atol_speed=1e-10).solve(
        model, np.zeros(model.ny), TorqueInput.constant(torque), t)
    zs, ws, _ = model.slices()
    z, w = out.y[:, zs], out.y[:, ws]
    sim_c7 = model.stiffness[6] * z[:, 6] + model.damping[6] * (w @ model.G[6])
    sim_crank = w @ model.k_eng
    sys = state_space(CAR, 1, outputs=["c7", "engine_speed"])
    step = control.step_response(sys * torque, T=t)
    y = np.asarray(step.outputs).reshape(2, -1)
    assert np.max(np.abs(y[0] - sim_c7)) < 1e-6 * np.max(np.abs(sim_c7))
    assert np.max(np.abs(y[1] - sim_crank)) < 1e-6 * np.max(np.abs(sim_crank))


def test_linearised_step_response_is_the_small_step_limit_of_the_full_model():
    """A torque step of dT on the full model (tires, vehicle) from its steady state: the
    deviation over dT approaches the linear step response, the error shrinking with dT
    (first order: it halves with the step)."""
    import control

    from drivetrain.simulation import CompiledSolver, DrivetrainModel, TorqueInput, steady_state

    rpm0 = 2000.0
    model = DrivetrainModel.from_vehicle(CAR, 3)
    steady = steady_state(model, engine_speed=rpm0 * math.pi / 30)
    t = np.linspace(0.0, 0.5, 501)
    sys = state_space(CAR, 3, boundary="linearised", operating_rpm=rpm0,
                      outputs=["c7", "vehicle_speed"])
    ref = np.asarray(control.step_response(sys, T=t).outputs).reshape(2, -1)
    solver = CompiledSolver(rtol=1e-10, atol_torque=1e-8, atol_speed=1e-11)
    errors = []
    for dt in (4.0, 2.0):
        out = solver.solve(steady.model, steady.y, TorqueInput.constant(steady.torque + dt), t)
        zs, ws, iv = model.slices()
        dz = out.y[:, zs] - steady.y[zs]
        dw = out.y[:, ws] - steady.y[ws]
        c7 = (model.stiffness[6] * dz[:, 6] + model.damping[6] * (dw @ model.G[6])) / dt
        dv = (out.y[:, iv] - steady.y[iv]) / dt
        errors.append(max(np.max(np.abs(c7 - ref[0])) / np.max(np.abs(ref[0])),
                          np.max(np.abs(dv - ref[1])) / np.max(np.abs(ref[1]))))
    assert errors[0] < 1e-3
    assert 1.6 < errors[0] / errors[1] < 2.5


@settings(max_examples=10, deadline=None)
@given(st.integers(1, 6), st.floats(0.5, 400.0))
def test_static_gain_is_the_static_twist(gear, torque):
    """At w = 0 the chain carries the engine torque statically: every spring in the torque path
    carries ``T`` times its ratio to the crank (d'Alembert, no inertia torque)."""
    net = CAR.network(gear).grounded(CAR.wheel_nodes)
    sys = state_space(CAR, gear, outputs=list(net.spring_names))
    gain = np.asarray(sys.dcgain()).reshape(-1) * torque
    q = np.linalg.solve(net.stiffness_matrix(), net.node_map(CAR.engine.torque_node) * torque)
    np.testing.assert_allclose(gain, net.stiffness * (net.twist_map @ q), rtol=1e-9,
                               atol=1e-9 * torque)


def test_scipy_form_has_the_same_matrices():
    a = state_space(CAR, 2, outputs=["c5", "c7.twist"])
    b = state_space(CAR, 2, outputs=["c5", "c7.twist"], form="scipy")
    for x, y in ((a.A, b.A), (a.B, b.B), (a.C, b.C), (a.D, b.D)):
        np.testing.assert_array_equal(np.asarray(x), y)


@pytest.mark.parametrize("kwargs, key, words", [
    ({"outputs": ["c77"]}, "outputs", "valid outputs: c1, c1.twist"),
    ({"outputs": ["vehicle_acceleration"]}, "outputs", "valid outputs:"),
    ({"inputs": ["throttle"]}, "inputs", "valid inputs: engine_torque, j1.torque"),
    ({"outputs": ["c7", "c7"]}, "outputs", "twice"),
    ({"boundary": "rigid"}, "boundary", "unknown boundary"),
    ({"form": "matlab"}, "form", "unknown form"),
])
def test_bad_names_are_refused_with_the_valid_ones(kwargs, key, words):
    with pytest.raises(ParameterError) as info:
        state_space(CAR, 1, **kwargs)
    assert info.value.key == key
    assert words in str(info.value)


@pytest.mark.parametrize("gear", [0, 7])
def test_unknown_gear_is_refused(gear):
    with pytest.raises(ParameterError, match="does not exist"):
        state_space(CAR, gear)


# -- drivetrain export statespace ---------------------------------------------------------------

def _run(args, cwd):
    import os

    from typer.testing import CliRunner

    from drivetrain.cli import app

    old = os.getcwd()
    os.chdir(cwd)
    try:
        return CliRunner().invoke(app, ["export", "statespace", *args])
    finally:
        os.chdir(old)


@pytest.mark.parametrize("name", ["sys.npz", "sys.mat", "sys.json"])
def test_export_writes_the_matrices_and_names(tmp_path, name):
    import json

    from scipy.io import loadmat

    res = _run(["--gear", "2", "--output", "c7", "--output", "j2.speed", "-o", name], tmp_path)
    assert res.exit_code == 0, res.output
    ref = linear_model(CAR, 2, outputs=["c7", "j2.speed"])
    path = tmp_path / name
    if name.endswith(".npz"):
        data = dict(np.load(path))
        names = list(data["outputs"])
    elif name.endswith(".mat"):
        data = loadmat(path)
        names = [str(np.asarray(x).reshape(-1)[0]) for x in data["outputs"].reshape(-1)]
    else:
        data = {k: np.array(v) if k in "ABCD" else v
                for k, v in json.loads(path.read_text()).items()}
        names = data["outputs"]
        assert data["output_units"] == ["N*m", "rad/s"]
    assert names == ["c7", "j2.speed"]
    for key, value in (("A", ref.a), ("B", ref.b), ("C", ref.c), ("D", ref.d)):
        np.testing.assert_array_equal(np.asarray(data[key]), value)


@pytest.mark.parametrize("args, words", [
    (["--gear", "9"], "key '--gear' = 9: gear 9 does not exist"),
    (["--output", "c77"], "key '--output' = 'c77': no such output; valid outputs: c1,"),
    (["--input", "throttle"], "key '--input' = 'throttle': no such input; valid inputs: "
                              "engine_torque"),
    (["--boundary", "rigid"], "key '--boundary' = 'rigid': unknown boundary"),
    (["--boundary", "linearised", "--output", "j2.angle"], "valid outputs:"),
    (["--damping", "shuffle=0.1"], "key '--damping'"),
])
def test_export_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, words):
    res = _run([*args, "-o", "sys.npz"], tmp_path)
    assert res.exit_code == 2
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and words in lines[0], res.output
    assert list(tmp_path.iterdir()) == []


def test_export_refuses_an_unknown_file_type_and_an_existing_file(tmp_path):
    res = _run(["-o", "sys.txt"], tmp_path)
    assert res.exit_code == 2 and "unknown file type" in res.output
    (tmp_path / "sys.npz").write_bytes(b"mine")
    res = _run(["-o", "sys.npz"], tmp_path)
    assert res.exit_code == 2 and "the file exists" in res.output
    assert (tmp_path / "sys.npz").read_bytes() == b"mine"
