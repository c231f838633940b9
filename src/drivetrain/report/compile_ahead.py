"""First run of a study: compile the engine kernel in a second process beside everything else.

On a fresh install every numba kernel compiles on first use (then loads from the cache,
:mod:`drivetrain._numba_cache`), one after the other: the modal kernel (Campbell diagram), the
engine and the drivetrain simulation kernels (verification), the forced-response kernels. The
engine kernel alone takes most of that time. When it has no cache, :class:`CompileAhead` forks
a child process at the start of the study that compiles the engine kernel alone (a short
steady run, :func:`warm_engine`, its result thrown away) and writes it to the cache. The parent
goes on with the sections in their order (compiling the modal kernel); when it reaches the
first section that needs the engine while the child still compiles, it compiles the other
kernels of that and the later sections: the drivetrain simulation by a short tip-in
(:func:`warm_simulation`), the others by running the later sections that need no engine once
on a copy of the context (results discarded); then it waits for the child. Every section then
runs as on a warm start, in order, on the real context: the results are those of a serial run.

Nothing depends on the child: if it fails or is killed, the parent finds no cache and compiles
the kernel itself. Off Linux, on one core, or with ``DRIVETRAIN_RENDER_WORKERS=0``, nothing is
forked (:func:`drivetrain.report.render.workers_available`).
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from drivetrain.progress import missing_kernels
from drivetrain.report.render import _flush, workers_available

__all__ = ["CompileAhead"]

AHEAD = "engine"
"""The kernel group compiled ahead in the child (the longest compile by far)."""


def _run_discarded(sections: Sequence[Any], context: Any) -> None:
    for section in sections:
        try:
            section.run(context)
        except Exception:  # noqa: BLE001, S112 - a compile run only: the real run reports errors
            continue


def warm_engine(context: Any) -> None:
    """Compile the engine kernel: one short steady run of the study's engine (every engine run
    of the study, steady, tip-in or prescribed, is the one specialisation of ``run_engine``)."""
    from drivetrain.report.verification import study_engine

    engine = study_engine(context)
    if engine is not None:
        engine.steady(speed=1000.0 * math.pi / 30.0, pedal=0.5, cycles=1)  # rad/s


def warm_simulation(context: Any) -> None:
    """Compile the drivetrain simulation kernels: a short tip-in of the study's vehicle with
    its linear and with all its non-linear elements, and the clunk of the latter from the
    model's right-hand side (the kernels of every manoeuvre and drivability metric)."""
    from drivetrain.analysis.drivability import clunk_of
    from drivetrain.simulation import TipIn, TipOut, simulate

    simulate(context.vehicle, TipIn(gear=1, vehicle_speed=5.0, torque=100.0, duration=0.05))
    # a tip-out crosses the backlash: the clunk's flow evaluation compiles as well
    nonlinear = simulate(context.vehicle.with_nonlinear_elements(),
                         TipOut(t_tip=0.05, duration=0.3))
    if nonlinear.model is not None and nonlinear.model.lash_springs:
        clunk_of(nonlinear)


WARM_UP: dict[str, Callable[[Any], None]] = {"engine": warm_engine,
                                             "simulation": warm_simulation}
"""Kernel group -> a short run that compiles it (its result discarded)."""


def _warm(groups: Sequence[str], context: Any) -> None:
    for group in groups:
        try:
            WARM_UP[group](context)
        except Exception:  # noqa: BLE001, S112 - a compile run only: the real run reports errors
            continue


def _child(context: Any) -> None:
    try:
        _warm([AHEAD], context)
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: end quietly
        pass


def _copy(context: Any) -> Any:
    return dataclasses.replace(context, modes=dict(context.modes), shared=dict(context.shared))


class CompileAhead:
    """The child process that compiles the :data:`AHEAD` kernel (module docstring)."""

    def __init__(self, process: Any, kernels: list[tuple[str, ...]]) -> None:
        self.process = process
        self.kernels = kernels

    @classmethod
    def start(cls, sections: Sequence[Any], context: Any,
              kernels_of: Callable[[Any, Any], tuple[str, ...]]) -> CompileAhead | None:
        """Fork the child if a section needs the uncompiled :data:`AHEAD` kernel and a second
        process may run; else ``None``."""
        kernels = [kernels_of(s, context) for s in sections]
        ahead = [s for s, k in zip(sections, kernels, strict=True) if AHEAD in k]
        if not ahead or workers_available() < 1 or not missing_kernels([AHEAD]):
            return None
        process = multiprocessing.get_context("fork").Process(
            target=_child, args=(_copy(context),), name="drivetrain-compile", daemon=True)
        _flush()  # the child flushes its copy of unwritten output on exit
        with warnings.catch_warnings():  # python >= 3.12 warns about fork with threads alive
            warnings.simplefilter("ignore", DeprecationWarning)
            process.start()
        return cls(process, kernels)

    def needed_by(self, index: int) -> bool:
        """Whether section ``index`` needs the kernel the child compiles."""
        return AHEAD in self.kernels[index]

    def finish(self, sections: Sequence[Any], index: int, context: Any) -> None:
        """Before section ``index``: while the child compiles, compile the other kernels of
        this and the later sections: those with a short warm-up run (:data:`WARM_UP`, e.g. the
        simulation kernels beside the engine's), then the later sections that do not need
        :data:`AHEAD` (one run on a copy of the context, results discarded); then wait for the
        child."""
        if self.process.is_alive():
            beside = [g for g in dict.fromkeys(g for k in self.kernels[index:] for g in k)
                      if g != AHEAD and g in WARM_UP]
            _warm(missing_kernels(beside) if beside else [], _copy(context))
            later = [s for s, k in zip(sections[index + 1:], self.kernels[index + 1:],
                                       strict=True)
                     if k and AHEAD not in k and missing_kernels(k)]
            if later:
                _run_discarded(later, _copy(context))
        self.process.join()
