"""The conflict map: every parameter as a point of its gains for two use cases.

A point is ``(G_1, G_2)`` with ``G_u = sign_u * d ln f_u / d ln p`` (eq. (19)-(21)): the relative
improvement of each use case when the parameter is *increased* (decreasing it mirrors the point
through the origin). In the first quadrant raising the parameter helps both use cases, in the
third lowering it does; in the other two it helps one and hurts the other - in a chain of springs
and inertias every parameter lies there, which is the conflict of paper §3. Parameters "high for
one, low for the other" lie close to an axis and far from the origin: they are the levers of a
palliation measure (paper §4.3), best used in pairs, one near each axis.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, new_figure, style

if TYPE_CHECKING:
    from drivetrain.methodology.groups import ParameterGroup
    from drivetrain.methodology.sensitivities import UseCaseSensitivities

__all__ = ["conflict_map", "conflict_points"]


def conflict_points(sens: UseCaseSensitivities, groups: Sequence[ParameterGroup],
                    use_cases: tuple[str, str] | None = None) -> list[dict[str, Any]]:
    """The points of the map: label, kind, title and the two gains, per parameter group.

    Parameters
    ----------
    sens
        Sensitivities of at least two use cases.
    groups
        The parameter groups to draw, computed by the caller (e.g.
        ``drivetrain.methodology.groups.make_groups(vehicle, sens.elements)`` or a measure
        ranking's ``groups``); plotting draws data, it never computes it.
    use_cases
        The two use cases on the axes (default the first two).
    """
    names = [c.name for c in sens.use_cases]
    if len(names) < 2:
        raise ValueError("the conflict map needs two use cases")
    first, second = use_cases or (names[0], names[1])
    return [{"label": g.label, "kind": g.kind, "title": g.title,
             "x": sens.gain(first, g.names), "y": sens.gain(second, g.names),
             "use_cases": (first, second)} for g in groups]


def conflict_map(sens: UseCaseSensitivities, groups: Sequence[ParameterGroup], *,
                 use_cases: tuple[str, str] | None = None, ax: Any = None) -> Any:
    """Scatter of the parameter gains for two use cases (default the first two).

    Parameters
    ----------
    sens
        Sensitivities of at least two use cases.
    groups
        The parameter groups, one point each (see :func:`conflict_points`).
    use_cases
        The two use cases on the axes (default the first two).
    ax
        A matplotlib axes to draw into (default a new figure).

    Returns
    -------
    matplotlib.figure.Figure
        One scatter (``gid`` ``"points:<kind>"``) per kind of parameter, one point per group,
        each labelled with its name.
    """
    points = conflict_points(sens, groups, use_cases)
    first, second = points[0]["use_cases"]
    with style():
        if ax is None:
            fig = new_figure(7.0, 5.0)
            ax = fig.add_subplot()
        else:
            fig = ax.figure
        xs = np.array([p["x"] for p in points])
        ys = np.array([p["y"] for p in points])
        span = 1.15 * max(float(np.max(np.abs(np.concatenate([xs, ys])), initial=0.0)), 1e-3)
        ax.fill_between([0, span], 0, span, color="#009E73", alpha=0.08, zorder=0)
        ax.fill_between([-span, 0], -span, 0, color="#009E73", alpha=0.08, zorder=0)
        ax.axhline(0.0, color="0.4", linewidth=0.8)
        ax.axvline(0.0, color="0.4", linewidth=0.8)
        ax.plot([-span, span], [span, -span], color="0.6", linewidth=0.8, linestyle="--",
                zorder=1, label="equal gain and loss")
        ax.text(0.98 * span, 0.95 * span, "raise: helps both", ha="right", va="top",
                fontsize=7, color="#006644")
        ax.text(-0.98 * span, -0.95 * span, "lower: helps both", ha="left", va="bottom",
                fontsize=7, color="#006644")
        for i, (kind, marker) in enumerate((("stiffness", "o"), ("inertia", "s"))):
            chosen = [p for p in points if p["kind"] == kind]
            if not chosen:
                continue
            scatter = ax.scatter([p["x"] for p in chosen], [p["y"] for p in chosen],
                                 marker=marker, s=28, color=color(i), zorder=3,
                                 label="stiffnesses" if kind == "stiffness" else "inertias")
            scatter.set_gid(f"points:{kind}")
            for p in chosen:
                if np.hypot(p["x"], p["y"]) >= 0.06 * span:
                    ax.annotate(p["label"], (p["x"], p["y"]), xytext=(4, 3),
                                textcoords="offset points", fontsize=7)
        small = [p["label"] for p in points if np.hypot(p["x"], p["y"]) < 0.06 * span]
        if small:
            ax.text(0.98, 0.2, "near 0: " + ", ".join(small), fontsize=6, color="0.35",
                    ha="right", va="bottom", transform=ax.transAxes)
        ax.set_xlim(-span, span)
        ax.set_ylim(-span, span)
        ax.set_aspect("equal")
        ax.set_xlabel(f"gain for {first.replace('_', ' ')} when raised "
                      "(sign $\\cdot\\,\\partial\\ln f/\\partial\\ln p$)")
        ax.set_ylabel(f"gain for {second.replace('_', ' ')} when raised")
        ax.set_title("Conflict map: high for one, low for the other")
        legend_outside(ax)
    return fig
