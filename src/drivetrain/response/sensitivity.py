"""Exact sensitivities of forced-response amplitudes, measure ranking by amplitude, "how much".

For the chain, ``Z(Omega, p) q = k_e F`` with ``Z = C - Omega^2 M + i Omega D`` and the spring
torque ``T = (c_k + i Omega d_k) g_k^T q = a^T q``. Differentiating directly,

.. math::  \\frac{\\partial T}{\\partial p} = -\\lambda^T \\frac{\\partial Z}{\\partial p} q
           + \\frac{\\partial a^T}{\\partial p} q, \\qquad Z^T \\lambda = a

(adjoint form: one extra solve per speed for all parameters; ``Z`` is complex symmetric, so no
conjugate), and

.. math::  \\frac{\\partial \\ln |T|}{\\partial \\ln p}
           = p\\, \\frac{\\operatorname{Re}(\\bar T\\, \\partial T / \\partial p)}{|T|^2} .

``dZ/dp``: a stiffness ``c_k`` gives ``g_k g_k^T`` (plus ``beta g_k g_k^T`` of Rayleigh damping
and the eigen-derivative of modal damping at fixed ``zeta_i`` per mode,
:func:`~drivetrain.response.damping.modal_damping_derivative`), an inertia ``j_l`` gives
``-Omega^2 h_l h_l^T`` (plus ``alpha`` and modal terms), a damper ``d_k`` gives
``i Omega g_k g_k^T``, a modal ratio ``zeta_i`` gives ``i Omega M v_i 2 omega_i v_i^T M``.
At a peak ``d|T|/d Omega = 0``, so the derivative of the band maximum is the derivative at the
speed of the maximum (the speed grid holds the refined peaks).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.response.damping import modal_damping_derivative
from drivetrain.response.excitation import Excitation, parse_excitation
from drivetrain.response.harmonic import rpm_to_omega
from drivetrain.results import DatasetResult

if TYPE_CHECKING:
    from drivetrain.response.system import ChainSystem
    from drivetrain.vehicles import Vehicle

__all__ = ["AmplitudeMeasureRanking", "AmplitudeSensitivity", "AmplitudeTarget",
           "amplitude_sensitivities", "parameter_derivatives", "rank_by_amplitude",
           "required_amplitude_variation"]


def parameter_derivatives(system: ChainSystem, parameters: Sequence[str] | None = None
                          ) -> tuple[list[str], list[str], np.ndarray, np.ndarray, np.ndarray,
                                     np.ndarray]:
    """Names, kinds, values and ``dM/dp``, ``dC/dp``, ``dD/dp`` (each ``(P, n, n)``).

    Parameter names: spring ``c1`` (stiffness), inertia ``j1``, damper ``c1.damping`` (with
    element dampers), ``zeta[3]`` (modal ratio of mode 3, with modal damping), ``rayleigh.alpha``
    and ``rayleigh.beta``.
    """
    net = system.network
    model = system.damping
    n = net.n_dofs
    names: list[str] = []
    kinds: list[str] = []
    values: list[float] = []
    dm: list[np.ndarray] = []
    dc: list[np.ndarray] = []
    zero = np.zeros((n, n))
    for k, spring in enumerate(net.springs):
        names.append(spring.name)
        kinds.append("stiffness")
        values.append(spring.stiffness)
        dm.append(zero)
        dc.append(net.spring_outer[k])
    for l_, inertia in enumerate(net.inertias):
        names.append(inertia.name)
        kinds.append("inertia")
        values.append(inertia.inertia)
        dm.append(net.inertia_outer[l_])
        dc.append(zero)
    n_cm = len(names)
    dm_a = np.array(dm)
    dc_a = np.array(dc)
    dd_a = np.zeros_like(dm_a)
    if model.modal:
        dd_a = dd_a + modal_damping_derivative(system.mass, system.stiffness, system.zetas,
                                               dm_a, dc_a)
    if model.rayleigh is not None:
        alpha, beta = model.rayleigh
        dd_a = dd_a + alpha * dm_a + beta * dc_a
    extra_dd: list[np.ndarray] = []
    if model.elements:
        for k, spring in enumerate(net.springs):
            names.append(f"{spring.name}.damping")
            kinds.append("damping")
            values.append(spring.damping)
            extra_dd.append(net.spring_outer[k])
    if model.modal:
        from drivetrain.modal.solve import eigh_generalized

        omega2, shapes = eigh_generalized(system.stiffness, system.mass, net.rigid_body_modes)
        mv = system.mass @ shapes
        for i in range(n):
            names.append(f"zeta[{i + 1}]")
            kinds.append("modal damping")
            values.append(float(system.zetas[i]))
            extra_dd.append(2.0 * math.sqrt(max(omega2[i], 0.0)) * np.outer(mv[:, i], mv[:, i]))
    if model.rayleigh is not None:
        for label, mat in (("alpha", system.mass), ("beta", system.stiffness)):
            names.append(f"rayleigh.{label}")
            kinds.append("rayleigh")
            values.append(model.rayleigh[0 if label == "alpha" else 1])
            extra_dd.append(mat)
    n_extra = len(extra_dd)
    dm_all = np.concatenate([dm_a, np.zeros((n_extra, n, n))])
    dc_all = np.concatenate([dc_a, np.zeros((n_extra, n, n))])
    dd_all = np.concatenate([dd_a, np.array(extra_dd).reshape(n_extra, n, n)])
    assert len(names) == n_cm + n_extra
    if parameters is not None:
        idx = _selection(names, parameters)
        names = [names[i] for i in idx]
        kinds = [kinds[i] for i in idx]
        values = [values[i] for i in idx]
        dm_all, dc_all, dd_all = dm_all[idx], dc_all[idx], dd_all[idx]
    return names, kinds, np.array(values), dm_all, dc_all, dd_all


def _selection(names: list[str], parameters: Sequence[str]) -> list[int]:
    """Indices of ``parameters`` among ``names``; an unknown one is a ParameterError."""
    wanted = list(parameters)
    missing = [p for p in wanted if p not in names]
    if missing:
        raise ParameterError(f"no such parameter; parameters: {', '.join(names)}",
                             key="parameters", value=missing[0])
    return [names.index(p) for p in wanted]


def torque_derivatives(system: ChainSystem, element: str, omega: np.ndarray,
                       force: np.ndarray, parameters: Sequence[str] | None = None
                       ) -> tuple[list[str], list[str], np.ndarray, np.ndarray, np.ndarray]:
    """``T`` (S,) and ``dT/dp`` (S, P) of spring ``element`` at frequencies ``omega`` for
    torque phasors ``force`` (adjoint form, see the module docstring)."""
    net = system.network
    if element not in net.spring_names:
        raise ParameterError(f"no such spring; springs: {', '.join(net.spring_names)}",
                             key="element", value=element)
    k = net.spring_names.index(element)
    names, kinds, values, dm, dc, dd = parameter_derivatives(system, parameters)
    w = np.asarray(omega, dtype=float)
    z = system.dynamic_matrix(w)
    q = np.linalg.solve(z, (np.asarray(force, dtype=complex)[:, None]
                            * system.force)[..., None])[..., 0]
    g = net.twist_map[k]
    coef = net.stiffness[k] + 1j * w * system.spring_damping[k]
    a = coef[:, None] * g[None, :]
    lam = np.linalg.solve(np.swapaxes(z, -1, -2), a[..., None])[..., 0]
    twist = q @ g
    torque = coef * twist
    # dZ_p q for every p: (S, P, n)
    dzq = (np.einsum("pij,sj->spi", dc, q) - (w**2)[:, None, None] * np.einsum(
        "pij,sj->spi", dm, q) + 1j * w[:, None, None] * np.einsum("pij,sj->spi", dd, q))
    dt = -np.einsum("si,spi->sp", lam, dzq)
    beta = system.damping.rayleigh[1] if system.damping.rayleigh is not None else 0.0
    for p, name in enumerate(names):
        # explicit terms of T = (c_k + i Omega (d_k + beta c_k)) g_k^T q (system.spring_dampers)
        if name == element:
            dt[:, p] += (1.0 + 1j * w * beta) * twist
        elif name == f"{element}.damping":
            dt[:, p] += 1j * w * twist
        elif name == "rayleigh.beta":
            dt[:, p] += 1j * w * net.stiffness[k] * twist
    return names, kinds, values, torque, dt


def state_space_torque_derivatives(system: Any, element: str, omega: np.ndarray,
                                   force: np.ndarray, rpm: np.ndarray,
                                   parameters: Sequence[str] | None = None
                                   ) -> tuple[list[str], list[str], np.ndarray, np.ndarray,
                                              np.ndarray]:
    """``T`` and ``dT/dp`` of spring ``element`` for the linearised full model.

    With ``Y = (i Omega I - A)^{-1} b F`` and ``T = a^T Y`` (``a``: ``c_k`` on the twist
    ``z_k``, ``d_k g_k`` on the speeds), ``dT/dp = lambda^T (dA/dp Y + db/dp F) + da^T/dp Y``
    with ``(i Omega I - A)^T lambda = a``. The steady operating point (speeds, tire slip, road
    grade) does not depend on stiffness, damping or inertia at a given engine speed and mean
    torque, so the tire and vehicle rows of ``A`` are held exactly. ``dA/dc_k`` has the column
    ``-M^{-1} g_k`` in the ``(w, z_k)`` block; ``dA/dd_k`` the block ``-M^{-1} g_k g_k^T`` in
    ``(w, w)``; an inertia changes ``M^{-1}``: ``d(M^{-1}) = -M^{-1} h h^T M^{-1}``, so
    ``dA_w = -M^{-1} h h^T A_w`` and ``db_w = -M^{-1} h h^T b_w`` (plus the modal-damping
    eigen-derivative of the free network when modal damping acts).
    """
    model = system.model
    net = system.network
    if element not in net.spring_names:
        raise ParameterError(f"no such spring; springs: {', '.join(net.spring_names)}",
                             key="element", value=element)
    k = net.spring_names.index(element)
    zs, ws, _ = model.slices()
    n = net.n_dofs
    ny = model.ny
    minv = model.minv
    a_all = system.jacobian_at(rpm)  # (S, ny, ny)
    w = np.asarray(omega, dtype=float)
    zmat = 1j * w[:, None, None] * np.eye(ny) - a_all
    rhs = np.asarray(force, dtype=complex)[:, None] * system.input
    y = np.linalg.solve(zmat, rhs[..., None])[..., 0]
    out = np.zeros(ny)
    out[zs.start + k] = net.stiffness[k]
    dvec = np.zeros(ny, dtype=complex)
    dvec[ws] = system.spring_damping[k] * net.twist_map[k]
    a_vec = out + dvec
    lam = np.linalg.solve(np.swapaxes(zmat, -1, -2), np.broadcast_to(a_vec, y.shape)[..., None]
                          )[..., 0]
    torque = y @ a_vec
    model_spec = system.damping
    names: list[str] = []
    kinds: list[str] = []
    values: list[float] = []
    derivs: list[np.ndarray] = []  # (S,) complex dT/dp
    free = net.without_damping()
    m_free, c_free = free.mass_matrix(), free.stiffness_matrix()
    modal_dd = None
    if model_spec.modal:
        zetas = system.zetas  # per mode of the free network, held fixed
        zeros = np.zeros((n, n))
        dm = np.array([zeros] * len(net.springs) + list(net.inertia_outer))
        dc = np.array(list(net.spring_outer) + [zeros] * len(net.inertias))
        modal_dd = modal_damping_derivative(m_free, c_free, zetas, dm, dc)
    ray = model_spec.rayleigh
    for i, spring in enumerate(net.springs):
        da_y = np.zeros_like(y)
        da_y[:, ws] = -(minv @ net.twist_map[i])[None, :] * y[:, zs.start + i][:, None]
        extra = np.zeros((n, n))
        if modal_dd is not None:
            extra = extra + modal_dd[i]
        if ray is not None:
            extra = extra + ray[1] * net.spring_outer[i]
        if np.any(extra):
            da_y[:, ws] -= y[:, ws] @ (minv @ extra).T
        dt = np.einsum("si,si->s", lam, da_y)
        if i == k:  # explicit terms of T = c_k z_k + (d_k + beta c_k) g_k^T w
            dt = dt + y[:, zs.start + i]
            if ray is not None:
                dt = dt + ray[1] * (y[:, ws] @ net.twist_map[i])
        names.append(spring.name)
        kinds.append("stiffness")
        values.append(spring.stiffness)
        derivs.append(dt)
    for l_, inertia in enumerate(net.inertias):
        h = net.inertia_map[l_]
        mh = minv @ h
        aw = a_all[:, ws, :]  # (S, n, ny)
        da_y = np.zeros_like(y)
        da_y[:, ws] = -mh[None, :] * (np.einsum("i,sij,sj->s", h, aw, y))[:, None]
        extra = np.zeros((n, n))
        if modal_dd is not None:
            extra = extra + modal_dd[len(net.springs) + l_]
        if ray is not None:
            extra = extra + ray[0] * net.inertia_outer[l_]
        if np.any(extra):
            da_y[:, ws] -= y[:, ws] @ (minv @ extra).T
        db = np.zeros_like(y)
        db[:, ws] = -mh[None, :] * (h @ system.input[ws]) * np.asarray(force)[:, None]
        dt = np.einsum("si,si->s", lam, da_y + db)
        names.append(inertia.name)
        kinds.append("inertia")
        values.append(inertia.inertia)
        derivs.append(dt)
    if model_spec.elements:
        for i, spring in enumerate(net.springs):
            g = net.twist_map[i]
            da_y = np.zeros_like(y)
            da_y[:, ws] = -(minv @ g)[None, :] * (y[:, ws] @ g)[:, None]
            dt = np.einsum("si,si->s", lam, da_y)
            if i == k:
                dt = dt + y[:, ws] @ g
            names.append(f"{spring.name}.damping")
            kinds.append("damping")
            values.append(spring.damping)
            derivs.append(dt)
    dt_all = np.array(derivs).T
    if parameters is not None:
        idx = _selection(names, parameters)
        names = [names[i] for i in idx]
        kinds = [kinds[i] for i in idx]
        values = [values[i] for i in idx]
        dt_all = dt_all[:, idx]
    return names, kinds, np.array(values), torque, dt_all


class AmplitudeSensitivity(DatasetResult):
    """``d ln|T| / d ln p`` of one spring torque amplitude.

    Variables: ``sensitivity`` (parameter, rpm), ``amplitude`` (rpm) [N*m], and over the speeds:
    ``mean``, ``max_abs`` (the value of largest magnitude), ``at_peak`` (at the speed of the
    largest amplitude: the sensitivity of the band maximum); ``kind`` and ``value`` of every
    parameter.
    """

    def ranking(self, by: str = "at_peak") -> Any:
        """Parameters ordered by ``|by|``, largest first, as a :class:`pandas.DataFrame`."""
        df = self.dataset[["kind", "value", "mean", "max_abs", "at_peak"]].to_dataframe()
        return df.reindex(df[by].abs().sort_values(ascending=False).index)

    def as_dict(self, by: str = "at_peak") -> dict[str, float]:
        return {str(p): float(v) for p, v in zip(self.dataset["parameter"].values,
                                                 self.dataset[by].values, strict=True)}

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"d ln|T_{d.attrs['element']}| / d ln p, order {d.attrs['order']:g}, "
                 f"{d.attrs['rpm_from']:.0f}..{d.attrs['rpm_to']:.0f} rpm "
                 f"(peak {float(d['amplitude'].max()):.4g} N*m at {d.attrs['peak_rpm']:.0f} rpm)"]
        for name, row in self.ranking().head(8).iterrows():
            lines.append(f"{name}: at peak {row['at_peak']:+.4f}, mean {row['mean']:+.4f}, "
                         f"max {row['max_abs']:+.4f}")
        return lines

    def plot(self, ax: Any = None, top: int = 12) -> Any:
        from drivetrain.plotting.response import sensitivity_bars

        return sensitivity_bars(self, ax=ax, top=top)


def amplitude_sensitivities(system: ChainSystem, element: str, order: float,
                            rpm: Sequence[float] | np.ndarray, excitation: Excitation | str | float,
                            parameters: Sequence[str] | None = None) -> AmplitudeSensitivity:
    """Exact logarithmic sensitivities of the torque amplitude of spring ``element`` to every
    parameter, at the engine speeds ``rpm`` (one speed or a band).

    Parameters
    ----------
    system
        The chain (:func:`~drivetrain.response.system.chain_system`) or the linearised full
        model (:func:`~drivetrain.response.system.linearised_system`, see
        :func:`state_space_torque_derivatives`).
    """
    exc = parse_excitation(excitation)
    speeds = np.atleast_1d(np.asarray(rpm, dtype=float))
    omega = rpm_to_omega([order], speeds)[0]
    force = exc.phasors([order], speeds)[0]
    if getattr(system, "boundary", "") == "linearised":
        names, kinds, values, torque, dt = state_space_torque_derivatives(
            system, element, omega, force, speeds, parameters)
    else:
        names, kinds, values, torque, dt = torque_derivatives(system, element, omega, force,
                                                              parameters)
    amp2 = np.abs(torque) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        sens = (values[None, :] * np.real(np.conj(torque)[:, None] * dt)
                / np.where(amp2 > 0, amp2, np.nan)[:, None])
    sens = np.nan_to_num(sens).T  # (P, S)
    ipk = int(np.argmax(amp2))
    max_abs = sens[np.arange(sens.shape[0]), np.argmax(np.abs(sens), axis=1)]
    ds = xr.Dataset(
        {"sensitivity": (("parameter", "rpm"), sens, {"units": "1",
                         "long_name": "d ln|T| / d ln p"}),
         "amplitude": ("rpm", np.sqrt(amp2), {"units": "N*m"}),
         "mean": ("parameter", sens.mean(axis=1), {"units": "1"}),
         "max_abs": ("parameter", max_abs, {"units": "1"}),
         "at_peak": ("parameter", sens[:, ipk], {"units": "1"}),
         "kind": ("parameter", np.array(kinds, dtype=object)),
         "value": ("parameter", values)},
        coords={"parameter": names, "rpm": speeds},
        attrs={"element": element, "order": float(order), "rpm_from": float(speeds[0]),
               "rpm_to": float(speeds[-1]), "peak_rpm": float(speeds[ipk]),
               "damping": system.damping.describe(),
               **{k: v for k, v in system.attrs.items() if isinstance(v, int | float | str)}})
    return AmplitudeSensitivity(ds)


# -- measures ranked by amplitude ------------------------------------------------------------------
@dataclass(frozen=True)
class AmplitudeTarget:
    """A forced-response quantity to make smaller: the largest torque amplitude of spring
    ``element`` for ``order`` over the band ``rpm`` in ``gear`` (paper §4.5: "sideshaft c7
    torque, 1.5th order, 900-1500 rpm, 5th gear")."""

    element: str
    order: float
    gear: int
    rpm: tuple[float, float]
    damping: str = "elements"
    excitation: str | float | Excitation = "100 N*m"
    points: int = 61

    def speeds(self) -> np.ndarray:
        lo, hi = self.rpm
        if not (0 < lo <= hi):
            raise ParameterError("the band must satisfy 0 < lo <= hi", key="rpm",
                                 value=self.rpm, expected="rpm")
        return np.linspace(lo, hi, self.points) if hi > lo else np.array([lo])

    def value(self, vehicle: Vehicle) -> tuple[float, float]:
        """``(max |T| over the band [N*m], its speed [rpm])`` with the peaks refined."""
        from drivetrain.response.api import forced_response

        res = forced_response(vehicle, self.gear, orders=[self.order],
                              excitation=self.excitation, damping=self.damping,
                              rpm=self.speeds(), refine=True)
        rpm = res.rpm
        lo, hi = self.rpm
        amp = res.amplitude(self.element)
        sel = (rpm >= lo - 1e-9) & (rpm <= hi + 1e-9)
        i = int(np.argmax(np.where(sel, amp, -np.inf)))
        return float(amp[i]), float(rpm[i])

    def sensitivity(self, vehicle: Vehicle) -> tuple[float, dict[str, float]]:
        """Band maximum and ``d ln max|T| / d ln p`` of every stiffness and inertia."""
        from drivetrain.response.system import chain_system

        value, at = self.value(vehicle)
        system = chain_system(vehicle, self.gear, self.damping)
        sens = amplitude_sensitivities(system, self.element, self.order, [at], self.excitation)
        return value, sens.as_dict()


class AmplitudeMeasureRanking(DatasetResult):
    """Palliation measures ranked by the exact change of an amplitude target, beside their rank
    by the frequency-based method (:func:`drivetrain.methodology.measures.rank_measures`).

    Variables (dimension ``measure``): ``label``, ``expression``, ``kind`` (lever/pair),
    ``frequency_rank``, ``frequency_score``, ``amplitude`` [N*m], ``change`` (exact, relative),
    ``predicted_change`` (first order from the exact sensitivities), ``stored_as``.
    """

    def table(self) -> Any:
        return self.dataset.to_dataframe()

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"target: {d.attrs['target']}, original {d.attrs['original']:.4g} N*m"]
        for i in range(min(8, d.sizes["measure"])):
            lines.append(f"{i + 1}. {d['expression'].values[i]}: {100 * float(d['change'][i]):+.1f}"
                         f" % (first order {100 * float(d['predicted_change'][i]):+.1f} %), "
                         f"frequency rank {int(d['frequency_rank'][i])}"
                         + (f" (= {d['stored_as'].values[i]})" if d['stored_as'].values[i]
                            else ""))
        return lines

    def plot(self, ax: Any = None) -> Any:
        from drivetrain.plotting.response import measure_bars

        return measure_bars(self, ax=ax)


def rank_by_amplitude(vehicle: Vehicle, target: AmplitudeTarget, *, ranking: Any = None,
                      factor: float = 2.0) -> AmplitudeMeasureRanking:
    """Rank the measures of the frequency-based method by the exact change of ``target``.

    The candidates are the pairs and levers of
    :func:`~drivetrain.methodology.measures.rank_measures` (``ranking``, computed when not
    given) at their nominal size; each is applied to the vehicle and the target re-computed.
    The first-order prediction is ``exp(sum_g x_g sum_{p in g} S_p) - 1`` with the exact
    sensitivities ``S_p`` of the band maximum.
    """
    from drivetrain.methodology.groups import scaled_vehicle
    from drivetrain.methodology.measures import rank_measures

    if ranking is None:
        ranking = rank_measures(vehicle, factor=factor)
    original, sens = target.sensitivity(vehicle)
    candidates = []
    for rank, m in enumerate(ranking.pairs, start=1):
        candidates.append(("pair", rank, m))
    seen = set()
    for levers in ranking.levers.values():
        for rank, m in enumerate(levers, start=1):
            key = (m.label, m.directions)
            if key in seen:
                continue
            seen.add(key)
            candidates.append(("lever", rank, m))
    rows = []
    for kind, rank, m in candidates:
        car = scaled_vehicle(vehicle, dict(zip(m.groups, m.factors, strict=True)))
        value, _ = target.value(car)
        lin = sum(x * sum(sens.get(name, 0.0) for name in g.names)
                  for g, x in zip(m.groups, m.log_factors, strict=True))
        rows.append((m.label, m.expression(3), kind, rank, m.score, value,
                     value / original - 1.0, math.exp(lin) - 1.0, m.stored_as))
    rows.sort(key=lambda r: r[6])
    cols: list[Sequence[Any]] = list(zip(*rows, strict=True)) if rows else [[]] * 9
    ds = xr.Dataset(
        {"label": ("measure", np.array(cols[0], dtype=object)),
         "expression": ("measure", np.array(cols[1], dtype=object)),
         "kind": ("measure", np.array(cols[2], dtype=object)),
         "frequency_rank": ("measure", np.array(cols[3], dtype=int)),
         "frequency_score": ("measure", np.array(cols[4], dtype=float)),
         "amplitude": ("measure", np.array(cols[5], dtype=float), {"units": "N*m"}),
         "change": ("measure", np.array(cols[6], dtype=float), {"units": "1"}),
         "predicted_change": ("measure", np.array(cols[7], dtype=float), {"units": "1"}),
         "stored_as": ("measure", np.array(cols[8], dtype=object))},
        coords={"measure": np.arange(1, len(rows) + 1)},
        attrs={"target": f"{target.element} torque, order {target.order:g}, "
                         f"{target.rpm[0]:g}-{target.rpm[1]:g} rpm, gear {target.gear}, "
                         f"damping {target.damping}",
               "original": original, "vehicle": vehicle.name})
    return AmplitudeMeasureRanking(ds)


def required_amplitude_variation(vehicle: Vehicle, target: AmplitudeTarget,
                                 parameters: Sequence[str | Sequence[str]], *,
                                 reduction: float = 0.5, tolerance: float = 1e-4,
                                 max_iterations: int = 30) -> dict[str, Any]:
    """"How much": the common log-factors of parameter groups that bring the band maximum of
    ``target`` to ``(1 - reduction)`` times its original value.

    A Newton iteration on ``r(x) = ln max|T|(x) - ln A_wanted`` with the exact Jacobian
    ``dr/dx_g = sum_{p in g} d ln max|T| / d ln p``; with several groups the minimum-norm step
    (the smallest relative change) is taken; a step that does not reduce ``|r|`` is halved.

    Returns
    -------
    dict
        ``factors`` (group label -> factor), ``modification`` (expression), ``amplitude``
        (reached) and ``original`` [N*m], ``iterations``, ``converged``.
    """
    from drivetrain.methodology.groups import ParameterGroup, scaled_vehicle

    if not 0.0 < reduction < 1.0:
        raise ParameterError("the reduction must lie in (0, 1)", key="reduction",
                             value=reduction, expected="0 < reduction < 1")
    groups = [ParameterGroup(tuple([p]) if isinstance(p, str) else tuple(p), "mixed")
              for p in parameters]
    x = np.zeros(len(groups))
    original, sens = target.sensitivity(vehicle)
    wanted = math.log(original * (1.0 - reduction))
    value = original
    converged = False
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        r = math.log(value) - wanted
        if abs(r) < tolerance:
            converged = True
            break
        jac = np.array([sum(sens.get(n, 0.0) for n in g.names) for g in groups])
        norm = float(jac @ jac)
        if norm == 0.0:
            raise ParameterError("the target does not depend on these parameters",
                                 key="parameters", value=[g.label for g in groups])
        step = -r * jac / norm
        for _ in range(12):
            trial = x + step
            car = scaled_vehicle(vehicle, {g: math.exp(v) for g, v in zip(groups, trial,
                                                                           strict=True)})
            new_value, new_sens = target.sensitivity(car)
            if abs(math.log(new_value) - wanted) < abs(r):
                x, value, sens = trial, new_value, new_sens
                break
            step = 0.5 * step
        else:
            break
    factors = {g.label: math.exp(v) for g, v in zip(groups, x, strict=True)}
    expr = ", ".join(g.expression(math.exp(v), 4) for g, v in zip(groups, x, strict=True))
    return {"factors": factors, "modification": expr, "amplitude": value,
            "original": original, "iterations": iterations, "converged": converged}
