"""Sensitivity bar charts in the style of paper Figures 7-10, the use cases side by side.

The paper shows the inertia coefficients ``kappa`` (eq. (21)) and the stiffness coefficients
``phi`` (eq. (20)) of shuffle (Figures 7, 8) and of cyclic irregularity (Figures 9, 10) in four
charts. Here one chart per kind holds every use case, bars side by side per element, so that a
parameter that is high for one use case and low for the other shows at a glance.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, legend_outside, new_figure, style

if TYPE_CHECKING:
    from drivetrain.methodology.sensitivities import UseCaseSensitivities

__all__ = ["KIND_TITLES", "element_tick", "sensitivity_bars", "sobol_bars", "use_case_legend"]

KIND_TITLES = {
    "inertia": ("Sensitivity of inertias", "inertia coefficient $\\kappa_{li}$ (eq. 21)"),
    "stiffness": ("Sensitivity of stiffnesses", "stiffness coefficient $\\varphi_{ki}$ (eq. 20)"),
}


def element_tick(sens: UseCaseSensitivities, name: str, width: int = 16) -> str:
    """Tick label: the element name of the vehicle file and its group (or title)."""
    d = sens.dataset
    j = sens.elements.index(name)
    text = str(d["group"].values[j]) or str(d["title"].values[j])
    if len(text) > width:
        text = text[: width - 1] + "…"
    return f"{name}\n{text}" if text else name


def use_case_legend(sens: UseCaseSensitivities, i: int) -> str:
    """``"shuffle: 1st gear, mode 1, 2.48 Hz, raise"``."""
    case = sens.use_cases[i]
    gear = sens.vehicle.gear_names[case.gear - 1] if sens.vehicle.gear_names else case.gear
    return (f"{case.name.replace('_', ' ')}: {gear} gear, mode {case.mode_number}, "
            f"{case.frequency_hz:.2f} Hz, {case.objective}")


def sensitivity_bars(sens: UseCaseSensitivities, kind: str = "stiffness", *, ax: Any = None,
                     annotate: float = 0.05) -> Any:
    """Bars of ``phi`` (``kind="stiffness"``) or ``kappa`` (``kind="inertia"``) per element,
    one bar per use case side by side (paper Figures 7-10).

    Parameters
    ----------
    sens
        :class:`~drivetrain.methodology.sensitivities.UseCaseSensitivities`.
    kind
        ``"inertia"`` or ``"stiffness"``.
    ax
        Draw into this axes (default: a new figure).
    annotate
        Write the value above bars at least this high (``None``: never).

    Returns
    -------
    matplotlib.figure.Figure
        One :class:`~matplotlib.container.BarContainer` per use case (``ax.containers``), one
        bar per element (each with ``gid`` ``"bars:<use case>"``).
    """
    if kind not in KIND_TITLES:
        raise ValueError(f"kind must be 'inertia' or 'stiffness', got {kind!r}")
    elements = sens.elements_of(kind)
    title, ylabel = KIND_TITLES[kind]
    n = len(sens.use_cases)
    with style():
        if ax is None:
            fig = new_figure(max(5.0, 0.75 * len(elements) + 1.5), 3.6)
            ax = fig.add_subplot()
        else:
            fig = ax.figure
        x = np.arange(len(elements))
        width = 0.8 / max(n, 1)
        values = sens.dataset["coefficient"].sel(element=elements).values
        for i, case in enumerate(sens.use_cases):
            offset = (i - (n - 1) / 2) * width
            bars = ax.bar(x + offset, values[i], width * 0.95, color=color(i),
                          label=use_case_legend(sens, i), zorder=2)
            for bar in bars:
                bar.set_gid(f"bars:{case.name}")
            if annotate is not None:
                for xi, v in zip(x + offset, values[i], strict=True):
                    if v >= annotate:
                        ax.text(xi, v + 0.01, f"{v:.2f}", ha="center", va="bottom",
                                fontsize=6.0, color="0.25")
        ax.set_xticks(x, [element_tick(sens, e) for e in elements], fontsize=7.0)
        ax.set_ylim(0.0, max(1.0, float(np.max(values, initial=0.0)) * 1.12))
        ax.set_ylabel(ylabel)
        ax.set_title(f"{title}: {', '.join(c.name.replace('_', ' ') for c in sens.use_cases)}")
        legend_outside(ax, "below", ncol=min(n, 2))
        ax.grid(axis="x", visible=False)
    return fig


def sobol_bars(labels: list[str], indices: dict[str, dict[str, Any]],
               local: dict[str, float] | None = None, *, of: str = "ln f",
               ax: Any = None) -> Any:
    """First-order (S1) and total (ST) Sobol indices with their bootstrap half-widths, beside
    the local prediction (eq. (19)) when given, one group of bars per parameter.

    Parameters
    ----------
    labels
        The parameters, in order.
    indices
        Parameter -> ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (clip the estimator noise first:
        :func:`drivetrain.sweep.analysis.clipped_sobol`).
    local
        Parameter -> the local first-order prediction, or None.
    of
        What the indices are of (the y label: "share of var(<of>)").
    """
    from drivetrain.plotting.style import figure_axes

    with style():
        fig, ax = figure_axes(ax, 7.0, 4.0)
        pos = np.arange(len(labels))
        ax.bar(pos - 0.27, [indices[k]["S1"] for k in labels], 0.27, color=color(0),
               yerr=[indices[k]["S1_conf"] for k in labels], label="S1 (first order)")
        ax.bar(pos, [indices[k]["ST"] for k in labels], 0.27, color=color(1),
               yerr=[indices[k]["ST_conf"] for k in labels], label="ST (total)")
        if local is not None:
            ax.bar(pos + 0.27, [local[k] for k in labels], 0.27, color=color(2),
                   label="local (phi, kappa; eq. 19)")
        ax.set_xticks(pos, labels)
        ax.set_ylim(bottom=0.0)
        ax.set_ylabel(f"share of var({of})")
        ax.legend(fontsize="small")
    return fig
