"""Plain numpy/Python reference of one engine time step (the compiled loop's twin).

:class:`ReferenceEngine` advances the same :class:`~drivetrain.engine.assembly.EngineState` with the
same algorithm as ``_kernels.run_engine``, but built from the readable component modules: numpy
pipes (:mod:`.pipes`), the gas model (:mod:`.gas`), valves, crank drive, Wiebe, Woschni, throttle
and map lookups (:mod:`.turbocharger`), and scipy's ``brentq`` for the implicit orifice and
compressor flows instead of the kernel's Newton/Illinois iterations. Tests compare the two after a
number of steps; the benchmark uses it as the baseline. It does not record outputs.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from drivetrain.engine import _kernels as K
from drivetrain.engine.assembly import EngineState
from drivetrain.engine.combustion import Wiebe
from drivetrain.engine.heat_transfer import (
    motored_pressure,
    woschni_coefficient,
    woschni_constants,
    woschni_velocity,
)
from drivetrain.engine.manoeuvres import Manoeuvre
from drivetrain.engine.orifice import face_flow_bound, face_flow_reference
from drivetrain.engine.pipes import (
    face_states_reference,
    hllc_reference,
    initial_primitives,
    primitives_reference,
    update_reference,
)

DEG = 180.0 / math.pi


class ReferenceEngine:
    """Step an engine with the numpy reference implementation."""

    def __init__(self, engine, manoeuvre: Manoeuvre):
        self.engine = engine
        self.layout = engine.layout
        self.par = engine.parameters
        self.gas = self.par.gas
        self.manoeuvre = manoeuvre
        self.speed_t, self.speed_v, self.pedal_t, self.pedal_v = manoeuvre.arrays()

    # -- helpers ------------------------------------------------------------------------------
    def _omega(self, t: float) -> float:
        return float(np.interp(t, self.speed_t, self.speed_v))

    def _omega_dot(self, t: float) -> float:
        ts, vs = self.speed_t, self.speed_v
        if ts.size < 2 or t <= ts[0] or t >= ts[-1]:
            return 0.0
        j = int(np.searchsorted(ts, t, side="right")) - 1
        return float((vs[j + 1] - vs[j]) / (ts[j + 1] - ts[j]))

    def _gas_props(self, m: float, mb: float, t: float, volume: float):
        b = min(max(mb / m, 0.0), 1.0)
        r = float(self.gas.gas_constant(b))
        cp = float(self.gas.cp(t, b))
        return {"b": b, "r": r, "g": cp / (cp - r), "h": float(self.gas.h(t, b)),
                "p": m * r * t / volume, "t": t}

    def _temperature(self, e: float, b: float, guess: float) -> float:
        return float(self.gas.temperature_from_u(e, b, guess=guess))

    # -- run ------------------------------------------------------------------------------------
    def run(self, state: EngineState, steps: int) -> EngineState:
        """Advance ``state`` (a copy is returned) by ``steps`` time steps."""
        st = state.copy()
        lay, par, gas = self.layout, self.par, self.gas
        n_pipes = lay.pipe_int.shape[0]
        # initial primitives and temperatures (as the kernel does on entry)
        for p in range(n_pipes):
            sl = slice(int(lay.pipe_int[p, 0]), int(lay.pipe_int[p, 0] + lay.pipe_int[p, 1]))
            st.W[sl] = initial_primitives(st.U[sl], st.W[sl, 4], gas)
        for v in range(st.vol_state.shape[0]):
            m, mb, u = st.vol_state[v]
            st.vol_t[v] = self._temperature(u / m, min(max(mb / m, 0.0), 1.0), st.vol_t[v])
        for k in range(par.cylinders):
            m, mb, u = st.cyl_state[k]
            st.cyl_aux[k, K.A_T] = self._temperature(u / m, min(max(mb / m, 0.0), 1.0),
                                                     st.cyl_aux[k, K.A_T])
        theta = float(st.clock[1])
        self.phi = np.degrees(theta - lay.cyl_offset) % 720.0
        for _ in range(steps):
            self._step(st)
        return st

    def _step(self, st: EngineState) -> None:  # noqa: C901 - mirrors the kernel loop
        lay, par, gas = self.layout, self.par, self.gas
        n_cyl = par.cylinders
        n_paths = lay.n_paths
        cr = par.crank
        t, theta = float(st.clock[0]), float(st.clock[1])
        # 0D states at time n
        vol = [self._gas_props(st.vol_state[v, 0], st.vol_state[v, 1], st.vol_t[v],
                               lay.vol_real[v, 0])
               for v in range(st.vol_state.shape[0])]
        vol_acc = np.zeros((len(vol), 3))
        cyl_v = np.array([float(cr.volume(theta - lay.cyl_offset[k])) for k in range(n_cyl)])
        cyl = [self._gas_props(st.cyl_state[k, 0], st.cyl_state[k, 1], st.cyl_aux[k, K.A_T],
                               cyl_v[k])
               for k in range(n_cyl)]
        cyl_acc = np.zeros((n_cyl, 3))
        # time step
        omega = self._omega(t)
        dt = np.inf
        for p in range(n_pipes := lay.pipe_int.shape[0]):
            sl = lay.cells_of(lay.pipe_names[p])
            smax = float(np.max(np.abs(st.W[sl, 1]) + st.W[sl, 6]))
            dt = min(dt, lay.pipe_real[p, 0] / smax)
        dt *= self.engine.parameters.numerics.cfl
        dt = min(dt, par.numerics.max_crank_step / omega)
        if t < 0.0 < t + dt:
            dt = -t  # the record starts exactly at t = 0
        dt = min(dt, self.manoeuvre.duration - t)
        t_new = t + dt
        omega_new = self._omega(t_new)
        dtheta = 0.5 * dt * (omega + omega_new)
        theta_new = theta + dtheta
        dphi = dtheta * DEG
        pedal = float(np.interp(t, self.pedal_t, self.pedal_v))
        thr_cda = float(par.throttle.effective_area(st.tc_state[K.TS_THR]))
        omega_tc = float(st.tc_state[K.TS_OMEGA])
        p_amb, t_amb = par.ambient_pressure, par.ambient_temperature
        h_amb = float(gas.h(t_amb, 0.0))
        lift = np.array([[float(par.intake_valves.lift(self.phi[k])),
                          float(par.exhaust_valves.lift(self.phi[k]))] for k in range(n_cyl)])
        # pipe ends
        F_ends: dict[tuple[int, int], np.ndarray] = {}
        p_turb = 0.0
        tm = par.turbocharger.turbine
        for lk in range(lay.link_int.shape[0]):
            p, side, kind, target, path = (int(x) for x in lay.link_int[lk])
            i0, n = int(lay.pipe_int[p, 0]), int(lay.pipe_int[p, 1])
            i = i0 if side == 0 else i0 + n - 1
            sgn = -1.0 if side == 0 else 1.0
            if kind == K.LINK_WALL:
                w = st.W[i]
                F_ends[(p, side)] = np.array([0.0, w[2] + sgn * w[0] * w[6] * w[1], 0.0, 0.0])
                continue
            area = lay.pipe_real[p, 1]
            rho, u, pc, y, tc, gam, c, h = st.W[i, :8]
            r = float(gas.gas_constant(y))
            cpc = gam * r / (gam - 1.0)
            p_star = pc + sgn * rho * c * u
            z = c / area
            t0 = tc + 0.5 * u * u / cpc
            h0 = h + 0.5 * u * u
            compressible = True
            a_t = 0.0
            eta_t = 0.0
            n_red = 0.0
            if kind in (K.LINK_INTAKE, K.LINK_EXHAUST):
                side_state = cyl[target]
                alpha = dt * side_state["g"] * side_state["r"] * side_state["t"] / cyl_v[target]
                pv = side_state["p"]
                if kind == K.LINK_INTAKE:
                    vs, lf, reverse = par.intake_valves, lift[target, 0], p_star < pv
                else:
                    vs, lf, reverse = par.exhaust_valves, lift[target, 1], p_star >= pv
                cda = (vs.reference_area * float(vs.discharge_coefficient(lf, reverse))
                       if lf > 0.0 else 0.0)
            elif kind == K.LINK_TAIL:
                cp_amb = float(gas.cp(t_amb, 0.0))
                r_amb = float(gas.gas_constants[0])
                side_state = {"p": p_amb, "t": t_amb, "g": cp_amb / (cp_amb - r_amb),
                              "r": r_amb, "b": 0.0, "h": h_amb}
                alpha = 0.0
                cda = lay.link_real[lk, 0]
            else:
                side_state = vol[target]
                alpha = (dt * side_state["g"] * side_state["r"] * side_state["t"]
                         / lay.vol_real[target, 0])
                if kind == K.LINK_JUNCTION:
                    cda, compressible = area, False
                elif kind == K.LINK_THROTTLE:
                    cda = thr_cda
                else:
                    n_red = omega_tc / math.sqrt(t0)
                    a_map, eta_t = tm.lookup(n_red, float(st.tc_state[K.TS_ER0 + path]))
                    a_t = a_map / n_paths
                    cda = a_t + st.tc_state[K.TS_WG] * par.turbocharger.wastegate_area / n_paths
            pv, tv, gv, rv = (side_state[k] for k in ("p", "t", "g", "r"))
            q = face_flow_reference(cda, area, compressible, p_star, z, rho, t0, gam, r,
                                    pv, tv, gv, rv, alpha)
            p_face = max(p_star - z * q, 1e-3 * pc)
            if q >= 0.0:
                rho_f, h0t, yt = rho, h0, y
            else:
                rho_f, h0t, yt = p_face / (rv * tv), side_state["h"], side_state["b"]
            g = sgn * q / area
            F_ends[(p, side)] = np.array([g, g * g / rho_f + p_face, g * h0t, g * yt])
            e_in = q * h0t
            if kind == K.LINK_TURBINE:
                if q > 0.0 and cda > 0.0:
                    mt = q * a_t / cda
                    p_up0 = p_face + q * q / (2.0 * rho * area * area)
                    er = max(p_up0 / (pv + alpha * q), 1.0)
                    st.tc_state[K.TS_ER0 + path] = er
                    cp0 = float(gas.cp(t0, y))
                    gm = cp0 / (cp0 - r)
                    dh_s = float(gas.h(t0, y) - gas.h(t0 * (1.0 / er) ** ((gm - 1.0) / gm), y))
                    pt = mt * eta_t * dh_s
                    e_in -= pt
                    p_turb += pt
                else:
                    st.tc_state[K.TS_ER0 + path] = 1.0
            if kind in (K.LINK_INTAKE, K.LINK_EXHAUST):
                cyl_acc[target] += (q, q * yt, e_in)
            elif kind != K.LINK_TAIL:
                vol_acc[target] += (q, q * yt, e_in)
        # compressor
        cm = par.turbocharger.compressor
        m_prev = float(st.tc_state[K.TS_MCOMP])
        p01 = p_amb - par.air_filter_loss * (m_prev / par.air_filter_reference_flow) ** 2
        v0 = vol[K.V_COMP_OUT]
        alpha0 = dt * v0["g"] * v0["r"] * v0["t"] / lay.vol_real[K.V_COMP_OUT, 0]
        sq = math.sqrt(t_amb / cm.reference_temperature)
        speed = omega_tc / sq
        scale = (p01 / cm.reference_pressure) / sq

        def flow(m: float) -> float:
            return cm.lookup(speed, (v0["p"] + alpha0 * m) / p01)[0] * scale

        m_hi = flow(0.0)
        if m_hi <= 0.0:
            m_c = 0.0
        elif m_hi - flow(m_hi) <= 0.0:
            m_c = m_hi
        else:
            m_c = brentq(lambda m: m - flow(m), 0.0, m_hi, xtol=1e-16, rtol=1e-13)
        pr_c = (v0["p"] + alpha0 * m_c) / p01
        eta_c = cm.lookup(speed, pr_c)[1]
        cp_a = float(gas.cp(t_amb, 0.0))
        g_a = cp_a / (cp_a - gas.gas_constants[0])
        dh_s = float(gas.h(t_amb * pr_c ** ((g_a - 1.0) / g_a), 0.0)) - h_amb
        eta_cc = max(eta_c, 0.05)
        h02 = h_amb + (dh_s / eta_cc if pr_c >= 1.0 else dh_s * eta_cc)
        p_comp = m_c * (h02 - h_amb)
        vol_acc[K.V_COMP_OUT] += (m_c, 0.0, m_c * h02)
        st.tc_state[K.TS_MCOMP] = m_c
        # intercooler
        va, vb = vol[K.V_COMP_OUT], vol[K.V_IC_OUT]
        a_ic = par.intercooler.effective_area
        alpha_a = dt * va["g"] * va["r"] * va["t"] / lay.vol_real[K.V_COMP_OUT, 0]
        alpha_b = dt * vb["g"] * vb["r"] * vb["t"] / lay.vol_real[K.V_IC_OUT, 0]
        if va["p"] >= vb["p"]:
            q_ic = face_flow_bound(a_ic, 1.0, va["p"] / (va["r"] * va["t"]), va["p"] - vb["p"],
                                   alpha_a + alpha_b, False)
            t_out = va["t"] - par.intercooler.effectiveness * (
                va["t"] - par.intercooler.coolant_temperature)
            h_out = float(gas.h(t_out, va["b"]))
            vol_acc[K.V_COMP_OUT] -= (q_ic, q_ic * va["b"], q_ic * va["h"])
            vol_acc[K.V_IC_OUT] += (q_ic, q_ic * va["b"], q_ic * h_out)
        else:
            q_ic = face_flow_bound(a_ic, 1.0, vb["p"] / (vb["r"] * vb["t"]), vb["p"] - va["p"],
                                   alpha_a + alpha_b, False)
            vol_acc[K.V_IC_OUT] -= (q_ic, q_ic * vb["b"], q_ic * vb["h"])
            vol_acc[K.V_COMP_OUT] += (q_ic, q_ic * vb["b"], q_ic * vb["h"])
        # pipes
        limiter = lay.limiter
        for p in range(n_pipes):
            sl = lay.cells_of(lay.pipe_names[p])
            n = sl.stop - sl.start
            dx, _, diameter, wall_t, fr, ht, rough = lay.pipe_real[p]
            wl, wr = face_states_reference(st.W[sl], dt, dx, limiter, gas)
            F = np.zeros((n + 1, 4))
            F[0] = F_ends[(p, 0)]
            F[-1] = F_ends[(p, 1)]
            F[1:-1] = hllc_reference(wr[:-1], wl[1:])
            # update_reference takes the relative roughness; invert the stored Haaland term
            rel = 3.7 * rough ** (1.0 / 1.11) if rough > 0.0 else 0.0
            st.U[sl], _ = update_reference(st.U[sl], st.W[sl], F, dt, dx, diameter, wall_t, fr,
                                           ht, rel, gas)
        # volumes
        for v in range(st.vol_state.shape[0]):
            st.vol_state[v] += dt * vol_acc[v]
            m, mb, u = st.vol_state[v]
            st.vol_t[v] = self._temperature(u / m, min(max(mb / m, 0.0), 1.0), st.vol_t[v])
        # cylinders
        mean_speed = cr.stroke * omega / math.pi
        lam = par.combustion.air_fuel_equivalence
        lam_c = min(lam, 1.0)
        wb = par.combustion.wiebe
        wh = par.wall_heat
        ap = cr.piston_area
        for k in range(n_cyl):
            aux = st.cyl_aux[k]
            th1 = theta_new - lay.cyl_offset[k]
            phi_old = self.phi[k]
            s0 = float(cr.piston_position(theta - lay.cyl_offset[k]))
            s1 = float(cr.piston_position(th1))
            v0c, v1c = cyl_v[k], float(cr.volume(th1))
            dv0 = float(cr.dvolume_dtheta(theta - lay.cyl_offset[k])) * omega
            dv1 = float(cr.dvolume_dtheta(th1)) * omega_new
            m0, mb0, u0 = st.cyl_state[k]
            t0c, p0 = aux[K.A_T], cyl[k]["p"]
            soc = aux[K.A_SOC]
            psi_old = (phi_old - soc) % 720.0
            burn = Wiebe(start=0.0, duration=wb.duration, a=wb.a, m=wb.m)
            if psi_old + dphi >= 720.0:
                x_old, psi_new = 0.0, psi_old + dphi - 720.0
            else:
                x_old, psi_new = float(burn.burned_fraction(psi_old)), psi_old + dphi
            dxb = float(burn.burned_fraction(psi_new)) - x_old
            dmf = aux[K.A_MF] * dxb
            q_comb = lam_c * gas.lower_heating_value * dmf
            m1 = m0 + dt * cyl_acc[k, 0] + dmf
            mb1 = mb0 + dt * cyl_acc[k, 1] + (1.0 + lam_c * gas.afr_stoich) * dmf
            c1, c2 = woschni_constants(lift[k, 0] > 0.0 or lift[k, 1] > 0.0, psi_old,
                                       (par.exhaust_valves.opens - soc) % 720.0)
            p_mot = motored_pressure(aux[K.A_PIVC], aux[K.A_VIVC], v0c,
                                     wh.polytropic_exponent) if c2 > 0.0 else p0
            w = woschni_velocity(mean_speed, c1, c2, cr.displacement, aux[K.A_TIVC],
                                 aux[K.A_PIVC], aux[K.A_VIVC], p0, p_mot)
            hw = wh.multiplier * float(woschni_coefficient(cr.bore, p0, t0c, w))

            def wall(temp: float, s: float, hw: float = hw) -> float:
                a_liner = math.pi * cr.bore * (s + cr.clearance_volume / ap)
                return hw * (wh.head_area_factor * ap * (temp - wh.head_temperature)
                             + wh.piston_area_factor * ap * (temp - wh.piston_temperature)
                             + a_liner * (temp - wh.liner_temperature))
            qw0 = wall(t0c, s0)
            rate0 = -p0 * dv0 - qw0
            sources = dt * cyl_acc[k, 2] + q_comb
            u_star = u0 + sources + dt * rate0
            b1 = min(max(mb1 / m1, 0.0), 1.0)
            r1 = float(gas.gas_constant(b1))
            cp_g, h_g = float(gas.cp(t0c, b1)), float(gas.h(t0c, b1))
            t_star = t0c - (h_g - r1 * t0c - u_star / m1) / (cp_g - r1)
            p1 = m1 * r1 * t_star / v1c
            qw1 = wall(t_star, s1)
            u1 = u0 + sources + 0.5 * dt * (rate0 - p1 * dv1 - qw1)
            t1 = self._temperature(u1 / m1, b1, t_star)
            st.cyl_state[k] = (m1, mb1, u1)
            aux[K.A_T] = t1
            phi1 = phi_old + dphi
            self.phi[k] = phi1 - 720.0 if phi1 >= 720.0 else phi1
            aux[K.A_WORK] += 0.5 * dt * (p0 * dv0 + p1 * dv1)
            aux[K.A_QW] += 0.5 * dt * (qw0 + qw1)
            aux[K.A_FUEL_BURNED] += dmf
            aux[K.A_XB] += dxb
            p_new = m1 * r1 * t1 / v1c
            aux[K.A_PMAX] = max(aux[K.A_PMAX], p_new)
            d = (par.intake_valves.closes - phi_old) % 720.0
            if 0.0 < d <= dphi:
                air = max(m1 - mb1, 0.0)
                aux[K.A_AIR] = air
                aux[K.A_RESID] = b1
                aux[K.A_MF] = air / (lam * gas.afr_stoich)
                aux[K.A_PIVC], aux[K.A_VIVC], aux[K.A_TIVC] = p_new, v1c, t1
                retard = par.combustion.start_retard_per_pressure * (
                    p_new - par.combustion.retard_reference_pressure)
                aux[K.A_SOC] = par.combustion.wiebe.start % 720.0 + max(retard, 0.0)
                aux[K.A_PMAX_LAST] = aux[K.A_PMAX]
                aux[K.A_PMAX] = aux[K.A_WORK] = aux[K.A_QW] = 0.0
                aux[K.A_FUEL_BURNED] = aux[K.A_XB] = 0.0
        # turbocharger shaft and controllers
        tc = par.turbocharger
        inertia = tc.inertia * (self.manoeuvre.settle_inertia if t < 0.0 else 1.0)
        p_fric = tc.friction_power * (omega_tc / tc.reference_speed) ** 2
        e_kin = max(0.5 * inertia * omega_tc**2 + dt * (p_turb - p_comp - p_fric),
                    0.5 * inertia * tc.minimum_speed**2)
        st.tc_state[K.TS_OMEGA] = math.sqrt(2.0 * e_kin / inertia)
        ctrl = tc.controller
        p_target = ctrl.target(pedal, omega, p_amb)
        if pedal <= ctrl.pedal_start:
            u_cmd = 1.0
            st.tc_state[K.TS_INT] = ((1.0 - ctrl.feedforward) / ctrl.integral_gain
                                     if ctrl.integral_gain > 0.0 else 0.0)
        else:
            err = vol[K.V_IC_OUT]["p"] - p_target
            u_cmd = (ctrl.feedforward + ctrl.proportional_gain * err
                     + ctrl.integral_gain * st.tc_state[K.TS_INT])
            if (0.0 < u_cmd < 1.0) or (u_cmd >= 1.0 and err < 0.0) or (u_cmd <= 0.0
                                                                         and err > 0.0):
                st.tc_state[K.TS_INT] += err * dt
            u_cmd = min(max(u_cmd, 0.0), 1.0)
        st.tc_state[K.TS_WG] += dt / ctrl.time_constant * (u_cmd - st.tc_state[K.TS_WG])
        thr_target = float(par.throttle.opening(pedal))
        st.tc_state[K.TS_THR] += dt / par.throttle.time_constant * (
            thr_target - st.tc_state[K.TS_THR])
        st.clock[0], st.clock[1] = t_new, theta_new
        for p in range(n_pipes):
            sl = lay.cells_of(lay.pipe_names[p])
            st.W[sl] = primitives_reference(st.U[sl], st.W[sl], gas, K.T_TOL_STEP)
