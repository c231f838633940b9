"""The forced response against the time simulation of paper §4.5 (cyclic irregularity at
1000 rpm in 5th gear, three-cylinder engine at full load).

The engine's crank-angle resolved torque of the same steady run that drives the time
simulation (:func:`drivetrain.methodology.verification.verify_cyclic_irregularity`) is split
into its orders (:func:`~drivetrain.response.excitation.order_coefficients`); the full model is
linearised at the steady state under the cycle-mean torque (road grade solved, as in
:class:`~drivetrain.simulation.SteadyPeriodic`) and solved per order. Reported per variant: the
amplitude of the firing order alone, half the peak-to-peak of all orders superposed, and the
time simulation's half peak-to-peak when given. A single-mode estimate explains the change:
the firing order excites ``f = k n / 60`` above the use case's mode ``f_i``; with
``r = f / f_i`` the dynamic amplification is ``1 / |1 - r^2 + 2 i zeta r|``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.response.excitation import TableExcitation, order_coefficients
from drivetrain.results import DatasetResult

__all__ = ["TimeComparison", "compare_with_time_simulation"]


class TimeComparison(DatasetResult):
    """Forced response beside the time simulation, per variant (dimension ``variant``):
    ``firing_order_nm``, ``all_orders_nm`` (half peak-to-peak), ``time_simulation_nm``,
    ``error_firing``/``error_all`` (relative), ``mode_hz``, ``ratio`` (excitation / mode
    frequency), ``zeta`` (of that mode in the linearised full model), ``amplification``."""

    def table(self) -> Any:
        return self.dataset.to_dataframe().reset_index()

    def same_ranking(self, variable: str = "firing_order_nm") -> bool:
        t = self.dataset["time_simulation_nm"].values
        f = self.dataset[variable].values
        return bool(np.all(np.isfinite(t))) and list(np.argsort(t)) == list(np.argsort(f))

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"{d.attrs['shaft']} at {d.attrs['engine_speed_rpm']:g} rpm, gear "
                 f"{d.attrs['gear']}, order {d.attrs['firing_order']:g} "
                 f"({d.attrs['excitation_hz']:.1f} Hz)"]
        for i, v in enumerate(d["variant"].values):
            lines.append(f"{v}: forced response {float(d['firing_order_nm'][i]):.1f} N*m "
                         f"(all orders {float(d['all_orders_nm'][i]):.1f}), time simulation "
                         f"{float(d['time_simulation_nm'][i]):.1f} N*m; mode "
                         f"{float(d['mode_hz'][i]):.2f} Hz, r = {float(d['ratio'][i]):.3f}, "
                         f"zeta {float(d['zeta'][i]):.3f}")
        return lines


def compare_with_time_simulation(vehicle: Any, engine: Any, *,
                                 variants: Mapping[str, Any] | None = None, gear: int = 5,
                                 engine_speed_rpm: float = 1000.0, pedal: float = 1.0,
                                 shaft: str = "c7", mode: int | str = 2,
                                 time_amplitudes: Mapping[str, float] | None = None,
                                 orders: Sequence[float] | None = None,
                                 engine_result: Any = None) -> TimeComparison:
    """The §4.5 comparison (see the module docstring).

    Parameters
    ----------
    engine_result
        A steady engine run to use instead of running ``engine.steady(engine_speed_rpm,
        pedal, cycles=3)`` (the run of the time simulation).
    mode
        The use case's mode of the simplified chain in ``gear`` (paper: mode 2 in 5th gear).
    time_amplitudes
        Variant -> half peak-to-peak of ``shaft`` from the time simulation [N*m].
    """
    from drivetrain.modal import modal_analysis
    from drivetrain.response.api import forced_response
    from drivetrain.simulation.initial import steady_state
    from drivetrain.simulation.linearise import linearise
    from drivetrain.simulation.model import DrivetrainModel

    cars = dict(variants) if variants is not None else {
        "original": vehicle, **{m: vehicle.modify(m) for m in vehicle.modifications}}
    run = engine_result if engine_result is not None else engine.steady(
        speed=f"{engine_speed_rpm} rpm", pedal=pedal, cycles=3)
    firing = engine.cylinders / 2.0
    order_list = list(orders) if orders is not None else [0.5 * i for i in range(1, 13)]
    if firing not in order_list:
        order_list.append(firing)
    coef = order_coefficients(run.crank_angle, run.torque, [0.0, *order_list])
    mean = float(coef[0].real)
    speeds = np.array([engine_speed_rpm - 1.0, engine_speed_rpm + 1.0])
    table = TableExcitation({o: (speeds, np.full(2, abs(c)), np.full(2, np.angle(c)))
                             for o, c in zip(order_list, coef[1:], strict=True)},
                            source=f"engine '{engine.name}' at {engine_speed_rpm:g} rpm")
    rows: dict[str, list[float]] = {k: [] for k in (
        "firing_order_nm", "all_orders_nm", "time_simulation_nm", "mode_hz", "ratio", "zeta",
        "amplification")}
    f_exc = firing * engine_speed_rpm / 60.0
    for name, car in cars.items():
        common: dict[str, Any] = dict(excitation=table, rpm=[engine_speed_rpm],
                                      boundary="linearised", operating_torque=mean,
                                      refine=False, damping="elements")
        one = forced_response(car, gear, orders=[firing], **common)
        every = forced_response(car, gear, orders=sorted(order_list), **common)
        rows["firing_order_nm"].append(float(one.amplitude(shaft)[0]))
        rows["all_orders_nm"].append(float(
            every.dataset["torque_peak_to_peak"].sel(gear=gear, spring=shaft).values[0]) / 2)
        rows["time_simulation_nm"].append(float((time_amplitudes or {}).get(name, np.nan)))
        modes = modal_analysis(car, gear)
        i = modes.mode_index(mode)
        f_mode = float(modes.frequencies_hz[i])
        model = DrivetrainModel.from_vehicle(car, gear)
        steady = steady_state(model, engine_speed=engine_speed_rpm * math.pi / 30, torque=mean)
        lin = linearise(steady.model, steady.y, groups=car.groups())
        j = int(np.argmin(np.abs(lin.frequencies_hz - f_mode)))
        zeta = float(lin.damping_ratios[j])
        r = f_exc / f_mode
        rows["mode_hz"].append(f_mode)
        rows["ratio"].append(r)
        rows["zeta"].append(zeta)
        rows["amplification"].append(1.0 / abs(1.0 - r**2 + 2j * zeta * r))
    data: dict[str, tuple[Any, ...]] = {
        k: ("variant", np.array(v), {"units": "N*m" if k.endswith("_nm") else "1"})
        for k, v in rows.items()}
    data["mode_hz"] = ("variant", np.array(rows["mode_hz"]), {"units": "Hz"})
    t = np.array(rows["time_simulation_nm"])
    data["error_firing"] = ("variant", np.array(rows["firing_order_nm"]) / t - 1.0)
    data["error_all"] = ("variant", np.array(rows["all_orders_nm"]) / t - 1.0)
    ds = xr.Dataset(data, coords={"variant": list(cars)},
                    attrs={"shaft": shaft, "gear": gear, "engine_speed_rpm": engine_speed_rpm,
                           "firing_order": firing, "excitation_hz": f_exc,
                           "mean_torque_nm": mean, "firing_order_torque_nm": float(
                               abs(coef[1 + order_list.index(firing)])),
                           "engine": str(engine.name), "reference": "paper §4.5, Figure 14"})
    return TimeComparison(ds)
