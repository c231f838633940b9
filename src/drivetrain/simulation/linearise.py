"""Linearisation of the full non-linear model and the comparison with the simplified chain
(paper §4.1: "these simplifications actually influence the eigenfrequencies ... therefore a final
comparison of the simplified model with the detailed drivetrain model is required").

The Jacobian ``A = df/dy`` of the right-hand side (state ``y = [z, w, v]``, see
:mod:`drivetrain.simulation.model`) is assembled analytically from the network's matrices and
the partial derivatives of the tire and vehicle equations:

.. math::

    \\frac{\\partial \\dot z}{\\partial w} = G, \\quad
    \\frac{\\partial \\dot w}{\\partial z} = -M^{-1} G^T \\operatorname{diag}(c), \\quad
    \\frac{\\partial \\dot w}{\\partial w} = -M^{-1}\\big(G^T \\operatorname{diag}(d)\\, G
        - k_e \\tfrac{\\partial T}{\\partial \\omega} k_e^T
        + r \\textstyle\\sum_i h_i \\tfrac{\\partial F_i}{\\partial w}\\big), \\ \\ldots

with the tire force derivatives from the implicit axle-load loop of eq. (5):
``dF_i = F_s,i ds_i + F_z,i dL / n``, ``dL (1 - B sum F_z / n) = A'(v) dv + B sum F_s,j ds_j``.
Its eigenvalues ``lambda = -zeta omega_n +- i omega_n sqrt(1 - zeta^2)`` give the damped
frequency ``Im(lambda) / 2 pi`` and the damping ratio ``zeta = -Re(lambda) / |lambda|`` of
every mode with tires, vehicle mass and damping included.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.results import DatasetResult
from drivetrain.simulation.model import DrivetrainModel
from drivetrain.simulation.reference import axle_load_and_forces
from drivetrain.tires import slip_derivatives

if TYPE_CHECKING:  # xarray only where a dataset is built: the solver calls jacobian every run
    import xarray as xr

__all__ = ["Linearisation", "ModeComparison", "compare_with_simplified",
           "finite_difference_jacobian", "jacobian", "linearise"]


def jacobian(model: DrivetrainModel, y: np.ndarray, dtorque_domega: float = 0.0) -> np.ndarray:
    """Analytic Jacobian ``df/dy`` of the right-hand side at state ``y``.

    Parameters
    ----------
    dtorque_domega
        ``dT_eng / d omega_crank`` [N*m*s/rad] of the excitation at the operating point (zero for
        a torque given as a function of time).
    """
    y = np.asarray(y, dtype=float)
    if model.nu:
        # tire relaxation: central differences of the compiled right-hand side (the analytic
        # terms below are those of the instantaneous slip of eq. (4))
        from drivetrain.simulation.torque import TorqueInput

        zero = TorqueInput.constant(0.0)
        modes = model.start_modes(y)
        a = finite_difference_jacobian(lambda x: model.rhs(0.0, x, zero, modes), y)
        a[model.m:model.m + model.n] += dtorque_domega * (model.minv @ np.outer(
            model.k_eng, model.k_eng)) @ np.eye(model.ny)[model.m:model.m + model.n]
        return a
    n = model.n
    ny = model.ny
    g = model.G
    minv = model.minv
    a = np.zeros((ny, ny))
    zs, ws, iv = model.slices()
    a[zs, ws] = g
    a[ws, zs] = -minv @ (g.T * model.stiffness)
    dw_dw = -(g.T * model.damping) @ g + dtorque_domega * np.outer(model.k_eng, model.k_eng)
    dw_dv = np.zeros(n)
    if model.wheel_nodes:
        veh, tire = model.vehicle, model.tire
        # DrivetrainModel.__init__ refuses wheel nodes without a tire and a vehicle
        assert veh is not None and tire is not None
        hmap = model.wheel_map
        w = y[ws]
        v = y[iv]
        load, forces, slip = axle_load_and_forces(model, y)
        nd = float(veh.n_driven)
        _, fs, fz = tire.force_and_derivatives(slip, load / nd)
        sw, sv = slip_derivatives(hmap @ w, v, model.radius, model.floor)
        a_load, b_load = veh.load_coefficients(v)
        ddrag = veh.air_density * veh.drag_area * abs(v)
        droll = (veh.rolling_resistance * veh.weight * math.cos(veh.grade)
                 * (0.0 if abs(v) > veh.speed_floor else 1.0 / veh.speed_floor))
        ratio = veh.mass / veh.equivalent_mass
        da = veh.cg_height * ((1.0 - ratio) * ddrag - ratio * droll) / veh.wheelbase
        if veh.driven_axle != "rear":
            da = -da
        gp = 1.0 - b_load * np.sum(fz) / nd
        # dL/dw (row over w) and dL/dv
        dl_dw = b_load * (fs * sw) @ hmap / gp
        dl_dv = (da + b_load * np.sum(fs * sv)) / gp
        df_dw = (fs * sw)[:, None] * hmap + (fz / nd)[:, None] * dl_dw[None, :]
        df_dv = fs * sv + fz / nd * dl_dv
        dw_dw = dw_dw - model.radius * hmap.T @ df_dw
        dw_dv = -model.radius * hmap.T @ df_dv
        a[iv, ws] = np.sum(df_dw, axis=0) / veh.equivalent_mass
        a[iv, iv] = (np.sum(df_dv) - ddrag - droll) / veh.equivalent_mass
    elif model.vehicle is not None:  # has_vehicle
        veh = model.vehicle
        v = y[iv]
        ddrag = veh.air_density * veh.drag_area * abs(v)
        a[iv, iv] = -ddrag / veh.equivalent_mass
    a[ws, ws] = minv @ dw_dw
    a[ws, iv] = minv @ dw_dv
    return a


def finite_difference_jacobian(fun: Any, y: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian of ``fun(y)`` (step ``rel * max(|y_i|, scale)``)."""
    y = np.asarray(y, dtype=float)
    cols = []
    for i in range(y.size):
        h = rel * max(abs(y[i]), 1e-3)
        yp = y.copy()
        ym = y.copy()
        yp[i] += h
        ym[i] -= h
        cols.append((fun(yp) - fun(ym)) / (2.0 * h))
    return np.array(cols).T


class Linearisation(DatasetResult):
    """Damped modes of the linearised full model at an operating point.

    Variables (coordinate ``mode``, oscillatory modes by ascending frequency): ``frequency``
    (damped, Hz), ``natural_frequency`` (``|lambda| / 2 pi``), ``damping_ratio``,
    ``eigenvalue_real``/``eigenvalue_imag`` (1/s), ``label``, ``strain_share`` (spring, mode),
    ``kinetic_share`` (body, mode; bodies are the inertias and ``vehicle``); ``real_eigenvalues``
    (dimension ``real_mode``) holds the non-oscillatory ones (tire slip, vehicle speed).
    """

    _state_attrs = ("jacobian", "vectors")  # saved with the dataset, as JSON

    def __init__(self, dataset: xr.Dataset, jacobian: np.ndarray, vectors: np.ndarray) -> None:
        super().__init__(dataset)
        self.jacobian = jacobian
        self.vectors = vectors
        """Eigenvectors of the oscillatory modes, shape ``(ny, n_modes)`` (complex)."""

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.dataset["frequency"].values

    @property
    def damping_ratios(self) -> np.ndarray:
        return self.dataset["damping_ratio"].values

    @property
    def labels(self) -> list[str]:
        return [str(s) for s in self.dataset["label"].values]

    def summary(self) -> list[str]:
        lines = []
        for f, z, lab in zip(self.frequencies_hz, self.damping_ratios, self.labels, strict=True):
            lines.append(f"{f:9.3f} Hz  zeta {z:7.4f}  {lab}")
        assumed = self.dataset.attrs.get("assumed_states", "all springs linear")
        if assumed != "all springs linear":
            lines.append(f"assumed: {assumed}")
            lines.append(f"cannot linearise: {self.dataset.attrs.get('not_linearisable')}")
        return lines

    def table(self) -> Any:
        return self.dataset[["frequency", "natural_frequency", "damping_ratio", "label"]
                            ].to_dataframe()

    def plot(self, ax: Any = None) -> Any:
        """Eigenvalues in the complex plane (upper half)."""
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(6, 4))
        else:
            fig = ax.figure
        ax.scatter(self.dataset["eigenvalue_real"], self.dataset["eigenvalue_imag"] / (2 * np.pi))
        for re, im, lab in zip(self.dataset["eigenvalue_real"].values,
                               self.dataset["eigenvalue_imag"].values, self.labels, strict=True):
            ax.annotate(lab, (re, im / (2 * np.pi)), fontsize="x-small")
        ax.set_xlabel("Re(lambda) [1/s]")
        ax.set_ylabel("Im(lambda) / 2 pi [Hz]")
        return fig


def linearise(model: DrivetrainModel, y: np.ndarray, *, dtorque_domega: float = 0.0,
              groups: dict[str, str] | None = None) -> Linearisation:
    """Eigen-analysis of the Jacobian of ``model`` at state ``y``.

    Mode labels follow the strain-energy groups (:func:`drivetrain.modal.labels.mode_labels`),
    with the complex mode's spring twists ``z`` (energy share ``c_k |z_k|^2``) and body speeds.
    """
    from drivetrain.modal.labels import mode_labels

    # without the friction deflections (constant when locked); with the tread deflections
    core = model.m + model.n + 1 + model.nu
    a = jacobian(model, y, dtorque_domega)[:core, :core]
    lam, vec = np.linalg.eig(a)
    scale = max(np.max(np.abs(lam)), 1.0)
    osc = np.flatnonzero(lam.imag > 1e-9 * scale)
    order = osc[np.argsort(lam[osc].imag)]
    real = np.sort(lam[np.abs(lam.imag) <= 1e-9 * scale].real)
    lam_o = lam[order]
    vec_o = vec[:, order]
    zs, ws, iv = model.slices()
    net = model.network
    strain = model.stiffness[:, None] * np.abs(vec_o[zs]) ** 2
    strain = strain / np.maximum(strain.sum(axis=0, keepdims=True), 1e-300)
    body_speed = net.inertia_map @ vec_o[ws]
    kin = net.inertia[:, None] * np.abs(body_speed) ** 2
    bodies = list(net.inertia_names)
    if model.vehicle is not None:  # has_vehicle
        kin = np.vstack([kin, model.vehicle.equivalent_mass * np.abs(vec_o[iv]) ** 2])
        bodies.append("vehicle")
    kin = kin / np.maximum(kin.sum(axis=0, keepdims=True), 1e-300)
    freq = lam_o.imag / (2 * np.pi)
    labels = mode_labels(freq, strain, kin[: len(net.inertia_names)], net.spring_names,
                         net.inertia_names, groups or {}) if freq.size else []
    import xarray as xr

    ds = xr.Dataset(
        {
            "frequency": ("mode", freq, {"units": "Hz", "long_name": "damped frequency"}),
            "natural_frequency": ("mode", np.abs(lam_o) / (2 * np.pi), {"units": "Hz"}),
            "damping_ratio": ("mode", -lam_o.real / np.abs(lam_o), {"units": "1"}),
            "eigenvalue_real": ("mode", lam_o.real, {"units": "1/s"}),
            "eigenvalue_imag": ("mode", lam_o.imag, {"units": "1/s"}),
            "label": ("mode", np.array(labels, dtype=object)),
            "strain_share": (("spring", "mode"), strain, {"units": "1"}),
            "kinetic_share": (("body", "mode"), kin, {"units": "1"}),
            "real_eigenvalues": ("real_mode", real, {"units": "1/s"}),
        },
        coords={"mode": np.arange(1, freq.size + 1), "spring": list(net.spring_names),
                "body": bodies, "real_mode": np.arange(1, real.size + 1)},
        attrs={k: v for k, v in model.attrs.items() if isinstance(v, int | float | str)},
    )
    assumed, cannot = linear_states(model, y)
    ds.attrs["assumed_states"] = assumed
    ds.attrs["not_linearisable"] = cannot
    return Linearisation(ds, a, vec_o)


def linear_states(model: DrivetrainModel, y: np.ndarray) -> tuple[str, str]:
    """What the linearisation assumes of the non-linear springs (their linear value: backlash
    contact engaged, clutch locked, the stage around zero twist, a parallel friction branch
    ignored) and which of them it cannot linearise at ``y``: backlash inside the gap (no
    torque: the chain is cut there) and slipping friction elements (a constant torque)."""
    assumed = "; ".join(f"{s.name}: {s.linear_state}" for s in model.springs if not s.is_linear)
    modes = model.start_modes(np.asarray(y, dtype=float))
    cannot = [f"{name} (inside the backlash gap)"
              for name, md in zip(model.lash_springs, modes[:model.n_lash], strict=True)
              if md == 0]
    cannot += [f"{name} (slipping)"
               for name, md in zip(model.friction_springs,
                                   modes[model.n_lash:model.n_lash + model.n_fric], strict=True)
               if md != 0 and model.springs[model.network.spring_names.index(name)]
               .friction.series]  # type: ignore[union-attr]
    return assumed or "all springs linear", ", ".join(cannot) or "none"


class ModeComparison(DatasetResult):
    """Simplified chain (paper §4.1) against the linearised full model, per gear and mode."""

    def table(self) -> Any:
        """A :class:`pandas.DataFrame` with one row per gear and simplified mode."""
        return self.dataset.to_dataframe().reset_index()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: ``modes``, one record per gear and simplified mode (as :meth:`table`)."""
        from drivetrain.results import json_ready

        return {"modes": json_ready(self.table().to_dict(orient="records"))}

    def summary(self) -> list[str]:
        lines = []
        ds = self.dataset
        for g in ds["gear"].values:
            for mo in ds["mode"].values:
                row = ds.sel(gear=g, mode=mo)
                lines.append(
                    f"gear {int(g)} mode {int(mo)}: {float(row['f_simplified']):8.3f} -> "
                    f"{float(row['f_detailed']):8.3f} Hz (zeta {float(row['damping_ratio']):.3f},"
                    f" MAC {float(row['mac']):.2f}) {str(row['label'].values)}")
        return lines

    def plot(self, ax: Any = None) -> Any:
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(7, 4))
        else:
            fig = ax.figure
        ds = self.dataset
        for mo in ds["mode"].values[:4]:
            ax.plot(ds["gear"], ds["f_simplified"].sel(mode=mo), "o--", label=f"simplified {mo}")
            ax.plot(ds["gear"], ds["f_detailed"].sel(mode=mo), "s-", label=f"detailed {mo}")
        ax.set_xlabel("gear")
        ax.set_ylabel("frequency [Hz]")
        ax.set_yscale("log")
        ax.legend(fontsize="x-small", ncol=2)
        return fig


def _mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC between the columns of ``a`` (real) and ``b`` (complex)."""
    num = np.abs(a.T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / np.maximum(den, 1e-300)


def compare_with_simplified(vehicle: Any, gears: Any = None, *,
                            engine_speed: float = 2000 * math.pi / 30,
                            torque: float | None = None) -> ModeComparison:
    """Eigenfrequencies of the simplified chain beside the damped modes of the full model.

    For each gear the full model is linearised at steady driving with the engine at
    ``engine_speed`` [rad/s] under ``torque`` [N*m] (default: the level-road load). Modes are
    paired by the MAC of their stiffness-weighted spring twists ``sqrt(c_k) z_k`` (both models
    have the same springs), one-to-one (Hungarian assignment). Columns: ``f_simplified``,
    ``f_detailed`` (damped), ``f_natural``, ``damping_ratio``, ``shift`` (relative),
    ``mac``, ``rim_kinetic_share`` and ``vehicle_kinetic_share`` of the detailed mode (what moves
    in the full model that is fixed in the simplified one), ``label`` (simplified mode) and
    ``explanation``.
    """
    from scipy.optimize import linear_sum_assignment

    from drivetrain.modal import modal_analysis
    from drivetrain.simulation.initial import steady_state

    gears = list(range(1, vehicle.n_gears + 1)) if gears is None else list(gears)
    rows: dict[str, list[list[Any]]] = {k: [] for k in (
        "f_simplified", "f_detailed", "f_natural", "damping_ratio", "shift", "mac",
        "rim_kinetic_share", "vehicle_kinetic_share", "label", "label_detailed", "explanation")}
    n_modes = None
    for gear in gears:
        simple = modal_analysis(vehicle, gear)
        model = DrivetrainModel.from_vehicle(vehicle, gear)
        steady = steady_state(model, engine_speed=engine_speed, torque=torque)
        lin = linearise(steady.model, steady.y, groups=vehicle.groups())
        sq = np.sqrt(simple.network.stiffness)[:, None]
        a = sq * (simple.network.twist_map @ simple.dataset["shape"].values)
        zs = steady.model.slices()[0]
        b = np.sqrt(steady.model.stiffness)[:, None] * lin.vectors[zs]
        mac = _mac(a, b)
        r, c = linear_sum_assignment(-mac)
        pair = dict(zip(r, c, strict=True))
        kin = lin.dataset["kinetic_share"]
        rim_names = [nm for nm in vehicle.wheel_nodes if nm in list(kin["body"].values)]
        n_modes = len(simple.frequencies_hz)
        cols: dict[str, list[Any]] = {k: [] for k in rows}
        for i in range(n_modes):
            fs = float(simple.frequencies_hz[i])
            j = pair.get(i)
            if j is None:
                vals = [fs, np.nan, np.nan, np.nan, np.nan, 0.0, np.nan, np.nan,
                        simple.labels[i], "", "no partner"]
            else:
                fd = float(lin.frequencies_hz[j])
                rim = float(kin.sel(body=rim_names).isel(mode=j).sum()) if rim_names else 0.0
                vshare = float(kin.sel(body="vehicle").isel(mode=j)) if "vehicle" in kin[
                    "body"] else 0.0
                zeta = float(lin.damping_ratios[j])
                shift = fd / fs - 1.0
                why = (f"{'lower' if shift < 0 else 'higher'} by {abs(shift) * 100:.1f} %: rims "
                       f"{rim * 100:.1f} % and vehicle {vshare * 100:.1f} % of the kinetic energy"
                       f" (fixed in the simplified chain), tire slip and damping zeta "
                       f"{zeta:.3f}")
                vals = [fs, fd, float(lin.dataset["natural_frequency"].values[j]), zeta, shift,
                        float(mac[i, j]), rim, vshare, simple.labels[i], lin.labels[j], why]
            for k, val in zip(cols, vals, strict=True):
                cols[k].append(val)
        for k in rows:
            rows[k].append(cols[k])
    data: dict[str, tuple[Any, ...]] = {k: (("gear", "mode"), np.array(v, dtype=object if k in (
        "label", "label_detailed", "explanation") else float)) for k, v in rows.items()}
    for k in ("f_simplified", "f_detailed", "f_natural"):
        data[k] = (*data[k], {"units": "Hz"})
    import xarray as xr

    ds = xr.Dataset(data, coords={"gear": gears, "mode": np.arange(1, (n_modes or 0) + 1)},
                    attrs={"vehicle": vehicle.name, "engine_speed_rpm": engine_speed * 30 / math.pi,
                           "torque": "road load" if torque is None else float(torque)})
    return ModeComparison(ds)
