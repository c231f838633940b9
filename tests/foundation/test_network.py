"""The torsional network against matrices and frequencies derived by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.modal import modal_analysis
from drivetrain.network import Differential, Gear, Inertia, Network, NetworkError, Spring
from foundation.helpers import paper_chain, paper_eq9

positive = st.floats(min_value=0.1, max_value=10.0)


@given(c=st.lists(st.floats(1.0, 1e6), min_size=8, max_size=8),
       j=st.lists(st.floats(1e-3, 10.0), min_size=8, max_size=8),
       u3=st.floats(0.5, 5.0), u6=st.floats(2.0, 5.0))
@settings(max_examples=50, deadline=None)
def test_paper_chain_reproduces_eq9_and_eq10(c, j, u3, u6):
    network = paper_chain(j, c, u3, u6)
    assert network.dofs == tuple(f"j{i}" for i in range(1, 9))
    np.testing.assert_allclose(network.stiffness_matrix(), paper_eq9(c, u3, u6),
                               rtol=1e-15, atol=0.0)
    np.testing.assert_array_equal(network.mass_matrix(), np.diag(j))  # eq. (10)
    assert network.has_diagonal_mass


def test_single_inertia_on_a_spring():
    net = Network([Inertia("j", 0.3), Spring("c", "j", "ground", 1200.0)])
    f = modal_analysis(net).frequencies_hz
    assert f[0] == pytest.approx(math.sqrt(1200.0 / 0.3) / (2 * math.pi), rel=1e-14)


def test_two_free_inertias_have_rigid_body_mode_and_closed_form_frequency():
    j1, j2, c = 0.2, 1.7, 5.0e3
    net = Network([Inertia("a", j1), Inertia("b", j2), Spring("c", "a", "b", c)])
    result = modal_analysis(net)
    # the rigid-body mode is counted from the topology and not numbered
    assert net.rigid_body_modes == 1 and result.rigid_body_modes == 1
    assert len(result.frequencies_hz) == 1
    assert result.frequencies_hz[0] == pytest.approx(
        math.sqrt(c * (1 / j1 + 1 / j2)) / (2 * math.pi), rel=1e-12)
    assert np.all(np.isfinite(result.phi)) and np.all(np.isfinite(result.kappa))
    assert "rigid body" not in result.labels


def test_grounded_two_mass_chain_closed_form():
    # j1 -c1- j2 -c2- ground:  det(C - w^2 M) = 0 is a quadratic in w^2
    j1, j2, c1, c2 = 0.5, 2.0, 300.0, 800.0
    net = Network([Inertia("j1", j1), Inertia("j2", j2), Spring("c1", "j1", "j2", c1),
                   Spring("c2", "j2", "ground", c2)])
    a = j1 * j2
    b = -(c1 * j2 + (c1 + c2) * j1)
    cc = c1 * c2
    roots = sorted([(-b - math.sqrt(b * b - 4 * a * cc)) / (2 * a),
                    (-b + math.sqrt(b * b - 4 * a * cc)) / (2 * a)])
    expected = np.sqrt(roots) / (2 * math.pi)
    np.testing.assert_allclose(modal_analysis(net).frequencies_hz, expected, rtol=1e-12)


def test_gear_reflects_stiffness_with_ratio_squared():
    # phi_in = u phi_b, twist = phi_a - u phi_b: w^2 = c (1/j_a + u^2/j_b)
    ja, jb, c, u = 0.1, 3.0, 2.0e3, 4.0
    net = Network([Inertia("a", ja), Inertia("b", jb), Spring("c", "a", "in", c),
                   Gear("g", "in", "b", u)])
    result = modal_analysis(net)
    assert result.rigid_body_modes == 1
    assert result.frequencies_hz[0] == pytest.approx(
        math.sqrt(c * (1 / ja + u**2 / jb)) / (2 * math.pi), rel=1e-12)


def test_rigid_gear_between_two_inertias_refers_the_inertia():
    # phi_a = u phi_b rigidly: one coordinate (a) with j_a + j_b / u^2
    ja, jb, c, u = 0.2, 1.6, 900.0, 2.0
    net = Network([Inertia("a", ja), Inertia("b", jb), Gear("g", "a", "b", u),
                   Spring("c", "a", "ground", c)])
    assert net.dofs == ("a",)
    assert net.mass_matrix()[0, 0] == pytest.approx(ja + jb / u**2, rel=1e-14)
    assert modal_analysis(net).frequencies_hz[0] == pytest.approx(
        math.sqrt(c / (ja + jb / u**2)) / (2 * math.pi), rel=1e-12)


def test_open_differential_symmetric_and_antisymmetric_modes():
    # carrier with inertia jc: symmetric w^2 = 2c/(2j + jc), antisymmetric w^2 = c/j (eq. (7))
    j, jc, c = 0.4, 0.3, 1.0e4
    net = Network([Inertia("l", j), Inertia("r", j), Inertia("carrier", jc),
                   Differential("d", "carrier", "l", "r"),
                   Spring("cl", "l", "ground", c), Spring("cr", "r", "ground", c)])
    assert not net.has_diagonal_mass  # the carrier's inertia couples l and r
    expected = sorted([math.sqrt(2 * c / (2 * j + jc)), math.sqrt(c / j)])
    np.testing.assert_allclose(modal_analysis(net).frequencies_hz,
                               np.array(expected) / (2 * math.pi), rtol=1e-12)


def test_differential_kinematics_and_torque_split():
    # a unit torque on the carrier reaches each output as 1/2 (virtual work, eq. (6) corrected)
    net = Network([Inertia("l", 1.0), Inertia("r", 1.0),
                   Differential("d", "carrier", "l", "r"),
                   Spring("cl", "l", "ground", 1.0), Spring("cr", "r", "ground", 1.0)])
    np.testing.assert_array_equal(net.node_map("carrier"), [0.5, 0.5])
    q = np.array([0.3, -0.1])
    assert net.node_angles(q)[net.nodes.index("carrier")] == pytest.approx(0.1)


def test_spring_torques_follow_gear_ratios_in_static_equilibrium():
    net = paper_chain([1.0] * 8, [1e3, 2e3, 3e3, 4e3, 5e3, 6e3, 7e3, 8e3], 3.0, 3.5)
    # static deflection under 100 N*m on j2, reacted by both wheels: C q = b
    b = 100.0 * net.node_map("j2")
    q = np.linalg.solve(net.stiffness_matrix(), b)
    tau = dict(zip(net.spring_names, net.spring_torques(q), strict=True))
    assert tau["c1"] == pytest.approx(0.0, abs=1e-9)
    for name in ("c2", "c3"):
        assert tau[name] == pytest.approx(100.0, rel=1e-12)
    for name in ("c4", "c5", "c6"):
        assert tau[name] == pytest.approx(300.0, rel=1e-12)
    # the differential splits the final drive output torque 3.5 * 300 equally, eq. (6)
    assert tau["c7"] == pytest.approx(525.0, rel=1e-12)
    assert tau["c8"] == pytest.approx(525.0, rel=1e-12)


@pytest.mark.parametrize("elements, message", [
    ([Inertia("a", 1.0), Spring("c", "a", "m", 1.0), Spring("d", "m", "ground", 1.0)],
     "spring 'c' and spring 'd' join node 'm', which is no inertia"),
    ([Inertia("a", 1.0), Inertia("a", 2.0)], "used twice"),
    ([Inertia("a", -1.0)], "must be positive"),
    ([Inertia("a", 1.0), Spring("c", "a", "ground", float("nan"))], "must be positive"),
    ([Inertia("a", 1.0), Spring("c", "a", "a", 1.0)], "to itself"),
    ([Inertia("a", 1.0), Gear("g", "a", "b", 0.0)], "non-zero"),
])
def test_invalid_networks_are_rejected(elements, message):
    with pytest.raises(NetworkError, match=message):
        Network(elements)


def test_grounding_drops_inertias_and_keeps_springs():
    net = Network([Inertia("a", 1.0), Inertia("b", 2.0), Spring("c", "a", "b", 10.0)])
    fixed = net.grounded(["b"])
    assert fixed.dofs == ("a",)
    assert fixed.stiffness_matrix()[0, 0] == 10.0
