"""The engine system: parameters, layout and the simulation of manoeuvres.

>>> from drivetrain.engine import three_cylinder
>>> engine = three_cylinder()
>>> engine
<Engine 'three-cylinder': 3 cylinders, 1.49 l, 1 exhaust path(s), 32 pipe cells>
>>> result = engine.tip_in(speed="2000 rpm", pedal_from=0.25, t_tip=0.2, duration=0.6)
>>> t, torque = result.torque_series()
>>> bool(torque[t > 0.45].mean() > 1.5 * torque[t < 0.2].mean())   # the first, steep rise
True
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivetrain.engine import _kernels as K
from drivetrain.engine import manoeuvres as M
from drivetrain.engine.assembly import (
    EngineLayout,
    EngineState,
    build_layout,
    initial_state,
    kernel_inputs,
)
from drivetrain.engine.parameters import EngineParameters, load_parameters
from drivetrain.engine.parameters import derive_three_cylinder as _derive_parameters
from drivetrain.engine.result import EngineResult, build_dataset
from drivetrain.errors import SimulationError
from drivetrain.stored import stored_type

STATUS_TEXT = {K.ST_PIPE: "pipe cell", K.ST_VOLUME: "volume", K.ST_CYLINDER: "cylinder",
               K.ST_TURBO: "turbocharger"}


@dataclass
class RawRun:
    """Raw kernel output of one run (before it becomes an :class:`EngineResult`)."""

    out: np.ndarray
    out_cyl: np.ndarray
    out_path: np.ndarray
    cycles: np.ndarray
    cycle_count: np.ndarray
    acc: np.ndarray
    steps: int
    wall_time: float
    state: EngineState


@stored_type(args=lambda engine: {"parameters": engine.parameters})
# a result file rebuilds the engine from its parameters (a non-default cell_length is not kept)
class Engine:
    """A thermodynamic engine model (paper §2.1) built from :class:`EngineParameters`.

    The crankshaft speed is an input of every manoeuvre; the result holds the crankshaft torque
    on the flywheel (gas + oscillating-mass inertia - friction), manifold and cylinder states,
    mass flows and the turbocharger.

    Parameters
    ----------
    parameters
        The engine data (:func:`load_parameters`).
    cell_length
        Finite-volume cell length of the manifold pipes [m]; default ``numerics.cell_length`` of
        the parameters.
    """

    def __init__(self, parameters: EngineParameters, *, cell_length: float | None = None):
        self.parameters = parameters
        self.layout: EngineLayout = build_layout(parameters, cell_length=cell_length)

    @property
    def name(self) -> str:
        return self.parameters.name

    @property
    def cylinders(self) -> int:
        return self.parameters.cylinders

    def __repr__(self) -> str:
        p = self.parameters
        return (f"<Engine {p.name!r}: {p.cylinders} cylinders, {p.displacement * 1e3:.2f} l, "
                f"{p.exhaust_paths} exhaust path(s), {self.layout.n_cells} pipe cells>")

    # -- manoeuvres -----------------------------------------------------------------------------
    def tip_in(self, speed_rpm: float | None = None, pedal_from: float = 0.25,
               pedal_to: float = 1.0, t_tip: float = 0.5, duration: float = 3.0, *,
               speed: object = None, **options) -> EngineResult:
        """Tip-in at constant engine speed (see :func:`.manoeuvres.tip_in`): ``speed`` in rad/s
        or with units (``"2000 rpm"``); the positional ``speed_rpm`` is deprecated."""
        speed = M.from_speed_rpm(speed, speed_rpm)
        settle = options.pop("settle_time", None)
        return self.simulate(M.tip_in(None, pedal_from, pedal_to, t_tip, duration,
                                      settle_time=settle, speed=speed), **options)

    def steady(self, speed_rpm: float | None = None, pedal: float = 1.0, cycles: int = 6, *,
               speed: object = None, **options) -> EngineResult:
        """Steady operation at constant speed and pedal (see :func:`.manoeuvres.steady`):
        ``speed`` in rad/s or with units (``"1000 rpm"``); the positional ``speed_rpm`` is
        deprecated."""
        speed = M.from_speed_rpm(speed, speed_rpm)
        settle = options.pop("settle_time", None)
        return self.simulate(M.steady(None, pedal, cycles, settle_time=settle, speed=speed),
                             **options)

    def prescribed(self, times, speed, pedal_times, pedals, duration: float, *,
                   settle_time: float = 0.5, **options) -> EngineResult:
        """Engine speed from a time series (see :func:`.manoeuvres.prescribed`): ``speed`` in
        rad/s, a pint quantity array or quantities with units."""
        return self.simulate(M.prescribed(times, speed, pedal_times, pedals, duration,
                                          settle_time=settle_time), **options)

    def simulate(self, manoeuvre: M.Manoeuvre, *, output_step_deg: float | None = None,
                 cfl: float | None = None) -> EngineResult:
        """Run a manoeuvre and return the recorded result."""
        raw = self.run_raw(manoeuvre, output_step_deg=output_step_deg, cfl=cfl)
        dataset = build_dataset(self, manoeuvre, raw)
        return EngineResult(dataset)

    def run_raw(self, manoeuvre: M.Manoeuvre, *, output_step_deg: float | None = None,
                cfl: float | None = None, max_steps: int = 2**62,
                state: EngineState | None = None) -> RawRun:
        """Run the compiled loop; ``state`` (default: a fresh start state) is advanced in place."""
        lay = self.layout
        num = self.parameters.numerics
        t_start = -manoeuvre.settle_time
        if state is None:
            state = initial_state(lay, pedal=manoeuvre.pedal_at(t_start), t=t_start,
                                  speed=manoeuvre.speed_at(t_start))
        out_step = math.radians(output_step_deg) if output_step_deg else num.output_step
        n_out_max = int(manoeuvre.duration * manoeuvre.max_speed / out_step * 1.05) + 16
        n_cycles_max = int(manoeuvre.duration * manoeuvre.max_speed / (4 * math.pi)) + 4
        st, sp, pt, pp = manoeuvre.arrays()
        kr = kernel_inputs(lay, state, t_end=manoeuvre.duration, t_record=0.0,
                           cfl=cfl or num.cfl, max_crank_step=num.max_crank_step,
                           output_step=out_step, settle_inertia=manoeuvre.settle_inertia,
                           max_steps=max_steps, speed=(st, sp), pedal=(pt, pp),
                           n_out=n_out_max, n_cycles=n_cycles_max)
        start = _time.perf_counter()
        n_out = K.run_engine(*kr.arguments(lay))
        wall = _time.perf_counter() - start
        rec = kr.record
        code = int(rec.status[0])
        if code in STATUS_TEXT:
            raise SimulationError(self._failure_message(code, int(rec.status[1]), rec.fail, state))
        if code == K.ST_OUTPUT:
            raise SimulationError("output buffer full (crank-angle grid larger than expected)")
        return RawRun(out=rec.out[:n_out], out_cyl=rec.out_cyl[:n_out],
                      out_path=rec.out_path[:n_out], cycles=rec.cycles,
                      cycle_count=rec.cycle_count, acc=rec.acc, steps=int(rec.status[2]),
                      wall_time=wall, state=state)

    def _failure_message(self, code: int, index: int, fail: np.ndarray,
                         state: EngineState) -> str:
        t, theta, value = fail
        where = f"at t = {t:.6g} s (crank angle {math.degrees(theta) % 720.0:.1f} deg)"
        if code == K.ST_PIPE:
            starts = self.layout.pipe_int[:, 0]
            p = int(np.searchsorted(starts, index, side="right") - 1)
            cell = index - int(starts[p])
            rho = state.U[index, 0]
            return (f"{self.layout.pipe_names[p]} cell {cell}: non-physical state "
                    f"(density = {rho:.6g} kg/m^3) {where}")
        if code == K.ST_VOLUME:
            return f"{self.layout.volume_names[index]} temperature/mass = {value:.6g} {where}"
        if code == K.ST_CYLINDER:
            return f"cylinder {index + 1} temperature/mass = {value:.6g} {where}"
        return f"{STATUS_TEXT.get(code, 'state')} failed {where}"


# ------------------------------------------------------------------------------------------------
# constructors
# ------------------------------------------------------------------------------------------------


def load_engine(name_or_path: str | Path, **options) -> Engine:
    """An engine from a built-in name or a TOML file.

    Parameters
    ----------
    name_or_path
        A built-in name (``"six-cylinder"``, ``"three-cylinder"``, or one registered under the
        entry-point group ``drivetrain.engines``) or the path of an engine TOML file.
    **options
        Passed to :class:`Engine` (e.g. ``cell_length``).
    """
    return Engine(load_parameters(name_or_path), **options)


def six_cylinder(**options) -> Engine:
    """The built-in 3.0 l turbocharged in-line six."""
    return load_engine("six-cylinder", **options)


def three_cylinder(**options) -> Engine:
    """The three-cylinder derived from the six-cylinder (paper §4.5)."""
    return load_engine("three-cylinder", **options)


def derive_three_cylinder(six: Engine | EngineParameters, **options
                          ) -> Engine | EngineParameters:
    """The three-cylinder derived from a six-cylinder (paper §4.5), for an :class:`Engine` (returns
    an Engine) or for :class:`EngineParameters` (returns parameters); see
    :func:`drivetrain.engine.parameters.derive_three_cylinder` for what is removed and halved.

    Parameters
    ----------
    six
        The six-cylinder engine or its parameters.
    **options
        Passed to :class:`Engine` (e.g. ``cell_length``).
    """
    if isinstance(six, Engine):
        return Engine(_derive_parameters(six.parameters), **options)
    return _derive_parameters(six)


def derive_three_cylinder_engine(six: Engine, **options) -> Engine:
    """:func:`derive_three_cylinder` for an :class:`Engine`.

    Parameters
    ----------
    six
        The six-cylinder engine.
    **options
        Passed to :class:`Engine`.
    """
    return Engine(_derive_parameters(six.parameters), **options)
