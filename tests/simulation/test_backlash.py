"""Backlash (a dead zone in a spring, ``ElastoBacklash2`` contact law) with located events,
checked against closed forms: free flight across the gap, the restitution of a linear
spring-dashpot contact that ends when its force reaches zero, and the energy bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from drivetrain.network import Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel
from drivetrain.simulation.reference import ReferenceRHS
from drivetrain.simulation.torque import TorqueInput

ZERO = TorqueInput.constant(0.0)
METHODS = ("rk43", "dopri5")


def _tight(method: str) -> CompiledSolver:
    return CompiledSolver(method=method, rtol=1e-10, atol_torque=1e-10, atol_speed=1e-10)


def _contact(zeta: float, lash: float = 0.02, j: float = 0.5, c: float = 2000.0):
    """One inertia on a backlash spring to ground; damping for the damping ratio ``zeta``."""
    d = 2.0 * zeta * math.sqrt(c * j)
    net = Network([Inertia("j", j), Spring("k", "j", "ground", c, d, lash=lash)])
    return DrivetrainModel(net, "j"), j, c, d


def _restitution(zeta: float) -> tuple[float, float]:
    """Closed form for ``x'' + 2 zeta w x' + w^2 x = 0``, ``x(0) = 0``, ``x'(0) = 1`` (unit w):
    contact ends when the force ``x + 2 zeta x'`` reaches zero, at ``w_d t* = pi -
    atan(2 a w_d / (1 - 2 a^2))`` (``a = zeta``); returns ``(t*, e = -x'(t*))``."""
    a = zeta
    wd = math.sqrt(1.0 - zeta * zeta)
    ts = (math.pi - math.atan(2.0 * a * wd / (1.0 - 2.0 * a * a))) / wd
    xd = math.exp(-a * ts) * (math.cos(wd * ts) - a / wd * math.sin(wd * ts))
    return ts, -xd


@pytest.mark.parametrize("method", METHODS)
def test_free_flight_across_the_gap_takes_gap_over_relative_speed(method):
    # two free inertias joined by a backlash spring, at constant speeds inside the gap
    lash, z0, w1, w2 = 0.03, -0.004, 7.0, 4.5
    net = Network([Inertia("a", 0.2), Inertia("b", 0.3),
                   Spring("k", "a", "b", 5000.0, 2.0, lash=lash)])
    model = DrivetrainModel(net, "a")
    t_contact = (0.5 * lash - z0) / (w1 - w2)
    eps = 1e-9 * t_contact
    t_eval = np.array([0.0, 0.5 * t_contact, t_contact - eps, t_contact + eps, 1.5 * t_contact])
    out = _tight(method).solve(model, np.array([z0, w1, w2, 0.0]), ZERO, t_eval)
    np.testing.assert_array_equal(out.modes[:, 0], [0, 0, 0, 1, 1])
    # in the gap nothing acts: the speeds are the start speeds to round-off
    np.testing.assert_allclose(out.y[:3, 1:3], [[w1, w2]] * 3, rtol=1e-14)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("zeta", [0.05, 0.1, 0.2, 0.3])
def test_restitution_matches_the_closed_form_of_the_spring_dashpot(method, zeta):
    model, j, c, _ = _contact(zeta, lash=0.2)
    w0 = 2.0
    om = math.sqrt(c / j)
    ts, e = _restitution(zeta)
    t_contact = 0.1 / w0
    t_sep = t_contact + ts / om
    t_eval = np.array([0.0, t_contact + 0.5 * ts / om, t_sep + 1e-3, t_sep + 2e-3])
    out = _tight(method).solve(model, np.array([0.0, w0, 0.0]), ZERO, t_eval)
    np.testing.assert_array_equal(out.modes[:, 0], [0, 1, 0, 0])
    assert -out.y[2, 1] / w0 == pytest.approx(e, rel=1e-7)
    assert out.y[3, 1] == pytest.approx(out.y[2, 1], rel=1e-12)  # free flight again


def test_restitution_closed_form_reproduces_the_published_table():
    # Schwager & Poeschel, Granular Matter 2007 (contact ends at zero force): e(zeta)
    table = {0.05: 0.859, 0.1: 0.744, 0.2: 0.572, 0.3: 0.451}
    for zeta, e in table.items():
        assert _restitution(zeta)[1] == pytest.approx(e, abs=6e-4)


@pytest.mark.parametrize("method", METHODS)
def test_energy_bookkeeping_through_a_damped_impact(method):
    zeta = 0.15
    model, j, c, d = _contact(zeta, lash=0.2)
    b = 0.1
    w0 = 2.0
    om = math.sqrt(c / j)
    ts, _ = _restitution(zeta)
    t_contact = b / w0
    # samples inside the contact only (both ends are exact: the root and the closed form)
    n = 2001
    t_in = t_contact + np.linspace(0.0, ts / om, n)[1:-1]
    out = _tight(method).solve(model, np.array([0.0, w0, 0.0]), ZERO,
                               np.concatenate([[0.0], t_in]))
    z, w = out.y[1:, 0], out.y[1:, 1]
    assert np.all(out.modes[1:, 0] == 1)
    energy = 0.5 * j * w**2 + 0.5 * c * (z - b) ** 2
    # dissipated by the contact dashpot: int d w^2 dt (Simpson on the uniform grid)
    from scipy.integrate import cumulative_simpson

    power = d * w**2
    dissipated = cumulative_simpson(power, x=t_in, initial=0.0)
    e0 = 0.5 * j * w0**2
    # from the contact start to the first sample: d w0^2 dt to second order
    first = d * 0.5 * (w0**2 + w[0] ** 2) * (t_in[0] - t_contact)
    np.testing.assert_allclose(energy + dissipated + first, e0, rtol=2e-6)
    # undamped: the energy is conserved through the impact and back into the gap
    model0, *_ = _contact(0.0, lash=0.2)
    t_all = np.linspace(0.0, 0.3, 301)
    out0 = _tight(method).solve(model0, np.array([0.0, w0, 0.0]), ZERO, t_all)
    np.testing.assert_allclose(model0.energy(out0.y), e0, rtol=1e-8)
    assert set(np.unique(out0.modes[:, 0])) == {-1, 0, 1}


@pytest.mark.parametrize("method", METHODS)
def test_impacts_do_not_collapse_the_step(method):
    # a rattling inertia: many impacts, each costs about one extra (truncated) step
    model, *_ = _contact(0.05, lash=0.01)
    out = CompiledSolver(method=method).solve(model, np.array([0.0, 3.0, 0.0]), ZERO,
                                              np.linspace(0.0, 1.0, 11))
    stats = out.stats
    assert stats["n_events"] > 20
    assert stats["n_rejected"] <= 0.1 * stats["n_steps"]
    plain = DrivetrainModel(Network([Inertia("j", 0.5), Spring("k", "j", "ground", 2000.0,
                                                               2.0 * 0.05 * math.sqrt(1000.0))]),
                            "j")
    ref = CompiledSolver(method=method).solve(plain, np.array([0.0, 3.0, 0.0]), ZERO,
                                              np.linspace(0.0, 1.0, 11))
    assert stats["n_steps"] <= 2 * ref.stats["n_steps"] + 3 * stats["n_events"]


def test_kernel_and_numpy_reference_agree_in_every_mode():
    rng = np.random.default_rng(4)
    net = Network([Inertia("a", 0.2), Inertia("b", 0.3), Inertia("c", 0.1),
                   Spring("k1", "a", "b", 5000.0, 2.0, lash=0.03),
                   Spring("k2", "b", "c", 800.0, 1.0, lash=0.1),
                   Spring("k3", "c", "ground", 300.0, 0.5)])
    model = DrivetrainModel(net, "a")
    torque = TorqueInput.constant(12.0)
    for _ in range(20):
        y = rng.standard_normal(model.ny) * 0.1
        modes = rng.integers(-1, 2, model.n_modes)
        fast = model.rhs(0.3, y, torque, modes)
        slow = ReferenceRHS(model, torque, modes)(0.3, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-12)


def test_the_start_modes_follow_the_contact_rule():
    model, j, c, d = _contact(0.1, lash=0.2)
    # overlap but the dashpot pulls apart harder than the spring pushes: no contact
    assert model.start_modes(np.array([0.11, -0.01 * c / d * 2.0, 0.0]))[0] == 0
    assert model.start_modes(np.array([0.11, 0.0, 0.0]))[0] == 1
    assert model.start_modes(np.array([-0.11, 0.0, 0.0]))[0] == -1
    assert model.start_modes(np.array([0.05, 5.0, 0.0]))[0] == 0


@settings(max_examples=16, deadline=None)
@given(lash=st.sampled_from([0.0, 1e-14, 1e-12, 1e-10]), w0=st.floats(0.5, 5.0),
       method=st.sampled_from(METHODS), h_max=st.sampled_from([1e-2, 2e-3]))
@example(lash=1e-12, w0=1.3, method="rk43", h_max=1e-2)  # flew through: 28 x the amplitude
def test_a_tiny_gap_behaves_like_the_linear_spring(lash, w0, method, h_max):
    # an undamped inertia on a backlash spring: with a gap of 1e-12 rad the contact must never
    # be missed (an event whose new mode's margin is already negative switches again at once;
    # formerly the body flew through the flank, 145 x the linear amplitude under rk43). Against
    # the linear spring's closed form z = (w0 / om) sin(om t): to 1e-6 of the amplitude at
    # tight tolerances (plus the gap's own phase shift, 2 b / w0 per crossing: < 1e-7 here)
    j, c = 0.5, 2000.0
    om = math.sqrt(c / j)
    model = DrivetrainModel(Network([Inertia("j", j), Spring("k", "j", "ground", c,
                                                             lash=lash)]), "j")
    t = np.linspace(0.0, 0.5, 2001)
    y0 = model.state(speed={"j": w0})
    solver = CompiledSolver(method=method, rtol=1e-11, atol_torque=1e-10, atol_speed=1e-11,
                            h_max=h_max)
    out = solver.solve(model, y0, ZERO, t)
    amp = w0 / om
    np.testing.assert_allclose(out.y[:, 0], amp * np.sin(om * t), rtol=0, atol=1e-6 * amp)
    # at the default tolerances: never through the flank (the amplitude to the error control)
    out = CompiledSolver(method=method, h_max=h_max).solve(model, y0, ZERO, t)
    assert np.max(np.abs(out.y[:, 0])) == pytest.approx(amp + 0.5 * lash, rel=1e-4)
