"""Forced-response defects of issue 21, each against an independently derived answer: peaks in
the first and last grid interval (a dense-grid search with numpy on the network's assembled
matrices), the spring-torque convention (Newton's law on an end inertia), the nested JSON and
the refused damping texts."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.errors import ParameterError
from drivetrain.response import forced_response, parse_damping
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")
RPM = math.pi / 30.0


def _modal_damping(mass, stiffness, zeta):
    """Caughey damping built here from scipy's generalized eigenproblem (not the package's)."""
    from scipy.linalg import eigh

    w2, v = eigh(stiffness, mass)  # v^T M v = I
    mv = mass @ v
    return mv @ np.diag(2.0 * zeta * np.sqrt(np.maximum(w2, 0.0))) @ mv.T


def _dense(car, gear, order, rpm, zeta):
    """|T| of every spring by stacked numpy solves on the network's matrices, ``(R, m)``:
    elements + modal ``zeta``, unit excitation 100 N m on the engine node."""
    net = car.network(gear).grounded(car.wheel_nodes)
    m, c = net.mass_matrix(), net.stiffness_matrix()
    d = net.damping_matrix(net.damping) + _modal_damping(m, c, zeta)
    w = order * rpm * RPM
    z = c[None] - w[:, None, None] ** 2 * m[None] + 1j * w[:, None, None] * d[None]
    f = 100.0 * net.node_map(car.engine.torque_node)
    q = np.linalg.solve(z, np.broadcast_to(f, (w.size, f.size))[..., None])[..., 0]
    twist = q @ net.twist_map.T
    return np.abs((net.stiffness + 1j * w[:, None] * net.damping) * twist)


def _dense_maxima(a, x):
    """Interior local maxima of samples ``a`` over ``x``, refined by a parabola through the
    three samples (error ~ step^3), and whether each end is a maximum."""
    i = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    y0, y1, y2 = a[i - 1], a[i], a[i + 1]
    h = x[1] - x[0]
    off = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return x[i] + off * h, y1 - 0.25 * (y0 - y2) * off, (a[0] > a[1], a[-1] > a[-2])


@pytest.mark.parametrize("car, spring", [(CAR, "c7"), (CAR, "c8"),
                                         (CAR.modify("c2*=0.92"), "c2")])
def test_peaks_in_the_edge_intervals_match_a_dense_grid(car, spring):
    """Issue 21: gear 1, order 1.5, 'elements, zeta=0.02': the DMF peak lies inside the first
    grid interval (601.6 rpm, 75.68 N m for c7/c8 on the reference); it is refined and listed,
    and every maximum of a 0.02 rpm grid is found, the edges flagged."""
    grid = "600:7000:12.8"
    res = forced_response(car, 1, orders=1.5, damping="elements, zeta=0.02", rpm=grid)
    peaks = res.peaks([spring])
    x = np.arange(600.0, 7000.0 + 1e-9, 0.02)
    k = list(res.dataset["spring"].values).index(spring)
    a = _dense(car, 1, 1.5, x, 0.02)[:, k]
    at, height, (left, right) = _dense_maxima(a, x)
    inner = [p for p in peaks if not p["edge"]]
    assert len(inner) == at.size
    for p, r, h in zip(inner, at, height, strict=True):
        assert p["rpm"] == pytest.approx(r, abs=1e-3)
        assert p["amplitude_nm"] == pytest.approx(h, rel=1e-7)
    edges = {p["rpm"] for p in peaks if p["edge"]}
    assert (600.0 in edges) == left and (7000.0 in edges) == right
    first = min(inner, key=lambda p: p["rpm"])
    assert 600.0 < first["rpm"] < 612.8  # inside the first grid interval
    if car is CAR:
        assert first["rpm"] == pytest.approx(601.6, abs=0.05)
        assert first["amplitude_nm"] == pytest.approx(75.68, abs=0.005)


def test_a_maximum_at_the_grid_edge_is_flagged():
    """A grid starting above the DMF resonance: the amplitude falls from the first speed, so the
    maximum there is an edge maximum (no refinement can move it inside)."""
    res = forced_response(CAR, 1, orders=1.5, damping="elements, zeta=0.02",
                          rpm="650:1000:10")
    a = res.amplitude("c7", 1.5, 1)
    assert a[0] > a[1]
    edge = [p for p in res.peaks(["c7"]) if p["edge"]]
    assert [p["rpm"] for p in edge] == [650.0]
    data = res.to_dict(["c7"])
    assert [p["edge"] for p in data["peaks"] if p["rpm"] == 650.0] == [True]


@pytest.mark.parametrize("damping", ["elements, rayleigh=0.3,2e-4", "rayleigh=0.5,1e-4",
                                     "zeta=0.04", "elements, zeta=0.02"])
def test_spring_torque_balances_the_end_inertia(damping):
    """Newton's law on j1 (one spring, c1, attached): T_c1 = (Omega^2 - i Omega alpha) j1 q1
    minus i Omega (D_modal q)_1, with T_c1 the reported spring torque (stiffness, element damper
    and beta c_1 across the spring: the documented convention). D_modal from scipy here."""
    model = parse_damping(damping)
    res = forced_response(CAR, 5, orders=1.5, damping=damping, rpm=np.linspace(700, 3000, 7),
                          refine=False)
    ds = res.dataset.sel(gear=5, order=1.5)
    w = 1.5 * res.rpm * RPM
    t = (ds["torque_amplitude"].sel(spring="c1").values
         * np.exp(1j * ds["torque_phase"].sel(spring="c1").values))
    net = CAR.network(5).grounded(CAR.wheel_nodes)
    q = np.stack([ds["angle_amplitude"].sel(body=b).values
                  * np.exp(1j * ds["angle_phase"].sel(body=b).values)
                  for b in net.inertia_names], axis=1)
    j1 = net.inertia[0]
    alpha = model.rayleigh[0] if model.rayleigh else 0.0
    expect = (w**2 - 1j * w * alpha) * j1 * q[:, 0]
    if model.modal:
        dm = _modal_damping(net.mass_matrix(), net.stiffness_matrix(), model.zeta)
        expect = expect - 1j * w * (q @ dm.T)[:, 0]
    np.testing.assert_allclose(t, expect, rtol=1e-9)
    assert "beta c_k" in res.dataset.attrs["spring_torque"]


def test_json_nests_gears_and_orders():
    runner = CliRunner()
    out = runner.invoke(app, ["response", "--gear", "1", "--gear", "5", "--order", "1.5",
                              "--order", "3", "--element", "c7", "--rpm", "800:1200:100",
                              "--json"])
    assert out.exit_code == 0, out.output
    data = json.loads(out.output)
    assert data["gears"] == [1, 5] and data["orders"] == [1.5, 3.0]
    res = forced_response(CAR, [1, 5], orders=[1.5, 3.0], rpm="800:1200:100")
    assert data["rpm"] == [float(r) for r in res.rpm]
    for g in (1, 5):
        for o in (1.5, 3.0):
            node = data["response"][str(g)][f"{o:g}"]
            sel = res.dataset.sel(gear=g, order=o, spring="c7")
            np.testing.assert_allclose(node["amplitude_nm"]["c7"],
                                       sel["torque_amplitude"].values, rtol=1e-12)
            np.testing.assert_allclose(node["phase_rad"]["c7"], sel["torque_phase"].values,
                                       rtol=1e-12)
    # gear 1 and gear 5 differ: the nesting is not one gear copied
    assert data["response"]["1"]["1.5"]["amplitude_nm"]["c7"] != \
        data["response"]["5"]["1.5"]["amplitude_nm"]["c7"]


@pytest.mark.parametrize("text, why", [
    ("zeta=0", "(0, 1)"), ("", "no damping"), ("  ", "no damping"), ("none", "undamped"),
    ("zeta=0.05, zeta=0.1", "twice"), ("shuffle=0.1, SHUFFLE=0.2, rest=0.1", "twice"),
    ("zeta=0.05, rest=0.1", "both"), ("elements, elements", "twice"),
    ("rayleigh=0.1,1e-4, rayleigh=0.2,1e-4", "twice"), ("rayleigh=0,0", "no damping"),
    ("shuffle=0.1, DMF=0.08", "rest=Z"), ("shuffle=0, rest=0.02", "(0, 1)"),
])
def test_damping_flag_refusals(text, why):
    out = CliRunner().invoke(app, ["response", "--gear", "5", "--order", "1.5", "--damping",
                                   text])
    assert out.exit_code == 2, out.output
    lines = out.output.strip().splitlines()
    assert len(lines) == 1 and "--damping" in lines[0] and why in lines[0]
    assert repr(text) in lines[0]  # the value as the user wrote it


@pytest.mark.parametrize("text", ["zeta=0", "", "zeta=0.05, zeta=0.1"])
def test_damping_api_refusals(text):
    with pytest.raises(ParameterError, match="damping"):
        parse_damping(text)
    with pytest.raises(ParameterError):
        forced_response(CAR, 5, orders=1.5, damping=text)


def test_readme_label_example_is_finite_and_sensible():
    """README: 'shuffle=0.1, DMF=0.08, rest=0.02': in every gear the response equals the modal
    superposition built here with scipy (ratios assigned by hand from the documented rule), and
    stays of the order of the 100 N m excitation (the unnamed modes left undamped gave 1.9e12 N m
    in 5th gear before)."""
    from scipy.linalg import eigh

    res = forced_response(CAR, orders=1.5, damping="shuffle=0.1, DMF=0.08, rest=0.02",
                          rpm="600:7000:50", refine=False)
    amp = res.dataset["torque_amplitude"]
    assert np.all(np.isfinite(amp.values)) and float(amp.max()) < 2000.0
    for gear in range(1, 7):
        net = CAR.network(gear).grounded(CAR.wheel_nodes)
        w2, v = eigh(net.stiffness_matrix(), net.mass_matrix())
        labels = res.systems[gear].labels
        zeta = np.array([0.1 if lab.partition(" / ")[2] == "shuffle" else
                         0.08 if lab.split(" / ")[0].split(" + ")[0] == "DMF" else 0.02
                         for lab in labels])
        w = 1.5 * res.rpm * RPM
        f = 100.0 * net.node_map(CAR.engine.torque_node)
        part = (net.stiffness[:, None] * (net.twist_map @ v)) * (v.T @ f)[None, :]  # (m, n)
        h = 1.0 / (w2[None, :] - w[:, None] ** 2 + 2j * zeta * np.sqrt(w2) * w[:, None])
        np.testing.assert_allclose(amp.sel(gear=gear, order=1.5).values,
                                   np.abs(h @ part.T), rtol=1e-8)


def test_readme_mod1_numbers():
    """README: the ranking's scaled mod1 pair (c2 x0.529, c7 = c8 x2) gives -40 %, the exact
    mod1 of eq. (22) -43.3 % (c7 torque, order 1.5, 900-1500 rpm, 5th gear)."""
    import re
    from pathlib import Path

    from drivetrain.response.sensitivity import AmplitudeTarget

    text = " ".join(Path(__file__).resolve().parents[2].joinpath("README.md").read_text()
                    .split())
    m = re.search(r"\(c2 x0\.529, c7 = c8 x2\) gives (-\d+) %, the exact mod1 of eq\. \(22\) "
                  r"\(c2 x0\.5, c7 = c8 x2\) (-[\d.]+) %", text)
    assert m, "the README sentence changed"
    target = AmplitudeTarget("c7", 1.5, 5, (900.0, 1500.0))
    orig = target.value(CAR)[0]
    scaled = target.value(CAR.modify("c2*=0.529, c7*=2, c8=c7"))[0] / orig - 1
    exact = target.value(CAR.modify("mod1"))[0] / orig - 1
    assert CAR.modifications["mod1"][0] == "c2*=0.5, c7*=2, c8=c7"
    assert 100 * scaled == pytest.approx(float(m.group(1)), abs=0.5)
    assert 100 * exact == pytest.approx(float(m.group(2)), abs=0.05)


@pytest.mark.parametrize("damping", ["elements", "elements, zeta=0.02", "rayleigh=0.5,1e-4"])
def test_full_order_response_equals_a_stacked_numpy_solve(damping):
    """The benchmark's work (6 gears x 3 orders, peaks refined by the compiled kernel): every
    spring torque (amplitude and phase) equals np.linalg.solve on the assembled matrices at the
    same speeds to 1e-11, and the compiled refinement finds the same peaks as the Python one."""
    from drivetrain.response import harmonic
    from drivetrain.response.excitation import FlatExcitation

    orders = [1.5, 3.0, 4.5]
    res = forced_response(CAR, orders=orders, damping=damping, rpm=np.linspace(600, 7000, 500))
    for gear, system in res.systems.items():
        w = np.asarray(orders)[:, None] * res.rpm[None, :] * RPM
        z = (system.stiffness - w[..., None, None] ** 2 * system.mass
             + 1j * w[..., None, None] * system.damping_matrix)
        q = np.linalg.solve(z, np.broadcast_to(100.0 * system.force, w.shape + (8,))[..., None]
                            )[..., 0]
        net = system.network
        t = (net.stiffness + 1j * w[..., None] * system.spring_damping) * (q @ net.twist_map.T)
        sel = res.dataset.sel(gear=gear)
        got = sel["torque_amplitude"].values * np.exp(1j * sel["torque_phase"].values)
        np.testing.assert_allclose(got, t, rtol=1e-11, atol=0)
        compiled = np.sort(harmonic.refine_peaks(system, orders, np.linspace(600, 7000, 500),
                                                 FlatExcitation(100.0)))

        class Table(FlatExcitation):  # the same excitation, not taking the compiled path
            pass

        python = np.sort(harmonic.refine_peaks(system, orders, np.linspace(600, 7000, 500),
                                               Table(100.0)))
        np.testing.assert_allclose(compiled, python, rtol=1e-9)


@settings(max_examples=12, deadline=None)
@given(start=st.floats(560.0, 601.0), step=st.floats(3.0, 40.0))
def test_the_refined_peak_does_not_depend_on_the_grid(start, step):
    """Wherever the grid starts (before the DMF peak, possibly in its first interval) and
    whatever its spacing, the refined c7 peak is the same speed and height (invariant)."""
    ref = forced_response(CAR, 1, orders=1.5, damping="elements, zeta=0.02",
                          rpm=np.linspace(560.0, 700.0, 8))
    expect = [p for p in ref.peaks(["c7"]) if not p["edge"]][0]
    res = forced_response(CAR, 1, orders=1.5, damping="elements, zeta=0.02",
                          rpm=start + step * np.arange(int(100.0 / step) + 2))
    got = [p for p in res.peaks(["c7"]) if not p["edge"]][0]
    assert got["rpm"] == pytest.approx(expect["rpm"], rel=1e-8)
    assert got["amplitude_nm"] == pytest.approx(expect["amplitude_nm"], rel=1e-12)
