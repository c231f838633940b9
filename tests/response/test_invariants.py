"""Invariants of the harmonic solution (hypothesis): Maxwell-Betti reciprocity and the power
balance of the steady state (mean input power = mean dissipated power)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.network import Inertia, Network, Spring
from drivetrain.response import chain_system

positive = st.floats(min_value=0.05, max_value=5.0)


def chain(j, c, d):
    return Network([Inertia("a", j[0]), Inertia("b", j[1]), Inertia("c", j[2]),
                    Spring("s1", "a", "b", 1e3 * c[0], d[0]),
                    Spring("s2", "b", "c", 1e3 * c[1], d[1]),
                    Spring("s3", "c", "ground", 1e3 * c[2], d[2])])


@settings(max_examples=40, deadline=None)
@given(st.lists(positive, min_size=3, max_size=3), st.lists(positive, min_size=3, max_size=3),
       st.lists(positive, min_size=3, max_size=3), st.floats(min_value=1.0, max_value=400.0),
       st.sampled_from(["elements", "zeta=0.03", "elements, rayleigh=0.5,1e-4"]))
def test_reciprocity(j, c, d, omega, damping):
    net = chain(j, c, d)
    at_a = chain_system(net, damping=damping, node="a")
    at_c = chain_system(net, damping=damping, node="c")
    w = np.array([omega])
    q_a = at_a.solve(w, np.array([1.0]))[0]
    q_c = at_c.solve(w, np.array([1.0]))[0]
    # angle of c under a unit torque at a equals angle of a under a unit torque at c
    ia, ic = net.dofs.index("a"), net.dofs.index("c")
    assert np.isclose(q_a[ic], q_c[ia], rtol=1e-9, atol=1e-15 * abs(q_a).max())


@settings(max_examples=40, deadline=None)
@given(st.lists(positive, min_size=3, max_size=3), st.lists(positive, min_size=3, max_size=3),
       st.lists(positive, min_size=3, max_size=3), st.floats(min_value=1.0, max_value=400.0),
       st.sampled_from(["elements", "zeta=0.03", "elements, zeta=0.1"]))
def test_power_balance(j, c, d, omega, damping):
    system = chain_system(chain(j, c, d), damping=damping, node="a")
    f = 7.0
    q = system.solve(np.array([omega]), np.array([f]))[0]
    velocity = 1j * omega * q
    p_in = 0.5 * np.real(np.conj(f * system.force) @ velocity)
    p_out = 0.5 * np.real(np.conj(velocity) @ system.damping_matrix @ velocity)
    assert np.isclose(p_in, p_out, rtol=1e-8)
