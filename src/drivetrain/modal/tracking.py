"""Mode tracking across a sweep with the modal assurance criterion (MAC).

Sorting eigenvalues by size mixes modes up where two frequencies cross (uncoupled modes) or veer
(coupled modes exchange their shapes). A mode keeps its identity if, from one step of the sweep to
the next, it is matched to the mode of the most similar shape:

.. math::  \\mathrm{MAC}(a, b) = \\frac{(a^T M b)^2}{(a^T M a)(b^T M b)}

(mass-weighted, so that light and heavy inertias count by their kinetic energy), and the matching
is the assignment that maximises the total MAC (Hungarian algorithm,
:func:`scipy.optimize.linear_sum_assignment`).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["mac_matrix", "track_modes"]


def mac_matrix(a: np.ndarray, b: np.ndarray, mass: np.ndarray | None = None) -> np.ndarray:
    """MAC between the columns of ``a`` (n, p) and ``b`` (n, q), shape ``(p, q)``.

    Parameters
    ----------
    a, b
        Mode shapes as columns, shapes ``(n, p)`` and ``(n, q)``.
    mass
        The inertia matrix ``(n, n)`` or its diagonal ``(n,)``; ``None`` gives the plain MAC.
    """
    if mass is None:
        weighted = b
    elif np.ndim(mass) == 1:
        weighted = np.asarray(mass)[:, None] * b
    else:
        weighted = np.asarray(mass) @ b
    cross = a.T @ weighted
    if mass is None:
        norm_a = np.sum(a * a, axis=0)
    elif np.ndim(mass) == 1:
        norm_a = np.sum(a * (np.asarray(mass)[:, None] * a), axis=0)
    else:
        norm_a = np.sum(a * (np.asarray(mass) @ a), axis=0)
    norm_b = np.sum(b * weighted, axis=0)
    return cross**2 / np.outer(norm_a, norm_b)


def track_modes(
    shapes: np.ndarray, mass: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Order the modes of every step of a sweep so that each keeps its identity.

    Parameters
    ----------
    shapes
        Mode shapes per step, shape ``(n_steps, n, n_modes)`` (columns are modes), each step
        sorted by frequency.
    mass
        Inertia matrices per step, ``(n_steps, n, n)``, or their diagonals ``(n_steps, n)``
        (use :func:`numpy.broadcast_to` for one matrix for all steps); ``None`` gives the plain
        MAC.

    Returns
    -------
    order : numpy.ndarray
        Shape ``(n_steps, n_modes)``: ``order[s, m]`` is the index (in step ``s``'s sorted modes) of
        the mode tracked as mode ``m`` of step 0.
    mac : numpy.ndarray
        Shape ``(n_steps, n_modes)``: the MAC of each tracked mode with its predecessor (1 at step
        0); low values flag a step too coarse to follow the mode.
    """
    shapes = np.asarray(shapes, dtype=float)
    n_steps, _, n_modes = shapes.shape
    order = np.empty((n_steps, n_modes), dtype=int)
    quality = np.ones((n_steps, n_modes))
    order[0] = np.arange(n_modes)
    for s in range(1, n_steps):
        m = None if mass is None else mass[s]
        previous = shapes[s - 1][:, order[s - 1]]
        mac = mac_matrix(previous, shapes[s], m)
        rows, cols = linear_sum_assignment(-mac)
        order[s, rows] = cols
        quality[s, rows] = mac[rows, cols]
    return order, quality
