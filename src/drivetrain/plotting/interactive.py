"""Interactive plotly versions of the figures, with hover values (written as HTML with the
plotly library inlined: they open offline)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import COLORS, mode_color

if TYPE_CHECKING:
    from drivetrain.methodology.campbell import CampbellResult
    from drivetrain.methodology.groups import ParameterGroup
    from drivetrain.methodology.pareto import ParetoFront
    from drivetrain.methodology.sensitivities import UseCaseSensitivities

__all__ = [
    "campbell_interactive",
    "conflict_map_interactive",
    "pareto_interactive",
    "sensitivity_bars_interactive",
]

_DASH = ("solid", "dash", "dot", "dashdot", "longdash", "longdashdot")
_LAYOUT = {"template": "plotly_white", "font": {"family": "DejaVu Sans, Arial, sans-serif"}}


def sensitivity_bars_interactive(sens: UseCaseSensitivities, kind: str = "stiffness") -> Any:
    """Grouped bars of ``phi`` or ``kappa`` per element (Figures 7-10), hover: element, title,
    coefficient, gain and d ln f / d ln p.

    Parameters
    ----------
    sens
        Sensitivities of the use cases.
    kind
        ``"stiffness"`` (``phi``, eq. (20)) or ``"inertia"`` (``kappa``, eq. (21)).
    """
    import plotly.graph_objects as go

    from drivetrain.plotting.sensitivity import KIND_TITLES, use_case_legend

    elements = sens.elements_of(kind)
    d = sens.dataset.sel(element=elements)
    fig = go.Figure()
    for i in range(len(sens.use_cases)):
        custom = np.column_stack([d["title"].values, d["gain"].values[i],
                                  d["log_sensitivity"].values[i]])
        fig.add_trace(go.Bar(
            x=elements, y=d["coefficient"].values[i], name=use_case_legend(sens, i),
            marker_color=COLORS[i % len(COLORS)], customdata=custom,
            hovertemplate=("<b>%{x}</b> %{customdata[0]}<br>coefficient %{y:.4f}<br>"
                           "d ln f / d ln p %{customdata[2]:+.4f}<br>gain %{customdata[1]:+.4f}"
                           "<extra>%{fullData.name}</extra>")))
    title, ylabel = KIND_TITLES[kind]
    fig.update_layout(barmode="group", title=title, yaxis_title=ylabel.split(" $")[0],
                      xaxis_title="element", legend={"orientation": "h", "y": -0.2}, **_LAYOUT)
    return fig


def conflict_map_interactive(sens: UseCaseSensitivities,
                             groups: Sequence[ParameterGroup]) -> Any:
    """The conflict map with hover: parameter, title and both gains.

    Parameters
    ----------
    sens
        Sensitivities of at least two use cases.
    groups
        The parameter groups, one point each, computed by the caller (see
        :func:`drivetrain.plotting.conflict.conflict_points`).
    """
    import plotly.graph_objects as go

    from drivetrain.plotting.conflict import conflict_points

    points = conflict_points(sens, groups)
    first, second = points[0]["use_cases"]
    fig = go.Figure()
    span = 1.15 * max(max(abs(p["x"]), abs(p["y"])) for p in points)
    fig.add_trace(go.Scatter(x=[-span, span], y=[span, -span], mode="lines",
                             line={"color": "#999", "dash": "dash"}, name="equal gain and loss",
                             hoverinfo="skip"))
    for i, (kind, symbol) in enumerate((("stiffness", "circle"), ("inertia", "square"))):
        chosen = [p for p in points if p["kind"] == kind]
        if not chosen:
            continue
        fig.add_trace(go.Scatter(
            x=[p["x"] for p in chosen], y=[p["y"] for p in chosen], mode="markers+text",
            text=[p["label"] for p in chosen], textposition="top right",
            customdata=[p["title"] for p in chosen], name=kind,
            marker={"symbol": symbol, "size": 9, "color": COLORS[i]},
            hovertemplate=(f"<b>%{{text}}</b> %{{customdata}}<br>{first}: %{{x:+.4f}}<br>"
                           f"{second}: %{{y:+.4f}}<extra></extra>")))
    fig.update_layout(title="Conflict map (gain when raised)", xaxis_title=f"gain for {first}",
                      yaxis_title=f"gain for {second}", **_LAYOUT)
    fig.update_xaxes(range=[-span, span], zeroline=True)
    fig.update_yaxes(range=[-span, span], zeroline=True, scaleanchor="x")
    return fig


def campbell_interactive(result: CampbellResult, gear: int,
                         max_frequency: float | None = None) -> Any:
    """Campbell diagram of one gear: every mode of every variant and the order lines; hover:
    speed, frequency, mode label.

    Parameters
    ----------
    result
        The Campbell diagram's data.
    gear
        The gear to draw.
    max_frequency
        Upper frequency limit of the axes [Hz]; default the highest excitation frequency.
    """
    import plotly.graph_objects as go

    from drivetrain.naming import order_name

    speeds = result.speeds_rpm
    d = result.dataset
    fig = go.Figure()
    for o, order in enumerate(result.orders):
        fig.add_trace(go.Scatter(x=speeds, y=order * speeds / 60.0, mode="lines",
                                 name=f"{order_name(order)} order",
                                 line={"color": "#222", "dash": _DASH[o % len(_DASH)],
                                       "width": 1}))
    for v, variant in enumerate(result.variants):
        freqs = d["frequency"].sel(variant=variant, gear=gear).values
        labels = d["label"].sel(variant=variant, gear=gear).values
        for m in range(freqs.shape[1]):
            fig.add_trace(go.Scatter(
                x=speeds, y=freqs[:, m], mode="lines", legendgroup=variant,
                name=f"{variant} EF{m + 1} {freqs[0, m]:.2f} Hz",
                line={"color": mode_color(m), "dash": _DASH[v % len(_DASH)]},
                hovertemplate=(f"{variant} EF{m + 1} ({labels[m]})<br>%{{x:.0f}} rpm<br>"
                               "%{y:.3f} Hz<extra></extra>")))
    crossings = result.crossings()
    chosen = crossings[crossings["gear"] == gear]
    fig.add_trace(go.Scatter(
        x=chosen["speed_rpm"], y=chosen["frequency_hz"], mode="markers", name="resonance",
        marker={"color": "white", "line": {"color": "black", "width": 1}, "size": 7},
        customdata=np.column_stack([chosen["variant"], chosen["mode"], chosen["order"]])
        if len(chosen) else None,
        hovertemplate=("%{customdata[0]} EF%{customdata[1]} x order %{customdata[2]}<br>"
                       "%{x:.0f} rpm, %{y:.2f} Hz<extra></extra>")))
    top = max_frequency or 1.05 * max(result.orders) * speeds[-1] / 60.0
    fig.update_layout(title=f"Campbell diagram, gear {gear}", xaxis_title="engine speed [rpm]",
                      yaxis_title="frequency [Hz]", **_LAYOUT)
    fig.update_yaxes(range=[0, top])
    return fig


def pareto_interactive(front: ParetoFront) -> Any:
    """All grid variants and the Pareto front; hover: the factors and both frequencies.

    Parameters
    ----------
    front
        The Pareto front and its grid (the first two use cases are drawn).
    """
    import plotly.graph_objects as go

    d = front.dataset
    names = front.use_case_names
    f = d["frequency"].values
    factors = d["factor"].values
    labels = [g.label for g in front.groups]
    text = [", ".join(f"{lab} x{fa:.3g}" for lab, fa in zip(labels, row, strict=True))
            for row in factors]
    fig = go.Figure()
    fig.add_trace(go.Scattergl(x=f[:, 0], y=f[:, 1], mode="markers", name="variants",
                               marker={"size": 3, "color": "#bbb"}, text=text,
                               hovertemplate="%{text}<br>%{x:.3f} Hz, %{y:.3f} Hz"
                                             "<extra></extra>"))
    index = front.front_indices
    fig.add_trace(go.Scatter(x=f[index, 0], y=f[index, 1], mode="lines+markers",
                             name="Pareto front", marker={"size": 4, "color": COLORS[0]},
                             text=[text[i] for i in index],
                             hovertemplate="%{text}<br>%{x:.3f} Hz, %{y:.3f} Hz"
                                           "<extra></extra>"))
    original = d["original"].values
    fig.add_trace(go.Scatter(x=[original[0]], y=[original[1]], mode="markers", name="original",
                             marker={"symbol": "star", "size": 12, "color": "black"}))
    fig.update_layout(title=f"Pareto front of {' & '.join(labels)}",
                      xaxis_title=f"{names[0]} [Hz]", yaxis_title=f"{names[1]} [Hz]", **_LAYOUT)
    return fig
