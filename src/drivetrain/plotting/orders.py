"""Figures of an order analysis: the colour map over engine speed and frequency with the order
lines (and the model's eigenfrequencies as Campbell lines), and the order cuts."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, mode_color, new_figure, style

if TYPE_CHECKING:
    from drivetrain.analysis.orders import OrderAnalysis

__all__ = ["order_cuts_figure", "order_map_figure"]


def order_map_figure(result: OrderAnalysis, *, eigenfrequencies: Sequence[float] | None = None,
                     max_frequency: float | None = None) -> Any:
    """Colour map of the angle-domain spectrum over engine speed and frequency.

    Parameters
    ----------
    result
        :class:`~drivetrain.analysis.orders.OrderAnalysis`.
    eigenfrequencies
        Eigenfrequencies [Hz] of a model, drawn as horizontal (Campbell) lines.
    max_frequency
        Upper frequency limit [Hz]; default the highest tracked order at the highest speed x 1.2.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ds = result.dataset
    rpm = ds["rpm"].values
    bins = ds["order_bin"].values[1:]  # without order 0 (the mean would set the colour scale)
    spec = ds["spectrum"].values[:, 1:]
    order_of = np.asarray(ds["order"].values, dtype=float)
    f_top = (max_frequency if max_frequency is not None
             else 1.2 * float(order_of.max()) * float(rpm.max()) / 60.0)
    with style():
        fig = new_figure(7.5, 4.5)
        ax = fig.subplots()
        x = np.repeat(_edges(rpm)[:, None], bins.size + 1, axis=1)  # cell edges
        y = _edges(bins)[None, :] * x / 60.0  # frequency = order x speed / 60
        mesh = ax.pcolormesh(x, y, spec, shading="flat", cmap="viridis", rasterized=True)
        fig.colorbar(mesh, ax=ax, label=f"amplitude [{ds.attrs['unit']}]")
        for j, label in enumerate(result.labels):
            ax.plot(rpm, order_of[j] * rpm / 60.0, color="white", lw=0.8, ls="--")
            ax.annotate(f"{label}", (rpm[-1], order_of[j] * rpm[-1] / 60.0), color="white",
                        fontsize=8, ha="right", va="bottom")
        modes = [] if eigenfrequencies is None else [float(f) for f in eigenfrequencies]
        for i, f in enumerate(modes):
            if f <= f_top:
                ax.axhline(f, color=mode_color(i), lw=1.0, label=f"mode {i + 1}: {f:.1f} Hz")
        ax.set_ylim(0.0, f_top)
        ax.set_xlim(float(rpm.min()), float(rpm.max()))
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel("frequency [Hz]")
        ax.set_title(f"{ds.attrs['channel']}: order map ({ds.attrs['window']}, "
                     f"{ds.attrs['revs']:g} revs)")
        if any(f <= f_top for f in modes):
            legend_outside(ax, "below", ncols=3)
    return fig


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges around centres: midpoints, the ends extended by half a step."""
    c = np.asarray(centres, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def order_cuts_figure(result: OrderAnalysis) -> Any:
    """Amplitude (top) and phase (bottom) of each tracked order over engine speed.

    Parameters
    ----------
    result
        :class:`~drivetrain.analysis.orders.OrderAnalysis`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    ds = result.dataset
    with style():
        fig = new_figure(7.0, 5.0)
        top, bottom = fig.subplots(2, 1, sharex=True)
        for j, label in enumerate(result.labels):
            rpm, amp, phase = result.cut(label)
            top.plot(rpm, amp, color=color(j), label=f"order {label}")
            bottom.plot(rpm, np.unwrap(phase), color=color(j))
        top.set_ylabel(f"amplitude [{ds.attrs['unit']}]")
        bottom.set_ylabel("phase [rad]")
        bottom.set_xlabel("engine speed [rpm]")
        top.set_title(f"{ds.attrs['channel']}: order cuts ({ds.attrs['window']}, "
                      f"{ds.attrs['revs']:g} revs, bandwidth {ds.attrs['enbw_orders']:.3g} "
                      "orders)")
        legend_outside(top)
    return fig
