"""Damping models of the forced response and their parameter derivatives.

Three models, combinable (the damping matrices add):

* ``elements`` - the dampers of the vehicle file, :math:`D_e = \\sum_k d_k g_k g_k^T`
  (:meth:`drivetrain.network.Network.damping_matrix`);
* modal damping on the undamped modes of the analysed network,

  .. math::  D_m = M V \\operatorname{diag}(2 \\zeta_i \\omega_i) V^T M , \\qquad V^T M V = I ,

  with one ``zeta`` for every mode or one per mode label (``shuffle=0.1, DMF=0.08``); because
  ``V V^T = M^{-1}`` the mode ``i`` of the undamped chain then has exactly the damping ratio
  ``zeta_i`` (Caughey's classical damping);
* Rayleigh damping :math:`D_r = \\alpha M + \\beta C`.

Modal damping depends on every stiffness and inertia through the eigen-solution. Writing
:math:`S = M^{1/2}` (symmetric square root) and :math:`A = S^{-1} C S^{-1} = U \\Lambda U^T`,

.. math::  D_m = S\\, U \\operatorname{diag}(h_i)\\, U^T S, \\qquad
           h_i = 2 \\zeta_i \\sqrt{\\lambda_i},

and its derivative at fixed ``zeta_i`` of each (tracked) mode follows from the Daleckii-Krein
formula :math:`d(U h U^T) = U (F \\circ U^T dA\\, U) U^T` with
:math:`F_{ij} = (h_i - h_j)/(\\lambda_i - \\lambda_j)`,
:math:`F_{ii} = \\zeta_i / \\sqrt{\\lambda_i}`
(first-order eigenvalue and eigenvector derivatives, Nelson 1976; distinct eigenvalues assumed).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from drivetrain.errors import ParameterError
from drivetrain.stored import stored_type

__all__ = ["DampingModel", "modal_damping_derivative", "modal_damping_matrix", "parse_damping"]


@stored_type
@dataclass(frozen=True)
class DampingModel:
    """Which damping acts in the forced response (the matrices of all parts add).

    Attributes
    ----------
    elements
        Include the dampers of the vehicle file.
    zeta
        Modal damping ratio of every mode not named in :attr:`zeta_by_label` (``None``: none).
    zeta_by_label
        ``(label, zeta)`` pairs: a mode whose label contains ``label`` (case-insensitive), or
        mode number ``label`` (``"2"``), gets that damping ratio.
    rayleigh
        ``(alpha [1/s], beta [s])`` of ``alpha M + beta C``, or ``None``.
    """

    elements: bool = True
    zeta: float | None = None
    zeta_by_label: tuple[tuple[str, float], ...] = ()
    rayleigh: tuple[float, float] | None = None

    @property
    def modal(self) -> bool:
        return self.zeta is not None or bool(self.zeta_by_label)

    def describe(self) -> str:
        parts = []
        if self.elements:
            parts.append("elements")
        if self.zeta is not None:
            parts.append(f"zeta={self.zeta:g}")
        parts.extend(f"{label}={z:g}" for label, z in self.zeta_by_label)
        if self.rayleigh is not None:
            parts.append(f"rayleigh={self.rayleigh[0]:g},{self.rayleigh[1]:g}")
        return ", ".join(parts) or "none"

    def mode_zetas(self, labels: list[str]) -> np.ndarray:
        """Damping ratio of every mode, from its label (see :attr:`zeta_by_label`)."""
        zetas = np.full(len(labels), 0.0 if self.zeta is None else float(self.zeta))
        for key, value in self.zeta_by_label:
            if key.isdigit():
                index = int(key) - 1
                if not 0 <= index < len(labels):
                    raise ParameterError(f"mode {key} does not exist (modes 1..{len(labels)})",
                                         key="damping", value=key)
                zetas[index] = value
                continue
            hits = [i for i, lab in enumerate(labels) if key.lower() in lab.lower()]
            if not hits:
                raise ParameterError(f"no mode is labelled like {key!r}; labels: {labels}",
                                     key="damping", value=key)
            zetas[hits] = value
        return zetas


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_damping(text: str | DampingModel | None) -> DampingModel:
    """Read a damping specification such as ``"elements, zeta=0.05"``.

    Items, comma-separated: ``elements``; ``zeta=Z`` (every mode); ``LABEL=Z`` (modes labelled
    like ``LABEL``, or mode number ``LABEL``); ``rayleigh=ALPHA,BETA``. ``None`` means
    ``elements``. The text names exactly the damping that acts: ``"zeta=0.05"`` alone is pure
    modal damping.

    Parameters
    ----------
    text
        The specification, a :class:`DampingModel` (returned as it is) or ``None``.

    Examples
    --------
    >>> parse_damping("shuffle=0.1, DMF=0.08").zeta_by_label
    (('shuffle', 0.1), ('DMF', 0.08))
    >>> parse_damping("rayleigh=0.5,1e-4").rayleigh
    (0.5, 0.0001)
    """
    if isinstance(text, DampingModel):
        return text
    if text is None:
        return DampingModel(elements=True)
    source = str(text)
    # "rayleigh=a,b" holds a comma: protect it before splitting
    rayleigh = None
    match = re.search(rf"rayleigh\s*=\s*({_NUMBER})\s*,\s*({_NUMBER})", source, re.IGNORECASE)
    if match:
        rayleigh = (float(match.group(1)), float(match.group(2)))
        source = source[:match.start()] + source[match.end():]
    elements = False
    zeta: float | None = None
    by_label: list[tuple[str, float]] = []
    for raw in source.split(","):
        item = raw.strip()
        if not item:
            continue
        if item.lower() == "elements":
            elements = True
            continue
        if item.lower() in ("none", "undamped"):
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ParameterError("expected 'elements', 'zeta=Z', 'LABEL=Z' or "
                                 "'rayleigh=ALPHA,BETA'", key="damping", value=item)
        if key.lower() == "rayleigh":
            raise ParameterError("rayleigh needs two numbers: rayleigh=ALPHA,BETA "
                                 "(alpha [1/s], beta [s])", key="damping", value=item)
        try:
            z = float(value)
        except ValueError:
            raise ParameterError("the damping ratio must be a number", key="damping",
                                 value=item, expected="a number in [0, 1)") from None
        if not (math.isfinite(z) and 0.0 <= z < 1.0):
            raise ParameterError("the damping ratio must lie in [0, 1)", key="damping",
                                 value=item, expected="0 <= zeta < 1")
        if key.lower() == "zeta":
            zeta = z
        else:
            by_label.append((key, z))
    if rayleigh is not None and not (all(math.isfinite(v) and v >= 0.0 for v in rayleigh)):
        raise ParameterError("Rayleigh coefficients must be finite and >= 0", key="damping",
                             value=rayleigh, expected="alpha [1/s] >= 0, beta [s] >= 0")
    return DampingModel(elements=elements, zeta=zeta, zeta_by_label=tuple(by_label),
                        rayleigh=rayleigh)


def _sqrtm_spd(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Symmetric square root of an SPD matrix, with its eigen-decomposition ``(S, mu, W)``."""
    mu, w = np.linalg.eigh(m)
    return (w * np.sqrt(mu)) @ w.T, mu, w


def _spectral(mass: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, ...]:
    s, mu, w = _sqrtm_spd(mass)
    s_inv = (w / np.sqrt(mu)) @ w.T
    a = s_inv @ stiffness @ s_inv
    a = 0.5 * (a + a.T)
    lam, u = np.linalg.eigh(a)
    scale = max(float(np.max(np.abs(lam))), 1e-300)
    lam = np.where(np.abs(lam) < 1e-11 * scale, 0.0, lam)
    return s, s_inv, mu, w, a, lam, u


def modal_damping_matrix(mass: np.ndarray, stiffness: np.ndarray,
                         zetas: np.ndarray) -> np.ndarray:
    """``D = M V diag(2 zeta_i omega_i) V^T M`` with mass-normalised undamped modes ``V``.

    Parameters
    ----------
    mass, stiffness
        ``M`` (SPD) and ``C`` (PSD), shape ``(n, n)``.
    zetas
        Damping ratio of every mode, ascending frequency, shape ``(n,)``.
    """
    s, _, _, _, _, lam, u = _spectral(mass, stiffness)
    h = 2.0 * np.asarray(zetas, dtype=float) * np.sqrt(np.maximum(lam, 0.0))
    d = s @ (u * h) @ u.T @ s
    return 0.5 * (d + d.T)


def modal_damping_derivative(mass: np.ndarray, stiffness: np.ndarray, zetas: np.ndarray,
                             dmass: np.ndarray, dstiffness: np.ndarray) -> np.ndarray:
    """Directional derivative of :func:`modal_damping_matrix` at fixed ``zeta_i`` per mode.

    Parameters
    ----------
    mass, stiffness
        ``M`` and ``C`` of the chain, shape ``(n, n)``.
    zetas
        Modal damping ratio of every mode [1], held fixed.
    dmass, dstiffness
        ``dM/dp`` and ``dC/dp``, shape ``(P, n, n)`` for ``P`` parameters.

    Returns
    -------
    numpy.ndarray
        ``dD/dp``, shape ``(P, n, n)``.
    """
    s, s_inv, mu, w, a, lam, u = _spectral(mass, stiffness)
    zetas = np.asarray(zetas, dtype=float)
    root = np.sqrt(np.maximum(lam, 0.0))
    h = 2.0 * zetas * root
    g = (u * h) @ u.T
    dl = lam[:, None] - lam[None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        f = (h[:, None] - h[None, :]) / dl
        diag = np.where(lam > 0.0, zetas / np.where(root > 0, root, 1.0), 0.0)
    f[np.arange(lam.size), np.arange(lam.size)] = diag
    f = np.where(np.isfinite(f), f, 0.0)
    # d sqrt(M): Daleckii-Krein on M = W diag(mu) W^T, F_ij = 1/(sqrt mu_i + sqrt mu_j)
    fs = 1.0 / (np.sqrt(mu)[:, None] + np.sqrt(mu)[None, :])
    dmass = np.asarray(dmass, dtype=float)
    dstiffness = np.asarray(dstiffness, dtype=float)
    ds = w @ (fs * (w.T @ dmass @ w)) @ w.T
    ds_inv = -s_inv @ ds @ s_inv
    da = ds_inv @ stiffness @ s_inv + s_inv @ dstiffness @ s_inv + s_inv @ stiffness @ ds_inv
    dg = u @ (f * (u.T @ da @ u)) @ u.T
    dd = ds @ g @ s + s @ dg @ s + s @ g @ ds
    return 0.5 * (dd + np.swapaxes(dd, -1, -2))
