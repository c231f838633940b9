"""Numba kernels of the engine model: the records, the layout constants and the engine loop.

Every function of the kernels is a top-level ``@njit(cache=True)`` function of arrays and scalars
(no closures, no functions as arguments: both defeat numba's on-disk cache). They are split by
subsystem, one module each. numba's own cache of a function does not notice changes of kernels
it calls from other files (numba docs, "Cache invalidation"), which once kept them all in this
file; drivetrain's cache (:mod:`drivetrain._numba_cache`) keys every compiled kernel by the hash
of *every* ``*_kernels*.py`` file of the package, so an edit of any of them recompiles all, and
the split is safe:

* :mod:`._kernels_base`: the :func:`njit` options (:data:`FASTMATH`, ``error_model="numpy"``),
  the check of the frozen constants (``_STAMP``) and the shared table lookups (:func:`bracket`,
  :func:`table_interp`, :func:`wrap720`);
* :mod:`._kernels_gas`: gas properties (``R``, ``cp``, ``h``, ``s0``, temperature from energy);
* :mod:`._kernels_orifice`: orifice flow and the pipe-end / volume face flow;
* :mod:`._kernels_pipes`: the finite-volume pipes (MUSCL-Hancock with HLLC, friction, heat);
* :mod:`._kernels_cylinder`: the cylinder sub-models (crank kinematics, valve lift and flow
  area, Wiebe burn, Woschni coefficient);
* :mod:`._kernels_turbo`: turbocharger maps and the implicit compressor flow;
* :mod:`._kernels_profiles`: the manoeuvre profiles and the crank-angle crossing test;
* this module: the records, the layout constants and the engine system (the per-subsystem
  steps of one engine step and :func:`run_engine`). Every kernel of the modules above is
  importable from here too (``_kernels.gas_cp_h``, ...), as before the split.

Each kernel has a plain numpy (or scalar Python) reference of the same physics in the readable
modules beside it -- ``gas.py``, ``orifice.py``, ``pipes.py``, ``valves.py``, ``combustion.py``,
``heat_transfer.py``, ``crank_drive.py``, ``turbocharger.py``, ``reference.py`` -- and the tests
compare the two.

The engine loop :func:`run_engine` is a short driver over per-subsystem kernels: cylinder
(:func:`cylinders_step`, :func:`cylinder_heun`), valves and ports (:func:`valve_lifts`,
:func:`port_cda`), pipes (:func:`all_pipes_advance`), plenums and junctions
(:func:`gas_properties`, :func:`volumes_update`, :func:`pipe_end_links`), turbocharger and
wastegate (:func:`compressor_step`, :func:`turbine_power`, :func:`turbo_shaft_step`,
:func:`controllers_step`), intercooler (:func:`intercooler_step`) and crank drive
(:func:`crank_start`, :func:`crank_torque`). Parameters and state arrive as the named tuples
:class:`Gas`, :class:`Network`, :class:`Cylinder`, :class:`Air`, :class:`Turbo`, :class:`Tables`,
:class:`Run`, :class:`State`, :class:`Record` and :class:`Work`, built in ``assembly.py`` only.

Two numba costs shape the code. (1) Every array handed to a function, or read out of a tuple, takes
a reference count (a call of ``NRT_incref``/``decref`` with an atomic add) per call or access. The
parameter records ``Cylinder``, ``Air`` and ``Turbo`` hold floats only (free to pass);
:func:`run_engine` takes the arrays out of the other records once, hands them on by name, and is
compiled without numba's reference counting (``_nrt=False``: it allocates nothing, the caller owns
every array for the duration of the call), which makes the split into inlined subsystem kernels
free at run time (measured: the split with reference counting ran 24 % slower than the old
monolithic loop, without it 9 % faster). (2) Inlining at numba IR level (``inline="always"``, as
for the small helpers in the step) costs compile time per inlined *copy*, and nested call sites
multiply: the map lookups have one call site per level (the old compressor flow inlined 36 copies
of the map functions, now 5). Physical constants come from :mod:`.constants` (shared with the numpy
references).

Array conventions
-----------------
gas : (2, 2, 12)
    Packed mixture coefficients [component (air, burned), range (T < t_mid, T >= t_mid), k]:
    k = 0..4 cp coefficients, 5..9 enthalpy coefficients ``c_k/(k+1)``, 10 the enthalpy constant,
    11 the entropy constant (see :mod:`.gas`).
rgas : (2,)
    Gas constants of air and burned gas.
U : (n_cells, 4)
    Conserved pipe variables per unit volume: ``rho, rho u, rho E, rho Y`` (``E = e + u^2/2`` with
    the sensible internal energy ``e``, ``Y`` the burned mass fraction).
W : (n_cells, 13)
    Cell primitives ``rho, u, p, Y, T, gamma, c, h`` (``h`` sensible enthalpy), the component
    energies and heats ``e_air, e_burned, cv_air, cv_burned`` at ``T`` and the mixture ``cp``.
"""

from __future__ import annotations

import math
from collections import namedtuple

from drivetrain._numba_cache import install as _install_cache
from drivetrain.engine._kernels_base import (  # noqa: F401  (re-exported)
    FASTMATH,
    bracket,
    njit,
    table_interp,
    wrap720,
)
from drivetrain.engine._kernels_cylinder import (  # noqa: F401  (re-exported)
    crank_kinematics,
    valve_cda,
    valve_lift,
    wiebe_fraction,
    woschni_h,
)
from drivetrain.engine._kernels_gas import (  # noqa: F401  (re-exported)
    gas_cp_h,
    gas_r,
    gas_s0,
    gas_temperature_from_e,
    gas_temperature_from_h,
    gas_temperature_newton_step,
)
from drivetrain.engine._kernels_orifice import (  # noqa: F401  (re-exported)
    face_flow,
    face_flow_bound,
    orifice_constants,
    orifice_flow,
    orifice_flow_c,
)
from drivetrain.engine._kernels_pipes import (  # noqa: F401  (re-exported)
    all_pipes_advance,
    all_pipes_primitives,
    face_energy_sound,
    fanning_friction,
    gas_components,
    hllc_flux,
    init_cell_caloric,
    limited_slope,
    pipe_face_states,
    pipe_interior_fluxes,
    pipe_update,
    primitives_from_conserved,
    run_single_pipe,
    sutherland_viscosity,
    transmissive_flux,
    wall_flux,
)
from drivetrain.engine._kernels_profiles import (  # noqa: F401  (re-exported)
    crossed,
    profile_slope,
    profile_value,
)
from drivetrain.engine._kernels_turbo import (  # noqa: F401  (re-exported)
    compressor_flow,
    compressor_line,
    compressor_lookup,
    compressor_scaled_line,
    isentropic_enthalpy_rise,
    turbine_line,
    turbine_lookup,
    turbine_parabola,
)
from drivetrain.engine.constants import (
    T_GAS_MAX,
    WOSCHNI_C1_GAS_EXCHANGE,
    WOSCHNI_C1_HIGH_PRESSURE,
    WOSCHNI_C2_COMBUSTION,
)

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit

# ------------------------------------------------------------------------------------------------
# the engine system (reference: reference.py; the records below are built in assembly.py only)
# ------------------------------------------------------------------------------------------------

Gas = namedtuple("Gas", ["coef", "r", "tmid"])
"""Gas model: packed mixture coefficients ``(2, 2, 12)``, gas constants ``(2,)``, ``T_mid``."""

Network = namedtuple("Network", ["pipe_int", "pipe_real", "vol_real", "link_int", "link_real"])
"""Pipes, volumes and pipe-end links (columns: see :mod:`.assembly`)."""

Cylinder = namedtuple("Cylinder", [
    "bore", "stroke", "rod", "clearance", "piston_area", "oscillating_mass", "crankcase_pressure",
    "iv_count", "iv_diameter", "iv_lift", "iv_opens", "iv_closes", "iv_exponent",
    "ev_count", "ev_diameter", "ev_lift", "ev_opens", "ev_closes", "ev_exponent",
    "soc", "duration", "wiebe_a", "wiebe_m", "retard", "retard_pressure", "lam", "lhv", "afr",
    "head_factor", "piston_factor", "t_head", "t_piston", "t_liner", "polytropic", "heat_mult",
    "fr_c0", "fr_cp", "fr_cs", "fr_css"])
"""Cylinder, valves, combustion, wall heat, friction and crank drive (floats, SI units; angles
in deg of the 720 deg cycle with firing TDC at 0)."""

Air = namedtuple("Air", [
    "p_amb", "t_amb", "filter_loss", "filter_flow", "ic_effectiveness", "ic_coolant",
    "ic_area", "thr_diameter", "thr_closed", "thr_leak", "thr_tau"])
"""Ambient, air filter, intercooler and throttle (floats)."""

Turbo = namedtuple("Turbo", [
    "inertia", "friction_power", "ref_speed", "min_speed", "wg_area", "kp", "ki", "ff", "tau",
    "pedal_start", "n_paths"])
"""Turbocharger shaft and wastegate controller (floats; ``n_paths`` int)."""

Tables = namedtuple("Tables", [
    "offset", "iv_table", "ev_table", "thr_opening", "thr_cd", "pedal_points", "pedal_opening",
    "boost_speed", "boost_target", "c_speeds", "c_pr", "c_m", "c_eta", "c_counts", "c_refs",
    "t_speeds", "t_er", "t_area", "t_bsr", "t_eta", "t_counts", "t_refs"])
"""Arrays of the engine: firing offsets [rad], valve Cd tables (rows L/d, Cd forward,
reverse), throttle Cd and pedal map, boost target, compressor and turbine maps."""

Run = namedtuple("Run", ["t_end", "t_record", "cfl", "dth_max", "dth_out", "limiter",
                         "settle", "max_steps", "speed_t", "speed", "pedal_t", "pedal"])
"""Run control and the manoeuvre (engine speed [rad/s] and pedal against time)."""

State = namedtuple("State", ["U", "W", "vol_state", "vol_t", "cyl_state", "cyl_aux",
                             "tc_state", "clock"])
"""Mutable state arrays (see :class:`.assembly.EngineState`), advanced in place."""

Record = namedtuple("Record", ["out", "out_cyl", "out_path", "cycles", "cycle_count", "acc",
                               "status", "fail"])
"""Output buffers, energy accounts, status ``[code, index, steps, -]`` and failure values."""

Work = namedtuple("Work", [
    "F", "WL", "WR", "link_q", "pipe_smax", "vol_acc", "vol_prop", "cyl_acc", "cyl_prop",
    "cyl_mdot", "cyl_kin", "cyl_lift", "cyl_phi", "cyl_qw", "path_val", "scroll", "cur", "prev",
    "cur_c", "prev_c", "cur_p", "prev_p"])
"""Scratch arrays of one run (sizes: see :func:`.assembly.kernel_inputs`); ``vol_prop`` and
``cyl_prop`` hold ``p, gamma, R, Y, h`` (and ``V`` for cylinders) in the columns ``G_*``."""

T_TOL_STEP = 5.0
"""Newton tolerance [K] of the cell temperatures in engine steps (see primitives_from_conserved)."""

# gas properties of volumes and cylinders at the start of a step (vol_prop, cyl_prop columns)
G_P, G_GAMMA, G_R, G_Y, G_H, G_V = 0, 1, 2, 3, 4, 5

# link kinds (link_int columns: pipe, side 0 left / 1 right, kind, target, path)
LINK_WALL = 0
LINK_JUNCTION = 1
LINK_TAIL = 2
LINK_THROTTLE = 3
LINK_INTAKE = 4
LINK_EXHAUST = 5
LINK_TURBINE = 6

# turbocharger and actuator state
TS_OMEGA, TS_WG, TS_INT, TS_THR, TS_MCOMP, TS_ER0 = 0, 1, 2, 3, 4, 5

# cylinder auxiliary state
A_T, A_MF, A_PIVC, A_VIVC, A_TIVC, A_PMAX, A_PMAX_LAST, A_WORK, A_QW, A_AIR, A_SOC, A_XB = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11)
A_RESID, A_FUEL_BURNED = 12, 13
N_AUX = 14

# outputs
(OUT_T, OUT_THETA, OUT_OMEGA, OUT_TORQUE, OUT_TGAS, OUT_TINERTIA, OUT_TFRIC, OUT_PEDAL,
 OUT_THROTTLE, OUT_WASTEGATE, OUT_BOOST_TARGET, OUT_P_PLENUM, OUT_T_PLENUM, OUT_P_CHARGE,
 OUT_T_CHARGE, OUT_P_COMP, OUT_T_COMP, OUT_P_TURB_OUT, OUT_T_TURB_OUT, OUT_TURBO_SPEED,
 OUT_M_COMP, OUT_M_THROTTLE, OUT_M_TURBINE, OUT_M_WASTEGATE, OUT_M_TAIL, OUT_P_TURBINE,
 OUT_P_COMPRESSOR, OUT_PR_COMP, OUT_ETA_COMP, OUT_ETA_TURB) = range(30)
N_OUT = 30
(OC_P, OC_T, OC_V, OC_XB, OC_BURNED, OC_MASS, OC_M_IN, OC_M_EX, OC_TGAS, OC_LIFT_IV,
 OC_LIFT_EV, OC_QWALL) = range(12)
N_OC = 12
OP_P_COLL, OP_T_COLL, OP_P_TURB_IN, OP_ER, OP_M_TURB = range(5)
N_OP = 5
CY_T, CY_WORK, CY_FUEL, CY_AIR, CY_PMAX, CY_QWALL, CY_RESIDUAL = range(7)
N_CY = 7

# energy and mass accounts (accumulated while t >= t_record)
(ACC_FUEL, ACC_WIND, ACC_QCYL, ACC_QPIPE, ACC_QIC, ACC_HIN, ACC_HOUT, ACC_WTURB, ACC_WCOMP,
 ACC_WTCF, ACC_EFLOOR, ACC_E0, ACC_E1, ACC_MFUEL, ACC_MIN, ACC_MOUT, ACC_M0, ACC_M1,
 ACC_WFRIC, ACC_WBRAKE, ACC_TIME, ACC_STARTED) = range(22)
N_ACC = 22

# volume indices fixed by the layout
V_COMP_OUT, V_IC_OUT, V_PLENUM = 0, 1, 2

# status codes
ST_DONE, ST_MAX_STEPS, ST_PIPE, ST_VOLUME, ST_CYLINDER, ST_TURBO, ST_OUTPUT = 0, 1, 2, 3, 4, 5, 6


# -- cylinder ------------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def woschni_constants(valve_open, psi, evo_after_soc):
    """Woschni ``(C1, C2)`` of a cylinder (heat_transfer.py): gas exchange while a valve is open,
    else the high-pressure ``C1`` with the combustion term ``C2`` from the start of combustion
    (``psi`` deg after it, in ``[0, 720)``) until exhaust valve opening (``evo_after_soc`` deg
    after it). The engine and the closed-cylinder harness both use this switch."""
    if valve_open:
        return WOSCHNI_C1_GAS_EXCHANGE, 0.0
    return WOSCHNI_C1_HIGH_PRESSURE, (WOSCHNI_C2_COMBUSTION if psi < evo_after_soc else 0.0)


@njit(cache=True, inline="always")
def cylinder_heat_coefficient(p, t, mean_speed, c1, c2, p_ivc, v_ivc, t_ivc, volume, cyl):
    """Woschni coefficient [W/(m^2 K)] of one cylinder, motored pressure from the IVC state."""
    vd = cyl.piston_area * cyl.stroke
    if c2 > 0.0:
        p_mot = p_ivc * math.exp(cyl.polytropic * math.log(v_ivc / volume))
    else:
        p_mot = p
    return cyl.heat_mult * woschni_h(cyl.bore, p, t, mean_speed, c1, c2, vd, t_ivc, p_ivc, v_ivc,
                                     p_mot)


@njit(cache=True, inline="always")
def cylinder_wall_heat(h, t, s, cyl):
    """Wall heat flow [W] out of the gas: ``h sum_k A_k (T - T_k)`` (head, piston, liner)."""
    ap = cyl.piston_area
    a_liner = math.pi * cyl.bore * (s + cyl.clearance / ap)
    return h * (cyl.head_factor * ap * (t - cyl.t_head) + cyl.piston_factor * ap
                * (t - cyl.t_piston) + a_liner * (t - cyl.t_liner))


@njit(cache=True, inline="always")
def cylinder_heun(m1, b1, u0, t0, p0, v0, dv0, s0, v1, dv1, s1, dt, sources, hw, cyl, gcoef,
                  rgas, tmid):
    """Heun's method for the internal energy of one cylinder over one step (paper eq. (1)).

    ``dU/dt = dQ/dt + dE/dt + dW/dt``: the enthalpy flows of the valves and the Wiebe heat release
    enter as ``sources`` [J] (already integrated over the step; the mass is then ``m1`` with
    burned fraction ``b1``), the volume work ``-p dV`` and the Woschni wall heat (coefficient
    ``hw`` frozen over the step) by the trapezoid of the start state and the predicted end state
    (one Newton step for the predictor temperature). Returns ``(U1, T1, T*, p*, work, wall heat)``
    with the work and wall heat of the step [J] consistent with the update, so that the energy
    accounts close to round-off.
    """
    qw0 = cylinder_wall_heat(hw, t0, s0, cyl)
    rate0 = -p0 * dv0 - qw0
    u_star = u0 + sources + dt * rate0
    t_star = gas_temperature_newton_step(u_star / m1, b1, t0, gcoef, rgas, tmid)
    p1 = m1 * gas_r(b1, rgas) * t_star / v1
    qw1 = cylinder_wall_heat(hw, t_star, s1, cyl)
    u1 = u0 + sources + 0.5 * dt * (rate0 - p1 * dv1 - qw1)
    t1 = gas_temperature_from_e(u1 / m1, b1, t_star, gcoef, rgas, tmid)
    return u1, t1, t_star, p1, 0.5 * dt * (p0 * dv0 + p1 * dv1), 0.5 * dt * (qw0 + qw1)


@njit(cache=True)
def run_closed_cylinder(m, b0, t0, theta0, theta1, omega, steps, cyl, gas, soc, fuel_mass,
                        heat_transfer, p_ref, v_ref, t_ref, out):
    """A cylinder with closed valves from crank angle ``theta0`` to ``theta1`` [rad after firing
    TDC] at constant speed, with the engine's Heun step, Wiebe heat release (start ``soc`` [deg
    after firing TDC], fuel ``fuel_mass``) and, if ``heat_transfer``, Woschni with the engine's
    switch :func:`woschni_constants` (reference state ``p_ref, v_ref, t_ref``). Validation
    harness of :func:`cylinder_heun`.

    Writes ``theta, V, p, T, U`` per step into ``out`` (steps + 1 rows) and returns
    ``(work, heat release, wall heat)`` [J].
    """
    gcoef = gas.coef
    rgas = gas.r
    tmid = gas.tmid
    r_crank = 0.5 * cyl.stroke
    ap = cyl.piston_area
    lam_c = cyl.lam if cyl.lam < 1.0 else 1.0
    dtheta = (theta1 - theta0) / steps
    dt = dtheta / omega
    deg = 180.0 / math.pi
    evo_after_soc = wrap720(cyl.ev_opens - soc)
    s0, ds0, _ = crank_kinematics(theta0, r_crank, cyl.rod)
    v0 = cyl.clearance + ap * s0
    r0 = gas_r(b0, rgas)
    cp, h = gas_cp_h(t0, b0, gcoef, tmid)
    u = m * (h - r0 * t0)
    t = t0
    b = b0
    mb = m * b0
    work = 0.0
    q_total = 0.0
    qw_total = 0.0
    theta = theta0
    out[0, 0] = theta
    out[0, 1] = v0
    out[0, 2] = m * r0 * t / v0
    out[0, 3] = t
    out[0, 4] = u
    mean_speed = cyl.stroke * omega / math.pi
    for i in range(steps):
        th1 = theta + dtheta
        s1, ds1, _ = crank_kinematics(th1, r_crank, cyl.rod)
        v1 = cyl.clearance + ap * s1
        dv0 = ap * ds0 * omega
        dv1 = ap * ds1 * omega
        p0 = m * gas_r(b, rgas) * t / v0
        x_old = wiebe_fraction(theta * deg - soc, cyl.duration, cyl.wiebe_a, cyl.wiebe_m)
        x_new = wiebe_fraction(th1 * deg - soc, cyl.duration, cyl.wiebe_a, cyl.wiebe_m)
        dmf = fuel_mass * (x_new - x_old)
        q_comb = lam_c * cyl.lhv * dmf
        m_new = m + dmf
        mb = mb + (1.0 + lam_c * cyl.afr) * dmf
        b1 = min(max(mb / m_new, 0.0), 1.0)
        hw = 0.0
        if heat_transfer:
            c1, c2 = woschni_constants(False, wrap720(theta * deg - soc), evo_after_soc)
            hw = cylinder_heat_coefficient(p0, t, mean_speed, c1, c2, p_ref, v_ref, t_ref, v0,
                                           cyl)
        u, t, _, _, w, qw = cylinder_heun(m_new, b1, u, t, p0, v0, dv0, s0, v1, dv1, s1, dt,
                                          q_comb, hw, cyl, gcoef, rgas, tmid)
        m = m_new
        b = b1
        work += w
        q_total += q_comb
        qw_total += qw
        theta = th1
        s0 = s1
        ds0 = ds1
        v0 = v1
        out[i + 1, 0] = theta
        out[i + 1, 1] = v1
        out[i + 1, 2] = m * gas_r(b, rgas) * t / v1
        out[i + 1, 3] = t
        out[i + 1, 4] = u
    return work, q_total, qw_total


@njit(cache=True, inline="always")
def gas_properties(states, temps, t_col, volumes, v_col, prop, acc, gcoef, rgas, tmid):
    """``p, gamma, R, Y, h`` of 0D gas masses at the start of a step into ``prop``, with the
    temperatures ``temps[:, t_col]`` and volumes ``volumes[:, v_col]`` (columns, not slices:
    a slice is a new array with its reference count); clears the flow accumulators ``acc``."""
    for v in range(states.shape[0]):
        m = states[v, 0]
        b = min(max(states[v, 1] / m, 0.0), 1.0)
        r = gas_r(b, rgas)
        t = temps[v, t_col]
        cp, h = gas_cp_h(t, b, gcoef, tmid)
        prop[v, G_Y] = b
        prop[v, G_R] = r
        prop[v, G_GAMMA] = cp / (cp - r)
        prop[v, G_H] = h
        prop[v, G_P] = m * r * t / volumes[v, v_col]
        acc[v, 0] = 0.0
        acc[v, 1] = 0.0
        acc[v, 2] = 0.0


@njit(cache=True, inline="always")
def cylinder_volumes(kin, prop, cyl):
    """Cylinder volumes ``V_c + A_p s`` into ``prop[:, G_V]``."""
    for k in range(kin.shape[0]):
        prop[k, G_V] = cyl.clearance + cyl.piston_area * kin[k, 0]


@njit(cache=True, inline="always")
def cylinder_cycle_end(k, m1, mb1, b1, p_new, v1, t1, t_new, recording, cyl, aux, cycles,
                       cycle_count):
    """Intake valve closing of cylinder ``k``: record the finished cycle, set the trapped air,
    fuel, IVC state and start of combustion of the next one."""
    j = cycle_count[k]
    if recording and j < cycles.shape[0]:
        cycles[j, k, CY_T] = t_new
        cycles[j, k, CY_WORK] = aux[k, A_WORK]
        cycles[j, k, CY_FUEL] = aux[k, A_FUEL_BURNED]
        cycles[j, k, CY_AIR] = aux[k, A_AIR]
        cycles[j, k, CY_PMAX] = aux[k, A_PMAX]
        cycles[j, k, CY_QWALL] = aux[k, A_QW]
        cycles[j, k, CY_RESIDUAL] = aux[k, A_RESID]
        cycle_count[k] = j + 1
    air = m1 - mb1
    if air < 0.0:
        air = 0.0
    aux[k, A_AIR] = air
    aux[k, A_RESID] = b1
    aux[k, A_MF] = air / (cyl.lam * cyl.afr)
    aux[k, A_PIVC] = p_new
    aux[k, A_VIVC] = v1
    aux[k, A_TIVC] = t1
    retard = cyl.retard * (p_new - cyl.retard_pressure)
    aux[k, A_SOC] = cyl.soc + (retard if retard > 0.0 else 0.0)
    aux[k, A_PMAX_LAST] = aux[k, A_PMAX]
    aux[k, A_PMAX] = 0.0
    aux[k, A_WORK] = 0.0
    aux[k, A_QW] = 0.0
    aux[k, A_FUEL_BURNED] = 0.0
    aux[k, A_XB] = 0.0


@njit(cache=True, inline="always")
def cylinders_step(theta_new, omega, omega_new, dt, dphi, t_new, recording, cyl, offset,
                   cyl_state, aux, prop, cyl_acc, kin, lift, phi, qwall, cycles, cycle_count, acc,
                   gcoef, rgas, tmid):
    """Advance every cylinder over one step: Wiebe heat release, Woschni wall heat and Heun's
    method (:func:`cylinder_heun`) with the valve flows of the step as sources; valve lifts at
    the new angle; the cycle end at intake valve closing. Returns ``(-1, 0)`` or the failing
    cylinder and its mass or temperature out of range."""
    ap = cyl.piston_area
    lam_c = cyl.lam if cyl.lam < 1.0 else 1.0
    mean_speed = cyl.stroke * omega / math.pi
    for k in range(cyl_state.shape[0]):
        th1 = theta_new - offset[k]
        phi_old = phi[k]
        s0 = kin[k, 0]
        ds0 = kin[k, 1]
        s1, ds1, d2s1 = crank_kinematics(th1, 0.5 * cyl.stroke, cyl.rod)
        v0 = prop[k, G_V]
        v1 = cyl.clearance + ap * s1
        dv0 = ap * ds0 * omega
        dv1 = ap * ds1 * omega_new
        m0 = cyl_state[k, 0]
        mb0 = cyl_state[k, 1]
        u0 = cyl_state[k, 2]
        t0c = aux[k, A_T]
        p0 = prop[k, G_P]
        soc = aux[k, A_SOC]
        psi_old = wrap720(phi_old - soc)
        if psi_old + dphi >= 720.0:
            x_old = 0.0
            psi_new = psi_old + dphi - 720.0
        else:
            x_old = wiebe_fraction(psi_old, cyl.duration, cyl.wiebe_a, cyl.wiebe_m)
            psi_new = psi_old + dphi
        dxb = wiebe_fraction(psi_new, cyl.duration, cyl.wiebe_a, cyl.wiebe_m) - x_old
        dmf = aux[k, A_MF] * dxb
        q_comb = lam_c * cyl.lhv * dmf
        dmb_comb = (1.0 + lam_c * cyl.afr) * dmf
        m1 = m0 + dt * cyl_acc[k, 0] + dmf
        mb1 = mb0 + dt * cyl_acc[k, 1] + dmb_comb
        if not (m1 > 0.0):
            return k, m1
        c1, c2 = woschni_constants(lift[k, 0] > 0.0 or lift[k, 1] > 0.0, psi_old,
                                   wrap720(cyl.ev_opens - soc))
        hw = cylinder_heat_coefficient(p0, t0c, mean_speed, c1, c2, aux[k, A_PIVC],
                                       aux[k, A_VIVC], aux[k, A_TIVC], v0, cyl)
        b1 = min(max(mb1 / m1, 0.0), 1.0)
        u1, t1, t_star, p1, work, qw = cylinder_heun(
            m1, b1, u0, t0c, p0, v0, dv0, s0, v1, dv1, s1, dt, dt * cyl_acc[k, 2] + q_comb,
            hw, cyl, gcoef, rgas, tmid)
        if not (t_star > 0.0 and t_star < T_GAS_MAX and t1 > 0.0 and t1 < T_GAS_MAX):
            return k, (t1 if t_star > 0.0 and t_star < T_GAS_MAX else t_star)
        cyl_state[k, 0] = m1
        cyl_state[k, 1] = mb1
        cyl_state[k, 2] = u1
        aux[k, A_T] = t1
        kin[k, 0] = s1
        kin[k, 1] = ds1
        kin[k, 2] = d2s1
        phi1 = phi_old + dphi
        if phi1 >= 720.0:
            phi1 -= 720.0
        phi[k] = phi1
        lift[k, 0], lift[k, 1] = valve_lifts(phi1, cyl)
        qwall[k] = qw / dt
        aux[k, A_WORK] += work
        aux[k, A_QW] += qw
        aux[k, A_FUEL_BURNED] += dmf
        aux[k, A_XB] += dxb
        p_new = m1 * gas_r(b1, rgas) * t1 / v1
        if p_new > aux[k, A_PMAX]:
            aux[k, A_PMAX] = p_new
        if recording:
            acc[ACC_FUEL] += q_comb
            acc[ACC_WIND] += work
            acc[ACC_QCYL] += qw
            acc[ACC_MFUEL] += dmf
        if crossed(cyl.iv_closes, phi_old, dphi):
            cylinder_cycle_end(k, m1, mb1, b1, p_new, v1, t1, t_new, recording, cyl, aux, cycles,
                               cycle_count)
    return -1, 0.0


# -- valves and ports ------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def valve_lifts(phi, cyl):
    """Intake and exhaust valve lift [m] at cycle angle ``phi`` [deg]."""
    return (valve_lift(phi, cyl.iv_opens, cyl.iv_closes, cyl.iv_lift, cyl.iv_exponent),
            valve_lift(phi, cyl.ev_opens, cyl.ev_closes, cyl.ev_lift, cyl.ev_exponent))


@njit(cache=True, inline="always")
def port_cda(kind, lift_iv, lift_ev, reverse_iv, reverse_ev, cyl, iv_table, ev_table):
    """Effective valve area of an intake or exhaust link for the flow direction (reverse: into
    the pipe for the intake, into the cylinder for the exhaust)."""
    if kind == LINK_INTAKE:
        return valve_cda(lift_iv, cyl.iv_count, cyl.iv_diameter, iv_table, reverse_iv)
    return valve_cda(lift_ev, cyl.ev_count, cyl.ev_diameter, ev_table, reverse_ev)


# -- plenums and junctions -------------------------------------------------------------------------


@njit(cache=True, inline="always")
def volumes_update(dt, vol_state, vol_t, vol_acc, gcoef, rgas, tmid):
    """Explicit update of mass, burned mass and energy of the volumes with the accumulated
    flows; new temperatures. Returns ``(-1, 0)`` or ``(volume, bad value)``."""
    for v in range(vol_state.shape[0]):
        vol_state[v, 0] += dt * vol_acc[v, 0]
        vol_state[v, 1] += dt * vol_acc[v, 1]
        vol_state[v, 2] += dt * vol_acc[v, 2]
        m = vol_state[v, 0]
        if not (m > 0.0):
            return v, m
        b = min(max(vol_state[v, 1] / m, 0.0), 1.0)
        tv = gas_temperature_from_e(vol_state[v, 2] / m, b, vol_t[v], gcoef, rgas, tmid)
        if not (tv > 0.0 and tv < T_GAS_MAX):
            return v, tv
        vol_t[v] = tv
    return -1, 0.0


@njit(cache=True, inline="always")
def volume_pressure(v, vol_state, vol_t, vol_real, rgas):
    """Pressure [Pa] of volume ``v`` from its current state."""
    m = vol_state[v, 0]
    b = min(max(vol_state[v, 1] / m, 0.0), 1.0)
    return m * gas_r(b, rgas) * vol_t[v] / vol_real[v, 0]


# -- pipe ends -----------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def pipe_end_links(dt, thr_cda, recording, cyl, air, net_i, pipe_int, pipe_real, link_real,
                   vol_real, W, F, link_q, vol_t, vol_prop, vol_acc, cyl_aux, cyl_prop, cyl_acc,
                   cyl_mdot, cyl_lift, tc_state, path_val, acc, iv_table, ev_table, scroll, gcoef,
                   rgas, tmid):
    """Boundary fluxes of every pipe end (walls, junctions, throttle, valves, turbine scrolls,
    tail) with the implicit orifice flows of :func:`face_flow`; the flows accumulate into the
    cylinders and volumes. ``net_i`` is the link table, ``scroll`` the turbine scrolls of
    :func:`turbine_scrolls`. At most 30 arguments: CPython passes more as ``*args``, which
    numba's inliner refuses. Returns ``(m_throttle, m_tail, P_turbine, m_turbine, m_wastegate,
    sum eta m_turbine)``."""
    cp_amb, h_amb = gas_cp_h(air.t_amb, 0.0, gcoef, tmid)
    m_throttle = 0.0
    m_tail = 0.0
    p_turb = 0.0
    m_turb = 0.0
    m_wg = 0.0
    eta_turb_w = 0.0
    for lk in range(net_i.shape[0]):
        p = net_i[lk, 0]
        side = net_i[lk, 1]
        kind = net_i[lk, 2]
        target = net_i[lk, 3]
        path = net_i[lk, 4]
        i0 = pipe_int[p, 0]
        n = pipe_int[p, 1]
        i = i0 if side == 0 else i0 + n - 1
        face = pipe_int[p, 2] + (0 if side == 0 else n)
        sgn = -1.0 if side == 0 else 1.0
        if kind == LINK_WALL:
            wall_flux(W, i, sgn, F, face)
            continue
        area = pipe_real[p, 1]
        rho = W[i, 0]
        u = W[i, 1]
        pc = W[i, 2]
        y = W[i, 3]
        gam = W[i, 5]
        c = W[i, 6]
        r = gas_r(y, rgas)
        p_star = pc + sgn * rho * c * u
        z = c / area
        t0 = W[i, 4] + 0.5 * u * u / (gam * r / (gam - 1.0))
        h0 = W[i, 7] + 0.5 * u * u
        compressible = True
        a_t = 0.0
        eta_t = 0.0
        if kind == LINK_INTAKE or kind == LINK_EXHAUST:
            # valves and ports: the cylinder side
            pv = cyl_prop[target, G_P]
            tv = cyl_aux[target, A_T]
            gv = cyl_prop[target, G_GAMMA]
            rv = cyl_prop[target, G_R]
            bv = cyl_prop[target, G_Y]
            hv = cyl_prop[target, G_H]
            alpha = dt * gv * rv * tv / cyl_prop[target, G_V]
            cda = port_cda(kind, cyl_lift[target, 0], cyl_lift[target, 1], p_star < pv,
                           p_star >= pv, cyl, iv_table, ev_table)
        elif kind == LINK_TAIL:
            pv = air.p_amb
            tv = air.t_amb
            gv = cp_amb / (cp_amb - rgas[0])
            rv = rgas[0]
            bv = 0.0
            hv = h_amb
            alpha = 0.0
            cda = link_real[lk, 0]
        else:
            # plenums and junctions, the throttle, the turbine scrolls
            pv = vol_prop[target, G_P]
            tv = vol_t[target]
            gv = vol_prop[target, G_GAMMA]
            rv = vol_prop[target, G_R]
            bv = vol_prop[target, G_Y]
            hv = vol_prop[target, G_H]
            alpha = dt * gv * rv * tv / vol_real[target, 0]
            if kind == LINK_JUNCTION:
                cda = area
                compressible = False
            elif kind == LINK_THROTTLE:
                cda = thr_cda
            else:
                cda = scroll[path, 0]
                a_t = scroll[path, 1]
                eta_t = scroll[path, 2]
        q = face_flow(cda, area, compressible, p_star, z, rho, t0, gam, r, pv, tv, gv, rv,
                      alpha, link_q[lk])
        link_q[lk] = q
        p_face = p_star - z * q
        if p_face < 1e-3 * pc:
            p_face = 1e-3 * pc
        if q >= 0.0:
            rho_f = rho
            h0t = h0
            yt = y
        else:
            rho_f = p_face / (rv * tv)
            h0t = hv
            yt = bv
        g = sgn * q / area
        F[face, 0] = g
        F[face, 1] = g * g / rho_f + p_face
        F[face, 2] = g * h0t
        F[face, 3] = g * yt
        e_in = q * h0t
        if kind == LINK_TURBINE:
            pt, mt, er = turbine_power(q, cda, a_t, eta_t, p_face, rho, area, pv, alpha, t0, y,
                                       gcoef, rgas, tmid)
            tc_state[TS_ER0 + path] = er
            path_val[path, OP_ER] = er
            path_val[path, OP_M_TURB] = mt
            path_val[path, OP_P_TURB_IN] = pc
            e_in -= pt
            p_turb += pt
            m_turb += mt
            m_wg += q - mt
            eta_turb_w += eta_t * mt
        if kind == LINK_INTAKE or kind == LINK_EXHAUST:
            cyl_acc[target, 0] += q
            cyl_acc[target, 1] += q * yt
            cyl_acc[target, 2] += e_in
            if kind == LINK_INTAKE:
                cyl_mdot[target, 0] = q
            else:
                cyl_mdot[target, 1] = -q
        elif kind == LINK_TAIL:
            m_tail = q
            if recording:
                acc[ACC_HOUT] += dt * e_in
                acc[ACC_MOUT] += dt * q
        else:
            vol_acc[target, 0] += q
            vol_acc[target, 1] += q * yt
            vol_acc[target, 2] += e_in
            if kind == LINK_THROTTLE:
                m_throttle = q
    return m_throttle, m_tail, p_turb, m_turb, m_wg, eta_turb_w


# -- turbocharger and wastegate --------------------------------------------------------------------


@njit(cache=True, inline="always")
def turbine_scrolls(link_int, pipe_int, W, tc, tc_state, scroll, rgas, t_speeds, t_er, t_area,
                    t_bsr, t_eta, t_counts, t_refs):
    """Effective area ``A_t + w_g A_wg`` (turbine share of the map area plus the wastegate
    share), turbine area and efficiency of each scroll into ``scroll``, at the reduced speed of
    the upstream total temperature of the exhaust path's end cell and the last expansion ratio."""
    n_paths = tc.n_paths
    for lk in range(link_int.shape[0]):
        if link_int[lk, 2] != LINK_TURBINE:
            continue
        p = link_int[lk, 0]
        path = link_int[lk, 4]
        i = pipe_int[p, 0] if link_int[lk, 1] == 0 else pipe_int[p, 0] + pipe_int[p, 1] - 1
        u = W[i, 1]
        gam = W[i, 5]
        t0 = W[i, 4] + 0.5 * u * u / (gam * gas_r(W[i, 3], rgas) / (gam - 1.0))
        a_map, eta_t = turbine_lookup(tc_state[TS_OMEGA] / math.sqrt(t0), tc_state[TS_ER0 + path],
                                      t_speeds, t_er, t_area, t_bsr, t_eta, t_counts, t_refs)
        a_t = a_map / n_paths
        scroll[path, 0] = a_t + tc_state[TS_WG] * tc.wg_area / n_paths
        scroll[path, 1] = a_t
        scroll[path, 2] = eta_t


@njit(cache=True, inline="always")
def turbine_power(q, cda, a_t, eta_t, p_face, rho, area, pv, alpha, t0, y, gcoef, rgas, tmid):
    """Turbine share ``m_t = q A_t / CdA`` of a scroll flow and its power ``m_t eta dh_s`` with
    the expansion ratio from the upstream total pressure (the next step's map point); returns
    ``(power [W], m_t, ER)``."""
    if q > 0.0 and cda > 0.0:
        mt = q * a_t / cda
        p_up0 = p_face + q * q / (2.0 * rho * area * area)
        er = p_up0 / (pv + alpha * q)
        if er < 1.0:
            er = 1.0
        dh_s = -isentropic_enthalpy_rise(t0, y, 1.0 / er, gcoef, rgas, tmid)
        return mt * eta_t * dh_s, mt, er
    return 0.0, 0.0, 1.0


@njit(cache=True, inline="always")
def compressor_step(dt, recording, air, tc_state, vol_prop, vol_t, vol_real, vol_acc, acc,
                    c_speeds, c_pr, c_m, c_eta, c_counts, c_refs, gcoef, rgas, tmid):
    """Compressor flow from ambient (through the air filter) into the compressor outlet volume
    (implicit, :func:`compressor_flow`) with the outlet enthalpy of the map efficiency. Returns
    ``(mdot, PR, eta, power)``."""
    v = V_COMP_OUT
    _, h_amb = gas_cp_h(air.t_amb, 0.0, gcoef, tmid)
    m_prev = tc_state[TS_MCOMP]
    p01 = air.p_amb - air.filter_loss * (m_prev / air.filter_flow) ** 2
    alpha0 = dt * vol_prop[v, G_GAMMA] * vol_prop[v, G_R] * vol_t[v] / vol_real[v, 0]
    m_c, pr_c, eta_c = compressor_flow(tc_state[TS_OMEGA], p01, air.t_amb, vol_prop[v, G_P],
                                       alpha0, c_speeds, c_pr, c_m, c_eta, c_counts, c_refs)
    dh_s = isentropic_enthalpy_rise(air.t_amb, 0.0, pr_c, gcoef, rgas, tmid)
    eta_cc = eta_c if eta_c > 0.05 else 0.05
    h02 = h_amb + (dh_s / eta_cc if pr_c >= 1.0 else dh_s * eta_cc)
    vol_acc[v, 0] += m_c
    vol_acc[v, 2] += m_c * h02
    tc_state[TS_MCOMP] = m_c
    if recording:
        acc[ACC_HIN] += dt * m_c * h_amb
        acc[ACC_MIN] += dt * m_c
    return m_c, pr_c, eta_c, m_c * (h02 - h_amb)


@njit(cache=True, inline="always")
def turbo_shaft_step(dt, t, p_turb, p_comp, settle, recording, tc, tc_state, acc):
    """Shaft energy ``J w^2/2`` with turbine, compressor and bearing friction power
    ``P_f (w/w_ref)^2``, floored at the minimum speed (the floor's energy is accounted)."""
    omega_tc = tc_state[TS_OMEGA]
    inertia = tc.inertia * (settle if t < 0.0 else 1.0)
    ratio_w = omega_tc / tc.ref_speed
    p_fric = tc.friction_power * ratio_w * ratio_w
    e_kin = 0.5 * inertia * omega_tc * omega_tc + dt * (p_turb - p_comp - p_fric)
    e_min = 0.5 * inertia * tc.min_speed ** 2
    if e_kin < e_min:
        if recording:
            acc[ACC_EFLOOR] += e_min - e_kin
        e_kin = e_min
    tc_state[TS_OMEGA] = math.sqrt(2.0 * e_kin / inertia)
    if recording:
        acc[ACC_WTURB] += dt * p_turb
        acc[ACC_WCOMP] += dt * p_comp
        acc[ACC_WTCF] += dt * p_fric


@njit(cache=True, inline="always")
def controllers_step(dt, omega, pedal, p_charge, air, tc, tc_state, boost_speed, boost_target,
                     pedal_points, pedal_opening):
    """Wastegate PI controller on the charge pressure (anti-windup by conditional integration)
    and the first-order throttle actuator; returns the boost target [Pa]."""
    full = table_interp(omega, boost_speed, boost_target)
    ramp = (pedal - tc.pedal_start) / (1.0 - tc.pedal_start)
    ramp = min(max(ramp, 0.0), 1.0)
    p_target = air.p_amb + (full - air.p_amb) * ramp
    if pedal <= tc.pedal_start:
        u_cmd = 1.0
        tc_state[TS_INT] = (1.0 - tc.ff) / tc.ki if tc.ki > 0.0 else 0.0
    else:
        err = p_charge - p_target
        u_cmd = tc.ff + tc.kp * err + tc.ki * tc_state[TS_INT]
        if (0.0 < u_cmd < 1.0) or (u_cmd >= 1.0 and err < 0.0) or (u_cmd <= 0.0 and err > 0.0):
            tc_state[TS_INT] += err * dt
        u_cmd = min(max(u_cmd, 0.0), 1.0)
    tc_state[TS_WG] += dt / tc.tau * (u_cmd - tc_state[TS_WG])
    thr_target = table_interp(pedal, pedal_points, pedal_opening)
    tc_state[TS_THR] += dt / air.thr_tau * (thr_target - tc_state[TS_THR])
    return p_target


# -- intercooler -----------------------------------------------------------------------------------


@njit(cache=True, inline="always")
def intercooler_step(dt, recording, air, vol_prop, vol_t, vol_real, vol_acc, acc, gcoef, tmid):
    """Flow between the compressor and intercooler outlet volumes through the effective area
    (incompressible, implicit in both compliances); forward flow leaves at
    ``T_out = T_in - eps (T_in - T_coolant)``, the removed heat is accounted."""
    va = V_COMP_OUT
    vb = V_IC_OUT
    alpha_a = dt * vol_prop[va, G_GAMMA] * vol_prop[va, G_R] * vol_t[va] / vol_real[va, 0]
    alpha_b = dt * vol_prop[vb, G_GAMMA] * vol_prop[vb, G_R] * vol_t[vb] / vol_real[vb, 0]
    pa = vol_prop[va, G_P]
    pb = vol_prop[vb, G_P]
    if pa >= pb:
        rho_a = pa / (vol_prop[va, G_R] * vol_t[va])
        q_ic = face_flow_bound(air.ic_area, 1.0, rho_a, pa - pb, alpha_a + alpha_b, False)
        t_out = vol_t[va] - air.ic_effectiveness * (vol_t[va] - air.ic_coolant)
        _, h_out = gas_cp_h(t_out, vol_prop[va, G_Y], gcoef, tmid)
        vol_acc[va, 0] -= q_ic
        vol_acc[va, 1] -= q_ic * vol_prop[va, G_Y]
        vol_acc[va, 2] -= q_ic * vol_prop[va, G_H]
        vol_acc[vb, 0] += q_ic
        vol_acc[vb, 1] += q_ic * vol_prop[va, G_Y]
        vol_acc[vb, 2] += q_ic * h_out
        if recording:
            acc[ACC_QIC] += dt * q_ic * (vol_prop[va, G_H] - h_out)
    else:
        rho_b = pb / (vol_prop[vb, G_R] * vol_t[vb])
        q_ic = face_flow_bound(air.ic_area, 1.0, rho_b, pb - pa, alpha_a + alpha_b, False)
        vol_acc[vb, 0] -= q_ic
        vol_acc[vb, 1] -= q_ic * vol_prop[vb, G_Y]
        vol_acc[vb, 2] -= q_ic * vol_prop[vb, G_H]
        vol_acc[va, 0] += q_ic
        vol_acc[va, 1] += q_ic * vol_prop[vb, G_Y]
        vol_acc[va, 2] += q_ic * vol_prop[vb, G_H]


@njit(cache=True, inline="always")
def throttle_cda(opening, air, thr_opening, thr_cd):
    """Effective throttle area (see throttle.py)."""
    if opening < 0.0:
        opening = 0.0
    if opening > 1.0:
        opening = 1.0
    psi0 = air.thr_closed
    psi = psi0 + opening * (0.5 * math.pi - psi0)
    d = air.thr_diameter
    area = math.pi * d * d / 4.0 * (1.0 - math.cos(psi) / math.cos(psi0))
    return table_interp(opening, thr_opening, thr_cd) * area + air.thr_leak


# -- crank drive -----------------------------------------------------------------------------------


@njit(cache=True)
def crank_start(theta, cyl, offset, cyl_state, aux, kin, lift, phi, gcoef, rgas, tmid):
    """Cylinder temperatures from the energies, kinematics and valve lifts at ``theta``."""
    deg = 180.0 / math.pi
    for k in range(cyl_state.shape[0]):
        b = min(max(cyl_state[k, 1] / cyl_state[k, 0], 0.0), 1.0)
        aux[k, A_T] = gas_temperature_from_e(cyl_state[k, 2] / cyl_state[k, 0], b, aux[k, A_T],
                                             gcoef, rgas, tmid)
        th = theta - offset[k]
        s, ds, d2s = crank_kinematics(th, 0.5 * cyl.stroke, cyl.rod)
        kin[k, 0] = s
        kin[k, 1] = ds
        kin[k, 2] = d2s
        p = (th * deg) % 720.0
        phi[k] = p
        lift[k, 0], lift[k, 1] = valve_lifts(p, cyl)


@njit(cache=True, inline="always")
def crank_torque(omega, omega_dot, cyl, cyl_state, aux, kin, lift, mdot, qwall, cur_c, rgas):
    """Crankshaft torque at the end of a step: gas torque ``(p - p_cc) A_p ds/dtheta``,
    oscillating-mass inertia torque and the friction torque ``fmep V_D / (4 pi)`` (paper §2.1;
    crank_drive.py, friction.py). Fills the per-cylinder outputs; returns
    ``(torque, gas, inertia, friction)``."""
    n_cyl = cyl_state.shape[0]
    ap = cyl.piston_area
    t_gas = 0.0
    t_in = 0.0
    pmax_mean = 0.0
    for k in range(n_cyl):
        s = kin[k, 0]
        ds = kin[k, 1]
        d2s = kin[k, 2]
        vk = cyl.clearance + ap * s
        m = cyl_state[k, 0]
        b = min(max(cyl_state[k, 1] / m, 0.0), 1.0)
        pk = m * gas_r(b, rgas) * aux[k, A_T] / vk
        tg = (pk - cyl.crankcase_pressure) * ap * ds
        ti = -cyl.oscillating_mass * (d2s * omega * omega + ds * omega_dot) * ds
        t_gas += tg
        t_in += ti
        pmax_mean += aux[k, A_PMAX_LAST] / n_cyl
        cur_c[k, OC_P] = pk
        cur_c[k, OC_T] = aux[k, A_T]
        cur_c[k, OC_V] = vk
        cur_c[k, OC_XB] = aux[k, A_XB]
        cur_c[k, OC_BURNED] = b
        cur_c[k, OC_MASS] = m
        cur_c[k, OC_M_IN] = mdot[k, 0]
        cur_c[k, OC_M_EX] = mdot[k, 1]
        cur_c[k, OC_TGAS] = tg
        cur_c[k, OC_LIFT_IV] = lift[k, 0]
        cur_c[k, OC_LIFT_EV] = lift[k, 1]
        cur_c[k, OC_QWALL] = qwall[k]
    sp = cyl.stroke * omega / math.pi
    fmep = cyl.fr_c0 + cyl.fr_cp * pmax_mean + cyl.fr_cs * sp + cyl.fr_css * sp * sp
    t_fric = fmep * (n_cyl * ap * cyl.stroke) / (4.0 * math.pi)
    return t_gas + t_in - t_fric, t_gas, t_in, t_fric


# -- the loop --------------------------------------------------------------------------------------


@njit(cache=True)
def stored_energy_mass(pipe_int, pipe_real, U, vol_state, cyl_state, inertia, omega_tc):
    """Energy (sensible internal + kinetic + turbo shaft) and gas mass held by the system."""
    e = 0.5 * inertia * omega_tc * omega_tc
    m = 0.0
    for p in range(pipe_int.shape[0]):
        i0 = pipe_int[p, 0]
        n = pipe_int[p, 1]
        vol = pipe_real[p, 0] * pipe_real[p, 1]
        for i in range(i0, i0 + n):
            e += U[i, 2] * vol
            m += U[i, 0] * vol
    for v in range(vol_state.shape[0]):
        m += vol_state[v, 0]
        e += vol_state[v, 2]
    for k in range(cyl_state.shape[0]):
        m += cyl_state[k, 0]
        e += cyl_state[k, 2]
    return e, m


@njit(cache=True, inline="always")
def system_outputs(cur, cur_p, flows, vol_state, vol_t, vol_real, tc_state, path_val, rgas):
    """Volume, turbocharger and exhaust-path outputs of the current state into ``cur`` and
    ``cur_p``; ``flows`` is ``(m_comp, m_throttle, m_turbine, m_wastegate, m_tail, P_turbine,
    P_compressor, PR, eta_c, eta_t)``."""
    cur[OUT_THROTTLE] = tc_state[TS_THR]
    cur[OUT_WASTEGATE] = tc_state[TS_WG]
    cur[OUT_P_COMP] = volume_pressure(V_COMP_OUT, vol_state, vol_t, vol_real, rgas)
    cur[OUT_T_COMP] = vol_t[V_COMP_OUT]
    cur[OUT_P_CHARGE] = volume_pressure(V_IC_OUT, vol_state, vol_t, vol_real, rgas)
    cur[OUT_T_CHARGE] = vol_t[V_IC_OUT]
    cur[OUT_P_PLENUM] = volume_pressure(V_PLENUM, vol_state, vol_t, vol_real, rgas)
    cur[OUT_T_PLENUM] = vol_t[V_PLENUM]
    vt = vol_state.shape[0] - 1
    cur[OUT_P_TURB_OUT] = volume_pressure(vt, vol_state, vol_t, vol_real, rgas)
    cur[OUT_T_TURB_OUT] = vol_t[vt]
    cur[OUT_TURBO_SPEED] = tc_state[TS_OMEGA]
    (cur[OUT_M_COMP], cur[OUT_M_THROTTLE], cur[OUT_M_TURBINE], cur[OUT_M_WASTEGATE],
     cur[OUT_M_TAIL], cur[OUT_P_TURBINE], cur[OUT_P_COMPRESSOR], cur[OUT_PR_COMP],
     cur[OUT_ETA_COMP], cur[OUT_ETA_TURB]) = flows
    for j in range(cur_p.shape[0]):
        vc = 3 + j
        cur_p[j, OP_P_COLL] = volume_pressure(vc, vol_state, vol_t, vol_real, rgas)
        cur_p[j, OP_T_COLL] = vol_t[vc]
        cur_p[j, OP_P_TURB_IN] = path_val[j, OP_P_TURB_IN]
        cur_p[j, OP_ER] = path_val[j, OP_ER]
        cur_p[j, OP_M_TURB] = path_val[j, OP_M_TURB]


@njit(cache=True, inline="always")
def copy_outputs(cur, prev, cur_c, prev_c, cur_p, prev_p):
    """``prev = cur`` for the three output groups (explicit loops: numba's slice assignment
    compiles its string-formatting error path, about 20 s of a cold compile)."""
    for q in range(N_OUT):
        prev[q] = cur[q]
    for k in range(cur_c.shape[0]):
        for q in range(N_OC):
            prev_c[k, q] = cur_c[k, q]
    for j in range(cur_p.shape[0]):
        for q in range(N_OP):
            prev_p[j, q] = cur_p[j, q]


@njit(cache=True, inline="always")
def record_outputs(theta, theta_next, n_out, dth_out, cur, prev, cur_c, prev_c, cur_p, prev_p,
                   out, out_cyl, out_path):
    """Linear interpolation of the outputs between the previous and the current step onto the
    crank-angle grid ``theta_next, theta_next + dth_out, ...`` up to ``theta``. Returns
    ``(n_out, theta_next, buffer full)``."""
    while theta_next <= theta:
        if n_out >= out.shape[0]:
            return n_out, theta_next, True
        span = theta - prev[OUT_THETA]
        w = (theta_next - prev[OUT_THETA]) / span if span > 0.0 else 1.0
        for q in range(N_OUT):
            out[n_out, q] = prev[q] + w * (cur[q] - prev[q])
        for k in range(cur_c.shape[0]):
            for q in range(N_OC):
                out_cyl[n_out, k, q] = prev_c[k, q] + w * (cur_c[k, q] - prev_c[k, q])
        for j in range(cur_p.shape[0]):
            for q in range(N_OP):
                out_path[n_out, j, q] = prev_p[j, q] + w * (cur_p[j, q] - prev_p[j, q])
        out[n_out, OUT_THETA] = theta_next
        n_out += 1
        theta_next += dth_out
    return n_out, theta_next, False


@njit(cache=True, _nrt=False)
def run_engine(gas, net, cyl, air, tc, tb, run, st, rec, wk):
    """Advance the whole engine (pipes, volumes, cylinders, turbocharger, controls) in time.

    One explicit step of size ``dt = CFL min(dx / (|u| + c))`` (capped by a crank-angle step)
    does, in this order: pipe-end/volume couplings (implicit orifice flows, see ``face_flow``),
    compressor and intercooler flows, MUSCL-Hancock/HLLC pipe updates, 0D volume updates, the
    cylinders (Heun's method for work and wall heat, valve flows and Wiebe heat release as step
    sources), turbocharger shaft and controllers. All exchanges are flux-conservative, so mass and
    energy accounts close to round-off. Outputs are interpolated to a uniform crank-angle grid.

    The arguments are the records above, built by :func:`drivetrain.engine.assembly.kernel_inputs`
    (``Cylinder``, ``Air`` and ``Turbo`` hold floats only). Their arrays are taken out once here
    and handed to the subsystem kernels by name. Compiled with ``_nrt=False`` (no reference
    counting; see the module docstring): nothing in this function or the kernels inlined into it
    may allocate an array. Returns the number of output rows.
    """
    gcoef = gas.coef
    rgas = gas.r
    tmid = gas.tmid
    pipe_int = net.pipe_int
    pipe_real = net.pipe_real
    vol_real = net.vol_real
    link_int = net.link_int
    link_real = net.link_real
    offset = tb.offset
    iv_table = tb.iv_table
    ev_table = tb.ev_table
    thr_opening = tb.thr_opening
    thr_cd = tb.thr_cd
    pedal_points = tb.pedal_points
    pedal_opening = tb.pedal_opening
    boost_speed = tb.boost_speed
    boost_target = tb.boost_target
    c_speeds = tb.c_speeds
    c_pr = tb.c_pr
    c_m = tb.c_m
    c_eta = tb.c_eta
    c_counts = tb.c_counts
    c_refs = tb.c_refs
    t_speeds = tb.t_speeds
    t_er = tb.t_er
    t_area = tb.t_area
    t_bsr = tb.t_bsr
    t_eta = tb.t_eta
    t_counts = tb.t_counts
    t_refs = tb.t_refs
    speed_t = run.speed_t
    speed = run.speed
    pedal_t = run.pedal_t
    pedal_v = run.pedal
    U = st.U
    W = st.W
    vol_state = st.vol_state
    vol_t = st.vol_t
    vol_t2 = vol_t.reshape((vol_t.shape[0], 1))  # a 2-D view for gas_properties
    cyl_state = st.cyl_state
    cyl_aux = st.cyl_aux
    tc_state = st.tc_state
    clock = st.clock
    out = rec.out
    out_cyl = rec.out_cyl
    out_path = rec.out_path
    cycles = rec.cycles
    cycle_count = rec.cycle_count
    acc = rec.acc
    status = rec.status
    fail = rec.fail
    F = wk.F
    WL = wk.WL
    WR = wk.WR
    link_q = wk.link_q
    pipe_smax = wk.pipe_smax
    vol_acc = wk.vol_acc
    vol_prop = wk.vol_prop
    cyl_acc = wk.cyl_acc
    cyl_prop = wk.cyl_prop
    cyl_mdot = wk.cyl_mdot
    cyl_kin = wk.cyl_kin
    cyl_lift = wk.cyl_lift
    cyl_phi = wk.cyl_phi
    cyl_qw = wk.cyl_qw
    path_val = wk.path_val
    scroll = wk.scroll
    cur = wk.cur
    prev = wk.prev
    cur_c = wk.cur_c
    prev_c = wk.prev_c
    cur_p = wk.cur_p
    prev_p = wk.prev_p

    t = clock[0]
    theta = clock[1]
    t_end = run.t_end
    t_record = run.t_record
    n_out = 0
    theta_next = 0.0
    have_prev = False
    steps = 0
    deg = 180.0 / math.pi
    status[0] = ST_DONE

    for p in range(pipe_int.shape[0]):
        init_cell_caloric(W, pipe_int[p, 0], pipe_int[p, 1], gcoef, rgas, tmid)
    dt_cfl = all_pipes_primitives(U, W, pipe_int, pipe_real, pipe_smax, gcoef, rgas, tmid, 1e-9)
    if dt_cfl < 0.0:
        status[0] = ST_PIPE
        status[1] = int(-1.0 - dt_cfl)
        fail[0] = t
        fail[1] = theta
        return 0
    for v in range(vol_state.shape[0]):
        b = min(max(vol_state[v, 1] / vol_state[v, 0], 0.0), 1.0)
        vol_t[v] = gas_temperature_from_e(vol_state[v, 2] / vol_state[v, 0], b, vol_t[v], gcoef,
                                          rgas, tmid)
    crank_start(theta, cyl, offset, cyl_state, cyl_aux, cyl_kin, cyl_lift, cyl_phi, gcoef, rgas,
                tmid)

    while t < t_end * (1.0 - 1e-15) if t_end > 0.0 else t < t_end - 1e-15:
        if steps >= run.max_steps:
            status[0] = ST_MAX_STEPS
            break
        recording = t >= t_record
        if recording and acc[ACC_STARTED] == 0.0:
            e0, m0 = stored_energy_mass(pipe_int, pipe_real, U, vol_state, cyl_state, tc.inertia,
                                        tc_state[TS_OMEGA])
            acc[ACC_E0] = e0
            acc[ACC_M0] = m0
            acc[ACC_STARTED] = 1.0
        # ---- plenums, junctions and cylinders: 0D states at time n
        gas_properties(vol_state, vol_t2, 0, vol_real, 0, vol_prop, vol_acc, gcoef, rgas, tmid)
        cylinder_volumes(cyl_kin, cyl_prop, cyl)
        gas_properties(cyl_state, cyl_aux, A_T, cyl_prop, G_V, cyl_prop, cyl_acc, gcoef, rgas,
                       tmid)
        # ---- time step and crank angle
        omega = profile_value(speed_t, speed, t)
        dt = run.cfl * dt_cfl
        if run.dth_max / omega < dt:
            dt = run.dth_max / omega
        if t < t_record and t + dt > t_record:
            dt = t_record - t  # the record starts exactly at t_record
        if t + dt > t_end:
            dt = t_end - t
        t_new = t + dt
        omega_new = profile_value(speed_t, speed, t_new)
        dtheta = 0.5 * dt * (omega + omega_new)
        theta_new = theta + dtheta
        omega_dot = profile_slope(speed_t, speed, t)
        pedal = profile_value(pedal_t, pedal_v, t)
        thr_cda = throttle_cda(tc_state[TS_THR], air, thr_opening, thr_cd)
        # ---- pipe ends: valves and ports, junctions, throttle, turbine, tail
        turbine_scrolls(link_int, pipe_int, W, tc, tc_state, scroll, rgas, t_speeds, t_er, t_area,
                        t_bsr, t_eta, t_counts, t_refs)
        m_throttle, m_tail, p_turb, m_turb, m_wg, eta_turb_w = pipe_end_links(
            dt, thr_cda, recording, cyl, air, link_int, pipe_int, pipe_real, link_real, vol_real,
            W, F, link_q, vol_t, vol_prop, vol_acc, cyl_aux, cyl_prop, cyl_acc, cyl_mdot,
            cyl_lift, tc_state, path_val, acc, iv_table, ev_table, scroll, gcoef, rgas, tmid)
        # ---- compressor and intercooler
        m_c, pr_c, eta_c, p_comp = compressor_step(
            dt, recording, air, tc_state, vol_prop, vol_t, vol_real, vol_acc, acc, c_speeds, c_pr,
            c_m, c_eta, c_counts, c_refs, gcoef, rgas, tmid)
        intercooler_step(dt, recording, air, vol_prop, vol_t, vol_real, vol_acc, acc, gcoef,
                         tmid)
        # ---- pipes
        qp = all_pipes_advance(U, W, F, WL, WR, pipe_int, pipe_real, dt, run.limiter, gcoef,
                               rgas, tmid)
        if recording:
            acc[ACC_QPIPE] += qp
        # ---- plenums and junctions
        v_bad, value = volumes_update(dt, vol_state, vol_t, vol_acc, gcoef, rgas, tmid)
        if v_bad >= 0:
            status[0] = ST_VOLUME
            status[1] = v_bad
            fail[0] = t_new
            fail[1] = theta_new
            fail[2] = value
            return n_out
        # ---- cylinders
        k_bad, value = cylinders_step(theta_new, omega, omega_new, dt, dtheta * deg, t_new,
                                      recording, cyl, offset, cyl_state, cyl_aux, cyl_prop,
                                      cyl_acc, cyl_kin, cyl_lift, cyl_phi, cyl_qw, cycles,
                                      cycle_count, acc, gcoef, rgas, tmid)
        if k_bad >= 0:
            status[0] = ST_CYLINDER
            status[1] = k_bad
            fail[0] = t_new
            fail[1] = theta_new
            fail[2] = value
            return n_out
        # ---- turbocharger shaft and controllers
        turbo_shaft_step(dt, t, p_turb, p_comp, run.settle, recording, tc, tc_state, acc)
        p_target = controllers_step(dt, omega, pedal, vol_prop[V_IC_OUT, G_P], air, tc, tc_state,
                                    boost_speed, boost_target, pedal_points, pedal_opening)
        # ---- advance
        t = t_new
        theta = theta_new
        steps += 1
        dt_cfl = all_pipes_primitives(U, W, pipe_int, pipe_real, pipe_smax, gcoef, rgas, tmid,
                                      T_TOL_STEP)
        if dt_cfl < 0.0:
            status[0] = ST_PIPE
            status[1] = int(-1.0 - dt_cfl)
            fail[0] = t
            fail[1] = theta
            return n_out
        # ---- crank drive: torque; outputs at the new time
        torque, t_gas, t_in, t_fric = crank_torque(omega_new, omega_dot, cyl, cyl_state, cyl_aux,
                                                   cyl_kin, cyl_lift, cyl_mdot, cyl_qw, cur_c,
                                                   rgas)
        if recording:
            acc[ACC_WFRIC] += dt * t_fric * 0.5 * (omega + omega_new)
            acc[ACC_WBRAKE] += dt * torque * omega_new
            acc[ACC_TIME] += dt
        cur[OUT_T] = t
        cur[OUT_THETA] = theta
        cur[OUT_OMEGA] = omega_new
        cur[OUT_TORQUE] = torque
        cur[OUT_TGAS] = t_gas
        cur[OUT_TINERTIA] = t_in
        cur[OUT_TFRIC] = t_fric
        cur[OUT_PEDAL] = pedal
        cur[OUT_BOOST_TARGET] = p_target
        system_outputs(cur, cur_p, (m_c, m_throttle, m_turb, m_wg, m_tail, p_turb, p_comp, pr_c,
                                    eta_c, eta_turb_w / m_turb if m_turb > 0.0 else 0.0),
                       vol_state, vol_t, vol_real, tc_state, path_val, rgas)
        if t >= t_record:
            if not have_prev:
                theta_next = theta
                have_prev = True
                copy_outputs(cur, prev, cur_c, prev_c, cur_p, prev_p)
            n_out, theta_next, full = record_outputs(theta, theta_next, n_out, run.dth_out, cur,
                                                     prev, cur_c, prev_c, cur_p, prev_p, out,
                                                     out_cyl, out_path)
            if full:
                status[0] = ST_OUTPUT
                break
            copy_outputs(cur, prev, cur_c, prev_c, cur_p, prev_p)
    e1, m1 = stored_energy_mass(pipe_int, pipe_real, U, vol_state, cyl_state, tc.inertia,
                                tc_state[TS_OMEGA])
    acc[ACC_E1] = e1
    acc[ACC_M1] = m1
    clock[0] = t
    clock[1] = theta
    status[2] = steps
    return n_out
