"""The Pareto front of two use-case frequencies over the admissible variations of a measure."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, new_figure, style

if TYPE_CHECKING:
    from drivetrain.methodology.pareto import ParetoFront

__all__ = ["pareto_figure"]


def pareto_figure(front: ParetoFront, *, marks: Mapping[str, tuple[float, float]] | None = None,
                  targets: tuple[float, float] | None = None, ax: Any = None) -> Any:
    """Frequency of use case 1 against use case 2 for every grid variant, the front on top.

    Parameters
    ----------
    front
        :class:`~drivetrain.methodology.pareto.ParetoFront` (two use cases are drawn: the
        first two).
    marks
        Named points ``(f1, f2)`` [Hz] to mark, e.g. stored modifications (for reference: they may
        vary other parameters than the front's) or a trade-off.
    targets
        Target frequencies ``(f1, f2)`` [Hz], drawn as a cross.
    ax
        A matplotlib axes to draw into (default a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        Scatter ``gid`` ``"variants"`` (all), line ``"front"``, marker ``"original"``.
    """
    d = front.dataset
    names = front.use_case_names
    if len(names) < 2:
        raise ValueError("the Pareto figure needs two use cases")
    f = d["frequency"].values
    signs = d["sign"].values
    with style():
        if ax is None:
            fig = new_figure(7.4, 4.6)
            ax = fig.add_subplot()
        else:
            fig = ax.figure
        cloud = ax.scatter(f[:, 0], f[:, 1], s=3, color="0.75", linewidths=0, zorder=1,
                           rasterized=True,
                           label=f"{len(f)} variants (grid, x/{d.attrs['max_factor']:g})")
        cloud.set_gid("variants")
        index = front.front_indices
        line, = ax.plot(f[index, 0], f[index, 1], color=color(0), marker=".", markersize=3,
                        linewidth=1.2, zorder=3, label="Pareto front")
        line.set_gid("front")
        original = d["original"].values
        star, = ax.plot([original[0]], [original[1]], marker="*", markersize=10,
                        color="black", linestyle="none", zorder=4, label="original")
        star.set_gid("original")
        for i, (name, (x, y)) in enumerate((marks or {}).items()):
            ax.plot([x], [y], marker="o", markersize=6, linestyle="none", color=color(i + 1),
                    zorder=5, label=name)
        if targets is not None:
            ax.plot([targets[0]], [targets[1]], marker="X", markersize=9, linestyle="none",
                    markerfacecolor="none", markeredgecolor="black", markeredgewidth=1.2,
                    zorder=6, label="targets")
        groups = " & ".join(g.label for g in front.groups)
        ax.set_title(f"Pareto front of {groups}")
        arrows = {1: "higher is better", -1: "lower is better"}
        ax.set_xlabel(f"{names[0].replace('_', ' ')} [Hz] ({arrows[int(np.sign(signs[0]))]})")
        ax.set_ylabel(f"{names[1].replace('_', ' ')} [Hz] ({arrows[int(np.sign(signs[1]))]})")
        legend_outside(ax)
    return fig
