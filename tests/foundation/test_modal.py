"""Modal analysis: invariants, sensitivities against finite differences, the compiled kernel
against the numpy reference, mode tracking."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.modal import mac_matrix, modal_analysis, modal_sweep, track_modes
from drivetrain.network import Inertia, Network, Spring
from drivetrain.sensitivity import predict_frequencies
from foundation.helpers import paper_chain, serial_chain

inertias = st.lists(st.floats(1e-3, 5.0), min_size=1, max_size=7)


@st.composite
def chains(draw):
    j = draw(inertias)
    c = draw(st.lists(st.floats(10.0, 1e6), min_size=len(j), max_size=len(j)))
    return serial_chain(j, c)


@given(net=chains(), a=st.floats(0.01, 100.0), b=st.floats(0.01, 100.0))
@settings(max_examples=60, deadline=None)
def test_scaling_laws(net, a, b):
    """All stiffnesses x a and all inertias x b scale every frequency by sqrt(a / b)."""
    f = modal_analysis(net).frequencies_hz
    values = {s.name: s.stiffness * a for s in net.springs}
    values |= {i.name: i.inertia * b for i in net.inertias}
    scaled = modal_analysis(net.with_values(values)).frequencies_hz
    # compared as w^2, to the eigen-solver's accuracy (a multiple of eps * largest eigenvalue)
    expected = (f * math.sqrt(a / b)) ** 2
    np.testing.assert_allclose(scaled**2, expected, rtol=1e-9, atol=1e-12 * expected.max())


@given(net=chains())
@settings(max_examples=60, deadline=None)
def test_energy_fractions_sum_to_one_and_are_bounded(net):
    result = modal_analysis(net)
    np.testing.assert_allclose(result.phi.sum(axis=0), 1.0, rtol=1e-10)
    np.testing.assert_allclose(result.kappa.sum(axis=0), 1.0, rtol=1e-10)
    assert np.all(result.phi >= 0) and np.all(result.kappa >= 0)
    # eq. (13): w^2 = gamma / mu for the max-normalised shapes (to the eigen-solver's absolute
    # accuracy, a multiple of eps * largest eigenvalue)
    d = result.dataset
    scale = float(d["omega2"].max())
    np.testing.assert_allclose(d["modal_stiffness"] / d["modal_mass"], d["omega2"], rtol=1e-9,
                               atol=1e-12 * scale)


def _reference_chain():
    j = [0.02, 0.12, 0.2, 0.03, 0.04, 0.04, 0.07, 0.07]
    c = [3e5, 800.0, 4e4, 3.4e3, 2e4, 1e5, 1.45e4, 1.45e4]
    return paper_chain(j, c, 4.055, 3.077)


def test_sensitivities_match_finite_differences_of_exact_eigenvalues():
    """d ln f / d ln c_k = phi_k / 2 and d ln f / d ln j_l = -kappa_l / 2 (central differences)."""
    net = _reference_chain()
    base = modal_analysis(net)
    h = 1e-3  # central differences: truncation O(h^2), round-off eps * cond / h
    for element in (*net.springs, *net.inertias):
        value = element.stiffness if isinstance(element, Spring) else element.inertia
        up = modal_analysis(net.with_values({element.name: value * math.exp(h)})).frequencies_hz
        down = modal_analysis(net.with_values({element.name: value * math.exp(-h)})).frequencies_hz
        derivative = (np.log(up) - np.log(down)) / (2 * h)
        for mode in range(1, 9):
            sens = base.sensitivities(mode)
            expected = sens[element.name] / 2 * (1 if isinstance(element, Spring) else -1)
            assert derivative[mode - 1] == pytest.approx(expected, rel=1e-5, abs=1e-6), \
                (element.name, mode)


def test_first_order_error_shrinks_quadratically():
    net = _reference_chain()
    base = modal_analysis(net)
    errors = []
    for eps in (0.04, 0.02, 0.01):
        changes = {"c2": -eps, "c7": 2 * eps, "c8": 2 * eps}
        j_changes = {"j3": eps}
        predicted = predict_frequencies(base, changes, j_changes)
        values = {n: net.element(n).stiffness * (1 + d) for n, d in changes.items()}
        values["j3"] = net.element("j3").inertia * (1 + eps)
        exact = modal_analysis(net.with_values(values)).frequencies_hz
        errors.append(np.max(np.abs(predicted - exact) / exact))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    for ratio in ratios:
        assert ratio == pytest.approx(4.0, rel=0.1)


def test_free_chain_is_robust():
    net = serial_chain([1.0, 2.0, 0.5], [100.0, 300.0], grounded=False)
    result = modal_analysis(net)
    # one rigid-body mode (from the topology), not numbered; two elastic modes
    assert result.rigid_body_modes == 1 and len(result.frequencies_hz) == 2
    assert result.dataset.attrs["rigid_body_modes"] == 1
    rigid = result.dataset["rigid_shape"].values[:, 0]
    np.testing.assert_allclose(rigid / rigid[0], 1.0, rtol=1e-12)  # all turn together
    assert np.all(np.isfinite(result.dataset["shape"].values))
    np.testing.assert_allclose(result.phi.sum(axis=0), 1.0)


def test_repeated_eigenvalues_give_finite_orthonormal_modes():
    # two identical, uncoupled oscillators: a double eigenvalue
    net = Network([Inertia("a", 1.0), Inertia("b", 1.0), Spring("ca", "a", "ground", 50.0),
                   Spring("cb", "b", "ground", 50.0)])
    result = modal_analysis(net)
    f = result.frequencies_hz
    assert f[0] == pytest.approx(f[1], rel=1e-12)
    shapes = result.dataset["shape"].values
    np.testing.assert_allclose(shapes.T @ net.mass_matrix() @ shapes, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(result.kappa.sum(axis=0), 1.0)
    # labels stay unique
    assert len(set(result.labels)) == 2


def test_compiled_kernel_matches_numpy_reference():
    net = _reference_chain()
    rng = np.random.default_rng(7)
    n = 500
    c = net.stiffness * rng.uniform(0.5, 1.5, (n, len(net.springs)))
    j = net.inertia * rng.uniform(0.5, 1.5, (n, len(net.inertias)))
    fast = modal_sweep(net, c, j, backend="numba")
    slow = modal_sweep(net, c, j, backend="numpy")
    for name in ("frequency", "phi", "kappa"):
        np.testing.assert_allclose(fast[name].values, slow[name].values, rtol=1e-8, atol=1e-10)
    # shapes agree up to round-off once both fix the sign the same way
    np.testing.assert_allclose(fast["shape"].values, slow["shape"].values, atol=1e-8)
    # a single-variant sweep equals the single analysis
    single = modal_analysis(net.with_values(
        {s.name: v for s, v in zip(net.springs, c[3], strict=True)}
        | {i.name: v for i, v in zip(net.inertias, j[3], strict=True)}))
    np.testing.assert_allclose(fast["frequency"].values[3], single.frequencies_hz, rtol=1e-9)


def test_compiled_kernel_handles_free_chains_and_double_roots():
    net = Network([Inertia("a", 1.0), Inertia("b", 1.0), Inertia("c", 2.0),
                   Spring("ab", "a", "b", 50.0), Spring("bc", "b", "c", 80.0)])
    fast = modal_sweep(net, backend="numba")
    slow = modal_sweep(net, backend="numpy")
    # the rigid-body mode is not numbered: two elastic modes, both positive
    assert fast["frequency"].shape == (1, 2) and fast.dataset.attrs["rigid_body_modes"] == 1
    assert np.all(fast["frequency"].values > 0.0)
    np.testing.assert_allclose(fast["frequency"].values, slow["frequency"].values, atol=1e-9)
    double = Network([Inertia("a", 1.0), Inertia("b", 1.0), Spring("ca", "a", "ground", 5.0),
                      Spring("cb", "b", "ground", 5.0)])
    out = modal_sweep(double, backend="numba")
    assert np.all(np.isfinite(out["phi"].values)) and np.all(np.isfinite(out["kappa"].values))
    np.testing.assert_allclose(out["kappa"].values.sum(axis=1), 1.0)


def _two_oscillators(k_a):
    """Uncoupled oscillators a (stiffness k_a) and b (fixed): their frequencies cross."""
    return Network([Inertia("a", 1.0), Inertia("b", 2.0), Spring("ka", "a", "ground", k_a),
                    Spring("kb", "b", "ground", 200.0)])


def test_mac_tracking_keeps_identity_through_a_crossing():
    ks = np.linspace(20.0, 300.0, 30)  # crosses k_b / j_b = 100 at k_a = 100
    base = _two_oscillators(ks[0])
    sweep = modal_sweep(base, stiffness=np.column_stack([ks, np.full_like(ks, 200.0)]),
                        backend="numpy")
    tracked = sweep.tracked()
    f = tracked["frequency"].values
    expected_a = np.sqrt(ks / 1.0) / (2 * math.pi)
    # mode 1 starts as oscillator a and stays it, across the crossing
    np.testing.assert_allclose(f[:, 0], expected_a, rtol=1e-12)
    np.testing.assert_allclose(f[:, 1], math.sqrt(100.0) / (2 * math.pi), rtol=1e-12)
    # sorting alone would have swapped them
    assert not np.allclose(sweep["frequency"].values[:, 0], expected_a)
    assert np.all(tracked["mac"].values > 0.999)


def test_mac_tracking_follows_shapes_through_veering():
    """Weakly coupled oscillators veer: the branches do not cross, their shapes rotate from one
    oscillator to the other. Tracked in small steps, mode 1 stays on the lower branch and its
    shape turns from 'a' to 'b'."""
    def net(k_a):
        return Network([Inertia("a", 1.0), Inertia("b", 1.0), Spring("ka", "a", "ground", k_a),
                        Spring("kb", "b", "ground", 100.0), Spring("kab", "a", "b", 1.0)])
    ks = np.linspace(60.0, 140.0, 81)
    results = [modal_analysis(net(k)) for k in ks]
    shapes = np.array([r.dataset["shape"].values for r in results])
    order, mac = track_modes(shapes, np.broadcast_to(np.ones(2), (len(ks), 2)))
    np.testing.assert_array_equal(order[:, 0], 0)  # no swap: veering is not a crossing
    assert np.all(mac[1:] > 0.9)
    lower = shapes[:, :, 0]
    assert abs(lower[0, 0]) > 5 * abs(lower[0, 1])  # starts in a
    assert abs(lower[-1, 1]) > 5 * abs(lower[-1, 0])  # ends in b


def test_mac_matrix_of_identical_shapes_is_one():
    a = np.array([[1.0, 0.0], [0.5, 1.0]])
    np.testing.assert_allclose(np.diag(mac_matrix(a, a, np.array([1.0, 2.0]))), 1.0)
