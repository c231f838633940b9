"""Damping models of the forced response and their parameter derivatives.

Three models, combinable (the damping matrices add):

* ``elements`` - the dampers of the vehicle file, :math:`D_e = \\sum_k d_k g_k g_k^T`
  (:meth:`drivetrain.network.Network.damping_matrix`);
* modal damping on the undamped modes of the analysed network,

  .. math::  D_m = M V \\operatorname{diag}(2 \\zeta_i \\omega_i) V^T M , \\qquad V^T M V = I ,

  with one ``zeta`` for every mode or one per mode label (``shuffle=0.1, DMF=0.08,
  rest=0.02``; labels match exactly, see :meth:`DampingModel.mode_zetas`); because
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
        Modal damping ratio of every mode not named in :attr:`zeta_by_label` (``zeta=Z`` or
        ``rest=Z``; ``None``: none, then every mode must be named).
    zeta_by_label
        ``(label, zeta)`` pairs, matched exactly (see :meth:`mode_zetas`).
    rayleigh
        ``(alpha [1/s], beta [s])`` of ``alpha M + beta C``, or ``None``.
    """

    elements: bool = True
    zeta: float | None = None
    zeta_by_label: tuple[tuple[str, float], ...] = ()
    rayleigh: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        check_model(self)

    @property
    def modal(self) -> bool:
        return self.zeta is not None or bool(self.zeta_by_label)

    def describe(self) -> str:
        parts = []
        if self.elements:
            parts.append("elements")
        parts.extend(f"{label}={z:g}" for label, z in self.zeta_by_label)
        if self.zeta is not None:
            parts.append(f"{'rest' if self.zeta_by_label else 'zeta'}={self.zeta:g}")
        if self.rayleigh is not None:
            parts.append(f"rayleigh={self.rayleigh[0]:g},{self.rayleigh[1]:g}")
        return ", ".join(parts) or "none"

    def mode_zetas(self, labels: list[str]) -> np.ndarray:
        """Damping ratio of every mode, from its number or its label.

        A key names a mode when, case-insensitively, it is (by precedence, the most specific
        wins) 1. the mode number (``"2"``); 2. the whole label
        (``"sideshafts + DMF / shuffle"``); 3. the phenomenon after ``" / "`` (``"shuffle"``);
        4. the leading group of the ``" + "`` list before it, the group holding the largest
        share of the strain energy (``"DMF"`` names ``"DMF + sideshafts"``, not
        ``"sideshafts + DMF / shuffle"``). Substrings never match. A mode that no key names
        gets :attr:`zeta` (``rest=Z``); without it the modes left unnamed are an error (a
        rigid-body mode needs no ratio: modal damping ``2 zeta omega`` is zero there).
        """
        zetas = np.full(len(labels), np.nan if self.zeta is None else float(self.zeta))
        rank = np.full(len(labels), 99)
        for key, value in self.zeta_by_label:
            if key.isdigit():
                index = int(key) - 1
                if not 0 <= index < len(labels):
                    raise ParameterError(f"mode {key} does not exist (modes 1..{len(labels)})",
                                         key="damping", value=key)
                hits = [(index, 0)]
            else:
                hits = [(i, r) for i, lab in enumerate(labels)
                        if (r := _label_rank(key, lab)) is not None]
            if not hits:
                raise ParameterError(f"no mode is labelled {key!r} (labels: "
                                     f"{'; '.join(labels)})", key="damping", value=key)
            for i, r in hits:
                if r < rank[i]:
                    rank[i] = r
                    zetas[i] = value
        rigid = np.array([lab == "rigid body" for lab in labels], dtype=bool)
        zetas[rigid & np.isnan(zetas)] = 0.0  # no modal damping acts on a rigid-body mode
        unnamed = [f"{i + 1} {lab!r}" for i, lab in enumerate(labels) if np.isnan(zetas[i])]
        if unnamed:
            raise ParameterError(f"modes not named would be undamped: {', '.join(unnamed)}; "
                                 "give their ratio with rest=Z", key="damping",
                                 value=self.describe())
        return zetas


def _label_rank(key: str, label: str) -> int | None:
    """Precedence of ``key`` naming ``label`` (1 whole label, 2 phenomenon, 3 leading group),
    ``None`` if it does not name it (see :meth:`DampingModel.mode_zetas`)."""
    key = key.strip().lower()
    label = label.strip().lower()
    if key == label:
        return 1
    groups, _, phenomenon = label.partition(" / ")
    if phenomenon and key == phenomenon.strip():
        return 2
    if key == groups.split(" + ")[0].strip():
        return 3
    return None


def check_model(model: DampingModel) -> None:
    """Refuse a damping model under which some mode would be undamped for certain, or whose
    ratios are out of range (an undamped system has no finite amplitude at resonance)."""
    text = model.describe()
    values = ([model.zeta] if model.zeta is not None else []) + [
        z for _, z in model.zeta_by_label]
    for z in values:
        if not (math.isfinite(z) and 0.0 < z < 1.0):
            raise ParameterError("a modal damping ratio must lie in (0, 1): zero leaves that "
                                 "mode undamped (unbounded amplitude at resonance)",
                                 key="damping", value=text, expected="0 < zeta < 1")
    keys = [k.strip().lower() for k, _ in model.zeta_by_label]
    dup = sorted({k for k in keys if keys.count(k) > 1})
    if dup:
        raise ParameterError(f"{dup[0]!r} is given twice", key="damping", value=text)
    if model.rayleigh is not None:
        alpha, beta = model.rayleigh
        if not (math.isfinite(alpha) and math.isfinite(beta) and alpha >= 0.0 and beta >= 0.0):
            raise ParameterError("Rayleigh coefficients must be finite and >= 0",
                                 key="damping", value=text,
                                 expected="alpha [1/s] >= 0, beta [s] >= 0")
        if alpha == 0.0 and beta == 0.0 and not (model.elements or model.modal):
            raise ParameterError("rayleigh=0,0 is no damping: an undamped system has no "
                                 "finite amplitude at resonance", key="damping", value=text)
    if not (model.elements or model.modal or model.rayleigh is not None):
        raise ParameterError("no damping named: an undamped system has no finite amplitude "
                             "at resonance", key="damping", value=text,
                             expected="'elements', 'zeta=Z', 'LABEL=Z, rest=Z' or "
                                      "'rayleigh=ALPHA,BETA'")


_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def parse_damping(text: str | DampingModel | None) -> DampingModel:
    """Read a damping specification such as ``"elements, zeta=0.05"``.

    Items, comma-separated, each at most once: ``elements``; ``zeta=Z`` (every mode);
    ``LABEL=Z`` (the modes named ``LABEL``, or mode number ``LABEL``; matched exactly, see
    :meth:`DampingModel.mode_zetas`) with ``rest=Z`` for the modes not named;
    ``rayleigh=ALPHA,BETA``. ``None`` means ``elements``. The text names exactly the damping
    that acts: ``"zeta=0.05"`` alone is pure modal damping. Refused (:class:`ParameterError`):
    no damping at all (an empty text, ``none``), a zero or out-of-range ratio, a key given twice.

    Parameters
    ----------
    text
        The specification, a :class:`DampingModel` (returned as it is) or ``None``.

    Examples
    --------
    >>> parse_damping("shuffle=0.1, DMF=0.08, rest=0.02").zeta_by_label
    (('shuffle', 0.1), ('DMF', 0.08))
    >>> parse_damping("rayleigh=0.5,1e-4").rayleigh
    (0.5, 0.0001)
    """
    if isinstance(text, DampingModel):
        return text
    if text is None:
        return DampingModel(elements=True)
    source = str(text)
    shown = source.strip()

    def bad(reason: str, expected: str | None = None) -> ParameterError:
        return ParameterError(reason, key="damping", value=shown, expected=expected)

    # "rayleigh=a,b" holds a comma: protect it before splitting
    rayleigh = None
    matches = list(re.finditer(rf"rayleigh\s*=\s*({_NUMBER})\s*,\s*({_NUMBER})", source,
                               re.IGNORECASE))
    if len(matches) > 1:
        raise bad("'rayleigh' is given twice")
    if matches:
        match = matches[0]
        rayleigh = (float(match.group(1)), float(match.group(2)))
        source = source[:match.start()] + source[match.end():]
    elements = False
    zeta: float | None = None
    zeta_key = ""
    by_label: list[tuple[str, float]] = []
    seen: set[str] = {"rayleigh"} if rayleigh is not None else set()
    for raw in source.split(","):
        item = raw.strip()
        if not item:
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        name = key.lower()
        if name in seen or (name in ("zeta", "rest") and zeta_key):
            raise bad(f"{key!r} is given twice" if name in seen else
                      f"{zeta_key!r} and {key!r} both give the ratio of every "
                      "mode not named")
        if not sep and name == "elements":
            elements = True
            seen.add(name)
            continue
        if not sep and name in ("none", "undamped"):
            raise bad("an undamped system has no finite amplitude at resonance")
        if not sep or not key:
            raise bad("expected 'elements', 'zeta=Z', 'LABEL=Z' with 'rest=Z', or "
                      "'rayleigh=ALPHA,BETA'")
        if name == "rayleigh":
            raise bad("rayleigh needs two numbers: rayleigh=ALPHA,BETA "
                      "(alpha [1/s], beta [s])")
        try:
            z = float(value)
        except ValueError:
            raise bad(f"the damping ratio of {key!r} must be a number",
                      "0 < zeta < 1") from None
        if not (math.isfinite(z) and 0.0 < z < 1.0):
            why = ("zero leaves the modes undamped (unbounded amplitude at resonance)"
                   if z == 0.0 else "out of range")
            raise bad(f"the damping ratio of {key!r} must lie in (0, 1): {why}",
                      "0 < zeta < 1")
        seen.add(name)
        if name in ("zeta", "rest"):
            zeta, zeta_key = z, key
        else:
            by_label.append((key, z))
    if not (elements or zeta is not None or by_label or rayleigh is not None):
        raise bad("no damping named: an undamped system has no finite amplitude at "
                  "resonance", "'elements', 'zeta=Z', 'LABEL=Z, rest=Z' or "
                  "'rayleigh=ALPHA,BETA'")
    if rayleigh is not None and not (all(math.isfinite(v) and v >= 0.0 for v in rayleigh)):
        raise bad("Rayleigh coefficients must be finite and >= 0",
                  "alpha [1/s] >= 0, beta [s] >= 0")
    try:
        return DampingModel(elements=elements, zeta=zeta, zeta_by_label=tuple(by_label),
                            rayleigh=rayleigh)
    except ParameterError as exc:
        raise bad(exc.reason, exc.expected) from None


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
