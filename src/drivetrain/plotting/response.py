"""Figures of the forced response: order cuts with Campbell crossings, a speed x frequency
colour map, sensitivity and measure bars. Matplotlib is imported inside the functions."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from drivetrain.plotting.style import color, figure_axes, linestyle, mode_color, new_figure, style

__all__ = ["MEASURE_BARS", "measure_bars", "order_cuts", "response_map", "sensitivity_bars",
           "strongest_measures", "variant_cuts", "variant_line"]


def order_cuts(result: Any, springs: Sequence[str] | None = None, gear: int | None = None,
               ax: Any = None) -> Any:
    """Torque amplitude of ``springs`` over engine speed for every order (log scale), the
    Campbell crossings ``n = 60 f_i / k`` of the undamped modes marked as dotted lines."""
    d = result.dataset
    g = result._gear(gear)
    springs = list(springs) if springs is not None else [str(s) for s in d["spring"].values]
    with style():
        fig, ax = figure_axes(ax, 7.5, 4.5)
        rpm = result.rpm
        orders = [float(o) for o in d["order"].values]
        for i, s in enumerate(springs):
            for j, o in enumerate(orders):
                amp = d["torque_amplitude"].sel(gear=g, order=o, spring=s).values
                ax.plot(rpm, amp, color=color(i), linestyle=linestyle(j),
                        label=f"{s}, order {o:g}")
        nat = d["natural_frequency"].sel(gear=g).values
        labels = d["mode_label"].sel(gear=g).values
        lo, hi = rpm[0], rpm[-1]
        for o in orders:
            for m, (f, lab) in enumerate(zip(nat, labels, strict=True)):
                if not np.isfinite(f) or f <= 0:
                    continue
                n = 60.0 * f / o
                if lo <= n <= hi:
                    ax.axvline(n, color=mode_color(m), linestyle=":", linewidth=0.8)
                    ax.annotate(f"{lab} ({o:g})", (n, 1.0), xycoords=("data", "axes fraction"),
                                rotation=90, fontsize="xx-small", va="top", ha="right",
                                color=mode_color(m))
        ax.set_yscale("log")
        _log_floor(ax)
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel("torque amplitude [N*m]")
        ax.set_title(f"{d.attrs.get('vehicle', '')} gear {g}: {d.attrs.get('damping', '')}, "
                     f"{d.attrs.get('boundary', '')}", fontsize="small")
        ax.legend(fontsize="x-small", ncol=2)
    return fig


def response_map(result: Any, spring: str, gear: int | None = None, ax: Any = None) -> Any:
    """Colour map of the torque amplitude of ``spring`` over engine speed (x) and excitation
    frequency (y): every order is a ray ``f = k n / 60``, coloured by its amplitude; the
    natural frequencies are horizontal lines."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm

    d = result.dataset
    g = result._gear(gear)
    with style():
        fig, ax = figure_axes(ax, 7.5, 4.5)
        rpm = result.rpm
        amp_all = d["torque_amplitude"].sel(gear=g, spring=spring).values
        positive = amp_all[amp_all > 0]
        norm = LogNorm(vmin=max(float(positive.min()), float(positive.max()) * 1e-4),
                       vmax=float(positive.max())) if positive.size else None
        line = None
        for j, o in enumerate(d["order"].values):
            f = float(o) * rpm / 60.0
            pts = np.column_stack([rpm, f])
            segs = np.stack([pts[:-1], pts[1:]], axis=1)
            line = LineCollection(list(segs), cmap="viridis", norm=norm, linewidths=6)
            line.set_array(0.5 * (amp_all[j, 1:] + amp_all[j, :-1]))
            ax.add_collection(line)
            ax.annotate(f"{float(o):g}", (rpm[-1], f[-1]), fontsize="x-small")
        for fn, lab in zip(d["natural_frequency"].sel(gear=g).values,
                           d["mode_label"].sel(gear=g).values, strict=True):
            if np.isfinite(fn):
                ax.axhline(fn, color="0.5", linewidth=0.6, linestyle=":")
                ax.annotate(str(lab), (rpm[0], fn), fontsize="xx-small", va="bottom")
        top = float(d["order"].values.max()) * rpm[-1] / 60.0
        ax.set_xlim(rpm[0], rpm[-1])
        ax.set_ylim(0.0, top * 1.05)
        ax.set_xlabel("engine speed [rpm]")
        ax.set_ylabel("excitation frequency [Hz]")
        ax.set_title(f"{spring} torque amplitude, gear {g}", fontsize="small")
        if line is not None:
            fig.colorbar(line, ax=ax, label="torque amplitude [N*m]")
    return fig


def sensitivity_bars(sens: Any, ax: Any = None, top: int = 12) -> Any:
    """Horizontal bars of ``d ln|T| / d ln p`` at the band maximum, largest first."""
    table = sens.ranking().head(top)
    with style():
        fig, ax = figure_axes(ax, 6.0, 0.3 * len(table) + 1.2)
        y = np.arange(len(table))[::-1]
        ax.barh(y, table["at_peak"], color=[color(0 if v < 0 else 1) for v in table["at_peak"]])
        ax.set_yticks(y, [str(i) for i in table.index])
        ax.axvline(0.0, color="k", linewidth=0.6)
        ax.set_xlabel("d ln|T| / d ln p at the band maximum")
        a = sens.dataset.attrs
        ax.set_title(f"{a['element']}, order {a['order']:g}, {a['rpm_from']:.0f}-"
                     f"{a['rpm_to']:.0f} rpm", fontsize="small")
    return fig


MEASURE_BARS = 10
"""Measures shown each way by :func:`measure_bars` (the strongest reductions and increases)."""


def strongest_measures(change: Sequence[float], top: int = MEASURE_BARS
                       ) -> tuple[list[int], list[int]]:
    """Indices of the ``top`` largest reductions (most negative change first) and the ``top``
    largest increases (largest first) of ``change``; zero and NaN changes are neither."""
    values = np.asarray(change, dtype=float)
    down = [int(i) for i in np.argsort(values, kind="stable") if values[i] < 0][:top]
    up = [int(i) for i in np.argsort(-values, kind="stable") if values[i] > 0][:top]
    return down, up


def measure_bars(ranking: Any, ax: Any = None, top: int = MEASURE_BARS, note: str = "") -> Any:
    """The exact change [%] of the amplitude target's band maximum by the ``top`` strongest
    reductions (left panel) and increases (right panel), each beside its first-order
    prediction; each panel has its own scale, so a large increase does not squash the
    reductions. ``note`` goes under the panels (e.g. where the whole ranking is). With ``ax``
    both sets go into that one axes."""
    d = ranking.dataset
    exact = 100.0 * np.asarray(d["change"].values, dtype=float)
    first = 100.0 * np.asarray(d["predicted_change"].values, dtype=float)
    names = [f"{e}  (frequency rank {int(r)})" for e, r in
             zip(d["expression"].values, d["frequency_rank"].values, strict=True)]
    down, up = strongest_measures(exact / 100.0, top)
    panels = [(idx, title) for idx, title in ((down, "largest reductions"),
                                              (up, "largest increases")) if idx]
    with style():
        rows = max([len(idx) for idx, _ in panels] or [1])
        if ax is not None:
            fig, axes = ax.figure, [ax]
            panels = [(down + up, "measures")] if panels else []
        else:
            fig = new_figure(11.0 if len(panels) > 1 else 6.5, 0.34 * rows + 1.9)
            axes = list(np.atleast_1d(fig.subplots(1, max(len(panels), 1))))
        for axis, (idx, title) in zip(axes, panels, strict=False):
            y = np.arange(len(idx))[::-1]
            bars = axis.barh(y + 0.2, exact[idx], height=0.4, color=color(0), label="exact",
                             zorder=3)
            axis.barh(y - 0.2, first[idx], height=0.4, color=color(2), label="first order",
                      zorder=3)
            axis.bar_label(bars, labels=[f"{v:+.1f} %" for v in exact[idx]], padding=2,
                           fontsize="x-small")
            axis.set_yticks(y, [names[i] for i in idx], fontsize="x-small")
            axis.axvline(0.0, color="k", linewidth=0.6)
            lo = min(0.0, float(np.nanmin(np.r_[exact[idx], first[idx]])))
            hi = max(0.0, float(np.nanmax(np.r_[exact[idx], first[idx]])))
            pad = 0.18 * (hi - lo or 1.0)
            axis.set_xlim(lo - (pad if lo < 0 else 0.0), hi + (pad if hi > 0 else 0.0))
            axis.set_xlabel("change of the band maximum [%]")
            axis.set_title(title, fontsize="small")
        if panels:
            handles, labels = axes[0].get_legend_handles_labels()
            if ax is None:
                fig.legend(handles, labels, loc="outside upper right", ncol=2,
                           fontsize="x-small")
            else:
                ax.legend(fontsize="x-small")
        head = f"{d.attrs['target']}"
        if "original" in d.attrs:
            head += f"; original amplitude {float(d.attrs['original']):.4g} N*m"
        fig.suptitle(head, fontsize="small")
        if note:
            fig.supxlabel(note, fontsize="x-small")
    return fig


LOG_DECADES = 4.0
"""Decades of torque amplitude an order-cut panel shows below its largest value: an
antiresonance notch (amplitudes down to 1e-6 N*m between two resonances) would otherwise
stretch the log axis over eight decades and squeeze the peaks an engineer reads into its top
third."""


def _log_floor(ax: Any, decades: float = LOG_DECADES) -> None:
    """Raise the bottom of the log axis to ``decades`` below the largest plotted value, where
    it lies lower; otherwise leave the limits as they are."""
    top = max((float(np.nanmax(line.get_ydata())) for line in ax.get_lines()
               if len(line.get_ydata()) > 1), default=0.0)
    if top > 0.0 and np.isfinite(top):
        bottom, upper = ax.get_ylim()
        ax.set_ylim(max(bottom, top / 10.0**decades), upper)


VARIANT_MARKERS = ("", "o", "s", "^", "D", "v")
"""Markers of the variants (the first, the original, has none)."""


def variant_line(i: int, n: int) -> dict[str, Any]:
    """Line properties of variant ``i`` of ``n`` so that coinciding curves stay visible: the
    first is the widest and lowest, each later one narrower, drawn above it, with hollow
    markers at staggered positions (a variant equal to the original shows as markers on its
    wide line)."""
    width = 1.0 + 1.2 * (n - 1 - i) / max(n - 1, 1)
    props: dict[str, Any] = {"color": color(i), "linewidth": width, "zorder": 2 + i}
    marker = VARIANT_MARKERS[i % len(VARIANT_MARKERS)]
    if marker:
        props |= {"marker": marker, "markersize": 3.5, "markerfacecolor": "none",
                  "markeredgewidth": 0.8, "markevery": (0.03 * i, 0.09)}
    return props


def variant_cuts(results: dict[str, Any], springs: Sequence[str], gears: Sequence[int]) -> Any:
    """A grid of order cuts: rows ``gears``, columns ``springs``; colour, width, drawing order
    and markers the variant (:func:`variant_line`), line style the order; the first variant's
    Campbell crossings dotted."""
    with style():
        fig = new_figure(4.0 * len(springs), 3.0 * len(gears))
        axes = fig.subplots(len(gears), len(springs), squeeze=False)
        first = next(iter(results.values()))
        for r, g in enumerate(gears):
            for c, s in enumerate(springs):
                ax = axes[r][c]
                for i, (name, res) in enumerate(results.items()):
                    d = res.dataset
                    for j, o in enumerate(d["order"].values):
                        ax.plot(res.rpm, d["torque_amplitude"].sel(gear=g, order=o, spring=s),
                                label=f"{name}, order {float(o):g}",
                                **variant_line(i, len(results)), linestyle=linestyle(j))
                d0 = first.dataset
                for m, f in enumerate(d0["natural_frequency"].sel(gear=g).values):
                    for o in d0["order"].values:
                        n = 60.0 * f / float(o)
                        if first.rpm[0] <= n <= first.rpm[-1]:
                            ax.axvline(n, color=mode_color(m), linestyle=":", linewidth=0.6)
                ax.set_yscale("log")
                _log_floor(ax)
                ax.set_title(f"{s}, gear {g}", fontsize="small")
                ax.set_xlabel("engine speed [rpm]")
                ax.set_ylabel("torque amplitude [N*m]")
        axes[0][0].legend(fontsize="xx-small", ncol=2)
    return fig
