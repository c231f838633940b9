"""``forced_response``: the steady response to engine orders over engine speed, per gear."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError, plain
from drivetrain.response.damping import DampingModel, parse_damping
from drivetrain.response.excitation import Excitation, parse_excitation
from drivetrain.response.harmonic import evaluate, output_fields, peak_to_peak_parts, refine_peaks

if TYPE_CHECKING:
    from drivetrain.network import Network
    from drivetrain.response.result import ForcedResponse
    from drivetrain.vehicles import Vehicle

__all__ = ["DEFAULT_RPM", "MAX_SPEEDS", "build_system", "forced_response", "order_cut"]

DEFAULT_RPM = np.linspace(600.0, 7000.0, 500)
"""Default engine-speed grid [rpm]: 600-7000 rpm, 500 speeds (before peak refinement)."""

MAX_SPEEDS = 100_000
"""Largest engine-speed grid [speeds] :func:`forced_response` accepts (before peak refinement):
a 0.064 rpm step over 600-7000 rpm. Every speed holds a complex amplitude per order, spring and
gear (and the superposed peak-to-peak), so a grid of 10^9 speeds would need tens of GB; the
limit refuses such a grid before anything is allocated."""


def build_system(vehicle: Vehicle | Network, gear: int | None, damping: DampingModel,
                 boundary: str, node: str | None, rpm: np.ndarray,
                 operating_torque: float | None = None,
                 operating_rpm: Sequence[float] | np.ndarray | None = None) -> Any:
    """The linear system of one gear for the chosen boundary."""
    from drivetrain.response.system import chain_system, linearised_system

    if boundary == "chain":
        return chain_system(vehicle, gear, damping, node)
    if boundary == "linearised":
        from drivetrain.network import Network

        if isinstance(vehicle, Network):
            raise ParameterError("the linearised boundary needs a vehicle (tires, chassis)",
                                 key="boundary", value=boundary)
        if gear is None:  # forced_response passes None only for a network (refused above)
            raise ParameterError("the linearised boundary needs a gear", key="gear")
        if operating_rpm is None:
            lo, hi = float(np.min(rpm)), float(np.max(rpm))
            nodes = np.arange(250.0 * math.floor(lo / 250.0), hi + 250.0, 250.0)
            nodes = nodes[nodes > 0.0]
            operating_rpm = np.union1d(nodes, [lo, hi]) if rpm.size > 1 else [lo]
        return linearised_system(vehicle, gear, damping, node, operating_rpm, operating_torque)
    raise ParameterError("unknown boundary", key="boundary", value=boundary,
                         expected="'chain' or 'linearised'")


def _grid(rpm: Any) -> np.ndarray:
    """The engine speeds [rpm] of ``rpm`` (``None``, ``"START:STOP[:STEP]"`` or numbers),
    checked (finite, positive, at most :data:`MAX_SPEEDS`) before any array is built."""
    if rpm is None:
        return DEFAULT_RPM.copy()
    if isinstance(rpm, str):
        parts = rpm.split(":")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ParameterError("expected START:STOP:STEP or START:STOP [rpm]", key="rpm",
                                 value=rpm) from None
        if len(values) == 2:
            values.append(10.0)
        if len(values) != 3:
            raise ParameterError("expected START:STOP:STEP or START:STOP [rpm]", key="rpm",
                                 value=rpm)
        if not all(math.isfinite(v) for v in values):
            raise ParameterError("START, STOP and STEP must be finite numbers", key="rpm",
                                 value=rpm, expected="START:STOP:STEP [rpm]")
        if not (values[2] > 0 and values[1] >= values[0] and values[0] > 0):
            raise ParameterError("expected START:STOP:STEP with 0 < START <= STOP, STEP > 0",
                                 key="rpm", value=rpm, expected="rpm")
        start, stop, step = values
        intervals = math.floor((stop - start) / step + 1e-9)
        if intervals + 1 > MAX_SPEEDS:
            least = (stop - start) / (MAX_SPEEDS - 1)
            raise ParameterError(
                f"the grid would hold {int(intervals) + 1:,} speeds, above the limit of "
                f"{MAX_SPEEDS} speeds: use a STEP of at least {least:.3g} rpm", key="rpm",
                value=rpm, expected=f"at most {MAX_SPEEDS} speeds")
        grid = start + step * np.arange(int(intervals) + 1)
    else:
        grid = np.atleast_1d(np.asarray(rpm, dtype=float))
        if grid.size > MAX_SPEEDS:
            raise ParameterError(f"the grid holds {grid.size} speeds, above the limit of "
                                 f"{MAX_SPEEDS} speeds", key="rpm", value=f"{grid.size} speeds",
                                 expected=f"at most {MAX_SPEEDS} speeds")
    if grid.size == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0.0):
        raise ParameterError("engine speeds must be finite and positive", key="rpm",
                             value=rpm, expected="rpm > 0")
    return np.unique(grid)


def _speeds(systems: list[Any], orders: list[float], grid: np.ndarray, excitation: Excitation,
            refine: bool) -> np.ndarray:
    """The grid with the exact peak speeds of every system's spring torques added
    (:func:`~drivetrain.response.harmonic.refine_peaks`) when ``refine``."""
    extra: list[np.ndarray] = []
    if refine and grid.size >= 2:
        for system in systems:
            extra.append(refine_peaks(system, orders, grid, excitation))
    refined = np.concatenate(extra) if extra else np.empty(0)
    full = np.unique(np.concatenate([grid, refined]))
    # drop refined points closer than 1e-9 relative to a neighbour (duplicates of a grid point)
    keep = np.concatenate([[True], np.diff(full) > 1e-9 * full[1:]])
    return full[keep]


def forced_response(
    vehicle: Vehicle | Network,
    gear: int | Sequence[int] | None = None,
    *,
    orders: float | Sequence[float] | None = None,
    excitation: str | float | Excitation = "100 N*m",
    damping: str | DampingModel | None = None,
    rpm: Any = None,
    boundary: str = "chain",
    node: str | None = None,
    refine: bool = True,
    operating_torque: float | None = None,
    operating_rpm: Sequence[float] | None = None,
    superpose: bool = True,
) -> ForcedResponse:
    """Steady forced response to engine orders over engine speed, for one or more gears.

    Parameters
    ----------
    vehicle
        A vehicle, or a network (then ``gear`` is ignored and the network is used as given).
    gear
        Gear or gears (default: all gears of the vehicle).
    orders
        Engine orders [1/rev]; default the firing order and the vehicle's extra orders.
    excitation
        ``"100 N*m"`` (flat), a table file (``.csv``/``.toml``), or an :class:`Excitation`
        (e.g. :class:`~drivetrain.response.excitation.EngineExcitation`).
    damping
        See :func:`~drivetrain.response.damping.parse_damping`; default ``elements``.
    rpm
        Engine speeds [rpm] (array, or ``"START:STOP:STEP"``); default 600-7000 rpm, 500 speeds.
    boundary
        ``"chain"`` (simplified chain of §4.1, default) or ``"linearised"`` (full model
        linearised about steady driving).
    node
        Excitation node; default the engine torque node of the vehicle file.
    refine
        Add the exact peak speed of every spring torque to the grid wherever its slope turns
        from rising to falling between two speeds, the first and last interval included (see
        :func:`~drivetrain.response.harmonic.refine_peaks`).
    operating_torque, operating_rpm
        Linearised boundary: mean engine torque of the operating point [N*m] (default road
        load) and the speeds at which the model is linearised (default every 250 rpm).
    superpose
        Also compute ``torque_peak_to_peak``, the peak-to-peak of all orders superposed
        phase-correctly (the most expensive output; with one order it is twice the amplitude).

    Returns
    -------
    ForcedResponse
    """
    from drivetrain.network import Network
    from drivetrain.response.result import ForcedResponse, build_dataset

    if boundary not in ("chain", "linearised"):
        raise ParameterError("unknown boundary", key="boundary", value=boundary,
                             expected="'chain' or 'linearised'")
    model = parse_damping(damping)
    exc = parse_excitation(excitation)
    grid = _grid(rpm)
    is_network = isinstance(vehicle, Network)
    if isinstance(vehicle, Network):  # is_network, spelt out so that the type is narrowed
        gears = [0]
    elif gear is None:
        gears = list(range(1, vehicle.n_gears + 1))
    else:
        gears = [int(g) for g in np.atleast_1d(gear)]
        for g in gears:
            vehicle.check_gear(g)
    if orders is None:
        if isinstance(vehicle, Network):  # is_network
            raise ParameterError("give the orders for a network", key="orders")
        orders = [vehicle.engine.firing_order, *vehicle.engine.extra_orders]
        order_list = sorted({float(o) for o in orders})  # the firing order may be extra too
    else:
        given = [float(o) for o in np.atleast_1d(orders)]
        order_list = sorted(set(given))
        if len(order_list) < len(given):
            twice = next(o for o in given if given.count(o) > 1)
            raise ParameterError(f"order {twice:g} is given twice", key="orders",
                                 value=plain(list(np.atleast_1d(orders))),
                                 expected="distinct orders [1/rev]")
    if not order_list or any(not (math.isfinite(o) and o > 0) for o in order_list):
        raise ParameterError("orders must be positive", key="orders", value=orders,
                             expected="order > 0 [1/rev]")
    systems = {g: build_system(vehicle, None if is_network else g, model, boundary, node, grid,
                               operating_torque, operating_rpm) for g in gears}
    full = _speeds(list(systems.values()), order_list, grid, exc, refine)
    fields = output_fields(systems, order_list, full, exc)
    ptp = None
    if superpose:  # one call for every gear: the kernel's fixed cost once
        ptp = peak_to_peak_parts(fields["spring_torque_re"], fields["spring_torque_im"],
                                 order_list).transpose(0, 2, 1)  # (gear, rpm, spring)
    ds = build_dataset(systems, fields, ptp, order_list, full, grid, exc, model, boundary)
    return ForcedResponse(ds, systems=systems, excitation=exc, orders=order_list)


def order_cut(vehicle: Vehicle | Network, gear: int | None, order: float, spring: str, *,
              excitation: str | float | Excitation = "100 N*m",
              damping: str | DampingModel | None = None, rpm: Any = None,
              node: str | None = None, refine: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """One order cut: the torque amplitude of one spring at one engine order over engine speed,
    simplified chain (the boundary ``"chain"`` of :func:`forced_response`).

    The numbers are those of ``forced_response(vehicle, gear, orders=[order], ...)``:
    ``amplitude(spring)`` over ``rpm`` (the grid with the peaks refined), computed the same
    way, without assembling the result's Dataset of every output, spring and phase (that is
    most of the time of a single cut: the live explorer draws one on every slider move).

    Parameters
    ----------
    vehicle
        A vehicle, or a network (``gear`` is then ignored).
    gear
        The gear (1-based).
    order
        Engine order [1/rev], positive.
    spring
        The spring whose torque is cut.
    excitation, damping, rpm, node, refine
        As for :func:`forced_response`.

    Returns
    -------
    tuple of numpy.ndarray
        Engine speeds [rpm] and the torque amplitude [N*m] there (stiffness and damper part).
    """
    from drivetrain.network import Network
    from drivetrain.response._polar_kernels import polar

    model = parse_damping(damping)
    exc = parse_excitation(excitation)
    grid = _grid(rpm)
    engaged: int | None = None
    if not isinstance(vehicle, Network):
        if gear is None:
            raise ParameterError("give the gear of the order cut", key="gear")
        engaged = int(gear)
        vehicle.check_gear(engaged)
    k = float(order)
    if not (math.isfinite(k) and k > 0):
        raise ParameterError("orders must be positive", key="orders", value=order,
                             expected="order > 0 [1/rev]")
    system = build_system(vehicle, engaged, model, "chain", node, grid)
    springs = list(system.network.spring_names)
    if spring not in springs:
        raise ParameterError("unknown spring", key="spring", value=spring,
                             expected="one of " + ", ".join(springs))
    speeds = _speeds([system], [k], grid, exc, refine)
    out = evaluate(system, [k], speeds, exc)
    i = springs.index(spring)
    amplitude, _ = polar(out["stiffness_torque"][0, :, i] + out["damper_torque"][0, :, i])
    return speeds, amplitude
