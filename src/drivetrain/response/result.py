"""The result object of the forced response."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.response.damping import DampingModel
from drivetrain.response.excitation import Excitation
from drivetrain.results import DatasetResult, split_state

__all__ = ["SPRING_TORQUE", "ForcedResponse", "build_dataset"]

SPRING_TORQUE = ("torque through spring k = (c_k + i Omega (d_k + beta c_k)) g_k^T q: stiffness, "
                 "element damper and Rayleigh beta C (a damper beta c_k across each spring); "
                 "Rayleigh alpha M and modal damping act on the absolute motion, not through "
                 "the springs")
"""The convention of ``torque_amplitude`` (see :func:`drivetrain.response.system.spring_dampers`),
stored in every result's attributes."""


def build_dataset(systems: dict[int, Any], fields: dict[str, np.ndarray],
                  ptp: np.ndarray | None, orders: Sequence[float], rpm: np.ndarray,
                  grid: np.ndarray, excitation: Excitation, damping: DampingModel,
                  boundary: str) -> xr.Dataset:
    """Assemble the xarray Dataset from the output fields of
    :func:`~drivetrain.response.harmonic.output_fields` (units in attributes; complex values
    as amplitude and phase, phase in rad of ``Re(X e^{i k theta})``) and the superposed
    peak-to-peak ``ptp`` (gear, rpm, spring)."""
    gears = list(systems)
    first = systems[gears[0]]
    net = first.network
    springs = list(net.spring_names)
    bodies = list(net.inertia_names)
    omega = fields["omega"]
    force = fields["force"]
    dims_s = ("gear", "order", "rpm", "spring")
    dims_b = ("gear", "order", "rpm", "body")
    n_modes = max(len(s.omega) for s in systems.values())
    nat = np.full((len(gears), n_modes), np.nan)
    zeta = np.full((len(gears), n_modes), np.nan)
    labels = np.full((len(gears), n_modes), "", dtype=object)
    for i, g in enumerate(gears):
        s = systems[g]
        nat[i, :len(s.omega)] = s.omega / (2 * math.pi)
        zeta[i, :len(s.omega)] = s.zetas
        labels[i, :len(s.labels)] = s.labels
    data: dict[str, Any] = {
        "torque_amplitude": (dims_s, fields["torque_amplitude"],
                             {"units": "N*m", "long_name": "spring torque amplitude "
                              "(stiffness + damper part)"}),
        "torque_phase": (dims_s, fields["torque_phase"], {"units": "rad"}),
        "stiffness_torque_amplitude": (dims_s, fields["stiffness_torque_amplitude"],
                                       {"units": "N*m",
                                       "long_name": "|c_k g_k^T q|"}),
        "stiffness_torque_phase": (dims_s, fields["stiffness_torque_phase"],
                                   {"units": "rad"}),
        "damper_torque_amplitude": (dims_s, fields["damper_torque_amplitude"],
                                    {"units": "N*m",
                                    "long_name": "|i Omega (d_k + beta c_k) g_k^T q| (element "
                                    "dampers and Rayleigh beta C)"}),
        "damper_torque_phase": (dims_s, fields["damper_torque_phase"], {"units": "rad"}),
        "angle_amplitude": (dims_b, fields["angle_amplitude"], {"units": "rad"}),
        "angle_phase": (dims_b, fields["angle_phase"], {"units": "rad"}),
        "speed_amplitude": (dims_b, fields["speed_amplitude"], {"units": "rad/s"}),
        "acceleration_amplitude": (dims_b, fields["acceleration_amplitude"],
                                   {"units": "rad/s^2"}),
        "excitation_amplitude": (("order", "rpm"), np.abs(force), {"units": "N*m"}),
        "excitation_phase": (("order", "rpm"), np.angle(force), {"units": "rad"}),
        "frequency": (("order", "rpm"), omega / (2 * math.pi), {"units": "Hz"}),
        "on_grid": ("rpm", np.isin(rpm, grid).astype(np.int8),
                    {"long_name": "1: requested speed, 0: added at a peak"}),
        "natural_frequency": (("gear", "mode"), nat, {"units": "Hz",
                              "long_name": "undamped natural frequency"}),
        "modal_damping_ratio": (("gear", "mode"), zeta, {"units": "1"}),
        "mode_label": (("gear", "mode"), labels),
    }
    if ptp is not None:
        data["torque_peak_to_peak"] = (
            ("gear", "rpm", "spring"), ptp,
            {"units": "N*m", "long_name": "peak-to-peak of all orders superposed "
             "phase-correctly"})
    if boundary == "linearised":
        v = fields["vehicle_speed"]
        data["vehicle_acceleration_amplitude"] = (("gear", "order", "rpm"),
                                                  np.abs(v) * omega[None], {"units": "m/s^2"})
    attrs = {"boundary": boundary, "damping": damping.describe(),
             "spring_torque": SPRING_TORQUE,
             "excitation": excitation.describe(), "node": first.node,
             **{k: v for k, v in first.attrs.items() if k != "gear"
                and isinstance(v, int | float | str)}}
    return xr.Dataset(data, coords={"gear": gears, "order": list(orders), "rpm": rpm,
                                    "spring": springs, "body": bodies,
                                    "mode": np.arange(1, n_modes + 1)}, attrs=attrs)


class ForcedResponse(DatasetResult):
    """Steady response to engine orders over engine speed (see :func:`forced_response`).

    Variables (coordinates ``gear``, ``order``, ``rpm``, ``spring``, ``body``, ``mode``):
    ``torque_amplitude``/``torque_phase`` of every spring (stiffness and damper parts also
    separately), ``torque_peak_to_peak`` of all orders superposed, ``angle_amplitude``,
    ``speed_amplitude``, ``acceleration_amplitude`` of every inertia, the excitation, the
    excitation frequency, ``natural_frequency``/``mode_label`` of the undamped modes (Campbell
    crossings) and, for the linearised boundary, ``vehicle_acceleration_amplitude``.

    Parameters
    ----------
    dataset
        The variables above.
    systems
        Gear -> the linear system (:class:`ChainSystem` or :class:`StateSpaceSystem`) solved.
    excitation
        The excitation that drove it.
    orders
        The engine orders; default those of ``dataset``.
    """

    _state_attrs = ("systems", "excitation", "orders")  # saved with the dataset, as JSON

    @classmethod
    def from_dataset(cls, dataset: xr.Dataset) -> ForcedResponse:
        """The response saved as ``dataset``, with its linear systems and excitation."""
        data, state = split_state(dataset)
        return cls(data, systems=state.get("systems"), excitation=state.get("excitation"),
                   orders=state.get("orders"))

    def __init__(self, dataset: xr.Dataset, *, systems: dict[int, Any] | None = None,
                 excitation: Excitation | None = None,
                 orders: Sequence[float] | None = None) -> None:
        super().__init__(dataset)
        self.systems = systems or {}
        self.excitation = excitation
        self.orders = list(orders) if orders is not None else [
            float(o) for o in dataset["order"].values]

    # -- access ---------------------------------------------------------------------------------
    @property
    def rpm(self) -> np.ndarray:
        return self.dataset["rpm"].values

    def amplitude(self, spring: str, order: float | None = None,
                  gear: int | None = None) -> np.ndarray:
        """Torque amplitude [N*m] of ``spring`` over :attr:`rpm`."""
        return self.dataset["torque_amplitude"].sel(
            spring=spring, order=self._order(order), gear=self._gear(gear)).values

    def _gear(self, gear: int | None) -> int:
        gears = [int(g) for g in self.dataset["gear"].values]
        if gear is None:
            return gears[0]
        if int(gear) not in gears:
            raise ParameterError(f"gear not computed; gears: {gears}", key="gear", value=gear)
        return int(gear)

    def _order(self, order: float | None) -> float:
        orders = [float(o) for o in self.dataset["order"].values]
        if order is None:
            return orders[0]
        hit = [o for o in orders if abs(o - float(order)) < 1e-9]
        if not hit:
            raise ParameterError(f"order not computed; orders: {orders}", key="order",
                                 value=order)
        return hit[0]

    def peaks(self, springs: Sequence[str] | None = None) -> list[dict[str, Any]]:
        """Local maxima of every spring torque over engine speed, each with the label of the
        mode whose natural frequency is nearest to the excitation frequency there.

        A maximum at the first or last speed (the amplitude falls into the grid from there) is
        listed with ``edge=True``: the grid cuts it off, the true peak may lie outside; interior
        maxima have ``edge=False``.
        """
        d = self.dataset
        springs = list(springs) if springs is not None else [str(s) for s in d["spring"].values]
        out = []
        rpm = self.rpm
        for g in d["gear"].values:
            nat = d["natural_frequency"].sel(gear=g).values
            labels = d["mode_label"].sel(gear=g).values
            valid = np.isfinite(nat) & (nat > 0)
            for o in d["order"].values:
                for s in springs:
                    a = d["torque_amplitude"].sel(gear=g, order=o, spring=s).values
                    if a.size < 2:
                        continue
                    idx = [int(i) for i in
                           np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1]
                    edges = [i for i, j in ((0, 1), (a.size - 1, a.size - 2)) if a[i] > a[j]]
                    for i in sorted({*idx, *edges}):
                        f = float(float(o) * rpm[i] / 60.0)
                        j = int(np.argmin(np.where(valid, np.abs(np.log(f / np.where(
                            valid, nat, 1.0))), np.inf)))
                        out.append({"element": s, "gear": int(g), "order": float(o),
                                    "rpm": float(rpm[i]), "frequency_hz": f,
                                    "amplitude_nm": float(a[i]), "mode_label": str(labels[j]),
                                    "edge": bool(i in edges)})
        return out

    def to_dict(self, springs: Sequence[str] | None = None) -> dict[str, Any]:
        """JSON-ready, nested by gear and order.

        ``rpm`` (the speeds, refined peaks included), ``gears``, ``orders``, ``response``:
        ``{gear: {order: {"amplitude_nm": {spring: [...]}, "phase_rad": {spring: [...]}}}}``
        (keys as text, e.g. ``"5"`` and ``"1.5"``; the phase of ``Re(T e^{i k theta})``),
        ``peaks`` (each with ``edge``: a maximum at the first or last speed of the grid, where
        the true peak may lie outside it), the damping, boundary, excitation and the spring
        torque convention.
        """
        d = self.dataset
        springs = list(springs) if springs is not None else [str(s) for s in d["spring"].values]
        orders = [float(v) for v in d["order"].values]
        gears = [int(v) for v in d["gear"].values]
        amp = d["torque_amplitude"].sel(spring=springs).values
        phase = d["torque_phase"].sel(spring=springs).values
        response = {
            str(g): {f"{o:g}": {
                "amplitude_nm": {s: [float(v) for v in amp[gi, oi, :, si]]
                                 for si, s in enumerate(springs)},
                "phase_rad": {s: [float(v) for v in phase[gi, oi, :, si]]
                              for si, s in enumerate(springs)}}
                for oi, o in enumerate(orders)}
            for gi, g in enumerate(gears)}
        return {"rpm": [float(r) for r in self.rpm], "gears": gears, "orders": orders,
                "response": response,
                "peaks": [{k: p[k] for k in ("element", "gear", "order", "rpm", "amplitude_nm",
                                            "mode_label", "edge")}
                          for p in self.peaks(springs)],
                "damping": d.attrs.get("damping", ""), "boundary": d.attrs.get("boundary", ""),
                "excitation": d.attrs.get("excitation", ""),
                "spring_torque": d.attrs.get("spring_torque", "")}

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"{d.attrs.get('vehicle', 'network')}: boundary {d.attrs['boundary']}, damping "
                 f"{d.attrs['damping']}, excitation {d.attrs['excitation']} on "
                 f"{d.attrs['node']}",
                 f"gears {[int(g) for g in d['gear'].values]}, orders "
                 f"{[float(o) for o in d['order'].values]}, {d.sizes['rpm']} speeds "
                 f"{self.rpm[0]:.0f}..{self.rpm[-1]:.0f} rpm"]
        amp = d["torque_amplitude"]
        for s in d["spring"].values[:8]:
            a = amp.sel(spring=s)
            i = np.unravel_index(int(np.argmax(a.values)), a.shape)
            lines.append(f"{s}: max {float(a.values[i]):.4g} N*m (gear {int(d['gear'][i[0]])}, "
                         f"order {float(d['order'][i[1]]):g}, {float(d['rpm'][i[2]]):.0f} rpm)")
        return lines

    # -- sensitivities --------------------------------------------------------------------------
    def sensitivities(self, element: str, *, order: float | None = None, gear: int | None = None,
                      rpm: float | tuple[float, float] | None = None,
                      parameters: Sequence[str] | None = None) -> Any:
        """Exact ``d ln|T| / d ln p`` of the torque amplitude of spring ``element`` (see
        :func:`drivetrain.response.sensitivity.amplitude_sensitivities`), at one speed or over
        a band ``(lo, hi)`` [rpm] (default: the whole grid)."""
        from drivetrain.response.sensitivity import amplitude_sensitivities

        g = self._gear(gear)
        if g not in self.systems:
            raise ParameterError("this result holds no linear system for that gear", key="gear")
        o = self._order(order)
        if rpm is None:
            speeds = self.rpm
        elif isinstance(rpm, tuple | list):
            lo, hi = float(rpm[0]), float(rpm[1])
            speeds = self.rpm[(self.rpm >= lo) & (self.rpm <= hi)]
            if speeds.size == 0:
                raise ParameterError("no computed speed in the band", key="rpm", value=rpm)
        else:
            speeds = np.array([float(rpm)])
        assert self.excitation is not None
        return amplitude_sensitivities(self.systems[g], element, o, speeds, self.excitation,
                                       parameters=parameters)

    # -- plots ----------------------------------------------------------------------------------
    def plot(self, springs: Sequence[str] | None = None, gear: int | None = None,
             ax: Any = None) -> Any:
        """Order cuts: torque amplitude over engine speed per order, Campbell crossings marked."""
        from drivetrain.plotting.response import order_cuts

        return order_cuts(self, springs=springs, gear=gear, ax=ax)

    def plot_map(self, spring: str, gear: int | None = None, ax: Any = None) -> Any:
        """Colour map of one spring's torque amplitude over engine speed and frequency."""
        from drivetrain.plotting.response import response_map

        return response_map(self, spring, gear=gear, ax=ax)
