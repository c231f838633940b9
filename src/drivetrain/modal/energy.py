"""Eigenfrequency sensitivity coefficients, paper eq. (20) and (21) (Dresig & Holzweißig 2010).

For a spring ``k`` with stiffness ``c_k`` and twist map ``g_k`` the stiffness matrix is
``C = sum_k c_k g_k g_k^T``; the paper's ``C_k0`` (the stiffness matrix with only element ``k``
kept) is ``c_k g_k g_k^T``. Likewise ``M_l0 = j_l h_l h_l^T`` for an inertia ``l``. Hence

.. math::

    \\varphi_{ki} = \\frac{v_i^T C_{k0} v_i}{v_i^T C v_i}
                 = \\frac{c_k (g_k^T v_i)^2}{\\omega_i^2 \\, v_i^T M v_i},
    \\qquad
    \\kappa_{li} = \\frac{v_i^T M_{l0} v_i}{v_i^T M v_i} = \\frac{j_l (h_l^T v_i)^2}{v_i^T M v_i}.

``phi_ki`` is the share of spring ``k`` in the strain energy of mode ``i`` and ``kappa_li`` the
share of inertia ``l`` in its kinetic energy; each sums to 1 over the elements. They are also the
exact logarithmic derivatives of the eigenvalue (Rayleigh quotient stationarity):
``d ln(w_i^2) / d ln(c_k) = phi_ki`` and ``d ln(w_i^2) / d ln(j_l) = -kappa_li``, which is why the
first-order estimate eq. (19) is exact in the limit of small variations.

For a rigid-body mode (``w_i = 0``) there is no strain energy; its ``phi`` are defined as 0.
"""

from __future__ import annotations

import numpy as np

__all__ = ["energy_fractions"]


def energy_fractions(
    twist_map: np.ndarray,
    inertia_map: np.ndarray,
    stiffness: np.ndarray,
    inertia: np.ndarray,
    omega2: np.ndarray,
    shapes: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Sensitivity coefficients ``phi`` (eq. (20)) and ``kappa`` (eq. (21)) of every mode.

    Parameters
    ----------
    twist_map
        ``G``, shape ``(n_springs, n)``.
    inertia_map
        ``H``, shape ``(n_inertias, n)``.
    stiffness, inertia
        ``c`` shape ``(..., n_springs)`` and ``j`` shape ``(..., n_inertias)``.
    omega2
        Eigenvalues, shape ``(..., n)``.
    shapes
        Eigenvectors (columns), shape ``(..., n, n)``, any normalisation.

    Returns
    -------
    phi : numpy.ndarray
        Shape ``(..., n_springs, n)``; ``phi[..., k, i]`` of spring ``k`` in mode ``i``.
    kappa : numpy.ndarray
        Shape ``(..., n_inertias, n)``.
    """
    twist = twist_map @ shapes  # (..., n_springs, n): g_k^T v_i
    motion = inertia_map @ shapes  # (..., n_inertias, n): h_l^T v_i
    strain = np.asarray(stiffness)[..., :, None] * twist**2  # 2 x strain energy
    kinetic = np.asarray(inertia)[..., :, None] * motion**2  # 2 x kinetic energy / w^2
    modal_mass = np.sum(kinetic, axis=-2, keepdims=True)
    kappa = kinetic / modal_mass
    modal_stiffness = np.sum(strain, axis=-2, keepdims=True)
    elastic = np.asarray(omega2)[..., None, :] > 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(elastic, strain / np.where(elastic, modal_stiffness, 1.0), 0.0)
    return phi, kappa
