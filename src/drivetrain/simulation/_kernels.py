"""The packed model layout and the excitation of the compiled (numba) drivetrain kernels.

The compiled simulation is split by concern, one module each (every ``*_kernels*.py`` file
enters the key of the numba cache, :mod:`drivetrain._numba_cache`, so a kernel that calls into
another file is never stale):

* this module: the packed parameter layout (:func:`pack`, :func:`unpack`, the offsets), the
  status codes and the excitation (torque table, driven-node speed, their knots);
* :mod:`~drivetrain.simulation._kernels_rhs`: the right-hand side ``f(t, y)``
  (:func:`~drivetrain.simulation._kernels_rhs.evaluate`);
* :mod:`~drivetrain.simulation._kernels_events`: the element modes, event functions and the
  event step;
* :mod:`~drivetrain.simulation._kernels_tableaux`: the Butcher tableaux (DOPRI5, RK4(3)) and
  their dense output;
* :mod:`~drivetrain.simulation._kernels_rk`: the one embedded Runge-Kutta driver and its two
  entry points ``integrate`` (DOPRI5) and ``integrate_rk43``;
* :mod:`~drivetrain.simulation._kernels_outputs`: the derived outputs at the samples.

The compiled functions of those modules are reachable here by name as well
(``_kernels.integrate_rk43``, ``_kernels.outputs``, ...; imported on first access). Every
compiled function is a top-level ``@njit(cache=True)`` function with array and scalar arguments
only: no closures, no function arguments. The readable numpy version of the same physics is
:mod:`drivetrain.simulation.reference`; the tests compare the two.

State vector ``y`` (see :class:`drivetrain.simulation.model.DrivetrainModel`)::

    y = [ z_1..z_m  (spring twists, rad),  w_1..w_n  (generalised speeds, rad/s),  v  (m/s) ]

Equations (``G`` the twist map, ``M`` the mass matrix, ``k_e`` the map of the engine node,
``h_i`` the map of rim ``i``; all from :class:`drivetrain.network.Network`)::

    dz/dt = G w
    M dw/dt = -G^T (c*z + d*(G w)) + k_e T_eng(t, k_e.w) - sum_i h_i r F_i
    m_eq dv/dt = sum_i F_i - F_drag(v) - F_roll(v) - W sin(theta)

with the tire forces ``F_i = F_MF(s_i, F_load / n_driven)`` (paper eq. (3)-(4)) and the driven
axle load ``F_load = A(v) + B sum_i F_i`` (paper eq. (5) generalised, see
:mod:`drivetrain.chassis.longitudinal`), solved by Newton's method to round-off in every call.

The model arrives packed in one integer array ``ip`` and one float array ``fp``
(:attr:`DrivetrainModel.packed`): numba reference-counts every array argument of every call, so a
kernel with two dozen array arguments spends most of its time on that. This module owns the
layout: the fields by name (:data:`TIRE_FIELDS`, :data:`VEHICLE_FIELDS`, :data:`WHEEL_FIELDS`,
:data:`IP_SIZES`, :data:`IP_BLOCKS`, :data:`FP_BLOCKS`), the module-level offsets the kernels read
(``V_DRAG_FACTOR``, ``IP_STIFFNESS``, ...: compile-time constants to numba), and :func:`pack` /
:func:`unpack`, through which everything else goes by name. The fixed-size parameters come first
in ``fp`` at constant offsets; the header of ``ip`` holds the start of every variable block.

Integrators (:mod:`~drivetrain.simulation._kernels_rk`): Dormand-Prince 5(4) and the classic
RK4 with an embedded third-order estimate, one driver over their tableaux. Steps end exactly on
the knots of the torque table (its piecewise-linear kinks) so that no step straddles a change
of slope of the excitation, and never exceed ``h_max``.
"""

from __future__ import annotations

import importlib
import math
from typing import Any

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

STATUS_OK = 0
STATUS_NONFINITE = 1
STATUS_BOUND = 2
STATUS_STEP_TOO_SMALL = 3
STATUS_MAX_STEPS = 4
STATUS_ZENO = 5


# --------------------------------------------------------------------------------------------
# excitation
@njit(cache=True, inline="always")
def torque_at(t, tt, tv, period):
    """Piecewise-linear interpolation of the torque table (held constant beyond its ends;
    wrapped with ``period`` > 0, the table then covers exactly one period)."""
    n = tt.shape[0]
    if n == 1:
        return tv[0]
    x = t
    if period > 0.0:
        x = tt[0] + ((t - tt[0]) % period)
    if x <= tt[0]:
        return tv[0]
    if x >= tt[n - 1]:
        return tv[n - 1]
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tt[mid] <= x:
            lo = mid
        else:
            hi = mid
    w = (x - tt[lo]) / (tt[hi] - tt[lo])
    return tv[lo] + w * (tv[hi] - tv[lo])


@njit(cache=True)
def next_knot(t, tt, period):
    """Time of the first table knot strictly after ``t`` (``inf`` if none)."""
    n = tt.shape[0]
    if n < 2:
        return np.inf
    if period > 0.0:
        base = t - ((t - tt[0]) % period)  # time of tt[0] in the current period
        x = t - base + tt[0]
        for k in range(n):
            if tt[k] > x * (1.0 + 1e-15) + 1e-15:
                return base + (tt[k] - tt[0])
        return base + period + (tt[1] - tt[0])
    if t >= tt[n - 1]:
        return np.inf
    lo = 0
    hi = n - 1
    if t < tt[0]:
        return tt[0]
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if tt[mid] <= t:
            lo = mid
        else:
            hi = mid
    return tt[hi]

# --------------------------------------------------------------------------------------------
# packed parameters: the one layout (few array arguments: numba reference-counts every array
# argument per call). Everything else packs and unpacks by name with :func:`pack` / :func:`unpack`.
#
# fp = [fixed block | variable blocks]. The fixed block has compile-time offsets (module-level
# integers, constants to numba): the 13 magic-formula coefficients, the vehicle, the wheel.
TIRE_FIELDS = tuple(f"b{i}" for i in range(13))
VEHICLE_FIELDS = (
    "mass",                  # m [kg]
    "equivalent_mass",       # m_eq = m + J_f / r^2 [kg]
    "weight",                # W = m g [N]
    "grade",                 # theta [rad]
    "cg_height",             # h [m]
    "cg_to_front_axle",      # l_f [m]
    "cg_to_rear_axle",       # l_r [m]
    "drag_factor",           # rho c_d A [kg/m]
    "rolling_resistance",    # c_r [1]
    "speed_floor",           # v_s [m/s]
    "rear_driven",           # 1.0 rear, 0.0 front
    "n_driven",              # driven tires [1]
    "weight_normal",         # W cos(theta) [N]
    "weight_grade",          # W sin(theta) [N]
    "inv_equivalent_mass",   # 1 / m_eq [1/kg]
    "mass_ratio",            # m / m_eq [1]
    "inv_wheelbase",         # 1 / (l_f + l_r) [1/m]
    "inv_n_driven",          # 1 / n_driven [1]
)
WHEEL_FIELDS = ("radius", "slip_speed_floor", "relaxation_length", "low_speed_damping",
                "low_speed")
"""r [m], v_s of the slip [m/s]; with tire relaxation (``nu`` > 0) the relaxation length sigma
[m], the low-speed damping time tau [s] and the speed below which it fades in [m/s]."""
O_TIRE = 0
O_VEH = O_TIRE + len(TIRE_FIELDS)
(V_MASS, V_EQUIVALENT_MASS, V_WEIGHT, V_GRADE, V_CG_HEIGHT, V_CG_TO_FRONT_AXLE,
 V_CG_TO_REAR_AXLE, V_DRAG_FACTOR, V_ROLLING_RESISTANCE, V_SPEED_FLOOR, V_REAR_DRIVEN,
 V_N_DRIVEN, V_WEIGHT_NORMAL, V_WEIGHT_GRADE, V_INV_EQUIVALENT_MASS, V_MASS_RATIO,
 V_INV_WHEELBASE, V_INV_N_DRIVEN) = range(O_VEH, O_VEH + len(VEHICLE_FIELDS))
O_WHEEL = O_VEH + len(VEHICLE_FIELDS)
(W_RADIUS, W_SLIP_SPEED_FLOOR, W_RELAXATION_LENGTH, W_LOW_SPEED_DAMPING,
 W_LOW_SPEED) = range(O_WHEEL, O_WHEEL + len(WHEEL_FIELDS))
DRIVE_FIELDS = ("drive_period",)
"""The period [s] of the prescribed-speed table of a driven node (0: not periodic)."""
O_DRIVE = O_WHEEL + len(WHEEL_FIELDS)
(D_DRIVE_PERIOD,) = range(O_DRIVE, O_DRIVE + len(DRIVE_FIELDS))
FP_FIXED = O_DRIVE + len(DRIVE_FIELDS)
"""Length of the fixed block of ``fp``; the variable blocks follow."""

# ip = [header | variable integer blocks]. The header holds the sizes and the start of every
# variable block (of ip itself or of fp), so no kernel computes an offset.
IP_SIZES = ("m", "n", "nw", "mass_diag", "has_vehicle", "nnz", "nnz_w", "n_lash", "n_fric",
            "n_char", "n_cap", "n_curve", "nu", "n_led", "n_drv", "n_harm")
"""Springs, generalised coordinates, tires, diagonal mass (1/0), vehicle (1/0), entries of G,
entries of the wheel map; backlash springs, friction (Jenkins) elements, tabulated springs,
entries of the capacity tables, entries of the torque-angle curves; tread deflection states
(``nw`` with tire relaxation, else 0); the energy-ledger states (:data:`LEDGER`; 0 or
``3 + 2 n_fric``); the entries of the prescribed-speed table of a driven node (0: none) and
the harmonics of its motion."""
IP_BLOCKS = ("g_ptr", "g_idx", "gt_ptr", "gt_idx", "w_ptr", "w_idx", "kind", "ref", "fr_spring",
             "fr_dof", "cap_ptr", "ch_ptr", "ch_fric")
"""G as CSR (ptr m+1, idx nnz), G^T as CSR (ptr n+1, idx nnz), the wheel map as CSR (ptr nw+1,
idx nnz_w): both orientations of G so that the twist rates ``G w`` and the generalised spring
forces ``G^T tau`` are gathers into a register, not scatters through memory. Then the law of
every spring (``kind``: :data:`LAW_LINEAR`, :data:`LAW_LASH`, :data:`LAW_CLUTCH`,
:data:`LAW_CURVE`; m) and its index among the elements of that law (``ref``; m), the spring of
every friction element and the coordinate whose speed sets its ``kappa omega^2`` (n_fric
each), the capacity tables as CSR (n_fric + 1), the curves as CSR
(n_char + 1) and the friction element in parallel with each curve (-1: none; n_char)."""
FP_BLOCKS = ("g_val", "gt_val", "stiffness", "damping", "minv", "k_eng", "wheel_map", "w_val",
             "lash_half", "fr_k", "fr_d", "fr_ratio", "fr_kappa", "cap_t", "cap_v",
             "ch_angle", "ch_torque", "drv_t", "drv_v", "drv_map", "drv_h")
"""Values of G and G^T (nnz each), c and d (m each), M^-1 (n*n, row major), the engine node map
k_e (n), the dense wheel map (nw*n, row major), the values of the sparse wheel map (nnz_w).
Then half the backlash ``b = lash / 2`` (n_lash); per friction element the series stiffness and
damping, the static-to-kinetic ratio, the centrifugal coefficient ``kappa`` (referred to the speed
of the coordinate ``fr_dof``; n_fric each); the capacity
tables (times, kinetic capacities; n_cap each); the torque-angle curves (n_curve each); the
prescribed-speed table of the driven node (times, speeds; n_drv each) and ``d_k = dz_k /
dphi_p`` of every spring (m, when there is a driven node): ``dz/dt = G w + d omega_p(t)``; the
harmonics of the driven node's motion (speed amplitude ``A_h Omega_h`` [rad/s], ``Omega_h``
[rad/s], phase [rad]; 3 n_harm)."""
(IP_M, IP_N, IP_NW, IP_MASS_DIAG, IP_HAS_VEHICLE, IP_NNZ, IP_NNZ_W, IP_N_LASH, IP_N_FRIC,
 IP_N_CHAR, IP_N_CAP, IP_N_CURVE, IP_NU, IP_N_LED, IP_N_DRV, IP_N_HARM,
 IP_G_PTR, IP_G_IDX, IP_GT_PTR, IP_GT_IDX, IP_W_PTR, IP_W_IDX, IP_KIND, IP_REF, IP_FR_SPRING,
 IP_FR_DOF, IP_CAP_PTR, IP_CH_PTR, IP_CH_FRIC,
 IP_G_VAL, IP_GT_VAL, IP_STIFFNESS, IP_DAMPING, IP_MINV, IP_K_ENG, IP_WHEEL_MAP,
 IP_W_VAL, IP_LASH_HALF, IP_FR_K, IP_FR_D, IP_FR_RATIO, IP_FR_KAPPA, IP_CAP_T,
 IP_CAP_V, IP_CH_ANGLE, IP_CH_TORQUE, IP_DRV_T, IP_DRV_V,
 IP_DRV_MAP, IP_DRV_H) = range(len(IP_SIZES) + len(IP_BLOCKS) + len(FP_BLOCKS))
LAW_LINEAR, LAW_LASH, LAW_CLUTCH, LAW_CURVE = 0, 1, 2, 3
"""Spring laws: ``c z + d dz/dt``; the same with a dead zone (backlash); a Jenkins friction
element (the spring in series with a Coulomb slider: clutch, brake); a tabulated torque-angle
curve ``T_s(z) + d dz/dt``, optionally with a Jenkins friction element in parallel (DMF)."""
IP_HEAD = len(IP_SIZES) + len(IP_BLOCKS) + len(FP_BLOCKS)
"""Length of the header of ``ip``; the integer blocks follow."""


def _check_names() -> None:
    """The constants above are the field names in capitals (checked at import)."""
    g = globals()
    groups = [("V_", VEHICLE_FIELDS, O_VEH), ("W_", WHEEL_FIELDS, O_WHEEL),
              ("D_", DRIVE_FIELDS, O_DRIVE),
              ("IP_", IP_SIZES + IP_BLOCKS + FP_BLOCKS, 0)]
    for prefix, names, start in groups:
        for i, name in enumerate(names):
            if g.get(prefix + name.upper()) != start + i:
                raise RuntimeError(f"layout constant {prefix + name.upper()} is not {start + i}")


_check_names()


def _block_sizes(sizes: dict[str, int]) -> dict[str, int]:
    m, n, nw, nnz, nnz_w = (sizes[k] for k in ("m", "n", "nw", "nnz", "nnz_w"))
    nl, nf, nc, ncap, ncur = (sizes[k] for k in ("n_lash", "n_fric", "n_char", "n_cap",
                                                 "n_curve"))
    ndrv = sizes["n_drv"]
    return {"g_ptr": m + 1, "g_idx": nnz, "gt_ptr": n + 1, "gt_idx": nnz, "w_ptr": nw + 1,
            "w_idx": nnz_w, "kind": m, "ref": m, "fr_spring": nf, "fr_dof": nf,
            "cap_ptr": nf + 1,
            "ch_ptr": nc + 1, "ch_fric": nc,
            "g_val": nnz, "gt_val": nnz, "stiffness": m, "damping": m,
            "minv": n * n, "k_eng": n, "wheel_map": nw * n, "w_val": nnz_w,
            "lash_half": nl, "fr_k": nf, "fr_d": nf, "fr_ratio": nf, "fr_kappa": nf,
            "cap_t": ncap, "cap_v": ncap, "ch_angle": ncur,
            "ch_torque": ncur, "drv_t": ndrv, "drv_v": ndrv, "drv_map": m if ndrv else 0,
            "drv_h": 3 * sizes["n_harm"]}


def pack(sizes: dict[str, int], fixed: dict[str, float],
         blocks: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``(ip, fp)`` from the sizes (:data:`IP_SIZES`), the fixed parameters by name
    (:data:`TIRE_FIELDS`, :data:`VEHICLE_FIELDS`, :data:`WHEEL_FIELDS`) and the blocks by name
    (:data:`IP_BLOCKS`, :data:`FP_BLOCKS`; flattened row major). Every name exactly once."""
    fixed_names = TIRE_FIELDS + VEHICLE_FIELDS + WHEEL_FIELDS + DRIVE_FIELDS
    for what, given, expected in (("sizes", sizes, IP_SIZES), ("fixed", fixed, fixed_names),
                                  ("blocks", blocks, IP_BLOCKS + FP_BLOCKS)):
        if set(given) != set(expected):
            raise ValueError(f"{what}: missing {sorted(set(expected) - set(given))}, "
                             f"unknown {sorted(set(given) - set(expected))}")
    lengths = _block_sizes(sizes)
    flat = {k: np.ravel(v) for k, v in blocks.items()}
    for name, size in lengths.items():
        if flat[name].size != size:
            raise ValueError(f"block {name!r} has {flat[name].size} entries, expected {size}")
    head = np.zeros(IP_HEAD, dtype=np.int64)
    head[:len(IP_SIZES)] = [int(sizes[k]) for k in IP_SIZES]
    at = IP_HEAD
    for i, name in enumerate(IP_BLOCKS):
        head[IP_G_PTR + i] = at
        at += lengths[name]
    at = FP_FIXED
    for i, name in enumerate(FP_BLOCKS):
        head[IP_G_VAL + i] = at
        at += lengths[name]
    ip = np.concatenate([head, *(flat[k] for k in IP_BLOCKS)]).astype(np.int64)
    fp = np.concatenate([np.array([float(fixed[k]) for k in fixed_names]),
                         *(flat[k] for k in FP_BLOCKS)]).astype(float)
    return np.ascontiguousarray(ip), np.ascontiguousarray(fp)


def unpack(ip: np.ndarray, fp: np.ndarray) -> tuple[dict[str, int], dict[str, float],
                                                       dict[str, np.ndarray]]:
    """The inverse of :func:`pack`: ``(sizes, fixed, blocks)`` by name (blocks flat)."""
    sizes = {k: int(ip[i]) for i, k in enumerate(IP_SIZES)}
    fixed = {k: float(fp[i]) for i, k in enumerate(TIRE_FIELDS + VEHICLE_FIELDS + WHEEL_FIELDS
                                                   + DRIVE_FIELDS)}
    lengths = _block_sizes(sizes)
    blocks = {}
    for i, name in enumerate(IP_BLOCKS):
        start = int(ip[IP_G_PTR + i])
        blocks[name] = ip[start:start + lengths[name]].copy()
    for i, name in enumerate(FP_BLOCKS):
        start = int(ip[IP_G_VAL + i])
        blocks[name] = fp[start:start + lengths[name]].copy()
    return sizes, fixed, blocks

LEDGER = ("work_input", "dissipation_dampers", "dissipation_external")
"""The energy-ledger states [J] after the friction deflections (with any non-linear element or
a driven node): the work of the engine torque and of the driven node, the dissipation of the
dampers of every spring but the friction elements' series dampers, the work taken by the tires
and the road (slip, drag, rolling, climbing); then per friction element the dissipation of its
slider (the breakaway jumps included) and of its series damper (:func:`ledger_rates`)."""


@njit(cache=True, inline="always")
def drive_speed(t, ip, fp):
    """``omega_p(t)`` [rad/s] of the driven node: its prescribed-speed table plus its
    harmonics ``sum_h A_h Omega_h cos(Omega_h t + phi_h)``, evaluated exactly (0 without)."""
    nd = ip[IP_N_DRV]
    if nd == 0:
        return 0.0
    o_t = ip[IP_DRV_T]
    o_v = ip[IP_DRV_V]
    w = torque_at(t, fp[o_t:o_t + nd], fp[o_v:o_v + nd], fp[D_DRIVE_PERIOD])
    o_h = ip[IP_DRV_H]
    for h in range(ip[IP_N_HARM]):
        w += fp[o_h + 3 * h] * math.cos(fp[o_h + 3 * h + 1] * t + fp[o_h + 3 * h + 2])
    return w


@njit(cache=True)
def next_stop(t, tt, period, ip, fp):
    """The first knot after ``t`` of the torque table or of the driven node's speed table
    (steps end there: no step straddles a kink of the excitation)."""
    knot = next_knot(t, tt, period)
    nd = ip[IP_N_DRV]
    if nd > 1:
        o_t = ip[IP_DRV_T]
        knot = min(knot, next_knot(t, fp[o_t:o_t + nd], fp[D_DRIVE_PERIOD]))
    return knot


_COMPILED = ("_kernels_rhs", "_kernels_events", "_kernels_tableaux", "_kernels_rk",
             "_kernels_outputs")


def __getattr__(name: str) -> Any:
    """The compiled functions and constants of the kernel modules by name (module docstring),
    imported on first access (they import this module: no import cycle)."""
    if name.startswith("__"):  # __path__, __wrapped__, ...: the import machinery asking
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    for module in _COMPILED:
        found = importlib.import_module(f"drivetrain.simulation.{module}")
        if hasattr(found, name):
            value = getattr(found, name)
            globals()[name] = value
            return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
