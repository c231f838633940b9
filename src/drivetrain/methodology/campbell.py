"""Campbell diagram: eigenfrequencies against engine speed with engine orders (paper Figure 11).

An engine order ``k`` excites at ``f = k n / 60`` (``n`` in rpm). A four-stroke engine with ``z``
cylinders fires ``z / 2`` times per revolution: order 3 for the six-cylinder of the paper, 1.5 for
its three-cylinder derivative (§4.5: "it excites the drivetrain with the 1.5 order"). Where an
order line crosses an eigenfrequency the engine runs in resonance; for a speed-independent
eigenfrequency the crossing speed is ``n = 60 f / k``.

The eigenfrequencies of the simplified chain (paper §4.1) do **not** depend on engine speed: it
has no gyroscopic, centrifugal or speed-dependent stiffness terms. They are nonetheless solved on
the speed grid, mode by mode with MAC tracking (:func:`drivetrain.modal.track_modes`, as in
ROSS), through a :class:`SpeedModel`, so that a speed-dependent model (e.g. a DMF whose arc-spring
rate grows with speed) plugs in without changing the diagram, the crossings or the plots.

**Every mode is kept**, the lowest included (openTorsion's Campbell silently drops the lowest
mode, which on a grounded drivetrain is the shuffle mode).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import xarray as xr

from drivetrain.errors import ParameterError
from drivetrain.methodology.variants import variants as make_variants
from drivetrain.modal import modal_analysis, modal_sweep
from drivetrain.naming import order_name
from drivetrain.network import Network
from drivetrain.results import DatasetResult
from drivetrain.vehicles import Vehicle

__all__ = [
    "CampbellResult",
    "ConstantChain",
    "SpeedModel",
    "campbell",
    "engine_orders",
    "order_name",
]


class SpeedModel(Protocol):
    """How the linear model depends on engine speed.

    ``network`` gives the topology (and default values) for a gear; ``values`` gives the
    stiffnesses ``(N, n_springs)`` and inertias ``(N, n_inertias)`` at ``N`` engine speeds.
    """

    def network(self, vehicle: Vehicle, gear: int) -> Network: ...

    def values(self, vehicle: Vehicle, gear: int,
               speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class ConstantChain:
    """The simplified chain of paper §4.1, the same at every engine speed."""

    def network(self, vehicle: Vehicle, gear: int) -> Network:
        return vehicle.simplified(gear)

    def values(self, vehicle: Vehicle, gear: int,
               speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        network = self.network(vehicle, gear)
        n = len(speeds)
        return (np.tile(network.stiffness, (n, 1)), np.tile(network.inertia, (n, 1)))


def engine_orders(vehicle: Vehicle, extra: Iterable[float] = (), *,
                  firing: bool = True) -> tuple[float, ...]:
    """The engine's own orders - the firing order (``z/2`` for a four-stroke, ``z`` for a
    two-stroke engine) and the vehicle file's ``[engine] extra_orders`` - unless ``firing`` is
    False, followed by ``extra``, without duplicates.

    Parameters
    ----------
    vehicle
        The vehicle whose ``[engine]`` table gives cylinders, strokes and extra orders.
    extra
        More engine orders [1/rev].
    firing
        Include the engine's own orders.
    """
    own = (vehicle.engine.firing_order, *vehicle.engine.extra_orders) if firing else ()
    orders: list[float] = []
    for order in (*own, *extra):
        order = float(order)
        if not (math.isfinite(order) and order > 0):
            raise ParameterError("an engine order must be positive", key="order", value=order)
        if order not in orders:
            orders.append(order)
    if not orders:
        raise ParameterError("no engine orders", key="orders")
    return tuple(orders)


class CampbellResult(DatasetResult):
    """Eigenfrequencies against engine speed per variant and gear, with engine orders.

    Dataset: ``frequency`` [Hz] (variant, gear, speed, mode), ``mac`` (same dims: MAC of each
    tracked mode with its predecessor on the speed grid), ``label`` (variant, gear, mode), and
    the coordinates ``speed`` [rpm] and ``order``. Modes are numbered by ascending frequency at
    the lowest speed and followed by MAC tracking; none is dropped.
    """

    @property
    def speeds_rpm(self) -> np.ndarray:
        return self.dataset["speed"].values

    @property
    def orders(self) -> tuple[float, ...]:
        return tuple(float(o) for o in self.dataset["order"].values)

    @property
    def variants(self) -> list[str]:
        return [str(v) for v in self.dataset["variant"].values]

    @property
    def gears(self) -> list[int]:
        return [int(g) for g in self.dataset["gear"].values]

    def curve(self, variant: str, gear: int, mode: int) -> np.ndarray:
        """Frequency [Hz] of one tracked mode (1-based) over the speed grid."""
        return self.dataset["frequency"].sel(variant=variant, gear=gear, mode=mode).values

    def crossings(self) -> Any:
        """Resonance speeds: every crossing of an order line with a mode, as a DataFrame.

        Columns ``variant``, ``gear``, ``mode``, ``label``, ``order``, ``speed_rpm``,
        ``frequency_hz`` and ``operating`` (between idle and maximum speed). Between grid
        points the difference ``f_mode(n) - k n / 60`` is interpolated linearly, which is exact
        for a speed-independent mode (``n = 60 f / k``).
        """
        import pandas as pd

        rows = []
        n = self.speeds_rpm
        d = self.dataset
        idle = float(d.attrs.get("idle_rpm", n[0]))
        top = float(d.attrs.get("max_rpm", n[-1]))
        for variant in self.variants:
            for gear in self.gears:
                labels = d["label"].sel(variant=variant, gear=gear).values
                freqs = d["frequency"].sel(variant=variant, gear=gear).values  # (speed, mode)
                for m in range(freqs.shape[1]):
                    for order in self.orders:
                        for speed in _zero_crossings(n, freqs[:, m] - order * n / 60.0):
                            rows.append({"variant": variant, "gear": gear, "mode": m + 1,
                                         "label": str(labels[m]), "order": order,
                                         "speed_rpm": speed, "frequency_hz": order * speed / 60,
                                         "operating": bool(idle <= speed <= top)})
        columns = ["variant", "gear", "mode", "label", "order", "speed_rpm", "frequency_hz",
                   "operating"]
        table = pd.DataFrame(rows, columns=columns)
        rank = {v: i for i, v in enumerate(self.variants)}
        table = table.assign(_rank=table["variant"].map(rank))
        table = table.sort_values(["_rank", "gear", "order", "speed_rpm"], kind="stable")
        return table.drop(columns="_rank").reset_index(drop=True)

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"variants {', '.join(self.variants)}; gears {self.gears}; orders "
                 f"{', '.join(order_name(o) for o in self.orders)}; "
                 f"{self.speeds_rpm[0]:.0f}-{self.speeds_rpm[-1]:.0f} rpm; "
                 f"{d.sizes['mode']} modes"]
        crossings = self.crossings()
        lines.append(f"{len(crossings)} crossings")
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: orders, gears, variants, speed range, modes and crossings
        (``drivetrain campbell --json``)."""
        d = self.dataset
        return {
            "vehicle": d.attrs["vehicle"], "orders": list(self.orders), "gears": self.gears,
            "variants": self.variants,
            "speed_range_rpm": [float(self.speeds_rpm[0]), float(self.speeds_rpm[-1])],
            "modes": {v: {str(g): [{"mode": m + 1, "label": str(d["label"].sel(
                variant=v, gear=g).values[m]), "frequency_hz": float(
                d["frequency"].sel(variant=v, gear=g).values[0, m])}
                for m in range(d.sizes["mode"])] for g in self.gears} for v in self.variants},
            "crossings": self.crossings().to_dict(orient="records"),
        }

    def plot(self, gears: Sequence[int] | None = None, **kwargs: Any) -> Any:
        """Figure 11 style diagram (:func:`drivetrain.plotting.campbell.campbell_figure`)."""
        from drivetrain.plotting.campbell import campbell_figure

        return campbell_figure(self, gears=gears, **kwargs)


def _zero_crossings(x: np.ndarray, h: np.ndarray) -> list[float]:
    """Abscissae where the sampled function ``h(x)`` crosses or touches zero (linear
    interpolation between samples)."""
    out: list[float] = []
    for i in range(len(x) - 1):
        a, b = h[i], h[i + 1]
        if a == 0.0:
            out.append(float(x[i]))
        elif a * b < 0.0:
            out.append(float(x[i] - a * (x[i + 1] - x[i]) / (b - a)))
    if len(x) and h[-1] == 0.0:
        out.append(float(x[-1]))
    return out


def campbell(
    vehicle: Vehicle,
    gears: Iterable[int] | None = None,
    *,
    variants: Mapping[str, Vehicle] | Iterable[str] | None = None,
    orders: Iterable[float] | None = None,
    speeds_rpm: Sequence[float] | None = None,
    from_rpm: float | None = None,
    points: int = 121,
    model: SpeedModel | None = None,
) -> CampbellResult:
    """Eigenfrequencies of chosen gears against engine speed, original and modifications.

    Parameters
    ----------
    vehicle
        The original vehicle.
    gears
        Gears to analyse (1-based); default every gear.
    variants
        Name -> vehicle, or modifications (stored names, ``"name: expression"``); default: the
        original and every modification stored in the vehicle file.
    orders
        Engine orders; default the firing order (:func:`engine_orders`).
    speeds_rpm
        Engine speed grid [rpm]; default ``points`` speeds from ``from_rpm`` to the maximum
        speed of the vehicle file.
    from_rpm
        Start of the default grid; default the idle speed of the vehicle file. Use 0 to see the
        resonances passed below idle (a dual-mass flywheel is tuned to have them there).
    points
        Size of the default grid.
    model
        How the linear model depends on speed; default :class:`ConstantChain`.

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> car = load_vehicle("reference-6cyl")
    >>> result = campbell(car, [5], variants={"original": car}, orders=[1.5], from_rpm=0)
    >>> table = result.crossings()
    >>> row = table[table["mode"] == 2].iloc[0]
    >>> bool(abs(row.speed_rpm - 60 * modal_analysis(car, 5).frequencies_hz[1] / 1.5) < 1e-6)
    True
    """
    model = model or ConstantChain()
    gear_list = list(range(1, vehicle.n_gears + 1)) if gears is None else [int(g) for g in gears]
    if not gear_list:
        raise ParameterError("no gears", key="gears")
    for gear in gear_list:
        vehicle.check_gear(gear)
    if variants is None:
        named = make_variants(vehicle)
    elif isinstance(variants, Mapping):
        named = dict(variants)
    else:
        named = make_variants(vehicle, variants, stored=False)
    order_list = engine_orders(vehicle) if orders is None else engine_orders(
        vehicle, orders, firing=False)
    if speeds_rpm is None:
        start = vehicle.engine.idle_rpm if from_rpm is None else float(from_rpm)
        if not (math.isfinite(start) and 0.0 <= start < vehicle.engine.max_rpm):
            raise ParameterError("the speed range must start at >= 0 rpm below the maximum "
                                 f"speed ({vehicle.engine.max_rpm:.0f} rpm)", key="from_rpm",
                                 value=from_rpm)
        if points < 2:
            raise ParameterError("need at least 2 speeds", key="points", value=points)
        speed = np.linspace(start, vehicle.engine.max_rpm, int(points))
    else:
        speed = np.asarray(speeds_rpm, dtype=float)
        if speed.ndim != 1 or len(speed) < 2 or np.any(np.diff(speed) <= 0) or speed[0] < 0:
            raise ParameterError("the speed grid must rise strictly from >= 0 rpm",
                                 key="speeds_rpm")
    omega = speed * math.pi / 30.0
    n_modes = {model.network(vehicle, g).n_dofs for g in gear_list}
    if len(n_modes) != 1:
        raise ParameterError("the gears have different numbers of modes", key="gears")
    n = n_modes.pop()
    frequency = np.empty((len(named), len(gear_list), len(speed), n))
    mac = np.empty_like(frequency)
    labels = np.empty((len(named), len(gear_list), n), dtype=object)
    for a, car in enumerate(named.values()):
        for b, gear in enumerate(gear_list):
            network = model.network(car, gear)
            stiffness, inertia = model.values(car, gear, omega)
            tracked = modal_sweep(network, stiffness, inertia, sensitivities=False).tracked()
            frequency[a, b] = tracked.frequencies_hz
            mac[a, b] = tracked.dataset["mac"].values
            labels[a, b] = modal_analysis(network.with_values(
                _values_at(network, stiffness[0], inertia[0])), groups=car.groups()).labels
    dataset = xr.Dataset(
        {
            "frequency": (("variant", "gear", "speed", "mode"), frequency, {"units": "Hz"}),
            "mac": (("variant", "gear", "speed", "mode"), mac,
                    {"units": "1", "long_name": "MAC with the mode at the previous speed"}),
            "label": (("variant", "gear", "mode"), labels),
        },
        coords={"variant": list(named), "gear": gear_list, "speed": speed,
                "mode": np.arange(1, n + 1), "order": list(order_list)},
        attrs={"vehicle": vehicle.name, "speed_units": "rpm",
               "idle_rpm": vehicle.engine.idle_rpm, "max_rpm": vehicle.engine.max_rpm,
               "gear_names": ",".join(f"{vehicle.gear_names[g - 1]} gear"
                                      if vehicle.gear_names else f"gear {g}"
                                      for g in gear_list),
               "model": type(model).__name__, "firing_order": vehicle.engine.firing_order,
               "modifications": "; ".join(f"{k}: {'; '.join(v.applied)}"
                                          for k, v in named.items() if v.applied)},
    )
    dataset["speed"].attrs.update(units="rpm", long_name="engine speed")
    return CampbellResult(dataset)


def _values_at(network: Network, stiffness: np.ndarray, inertia: np.ndarray) -> dict[str, float]:
    values = dict(zip(network.spring_names, map(float, stiffness), strict=True))
    values |= dict(zip(network.inertia_names, map(float, inertia), strict=True))
    return values
