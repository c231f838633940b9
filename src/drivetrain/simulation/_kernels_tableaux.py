"""The Butcher tableaux of the compiled integrators and their dense output.

One embedded explicit Runge-Kutta pair is a tableau (Hairer, Norsett & Wanner, *Solving Ordinary
Differential Equations I*, 2nd ed., §II.1 and §II.4): nodes ``c``, the strictly lower triangular
stage matrix ``A``, the weights ``b`` of the propagated solution and ``b_hat`` of the embedded
one; both tableaux here are FSAL (the last row of ``A`` is ``b`` and ``c = 1`` there: the last
stage is ``f(t + h, y_{n+1})``, the first stage of the next step). :class:`Tableau` holds the
exact rational coefficients (the tests check the order conditions on them); the module-level
float arrays (``DP5_*``, ``RK43_*``) are the same numbers rounded once, which numba freezes into
the driver (:mod:`drivetrain.simulation._kernels_rk`).

``DOPRI5``: Dormand & Prince, *A family of embedded Runge-Kutta formulae*, J. Comput. Appl.
Math. 6 (1980) 19-26 (order 5, embedded order 4), the error weights ``E = b_hat - b`` and the
free quartic interpolant ``P`` of Shampine, *Some practical Runge-Kutta formulas*, Math. Comp.
46 (1986) 135-150, as in ``scipy.integrate.RK45``: ``y(t + theta h) = y + h sum_j k_j
sum_q P[j, q] theta^(q+1)``.

``RK43``: the classic fourth-order Runge-Kutta method (c = (0, 1/2, 1/2, 1)) with the FSAL
stage ``k5 = f(t + h, y_{n+1})`` and the third-order ``b_hat = (1/6, 1/3, 1/3, 1/6 + d, -d)``,
``d = 1/6`` (it satisfies the four third-order conditions for any ``d``), so ``err = h d (k5 -
k4)``; dense output is the cubic Hermite interpolant on the step's ends.

Two things of a method are not data: the arithmetic of its solution and error combination
(:data:`COMBINE_WEIGHTS`, the weighted sums of ``b`` and ``E`` in stage order; or
:data:`COMBINE_RK4`, the classic ``h/6 (k1 + 2 (k2 + k3) + k4)`` and ``h d (k5 - k4)``, equal to
the weighted sums in exact arithmetic, rounded differently) and its interpolant family
(:data:`DENSE_FREE` with ``P``, :data:`DENSE_HERMITE`). Both are kept as the two integrators
were written, so the results are bit for bit those of the former separate kernels.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction as F

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

__all__ = ["DOPRI5", "METHOD_DOPRI5", "METHOD_RK43", "RK43", "TABLEAUX", "Tableau",
           "interpolate"]

METHOD_DOPRI5, METHOD_RK43 = 0, 1
"""The method numbers the driver takes (index of :data:`TABLEAUX`)."""
COMBINE_WEIGHTS, COMBINE_RK4 = 0, 1
DENSE_FREE, DENSE_HERMITE = 0, 1


@dataclass(frozen=True)
class Tableau:
    """An embedded explicit Runge-Kutta pair with its step-size controller.

    Attributes
    ----------
    c, a, b, b_hat
        Nodes (s), stage matrix (s x s, strictly lower triangular), weights of the solution of
        order ``order`` and of the embedded one of order ``order_hat`` (s each), exact.
    e
        The error weights the kernel uses (``b_hat - b``, or its negative: the error norm
        does not see the sign), exact.
    p
        Coefficients of the free interpolant (s x 4; empty for the Hermite interpolant).
    alpha, beta
        Exponents of the PI controller ``fac = 0.9 err^-alpha err_old^beta`` (``beta = 0``: the
        plain controller).
    reject_exponent, fac_max
        ``fac = max(0.2, 0.9 err^-reject_exponent)`` after a rejected step; the largest growth
        of an accepted step (1 right after a rejection).
    at_end
        Stages (other than the FSAL one) evaluated at the step's end time itself rather than
        at ``t + c h`` (the same time unless the step was cut to a stop).
    """

    name: str
    c: tuple[F, ...]
    a: tuple[tuple[F, ...], ...]
    b: tuple[F, ...]
    b_hat: tuple[F, ...]
    e: tuple[F, ...]
    p: tuple[tuple[F, ...], ...]
    order: int
    order_hat: int
    combine: int
    dense: int
    alpha: float
    beta: float
    reject_exponent: float
    fac_max: float
    at_end: tuple[bool, ...]

    @property
    def stages(self) -> int:
        """Number of stages, the FSAL stage included."""
        return len(self.c)

    @property
    def fsal(self) -> bool:
        """The last stage is ``f(t + h, y_{n+1})`` (last row of ``A`` equal to ``b``, ``c = 1``)."""
        return self.c[-1] == 1 and self.a[-1] == self.b


def _lower(rows: list[list[F]], s: int) -> tuple[tuple[F, ...], ...]:
    return tuple(tuple(list(r) + [F(0)] * (s - len(r))) for r in rows)


_DP_B = (F(35, 384), F(0), F(500, 1113), F(125, 192), F(-2187, 6784), F(11, 84), F(0))
DOPRI5 = Tableau(
    name="dopri5",
    c=(F(0), F(1, 5), F(3, 10), F(4, 5), F(8, 9), F(1), F(1)),
    a=_lower([[],
              [F(1, 5)],
              [F(3, 40), F(9, 40)],
              [F(44, 45), F(-56, 15), F(32, 9)],
              [F(19372, 6561), F(-25360, 2187), F(64448, 6561), F(-212, 729)],
              [F(9017, 3168), F(-355, 33), F(46732, 5247), F(49, 176), F(-5103, 18656)],
              list(_DP_B[:6])], 7),
    b=_DP_B,
    b_hat=(F(5179, 57600), F(0), F(7571, 16695), F(393, 640), F(-92097, 339200),
           F(187, 2100), F(1, 40)),
    e=(F(-71, 57600), F(0), F(71, 16695), F(-71, 1920), F(17253, 339200), F(-22, 525),
       F(1, 40)),
    p=((F(1), F(-8048581381, 2820520608), F(8663915743, 2820520608),
        F(-12715105075, 11282082432)),
       (F(0), F(0), F(0), F(0)),
       (F(0), F(131558114200, 32700410799), F(-68118460800, 10900136933),
        F(87487479700, 32700410799)),
       (F(0), F(-1754552775, 470086768), F(14199869525, 1410260304),
        F(-10690763975, 1880347072)),
       (F(0), F(127303824393, 49829197408), F(-318862633887, 49829197408),
        F(701980252875, 199316789632)),
       (F(0), F(-282668133, 205662961), F(2019193451, 616988883),
        F(-1453857185, 822651844)),
       (F(0), F(40617522, 29380423), F(-110615467, 29380423), F(69997945, 29380423))),
    order=5, order_hat=4, combine=COMBINE_WEIGHTS, dense=DENSE_FREE,
    # PI control of the code DOPRI5 (Hairer et al. §II.4): alpha = 0.2 - 0.75 beta, beta = 0.04
    alpha=0.17, beta=0.04, reject_exponent=0.2, fac_max=10.0,
    at_end=(False,) * 7,
)

_RK_B = (F(1, 6), F(1, 3), F(1, 3), F(1, 6), F(0))
_RK_D = F(1, 6)
RK43 = Tableau(
    name="rk43",
    c=(F(0), F(1, 2), F(1, 2), F(1), F(1)),
    a=_lower([[], [F(1, 2)], [F(0), F(1, 2)], [F(0), F(0), F(1)], list(_RK_B[:4])], 5),
    b=_RK_B,
    b_hat=(F(1, 6), F(1, 3), F(1, 3), F(1, 6) + _RK_D, -_RK_D),
    e=(F(0), F(0), F(0), -_RK_D, _RK_D),
    p=(),
    order=4, order_hat=3, combine=COMBINE_RK4, dense=DENSE_HERMITE,
    alpha=0.25, beta=0.0, reject_exponent=0.25, fac_max=5.0,
    # the fourth stage at the step's end as cut (the FSAL stage is there in both methods)
    at_end=(False, False, False, True, False),
)

TABLEAUX = (DOPRI5, RK43)
"""By method number (:data:`METHOD_DOPRI5`, :data:`METHOD_RK43`)."""


def _vector(values: tuple[F, ...]) -> np.ndarray:
    return np.array([float(v) for v in values])


def _matrix(rows: tuple[tuple[F, ...], ...], width: int) -> np.ndarray:
    return np.array([[float(v) for v in r] for r in rows]).reshape(len(rows), width)


# the rounded coefficients, frozen into the compiled driver (float(Fraction) rounds correctly,
# as the quotient of the two exactly representable integers does)
DP5_C = _vector(DOPRI5.c)
DP5_A = _matrix(DOPRI5.a, 7)
DP5_B = _vector(DOPRI5.b)
DP5_E = _vector(DOPRI5.e)
DP5_P = _matrix(DOPRI5.p, 4)
DP5_AT_END = np.array(DOPRI5.at_end)
RK43_C = _vector(RK43.c)
RK43_A = _matrix(RK43.a, 5)
RK43_B = _vector(RK43.b)
RK43_E = _vector(RK43.e)
RK43_P = np.zeros((5, 4))  # unused: the Hermite interpolant needs only the step's ends
RK43_AT_END = np.array(RK43.at_end)
RK43_D = float(_RK_D)
DP5_CONTROL = (DOPRI5.alpha, DOPRI5.beta, DOPRI5.reject_exponent, DOPRI5.fac_max)
RK43_CONTROL = (RK43.alpha, RK43.beta, RK43.reject_exponent, RK43.fac_max)
DP5_KIND = (DOPRI5.combine, DOPRI5.dense)
RK43_KIND = (RK43.combine, RK43.dense)


@njit(cache=True, inline="always")
def interpolate(dense, p, theta, h, y, y_new, kk, out, dout, rate):
    """Dense output at ``t + theta h`` into ``out`` and, if ``rate``, its time derivative into
    ``dout``: the free interpolant ``y + h sum_j k_j sum_q p[j, q] theta^(q+1)`` of the stages
    ``kk`` (``dense`` = :data:`DENSE_FREE`), or the cubic Hermite interpolant between ``(y,
    kk[0])`` and ``(y_new, kk[-1])`` (:data:`DENSE_HERMITE`)."""
    ny = y.shape[0]
    if dense == DENSE_FREE:
        ns = kk.shape[0]
        th2 = theta * theta
        th3 = th2 * theta
        th4 = th3 * theta
        for i in range(ny):
            acc = 0.0
            dacc = 0.0
            for j in range(ns):
                acc += kk[j, i] * (p[j, 0] * theta + p[j, 1] * th2 + p[j, 2] * th3
                                   + p[j, 3] * th4)
                if rate:
                    dacc += kk[j, i] * (p[j, 0] + 2.0 * p[j, 1] * theta + 3.0 * p[j, 2] * th2
                                        + 4.0 * p[j, 3] * th3)
            out[i] = y[i] + h * acc
            if rate:
                dout[i] = dacc
    else:
        last = kk.shape[0] - 1
        s2 = theta * theta
        s3 = s2 * theta
        h00 = 2.0 * s3 - 3.0 * s2 + 1.0
        h10 = s3 - 2.0 * s2 + theta
        h01 = -2.0 * s3 + 3.0 * s2
        h11 = s3 - s2
        d00 = 6.0 * s2 - 6.0 * theta
        d10 = 3.0 * s2 - 4.0 * theta + 1.0
        d11 = 3.0 * s2 - 2.0 * theta
        for i in range(ny):
            out[i] = h00 * y[i] + h10 * h * kk[0, i] + h01 * y_new[i] + h11 * h * kk[last, i]
            if rate:
                dout[i] = ((d00 * (y[i] - y_new[i])) / h + d10 * kk[0, i]
                           + d11 * kk[last, i])
