"""The stabilisation diagram of a modal identification: frequency and damping ratio of the poles
over the model order, the stable poles filled, the chosen order and the modes marked."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, new_figure, style

if TYPE_CHECKING:
    from drivetrain.analysis.identification import ModalIdentification

__all__ = ["stabilisation_figure"]


def stabilisation_figure(result: ModalIdentification, fig: Any = None) -> Any:
    """Two panels sharing the model order: pole frequency (over the band) and damping ratio.

    Parameters
    ----------
    result
        :class:`~drivetrain.analysis.identification.ModalIdentification`.
    fig
        A matplotlib figure to draw into (default: a new one, without pyplot).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    ds = result.dataset
    order = ds["pole_order"].values
    stable = ds["pole_stable"].values.astype(bool)
    chosen = int(ds.attrs["order"])
    with style():
        if fig is None:
            fig = new_figure(9.0, 4.5)
        ax_f, ax_z = fig.subplots(1, 2, sharey=True)
        for ax, var in ((ax_f, "pole_frequency"), (ax_z, "pole_damping")):
            x = ds[var].values
            ax.scatter(x[~stable], order[~stable], s=10, facecolors="none", edgecolors="0.6",
                       label="pole")
            ax.scatter(x[stable], order[stable], s=14, color=color(0), label="stable pole")
            ax.axhline(chosen, color=color(3), lw=0.8, ls="--", label="chosen order")
        marks = np.full(result.frequencies_hz.size, chosen)
        ax_f.scatter(result.frequencies_hz, marks, marker="x", s=60, color=color(3))
        ax_z.scatter(result.damping_ratios, marks, marker="x", s=60, color=color(3), label="mode")
        ax_f.set_xlim(ds.attrs["band_low"], ds.attrs["band_high"])
        ax_f.set_xlabel("frequency [Hz]")
        ax_z.set_xlabel("damping ratio [-]")
        ax_f.set_ylabel("model order")
        legend_outside(ax_z)
        fig.suptitle(f"stabilisation diagram: {ds.attrs['channel']}")
    return fig
