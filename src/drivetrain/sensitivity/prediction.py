"""First-order prediction of new eigenfrequencies, paper eq. (19), beside the exact re-solve.

.. math::

    \\tilde\\omega_i^2 \\approx \\omega_i^2 \\Bigl(1
        + \\sum_k \\varphi_{ki} \\frac{\\Delta c_k}{c_k}
        - \\sum_l \\kappa_{li} \\frac{\\Delta j_l}{j_l}\\Bigr)

The estimate assumes unchanged mode shapes (paper eq. (14)) and small variations; its error grows
quadratically with the size of the variation, which :func:`compare_variation` shows next to the
exact eigenvalues of the modified system.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
import xarray as xr

from drivetrain.modal.analysis import ModalResult, modal_analysis, resolve_system
from drivetrain.modal.tracking import mac_matrix
from drivetrain.network import Network
from drivetrain.results import DatasetResult

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["Prediction", "compare_variation", "predict_frequencies", "relative_changes"]


def predict_frequencies(
    modes: ModalResult,
    stiffness_changes: Mapping[str, float] | None = None,
    inertia_changes: Mapping[str, float] | None = None,
) -> np.ndarray:
    """First-order eigenfrequencies [Hz] after relative changes, paper eq. (19).

    Parameters
    ----------
    modes
        Modal analysis of the original system.
    stiffness_changes
        Spring name -> ``delta c_k / c_k`` (e.g. ``{"c7": 1.0}`` for a doubled ``c7``).
    inertia_changes
        Inertia name -> ``delta j_l / j_l``.

    Returns
    -------
    numpy.ndarray
        Predicted frequencies of all modes, in the original mode order. Where the bracket of
        eq. (19) turns negative the prediction is 0.
    """
    springs = [str(s) for s in modes.dataset["spring"].values]
    inertias = [str(s) for s in modes.dataset["inertia"].values]
    dc = np.zeros(len(springs))
    dj = np.zeros(len(inertias))
    for name, change in (stiffness_changes or {}).items():
        if name not in springs:
            raise KeyError(f"no spring '{name}' in this network; springs: {springs}")
        dc[springs.index(name)] = change
    for name, change in (inertia_changes or {}).items():
        if name not in inertias:
            raise KeyError(f"no inertia '{name}' in this network; inertias: {inertias}")
        dj[inertias.index(name)] = change
    omega2 = modes.dataset["omega2"].values
    bracket = 1.0 + dc @ modes.phi - dj @ modes.kappa
    return np.sqrt(np.clip(omega2 * bracket, 0.0, None)) / (2.0 * math.pi)


def relative_changes(original: Network, modified: Network) -> tuple[dict[str, float],
                                                                    dict[str, float]]:
    """``delta c / c`` and ``delta j / j`` of every element that differs between two networks of
    the same topology. Raises ValueError if the topology or a gear ratio differs (eq. (19) covers
    stiffnesses and inertias only).

    Parameters
    ----------
    original, modified
        Two networks of the same topology and gear ratios.
    """
    if (original.spring_names != modified.spring_names
            or original.inertia_names != modified.inertia_names
            or original.dofs != modified.dofs):
        raise ValueError("the two networks differ in topology; eq. (19) compares variants of one "
                         "network")
    if not np.allclose(original.kinematics, modified.kinematics, rtol=0.0, atol=0.0):
        raise ValueError("a gear ratio differs; eq. (19) covers stiffnesses and inertias only, "
                         "use the exact re-solve")
    dc = {n: float(b / a - 1.0) for n, a, b in zip(original.spring_names, original.stiffness,
                                                    modified.stiffness, strict=True) if a != b}
    dj = {n: float(b / a - 1.0) for n, a, b in zip(original.inertia_names, original.inertia,
                                                    modified.inertia, strict=True) if a != b}
    return dc, dj


class Prediction(DatasetResult):
    """First-order (eq. (19)) and exact eigenfrequencies of a variation, per mode.

    Parameters
    ----------
    dataset
        Variables ``original``, ``predicted``, ``exact`` [Hz], ``error`` = predicted - exact
        [Hz], ``relative_error``, ``mac`` (shape similarity of original and modified mode ``i``)
        and ``label`` over ``mode``; attribute ``changes`` lists the relative variations.
    """

    def summary(self) -> list[str]:
        d = self.dataset
        lines = [f"changes: {d.attrs.get('changes', '')}"]
        for i in range(d.sizes["mode"]):
            lines.append(
                f"mode {i + 1}: {float(d['original'][i]):9.3f} -> exact "
                f"{float(d['exact'][i]):9.3f} Hz, eq. (19) {float(d['predicted'][i]):9.3f} Hz "
                f"(error {float(d['error'][i]):+.3f} Hz)  {d['label'].values[i]}")
        return lines

    def plot(self, ax: Any = None) -> Any:
        """Original, predicted and exact frequencies per mode."""
        from drivetrain.plotting.style import figure_axes

        fig, ax = figure_axes(ax)
        modes = self.dataset["mode"].values
        for name, marker in (("original", "o"), ("predicted", "x"), ("exact", "+")):
            ax.semilogy(modes, self.dataset[name].values, marker, label=name)
        ax.set_xlabel("mode")
        ax.set_ylabel("frequency [Hz]")
        ax.legend()
        return fig


def compare_variation(
    original: Network | Vehicle,
    modified: Network | Vehicle,
    gear: int | None = None,
) -> Prediction:
    """The first-order prediction of eq. (19) against the exact eigenvalues of the variant.

    Parameters
    ----------
    original, modified
        Two variants of one system (networks, or vehicles analysed in ``gear`` on their
        simplified chains).
    gear
        The engaged gear, for vehicles.
    """
    base = modal_analysis(original, gear)
    net_a, _, _ = resolve_system(original, gear)
    net_b, _, _ = resolve_system(modified, gear)
    dc, dj = relative_changes(net_a, net_b)
    predicted = predict_frequencies(base, dc, dj)
    exact = modal_analysis(net_b)
    mass = net_b.mass_matrix()
    mac = np.diag(mac_matrix(base.dataset["shape"].values, exact.dataset["shape"].values, mass))
    changes = ", ".join([f"{n} {v:+.1%}" for n, v in dc.items()]
                        + [f"{n} {v:+.1%}" for n, v in dj.items()])
    f0, fe = base.frequencies_hz, exact.frequencies_hz
    with np.errstate(invalid="ignore", divide="ignore"):
        relative = np.where(fe > 0, (predicted - fe) / np.where(fe > 0, fe, 1.0), 0.0)
    dataset = xr.Dataset(
        {
            "original": ("mode", f0, {"units": "Hz"}),
            "predicted": ("mode", predicted, {"units": "Hz", "long_name": "first order, eq. (19)"}),
            "exact": ("mode", fe, {"units": "Hz", "long_name": "exact re-solve"}),
            "error": ("mode", predicted - fe, {"units": "Hz"}),
            "relative_error": ("mode", relative, {"units": "1"}),
            "mac": ("mode", mac, {"units": "1"}),
            "label": ("mode", np.array(base.labels, dtype=object)),
        },
        coords={"mode": base.dataset["mode"].values},
        attrs={**base.dataset.attrs, "changes": changes},
    )
    return Prediction(dataset)
