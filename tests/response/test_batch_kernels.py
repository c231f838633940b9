"""The compiled batch kernels against the numpy reference and against the single-variant
forced response."""

from __future__ import annotations

import numpy as np
import pytest

from drivetrain.response import forced_response
from drivetrain.response.batch import bandwidth, batch_response
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")
NET = CAR.network(5).grounded(CAR.wheel_nodes)


def _variants(n=7, seed=1):
    rng = np.random.default_rng(seed)
    c = NET.stiffness * np.exp(rng.uniform(-0.5, 0.5, (n, len(NET.springs))))
    j = NET.inertia * np.exp(rng.uniform(-0.3, 0.3, (n, len(NET.inertias))))
    d = NET.damping * np.exp(rng.uniform(-0.5, 0.5, (n, len(NET.springs))))
    return c, j, d


@pytest.mark.parametrize("damping", ["elements", "zeta=0.05", "elements, zeta=0.02",
                                     "rayleigh=0.5,1e-5"])
def test_numba_equals_numpy_reference(damping):
    c, j, d = _variants()
    kw = dict(stiffness=c, inertia=j, element_damping=d, orders=[1.5, 3.0],
              rpm=np.linspace(600, 7000, 41), damping=damping, springs=["c2", "c7"])
    fast = batch_response(CAR, 5, backend="numba", **kw)
    ref = batch_response(CAR, 5, backend="numpy", **kw)
    np.testing.assert_allclose(fast, ref, rtol=1e-9)


def test_batch_equals_single_forced_response():
    c, j, d = _variants(n=3)
    amp = batch_response(CAR, 5, stiffness=c, inertia=j, element_damping=d, orders=[1.5],
                         rpm="600:3000:100", damping="elements")
    for v in range(3):
        car = CAR.with_values({**{s: float(c[v, k]) for k, s in enumerate(NET.spring_names)
                                  if s != "c3"},
                               **{f"{s}.damping": float(d[v, k]) for k, s in
                                  enumerate(NET.spring_names)},
                               "c3[5]": float(c[v, 2]),
                               **{n: float(j[v, k]) for k, n in enumerate(NET.inertia_names)}})
        single = forced_response(car, 5, orders=[1.5], rpm="600:3000:100", refine=False)
        np.testing.assert_allclose(amp[v, 0], single["torque_amplitude"].isel(gear=0, order=0),
                                   rtol=1e-9)


def test_bandwidth_of_the_reference_chain():
    assert bandwidth(NET.mass_matrix(), NET.stiffness_matrix(), NET.damping_matrix()) == 2
