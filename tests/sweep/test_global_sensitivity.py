"""Global sensitivity against the paper's local coefficients (eq. (19) linearised) and the
modal evaluation against an independent re-solve of the modified vehicle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.methodology.groups import group_of, scaled_vehicle
from drivetrain.modal import modal_analysis
from drivetrain.sweep import run
from drivetrain.vehicles import load_vehicle
from sweep.support import modal_spec

SIGMAS = {"c4": 0.02, "c7": 0.01, "j2": 0.015, "j3": 0.008, "c2": 0.012}
TIES = {"c7": ["c8"]}


def _local_shares(vehicle, mode_index: int) -> tuple[dict[str, float], float]:
    """(s_k sigma_k)^2 / sum and sqrt(sum), s_k = phi/2 (stiffness), -kappa/2 (inertia) from
    ModalResult.phi/.kappa of the nominal vehicle, written out here from the paper's eq. (19)."""
    modes = modal_analysis(vehicle, 1)
    springs = list(modes.network.spring_names)
    inertias = list(modes.network.inertia_names)
    w = {}
    for name, sigma in SIGMAS.items():
        s = 0.0
        for member in [name, *TIES.get(name, [])]:
            if member in springs:
                s += modes.phi[springs.index(member), mode_index] / 2
            else:
                s -= modes.kappa[inertias.index(member), mode_index] / 2
        w[name] = (s * sigma) ** 2
    total = sum(w.values())
    return {k: v / total for k, v in w.items()}, math.sqrt(total)


def test_first_order_sobol_of_ln_f_tends_to_the_linearisation():
    """Small independent log-normal scatter: S1 of ln f -> (s_k sigma_k)^2 / sum (paper eq. 19).

    Tolerance: the SALib estimate scatters with its bootstrap 95 % half-width ``S1_conf``
    (about 1.96 standard errors; ~0.01 here for N = 8192 base samples); 3 ``S1_conf`` is ~6
    standard errors. The linearisation itself errs by O(sigma) relative (curvature of ln f in
    ln p, |d^2 ln f / d ln p^2| <~ 1): sigma <= 0.02 gives <= 0.02 * share, covered by 0.005.
    """
    params = {k: {"dist": "lognormal", "rel_sd": s, "tie": TIES.get(k, [])}
              for k, s in SIGMAS.items()}
    spec = modal_spec(method="saltelli", samples=8192, chunk=None, seed=11, **params)
    result = run(spec)
    vehicle = load_vehicle("reference-6cyl")
    predicted, sd_lin = _local_shares(vehicle, 0)
    labels = {"c7": "c7+c8"}
    si = result.sobol("shuffle", log=True)
    for name, share in predicted.items():
        got = si[labels.get(name, name)]
        assert got["S1_conf"] < 0.03  # the estimate is informative at all
        assert abs(got["S1"] - share) < 3 * got["S1_conf"] + 0.005, (name, got, share)
        # additive at small scatter: total = first order
        assert abs(got["ST"] - got["S1"]) < 3 * (got["ST_conf"] + got["S1_conf"]) + 0.005
    # the spread of ln f: sd = sqrt(sum (s_k sigma_k)^2); 5 % / 95 % quantiles at -+1.645 sd
    f0 = modal_analysis(vehicle, 1).frequencies_hz[0]
    q = result.quantiles("shuffle")
    assert math.log(q["0.95"] / f0) == pytest.approx(1.6449 * sd_lin, rel=0.05)
    assert math.log(q["0.05"] / f0) == pytest.approx(-1.6449 * sd_lin, rel=0.05)
    # the result's own local prediction is the same formula
    local = result.local_prediction("shuffle")
    assert local["c7+c8"] == pytest.approx(predicted["c7"], rel=1e-9)


def test_modal_outputs_equal_a_resolve_of_the_modified_vehicle():
    """Each sample's frequencies = modal_analysis (numpy/LAPACK path) of the vehicle rebuilt
    with the sampled factors (tied c7+c8 by the same factor)."""
    result = run(modal_spec(samples=40, chunk=16))
    vehicle = load_vehicle("reference-6cyl")
    factor = result.dataset["factor"].values
    labels = result.problem.labels
    for i in (0, 17, 39):
        groups = {group_of(vehicle, tuple(label.split("+"))): float(factor[i, g])
                  for g, label in enumerate(labels)}
        car = scaled_vehicle(vehicle, groups)
        assert car.get("c8") / vehicle.get("c8") == pytest.approx(factor[i, labels.index("c7+c8")])
        f1 = modal_analysis(car, 1).frequencies_hz[0]
        f5 = modal_analysis(car, 5).frequencies_hz[1]
        assert result.values("shuffle")[i] == pytest.approx(f1, rel=1e-10)
        assert result.values("boom")[i] == pytest.approx(f5, rel=1e-10)


def test_share_outside_band_and_quantiles_of_lognormal_scatter_of_one_inertia():
    """Scatter of one parameter only: ln f = ln f0 + ... is monotone in ln p, so the share of
    f outside [f(p at -1 sd), f(p at +1 sd)] is 2 (1 - Phi(1)) = 0.3173 whatever the curvature."""
    from scipy import stats

    vehicle = load_vehicle("reference-6cyl")
    sigma = 0.2
    spec = modal_spec(samples=40000, chunk=None, c4={"dist": "lognormal", "rel_sd": sigma})
    result = run(spec)
    ends = [modal_analysis(vehicle.with_values({"c4": vehicle.get("c4") * math.exp(z * sigma)}),
                           1).frequencies_hz[0] for z in (-1.0, 1.0)]
    share = result.share_outside("shuffle", min(ends), max(ends))
    expected = 2 * (1 - stats.norm.cdf(1.0))
    sd = math.sqrt(expected * (1 - expected) / 40000)
    assert abs(share - expected) < 5 * sd
    assert result.quantiles("shuffle", (0.5,))["0.5"] == pytest.approx(
        modal_analysis(vehicle, 1).frequencies_hz[0], rel=2e-3)


def test_morris_ranks_like_the_local_coefficients():
    """Morris mu* on the quantile scale ~ |s_k| sigma_k for small scatter: the ranking of the
    groups equals the ranking of |s_k sigma_k| from phi/kappa."""
    params = {k: {"dist": "lognormal", "rel_sd": s, "tie": TIES.get(k, [])}
              for k, s in SIGMAS.items()}
    result = run(modal_spec(method="morris", samples=60, chunk=None, seed=4, **params))
    mu = result.morris("shuffle")
    predicted, _ = _local_shares(load_vehicle("reference-6cyl"), 0)
    labels = {"c7": "c7+c8"}
    order_pred = sorted(predicted, key=predicted.get)
    order_got = sorted(predicted, key=lambda k: mu[labels.get(k, k)]["mu_star"])
    assert order_got == order_pred
    assert np.isfinite([v["mu_star_conf"] for v in mu.values()]).all()


def test_per_sample_slopes_equal_finite_differences():
    """``sensitivities = true``: the slope of each sample equals d ln f / d ln p of the group
    (tied members together), from ln f re-solved with modal_analysis.

    Reference: Richardson extrapolation of central differences, R = (4 D(h/2) - D(h)) / 3, whose
    truncation error is O(h^4). Its error bound, the tolerance: ``|R - D(h/2)|`` (the estimated
    O(h^2) truncation error of D(h/2), which R's error stays far below while h is in the
    asymptotic range) plus the round-off: D(h) errs by ``delta / h``, D(h/2) by ``2 delta / h``,
    so R by ``(4 * 2 + 1) delta / (3 h) = 3 delta / h``, where ``delta``, the error of each
    ln f, follows from the eigensolver: eigenvalues within ``n eps w^2_max`` (LAPACK
    Users' Guide §4.7.1), so ``delta <= n eps (f_max / f_1)^2 / 2`` (~1e-10 here). A forward or
    central difference with h = 1e-5 (the earlier reference) errs by ``delta / h`` ~ 1e-6 on its
    own (measured: 1.1e-6 for c7+c8), as much as the tolerance it was held to.
    """
    spec = modal_spec(samples=6, chunk=None)
    spec["evaluate"][0]["sensitivities"] = True
    result = run(spec)
    vehicle = load_vehicle("reference-6cyl")
    labels = result.problem.labels
    factor = result.dataset["factor"].values
    h = 1e-2
    eps = float(np.finfo(float).eps)
    for i in (0, 5):
        base = {group_of(vehicle, tuple(lab.split("+"))): float(factor[i, g])
                for g, lab in enumerate(labels)}
        nominal = modal_analysis(scaled_vehicle(vehicle, base), 1)
        f = nominal.frequencies_hz
        delta = len(nominal.network.inertia_names) * eps * (f[-1] / f[0]) ** 2 / 2
        for g, group in enumerate(base):

            def ln_f(x, group=group, base=base):
                scaled = dict(base)
                scaled[group] = base[group] * math.exp(x)
                return math.log(modal_analysis(scaled_vehicle(vehicle, scaled),
                                               1).frequencies_hz[0])

            def central(step, ln_f=ln_f):
                return (ln_f(step) - ln_f(-step)) / (2 * step)

            coarse, fine = central(h), central(h / 2)
            reference = (4 * fine - coarse) / 3
            tolerance = abs(reference - fine) + 3 * delta / h
            got = result.values(f"shuffle_slope_{labels[g]}")[i]
            assert abs(got - reference) <= tolerance, (labels[g], got, reference, tolerance)
            assert tolerance < 1e-6  # sharper than the old check (slopes 0.006 .. 0.3)
