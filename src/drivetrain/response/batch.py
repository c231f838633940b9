"""Forced response of many variants at once (the compiled style of
:func:`drivetrain.modal.modal_sweep`): torque amplitudes of chosen springs over orders and
engine speeds for a batch of stiffness / inertia / damper values.

``backend="numba"`` uses :mod:`drivetrain.response._kernels` (modal superposition for pure
modal damping on a diagonal mass matrix, else the banded complex-symmetric solve);
``backend="numpy"`` is the reference: stacked :func:`numpy.linalg.solve`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.response.damping import parse_damping
from drivetrain.response.excitation import parse_excitation
from drivetrain.response.harmonic import rpm_to_omega

if TYPE_CHECKING:
    from drivetrain.network import Network

__all__ = ["batch_response", "bandwidth"]


def bandwidth(*matrices: np.ndarray) -> int:
    """Lower bandwidth of the union sparsity pattern of square matrices (``(..., n, n)``)."""
    pattern = np.zeros(matrices[0].shape[-2:], dtype=bool)
    for mat in matrices:
        pattern |= np.any(np.abs(np.asarray(mat)) > 0, axis=tuple(range(np.ndim(mat) - 2)))
    i, j = np.nonzero(pattern)
    return int(np.max(np.abs(i - j), initial=0))


def _values(base: np.ndarray, given: Any, n_var: int, key: str) -> np.ndarray:
    if given is None:
        return np.ascontiguousarray(np.broadcast_to(base, (n_var, base.size)))
    arr = np.asarray(given, dtype=float)
    if arr.shape != (n_var, base.size):
        raise ParameterError(f"must have shape ({n_var}, {base.size})", key=key,
                             value=arr.shape)
    return np.ascontiguousarray(arr)


def batch_response(system: Any, gear: int | None = None, *,
                   stiffness: np.ndarray | None = None, inertia: np.ndarray | None = None,
                   element_damping: np.ndarray | None = None,
                   orders: Sequence[float] = (1.5,), rpm: Any = None,
                   excitation: Any = "100 N*m", damping: Any = None,
                   springs: Sequence[str] | None = None, node: str | None = None,
                   backend: str = "numba") -> np.ndarray:
    """Torque amplitudes [N*m] of ``V`` variants, shape ``(V, n_orders, n_rpm, n_springs)``.

    Parameters
    ----------
    system
        A vehicle (with ``gear``) or a network: the topology and the default values (the
        simplified chain, see :func:`~drivetrain.response.system.chain_system`).
    stiffness, inertia, element_damping
        Variant values, shapes ``(V, n_springs)``, ``(V, n_inertias)``, ``(V, n_springs)``;
        default the network's own for every variant.
    springs
        Springs whose torque is returned (default all).
    damping
        As in :func:`~drivetrain.response.forced_response`. Modal damping is re-derived for
        every variant from its own undamped modes, with the ratio of each mode (by ascending
        frequency) as in the base chain.
    """
    from drivetrain.modal.solve import eigh_generalized
    from drivetrain.response.api import _grid
    from drivetrain.response.system import chain_system

    base = chain_system(system, gear, damping, node)
    net: Network = base.network
    model = parse_damping(damping)
    sizes = {np.shape(a)[0] for a in (stiffness, inertia, element_damping) if a is not None}
    if len(sizes) > 1:
        raise ParameterError(f"variant batches differ in length: {sorted(sizes)}",
                             key="stiffness")
    n_var = sizes.pop() if sizes else 1
    c = _values(net.stiffness, stiffness, n_var, "stiffness")
    j = _values(net.inertia, inertia, n_var, "inertia")
    d_el = _values(base.spring_damping, element_damping, n_var, "element_damping")
    if not model.elements:
        d_el = np.zeros_like(d_el)
    names = list(net.spring_names) if springs is None else list(springs)
    for s in names:
        if s not in net.spring_names:
            raise ParameterError(f"no such spring; springs: {', '.join(net.spring_names)}",
                                 key="springs", value=s)
    idx = [net.spring_names.index(s) for s in names]
    twist = np.ascontiguousarray(net.twist_map[idx])
    grid = _grid(rpm)
    order_list = [float(o) for o in orders]
    omega = np.ascontiguousarray(rpm_to_omega(order_list, grid).ravel())
    torque = np.ascontiguousarray(parse_excitation(excitation).phasors(order_list, grid).ravel())
    zetas = np.ascontiguousarray(np.broadcast_to(base.zetas, (n_var, net.n_dofs)))
    shape = (n_var, len(order_list), grid.size, len(idx))
    pure_modal = model.modal and not model.elements and model.rayleigh is None
    if backend == "numba" and pure_modal and net.has_diagonal_mass:
        from drivetrain.modal._kernels import allocate_outputs, modal_batch_diagonal
        from drivetrain.response._kernels import harmonic_batch_modal

        outputs = allocate_outputs(n_var, c.shape[1], j.shape[1], net.n_dofs, False)
        modal_batch_diagonal(net.twist_map, net.inertia_map**2, c, j, net.rigid_body_modes,
                             *outputs)
        omega2, shapes, _, _, ok = outputs
        if not np.all(ok):
            raise ArithmeticError("an eigen-solution did not converge")
        amp = harmonic_batch_modal(omega2, shapes, zetas, base.force, twist,
                                   np.ascontiguousarray(c[:, idx]), omega, torque,
                                   np.empty((n_var, omega.size, len(idx))))
        return amp.reshape(shape)
    mass = net.mass_matrix(j)
    stiff = net.stiffness_matrix(c)
    damp = net.damping_matrix(d_el)
    if model.modal:
        omega2, shapes = eigh_generalized(stiff, mass, net.rigid_body_modes)
        mv = mass @ shapes
        h = 2.0 * zetas * np.sqrt(np.maximum(omega2, 0.0))
        damp = damp + np.einsum("vim,vm,vjm->vij", mv, h, mv)
    # the damper across each spring in its torque: d_k + beta c_k (system.spring_dampers)
    d_out = d_el + (model.rayleigh[1] * c if model.rayleigh is not None else 0.0)
    if model.rayleigh is not None:
        damp = damp + model.rayleigh[0] * mass + model.rayleigh[1] * stiff
    if backend == "numba":
        from drivetrain.response._kernels import harmonic_batch

        amp = harmonic_batch(np.ascontiguousarray(mass), np.ascontiguousarray(stiff),
                             np.ascontiguousarray(damp), base.force, twist,
                             np.ascontiguousarray(c[:, idx]), np.ascontiguousarray(d_out[:, idx]),
                             omega, torque, bandwidth(mass, stiff, damp),
                             np.empty((n_var, omega.size, len(idx))))
        return amp.reshape(shape)
    if backend != "numpy":
        raise ParameterError("unknown backend", key="backend", value=backend,
                             expected="'numba' or 'numpy'")
    return _reference(mass, stiff, damp, base.force, twist, c[:, idx], d_out[:, idx], omega,
                      torque).reshape(shape)


def _reference(mass: np.ndarray, stiff: np.ndarray, damp: np.ndarray, force: np.ndarray,
               twist: np.ndarray, c: np.ndarray, d: np.ndarray, omega: np.ndarray,
               torque: np.ndarray) -> np.ndarray:
    """Plain numpy: one stacked :func:`numpy.linalg.solve` over the speeds per variant."""
    out = np.empty((mass.shape[0], omega.size, twist.shape[0]))
    w = omega[:, None, None]
    rhs = (torque[:, None] * force)[..., None]
    for v in range(mass.shape[0]):
        z = stiff[v] - w**2 * mass[v] + 1j * w * damp[v]
        q = np.linalg.solve(z, rhs)[..., 0]
        out[v] = np.abs((c[v] + 1j * omega[:, None] * d[v]) * (q @ twist.T))
    return out
