"""Second-order Sobol indices: the Ishigami function, whose variance decomposition is known in
closed form (Ishigami & Homma 1990; Sobol' & Levitan 1999), and a sweep in the linear regime of
eq. (19), where ln f is additive in ln p and no pair interacts."""

from __future__ import annotations

import math

import numpy as np

from drivetrain.sweep import run
from drivetrain.sweep.analysis import sobol_indices
from drivetrain.sweep.designs import Design

A, B = 7.0, 0.1  # the usual Ishigami constants


def ishigami(u: np.ndarray) -> np.ndarray:
    """``sin x1 + a sin^2 x2 + b x3^4 sin x1`` with ``x_i = pi (2 u_i - 1)`` uniform on
    ``[-pi, pi]``."""
    x = math.pi * (2.0 * u - 1.0)
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_exact() -> dict[str, float]:
    """Closed-form partial variances: ``V1 = (1 + b pi^4 / 5)^2 / 2``, ``V2 = a^2 / 8``,
    ``V3 = V12 = V23 = 0``, ``V13 = 8 b^2 pi^8 / 225``, total
    ``V = a^2 / 8 + b pi^4 / 5 + b^2 pi^8 / 18 + 1 / 2``."""
    p4, p8 = math.pi**4, math.pi**8
    v = A**2 / 8 + B * p4 / 5 + B**2 * p8 / 18 + 0.5
    return {"S1": (1 + B * p4 / 5) ** 2 / 2 / v, "S2": A**2 / 8 / v, "S3": 0.0,
            "S12": 0.0, "S23": 0.0, "S13": 8 * B**2 * p8 / 225 / v}


def test_ishigami_second_order_indices_equal_the_closed_form():
    design = Design("saltelli", 8192, seed=11, dims=3, second_order=True)
    assert design.n_total == 8192 * (2 * 3 + 2)
    u = design.block(0, design.n_total)
    names = ["x1", "x2", "x3"]
    si = sobol_indices(design.problem(names), ishigami(u), second_order=True, seed=3)
    exact = ishigami_exact()
    assert abs(exact["S13"] - 0.2437) < 5e-4  # the published value of S13
    for k, name in enumerate(names, start=1):
        s = si[name]
        assert abs(s["S1"] - exact[f"S{k}"]) <= 3 * s["S1_conf"] + 0.01, (name, s)
    for i, j in ((1, 2), (1, 3), (2, 3)):
        a, b = f"x{i}", f"x{j}"
        got, conf = si[a]["S2"][b], si[a]["S2_conf"][b]
        assert got == si[b]["S2"][a]  # symmetric
        assert abs(got - exact[f"S{i}{j}"]) <= 3 * conf + 0.02, (a, b, got, conf)
    # the interaction x1-x3 is the whole difference between total and first order of x3
    assert abs(si["x3"]["ST"] - exact["S13"]) <= 3 * si["x3"]["ST_conf"] + 0.01


def test_small_lognormal_scatter_has_no_pair_interaction():
    # eq. (19) linearised: ln f = ln f0 + sum_k s_k ln(p_k / p0_k) is additive, so S2 -> 0
    spec = {"vehicle": "reference-6cyl", "seed": 2,
            "design": {"method": "saltelli", "samples": 4096, "second_order": True},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.02},
                           "c7": {"dist": "lognormal", "rel_sd": 0.02, "tie": ["c8"]},
                           "j3": {"dist": "lognormal", "rel_sd": 0.02}},
            "evaluate": [{"kind": "modal", "use_case": "shuffle=1:1"}]}
    result = run(spec)
    assert result.dataset.sizes["sample"] == 4096 * (2 * 3 + 2)
    si = result.sobol("shuffle", log=True)
    labels = list(si)
    for a in labels:
        for b in labels:
            if a != b:
                assert abs(si[a]["S2"][b]) <= 3 * si[a]["S2_conf"][b] + 0.01, (a, b, si[a])
    assert "S2" in result.to_dict()["outputs"]["shuffle"]["sobol"][labels[0]]
