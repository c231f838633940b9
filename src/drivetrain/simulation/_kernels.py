"""Compiled (numba) right-hand side and adaptive Dormand-Prince 5(4) integrator.

Everything compiled lives in this one module (numba's cache does not see changes in other files)
and is a top-level ``@njit(cache=True)`` function with array and scalar arguments only: no closures,
no function arguments. The readable numpy version of the same physics is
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

Integrator: the Dormand-Prince 5(4) pair (Dormand & Prince 1980, J. Comput. Appl. Math. 6, 19-26;
coefficients and the free-interpolant matrix ``P`` of Shampine 1986 as in ``scipy.integrate.RK45``),
local extrapolation, error norm and PI step-size control of Hairer, Norsett & Wanner, *Solving
Ordinary Differential Equations I*, 2nd ed., §II.4 and the code DOPRI5 (``beta = 0.04``). Steps end
exactly on the knots of the torque table (its piecewise-linear kinks) so that no step straddles a
change of slope of the excitation, and never exceed ``h_max``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

# Dormand-Prince 5(4) tableau
_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0])
_A = np.array([
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0],
])
_B = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0])
_E = np.array([-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0,
               -22.0 / 525.0, 1.0 / 40.0])
_P = np.array([
    [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0,
     -12715105075.0 / 11282082432.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0,
     87487479700.0 / 32700410799.0],
    [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0,
     -10690763975.0 / 1880347072.0],
    [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0,
     701980252875.0 / 199316789632.0],
    [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0,
     -1453857185.0 / 822651844.0],
    [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
])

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


@njit(cache=True, inline="always")
def road_terms(v, fp):
    """Drag, rolling resistance, climbing force [N] and the load coefficients (A, B) of the
    driven axle, ``F_load = A + B F_x`` (:mod:`drivetrain.chassis.longitudinal`)."""
    drag = 0.5 * fp[V_DRAG_FACTOR] * v * abs(v)
    w_cos = fp[V_WEIGHT_NORMAL]
    roll = fp[V_ROLLING_RESISTANCE] * w_cos * v / max(abs(v), fp[V_SPEED_FLOOR])
    climb = fp[V_WEIGHT_GRADE]
    ratio = fp[V_MASS_RATIO]
    h = fp[V_CG_HEIGHT]
    rear_a = (w_cos * fp[V_CG_TO_FRONT_AXLE]
              + h * ((1.0 - ratio) * (drag + climb) - ratio * roll)) * fp[V_INV_WHEELBASE]
    rear_b = h * ratio * fp[V_INV_WHEELBASE]
    if fp[V_REAR_DRIVEN] > 0.5:
        return drag, roll, climb, rear_a, rear_b
    return drag, roll, climb, w_cos - rear_a, -rear_b


@njit(cache=True, inline="always")
def mf_load_terms(load, fp, o_b):
    """Load-dependent terms of the magic formula at tire load ``load`` [N]:
    ``(fz, D, dD, B, dB, E, dE)`` with ``fz`` in kN and derivatives per kN; ``fp[o_b + i]`` is
    the coefficient ``b_i`` (:data:`TIRE_FIELDS`)."""
    fz = load / 1000.0
    c = fp[o_b]
    d = (fp[o_b + 1] * fz + fp[o_b + 2]) * fz
    dd = 2.0 * fp[o_b + 1] * fz + fp[o_b + 2]
    ex = math.exp(-fp[o_b + 5] * fz)
    bcd = (fp[o_b + 3] * fz * fz + fp[o_b + 4] * fz) * ex
    dbcd = (2.0 * fp[o_b + 3] * fz + fp[o_b + 4]) * ex - fp[o_b + 5] * bcd
    bb = bcd / (c * d)
    dbb = (dbcd * d - bcd * dd) / (c * d * d)
    e = fp[o_b + 6] * fz * fz + fp[o_b + 7] * fz + fp[o_b + 8]
    de = 2.0 * fp[o_b + 6] * fz + fp[o_b + 7]
    return fz, d, dd, bb, dbb, e, de


@njit(cache=True, inline="always")
def mf_slip_terms(s, fz, d, dd, bb, dbb, e, de, c, b9, b10, b11, b12):
    """Force [N], dF/ds [N], dF/dF_z [1] from the load terms of :func:`mf_load_terms`."""
    x = 100.0 * s + b9 * fz + b10
    bx = bb * x
    atan_bx = math.atan(bx)
    phi = bx - e * (bx - atan_bx)
    psi = c * math.atan(phi)
    sin_psi = math.sin(psi)
    force = d * sin_psi + b11 * fz + b12
    # cos(psi) from sin(psi): |psi| < C pi / 2 and cos < 0 only beyond pi/2
    cos_psi = math.sqrt(max(1.0 - sin_psi * sin_psi, 0.0))
    if abs(psi) > 0.5 * math.pi:
        cos_psi = -cos_psi
    common = d * cos_psi * c / (1.0 + phi * phi)
    q = (1.0 - e) + e / (1.0 + bx * bx)
    dphi_dx = bb * q
    df_ds = 100.0 * common * dphi_dx
    df_dfz = (dd * sin_psi + common * (x * q * dbb - (bx - atan_bx) * de + dphi_dx * b9)
              + b11) / 1000.0
    return force, df_ds, df_dfz


@njit(cache=True)
def magic_formula(s, load, b):
    """Force [N], dF/ds [N], dF/dF_z [1] of the Pacejka-Bakker formula (see drivetrain.tires);
    ``b`` the 13 coefficients."""
    if load <= 1e-9:
        return 0.0, 0.0, 0.0
    fz, d, dd, bb, dbb, e, de = mf_load_terms(load, b, 0)
    return mf_slip_terms(s, fz, d, dd, bb, dbb, e, de, b[0], b[9], b[10], b[11], b[12])


@njit(cache=True)
def tread_rate(rw, v, u, fp):
    """``du/dt = (r omega - v) - |v| u / sigma``: the tread deflection ``u = sigma kappa'`` of
    the first-order relaxation of the slip (Pacejka, *Tyre and Vehicle Dynamics*, ch. 7/8:
    ``sigma dkappa'/dt + |V_x| kappa' = -V_sx``); at standstill the tread is a spring."""
    return (rw - v) - abs(v) * u / fp[W_RELAXATION_LENGTH]


@njit(cache=True)
def relaxed_slip(rw, v, u, fp):
    """The slip that enters the magic formula with relaxation: ``(u + tau f(|v|) du/dt) /
    sigma``; the damping of the tread deflection rate fades in below the low speed ``V_low``
    with ``f = (1 + cos(pi |v| / V_low)) / 2`` (the MF-Tyre low-speed damping, which makes the
    tire a damped spring at standstill; ``VXLOW = 1 m/s`` in MF tire files)."""
    du = tread_rate(rw, v, u, fp)
    av = abs(v)
    low = fp[W_LOW_SPEED]
    fade = 0.5 * (1.0 + math.cos(math.pi * av / low)) if av < low else 0.0
    return (u + fp[W_LOW_SPEED_DAMPING] * fade * du) / fp[W_RELAXATION_LENGTH]


@njit(cache=True)
def tire_forces(y, ip, fp, work):
    """Slips, forces and the driven-axle load with eq. (5) solved by Newton's method.

    All driven tires carry the same load ``F_load / n_driven``, so the load terms of the formula
    are evaluated once per iteration. Newton converges quadratically (the load enters the force
    only weakly: ``|g''/2g'|`` is about 1e-6 per N for passenger-car tires); the iteration stops
    when the correction is below ``1e-4 (1 + F_load)`` N and the forces are then moved to the
    corrected load to first order, which leaves an error of second order in that correction
    (below 1e-6 N). Inside the integrator the previous solution (``work`` slot after the
    extras) is the starting guess, so one iteration usually suffices; a fresh ``work`` filled
    with NaN starts from the load without tire forces. The result agrees with the exact root to
    far below the integration tolerance either way.

    Writes per tire into ``work`` (slip, force, dF/ds, dF/dF_z at offsets ``m + n``,
    ``m + n + nw``, ...); returns ``(axle_load, total_force, g')`` with
    ``g' = 1 - B sum(dF/dF_z) / n_driven`` at the solution.
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    radius = fp[W_RADIUS]
    floor = fp[W_SLIP_SPEED_FLOOR]
    w_slip = m + n
    w_f = w_slip + nw
    w_fs = w_f + nw
    w_fz = w_fs + nw
    v = y[m + n]
    p_w = ip[IP_W_PTR]
    i_w = ip[IP_W_IDX]
    o_w = ip[IP_W_VAL]
    for i in range(nw):
        om = 0.0
        for p in range(ip[p_w + i], ip[p_w + i + 1]):
            om += fp[o_w + p] * y[m + ip[i_w + p]]
        rw = radius * om
        if ip[IP_NU] > 0:
            work[w_slip + i] = relaxed_slip(rw, v, y[m + n + 1 + i], fp)
        else:
            work[w_slip + i] = (rw - v) / max(abs(rw), floor)
    drag, roll, climb, a_load, b_load = road_terms(v, fp)
    work[m + n + 4 * nw + 5] = drag + roll + climb
    inv_nd = fp[V_INV_N_DRIVEN]
    c = fp[O_TIRE]
    b9 = fp[O_TIRE + 9]
    b10 = fp[O_TIRE + 10]
    b11 = fp[O_TIRE + 11]
    b12 = fp[O_TIRE + 12]
    w_last = m + n + 4 * nw + 4
    load = work[w_last]
    if not load > 0.0:  # cold start (NaN or no load yet): the load without the tire forces
        load = max(a_load, 0.0)
    gp = 1.0
    for _ in range(30):
        total = 0.0
        dsum = 0.0
        if load * inv_nd > 1e-9:
            fz, d, dd, bb, dbb, e, de = mf_load_terms(load * inv_nd, fp, O_TIRE)
            for i in range(nw):
                if i > 0 and work[w_slip + i] == work[w_slip + i - 1]:
                    # the same slip (a symmetric axle): the same numbers, bit for bit
                    f = work[w_f + i - 1]
                    fs = work[w_fs + i - 1]
                    fzz = work[w_fz + i - 1]
                else:
                    f, fs, fzz = mf_slip_terms(work[w_slip + i], fz, d, dd, bb, dbb, e, de, c,
                                               b9, b10, b11, b12)
                work[w_f + i] = f
                work[w_fs + i] = fs
                work[w_fz + i] = fzz
                total += f
                dsum += fzz
        else:
            for i in range(nw):
                work[w_f + i] = 0.0
                work[w_fs + i] = 0.0
                work[w_fz + i] = 0.0
        g = load - a_load - b_load * total
        gp = 1.0 - b_load * dsum * inv_nd
        new = load - g / gp
        if new < 0.0:
            new = 0.0
        step = new - load
        if abs(step) <= 1e-4 * (1.0 + abs(load)):
            total = 0.0
            for i in range(nw):
                work[w_f + i] += work[w_fz + i] * step * inv_nd
                total += work[w_f + i]
            work[w_last] = new
            return new, total, gp
        load = new
    total = 0.0
    for i in range(nw):
        total += work[w_f + i]
    work[w_last] = load
    return load, total, gp


# --------------------------------------------------------------------------------------------
# non-linear spring laws (backlash, Jenkins friction, torque-angle curve) and their events
#
# The discrete state of these elements is the integer array ``modes`` (one entry per backlash
# spring, then one per friction element, then one per torque-angle curve), frozen during a step
# and changed only at events (:func:`apply_events`): inside a step every law is smooth, and the
# event functions (:func:`margins`) are located on the dense output. The deflections ``e`` of
# the friction elements' series springs sit after the tread states of ``y``; the slider
# position is ``z - e`` (no law depends on it, so the twist of a slipping clutch may grow
# without bound).
# Backlash modes: 0 in the gap, +1 / -1 in contact on the positive / negative flank.
# Friction modes: 0 stuck, +1 / -1 slipping forward / backward.
# Curve modes: the segment (0 .. points - 2) whose line is the law, extended beyond its knees,
# so that a step that overshoots a knee stays smooth until the event cuts it there.
ZENO_EVENTS = 64
"""Consecutive events closer than the step floor after which a run stops (Zeno pile-up)."""
CASCADE = 16
"""Rounds of switching at one instant (a new mode whose margin is already negative switches
again at once) after which the modes are left as they are."""
EV_CLOSE, EV_OPEN, EV_STICK, EV_SLIP, EV_KNEE = 1, 2, 3, 4, 5
"""Kinds of the logged events: a backlash contact closes / opens, a friction element sticks /
starts to slip (or reverses), a curve passes a knee."""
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


@njit(cache=True)
def step_stop(t, y, dy, knot, modes, atol, ip, fp):
    """``knot`` or, if earlier, the predicted time of the next kink of a non-linear spring, so
    that no step straddles one: a backlash gap closing on the flank it approaches, a curve
    reaching the knee its twist approaches, and the end of an overlap in the gap of a backlash
    spring (the dashpot pulled the contact open while the twist still overlapped the flank;
    there the ledger's relaxation rate ``c (|z| - b) max(-sign(z) dz/dt, 0)`` and the strain the
    energy counts have a kink). The first two are events too; ending the step at the predicted
    time leaves the event a tiny last step, so the state at the event comes from a step, not
    from the dense output (whose error, ``O(h^4)`` for the cubic Hermite of RK4(3), each knee of
    a DMF stage would otherwise add to the energy). The prediction is linear in the twist rate
    and refined by the next step's; a distance below the twist's absolute tolerance ``atol_k``
    (or ``1e-9`` of the gap or the segment) is left to the event (a kink that close costs
    ``c atol_k^2``, below the tolerance's own energy)."""
    nl = ip[IP_N_LASH]
    nc = ip[IP_N_CHAR]
    if nl == 0 and nc == 0:
        return knot
    stop = knot
    nf = ip[IP_N_FRIC]
    o_kind = ip[IP_KIND]
    o_a = ip[IP_CH_ANGLE]
    for k in range(ip[IP_M]):
        kind = ip[o_kind + k]
        rate = dy[k]
        if kind == LAW_LASH:
            e = ip[ip[IP_REF] + k]
            if modes[e] != 0 or rate == 0.0:
                continue
            b = fp[ip[IP_LASH_HALF] + e]
            s = 1.0 if rate > 0.0 else -1.0
            floor = max(1e-9 * b, atol[k])
            over = abs(y[k]) - b
            away = -(1.0 if y[k] > 0.0 else -1.0) * rate
            if over > floor and away > 0.0:  # the end of a dashpot-opened overlap
                stop = min(stop, t + over / away)
            elif over < -floor:  # in the gap: the flank ahead
                stop = min(stop, t + (b - s * y[k]) / abs(rate))
        elif kind == LAW_CURVE:
            e = ip[ip[IP_REF] + k]
            lo = ip[ip[IP_CH_PTR] + e]
            last = ip[ip[IP_CH_PTR] + e + 1] - 2
            i = lo + modes[nl + nf + e]
            width = max(1e-9 * (fp[o_a + i + 1] - fp[o_a + i]), atol[k])
            if rate > 0.0 and i < last:
                dist = fp[o_a + i + 1] - y[k]
                if dist > width:
                    stop = min(stop, t + dist / rate)
            elif rate < 0.0 and i > lo:
                dist = y[k] - fp[o_a + i]
                if dist > width:
                    stop = min(stop, t - dist / rate)
    return stop


@njit(cache=True)
def twist_rate(k, y, ip, fp, wp):
    """``dz_k/dt = (G w)_k + d_k omega_p`` of spring ``k`` (``wp`` = :func:`drive_speed`)."""
    m = ip[IP_M]
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    rate = 0.0
    for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
        rate += fp[o_val + p] * y[m + ip[p_idx + p]]
    if ip[IP_N_DRV] > 0:
        rate += fp[ip[IP_DRV_MAP] + k] * wp
    return rate


@njit(cache=True)
def capacity(j, t, y, ip, fp):
    """Kinetic capacity [N*m] of friction element ``j``: its table at ``t`` (piecewise linear,
    held beyond the ends) plus ``kappa omega^2`` (arc-spring friction grows with the
    centrifugal force, ``omega`` the speed of the coordinate ``fr_dof``)."""
    lo = ip[ip[IP_CAP_PTR] + j] + ip[IP_CAP_T]
    hi = ip[ip[IP_CAP_PTR] + j + 1] + ip[IP_CAP_T] - 1
    dv = ip[IP_CAP_V] - ip[IP_CAP_T]  # the values sit at this offset from their times
    if t <= fp[lo]:
        cap = fp[lo + dv]
    elif t >= fp[hi]:
        cap = fp[hi + dv]
    else:
        i = lo
        while fp[i + 1] <= t:  # short tables (an engagement ramp): a linear search
            i += 1
        cap = fp[i + dv] + (fp[i + 1 + dv] - fp[i + dv]) * (t - fp[i]) / (fp[i + 1] - fp[i])
    om = y[ip[IP_M] + ip[ip[IP_FR_DOF] + j]]
    return cap + fp[ip[IP_FR_KAPPA] + j] * om * om


@njit(cache=True)
def capacity_rate(j, t, y, domega, ip, fp):
    """``dT_k/dt`` [N*m/s] of friction element ``j``: the slope of its table at ``t`` (the
    right-hand slope at a knot, 0 beyond the ends) plus ``2 kappa omega domega/dt``."""
    lo = ip[ip[IP_CAP_PTR] + j] + ip[IP_CAP_T]
    hi = ip[ip[IP_CAP_PTR] + j + 1] + ip[IP_CAP_T] - 1
    dv = ip[IP_CAP_V] - ip[IP_CAP_T]
    slope = 0.0
    if hi > lo and fp[lo] <= t < fp[hi]:
        i = lo
        while fp[i + 1] <= t:
            i += 1
        slope = (fp[i + 1 + dv] - fp[i + dv]) / (fp[i + 1] - fp[i])
    om = y[ip[IP_M] + ip[ip[IP_FR_DOF] + j]]
    return slope + 2.0 * fp[ip[IP_FR_KAPPA] + j] * om * domega


@njit(cache=True)
def friction_torque(j, t, y, rate, modes, ip, fp):
    """Torque of Jenkins element ``j``: stuck ``k_f e + d_f dz/dt`` (the slider holds, the
    series spring and damper carry it), slipping ``s T_k(t, omega)``."""
    md = modes[ip[IP_N_LASH] + j]
    if md == 0:
        e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
        return fp[ip[IP_FR_K] + j] * e + fp[ip[IP_FR_D] + j] * rate
    return md * capacity(j, t, y, ip, fp)


@njit(cache=True)
def deflection_rate(j, t, y, rate, domega, md, ip, fp):
    """``de/dt`` of the series spring of friction element ``j`` in mode ``md``.

    Stuck: ``dz/dt`` (the slider holds). Slipping, the slider moves so that the element torque
    is the kinetic capacity: with a series damper ``k_f e + d_f de/dt = s T_k`` gives
    ``de/dt = (s T_k - k_f e) / d_f``; without one ``e = s T_k / k_f`` and ``de/dt = s
    (dT_k/dt) / k_f`` (:func:`capacity_rate`, ``domega`` the acceleration of the coordinate
    whose speed sets ``kappa omega^2``)."""
    if md == 0:
        return rate
    kf = fp[ip[IP_FR_K] + j]
    df = fp[ip[IP_FR_D] + j]
    if df > 0.0:
        e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
        return (md * capacity(j, t, y, ip, fp) - kf * e) / df
    return md * capacity_rate(j, t, y, domega, ip, fp) / kf


@njit(cache=True)
def spring_torque(k, kind, t, y, rate, modes, ip, fp):
    """Torque of a non-linear spring ``k`` (law ``kind`` != :data:`LAW_LINEAR`).

    Backlash (Modelica ``ElastoBacklash2``, no tension in contact): ``c (z - b) + d dz/dt`` on the
    positive flank, ``c (z + b) + d dz/dt`` on the negative one, zero in the gap; the contact
    ends when that torque reaches zero (:func:`margins`). Clutch: :func:`friction_torque`.
    Curve: the line of the segment of its mode (the knees are events), plus ``d dz/dt`` plus the
    parallel friction element. The friction law is written out here rather than calling
    :func:`friction_torque` (each call of a compiled function with array arguments costs
    reference counting on the hot path)."""
    e = ip[ip[IP_REF] + k]
    z = y[k]
    if kind == LAW_LASH:
        md = modes[e]
        if md == 0:
            return 0.0
        b = fp[ip[IP_LASH_HALF] + e]
        return fp[ip[IP_STIFFNESS] + k] * (z - md * b) + fp[ip[IP_DAMPING] + k] * rate
    nl = ip[IP_N_LASH]
    o_e = ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU]
    if kind == LAW_CLUTCH:
        md = modes[nl + e]
        if md == 0:
            return fp[ip[IP_FR_K] + e] * y[o_e + e] + fp[ip[IP_FR_D] + e] * rate
        return md * capacity(e, t, y, ip, fp)
    i = ip[ip[IP_CH_PTR] + e] + modes[nl + ip[IP_N_FRIC] + e]
    o_a = ip[IP_CH_ANGLE]
    o_t = ip[IP_CH_TORQUE]
    a0 = fp[o_a + i]
    t0 = fp[o_t + i]
    tau = (t0 + (fp[o_t + i + 1] - t0) * (z - a0) / (fp[o_a + i + 1] - a0)
           + fp[ip[IP_DAMPING] + k] * rate)
    j = ip[ip[IP_CH_FRIC] + e]
    if j >= 0:
        md = modes[nl + j]
        if md == 0:
            tau += fp[ip[IP_FR_K] + j] * y[o_e + j] + fp[ip[IP_FR_D] + j] * rate
        else:
            tau += md * capacity(j, t, y, ip, fp)
    return tau


@njit(cache=True)
def _lash_gaps(k, e, y, rate, ip, fp):
    """``(g+, g-)``: positive exactly in contact on the positive / negative flank,
    ``g+ = min(z - b, (z - b) + (d/c) dz/dt)`` [rad] (overlap and torque both positive)."""
    b = fp[ip[IP_LASH_HALF] + e]
    r = fp[ip[IP_DAMPING] + k] / fp[ip[IP_STIFFNESS] + k] * rate
    z = y[k]
    gp = z - b
    gm = -z - b
    return min(gp, gp + r), min(gm, gm - r)


@njit(cache=True)
def _segment_margin(e, z, seg, ip, fp):
    """Distance [rad] of the twist ``z`` from the knees of segment ``seg`` of curve ``e``
    (positive inside; the end segments extend to infinity)."""
    lo = ip[ip[IP_CH_PTR] + e]
    last = ip[ip[IP_CH_PTR] + e + 1] - 2  # the last segment
    o_a = ip[IP_CH_ANGLE]
    i = lo + seg
    g = math.inf
    if seg > 0:
        g = z - fp[o_a + i]
    if seg < last - lo:
        g = min(g, fp[o_a + i + 1] - z)
    return g


@njit(cache=True)
def _friction_margin(j, t, y, rate, domega, md, ip, fp):
    """Event function of friction element ``j`` in mode ``md`` (positive while it holds).

    Stuck: ``T_s - |k_f e + d_f dz/dt|`` (static capacity ``T_s`` = ratio times the kinetic
    one). Slipping, the slider rate ``ds/dt = dz/dt - de/dt`` must keep the sign ``s``: with a
    series damper ``s ds/dt = (s (k_f e + d_f dz/dt) - T_k) / d_f``, so the margin is ``s (k_f e
    + d_f dz/dt) - T_k`` (the torque the element would carry stuck falls below the kinetic
    capacity: it sticks with its torque continuous); without a damper ``s dz/dt - (dT_k/dt) /
    k_f`` [rad/s]."""
    kf = fp[ip[IP_FR_K] + j]
    df = fp[ip[IP_FR_D] + j]
    e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
    cap = capacity(j, t, y, ip, fp)
    if md == 0:
        return fp[ip[IP_FR_RATIO] + j] * cap - abs(kf * e + df * rate)
    if df > 0.0:
        return md * (kf * e + df * rate) - cap
    return md * rate - capacity_rate(j, t, y, domega, ip, fp) / kf


@njit(cache=True)
def margins(t, y, dy, modes, ip, fp, g):
    """Event functions ``g`` of every mode at ``(t, y)`` with ``dy = f(t, y)`` (positive while
    the mode holds; an event is a change to negative): backlash in contact ``g+`` (or ``g-``,
    :func:`_lash_gaps`), in the gap ``-max(g+, g-)``; friction :func:`_friction_margin`; a curve
    the distance from the knees of its segment (:func:`_segment_margin`)."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    o_kind = ip[IP_KIND]
    o_ref = ip[IP_REF]
    wp = drive_speed(t, ip, fp)
    for k in range(m):
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            continue
        rate = twist_rate(k, y, ip, fp, wp)
        e = ip[o_ref + k]
        if kind == LAW_LASH:
            gp, gm = _lash_gaps(k, e, y, rate, ip, fp)
            md = modes[e]
            g[e] = gp if md > 0 else (gm if md < 0 else -max(gp, gm))
            continue
        if kind == LAW_CURVE:
            g[nl + nf + e] = _segment_margin(e, y[k], modes[nl + nf + e], ip, fp)
            j = ip[ip[IP_CH_FRIC] + e]
            if j < 0:
                continue
        else:
            j = e
        domega = dy[m + ip[ip[IP_FR_DOF] + j]]
        g[nl + j] = _friction_margin(j, t, y, rate, domega, modes[nl + j], ip, fp)


@njit(cache=True)
def start_modes(t, y, ip, fp, modes):
    """The modes of state ``y`` at ``t``: backlash in contact where ``g+`` or ``g-`` is positive;
    friction stuck where the stuck torque is within the static capacity, else slipping in the
    direction of the torque (of the twist rate for an open element); a curve in the segment
    of its twist."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    wp = drive_speed(t, ip, fp)
    for k in range(m):
        kind = ip[ip[IP_KIND] + k]
        e = ip[ip[IP_REF] + k]
        if kind == LAW_LASH:
            gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp, wp), ip, fp)
            modes[e] = 1 if gp > 0.0 else (-1 if gm > 0.0 else 0)
        elif kind == LAW_CURVE:
            lo = ip[ip[IP_CH_PTR] + e]
            hi = ip[ip[IP_CH_PTR] + e + 1] - 1
            o_a = ip[IP_CH_ANGLE]
            i = lo
            while i < hi - 1 and y[k] >= fp[o_a + i + 1]:
                i += 1
            modes[nl + nf + e] = i - lo
    for j in range(nf):
        k = ip[ip[IP_FR_SPRING] + j]
        rate = twist_rate(k, y, ip, fp, wp)
        modes[nl + j] = 0
        tau = friction_torque(j, t, y, rate, modes, ip, fp)
        cap = capacity(j, t, y, ip, fp)
        if abs(tau) > fp[ip[IP_FR_RATIO] + j] * cap or cap <= 0.0:
            s = tau if cap > 0.0 else rate
            modes[nl + j] = 1 if s >= 0.0 else -1


@njit(cache=True)
def _log_event(t, e, kind, log_t, log_ek, n_log):
    if n_log < log_t.shape[0]:
        log_t[n_log] = t
        log_ek[n_log, 0] = e
        log_ek[n_log, 1] = kind
    return n_log + 1


@njit(cache=True)
def apply_events(t, y, modes, g, armed, every, ip, fp, log_t, log_ek, n_log):
    """Switch every armed (``every``: every) element whose event function ``g`` is negative at
    ``(t, y)`` (``y`` just past the located root) and log it; returns ``(switched, n_log)``.

    Backlash: gap -> the flank of positive ``g``, contact -> gap. Curve: the neighbouring
    segment on the side the twist left. Friction: stuck -> slipping in the direction of the
    torque; a massless slider without a series damper jumps so that the spring carries the
    kinetic capacity, ``e = s T_k / k_f``, and the spring energy released, ``k_f (e_0^2 -
    e^2) / 2 = (T_s^2 - T_k^2) / (2 k_f)``, is booked as slider dissipation; with a series
    damper ``e`` is continuous (the damper takes the step of the torque from ``T_s`` to
    ``T_k``: a finite jump of the slider rate, no jump of ``e``). Slipping -> stuck with no
    change of state (the torque is continuous through the lock); an open element (``T_k = 0``)
    does not stick, its slip direction reverses."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    o_p = m + ip[IP_N] + 1 + ip[IP_NU]
    o_slider = o_p + nf + 3
    wp = drive_speed(t, ip, fp)
    count = 0
    for k in range(m):
        kind = ip[ip[IP_KIND] + k]
        e = ip[ip[IP_REF] + k]
        if kind == LAW_LASH:
            if not ((armed[e] or every) and g[e] < 0.0):
                continue
            count += 1
            if modes[e] != 0:
                modes[e] = 0
                n_log = _log_event(t, e, EV_OPEN, log_t, log_ek, n_log)
            else:
                gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp, wp), ip, fp)
                modes[e] = 1 if gp >= gm else -1
                n_log = _log_event(t, e, EV_CLOSE, log_t, log_ek, n_log)
        elif kind == LAW_CURVE:
            c = nl + nf + e
            if not ((armed[c] or every) and g[c] < 0.0):
                continue
            count += 1
            i = ip[ip[IP_CH_PTR] + e] + modes[c]
            modes[c] += -1 if y[k] < fp[ip[IP_CH_ANGLE] + i] else 1
            n_log = _log_event(t, c, EV_KNEE, log_t, log_ek, n_log)
    for j in range(nf):
        if not ((armed[nl + j] or every) and g[nl + j] < 0.0):
            continue
        count += 1
        k = ip[ip[IP_FR_SPRING] + j]
        kf = fp[ip[IP_FR_K] + j]
        cap = capacity(j, t, y, ip, fp)
        md = modes[nl + j]
        if md == 0:
            tau = friction_torque(j, t, y, twist_rate(k, y, ip, fp, wp), modes, ip, fp)
            s = 1 if tau >= 0.0 else -1
            modes[nl + j] = s
            if fp[ip[IP_FR_D] + j] <= 0.0:
                e0 = y[o_p + j]
                e1 = s * cap / kf
                y[o_p + j] = e1
                if ip[IP_N_LED] > 0:
                    y[o_slider + j] += 0.5 * kf * (e0 * e0 - e1 * e1)
            n_log = _log_event(t, nl + j, EV_SLIP, log_t, log_ek, n_log)
        elif cap > 0.0:
            modes[nl + j] = 0
            n_log = _log_event(t, nl + j, EV_STICK, log_t, log_ek, n_log)
        else:
            modes[nl + j] = -md
            n_log = _log_event(t, nl + j, EV_SLIP, log_t, log_ek, n_log)
    return count, n_log


@njit(cache=True)
def _interpolate(method, theta, h, y, y_new, kk, out, dout):
    """Dense output and its time derivative at ``t + theta h``: DOPRI5's quartic (``method``
    0, stages ``kk[0..6]``) or the cubic Hermite of RK4(3) (``method`` 1, ``kk[0]`` = f at the
    start, ``kk[1]`` at the end)."""
    ny = y.shape[0]
    if method == 0:
        th2 = theta * theta
        th3 = th2 * theta
        th4 = th3 * theta
        for i in range(ny):
            acc = 0.0
            dacc = 0.0
            for j in range(7):
                acc += kk[j, i] * (_P[j, 0] * theta + _P[j, 1] * th2 + _P[j, 2] * th3
                                   + _P[j, 3] * th4)
                dacc += kk[j, i] * (_P[j, 0] + 2.0 * _P[j, 1] * theta + 3.0 * _P[j, 2] * th2
                                    + 4.0 * _P[j, 3] * th3)
            out[i] = y[i] + h * acc
            dout[i] = dacc
    else:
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
            out[i] = h00 * y[i] + h10 * h * kk[0, i] + h01 * y_new[i] + h11 * h * kk[1, i]
            dout[i] = (d00 * (y[i] - y_new[i])) / h + d10 * kk[0, i] + d11 * kk[1, i]


@njit(cache=True)
def locate_event(method, t, h, y, y_new, kk, k_end, modes, g0, g1, armed, ip, fp, y_ev, dy_ev,
                 g_ev):
    """After an accepted step ``[t, t + h]``: the event functions at its end (into ``g1``;
    ``k_end`` = f there) and, if an armed one (``g0 >= 0`` at the start) turned negative, the
    earliest root on the dense output, by the Illinois variant of regula falsi (Dahlquist &
    Bjorck, *Numerical Methods*, §6.2.2) to ``1e-12 max(1, |t|)`` in time.

    Returns -1 without an event, else ``theta`` in ``(0, 1]`` of the end of the final bracket
    on the far side of the root (every switched function is negative there); ``y_ev`` and
    ``g_ev`` hold the state and the event functions at that point."""
    ne = g0.shape[0]
    margins(t + h, y_new, k_end, modes, ip, fp, g1)
    found = False
    for e in range(ne):
        if armed[e] and g1[e] < 0.0:
            found = True
    if not found:
        return -1.0
    tol = 1e-12 * max(1.0, abs(t)) / h
    best = 1.0
    for e in range(ne):
        if not (armed[e] and g1[e] < 0.0):
            continue
        ta = 0.0
        tb = min(1.0, best)
        ga = g0[e]
        if tb < 1.0:  # the bracket ends at an earlier root: is this one before it?
            _interpolate(method, tb, h, y, y_new, kk, y_ev, dy_ev)
            margins(t + tb * h, y_ev, dy_ev, modes, ip, fp, g_ev)
            gb = g_ev[e]
            if gb >= 0.0:
                continue
        else:
            gb = g1[e]
        side = 0
        for _ in range(200):
            if tb - ta <= tol:
                break
            tc = (ta * gb - tb * ga) / (gb - ga)
            if not (ta < tc < tb):
                tc = 0.5 * (ta + tb)
            _interpolate(method, tc, h, y, y_new, kk, y_ev, dy_ev)
            margins(t + tc * h, y_ev, dy_ev, modes, ip, fp, g_ev)
            gc = g_ev[e]
            if gc < 0.0:
                tb = tc
                gb = gc
                if side == -1:
                    ga *= 0.5
                side = -1
            else:
                ta = tc
                ga = gc
                if side == 1:
                    gb *= 0.5
                side = 1
        best = tb
    if best < 1.0:
        _interpolate(method, best, h, y, y_new, kk, y_ev, dy_ev)
        margins(t + best * h, y_ev, dy_ev, modes, ip, fp, g_ev)
    else:
        for i in range(y.shape[0]):
            y_ev[i] = y_new[i]
        for e in range(ne):
            g_ev[e] = g1[e]
    return best


@njit(cache=True)
def switch_modes(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek, n_log):
    """The glue of both integrators at an event at ``(t, y)`` with the event functions ``g``
    there: switch (:func:`apply_events`), evaluate ``dy = f(t, y)`` in the new modes and the
    new event functions (into ``g``), and switch again at once while a new mode's function is
    already negative (a cascade at one instant: a contact crossed within the located root's
    tolerance, a slip that sticks at once; at most :data:`CASCADE` rounds); then arm every
    mode whose function is not negative. Returns ``(n_rhs, n_log)``."""
    ne = modes.shape[0]
    n_rhs = 0
    for rnd in range(CASCADE):
        n_sw, n_log = apply_events(t, y, modes, g, armed, rnd > 0, ip, fp, log_t, log_ek, n_log)
        evaluate(t, y, dy, ip, fp, tt, tv, period, work, modes)
        n_rhs += 1
        margins(t, y, dy, modes, ip, fp, g)
        again = False
        for e in range(ne):
            if g[e] < 0.0:
                again = True
        if not again or n_sw == 0:
            break
    for e in range(ne):
        armed[e] = g[e] >= 0.0
    return n_rhs, n_log


@njit(cache=True)
def start_switch(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek,
                 n_log):
    """The event functions at the start (``dy = f(t, y)`` given) and the arming of every
    mode; a start mode whose function is already negative (an undamped slider that would move
    against its slip direction) switches at once (:func:`switch_modes`). Returns
    ``(n_rhs, n_log)``."""
    ne = modes.shape[0]
    margins(t, y, dy, modes, ip, fp, g)
    bad = False
    for e in range(ne):
        armed[e] = True
        if g[e] < 0.0:
            bad = True
    if not bad:
        return 0, n_log
    return switch_modes(t, y, dy, modes, g, armed, ip, fp, tt, tv, period, work, log_t, log_ek,
                        n_log)


@njit(cache=True)
def _log_room(log_t, log_ek, n_log, need):
    """The event log with room for ``need`` more entries (doubled when full)."""
    if n_log + need <= log_t.shape[0]:
        return log_t, log_ek
    size = max(2 * log_t.shape[0], n_log + need)
    new_t = np.empty(size)
    new_ek = np.zeros((size, 2), dtype=np.int64)
    for i in range(min(n_log, log_t.shape[0])):
        new_t[i] = log_t[i]
        new_ek[i, 0] = log_ek[i, 0]
        new_ek[i, 1] = log_ek[i, 1]
    return new_t, new_ek


# --------------------------------------------------------------------------------------------
# right-hand side
@njit(cache=True, inline="always")
def ledger_rates(t, y, dy, ip, fp, work, modes, t_eng, reaction, wp, resist):
    """Rates [W] of the energy-ledger states (:data:`LEDGER`) into ``dy``.

    Input: ``T_eng (k_e . w) + R omega_p`` (``R`` the reaction torque of the driven node).
    Dampers: ``d (dz/dt)^2`` of linear springs, curves and backlash in contact; in the gap of a
    backlash spring whose twist still overlaps the flank (the dashpot pulled the contact open),
    the strain ``c (|z| - b)^2 / 2`` the energy counts relaxes through the dashpot:
    ``c (|z| - b) max(-sign(z) dz/dt, 0)`` (the true motion overlaps in the gap only while it
    moves away from the flank: it closes again before it turns back; a step that overshoots
    a closing flank before the event cuts it must not book the overshoot, or the dense output
    of the ledger, a polynomial through that stage, is off by about ``c b_over dz/dt h``).
    External: ``sum_i F_i (r omega_i - v)`` of the tires plus ``(F_drag + F_roll + W
    sin(theta)) v``. Friction element ``j``: its slider
    ``T (dz/dt - de/dt)`` (0 stuck), its series damper ``d_f (de/dt)^2``. With ``dE/dt`` of
    :meth:`DrivetrainModel.energy` these close ``input = dE/dt + sum of dissipations``."""
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    o_e = m + n + 1 + ip[IP_NU]
    o_l = o_e + nf
    o_ke = ip[IP_K_ENG]
    p_in = reaction * wp
    we = 0.0
    for j in range(n):
        we += fp[o_ke + j] * y[m + j]
    p_in += t_eng * we
    p_d = 0.0
    o_kind = ip[IP_KIND]
    o_d = ip[IP_DAMPING]
    for k in range(m):
        kind = ip[o_kind + k]
        if kind == LAW_CLUTCH:
            continue
        rate = dy[k]
        if kind == LAW_LASH:
            e = ip[ip[IP_REF] + k]
            if modes[e] != 0:
                p_d += fp[o_d + k] * rate * rate
            else:
                over = abs(y[k]) - fp[ip[IP_LASH_HALF] + e]
                away = -(1.0 if y[k] > 0.0 else -1.0) * rate
                if over > 0.0 and away > 0.0:
                    p_d += fp[ip[IP_STIFFNESS] + k] * over * away
        else:
            p_d += fp[o_d + k] * rate * rate
    for j in range(nf):
        k = ip[ip[IP_FR_SPRING] + j]
        md = modes[nl + j]
        de = dy[o_e + j]
        dy[o_l + 3 + nf + j] = fp[ip[IP_FR_D] + j] * de * de
        dy[o_l + 3 + j] = 0.0 if md == 0 else md * capacity(j, t, y, ip, fp) * (dy[k] - de)
    p_x = 0.0
    if nw > 0:
        radius = fp[W_RADIUS]
        p_w = ip[IP_W_PTR]
        i_w = ip[IP_W_IDX]
        o_w = ip[IP_W_VAL]
        v = y[m + n]
        for i in range(nw):
            om = 0.0
            for p in range(ip[p_w + i], ip[p_w + i + 1]):
                om += fp[o_w + p] * y[m + ip[i_w + p]]
            p_x += work[m + n + nw + i] * (radius * om - v)
    if ip[IP_HAS_VEHICLE] != 0:
        p_x += resist * y[m + n]
    dy[o_l] = p_in
    dy[o_l + 1] = p_d
    dy[o_l + 2] = p_x


@njit(cache=True)
def evaluate(t, y, dy, ip, fp, tt, tv, period, work, modes):
    """Right-hand side ``dy = f(t, y)`` and the derived quantities, in the discrete ``modes``
    of the non-linear springs.

    ``work`` layout: spring torques (m), generalised forces (n), then per tire slip, force,
    dF/ds, dF/dF_z (nw each), then ``[T_eng, axle_load, total_force, dv/dt]``, the last axle
    load, the road load, the reaction torque of the driven node. The deflections ``e`` of the
    friction springs follow :func:`deflection_rate`; the ledger :func:`ledger_rates`.
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    w_gen = m
    w_x = m + n + 4 * nw
    n_drv = ip[IP_N_DRV]
    wp = drive_speed(t, ip, fp) if n_drv > 0 else 0.0
    o_dm = ip[IP_DRV_MAP]
    # spring torques and twist rates
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    o_c = ip[IP_STIFFNESS]
    o_d = ip[IP_DAMPING]
    o_kind = ip[IP_KIND]
    reaction = 0.0
    for k in range(m):
        rate = 0.0
        for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
            rate += fp[o_val + p] * y[m + ip[p_idx + p]]
        if n_drv > 0:
            rate += fp[o_dm + k] * wp
        dy[k] = rate
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            work[k] = fp[o_c + k] * y[k] + fp[o_d + k] * rate
        else:
            work[k] = spring_torque(k, kind, t, y, rate, modes, ip, fp)
        if n_drv > 0:
            reaction += fp[o_dm + k] * work[k]
    nl = ip[IP_N_LASH]
    nu = ip[IP_NU]
    # generalised forces: engine torque minus G^T tau (gather over the columns of G)
    t_eng = torque_at(t, tt, tv, period)
    q_ptr = ip[IP_GT_PTR]
    q_idx = ip[IP_GT_IDX]
    o_valt = ip[IP_GT_VAL]
    o_ke = ip[IP_K_ENG]
    for j in range(n):
        acc_j = fp[o_ke + j] * t_eng
        for p in range(ip[q_ptr + j], ip[q_ptr + j + 1]):
            acc_j -= fp[o_valt + p] * work[ip[q_idx + p]]
        work[w_gen + j] = acc_j
    load = 0.0
    total = 0.0
    acc = 0.0
    resist = 0.0
    if nw > 0:
        load, total, _ = tire_forces(y, ip, fp, work)
        radius = fp[W_RADIUS]
        p_w = ip[IP_W_PTR]
        i_w = ip[IP_W_IDX]
        o_w = ip[IP_W_VAL]
        for i in range(nw):
            rf = radius * work[m + n + nw + i]
            for p in range(ip[p_w + i], ip[p_w + i + 1]):
                work[w_gen + ip[i_w + p]] -= fp[o_w + p] * rf
            if ip[IP_NU] > 0:
                om = 0.0
                for p in range(ip[p_w + i], ip[p_w + i + 1]):
                    om += fp[o_w + p] * y[m + ip[i_w + p]]
                dy[m + n + 1 + i] = tread_rate(radius * om, y[m + n], y[m + n + 1 + i], fp)
    if ip[IP_HAS_VEHICLE] != 0:
        if nw > 0:
            resist = work[m + n + 4 * nw + 5]  # from tire_forces, same state
        else:
            drag, roll, climb, _, _ = road_terms(y[m + n], fp)
            resist = drag + roll + climb
        acc = (total - resist) * fp[V_INV_EQUIVALENT_MASS]
    dy[m + n] = acc
    o_minv = ip[IP_MINV]
    if ip[IP_MASS_DIAG] != 0:
        for j in range(n):
            dy[m + j] = fp[o_minv + j * n + j] * work[w_gen + j]
    else:
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += fp[o_minv + i * n + j] * work[w_gen + j]
            dy[m + i] = s
    # friction deflections after the accelerations (the undamped slip rate uses d omega/dt)
    nf = ip[IP_N_FRIC]
    if nf > 0:
        o_e = m + n + 1 + nu
        for j in range(nf):
            md = modes[nl + j]
            rate = dy[ip[ip[IP_FR_SPRING] + j]]
            if md == 0:
                dy[o_e + j] = rate
            else:
                dy[o_e + j] = deflection_rate(j, t, y, rate, dy[m + ip[ip[IP_FR_DOF] + j]], md,
                                              ip, fp)
    if ip[IP_N_LED] > 0:
        ledger_rates(t, y, dy, ip, fp, work, modes, t_eng, reaction, wp, resist)
    work[w_x] = t_eng
    work[w_x + 1] = load
    work[w_x + 2] = total
    work[w_x + 3] = acc
    work[w_x + 6] = reaction


@njit(cache=True)
def work_size(ip):
    """Spring torques, generalised forces, 4 per tire, 4 extras, the last axle load, the road
    load of the current state, the reaction torque of the driven node."""
    return ip[IP_M] + ip[IP_N] + 4 * ip[IP_NW] + 7


@njit(cache=True)
def new_work(ip):
    """A fresh work array (NaN: the axle-load iteration starts cold)."""
    return np.full(work_size(ip), np.nan)


@njit(cache=True)
def rhs(t, y, ip, fp, tt, tv, period, modes):
    """``f(t, y)`` as a new array (for tests and Jacobians; the integrator works in place)."""
    dy = np.empty_like(y)
    evaluate(t, y, dy, ip, fp, tt, tv, period, new_work(ip), modes)
    return dy


@njit(cache=True)
def outputs(ts, ys, ip, fp, tt, tv, period, modes_out):
    """Derivatives and derived quantities at every output sample (in the modes recorded there).

    Returns ``dys (N, ny)``, ``tau (N, m)``, ``slip (N, nw)``, ``force (N, nw)``,
    ``extra (N, 5)`` (``[T_eng, axle_load, total_force, dv/dt, reaction of the driven node]``).
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    nt = ts.shape[0]
    ny = ys.shape[1]
    dys = np.empty((nt, ny))
    taus = np.empty((nt, m))
    slips = np.empty((nt, nw))
    forces = np.empty((nt, nw))
    extras = np.empty((nt, 5))
    dy = np.empty(ny)
    y = np.empty(ny)
    for k in range(nt):
        for i in range(ny):
            y[i] = ys[k, i]
        work = new_work(ip)
        evaluate(ts[k], y, dy, ip, fp, tt, tv, period, work, modes_out[k])
        for i in range(ny):
            dys[k, i] = dy[i]
        for i in range(m):
            taus[k, i] = work[i]
        for i in range(nw):
            slips[k, i] = work[m + n + i]
            forces[k, i] = work[m + n + nw + i]
        for i in range(4):
            extras[k, i] = work[m + n + 4 * nw + i]
        extras[k, 4] = work[m + n + 4 * nw + 6]
    return dys, taus, slips, forces, extras


# --------------------------------------------------------------------------------------------
# integrator
@njit(cache=True, inline="always")
def _first_nonfinite(y):
    """Index of the first non-finite entry of ``y``, -1 if there is none."""
    for i in range(y.shape[0]):
        if not math.isfinite(y[i]):
            return i
    return -1


@njit(cache=True)
def _error_norm(err, y0, y1, rtol, atol, n_err):
    """RMS of ``err / (atol + rtol max(|y0|, |y1|))`` over the ``n_err`` error-controlled
    components (an infinite ``atol``, the energy ledger, contributes nothing)."""
    s = 0.0
    ny = err.shape[0]
    for i in range(ny):
        sc = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        r = err[i] / sc
        s += r * r
    return math.sqrt(s / n_err)


@njit(cache=True)
def _n_controlled(atol):
    n = 0
    for i in range(atol.shape[0]):
        if math.isfinite(atol[i]):
            n += 1
    return max(n, 1)


@njit(cache=True)
def integrate(y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp, tt,
              tv, period, modes0):
    """Integrate from ``t0`` to ``t_end`` with DOPRI5; dense output at ``t_out`` (ascending,
    inside ``[t0, t_end]``), starting in the element modes ``modes0`` (:func:`start_modes`).

    Events (non-linear springs, :func:`margins`): after an accepted step whose end turned an
    event function negative, the root is located on the dense output (:func:`locate_event`),
    the step truncated there, the modes switched (:func:`switch_modes`), and the integration
    restarts with the step size of the truncated step (no collapse of the step). More than
    :data:`ZENO_EVENTS` events in a row, each advancing less than ``1e-12 max(1, |t|)``, stop
    the run with :data:`STATUS_ZENO`. Components with an infinite ``atol`` (the energy ledger)
    are integrated but not error-controlled.

    Parameters
    ----------
    bound
        Per-component limit of ``|y|``; exceeding it (or a non-finite value) stops the run.

    Returns
    -------
    y_out (len(t_out), ny), y_end, status, t_stop, i_bad, h_last, n_steps, n_rejected, n_rhs,
    modes_out (len(t_out), n_modes), modes_end, n_events, event_times (n_log,),
    event_codes (n_log, 2: mode index, kind :data:`EV_CLOSE` ...)
    """
    ny = y0.shape[0]
    n_out = t_out.shape[0]
    y_out = np.full((n_out, ny), np.nan)
    ne = modes0.shape[0]
    modes = modes0.copy()
    modes_out = np.zeros((n_out, ne), dtype=np.int64)
    g0 = np.empty(ne)
    g1 = np.empty(ne)
    g_ev = np.empty(ne)
    armed = np.zeros(ne, dtype=np.bool_)
    y_ev = np.empty(ny)
    dy_ev = np.empty(ny)
    log_t = np.empty(64 + CASCADE * ne if ne > 0 else 0)
    log_ek = np.zeros((log_t.shape[0], 2), dtype=np.int64)
    n_log = 0
    n_err = _n_controlled(atol)
    n_ev = 0
    n_zeno = 0
    k = np.zeros((7, ny))
    y = y0.copy()
    y_new = np.empty(ny)
    y_stage = np.empty(ny)
    err = np.empty(ny)
    work = new_work(ip)
    t = t0
    n_rhs = 0
    n_steps = 0
    n_rej = 0
    i_out = 0
    while i_out < n_out and t_out[i_out] <= t0:
        for i in range(ny):
            y_out[i_out, i] = y[i]
        for e in range(ne):
            modes_out[i_out, e] = modes[e]
        i_out += 1
    evaluate(t, y, k[0], ip, fp, tt, tv, period, work, modes)
    n_rhs += 1
    if ne > 0:
        n_new, n_log = start_switch(t, y, k[0], modes, g0, armed, ip, fp, tt, tv, period, work,
                                    log_t, log_ek, n_log)
        n_rhs += n_new
    for i in range(ny):
        if not math.isfinite(k[0, i]):
            return (y_out, y, STATUS_NONFINITE, t, i, 0.0, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev, log_t[:0], log_ek[:0])
    # initial step (Hairer's HINIT, simplified)
    h = h_init
    if h <= 0.0:
        d0 = 0.0
        d1 = 0.0
        for i in range(ny):
            sc = atol[i] + rtol * abs(y[i])
            d0 += (y[i] / sc) ** 2
            d1 += (k[0, i] / sc) ** 2
        d0 = math.sqrt(d0 / n_err)
        d1 = math.sqrt(d1 / n_err)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, h_max, 1e-3)
    h_min = 1e-14 * max(1.0, abs(t_end))
    err_old = 1e-4
    rejected = False
    knot = next_stop(t, tt, period, ip, fp)
    status = STATUS_OK
    i_bad = -1
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if h > h_max:
            h = h_max
        t_stop = min(t_end, step_stop(t, y, k[0], knot, modes, atol, ip, fp))
        hit = False
        h_prop = h
        if t + h * (1.0 + 1e-10) >= t_stop:
            h = t_stop - t
            hit = True
        # stages
        for s in range(1, 6):
            for i in range(ny):
                acc = 0.0
                for j in range(s):
                    acc += _A[s, j] * k[j, i]
                y_stage[i] = y[i] + h * acc
            evaluate(t + _C[s] * h, y_stage, k[s], ip, fp, tt, tv, period, work, modes)
        for i in range(ny):
            acc = 0.0
            for j in range(6):
                acc += _B[j] * k[j, i]
            y_new[i] = y[i] + h * acc
        t_new = t_stop if hit else t + h
        evaluate(t_new, y_new, k[6], ip, fp, tt, tv, period, work, modes)
        n_rhs += 6
        for i in range(ny):
            acc = 0.0
            for j in range(7):
                acc += _E[j] * k[j, i]
            err[i] = h * acc
        en = _error_norm(err, y, y_new, rtol, atol, n_err)
        if not math.isfinite(en):
            n_rej += 1
            h *= 0.1
            rejected = True
            if h < h_min:
                status = STATUS_NONFINITE
                i_bad = _first_nonfinite(y_new)
                break
            continue
        if en <= 1.0:
            theta_ev = -1.0
            if ne > 0:
                theta_ev = locate_event(0, t, h, y, y_new, k, k[6], modes, g0, g1, armed, ip,
                                        fp, y_ev, dy_ev, g_ev)
            t_acc = t_new if theta_ev < 0.0 else (t_new if theta_ev >= 1.0 else t + theta_ev * h)
            # accepted: dense output, then advance
            while i_out < n_out and t_out[i_out] <= t_acc:
                theta = (t_out[i_out] - t) / h
                th1 = theta
                th2 = theta * theta
                th3 = th2 * theta
                th4 = th3 * theta
                for i in range(ny):
                    acc = 0.0
                    for j in range(7):
                        acc += k[j, i] * (_P[j, 0] * th1 + _P[j, 1] * th2 + _P[j, 2] * th3
                                          + _P[j, 3] * th4)
                    y_out[i_out, i] = y[i] + h * acc
                for e in range(ne):
                    modes_out[i_out, e] = modes[e]
                i_out += 1
            if theta_ev >= 0.0:
                # truncate the step at the event, switch, restart from there
                n_ev += 1
                n_zeno = n_zeno + 1 if t_acc - t <= 1e-12 * max(1.0, abs(t)) else 0
                for i in range(ny):
                    y[i] = y_ev[i]
                for e in range(ne):
                    g0[e] = g_ev[e]
                t = t_acc
                n_steps += 1
                if n_zeno > ZENO_EVENTS:
                    status = STATUS_ZENO
                    break
                log_t, log_ek = _log_room(log_t, log_ek, n_log, CASCADE * ne)
                n_new, n_log = switch_modes(t, y, k[0], modes, g0, armed, ip, fp, tt, tv,
                                            period, work, log_t, log_ek, n_log)
                n_rhs += n_new
                if t >= knot:
                    knot = next_stop(t, tt, period, ip, fp)
                h = h_prop
                rejected = False
                continue
            for i in range(ny):
                y[i] = y_new[i]
                k[0, i] = k[6, i]
            for e in range(ne):
                g0[e] = g1[e]
            t = t_new
            n_steps += 1
            i_bad = -1
            for i in range(ny):
                if not math.isfinite(y[i]):
                    status = STATUS_NONFINITE
                    i_bad = i
                    break
                if abs(y[i]) > bound[i]:
                    status = STATUS_BOUND
                    i_bad = i
                    break
            if status != STATUS_OK:
                break
            for e in range(ne):
                armed[e] = g0[e] >= 0.0
            if hit:
                knot = next_stop(t, tt, period, ip, fp)
            # PI controller (Hairer: alpha = 0.2 - 0.75 beta, beta = 0.04)
            en_ = max(en, 1e-10)
            fac = 0.9 * en_ ** (-0.17) * err_old ** 0.04
            fac = min(max(fac, 0.2), 1.0 if rejected else 10.0)
            err_old = max(en, 1e-4)
            h_next = h * fac
            if hit and h_next < h_prop:
                h_next = h_prop  # a step shortened to a knot says little about the next one
            h = h_next
            rejected = False
        else:
            n_rej += 1
            fac = max(0.2, 0.9 * en ** (-0.2))
            h *= fac
            rejected = True
            if h < h_min:
                status = STATUS_STEP_TOO_SMALL
                break
    n_keep = min(n_log, log_t.shape[0])
    return (y_out, y, status, t, i_bad, h, n_steps, n_rej, n_rhs, modes_out, modes, n_ev,
            log_t[:n_keep].copy(), log_ek[:n_keep].copy())


# --------------------------------------------------------------------------------------------
# classic RK4 with an embedded third-order FSAL error estimate
@njit(cache=True)
def integrate_rk43(y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp,
                   tt, tv, period, modes0):
    """Integrate with the classic fourth-order Runge-Kutta method and an embedded third-order
    solution that uses the first stage of the next step (FSAL), cubic Hermite dense output.

    With ``k5 = f(t + h, y_{n+1})`` the weights ``b_hat = (1/6, 1/3, 1/3, 1/6 + d, -d)`` satisfy
    the four third-order conditions for any ``d`` (``c = (0, 1/2, 1/2, 1, 1)``), so
    ``err = y_{n+1} - y_hat = h d (k5 - k4)`` is an ``O(h^4)`` estimate of the local error of the
    third-order solution, a conservative bound for the fourth-order one (``d = 1/6``). Four new
    right-hand sides per step. On the imaginary axis ``|R(iy)| <= 1`` for ``y <= 2 sqrt(2)``:
    the lightly damped high modes are never amplified, unlike DOPRI5's weak instability there.
    Step-size control: ``h_new = h * min(5, max(0.2, 0.9 * err^(-1/4)))``. Events as in
    :func:`integrate`, located on the Hermite interpolant.

    Returns the same tuple as :func:`integrate`.
    """
    ny = y0.shape[0]
    n_out = t_out.shape[0]
    y_out = np.full((n_out, ny), np.nan)
    ne = modes0.shape[0]
    modes = modes0.copy()
    modes_out = np.zeros((n_out, ne), dtype=np.int64)
    g0 = np.empty(ne)
    g1 = np.empty(ne)
    g_ev = np.empty(ne)
    armed = np.zeros(ne, dtype=np.bool_)
    y_ev = np.empty(ny)
    dy_ev = np.empty(ny)
    log_t = np.empty(64 + CASCADE * ne if ne > 0 else 0)
    log_ek = np.zeros((log_t.shape[0], 2), dtype=np.int64)
    n_log = 0
    n_err = _n_controlled(atol)
    kk = np.empty((2, ny))
    n_ev = 0
    n_zeno = 0
    k1 = np.empty(ny)
    k2 = np.empty(ny)
    k3 = np.empty(ny)
    k4 = np.empty(ny)
    k5 = np.empty(ny)
    y = y0.copy()
    y_new = np.empty(ny)
    y_stage = np.empty(ny)
    work = new_work(ip)
    d_hat = 1.0 / 6.0
    t = t0
    n_rhs = 0
    n_steps = 0
    n_rej = 0
    i_out = 0
    while i_out < n_out and t_out[i_out] <= t0:
        for i in range(ny):
            y_out[i_out, i] = y[i]
        for e in range(ne):
            modes_out[i_out, e] = modes[e]
        i_out += 1
    evaluate(t, y, k1, ip, fp, tt, tv, period, work, modes)
    n_rhs += 1
    if ne > 0:
        n_new, n_log = start_switch(t, y, k1, modes, g0, armed, ip, fp, tt, tv, period, work,
                                    log_t, log_ek, n_log)
        n_rhs += n_new
    for i in range(ny):
        if not math.isfinite(k1[i]):
            return (y_out, y, STATUS_NONFINITE, t, i, 0.0, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev, log_t[:0], log_ek[:0])
    h = h_init
    if h <= 0.0:
        d0 = 0.0
        d1 = 0.0
        for i in range(ny):
            sc = atol[i] + rtol * abs(y[i])
            d0 += (y[i] / sc) ** 2
            d1 += (k1[i] / sc) ** 2
        d0 = math.sqrt(d0 / n_err)
        d1 = math.sqrt(d1 / n_err)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, h_max, 1e-3)
    h_min = 1e-14 * max(1.0, abs(t_end))
    rejected = False
    knot = next_stop(t, tt, period, ip, fp)
    status = STATUS_OK
    i_bad = -1
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            status = STATUS_MAX_STEPS
            break
        if h > h_max:
            h = h_max
        t_stop = min(t_end, step_stop(t, y, k1, knot, modes, atol, ip, fp))
        hit = False
        h_prop = h
        if t + h * (1.0 + 1e-10) >= t_stop:
            h = t_stop - t
            hit = True
        half = 0.5 * h
        for i in range(ny):
            y_stage[i] = y[i] + half * k1[i]
        evaluate(t + half, y_stage, k2, ip, fp, tt, tv, period, work, modes)
        for i in range(ny):
            y_stage[i] = y[i] + half * k2[i]
        evaluate(t + half, y_stage, k3, ip, fp, tt, tv, period, work, modes)
        for i in range(ny):
            y_stage[i] = y[i] + h * k3[i]
        t_new = t_stop if hit else t + h
        evaluate(t_new, y_stage, k4, ip, fp, tt, tv, period, work, modes)
        sixth = h / 6.0
        for i in range(ny):
            y_new[i] = y[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
        evaluate(t_new, y_new, k5, ip, fp, tt, tv, period, work, modes)
        n_rhs += 4
        en = 0.0
        for i in range(ny):
            e = h * d_hat * (k5[i] - k4[i])
            sc = atol[i] + rtol * max(abs(y[i]), abs(y_new[i]))
            en += (e / sc) ** 2
        en = math.sqrt(en / n_err)
        if not math.isfinite(en):
            n_rej += 1
            h *= 0.1
            rejected = True
            if h < h_min:
                status = STATUS_NONFINITE
                i_bad = _first_nonfinite(y_new)
                break
            continue
        if en <= 1.0:
            theta_ev = -1.0
            if ne > 0:
                for i in range(ny):
                    kk[0, i] = k1[i]
                    kk[1, i] = k5[i]
                theta_ev = locate_event(1, t, h, y, y_new, kk, k5, modes, g0, g1, armed, ip,
                                        fp, y_ev, dy_ev, g_ev)
            t_acc = t_new if theta_ev < 0.0 else (t_new if theta_ev >= 1.0 else t + theta_ev * h)
            # cubic Hermite dense output between (t, y, k1) and (t_new, y_new, k5)
            while i_out < n_out and t_out[i_out] <= t_acc:
                s = (t_out[i_out] - t) / h
                s2 = s * s
                s3 = s2 * s
                h00 = 2.0 * s3 - 3.0 * s2 + 1.0
                h10 = s3 - 2.0 * s2 + s
                h01 = -2.0 * s3 + 3.0 * s2
                h11 = s3 - s2
                for i in range(ny):
                    y_out[i_out, i] = (h00 * y[i] + h10 * h * k1[i] + h01 * y_new[i]
                                       + h11 * h * k5[i])
                for e in range(ne):
                    modes_out[i_out, e] = modes[e]
                i_out += 1
            if theta_ev >= 0.0:
                n_ev += 1
                n_zeno = n_zeno + 1 if t_acc - t <= 1e-12 * max(1.0, abs(t)) else 0
                for i in range(ny):
                    y[i] = y_ev[i]
                for e in range(ne):
                    g0[e] = g_ev[e]
                t = t_acc
                n_steps += 1
                if n_zeno > ZENO_EVENTS:
                    status = STATUS_ZENO
                    break
                log_t, log_ek = _log_room(log_t, log_ek, n_log, CASCADE * ne)
                n_new, n_log = switch_modes(t, y, k1, modes, g0, armed, ip, fp, tt, tv,
                                            period, work, log_t, log_ek, n_log)
                n_rhs += n_new
                if t >= knot:
                    knot = next_stop(t, tt, period, ip, fp)
                h = h_prop
                rejected = False
                continue
            for i in range(ny):
                y[i] = y_new[i]
                k1[i] = k5[i]
            for e in range(ne):
                g0[e] = g1[e]
            t = t_new
            n_steps += 1
            for i in range(ny):
                if not math.isfinite(y[i]):
                    status = STATUS_NONFINITE
                    i_bad = i
                    break
                if abs(y[i]) > bound[i]:
                    status = STATUS_BOUND
                    i_bad = i
                    break
            if status != STATUS_OK:
                break
            for e in range(ne):
                armed[e] = g0[e] >= 0.0
            if hit:
                knot = next_stop(t, tt, period, ip, fp)
            fac = 0.9 * max(en, 1e-10) ** (-0.25)
            fac = min(max(fac, 0.2), 1.0 if rejected else 5.0)
            h_next = h * fac
            if hit and h_next < h_prop:
                h_next = h_prop
            h = h_next
            rejected = False
        else:
            n_rej += 1
            h *= max(0.2, 0.9 * en ** (-0.25))
            rejected = True
            if h < h_min:
                status = STATUS_STEP_TOO_SMALL
                break
    n_keep = min(n_log, log_t.shape[0])
    return (y_out, y, status, t, i_bad, h, n_steps, n_rej, n_rhs, modes_out, modes, n_ev,
            log_t[:n_keep].copy(), log_ek[:n_keep].copy())
