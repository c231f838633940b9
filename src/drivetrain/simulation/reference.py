"""The plain numpy right-hand side: the readable reference of the compiled kernel.

Same equations as :mod:`drivetrain.simulation._kernels` (see :mod:`drivetrain.simulation.model`),
written with the network's dense matrices, :class:`drivetrain.tires.MagicFormula` and
:class:`drivetrain.chassis.LongitudinalVehicle`. The tests compare both; the benchmark integrates
this one with :func:`scipy.integrate.solve_ivp` as the baseline. It also accepts a callable torque
``T(t, omega_crank)`` exactly (evaluated at every stage). The non-linear springs follow the same
laws in the element modes given (:class:`drivetrain.network.Spring`; the reference does not
switch modes: it is the right-hand side between two events), the friction deflections, the
energy ledger and a driven node included.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from drivetrain.tires import regularised_slip

__all__ = ["ReferenceRHS", "axle_load_and_forces"]


def axle_load_and_forces(model: Any, y: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Driven-axle load [N], tire forces [N] and slips of state ``y``: eq. (5) generalised,
    ``F_load = A(v) + B sum_i F(s_i, F_load / n)``, solved by Newton's method."""
    m, n = model.m, model.n
    w = y[m:m + n]
    v = float(y[m + n])
    if model.nu:
        slip = relaxed_slip(model, model.radius * (model.wheel_map @ w), v,
                            y[m + n + 1:m + n + 1 + model.nu])
    else:
        slip = regularised_slip(model.wheel_map @ w, v, model.radius, model.floor)
    veh = model.vehicle
    a_load, b_load = veh.load_coefficients(v)
    nd = float(veh.n_driven)
    tire = model.tire
    load = max(a_load, 0.0)
    for _ in range(50):
        evals = [tire.force_scalar(float(s), load / nd) for s in slip]
        total = sum(e[0] for e in evals)
        dsum = sum(e[2] for e in evals)
        new = max(load - (load - a_load - b_load * total) / (1.0 - b_load * dsum / nd), 0.0)
        if abs(new - load) <= 1e-13 * (abs(load) + 1.0):
            load = new
            break
        load = new
    forces = np.array([tire.force_scalar(float(s), load / nd)[0] for s in slip])
    return float(load), forces, slip


def tread_rate(model: Any, rw: np.ndarray, v: float, u: np.ndarray) -> np.ndarray:
    """``du/dt = (r omega - v) - |v| u / sigma`` (Pacejka's first-order relaxation)."""
    return (rw - v) - abs(v) * u / model.relaxation[0]


def relaxed_slip(model: Any, rw: np.ndarray, v: float, u: np.ndarray) -> np.ndarray:
    """``(u + tau f(|v|) du/dt) / sigma`` with ``f = (1 + cos(pi |v| / V_low)) / 2`` below
    ``V_low``, 0 above."""
    sigma, tau, low = model.relaxation
    fade = 0.5 * (1.0 + np.cos(np.pi * abs(v) / low)) if abs(v) < low else 0.0
    return (u + tau * fade * tread_rate(model, rw, v, u)) / sigma


class ReferenceRHS:
    """``f(t, y)`` of a :class:`~drivetrain.simulation.model.DrivetrainModel` in numpy.

    Parameters
    ----------
    model
        The model.
    torque
        A :class:`~drivetrain.simulation.torque.TorqueInput` (table or callable).
    modes
        The modes of the backlash, friction and curve elements (default: those of the first
        state).
    """

    def __init__(self, model: Any, torque: Any, modes: np.ndarray | None = None) -> None:
        self.model = model
        self.torque = torque
        self.modes = None if modes is None else np.asarray(modes, dtype=int)
        self.n_calls = 0

    def capacity(self, fr: Any, t: float, w: np.ndarray) -> tuple[float, float, float]:
        """``(T_k, dT_k/dt of the table, dT_k/domega)`` of friction ``fr`` at ``t``."""
        times = np.asarray(fr.times, dtype=float)
        caps = np.asarray(fr.capacity, dtype=float)
        cap = float(np.interp(t, times, caps))
        slope = 0.0
        if times.size > 1 and times[0] <= t < times[-1]:
            i = int(np.searchsorted(times, t, side="right") - 1)
            slope = float((caps[i + 1] - caps[i]) / (times[i + 1] - times[i]))
        dom = 0.0
        if fr.kappa:
            om = float(self.model.network.node_map(fr.speed_node) @ w)
            cap += fr.kappa * om * om
            dom = 2.0 * fr.kappa * om
        return cap, slope, dom

    def spring_torques(self, t: float, y: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Torque of every spring: ``c z + d dz/dt`` or its non-linear law in the modes."""
        model = self.model
        m, n = model.m, model.n
        z = y[:m]
        tau = model.stiffness * z + model.damping * rate
        if self.modes is None:
            self.modes = model.start_modes(y, t)
        if model.n_modes == 0:
            return tau
        modes = self.modes
        names = model.network.spring_names
        w = y[m:m + n]
        for e, name in enumerate(model.lash_springs):
            k = names.index(name)
            spring = model.springs[k]
            b = 0.5 * spring.lash
            md = modes[e]
            tau[k] = 0.0 if md == 0 else (spring.stiffness * (z[k] - md * b)
                                          + spring.damping * rate[k])
        friction = {}
        for j, name in enumerate(model.friction_springs):
            k = names.index(name)
            spring = model.springs[k]
            fr = spring.friction
            md = modes[model.n_lash + j]
            if md == 0:
                kf, df = ((spring.stiffness, spring.damping) if fr.series
                          else (fr.stiffness, 0.0))
                friction[name] = kf * y[m + n + 1 + model.nu + j] + df * rate[k]
            else:
                friction[name] = md * self.capacity(fr, t, w)[0]
            if fr.series:
                tau[k] = friction[name]
        for c, name in enumerate(model.curve_springs):
            k = names.index(name)
            spring = model.springs[k]
            angle = spring.curve_angle or (-1.0, 1.0)
            torque = spring.curve_torque or (-spring.stiffness, spring.stiffness)
            seg = int(modes[model.n_lash + model.n_fric + c])
            tau[k] = (_segment(angle, torque, seg, z[k]) + spring.damping * rate[k]
                      + friction.get(name, 0.0))
        return tau

    def __call__(self, t: float, y: np.ndarray) -> np.ndarray:
        self.n_calls += 1
        model = self.model
        m, n = model.m, model.n
        w = y[m:m + n]
        wp = float(model.driver.speed(t)) if model.driver is not None else 0.0
        rate = model.G @ w + model.drive_map * wp
        tau = self.spring_torques(t, y, rate)
        omega_e = float(model.k_eng @ w)
        t_eng = float(self.torque(t, omega_e))
        gen = -model.G.T @ tau + model.k_eng * t_eng
        dv = 0.0
        forces = np.zeros(len(model.wheel_nodes))
        if model.wheel_nodes:
            _, forces, _ = axle_load_and_forces(model, y)
            gen = gen - model.radius * (model.wheel_map.T @ forces)
            total = float(np.sum(forces))
        else:
            total = 0.0
        if model.has_vehicle:
            dv = float(model.vehicle.acceleration(total, y[m + n]))
        dw = model.minv @ gen
        modes = self.modes
        assert modes is not None  # set by spring_torques
        names = model.network.spring_names
        de = np.zeros(model.n_fric)
        for j, name in enumerate(model.friction_springs):
            k = names.index(name)
            spring = model.springs[k]
            fr = spring.friction
            md = modes[model.n_lash + j]
            kf, df = (spring.stiffness, spring.damping) if fr.series else (fr.stiffness, 0.0)
            if md == 0:
                de[j] = rate[k]
            else:
                cap, slope, dom = self.capacity(fr, t, w)
                if df > 0.0:
                    de[j] = (md * cap - kf * y[m + n + 1 + model.nu + j]) / df
                else:
                    acc = float(model.network.node_map(fr.speed_node) @ dw) if fr.kappa else 0.0
                    de[j] = md * (slope + dom * acc) / kf
        du: np.ndarray | list[float] = []
        if model.nu:
            du = tread_rate(model, model.radius * (model.wheel_map @ w), float(y[m + n]),
                            y[m + n + 1:m + n + 1 + model.nu])
        ledger: list[float] = []
        if model.n_led:
            ledger = self.ledger(t, y, rate, tau, de, forces, t_eng, wp)
        return np.concatenate([rate, dw, [dv], du, de, ledger])

    def ledger(self, t: float, y: np.ndarray, rate: np.ndarray, tau: np.ndarray,
               de: np.ndarray, forces: np.ndarray, t_eng: float, wp: float) -> list[float]:
        """The ledger rates [W] (:func:`drivetrain.simulation._kernels.ledger_rates`)."""
        model = self.model
        m, n = model.m, model.n
        w = y[m:m + n]
        modes = self.modes
        assert modes is not None
        names = model.network.spring_names
        p_in = t_eng * float(model.k_eng @ w) + float(model.drive_map @ tau) * wp
        clutch = {names.index(s) for s in model.friction_springs
                  if model.springs[names.index(s)].friction.series}
        p_d = 0.0
        for k, spring in enumerate(model.springs):
            if k in clutch:
                continue
            if spring.lash > 0.0:
                e = model.lash_springs.index(spring.name)
                over = abs(y[k]) - 0.5 * spring.lash
                if modes[e] != 0:
                    p_d += spring.damping * rate[k] ** 2
                elif over > 0.0 and np.sign(y[k]) * rate[k] < 0.0:  # moving away only
                    p_d -= spring.stiffness * over * np.sign(y[k]) * rate[k]
            else:
                p_d += spring.damping * rate[k] ** 2
        slider, sdamp = [], []
        for j, name in enumerate(model.friction_springs):
            k = names.index(name)
            spring = model.springs[k]
            df = spring.damping if spring.friction.series else 0.0
            md = modes[model.n_lash + j]
            sdamp.append(df * de[j] ** 2)
            cap = self.capacity(spring.friction, t, w)[0]
            slider.append(0.0 if md == 0 else md * cap * (rate[k] - de[j]))
        p_x = 0.0
        if model.wheel_nodes:
            v = float(y[m + n])
            p_x += float(forces @ (model.radius * (model.wheel_map @ w) - v))
        if model.has_vehicle:
            veh = model.vehicle
            v = float(y[m + n])
            p_x += (veh.drag(v) + veh.rolling(v) + veh.climbing()) * v
        return [p_in, p_d, p_x, *slider, *sdamp]


def _segment(angle: Any, torque: Any, seg: int, z: float) -> float:
    """The line of segment ``seg`` of the piecewise-linear curve at ``z`` (extended)."""
    a = np.asarray(angle, dtype=float)
    t = np.asarray(torque, dtype=float)
    return float(t[seg] + (t[seg + 1] - t[seg]) * (z - a[seg]) / (a[seg + 1] - a[seg]))
