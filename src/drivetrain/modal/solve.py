"""Batched solution of the undamped generalised eigenproblem ``C v = w^2 M v`` (paper eq. (8)).

This is the readable numpy reference; :mod:`drivetrain.modal._kernels` holds the compiled kernel
that the sweeps use, and the tests compare the two.

With ``M = L L^T`` (Cholesky; ``L = diag(sqrt(j))`` for a diagonal inertia matrix) the problem
becomes the standard symmetric one ``A u = w^2 u`` with ``A = L^-1 C L^-T`` and ``v = L^-T u``, so
that the eigenvectors come out mass-normalised, ``v^T M v = 1``.
"""

from __future__ import annotations

import numpy as np

from drivetrain.errors import PrecisionError

__all__ = ["MAX_CONDITION", "canonical_signs", "check_precision", "eigh_generalized",
           "set_rigid_body_modes"]

MAX_CONDITION = 1e12
"""Largest accepted ratio of the largest to the smallest elastic eigenvalue ``w^2``.

A symmetric eigensolver (LAPACK or the QL kernel) returns every eigenvalue with an absolute error
of about ``eps * max|w^2|``, ``eps = 2.2e-16``; at a ratio of ``1e12`` the lowest ``w^2`` keeps a
relative accuracy of about ``2e-4`` (``1e-4`` in frequency). Beyond it the lowest frequencies are
round-off, and :func:`check_precision` refuses them instead of returning them.
"""


def set_rigid_body_modes(omega2: np.ndarray, rigid_modes: int) -> np.ndarray:
    """Set the ``rigid_modes`` lowest eigenvalues (round-off of the exact zeros) to 0.

    ``rigid_modes`` comes from the topology (:attr:`drivetrain.network.Network.rigid_body_modes`),
    never from the size of an eigenvalue, so an elastic mode is never zeroed.
    """
    omega2 = np.array(omega2, dtype=float)
    if rigid_modes:
        omega2[..., :rigid_modes] = 0.0
    return omega2


def check_precision(omega2: np.ndarray, rigid_modes: int = 0) -> None:
    """Raise :class:`~drivetrain.errors.PrecisionError` unless every elastic eigenvalue is
    resolved in double precision: positive, finite and within :data:`MAX_CONDITION` of the
    largest (per variant for a batch ``(..., n)``)."""
    omega2 = np.asarray(omega2, dtype=float)
    elastic = omega2[..., rigid_modes:]
    if elastic.shape[-1] == 0:
        return
    lowest = elastic[..., 0]
    highest = elastic[..., -1]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = highest / lowest
    bad = ~(np.isfinite(elastic).all(axis=-1) & (lowest > 0.0) & (ratio <= MAX_CONDITION))
    if not np.any(bad):
        return
    index = np.unravel_index(int(np.flatnonzero(bad)[0]), bad.shape) if bad.ndim else ()
    where = f" (variant {index[0] if len(index) == 1 else index})" if bad.ndim else ""
    low, high, r = float(lowest[index]), float(highest[index]), float(ratio[index])
    detail = (f"the largest and smallest elastic eigenvalues w^2 = {high:.3g} and {low:.3g} "
              f"rad^2/s^2 are {r:.2g} apart" if np.isfinite(r) and low > 0.0 else
              f"the eigenvalues are not finite and positive (w^2 from {low:.3g} to {high:.3g} "
              "rad^2/s^2)")
    raise PrecisionError(
        f"the eigenproblem{where} is beyond double precision: {detail} (at most "
        f"{MAX_CONDITION:.0e} is resolved), so the low frequencies would be round-off. "
        "Stiffnesses or inertias many decades apart (e.g. 1e300 or 1e-300) cause this: "
        "check the values.")


def canonical_signs(shapes: np.ndarray) -> np.ndarray:
    """Flip each mode shape (column) so that its largest-magnitude entry is positive.

    Eigenvectors are defined up to sign; fixing it makes results deterministic and comparable
    between solvers. Ties are broken by the first index.
    """
    index = np.argmax(np.abs(shapes), axis=-2)
    pivot = np.take_along_axis(shapes, index[..., None, :], axis=-2)
    return shapes * np.where(pivot < 0.0, -1.0, 1.0)


def eigh_generalized(
    stiffness: np.ndarray, mass: np.ndarray, rigid_modes: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ``w^2`` (ascending) and mass-normalised eigenvectors of ``C v = w^2 M v``.

    Parameters
    ----------
    stiffness
        ``C``, shape ``(..., n, n)``, symmetric positive semi-definite.
    mass
        ``M``, either the diagonal, shape ``(..., n)``, or the full matrix ``(..., n, n)``,
        symmetric positive definite.
    rigid_modes
        Number of rigid-body modes, from the topology
        (:attr:`drivetrain.network.Network.rigid_body_modes`): the lowest ``rigid_modes``
        eigenvalues are set to exactly 0, all others are kept as computed.

    Returns
    -------
    omega2 : numpy.ndarray
        Shape ``(..., n)``, ascending, ``>= 0`` (rigid-body modes exactly 0) [rad^2/s^2].
    shapes : numpy.ndarray
        Shape ``(..., n, n)``; column ``i`` is the mode of ``omega2[..., i]`` with
        ``v^T M v = 1`` and its largest entry positive.

    Raises
    ------
    PrecisionError
        If an elastic eigenvalue is not resolved in double precision (:func:`check_precision`).
    """
    stiffness = np.asarray(stiffness, dtype=float)
    mass = np.asarray(mass, dtype=float)
    if mass.ndim == stiffness.ndim - 1:
        scale = 1.0 / np.sqrt(mass)
        a = stiffness * scale[..., :, None] * scale[..., None, :]
        omega2, u = np.linalg.eigh(a)
        shapes = u * scale[..., :, None]
    else:
        lower = np.linalg.cholesky(mass)
        lower_inv = np.linalg.inv(lower)
        a = lower_inv @ stiffness @ np.swapaxes(lower_inv, -1, -2)
        a = 0.5 * (a + np.swapaxes(a, -1, -2))
        omega2, u = np.linalg.eigh(a)
        shapes = np.swapaxes(lower_inv, -1, -2) @ u
    omega2 = set_rigid_body_modes(omega2, rigid_modes)
    check_precision(omega2, rigid_modes)
    return omega2, canonical_signs(shapes)
