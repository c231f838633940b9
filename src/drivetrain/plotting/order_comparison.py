"""Figure of an order comparison: the measured order cut over the predicted forced response, the
peaks of both marked and joined, and the relative difference at the windows' speeds."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, new_figure, style

if TYPE_CHECKING:
    from drivetrain.response.order_comparison import OrderComparison

__all__ = ["order_comparison_figure"]


def order_comparison_figure(result: OrderComparison, ax: Any = None) -> Any:
    """Measured and predicted amplitude over engine speed, the prediction also as seen through
    the order-tracking windows (top), and the relative difference of the measurement to the
    latter (bottom, only when no ``ax`` is given).

    Parameters
    ----------
    result
        :class:`~drivetrain.response.order_comparison.OrderComparison`.
    ax
        Axes for the amplitudes; default a new two-panel figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    d = result.dataset
    a = d.attrs
    m_rpm = d["measured_rpm"].values
    with style():
        if ax is None:
            fig = new_figure(7.5, 5.5)
            top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
        else:
            fig, top, bottom = ax.figure, ax, None
        top.plot(d["rpm"].values, d["predicted_amplitude"].values, color=color(0),
                 label=f"predicted ({a['damping']})")
        top.plot(m_rpm, d["predicted_tracked"].values, color=color(0), lw=0.9, ls="--",
                 label="predicted, through the same windows")
        top.plot(m_rpm, d["measured_amplitude"].values, color=color(1), lw=0.9,
                 marker=".", ms=2.5, label=f"measured ({a['channel']})")
        for i in range(d.sizes["peak"]):
            mr, ma = float(d["measured_peak_rpm"][i]), float(d["measured_peak_amplitude"][i])
            pr, pa = float(d["tracked_peak_rpm"][i]), float(d["tracked_peak_amplitude"][i])
            if math.isfinite(pr):
                top.plot([pr], [pa], "o", color=color(0), mfc="none", ms=7)
            if math.isfinite(mr):
                top.plot([mr], [ma], "s", color=color(1), mfc="none", ms=7)
            if math.isfinite(mr) and math.isfinite(pr):
                top.plot([pr, mr], [pa, ma], color="0.4", lw=0.8, ls=":")
                top.annotate(f"{mr - pr:+.0f} rpm, {100 * (ma / pa - 1):+.1f} %",
                             (mr, ma), textcoords="offset points", xytext=(4, 6), fontsize=8)
        top.set_ylabel(f"{a['element']} torque, order {a['order_label']} [N*m]")
        top.set_title(f"{a['vehicle']}, gear {a['gear']}: measured against predicted "
                      f"({a['revs']:g} revs windows)")
        legend_outside(top, "below", ncols=2)
        if bottom is not None:
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = 100.0 * (d["measured_amplitude"].values / d["predicted_tracked"].values
                               - 1.0)
            bottom.plot(m_rpm, rel, color=color(2), lw=0.9)
            bottom.axhline(0.0, color="0.5", lw=0.6)
            bottom.set_ylabel("measured / tracked - 1 [%]")
            bottom.set_xlabel("engine speed [rpm]")
        else:
            top.set_xlabel("engine speed [rpm]")
    return fig
