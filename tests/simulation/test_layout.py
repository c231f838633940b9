"""The packed parameter layout of the simulation kernels: pack by name, unpack by name, equal;
and the packed model holds the physics it was built from (computed here from the vehicle file's
values, not through the packing code)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.simulation import DrivetrainModel
from drivetrain.simulation import _kernels as k

FIXED = k.TIRE_FIELDS + k.VEHICLE_FIELDS + k.WHEEL_FIELDS + k.DRIVE_FIELDS


def _sizes_and_blocks(rng: np.random.Generator, m: int, n: int, nw: int, nnz: int, nnz_w: int):
    nl, nf, nc, ncap, ncur, ndrv, nh = (int(v) for v in rng.integers(0, 4, 7))
    sizes = {"m": m, "n": n, "nw": nw, "mass_diag": int(rng.integers(2)),
             "has_vehicle": int(rng.integers(2)), "nnz": nnz, "nnz_w": nnz_w, "n_lash": nl,
             "n_fric": nf, "n_char": nc, "n_cap": ncap, "n_curve": ncur,
             "nu": int(rng.integers(0, 2)) * nw, "n_led": int(rng.integers(0, 2)) * (3 + 2 * nf),
             "n_drv": ndrv, "n_harm": nh}
    ints = {"g_ptr": m + 1, "g_idx": nnz, "gt_ptr": n + 1, "gt_idx": nnz, "w_ptr": nw + 1,
            "w_idx": nnz_w, "kind": m, "ref": m, "fr_spring": nf, "fr_dof": nf,
            "cap_ptr": nf + 1,
            "ch_ptr": nc + 1, "ch_fric": nc}
    floats = {"g_val": nnz, "gt_val": nnz, "stiffness": m, "damping": m, "minv": n * n,
              "k_eng": n, "wheel_map": nw * n, "w_val": nnz_w, "lash_half": nl, "fr_k": nf,
              "fr_d": nf, "fr_ratio": nf, "fr_kappa": nf, "cap_t": ncap,
              "cap_v": ncap, "ch_angle": ncur, "ch_torque": ncur, "drv_t": ndrv, "drv_v": ndrv,
              "drv_map": m if ndrv else 0, "drv_h": 3 * nh}
    blocks = {name: rng.integers(-1000, 1000, size) for name, size in ints.items()}
    blocks |= {name: rng.standard_normal(size) for name, size in floats.items()}
    return sizes, blocks


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), m=st.integers(0, 12), n=st.integers(1, 12),
       nw=st.integers(0, 4), nnz=st.integers(0, 30), nnz_w=st.integers(0, 6))
def test_pack_then_unpack_returns_every_field_by_name(seed, m, n, nw, nnz, nnz_w):
    rng = np.random.default_rng(seed)
    sizes, blocks = _sizes_and_blocks(rng, m, n, nw, nnz, nnz_w)
    fixed = {name: float(v) for name, v in zip(FIXED, rng.standard_normal(len(FIXED)),
                                               strict=True)}
    ip, fp = k.pack(sizes, fixed, blocks)
    assert ip.dtype == np.int64 and fp.dtype == np.float64
    assert ip.size == k.IP_HEAD + sum(blocks[b].size for b in k.IP_BLOCKS)
    assert fp.size == k.FP_FIXED + sum(blocks[b].size for b in k.FP_BLOCKS)
    got_sizes, got_fixed, got_blocks = k.unpack(ip, fp)
    assert got_sizes == sizes
    assert got_fixed == fixed
    assert set(got_blocks) == set(blocks)
    for name, block in blocks.items():
        np.testing.assert_array_equal(got_blocks[name], block, err_msg=name)


def test_the_kernel_constants_are_the_offsets_of_the_names():
    rng = np.random.default_rng(1)
    sizes, blocks = _sizes_and_blocks(rng, 3, 4, 2, 5, 2)
    fixed = {name: float(i) for i, name in enumerate(FIXED)}
    ip, fp = k.pack(sizes, fixed, blocks)
    # the constants the kernels index with, spelled out here by hand
    assert fp[k.V_DRAG_FACTOR] == fixed["drag_factor"]
    assert fp[k.V_INV_N_DRIVEN] == fixed["inv_n_driven"]
    assert fp[k.W_RADIUS] == fixed["radius"]
    assert fp[k.O_TIRE + 5] == fixed["b5"]
    assert ip[k.IP_NW] == 2 and ip[k.IP_NNZ] == 5
    np.testing.assert_array_equal(fp[ip[k.IP_STIFFNESS]:ip[k.IP_STIFFNESS] + 3],
                                  blocks["stiffness"])
    np.testing.assert_array_equal(ip[ip[k.IP_GT_PTR]:ip[k.IP_GT_PTR] + 5], blocks["gt_ptr"])


def test_pack_rejects_a_missing_or_unknown_name_and_a_wrong_size():
    rng = np.random.default_rng(2)
    sizes, blocks = _sizes_and_blocks(rng, 2, 3, 1, 4, 1)
    fixed = dict.fromkeys(FIXED, 1.0)
    with pytest.raises(ValueError, match="missing .*drag_factor"):
        k.pack(sizes, {n: v for n, v in fixed.items() if n != "drag_factor"}, blocks)
    with pytest.raises(ValueError, match="unknown .*spare"):
        k.pack(sizes, {**fixed, "spare": 0.0}, blocks)
    with pytest.raises(ValueError, match="block 'minv' has 8 entries, expected 9"):
        k.pack(sizes, fixed, {**blocks, "minv": np.zeros(8)})


def test_the_packed_model_holds_the_vehicle_file(vehicle):
    model = DrivetrainModel.from_vehicle(vehicle, 1)
    sizes, fixed, blocks = k.unpack(*model.packed)
    c, tire = vehicle.chassis, vehicle.tire
    assert sizes["m"] == len(model.network.springs) and sizes["nw"] == len(vehicle.wheel_nodes)
    assert fixed["mass"] == c.mass
    assert fixed["drag_factor"] == pytest.approx(c.air_density * c.drag_area, rel=1e-15)
    weight = c.mass * c.gravity
    assert fixed["weight_normal"] == pytest.approx(weight, rel=1e-15)  # level road
    assert fixed["weight_grade"] == 0.0
    j_free = 2.0 * c.front_wheel_inertia  # two free wheels
    assert fixed["equivalent_mass"] == pytest.approx(c.mass + j_free / c.wheel_radius**2,
                                                     rel=1e-14)
    assert fixed["inv_wheelbase"] == pytest.approx(
        1.0 / (c.cg_to_front_axle + c.cg_to_rear_axle), rel=1e-14)
    assert fixed["rear_driven"] == (1.0 if c.driven_axle == "rear" else 0.0)
    assert [fixed[f"b{i}"] for i in range(13)] == list(tire.b)
    assert fixed["radius"] == c.wheel_radius
    n = sizes["n"]
    minv = blocks["minv"].reshape(n, n)
    np.testing.assert_allclose(minv @ model.network.mass_matrix(), np.eye(n), atol=1e-12)
    np.testing.assert_array_equal(blocks["stiffness"], model.network.stiffness)
    # G rebuilt from its CSR form is the network's twist map
    g = np.zeros((sizes["m"], n))
    ptr, idx, val = blocks["g_ptr"], blocks["g_idx"], blocks["g_val"]
    for row in range(sizes["m"]):
        g[row, idx[ptr[row]:ptr[row + 1]]] = val[ptr[row]:ptr[row + 1]]
    np.testing.assert_array_equal(g, model.network.twist_map)


def test_a_graded_road_reaches_the_kernel(vehicle):
    theta = math.radians(5.0)
    model = DrivetrainModel.from_vehicle(vehicle, 1, grade=theta)
    _, fixed, _ = k.unpack(*model.packed)
    weight = vehicle.chassis.mass * vehicle.chassis.gravity
    assert fixed["grade"] == theta
    assert fixed["weight_grade"] == pytest.approx(weight * math.sin(theta), rel=1e-15)
    assert fixed["weight_normal"] == pytest.approx(weight * math.cos(theta), rel=1e-15)
