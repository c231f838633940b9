"""Forced response against closed forms: 1-DOF and 2-DOF receptances (amplitude and phase),
modal and Rayleigh damping, peak refinement against a fine grid, order superposition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.network import Inertia, Network, Spring
from drivetrain.response import chain_system, forced_response, modal_damping_matrix, parse_damping
from drivetrain.response.excitation import FlatExcitation
from drivetrain.response.harmonic import evaluate, peak_to_peak

RPM = math.pi / 30


def one_dof(j=0.2, c=5e3, d=3.0):
    return Network([Inertia("j1", j), Spring("c1", "j1", "ground", c, d)])


def two_dof(j1=0.3, j2=0.1, c1=8e3, c2=2e4, d1=4.0, d2=1.5):
    return Network([Inertia("j1", j1), Inertia("j2", j2), Spring("c1", "j1", "j2", c1, d1),
                    Spring("c2", "j2", "ground", c2, d2)])


def test_one_dof_amplitude_and_phase():
    j, c, d, f = 0.2, 5e3, 3.0, 40.0
    rpm = np.linspace(300, 3000, 37)
    res = forced_response(one_dof(j, c, d), orders=[1.0], excitation=f, rpm=rpm, refine=False)
    w = rpm * RPM
    x = f / (c - w**2 * j + 1j * w * d)  # receptance of J x'' + d x' + c x = F e^{iwt}
    ds = res.dataset.isel(gear=0, order=0)
    np.testing.assert_allclose(ds["angle_amplitude"].sel(body="j1"), np.abs(x), rtol=1e-10)
    np.testing.assert_allclose(ds["angle_phase"].sel(body="j1"), np.angle(x), rtol=1e-10,
                               atol=1e-12)
    torque = (c + 1j * w * d) * x
    np.testing.assert_allclose(ds["torque_amplitude"].sel(spring="c1"), np.abs(torque),
                               rtol=1e-10)
    np.testing.assert_allclose(ds["torque_phase"].sel(spring="c1"), np.angle(torque),
                               rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(ds["stiffness_torque_amplitude"].sel(spring="c1"),
                               c * np.abs(x), rtol=1e-10)
    np.testing.assert_allclose(ds["damper_torque_amplitude"].sel(spring="c1"),
                               w * d * np.abs(x), rtol=1e-10)
    np.testing.assert_allclose(ds["acceleration_amplitude"].sel(body="j1"), w**2 * np.abs(x),
                               rtol=1e-10)


def test_one_dof_resonance_phase_is_minus_quarter_turn():
    j, c, d = 0.2, 5e3, 3.0
    w0 = math.sqrt(c / j)
    res = forced_response(one_dof(j, c, d), orders=[1.0], excitation=1.0,
                          rpm=[w0 / RPM], refine=False)
    phase = float(res.dataset["angle_phase"].isel(gear=0, order=0, rpm=0, body=0))
    assert phase == pytest.approx(-math.pi / 2, abs=1e-12)
    amp = float(res.dataset["angle_amplitude"].isel(gear=0, order=0, rpm=0, body=0))
    assert amp == pytest.approx(1.0 / (w0 * d), rel=1e-10)


def test_two_dof_cramer():
    j1, j2, c1, c2, d1, d2 = 0.3, 0.1, 8e3, 2e4, 4.0, 1.5
    f = 25.0
    order = 1.5
    rpm = np.linspace(200, 6000, 59)
    res = forced_response(two_dof(j1, j2, c1, c2, d1, d2), orders=[order], excitation=f,
                          rpm=rpm, refine=False)
    w = order * rpm * RPM
    k1 = c1 + 1j * w * d1
    k2 = c2 + 1j * w * d2
    z11 = k1 - w**2 * j1
    z22 = k1 + k2 - w**2 * j2
    det = z11 * z22 - k1**2
    x1 = f * z22 / det
    x2 = f * k1 / det
    ds = res.dataset.isel(gear=0, order=0)
    for name, x in (("j1", x1), ("j2", x2)):
        np.testing.assert_allclose(ds["angle_amplitude"].sel(body=name), np.abs(x), rtol=1e-10)
        np.testing.assert_allclose(ds["angle_phase"].sel(body=name), np.angle(x), rtol=1e-10,
                                   atol=1e-12)
    for name, t in (("c1", k1 * (x1 - x2)), ("c2", k2 * x2)):
        np.testing.assert_allclose(ds["torque_amplitude"].sel(spring=name), np.abs(t),
                                   rtol=1e-10)
        np.testing.assert_allclose(ds["torque_phase"].sel(spring=name), np.angle(t),
                                   rtol=1e-10, atol=1e-12)


def test_two_dof_undamped_antiresonance():
    """Nearly without damping the driven inertia stands still at w^2 = (c1 + c2) / j2 (an
    undamped chain is refused: its resonances are unbounded; dampers of 1e-9 N m s/rad move the
    antiresonance amplitudes by O(w d / c) ~ 1e-11)."""
    j1, j2, c1, c2 = 0.3, 0.1, 8e3, 2e4
    w = math.sqrt((c1 + c2) / j2)
    res = forced_response(two_dof(j1, j2, c1, c2, 1e-9, 1e-9), orders=[1.0], excitation=1.0,
                          rpm=[w / RPM], damping="elements", refine=False)
    ds = res.dataset.isel(gear=0, order=0, rpm=0)
    x2 = 1.0 / (-c1)  # x1 = 0: the spring c1 holds the torque, c1 (x1 - x2) = -F
    assert float(ds["angle_amplitude"].sel(body="j1")) < 1e-12
    assert float(ds["angle_amplitude"].sel(body="j2")) == pytest.approx(abs(x2), rel=1e-9)
    with pytest.raises(ParameterError, match="undamped"):
        forced_response(two_dof(j1, j2, c1, c2, 0.0, 0.0), orders=[1.0], excitation=1.0,
                        rpm=[w / RPM], damping="elements", refine=False)


def test_one_dof_modal_and_rayleigh_damping():
    j, c = 0.2, 5e3
    zeta = 0.07
    net = one_dof(j, c, 3.0)
    sys_modal = chain_system(net, damping=f"zeta={zeta}")
    assert sys_modal.damping_matrix[0, 0] == pytest.approx(2 * zeta * math.sqrt(c * j),
                                                           rel=1e-12)
    alpha, beta = 0.4, 2e-4
    sys_r = chain_system(net, damping=f"rayleigh={alpha},{beta}, elements")
    assert sys_r.damping_matrix[0, 0] == pytest.approx(alpha * j + beta * c + 3.0, rel=1e-12)


def test_modal_damping_gives_each_mode_its_ratio():
    net = two_dof()
    m, c = net.mass_matrix(), net.stiffness_matrix()
    w2, v = np.linalg.eig(np.linalg.solve(m, c))
    order = np.argsort(w2.real)
    w2 = w2.real[order]
    v = v.real[:, order]
    v = v / np.sqrt(np.einsum("im,ij,jm->m", v, m, v))  # mass-normalised
    d = modal_damping_matrix(m, c, np.array([0.02, 0.11]))
    np.testing.assert_allclose(v.T @ d @ v, np.diag(2 * np.array([0.02, 0.11]) * np.sqrt(w2)),
                               atol=1e-9 * np.sqrt(w2.max()))


def test_modal_damping_by_label_on_the_reference():
    """Labels match exactly (number > whole label > phenomenon after ' / ' > leading group),
    never by substring; the modes not named take ``rest``, and without it are refused."""
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    for gear in (1, 5, 6):
        system = chain_system(car, gear, "shuffle=0.1, DMF=0.08, rest=0.02")
        labels = system.labels
        expect = []
        for lab in labels:  # by hand, from the documented rule
            groups, _, name = lab.partition(" / ")
            expect.append(0.1 if name == "shuffle" else
                          0.08 if groups.split(" + ")[0] == "DMF" else 0.02)
        np.testing.assert_array_equal(system.zetas, expect)
    # 5th gear: mode 1 is 'sideshafts + DMF / shuffle' and gets the shuffle ratio, not DMF's
    five = chain_system(car, 5, "shuffle=0.1, DMF=0.08, rest=0.02")
    assert five.labels[0] == "sideshafts + DMF / shuffle" and five.zetas[0] == 0.1
    assert five.labels[1] == "DMF" and five.zetas[1] == 0.08
    # the whole label outranks its parts; a mode number outranks everything
    whole = chain_system(car, 5, "sideshafts + DMF / shuffle=0.3, shuffle=0.1, 2=0.2, rest=0.02")
    assert whole.zetas[0] == 0.3 and whole.zetas[1] == 0.2
    with pytest.raises(ParameterError, match="rest=Z") as err:
        chain_system(car, 5, "shuffle=0.1, DMF=0.08")
    assert "'rubber joint + sideshafts'" in str(err.value)
    with pytest.raises(ParameterError, match="labelled"):
        chain_system(car, 5, "shuff=0.1, rest=0.02")  # no substring match
    # each mode has exactly its ratio (Caughey): v_i^T D v_i = 2 zeta_i omega_i
    from drivetrain.modal.solve import eigh_generalized

    _, v = eigh_generalized(five.stiffness, five.mass)
    np.testing.assert_allclose(np.diag(v.T @ five.damping_matrix @ v),
                               2 * five.zetas * five.omega, rtol=1e-9)
    # the chain is the simplified one of paper §4.1 (same M and C)
    simple = car.simplified(5)
    np.testing.assert_array_equal(five.mass, simple.mass_matrix())
    np.testing.assert_array_equal(five.stiffness, simple.stiffness_matrix())


def test_damping_parser_errors():
    for bad in ("zeta=1.5", "foo", "rayleigh=1", "zeta=abc"):
        with pytest.raises(ParameterError):
            parse_damping(bad)
    assert parse_damping("zeta=0.05").elements is False
    assert parse_damping(None).elements is True
    with pytest.raises(ParameterError, match="labelled"):
        chain_system(two_dof(), damping="nonexistent=0.1")


def test_refined_peaks_within_one_percent_of_a_fine_grid():
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    res = forced_response(car, 5, orders=[1.5, 3.0], damping="elements")
    exc = FlatExcitation(100.0)
    system = res.systems[5]
    for order in (1.5, 3.0):
        for spring in ("c2", "c7"):
            amp = res.amplitude(spring, order, 5)
            for peak in res.peaks([spring]):
                if peak["order"] != order:
                    continue
                # the window stays on the grid (an edge maximum is a maximum on the grid)
                fine = np.linspace(max(peak["rpm"] * 0.97, res.rpm[0]),
                                   min(peak["rpm"] * 1.03, res.rpm[-1]), 6001)
                ev = evaluate(system, [order], fine, exc)
                k = list(system.network.spring_names).index(spring)
                fine_max = np.max(np.abs(ev["stiffness_torque"] + ev["damper_torque"])[0, :, k])
                grid_max = np.max(amp[(res.rpm >= fine[0]) & (res.rpm <= fine[-1])])
                assert grid_max == pytest.approx(fine_max, rel=0.01)
                assert grid_max <= fine_max * (1 + 1e-9)


def test_unrefined_coarse_grid_misses_a_light_peak():
    """The refinement matters: a 200 rpm grid under-reads the lightly damped DMF peak."""
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    coarse = forced_response(car, 5, orders=[1.5], damping="elements",
                             rpm="600:7000:200", refine=False)
    refined = forced_response(car, 5, orders=[1.5], damping="elements", rpm="600:7000:200")
    assert refined.amplitude("c2").max() > 1.05 * coarse.amplitude("c2").max()


def test_superposition_against_time_samples():
    a, b = 3.0 * np.exp(0.4j), 2.0 * np.exp(-1.1j)
    theta = np.linspace(0.0, 4 * np.pi, 400001)
    signal = np.real(a * np.exp(1j * 1.0 * theta) + b * np.exp(1j * 1.5 * theta))
    exact = signal.max() - signal.min()
    got = float(peak_to_peak(np.array([a, b]), [1.0, 1.5]))
    assert got == pytest.approx(exact, rel=1e-8)  # Newton-polished extremes, not samples


@settings(max_examples=40, deadline=None)
@given(st.lists(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False),
                min_size=2, max_size=3))
def test_superposition_bounds(phasors):
    orders = [0.5, 1.5, 3.0][:len(phasors)]
    x = np.array(phasors)
    ptp = float(peak_to_peak(x, orders))
    assert ptp <= 2 * np.sum(np.abs(x)) * (1 + 1e-12) + 1e-9
    # zero mean: (max - s)(s - min) >= 0 integrates to -max min >= rms^2, so ptp >= 2 rms
    rms = math.sqrt(np.sum(np.abs(x) ** 2) / 2.0)
    assert ptp >= 2 * rms * (1 - 1e-9) - 1e-9


def test_bad_input_is_a_parameter_error():
    net = one_dof()
    with pytest.raises(ParameterError):
        forced_response(net, orders=[1.0], rpm="100:50:1")
    with pytest.raises(ParameterError):
        forced_response(net, orders=[-1.0])
    with pytest.raises(ParameterError):
        forced_response(net, orders=[1.0], boundary="free")
    with pytest.raises(ParameterError):
        forced_response(net, orders=[1.0], excitation="100 kg")


@settings(max_examples=30, deadline=None)
@given(st.lists(st.complex_numbers(max_magnitude=1e3, allow_nan=False, allow_infinity=False),
                min_size=3, max_size=3))
def test_superposition_equals_dense_sampling(phasors):
    orders = [0.5, 1.5, 2.5]
    x = np.array(phasors)
    theta = np.linspace(0.0, 4 * np.pi, 200001)
    sig = np.real(np.exp(1j * np.outer(theta, orders)) @ x)
    for backend in ("numba", "numpy"):
        assert float(peak_to_peak(x, orders, backend=backend)) == pytest.approx(
            sig.max() - sig.min(), rel=1e-6, abs=1e-6)


def test_compiled_solve_equals_numpy():
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    for damping in ("elements", "zeta=0.05", "rayleigh=0.5,1e-5"):
        system = chain_system(car, 3, damping)
        w = np.linspace(1.0, 800.0, 301)
        f = np.exp(1j * w / 50.0)
        np.testing.assert_allclose(system.solve(w, f), system.solve(w, f, backend="numpy"),
                                   rtol=1e-9, atol=1e-18)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 2.0 * math.pi), st.floats(1e-3, 1e3), st.sampled_from(["numba", "numpy"]))
def test_superposition_finds_a_flat_extreme(shift, size, backend):
    # s = cos p + cos(2 p)/4 = c^2/2 + c - 1/4 with c = cos p, p = 1.5 theta: increasing in c,
    # so max s = 5/4 (c = 1) and min s = -3/4 (c = -1), peak-to-peak exactly 2. At the minimum
    # s'' = s''' = 0 (s = -3/4 + (p - pi)^4 / 8 + ...): Newton on s' = 0 overshoots there and
    # the sample nearest the minimum is off by up to (h/2)^4/8 ~ 1e-5 of the amplitude. The
    # shift moves the extremes across the sampling grid; the 4.5th order is absent (0).
    x = size * np.array([np.exp(1.5j * shift), 0.25 * np.exp(3j * shift), 0.0])
    got = float(peak_to_peak(x, [1.5, 3.0, 4.5], backend=backend))
    # the polish gains ~ (2/3)^4 in position per step at a quartic extreme: 1e-9 after 6 steps
    assert got == pytest.approx(2.0 * size, rel=1e-9)
    assert got <= 2.0 * size * (1 + 1e-15)  # a value of the signal: never beyond the extreme
