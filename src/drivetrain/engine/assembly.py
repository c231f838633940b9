"""Assembly of the engine system: the network of pipes, 0D volumes, cylinders and their links.

Topology (``P`` exhaust paths, ``n`` cylinders)::

    ambient -> air filter -> compressor -> [V0 compressor outlet] -> intercooler
            -> [V1 intercooler outlet] -> charge pipe -> throttle -> [V2 intake plenum]
            -> intake runner k -> intake valves k -> cylinder k
            -> exhaust valves k -> exhaust runner k -> [V3+j collector of path j]
            -> exhaust path pipe j -> turbine scroll j (+ wastegate share)
            -> [V3+P turbine outlet] -> downpipe -> tail restriction -> ambient

Square brackets are 0D volumes (plenums/junctions), arrows between a volume and a pipe are
pipe-end links (see :mod:`.orifice`). The six-cylinder has two parallel exhaust paths, one per
turbine scroll (cylinders 1-3 and 4-6); the three-cylinder has one.

:func:`build_layout` turns :class:`~drivetrain.engine.parameters.EngineParameters` into the
records of the compiled loop (``_kernels.Network``, ``Cylinder``, ``Air``, ``Turbo``, ``Tables``,
``Gas``) once;
:func:`initial_state` makes a start state; :func:`kernel_inputs` adds the run control, the output
buffers and the scratch arrays of one run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from drivetrain.engine import _kernels as K
from drivetrain.engine.crank_drive import firing_offsets
from drivetrain.engine.orifice import orifice_mass_flow
from drivetrain.engine.parameters import EngineParameters, PipeSpec
from drivetrain.engine.pipes import LIMITERS, conserved_from_primitive, roughness_term


@dataclass
class EngineLayout:
    """The engine network and its kernel records (built once per engine by
    :func:`build_layout`, the only place that fills the records of ``_kernels``)."""

    parameters: EngineParameters
    pipe_names: list[str]
    pipe_specs: list[PipeSpec]
    volume_names: list[str]
    network: K.Network
    cylinder: K.Cylinder
    air: K.Air
    turbo: K.Turbo
    tables: K.Tables
    gas: K.Gas
    limiter: int

    @property
    def pipe_int(self) -> np.ndarray:
        """Per pipe: first cell, cells, first face."""
        return self.network.pipe_int

    @property
    def pipe_real(self) -> np.ndarray:
        """Per pipe: dx, area, diameter, wall temperature, friction and heat multipliers,
        Haaland roughness term."""
        return self.network.pipe_real

    @property
    def vol_real(self) -> np.ndarray:
        return self.network.vol_real

    @property
    def link_int(self) -> np.ndarray:
        """Per pipe end: pipe, side, kind, target, exhaust path."""
        return self.network.link_int

    @property
    def link_real(self) -> np.ndarray:
        return self.network.link_real

    @property
    def cyl_offset(self) -> np.ndarray:
        """Crank angle offset of each cylinder [rad]."""
        return self.tables.offset

    @property
    def n_cells(self) -> int:
        return int(self.pipe_int[:, 1].sum())

    @property
    def n_paths(self) -> int:
        return self.parameters.exhaust_paths

    @property
    def cylinders(self) -> int:
        return self.parameters.cylinders

    def cells_of(self, name: str) -> slice:
        """Cell index range of a pipe."""
        p = self.pipe_names.index(name)
        start, n = int(self.pipe_int[p, 0]), int(self.pipe_int[p, 1])
        return slice(start, start + n)


def _valve_table(vs) -> np.ndarray:
    return np.array([vs.lift_ratio, vs.cd_forward, vs.cd_reverse], dtype=float)


def _cylinder_record(par: EngineParameters) -> K.Cylinder:
    cr, cb, wh, fr = par.crank, par.combustion, par.wall_heat, par.friction
    iv, ev = par.intake_valves, par.exhaust_valves
    return K.Cylinder(
        bore=cr.bore, stroke=cr.stroke, rod=cr.rod_length, clearance=cr.clearance_volume,
        piston_area=cr.piston_area, oscillating_mass=cr.oscillating_mass,
        crankcase_pressure=par.crankcase_pressure,
        iv_count=float(iv.count), iv_diameter=iv.diameter, iv_lift=iv.max_lift,
        iv_opens=iv.opens, iv_closes=iv.closes, iv_exponent=iv.profile_exponent,
        ev_count=float(ev.count), ev_diameter=ev.diameter, ev_lift=ev.max_lift,
        ev_opens=ev.opens, ev_closes=ev.closes, ev_exponent=ev.profile_exponent,
        soc=cb.wiebe.start % 720.0, duration=cb.wiebe.duration, wiebe_a=cb.wiebe.a,
        wiebe_m=cb.wiebe.m, retard=cb.start_retard_per_pressure,
        retard_pressure=cb.retard_reference_pressure, lam=cb.air_fuel_equivalence,
        lhv=par.gas.lower_heating_value, afr=par.gas.afr_stoich,
        head_factor=wh.head_area_factor, piston_factor=wh.piston_area_factor,
        t_head=wh.head_temperature, t_piston=wh.piston_temperature,
        t_liner=wh.liner_temperature, polytropic=wh.polytropic_exponent,
        heat_mult=wh.multiplier, fr_c0=fr.constant, fr_cp=fr.peak_pressure_factor,
        fr_cs=fr.speed_factor, fr_css=fr.speed_squared_factor)


def _floats(record):
    """The record with every field as a Python float (one numba type per field)."""
    return type(record)(*(float(v) for v in record))


def _air_record(par: EngineParameters) -> K.Air:
    th, ic = par.throttle, par.intercooler
    return _floats(K.Air(
        p_amb=par.ambient_pressure, t_amb=par.ambient_temperature,
        filter_loss=par.air_filter_loss, filter_flow=par.air_filter_reference_flow,
        ic_effectiveness=ic.effectiveness, ic_coolant=ic.coolant_temperature,
        ic_area=ic.effective_area, thr_diameter=th.diameter, thr_closed=th.closed_angle,
        thr_leak=th.leakage_area, thr_tau=th.time_constant))


def _turbo_record(par: EngineParameters) -> K.Turbo:
    tc = par.turbocharger
    ctrl = tc.controller
    return _floats(K.Turbo(
        inertia=tc.inertia, friction_power=tc.friction_power, ref_speed=tc.reference_speed,
        min_speed=tc.minimum_speed, wg_area=tc.wastegate_area, kp=ctrl.proportional_gain,
        ki=ctrl.integral_gain, ff=ctrl.feedforward, tau=ctrl.time_constant,
        pedal_start=ctrl.pedal_start, n_paths=0))._replace(n_paths=int(par.exhaust_paths))


def _tables_record(par: EngineParameters) -> K.Tables:
    th, ctrl = par.throttle, par.turbocharger.controller

    def arr(x) -> np.ndarray:
        return np.ascontiguousarray(x, dtype=float)

    compressor = dict(zip(("c_speeds", "c_pr", "c_m", "c_eta", "c_counts", "c_refs"),
                          par.turbocharger.compressor.kernel_arrays(), strict=True))
    turbine = dict(zip(("t_speeds", "t_er", "t_area", "t_bsr", "t_eta", "t_counts", "t_refs"),
                       par.turbocharger.turbine.kernel_arrays(), strict=True))
    return K.Tables(
        offset=arr(firing_offsets(par.firing_order, par.cylinders)),
        iv_table=_valve_table(par.intake_valves), ev_table=_valve_table(par.exhaust_valves),
        thr_opening=arr(th.opening_points), thr_cd=arr(th.discharge_coefficients),
        pedal_points=arr(th.pedal_points), pedal_opening=arr(th.opening_for_pedal),
        boost_speed=arr(ctrl.speed_points), boost_target=arr(ctrl.target_pressure),
        **compressor, **turbine)


def build_layout(par: EngineParameters, *, cell_length: float | None = None) -> EngineLayout:
    """Flatten the engine into kernel arrays (see module doc for the topology).

    Each pipe gets its ``cells`` from the engine file, else ``length / numerics.cell_length``
    rounded (at least 2); a ``cell_length`` argument overrides both (coarse grids for tests).
    """
    dx_target = cell_length or par.numerics.cell_length
    n_cyl = par.cylinders
    n_paths = par.exhaust_paths
    path_of = {}
    for j, cyls in enumerate(par.exhaust_path_cylinders):
        for c in cyls:
            path_of[c - 1] = j
    v_turb = 3 + n_paths
    volumes = ["compressor outlet", "intercooler outlet", "intake plenum"] + [
        f"exhaust collector {j + 1}" for j in range(n_paths)] + ["turbine outlet"]
    vol_real = np.zeros((len(volumes), 2))
    vol_real[0, 0] = par.compressor_outlet_volume
    vol_real[1, 0] = par.intercooler_outlet_volume
    vol_real[2, 0] = par.plenum_volume
    vol_real[3:3 + n_paths, 0] = par.collector_volume
    vol_real[v_turb, 0] = par.turbine_outlet_volume

    pipes: list[tuple[str, PipeSpec, tuple, tuple]] = []
    # (name, spec, left link (kind, target, path, cda), right link)
    pipes.append(("charge pipe", par.charge_pipe, (K.LINK_JUNCTION, 1, 0, 0.0),
                  (K.LINK_THROTTLE, 2, 0, 0.0)))
    for k in range(n_cyl):
        pipes.append((f"intake runner {k + 1}", par.intake_runner, (K.LINK_JUNCTION, 2, 0, 0.0),
                      (K.LINK_INTAKE, k, 0, 0.0)))
    for k in range(n_cyl):
        pipes.append((f"exhaust runner {k + 1}", par.exhaust_runner, (K.LINK_EXHAUST, k, 0, 0.0),
                      (K.LINK_JUNCTION, 3 + path_of[k], 0, 0.0)))
    for j in range(n_paths):
        pipes.append((f"exhaust path {j + 1}", par.exhaust_path, (K.LINK_JUNCTION, 3 + j, 0, 0.0),
                      (K.LINK_TURBINE, v_turb, j, 0.0)))
    pipes.append(("downpipe", par.downpipe, (K.LINK_JUNCTION, v_turb, 0, 0.0),
                  (K.LINK_TAIL, 0, 0, par.tail_effective_area)))

    pipe_int = np.zeros((len(pipes), 3), dtype=np.int64)
    pipe_real = np.zeros((len(pipes), 7))
    link_int = np.zeros((2 * len(pipes), 5), dtype=np.int64)
    link_real = np.zeros((2 * len(pipes), 2))
    cell = 0
    for p, (_, spec, left, right) in enumerate(pipes):
        if spec.cells and cell_length is None:
            n = spec.cells
        else:
            n = max(2, int(round(spec.length / dx_target)))
        pipe_int[p] = (cell, n, cell + p)
        pipe_real[p] = (spec.length / n, spec.area, spec.diameter, spec.wall_temperature,
                        spec.friction, spec.heat_transfer,
                        roughness_term(spec.roughness / spec.diameter))
        for side, link in ((0, left), (1, right)):
            row = 2 * p + side
            kind, target, path, cda = link
            link_int[row] = (p, side, kind, target, path)
            link_real[row, 0] = cda
        cell += n

    gas, rgas, tmid = par.gas.kernel_arrays()
    return EngineLayout(
        parameters=par, pipe_names=[p[0] for p in pipes], pipe_specs=[p[1] for p in pipes],
        volume_names=volumes,
        network=K.Network(pipe_int=pipe_int, pipe_real=pipe_real, vol_real=vol_real,
                          link_int=link_int, link_real=link_real),
        cylinder=_floats(_cylinder_record(par)), air=_air_record(par), turbo=_turbo_record(par),
        tables=_tables_record(par),
        gas=K.Gas(coef=gas, r=rgas, tmid=float(tmid)), limiter=LIMITERS[par.numerics.limiter])


@dataclass
class EngineState:
    """Mutable state of the engine system (the kernel advances it in place)."""

    U: np.ndarray
    W: np.ndarray
    vol_state: np.ndarray
    vol_t: np.ndarray
    cyl_state: np.ndarray
    cyl_aux: np.ndarray
    tc_state: np.ndarray
    clock: np.ndarray   # [t, theta]

    def copy(self) -> EngineState:
        return EngineState(*(np.array(getattr(self, f)) for f in (
            "U", "W", "vol_state", "vol_t", "cyl_state", "cyl_aux", "tc_state", "clock")))


def _gas_cell_state(layout: EngineLayout, sl: slice, p: float, t: float, y: float, state):
    gas = layout.parameters.gas
    r = float(gas.gas_constant(y))
    n = sl.stop - sl.start
    rho = np.full(n, p / (r * t))
    state.U[sl] = conserved_from_primitive(rho, 0.0, p, y, gas)
    state.W[sl, 4] = t


def _volume_state(gas, volume: float, p: float, t: float, y: float) -> np.ndarray:
    r = float(gas.gas_constant(y))
    m = p * volume / (r * t)
    return np.array([m, m * y, m * float(gas.u(t, y))])


def plenum_pressure_estimate(par: EngineParameters, pedal: float, speed: float,
                             volumetric_efficiency: float = 0.9) -> float:
    """Intake plenum pressure where the throttle flow equals the engine's air demand (0D filling
    balance): ``mdot_throttle(p) = eta_v (p / (R T)) V_D n / 2`` with ``n`` in rev/s.

    Only a start value for the settling phase; the model itself computes the gas exchange.
    """
    p_amb, t_amb = par.ambient_pressure, par.ambient_temperature
    r = float(par.gas.gas_constant(0.0))
    cda = float(par.throttle.effective_area(par.throttle.opening(pedal)))
    demand_per_pa = volumetric_efficiency * par.displacement * speed / (4.0 * math.pi) / (r * t_amb)

    def imbalance(p: float) -> float:
        return float(orifice_mass_flow(cda, p_amb, t_amb, p, 1.4, r)) - demand_per_pa * p

    lo, hi = 0.05 * p_amb, p_amb
    if imbalance(hi) >= 0.0:
        return p_amb
    if imbalance(lo) <= 0.0:
        return lo
    return float(brentq(imbalance, lo, hi, xtol=1.0))


def initial_state(layout: EngineLayout, *, pedal: float, theta: float = 0.0,
                  t: float = 0.0, speed: float | None = None) -> EngineState:
    """A start state: ambient air on the intake side (the plenum and runners at the throttled
    pressure of :func:`plenum_pressure_estimate` when ``speed`` [rad/s] is given), hot burned gas
    on the exhaust side.

    A settling phase of the manoeuvre (see :mod:`.manoeuvres`) carries it to the periodic
    operating state before anything is recorded.
    """
    par = layout.parameters
    gas = par.gas
    p_amb, t_amb = par.ambient_pressure, par.ambient_temperature
    p_plenum = p_amb if speed is None else plenum_pressure_estimate(par, pedal, speed)
    n_cells = layout.n_cells
    state = EngineState(U=np.zeros((n_cells, 4)), W=np.zeros((n_cells, 13)),
                        vol_state=np.zeros((len(layout.volume_names), 3)),
                        vol_t=np.zeros(len(layout.volume_names)),
                        cyl_state=np.zeros((par.cylinders, 3)),
                        cyl_aux=np.zeros((par.cylinders, K.N_AUX)),
                        tc_state=np.zeros(K.TS_ER0 + layout.n_paths),
                        clock=np.array([t, theta]))
    hot_t, hot_p = 850.0, 1.05 * p_amb
    for p, name in enumerate(layout.pipe_names):
        sl = slice(int(layout.pipe_int[p, 0]), int(layout.pipe_int[p, 0] + layout.pipe_int[p, 1]))
        if name.startswith(("exhaust", "downpipe")):
            _gas_cell_state(layout, sl, hot_p, hot_t, 1.0, state)
        elif name.startswith("intake runner"):
            _gas_cell_state(layout, sl, p_plenum, t_amb, 0.0, state)
        else:
            _gas_cell_state(layout, sl, p_amb, t_amb, 0.0, state)
    for v, name in enumerate(layout.volume_names):
        hot = name.startswith(("exhaust", "turbine"))
        pv, tv, yv = (hot_p, hot_t, 1.0) if hot else (p_amb, t_amb, 0.0)
        if name == "intake plenum":
            pv = p_plenum
        state.vol_state[v] = _volume_state(gas, layout.vol_real[v, 0], pv, tv, yv)
        state.vol_t[v] = tv
    cr = par.crank
    residual = 0.1
    t_cyl = 330.0
    for k in range(par.cylinders):
        v_cyl = float(cr.volume(theta - layout.cyl_offset[k]))
        state.cyl_state[k] = _volume_state(gas, v_cyl, p_plenum, t_cyl, residual)
        aux = state.cyl_aux[k]
        aux[K.A_T] = t_cyl
        air = state.cyl_state[k, 0] * (1.0 - residual)
        aux[K.A_AIR] = air
        aux[K.A_MF] = air / (par.combustion.air_fuel_equivalence * gas.afr_stoich)
        aux[K.A_PIVC] = p_plenum
        aux[K.A_VIVC] = float(cr.volume(np.radians(par.intake_valves.closes)))
        aux[K.A_TIVC] = t_cyl
        aux[K.A_SOC] = par.combustion.wiebe.start % 720.0
        aux[K.A_PMAX_LAST] = 30.0e5
        aux[K.A_RESID] = residual
    tc = par.turbocharger
    state.tc_state[K.TS_OMEGA] = tc.initial_speed
    state.tc_state[K.TS_WG] = 1.0
    state.tc_state[K.TS_THR] = float(par.throttle.opening(pedal))
    state.tc_state[K.TS_ER0:] = 1.0
    if tc.controller.integral_gain > 0.0:
        state.tc_state[K.TS_INT] = (1.0 - tc.controller.feedforward) / tc.controller.integral_gain
    return state


@dataclass
class KernelRun:
    """Everything one call of ``_kernels.run_engine`` takes, in its argument order."""

    run: K.Run
    state: K.State
    record: K.Record
    work: K.Work

    def arguments(self, layout: EngineLayout) -> tuple:
        return (layout.gas, layout.network, layout.cylinder, layout.air, layout.turbo,
                layout.tables, self.run, self.state, self.record, self.work)


def kernel_inputs(layout: EngineLayout, state: EngineState, *, t_end: float, t_record: float,
                  cfl: float, max_crank_step: float, output_step: float, settle_inertia: float,
                  max_steps: int, speed: tuple[np.ndarray, np.ndarray],
                  pedal: tuple[np.ndarray, np.ndarray], n_out: int, n_cycles: int) -> KernelRun:
    """The run control, the state views, the output buffers and the scratch arrays of one run.

    ``speed`` [rad/s] and ``pedal`` are ``(time, value)`` tables; ``n_out`` output rows on the
    crank-angle grid of ``output_step`` [rad]; ``n_cycles`` cycle records per cylinder.
    """
    n_cyl, n_paths = layout.cylinders, layout.n_paths
    n_cells, n_pipes = layout.n_cells, layout.pipe_int.shape[0]
    n_vol, n_links = layout.vol_real.shape[0], layout.link_int.shape[0]
    run = K.Run(t_end=float(t_end), t_record=float(t_record), cfl=float(cfl),
                dth_max=float(max_crank_step), dth_out=float(output_step),
                limiter=int(layout.limiter), settle=float(settle_inertia),
                max_steps=int(min(max_steps, 2**62)),
                speed_t=np.ascontiguousarray(speed[0], dtype=float),
                speed=np.ascontiguousarray(speed[1], dtype=float),
                pedal_t=np.ascontiguousarray(pedal[0], dtype=float),
                pedal=np.ascontiguousarray(pedal[1], dtype=float))
    st = K.State(U=state.U, W=state.W, vol_state=state.vol_state, vol_t=state.vol_t,
                 cyl_state=state.cyl_state, cyl_aux=state.cyl_aux, tc_state=state.tc_state,
                 clock=state.clock)
    record = K.Record(out=np.zeros((n_out, K.N_OUT)), out_cyl=np.zeros((n_out, n_cyl, K.N_OC)),
                      out_path=np.zeros((n_out, n_paths, K.N_OP)),
                      cycles=np.zeros((n_cycles, n_cyl, K.N_CY)),
                      cycle_count=np.zeros(n_cyl, dtype=np.int64), acc=np.zeros(K.N_ACC),
                      status=np.zeros(4, dtype=np.int64), fail=np.zeros(3))
    work = K.Work(
        F=np.zeros((n_cells + n_pipes, 4)), WL=np.zeros((n_cells, 6)), WR=np.zeros((n_cells, 6)),
        link_q=np.zeros(n_links), pipe_smax=np.zeros(n_pipes), vol_acc=np.zeros((n_vol, 3)),
        vol_prop=np.zeros((n_vol, 6)), cyl_acc=np.zeros((n_cyl, 3)),
        cyl_prop=np.zeros((n_cyl, 6)), cyl_mdot=np.zeros((n_cyl, 2)),
        cyl_kin=np.zeros((n_cyl, 3)), cyl_lift=np.zeros((n_cyl, 2)), cyl_phi=np.zeros(n_cyl),
        cyl_qw=np.zeros(n_cyl), path_val=np.zeros((n_paths, K.N_OP)),
        scroll=np.zeros((n_paths, 3)), cur=np.zeros(K.N_OUT),
        prev=np.zeros(K.N_OUT), cur_c=np.zeros((n_cyl, K.N_OC)),
        prev_c=np.zeros((n_cyl, K.N_OC)), cur_p=np.zeros((n_paths, K.N_OP)),
        prev_p=np.zeros((n_paths, K.N_OP)))
    return KernelRun(run=run, state=st, record=record, work=work)


def cell_count_summary(layout: EngineLayout) -> str:
    """One line per pipe: cells and cell length."""
    lines = []
    for p, name in enumerate(layout.pipe_names):
        n, dx = int(layout.pipe_int[p, 1]), layout.pipe_real[p, 0]
        lines.append(f"{name}: {n} cells of {dx * 100:.1f} cm")
    return "\n".join(lines)


def crank_period(speed: float) -> float:
    """Duration of one four-stroke cycle (720 deg) at ``speed`` [rad/s]."""
    return 4.0 * math.pi / speed
