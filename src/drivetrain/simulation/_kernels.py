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
FP_FIXED = O_WHEEL + len(WHEEL_FIELDS)
"""Length of the fixed block of ``fp``; the variable blocks follow."""

# ip = [header | variable integer blocks]. The header holds the sizes and the start of every
# variable block (of ip itself or of fp), so no kernel computes an offset.
IP_SIZES = ("m", "n", "nw", "mass_diag", "has_vehicle", "nnz", "nnz_w", "n_lash", "n_fric",
            "n_char", "n_cap", "n_curve", "nu")
"""Springs, generalised coordinates, tires, diagonal mass (1/0), vehicle (1/0), entries of G,
entries of the wheel map; backlash springs, friction (Jenkins) elements, tabulated springs,
entries of the capacity tables, entries of the torque-angle curves; tread deflection states
(``nw`` with tire relaxation, else 0)."""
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
             "ch_angle", "ch_torque")
"""Values of G and G^T (nnz each), c and d (m each), M^-1 (n*n, row major), the engine node map
k_e (n), the dense wheel map (nw*n, row major), the values of the sparse wheel map (nnz_w).
Then half the backlash ``b = lash / 2`` (n_lash); per friction element the series stiffness and
damping, the static-to-kinetic ratio, the centrifugal coefficient ``kappa`` (referred to the speed
of the coordinate ``fr_dof``; n_fric each); the capacity
tables (times, kinetic capacities; n_cap each); the torque-angle curves (n_curve each)."""
(IP_M, IP_N, IP_NW, IP_MASS_DIAG, IP_HAS_VEHICLE, IP_NNZ, IP_NNZ_W, IP_N_LASH, IP_N_FRIC,
 IP_N_CHAR, IP_N_CAP, IP_N_CURVE, IP_NU,
 IP_G_PTR, IP_G_IDX, IP_GT_PTR, IP_GT_IDX, IP_W_PTR, IP_W_IDX, IP_KIND, IP_REF, IP_FR_SPRING,
 IP_FR_DOF, IP_CAP_PTR, IP_CH_PTR, IP_CH_FRIC,
 IP_G_VAL, IP_GT_VAL, IP_STIFFNESS, IP_DAMPING, IP_MINV, IP_K_ENG, IP_WHEEL_MAP,
 IP_W_VAL, IP_LASH_HALF, IP_FR_K, IP_FR_D, IP_FR_RATIO, IP_FR_KAPPA, IP_CAP_T,
 IP_CAP_V, IP_CH_ANGLE, IP_CH_TORQUE) = range(len(IP_SIZES) + len(IP_BLOCKS) + len(FP_BLOCKS))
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
    return {"g_ptr": m + 1, "g_idx": nnz, "gt_ptr": n + 1, "gt_idx": nnz, "w_ptr": nw + 1,
            "w_idx": nnz_w, "kind": m, "ref": m, "fr_spring": nf, "fr_dof": nf,
            "cap_ptr": nf + 1,
            "ch_ptr": nc + 1, "ch_fric": nc,
            "g_val": nnz, "gt_val": nnz, "stiffness": m, "damping": m,
            "minv": n * n, "k_eng": n, "wheel_map": nw * n, "w_val": nnz_w,
            "lash_half": nl, "fr_k": nf, "fr_d": nf, "fr_ratio": nf, "fr_kappa": nf,
            "cap_t": ncap, "cap_v": ncap, "ch_angle": ncur,
            "ch_torque": ncur}


def pack(sizes: dict[str, int], fixed: dict[str, float],
         blocks: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``(ip, fp)`` from the sizes (:data:`IP_SIZES`), the fixed parameters by name
    (:data:`TIRE_FIELDS`, :data:`VEHICLE_FIELDS`, :data:`WHEEL_FIELDS`) and the blocks by name
    (:data:`IP_BLOCKS`, :data:`FP_BLOCKS`; flattened row major). Every name exactly once."""
    fixed_names = TIRE_FIELDS + VEHICLE_FIELDS + WHEEL_FIELDS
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
    fixed = {k: float(fp[i]) for i, k in enumerate(TIRE_FIELDS + VEHICLE_FIELDS + WHEEL_FIELDS)}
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
# spring, then one per friction element), frozen during a step and changed only at events
# (:func:`apply_events`); the deflections ``e`` of the friction elements' series springs sit at
# the end of ``y`` (``de/dt = dz/dt`` stuck, 0 slipping; the slip angle is ``z - e``, which no
# law depends on, so the twist of a slipping clutch may grow without bound).
# Backlash modes: 0 in the gap, +1 / -1 in contact on the positive / negative flank.
# Friction modes: 0 stuck, +1 / -1 slipping forward / backward.
ZENO_EVENTS = 64
"""Consecutive events closer than the step floor after which a run stops (Zeno pile-up)."""


@njit(cache=True)
def twist_rate(k, y, ip, fp):
    """``dz_k/dt = (G w)_k`` of spring ``k``."""
    m = ip[IP_M]
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    rate = 0.0
    for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
        rate += fp[o_val + p] * y[m + ip[p_idx + p]]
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
def friction_torque(j, t, y, rate, modes, ip, fp):
    """Torque of Jenkins element ``j``: stuck ``k_f e + d_f dz/dt``, slipping
    ``s T_k(t, omega)``."""
    md = modes[ip[IP_N_LASH] + j]
    if md == 0:
        e = y[ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU] + j]
        return fp[ip[IP_FR_K] + j] * e + fp[ip[IP_FR_D] + j] * rate
    return md * capacity(j, t, y, ip, fp)


@njit(cache=True)
def spring_torque(k, kind, t, y, rate, modes, ip, fp):
    """Torque of a non-linear spring ``k`` (law ``kind`` != :data:`LAW_LINEAR`).

    Backlash (Modelica ``ElastoBacklash2``, no tension in contact): ``c (z - b) + d dz/dt`` on the
    positive flank, ``c (z + b) + d dz/dt`` on the negative one, zero in the gap; the contact
    ends when that torque reaches zero (:func:`margins`). Clutch: :func:`friction_torque`.
    Curve: ``T_s(z)`` piecewise linear through the points, extended with the end slopes (the end
    stop is the last, steep segment), plus ``d dz/dt`` plus the parallel friction element. The
    friction law is written out here rather than calling :func:`friction_torque` (each call of
    a compiled function with array arguments costs reference counting on the hot path)."""
    e = ip[ip[IP_REF] + k]
    z = y[k]
    if kind == LAW_LASH:
        md = modes[e]
        if md == 0:
            return 0.0
        b = fp[ip[IP_LASH_HALF] + e]
        return fp[ip[IP_STIFFNESS] + k] * (z - md * b) + fp[ip[IP_DAMPING] + k] * rate
    o_e = ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU]
    if kind == LAW_CLUTCH:
        md = modes[ip[IP_N_LASH] + e]
        if md == 0:
            return fp[ip[IP_FR_K] + e] * y[o_e + e] + fp[ip[IP_FR_D] + e] * rate
        return md * capacity(e, t, y, ip, fp)
    # the curve: binary search of the segment, extended with the end slopes
    lo = ip[ip[IP_CH_PTR] + e]
    hi = ip[ip[IP_CH_PTR] + e + 1] - 1
    o_a = ip[IP_CH_ANGLE]
    o_t = ip[IP_CH_TORQUE]
    if z <= fp[o_a + lo]:
        i = lo
    elif z >= fp[o_a + hi]:
        i = hi - 1
    else:
        i = lo
        j = hi
        while j - i > 1:
            mid = (i + j) // 2
            if fp[o_a + mid] <= z:
                i = mid
            else:
                j = mid
    a0 = fp[o_a + i]
    t0 = fp[o_t + i]
    tau = (t0 + (fp[o_t + i + 1] - t0) * (z - a0) / (fp[o_a + i + 1] - a0)
           + fp[ip[IP_DAMPING] + k] * rate)
    j = ip[ip[IP_CH_FRIC] + e]
    if j >= 0:
        md = modes[ip[IP_N_LASH] + j]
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
def margins(t, y, modes, ip, fp, g):
    """Event functions ``g`` of every mode (positive while the mode holds; an event is a
    change to negative): backlash in contact ``g+`` (or ``g-``, :func:`_lash_gaps`), in the gap
    ``-max(g+, g-)``; friction stuck ``T_s - |k_f e + d_f dz/dt|`` (static capacity ``T_s`` =
    ratio times the kinetic one), slipping ``s dz/dt``. (Evaluated after every step: the laws
    are written out, see :func:`spring_torque`.)"""
    nl = ip[IP_N_LASH]
    m = ip[IP_M]
    o_kind = ip[IP_KIND]
    o_ref = ip[IP_REF]
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    for k in range(m):
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            continue
        rate = 0.0
        for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
            rate += fp[o_val + p] * y[m + ip[p_idx + p]]
        e = ip[o_ref + k]
        if kind == LAW_LASH:
            b = fp[ip[IP_LASH_HALF] + e]
            r = fp[ip[IP_DAMPING] + k] / fp[ip[IP_STIFFNESS] + k] * rate
            gp = y[k] - b
            gm = -y[k] - b
            gp = min(gp, gp + r)
            gm = min(gm, gm - r)
            md = modes[e]
            g[e] = gp if md > 0 else (gm if md < 0 else -max(gp, gm))
            continue
        j = e if kind == LAW_CLUTCH else ip[ip[IP_CH_FRIC] + e]
        if j < 0:
            continue
        md = modes[nl + j]
        if md == 0:
            tau = (fp[ip[IP_FR_K] + j] * y[m + ip[IP_N] + 1 + ip[IP_NU] + j]
                   + fp[ip[IP_FR_D] + j] * rate)
            g[nl + j] = fp[ip[IP_FR_RATIO] + j] * capacity(j, t, y, ip, fp) - abs(tau)
        else:
            g[nl + j] = md * rate


@njit(cache=True)
def start_modes(t, y, ip, fp, modes):
    """The modes of state ``y`` at ``t``: backlash in contact where ``g+`` or ``g-`` is positive;
    friction stuck where the stuck torque is within the static capacity, else slipping in the
    direction of the torque (of the twist rate for an open element)."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    for k in range(m):
        if ip[ip[IP_KIND] + k] != LAW_LASH:
            continue
        e = ip[ip[IP_REF] + k]
        gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp), ip, fp)
        modes[e] = 1 if gp > 0.0 else (-1 if gm > 0.0 else 0)
    for j in range(nf):
        k = ip[ip[IP_FR_SPRING] + j]
        rate = twist_rate(k, y, ip, fp)
        modes[nl + j] = 0
        tau = friction_torque(j, t, y, rate, modes, ip, fp)
        cap = capacity(j, t, y, ip, fp)
        if abs(tau) > fp[ip[IP_FR_RATIO] + j] * cap or cap <= 0.0:
            s = tau if cap > 0.0 else rate
            modes[nl + j] = 1 if s >= 0.0 else -1


@njit(cache=True)
def _lock_torque(k, dy, ip, fp):
    """The torque that makes the twist acceleration of spring ``k`` zero, from the
    accelerations ``dy`` without it: ``a_k / (g_k M^-1 g_k^T)`` (the constraint torque of a
    rigid lock, as the stuck state of Modelica's ``PartialFriction``)."""
    m = ip[IP_M]
    n = ip[IP_N]
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    o_minv = ip[IP_MINV]
    acc = 0.0
    gmg = 0.0
    for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
        i = ip[p_idx + p]
        acc += fp[o_val + p] * dy[m + i]
        for q in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
            gmg += fp[o_val + p] * fp[o_minv + i * n + ip[p_idx + q]] * fp[o_val + q]
    return acc / gmg


@njit(cache=True)
def apply_events(t, y, modes, g, armed, ip, fp, pending):
    """Switch every armed element whose event function ``g`` is negative at ``(t, y)``
    (``y`` just past the located root) and set the deflections of the friction springs; returns
    the number of friction elements that stick and wait for their locking torque
    (:func:`finish_locks`, marked in ``pending``).

    Backlash: gap -> the flank of positive ``g``, contact -> gap. Friction: stuck -> slipping in
    the direction of the torque, the deflection set to carry the kinetic torque,
    ``e = s T_k / k_f`` (the torque drops from the static to the kinetic capacity); slipping ->
    stuck (``e = 0`` until :func:`finish_locks`); an open element (``T_k = 0``) does not stick,
    its slip direction follows the twist rate."""
    nl = ip[IP_N_LASH]
    nf = ip[IP_N_FRIC]
    m = ip[IP_M]
    o_p = m + ip[IP_N] + 1 + ip[IP_NU]
    count = 0
    for k in range(m):
        if ip[ip[IP_KIND] + k] != LAW_LASH:
            continue
        e = ip[ip[IP_REF] + k]
        if not (armed[e] and g[e] < 0.0):
            continue
        if modes[e] != 0:
            modes[e] = 0
        else:
            gp, gm = _lash_gaps(k, e, y, twist_rate(k, y, ip, fp), ip, fp)
            modes[e] = 1 if gp >= gm else -1
    for j in range(nf):
        if not (armed[nl + j] and g[nl + j] < 0.0):
            continue
        k = ip[ip[IP_FR_SPRING] + j]
        kf = fp[ip[IP_FR_K] + j]
        cap = capacity(j, t, y, ip, fp)
        md = modes[nl + j]
        if md == 0:
            tau = friction_torque(j, t, y, twist_rate(k, y, ip, fp), modes, ip, fp)
            s = 1 if tau >= 0.0 else -1
            modes[nl + j] = s
            y[o_p + j] = s * cap / kf
        elif cap > 0.0:
            modes[nl + j] = 0
            y[o_p + j] = 0.0
            pending[nl + j] = 1
            count += 1
        else:
            modes[nl + j] = -md
            y[o_p + j] = 0.0
    return count


@njit(cache=True)
def finish_locks(t, y, dy, modes, pending, ip, fp):
    """The deflection of every pending (just stuck) friction element from the locking torque
    (:func:`_lock_torque`, ``dy`` the derivatives with those elements stuck at ``e = 0``): the
    slip stops as a rigid lock would, without ringing of the locked compliance, if that torque
    is within the static capacity; else the slip reverses."""
    nl = ip[IP_N_LASH]
    o_p = ip[IP_M] + ip[IP_N] + 1 + ip[IP_NU]
    for j in range(ip[IP_N_FRIC]):
        if pending[nl + j] == 0:
            continue
        pending[nl + j] = 0
        k = ip[ip[IP_FR_SPRING] + j]
        kf = fp[ip[IP_FR_K] + j]
        cap = capacity(j, t, y, ip, fp)
        held = _lock_torque(k, dy, ip, fp)
        lock = held + fp[ip[IP_FR_D] + j] * twist_rate(k, y, ip, fp)
        if abs(lock) <= fp[ip[IP_FR_RATIO] + j] * cap:
            y[o_p + j] = held / kf
        else:
            s = 1 if lock >= 0.0 else -1
            modes[nl + j] = s
            y[o_p + j] = s * cap / kf


@njit(cache=True)
def _interpolate(method, theta, h, y, y_new, kk, out):
    """Dense output at ``t + theta h``: DOPRI5's quartic (``method`` 0, stages ``kk[0..6]``) or
    the cubic Hermite of RK4(3) (``method`` 1, ``kk[0]`` = f at the start, ``kk[1]`` at the
    end)."""
    ny = y.shape[0]
    if method == 0:
        th2 = theta * theta
        th3 = th2 * theta
        th4 = th3 * theta
        for i in range(ny):
            acc = 0.0
            for j in range(7):
                acc += kk[j, i] * (_P[j, 0] * theta + _P[j, 1] * th2 + _P[j, 2] * th3
                                   + _P[j, 3] * th4)
            out[i] = y[i] + h * acc
    else:
        s2 = theta * theta
        s3 = s2 * theta
        h00 = 2.0 * s3 - 3.0 * s2 + 1.0
        h10 = s3 - 2.0 * s2 + theta
        h01 = -2.0 * s3 + 3.0 * s2
        h11 = s3 - s2
        for i in range(ny):
            out[i] = h00 * y[i] + h10 * h * kk[0, i] + h01 * y_new[i] + h11 * h * kk[1, i]


@njit(cache=True)
def locate_event(method, t, h, y, y_new, kk, modes, g0, g1, armed, ip, fp, y_ev, g_ev):
    """After an accepted step ``[t, t + h]``: the event functions at its end (into ``g1``) and,
    if an armed one (``g0 >= 0`` at the start) turned negative, the earliest root on the dense
    output, by the Illinois variant of regula falsi (Dahlquist & Bjorck, *Numerical Methods*,
    §6.2.2) to ``1e-12 max(1, |t|)`` in time.

    Returns -1 without an event, else ``theta`` in ``(0, 1]`` of the end of the final bracket
    on the far side of the root (every switched function is negative there); ``y_ev`` and
    ``g_ev`` hold the state and the event functions at that point."""
    ne = g0.shape[0]
    margins(t + h, y_new, modes, ip, fp, g1)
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
            _interpolate(method, tb, h, y, y_new, kk, y_ev)
            margins(t + tb * h, y_ev, modes, ip, fp, g_ev)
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
            _interpolate(method, tc, h, y, y_new, kk, y_ev)
            margins(t + tc * h, y_ev, modes, ip, fp, g_ev)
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
    _interpolate(method, best, h, y, y_new, kk, y_ev)
    margins(t + best * h, y_ev, modes, ip, fp, g_ev)
    return best


# --------------------------------------------------------------------------------------------
# right-hand side
@njit(cache=True)
def evaluate(t, y, dy, ip, fp, tt, tv, period, work, modes):
    """Right-hand side ``dy = f(t, y)`` and the derived quantities, in the discrete ``modes``
    of the non-linear springs.

    ``work`` layout: spring torques (m), generalised forces (n), then per tire slip, force,
    dF/ds, dF/dF_z (nw each), then ``[T_eng, axle_load, total_force, dv/dt]``. The deflections
    ``e`` of the friction springs follow ``de/dt = dz/dt`` stuck, 0 slipping.
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    w_gen = m
    w_x = m + n + 4 * nw
    # spring torques and twist rates
    p_ptr = ip[IP_G_PTR]
    p_idx = ip[IP_G_IDX]
    o_val = ip[IP_G_VAL]
    o_c = ip[IP_STIFFNESS]
    o_d = ip[IP_DAMPING]
    o_kind = ip[IP_KIND]
    for k in range(m):
        rate = 0.0
        for p in range(ip[p_ptr + k], ip[p_ptr + k + 1]):
            rate += fp[o_val + p] * y[m + ip[p_idx + p]]
        dy[k] = rate
        kind = ip[o_kind + k]
        if kind == LAW_LINEAR:
            work[k] = fp[o_c + k] * y[k] + fp[o_d + k] * rate
        else:
            work[k] = spring_torque(k, kind, t, y, rate, modes, ip, fp)
    nl = ip[IP_N_LASH]
    nu = ip[IP_NU]
    for j in range(ip[IP_N_FRIC]):
        dy[m + n + 1 + nu + j] = dy[ip[ip[IP_FR_SPRING] + j]] if modes[nl + j] == 0 else 0.0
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
    work[w_x] = t_eng
    work[w_x + 1] = load
    work[w_x + 2] = total
    work[w_x + 3] = acc


@njit(cache=True)
def work_size(ip):
    """Spring torques, generalised forces, 4 per tire, 4 extras, the last axle load, the road
    load of the current state."""
    return ip[IP_M] + ip[IP_N] + 4 * ip[IP_NW] + 6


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
    ``extra (N, 4)`` (``[T_eng, axle_load, total_force, dv/dt]``).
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
    extras = np.empty((nt, 4))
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
def _error_norm(err, y0, y1, rtol, atol):
    s = 0.0
    ny = err.shape[0]
    for i in range(ny):
        sc = atol[i] + rtol * max(abs(y0[i]), abs(y1[i]))
        r = err[i] / sc
        s += r * r
    return math.sqrt(s / ny)


@njit(cache=True)
def integrate(y0, t0, t_end, t_out, rtol, atol, h_init, h_max, max_steps, bound, ip, fp, tt,
              tv, period, modes0):
    """Integrate from ``t0`` to ``t_end`` with DOPRI5; dense output at ``t_out`` (ascending,
    inside ``[t0, t_end]``), starting in the element modes ``modes0`` (:func:`start_modes`).

    Events (non-linear springs, :func:`margins`): after an accepted step whose end turned an
    event function negative, the root is located on the dense output (:func:`locate_event`),
    the step truncated there, the modes switched (:func:`apply_events`), and the integration
    restarts with the step size of the truncated step (no collapse of the step). More than
    :data:`ZENO_EVENTS` events in a row, each advancing less than ``1e-12 max(1, |t|)``, stop
    the run with :data:`STATUS_ZENO`.

    Parameters
    ----------
    bound
        Per-component limit of ``|y|``; exceeding it (or a non-finite value) stops the run.

    Returns
    -------
    y_out (len(t_out), ny), y_end, status, t_stop, i_bad, h_last, n_steps, n_rejected, n_rhs,
    modes_out (len(t_out), n_modes), modes_end, n_events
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
    pending = np.zeros(ne, dtype=np.int64)
    y_ev = np.empty(ny)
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
    if ne > 0:
        margins(t, y, modes, ip, fp, g0)
        for e in range(ne):
            armed[e] = g0[e] >= 0.0
    evaluate(t, y, k[0], ip, fp, tt, tv, period, work, modes)
    n_rhs += 1
    for i in range(ny):
        if not math.isfinite(k[0, i]):
            return (y_out, y, STATUS_NONFINITE, t, i, 0.0, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev)
    # initial step (Hairer's HINIT, simplified)
    h = h_init
    if h <= 0.0:
        d0 = 0.0
        d1 = 0.0
        for i in range(ny):
            sc = atol[i] + rtol * abs(y[i])
            d0 += (y[i] / sc) ** 2
            d1 += (k[0, i] / sc) ** 2
        d0 = math.sqrt(d0 / ny)
        d1 = math.sqrt(d1 / ny)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, h_max, 1e-3)
    h_min = 1e-14 * max(1.0, abs(t_end))
    err_old = 1e-4
    rejected = False
    knot = next_knot(t, tt, period)
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            return (y_out, y, STATUS_MAX_STEPS, t, -1, h, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev)
        if h > h_max:
            h = h_max
        t_stop = min(t_end, knot)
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
        en = _error_norm(err, y, y_new, rtol, atol)
        if not math.isfinite(en):
            n_rej += 1
            h *= 0.1
            rejected = True
            if h < h_min:
                bad = _first_nonfinite(y_new)
                return (y_out, y, STATUS_NONFINITE, t, bad, h, n_steps, n_rej, n_rhs,
                        modes_out, modes, n_ev)
            continue
        if en <= 1.0:
            theta_ev = -1.0
            if ne > 0:
                theta_ev = locate_event(0, t, h, y, y_new, k, modes, g0, g1, armed, ip, fp, y_ev,
                                       g_ev)
            t_acc = t_new if theta_ev < 0.0 else t + theta_ev * h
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
                n_lock = apply_events(t_acc, y_ev, modes, g_ev, armed, ip, fp, pending)
                for i in range(ny):
                    y[i] = y_ev[i]
                t = t_acc
                n_steps += 1
                if n_zeno > ZENO_EVENTS:
                    return (y_out, y, STATUS_ZENO, t, -1, h, n_steps, n_rej, n_rhs, modes_out,
                            modes, n_ev)
                for rep in range(2):  # again once the locking torques are set
                    evaluate(t, y, k[0], ip, fp, tt, tv, period, work, modes)
                    n_rhs += 1
                    if n_lock == 0 or rep == 1:
                        break
                    finish_locks(t, y, k[0], modes, pending, ip, fp)
                margins(t, y, modes, ip, fp, g0)
                for e in range(ne):
                    armed[e] = g0[e] >= 0.0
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
            for i in range(ny):
                if not math.isfinite(y[i]):
                    return (y_out, y, STATUS_NONFINITE, t, i, h, n_steps, n_rej, n_rhs,
                            modes_out, modes, n_ev)
                if abs(y[i]) > bound[i]:
                    return (y_out, y, STATUS_BOUND, t, i, h, n_steps, n_rej, n_rhs, modes_out,
                            modes, n_ev)
            for e in range(ne):
                armed[e] = g0[e] >= 0.0
            if hit:
                knot = next_knot(t, tt, period)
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
                return (y_out, y, STATUS_STEP_TOO_SMALL, t, -1, h, n_steps, n_rej, n_rhs,
                        modes_out, modes, n_ev)
    return y_out, y, STATUS_OK, t, -1, h, n_steps, n_rej, n_rhs, modes_out, modes, n_ev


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
    pending = np.zeros(ne, dtype=np.int64)
    y_ev = np.empty(ny)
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
    if ne > 0:
        margins(t, y, modes, ip, fp, g0)
        for e in range(ne):
            armed[e] = g0[e] >= 0.0
    evaluate(t, y, k1, ip, fp, tt, tv, period, work, modes)
    n_rhs += 1
    for i in range(ny):
        if not math.isfinite(k1[i]):
            return (y_out, y, STATUS_NONFINITE, t, i, 0.0, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev)
    h = h_init
    if h <= 0.0:
        d0 = 0.0
        d1 = 0.0
        for i in range(ny):
            sc = atol[i] + rtol * abs(y[i])
            d0 += (y[i] / sc) ** 2
            d1 += (k1[i] / sc) ** 2
        d0 = math.sqrt(d0 / ny)
        d1 = math.sqrt(d1 / ny)
        h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h = min(h, h_max, 1e-3)
    h_min = 1e-14 * max(1.0, abs(t_end))
    rejected = False
    knot = next_knot(t, tt, period)
    while t < t_end:
        if n_steps + n_rej >= max_steps:
            return (y_out, y, STATUS_MAX_STEPS, t, -1, h, n_steps, n_rej, n_rhs, modes_out,
                    modes, n_ev)
        if h > h_max:
            h = h_max
        t_stop = min(t_end, knot)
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
        en = math.sqrt(en / ny)
        if not math.isfinite(en):
            n_rej += 1
            h *= 0.1
            rejected = True
            if h < h_min:
                bad = _first_nonfinite(y_new)
                return (y_out, y, STATUS_NONFINITE, t, bad, h, n_steps, n_rej, n_rhs,
                        modes_out, modes, n_ev)
            continue
        if en <= 1.0:
            theta_ev = -1.0
            if ne > 0:
                for i in range(ny):
                    kk[0, i] = k1[i]
                    kk[1, i] = k5[i]
                theta_ev = locate_event(1, t, h, y, y_new, kk, modes, g0, g1, armed, ip, fp,
                                       y_ev, g_ev)
            t_acc = t_new if theta_ev < 0.0 else t + theta_ev * h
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
                n_lock = apply_events(t_acc, y_ev, modes, g_ev, armed, ip, fp, pending)
                for i in range(ny):
                    y[i] = y_ev[i]
                t = t_acc
                n_steps += 1
                if n_zeno > ZENO_EVENTS:
                    return (y_out, y, STATUS_ZENO, t, -1, h, n_steps, n_rej, n_rhs, modes_out,
                            modes, n_ev)
                for rep in range(2):  # again once the locking torques are set
                    evaluate(t, y, k1, ip, fp, tt, tv, period, work, modes)
                    n_rhs += 1
                    if n_lock == 0 or rep == 1:
                        break
                    finish_locks(t, y, k1, modes, pending, ip, fp)
                margins(t, y, modes, ip, fp, g0)
                for e in range(ne):
                    armed[e] = g0[e] >= 0.0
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
                    return (y_out, y, STATUS_NONFINITE, t, i, h, n_steps, n_rej, n_rhs,
                            modes_out, modes, n_ev)
                if abs(y[i]) > bound[i]:
                    return (y_out, y, STATUS_BOUND, t, i, h, n_steps, n_rej, n_rhs, modes_out,
                            modes, n_ev)
            for e in range(ne):
                armed[e] = g0[e] >= 0.0
            if hit:
                knot = next_knot(t, tt, period)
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
                return (y_out, y, STATUS_STEP_TOO_SMALL, t, -1, h, n_steps, n_rej, n_rhs,
                        modes_out, modes, n_ev)
    return y_out, y, STATUS_OK, t, -1, h, n_steps, n_rej, n_rhs, modes_out, modes, n_ev
