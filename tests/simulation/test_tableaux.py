"""The Butcher tableaux of the compiled integrators (:mod:`drivetrain.simulation._kernels_tableaux`)
and the one driver over them (:func:`drivetrain.simulation._kernels_rk.drive`).

The order conditions are built here from the rooted trees (Butcher; Hairer, Norsett & Wanner,
*Solving Ordinary Differential Equations I*, 2nd ed., §II.2, Theorem 2.13): a method has order
``p`` iff ``sum_i b_i Phi_i(t) = 1 / gamma(t)`` for every tree ``t`` with at most ``p`` nodes,
checked in exact rational arithmetic on the tableaux' coefficients, and shown to fail at
``p + 1`` (the order is not higher). The driver then reaches those orders on the undamped
oscillator, whose closed form is ``omega(t) = omega_0 cos(w t)``: the global error of fixed
steps falls as ``h^p``, the dense output between the steps as ``h^4`` or better, and the number
of adaptive steps grows as ``tol^(-1/(p_hat + 1))`` (the local error estimate is of order
``p_hat + 1``).
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from drivetrain.network import Inertia, Network, Spring
from drivetrain.simulation import DrivetrainModel, TorqueInput
from drivetrain.simulation import _kernels_tableaux as tab
from drivetrain.simulation._kernels_rk import drive

Tree = tuple  # a rooted tree: the sorted tuple of its subtrees


def _canonical(tree: Tree) -> Tree:
    return tuple(sorted(_canonical(child) for child in tree))


def _grow(tree: Tree) -> set[Tree]:
    """Every tree with one more node: a leaf added to the root or to any node below."""
    out = {_canonical(tree + ((),))}
    for i, child in enumerate(tree):
        for bigger in _grow(child):
            out.add(_canonical(tree[:i] + (bigger,) + tree[i + 1:]))
    return out


def trees(order: int) -> list[Tree]:
    """All rooted trees with ``order`` nodes."""
    level: set[Tree] = {()}
    for _ in range(order - 1):
        level = set().union(*(_grow(t) for t in level))
    return sorted(level)


def _nodes(tree: Tree) -> int:
    return 1 + sum(_nodes(c) for c in tree)


def _density(tree: Tree) -> int:
    return _nodes(tree) * math.prod(_density(c) for c in tree)


def _phi(tree: Tree, a: tuple) -> list[Fraction]:
    """Elementary weights ``Phi_i(t)``: the product over the subtrees of ``sum_j a_ij Phi_j``."""
    s = len(a)
    out = [Fraction(1)] * s
    for child in tree:
        inner = _phi(child, a)
        for i in range(s):
            out[i] *= sum(a[i][j] * inner[j] for j in range(s))
    return out


def _conditions_hold(weights: tuple, a: tuple, order: int) -> bool:
    return all(sum(w * p for w, p in zip(weights, _phi(t, a), strict=True))
               == Fraction(1, _density(t)) for t in trees(order))


def test_the_trees_are_counted_right():
    # rooted trees with 1..6 nodes: 1, 1, 2, 4, 9, 20 (OEIS A000081)
    assert [len(trees(n)) for n in range(1, 7)] == [1, 1, 2, 4, 9, 20]
    assert _density(((), ())) == 3 and _density((((),),)) == 6  # b.c^2 = 1/3, b.Ac = 1/6


@pytest.mark.parametrize("t", tab.TABLEAUX, ids=lambda t: t.name)
def test_the_tableau_has_its_order_and_no_more(t):
    s = t.stages
    assert len(t.a) == s and all(len(row) == s for row in t.a)
    assert all(t.a[i][j] == 0 for i in range(s) for j in range(i, s))  # explicit
    assert all(sum(row) == ci for row, ci in zip(t.a, t.c, strict=True))  # row sums = c
    assert t.fsal  # last row of A is b, at c = 1
    for order in range(1, t.order + 1):
        assert _conditions_hold(t.b, t.a, order), (t.name, order)
    assert not _conditions_hold(t.b, t.a, t.order + 1)
    for order in range(1, t.order_hat + 1):
        assert _conditions_hold(t.b_hat, t.a, order), (t.name, "b_hat", order)
    assert not _conditions_hold(t.b_hat, t.a, t.order_hat + 1)
    # the error weights are the difference of the two solutions (the norm ignores the sign)
    diff = tuple(bh - b for bh, b in zip(t.b_hat, t.b, strict=True))
    assert t.e in (diff, tuple(-d for d in diff))
    assert 0 < t.beta < t.alpha < 1 or (t.beta == 0 and t.alpha == Fraction(1, t.order_hat + 1))


def test_the_first_conditions_written_out():
    # the ones the brief of the method names, without the tree machinery
    for t in tab.TABLEAUX:
        b, c, a = t.b, t.c, t.a
        ac = [sum(a[i][j] * c[j] for j in range(t.stages)) for i in range(t.stages)]
        assert sum(b) == 1
        assert sum(bi * ci for bi, ci in zip(b, c, strict=True)) == Fraction(1, 2)
        assert sum(bi * ci ** 2 for bi, ci in zip(b, c, strict=True)) == Fraction(1, 3)
        assert sum(bi * x for bi, x in zip(b, ac, strict=True)) == Fraction(1, 6)
        assert sum(bi * ci ** 3 for bi, ci in zip(b, c, strict=True)) == Fraction(1, 4)


def test_the_free_interpolant_of_dopri5_is_of_order_four_and_ends_on_the_solution():
    """``b_j(theta) = sum_q P[j, q] theta^(q+1)``: ``sum_j b_j(theta) Phi_j(t) =
    theta^|t| / gamma(t)`` for every tree up to 4 nodes (Hairer et al. §II.6), as polynomials
    in theta; ``b_j(1) = b_j``."""
    t = tab.DOPRI5
    for order in range(1, 5):
        for tree in trees(order):
            phi = _phi(tree, t.a)
            for q in range(4):
                coef = sum(t.p[j][q] * phi[j] for j in range(t.stages))
                assert coef == (Fraction(1, _density(tree)) if q + 1 == order else 0)
    assert all(sum(row) == b for row, b in zip(t.p, t.b, strict=True))


def test_the_compiled_coefficients_are_the_exact_ones_rounded_once():
    for t, c, a, b, e in ((tab.DOPRI5, tab.DP5_C, tab.DP5_A, tab.DP5_B, tab.DP5_E),
                          (tab.RK43, tab.RK43_C, tab.RK43_A, tab.RK43_B, tab.RK43_E)):
        for exact, rounded in ((t.c, c), (t.b, b), (t.e, e)):
            for x, y in zip(exact, rounded, strict=True):
                assert y == x.numerator / x.denominator  # IEEE division rounds correctly
        for row, rrow in zip(t.a, a, strict=True):
            assert [x.numerator / x.denominator for x in row] == list(rrow)
    assert tab.RK43_D == 1.0 / 6.0
    assert tab.RK43.e == (0, 0, 0, -Fraction(1, 6), Fraction(1, 6))  # err = h d (k5 - k4)


def test_the_classic_shortcut_of_the_driver_holds_for_the_tableau():
    # the driver forms the stages of a COMBINE_RK4 tableau as y + (c_s h) k_{s-1}: only right
    # if every stage row but the FSAL one has c_s on the subdiagonal and zeros elsewhere
    classic = [t for t in (tab.DOPRI5, tab.RK43) if t.combine == tab.COMBINE_RK4]
    assert classic == [tab.RK43]
    for s in range(1, tab.RK43.stages - 1):
        row = list(tab.RK43.a[s])
        assert row[s - 1] == tab.RK43.c[s]
        assert all(x == 0 for j, x in enumerate(row) if j != s - 1)


def test_the_hermite_interpolant_reproduces_a_cubic():
    # the step's ends of y(t) = 1 + 2 t - t^2 + 0.5 t^3 over [0, h], stages in kk[0], kk[-1]
    h = 0.3

    def y(t):
        return 1.0 + 2.0 * t - t * t + 0.5 * t ** 3

    def dy(t):
        return 2.0 - 2.0 * t + 1.5 * t * t

    kk = np.zeros((5, 1))
    kk[0, 0], kk[4, 0] = dy(0.0), dy(h)
    out, dout = np.empty(1), np.empty(1)
    for theta in (0.0, 0.25, 0.5, 0.9, 1.0):
        tab.interpolate(tab.DENSE_HERMITE, tab.RK43_P, theta, h, np.array([y(0.0)]),
                        np.array([y(h)]), kk, out, dout, True)
        assert out[0] == pytest.approx(y(theta * h), rel=1e-14, abs=1e-14)
        assert dout[0] == pytest.approx(dy(theta * h), rel=1e-13, abs=1e-13)


# ---- the driver on the undamped oscillator
J, C, W0 = 0.05, 2000.0, 3.0
OMEGA = math.sqrt(C / J)
PERIOD = 2.0 * math.pi / OMEGA


def _oscillator():
    model = DrivetrainModel(Network([Inertia("j", J), Spring("k", "j", "ground", C, 0.0)]), "j")
    y0 = model.state(speed={"j": W0})
    return model, y0


def _run(method: int, t_out: np.ndarray, t_end: float, *, h: float = 0.0, tol: float = 1e6):
    """``drive`` with fixed steps ``h`` (tolerances too loose to reject or shrink, ``h_max =
    h``) or, with ``h = 0``, adaptive to the absolute tolerance ``tol``."""
    model, y0 = _oscillator()
    tt, tv, period = TorqueInput.constant(0.0).kernel_table()
    atol = np.full(model.ny, tol)
    out = drive(method, y0, 0.0, t_end, t_out, 0.0, atol, h, h if h > 0 else np.inf,
                10_000_000, np.full(model.ny, np.inf), *model.kernel_args(tt, tv, period),
                model.start_modes(y0))
    assert out[2] == 0  # status
    return model, out


def _speed_error(model, y_out, t_out) -> float:
    return float(np.max(np.abs(y_out[:, model.m] - W0 * np.cos(OMEGA * t_out))))


@pytest.mark.parametrize("t", tab.TABLEAUX, ids=lambda t: t.name)
def test_fixed_steps_converge_with_the_nominal_order(t):
    method = tab.TABLEAUX.index(t)
    # at 1/8 period past a whole one both the phase and the amplitude error show in the speed
    # (RK4's leading error on the oscillator is one of phase, DOPRI5's one of amplitude)
    t_end = 2.125 * PERIOD
    errors, dense = [], []
    for n in (40, 80, 160):  # steps per period
        h = PERIOD / n
        grid = np.array([t_end])
        model, out = _run(method, grid, t_end, h=h)
        assert out[6] == math.ceil(t_end / h - 1e-9)  # fixed steps, the last one cut to t_end
        assert out[7] == 0
        errors.append(_speed_error(model, out[0], grid))
        between = (np.arange(2 * n) + 0.37) * h  # inside the steps: the interpolant
        model, out = _run(method, between, t_end, h=h)
        dense.append(_speed_error(model, out[0], between))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - t.order) < 0.2), orders
    dense_orders = np.log2(np.array(dense[:-1]) / np.array(dense[1:]))
    assert np.all(dense_orders > 3.8), dense_orders


@pytest.mark.parametrize("t", tab.TABLEAUX, ids=lambda t: t.name)
def test_adaptive_steps_follow_the_order_of_the_error_estimate(t):
    """The controller keeps the estimate ``~ h^(p_hat + 1)`` at the tolerance: ``N ~
    tol^(-1/(p_hat + 1))``; and the error follows the tolerance down."""
    method = tab.TABLEAUX.index(t)
    t_end = 5.0 * PERIOD
    grid = np.linspace(0.0, t_end, 11)
    tols = np.array([1e-5, 1e-7, 1e-9])
    steps, errors = [], []
    for tol in tols:
        model, out = _run(method, grid, t_end, tol=tol)
        steps.append(out[6])
        errors.append(_speed_error(model, out[0], grid))
    slopes = np.log(np.array(steps[1:]) / np.array(steps[:-1])) / np.log(tols[:-1] / tols[1:])
    assert np.all(np.abs(slopes - 1.0 / (t.order_hat + 1)) < 0.03), slopes
    assert errors[0] > errors[1] > errors[2]
