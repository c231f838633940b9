"""Sweeps, production scatter and global sensitivity (beyond the paper's local coefficients).

A sweep file names the vehicle, the scattered parameters (distributions, tied groups), the design
(Monte Carlo, Latin hypercube, Sobol, Saltelli, Morris, grid) and the evaluations (modal use
cases through the compiled batch kernel; tip-in, forced-response and steady-periodic
cyclic-irregularity amplitudes per sample). :func:`run`
evaluates it in blocks, in this process, a local process pool or on a Dask cluster, into memory or
a resumable Zarr store; :class:`SweepResult` gives quantiles, shares outside a band, Sobol and
Morris indices and plots.
"""

from drivetrain.sweep.result import SweepResult
from drivetrain.sweep.run import run
from drivetrain.sweep.spec import SweepSpec, load_spec

__all__ = ["SweepResult", "SweepSpec", "load_spec", "run"]
