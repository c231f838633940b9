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


@pytest.mark.parametrize("damping", ["elements", "zeta=0.05", "rayleigh=0.5,1e-5"])
def test_one_pass_outputs_equal_the_stacked_reference(damping):
    """The compiled pass (solve, twist and angle maps, amplitude and phase, written straight
    into the result's arrays) against the reference (:func:`evaluate`: stacked products of the
    maps, then amplitude and phase): the same operations in the same order, so the same bits;
    and the stored values against an independent dense solve of ``Z q = k_e T``."""
    from drivetrain.response import chain_system
    from drivetrain.response.excitation import parse_excitation
    from drivetrain.response.harmonic import output_fields

    systems = {g: chain_system(CAR, g, damping) for g in (1, 3, 5)}
    orders, rpm = [1.5, 3.0, 4.5], np.linspace(600.0, 7000.0, 301)  # 3 x 301: blocks split
    exc = parse_excitation("100 N*m")
    fast = output_fields(systems, orders, rpm, exc)
    ref = output_fields(systems, orders, rpm, exc, backend="numpy")
    assert fast.keys() == ref.keys()
    for name in ref:
        got, want = fast[name], ref[name]
        if name.endswith("_phase"):  # the phase of an exact zero (+-0 +-0j) is 0 or +-pi
            some = ref[name.replace("_phase", "_amplitude")] > 0.0
            got, want = got[some], want[some]
        np.testing.assert_array_equal(got, want, err_msg=name)
    s = systems[5]
    r = int(np.argmin(np.abs(rpm - 2500.0)))
    w = 3.0 * rpm[r] * np.pi / 30.0
    q = np.linalg.solve(s.stiffness - w**2 * s.mass + 1j * w * s.damping_matrix, 100.0 * s.force)
    twist = s.network.twist_map @ q
    torque = (s.network.stiffness + 1j * w * s.spring_damping) * twist
    np.testing.assert_allclose(fast["torque_amplitude"][2, 1, r], np.abs(torque), rtol=1e-10)
    angle = s.network.inertia_map @ q
    np.testing.assert_allclose(fast["acceleration_amplitude"][2, 1, r], w**2 * np.abs(angle),
                               rtol=1e-10)
