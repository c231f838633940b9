"""EngineResult: the recorded run as an xarray Dataset with units, plus plots.

Dimensions: ``time`` (samples on a uniform crank-angle grid; ``crank_angle`` is a coordinate
along it), ``cylinder`` (1..n), ``path`` (exhaust path / turbine scroll 1..P) and ``cycle`` for the
per-cycle values of each cylinder. Units (SI) are in each variable's ``attrs["units"]``. The
dataset ``attrs`` hold the engine name, the manoeuvre, run statistics and the energy accounts of
the recorded interval (``energy_*`` in J, ``mass_*`` in kg).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from drivetrain.engine import _kernels as K
from drivetrain.results import DatasetResult

if TYPE_CHECKING:
    from drivetrain.engine.manoeuvres import Manoeuvre
    from drivetrain.engine.model import Engine, RawRun

SCALARS = {
    # name: (column, units, description)
    "crank_angle": (K.OUT_THETA, "rad", "crankshaft angle (cylinder 1 firing TDC at 0)"),
    "engine_speed": (K.OUT_OMEGA, "rad/s", "crankshaft speed (input)"),
    "torque": (K.OUT_TORQUE, "N*m", "crankshaft torque on the flywheel: gas + inertia - friction"),
    "torque_gas": (K.OUT_TGAS, "N*m", "gas torque of all cylinders"),
    "torque_inertia": (K.OUT_TINERTIA, "N*m", "inertia torque of the oscillating masses"),
    "torque_friction": (K.OUT_TFRIC, "N*m", "mean friction torque (Chen-Flynn fmep)"),
    "pedal": (K.OUT_PEDAL, "1", "pedal position"),
    "throttle_opening": (K.OUT_THROTTLE, "1", "throttle opening"),
    "wastegate_opening": (K.OUT_WASTEGATE, "1", "wastegate opening"),
    "boost_target": (K.OUT_BOOST_TARGET, "Pa", "charge-pressure target of the boost control"),
    "intake_manifold_pressure": (K.OUT_P_PLENUM, "Pa", "intake plenum pressure (paper Fig. 3)"),
    "intake_manifold_temperature": (K.OUT_T_PLENUM, "K", "intake plenum temperature"),
    "charge_pressure": (K.OUT_P_CHARGE, "Pa", "pressure after the intercooler"),
    "charge_temperature": (K.OUT_T_CHARGE, "K", "temperature after the intercooler"),
    "compressor_outlet_pressure": (K.OUT_P_COMP, "Pa", "compressor outlet pressure"),
    "compressor_outlet_temperature": (K.OUT_T_COMP, "K", "compressor outlet temperature"),
    "turbine_outlet_pressure": (K.OUT_P_TURB_OUT, "Pa", "turbine outlet pressure"),
    "turbine_outlet_temperature": (K.OUT_T_TURB_OUT, "K", "turbine outlet temperature"),
    "turbo_speed": (K.OUT_TURBO_SPEED, "rad/s", "turbocharger shaft speed"),
    "compressor_mass_flow": (K.OUT_M_COMP, "kg/s", "compressor mass flow"),
    "throttle_mass_flow": (K.OUT_M_THROTTLE, "kg/s", "mass flow through the throttle"),
    "turbine_mass_flow": (K.OUT_M_TURBINE, "kg/s", "mass flow through the turbine"),
    "wastegate_mass_flow": (K.OUT_M_WASTEGATE, "kg/s", "mass flow through the wastegate"),
    "exhaust_mass_flow": (K.OUT_M_TAIL, "kg/s", "mass flow leaving the exhaust system"),
    "turbine_power": (K.OUT_P_TURBINE, "W", "turbine power"),
    "compressor_power": (K.OUT_P_COMPRESSOR, "W", "compressor power"),
    "compressor_pressure_ratio": (K.OUT_PR_COMP, "1", "compressor total pressure ratio"),
    "compressor_efficiency": (K.OUT_ETA_COMP, "1", "compressor isentropic efficiency"),
    "turbine_efficiency": (K.OUT_ETA_TURB, "1", "turbine efficiency (flow-weighted)"),
}
CYLINDER = {
    "cylinder_pressure": (K.OC_P, "Pa", "cylinder pressure"),
    "cylinder_temperature": (K.OC_T, "K", "cylinder gas temperature"),
    "cylinder_volume": (K.OC_V, "m^3", "cylinder volume"),
    "burned_fraction": (K.OC_XB, "1", "Wiebe burned fuel fraction of the current cycle"),
    "burned_gas_fraction": (K.OC_BURNED, "1", "mass fraction of burned gas in the cylinder"),
    "cylinder_mass": (K.OC_MASS, "kg", "gas mass in the cylinder"),
    "intake_valve_mass_flow": (K.OC_M_IN, "kg/s", "mass flow into the cylinder (intake)"),
    "exhaust_valve_mass_flow": (K.OC_M_EX, "kg/s", "mass flow out of the cylinder (exhaust)"),
    "cylinder_gas_torque": (K.OC_TGAS, "N*m", "gas torque of the cylinder"),
    "intake_valve_lift": (K.OC_LIFT_IV, "m", "intake valve lift"),
    "exhaust_valve_lift": (K.OC_LIFT_EV, "m", "exhaust valve lift"),
    "wall_heat_flow": (K.OC_QWALL, "W", "Woschni wall heat flow out of the gas"),
}
PATH = {
    "collector_pressure": (K.OP_P_COLL, "Pa", "exhaust collector pressure"),
    "collector_temperature": (K.OP_T_COLL, "K", "exhaust collector temperature"),
    "turbine_inlet_pressure": (K.OP_P_TURB_IN, "Pa", "static pressure at the turbine scroll"),
    "turbine_expansion_ratio": (K.OP_ER, "1", "total-to-static expansion ratio of the scroll"),
    "turbine_scroll_mass_flow": (K.OP_M_TURB, "kg/s", "mass flow through the scroll"),
}
CYCLE = {
    "cycle_end_time": (K.CY_T, "s", "time of the intake valve closing that ends the cycle"),
    "indicated_work": (K.CY_WORK, "J", "closed-cycle integral of p dV (IVC to IVC)"),
    "fuel_mass": (K.CY_FUEL, "kg", "fuel burned in the cycle"),
    "trapped_air": (K.CY_AIR, "kg", "air trapped at the intake valve closing"),
    "peak_pressure": (K.CY_PMAX, "Pa", "peak cylinder pressure"),
    "wall_heat": (K.CY_QWALL, "J", "wall heat of the cycle"),
    "residual_fraction": (K.CY_RESIDUAL, "1", "burned-gas fraction at intake valve closing"),
}
ACCOUNTS = {
    "energy_fuel": K.ACC_FUEL, "energy_indicated_work": K.ACC_WIND,
    "energy_cylinder_wall_heat": K.ACC_QCYL, "energy_pipe_wall_heat": K.ACC_QPIPE,
    "energy_intercooler_heat": K.ACC_QIC, "energy_intake_enthalpy": K.ACC_HIN,
    "energy_exhaust_enthalpy": K.ACC_HOUT, "energy_turbine_work": K.ACC_WTURB,
    "energy_compressor_work": K.ACC_WCOMP, "energy_turbo_friction": K.ACC_WTCF,
    "energy_speed_floor": K.ACC_EFLOOR, "energy_stored_start": K.ACC_E0,
    "energy_stored_end": K.ACC_E1, "energy_friction_work": K.ACC_WFRIC,
    "energy_brake_work": K.ACC_WBRAKE, "mass_fuel": K.ACC_MFUEL, "mass_intake": K.ACC_MIN,
    "mass_exhaust": K.ACC_MOUT, "mass_stored_start": K.ACC_M0, "mass_stored_end": K.ACC_M1,
    "recorded_time": K.ACC_TIME,
}


def build_dataset(engine: Engine, manoeuvre: Manoeuvre, raw: RawRun) -> xr.Dataset:
    """Assemble the xarray Dataset of a run."""
    out = raw.out
    time = out[:, K.OUT_T]
    cyl = np.arange(1, engine.cylinders + 1)
    paths = np.arange(1, engine.layout.n_paths + 1)
    data: dict[str, Any] = {}
    for name, (col, units, desc) in SCALARS.items():
        if name == "crank_angle":
            continue
        data[name] = ("time", out[:, col].copy(), {"units": units, "long_name": desc})
    for name, (col, units, desc) in CYLINDER.items():
        data[name] = (("time", "cylinder"), raw.out_cyl[:, :, col].copy(),
                      {"units": units, "long_name": desc})
    for name, (col, units, desc) in PATH.items():
        data[name] = (("time", "path"), raw.out_path[:, :, col].copy(),
                      {"units": units, "long_name": desc})
    n_cycles = int(raw.cycle_count.min()) if raw.cycle_count.size else 0
    for name, (col, units, desc) in CYCLE.items():
        data[name] = (("cycle", "cylinder"), raw.cycles[:n_cycles, :, col].copy(),
                      {"units": units, "long_name": desc})
    vd = engine.parameters.crank.displacement
    data["imep"] = (("cycle", "cylinder"), raw.cycles[:n_cycles, :, K.CY_WORK] / vd,
                    {"units": "Pa", "long_name": "indicated mean effective pressure (net)"})
    coords = {"time": ("time", time, {"units": "s"}),
              "crank_angle": ("time", out[:, K.OUT_THETA].copy(),
                              {"units": "rad", "long_name": SCALARS["crank_angle"][2]}),
              "cylinder": ("cylinder", cyl), "path": ("path", paths),
              "cycle": ("cycle", np.arange(n_cycles))}
    attrs: dict[str, Any] = {
        "engine": engine.name, "manoeuvre": manoeuvre.name, "cylinders": engine.cylinders,
        "displacement_m3": engine.parameters.displacement,
        "firing_order": ",".join(str(c) for c in engine.parameters.firing_order),
        "steps": raw.steps, "wall_time_s": raw.wall_time,
        "simulated_time_s": manoeuvre.duration + manoeuvre.settle_time,
        "settle_time_s": manoeuvre.settle_time, "pipe_cells": engine.layout.n_cells,
    }
    for name, idx in ACCOUNTS.items():
        attrs[name] = float(raw.acc[idx])
    return xr.Dataset(data, coords=coords, attrs=attrs)


class EngineResult(DatasetResult):
    """Result of an engine manoeuvre.

    Parameters
    ----------
    dataset
        Time series over ``time`` (crank angle, torque, cylinder, manifold and turbocharger
        states; see the module documentation for the layout).
    """

    # -- the drivetrain interface ---------------------------------------------------------------
    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self.dataset["time"].values

    @property
    def torque(self) -> np.ndarray:
        """Crankshaft torque on the flywheel [N m] (what acts on the drivetrain inertia j2)."""
        return self.dataset["torque"].values

    @property
    def crank_angle(self) -> np.ndarray:
        """Crank angle [rad] (continuous, increasing)."""
        return self.dataset["crank_angle"].values

    @property
    def cylinders(self) -> int:
        return int(self.dataset.attrs["cylinders"])

    def torque_series(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, torque)`` arrays for the drivetrain simulation."""
        return self.time.copy(), self.torque.copy()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: engine, manoeuvre, samples, torque range and mean [N*m], wall and
        simulated time [s], energy balance residual [J] (``drivetrain engine ... --json``)."""
        t, torque = self.time, self.torque
        a = self.dataset.attrs
        return {
            "engine": str(a["engine"]), "manoeuvre": str(a["manoeuvre"]),
            "samples": int(t.size),
            "torque_min_N_m": float(torque.min()), "torque_max_N_m": float(torque.max()),
            "torque_mean_N_m": float(torque.mean()),
            "wall_time_s": float(a["wall_time_s"]),
            "simulated_time_s": float(a["simulated_time_s"]),
            "energy_balance_residual_J": float(self.energy_balance()["residual"]),
        }


    # -- analyses -------------------------------------------------------------------------------
    def order_spectrum(self, cycles: int | None = None):
        """Order spectrum of the torque over the last whole cycles (see :mod:`.spectrum`)."""
        from drivetrain.engine.spectrum import order_spectrum

        return order_spectrum(self.crank_angle, self.torque, self.cylinders, cycles=cycles)

    def energy_balance(self) -> dict[str, float]:
        """Energy accounts of the recorded interval [J] and the closure residual.

        ``residual = stored_end - stored_start - (fuel - indicated work - cylinder wall heat -
        pipe wall heat - intercooler heat + intake enthalpy - exhaust enthalpy - turbo friction
        + speed floor)``; zero to round-off for the conservative scheme.
        """
        a = self.dataset.attrs
        sources = (a["energy_fuel"] - a["energy_indicated_work"] - a["energy_cylinder_wall_heat"]
                   - a["energy_pipe_wall_heat"] - a["energy_intercooler_heat"]
                   + a["energy_intake_enthalpy"] - a["energy_exhaust_enthalpy"]
                   - a["energy_turbo_friction"] + a["energy_speed_floor"])
        stored = a["energy_stored_end"] - a["energy_stored_start"]
        out = {k: float(v) for k, v in a.items() if k.startswith("energy_")}
        out["stored_change"] = stored
        out["residual"] = stored - sources
        return out

    def mean(self, name: str, last_cycles: int | None = None) -> float:
        """Time mean of a variable, optionally over the last whole cycles only."""
        da = self.dataset[name]
        if last_cycles:
            theta = self.crank_angle
            mask = theta >= theta[-1] - last_cycles * 4.0 * math.pi
            da = da.isel(time=np.nonzero(mask)[0])
        t = da["time"].values
        v = da.values
        if v.ndim > 1:
            v = v.mean(axis=tuple(range(1, v.ndim)))
        return float(np.trapezoid(v, t) / (t[-1] - t[0])) if t.size > 1 else float(v[0])

    def summary(self) -> list[str]:
        ds = self.dataset
        lines = [f"engine {ds.attrs['engine']}: {ds.attrs['manoeuvre']}"]
        if ds.sizes.get("time", 0):
            tq = ds["torque"].values
            lines.append(f"{ds.sizes['time']} samples over {self.time[-1] - self.time[0]:.3f} s, "
                         f"torque {tq.min():.0f} .. {tq.max():.0f} N*m (mean {tq.mean():.0f})")
            lines.append(f"intake manifold {ds['intake_manifold_pressure'].values.min() / 1e5:.2f}"
                         f" .. {ds['intake_manifold_pressure'].values.max() / 1e5:.2f} bar, "
                         f"turbo {ds['turbo_speed'].values.max() * 30 / math.pi:.0f} rpm max")
        lines.append(f"{ds.attrs['steps']} steps, {ds.attrs['wall_time_s']:.2f} s wall for "
                     f"{ds.attrs['simulated_time_s']:.2f} s simulated")
        return lines + super().summary()

    # -- plots ----------------------------------------------------------------------------------
    def plot(self, kind: str = "torque", *, cylinder: int = 1, ax=None, **kwargs):
        """Plot and return a matplotlib figure.

        kind: ``"torque"`` (torque against time), ``"manifold"`` (intake manifold and charge
        pressure), ``"turbo"`` (turbo speed, wastegate, throttle), ``"pressure"`` (cylinder
        pressure against crank angle), ``"pv"`` (log p - log V diagram), ``"spectrum"`` (order
        spectrum of the torque).
        """
        from drivetrain.engine import _plots

        return _plots.plot(self, kind, cylinder=cylinder, ax=ax, **kwargs)
