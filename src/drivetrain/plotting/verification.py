"""Figures of the simulative verification (paper §4.5): engine torque of the tip-in (Figure 12),
vehicle acceleration of the variants (Figures 13, 15), shaft torque at 1000 rpm (Figures 14, 16)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import color, figure_axes, legend_outside, linestyle, style

if TYPE_CHECKING:
    from drivetrain.methodology.verification import (
        CyclicIrregularityVerification,
        ShuffleVerification,
    )

__all__ = ["amplitude_bars", "cyclic_irregularity_figure", "drivability_figure",
           "engine_torque_figure", "shuffle_figure"]


def engine_torque_figure(result: ShuffleVerification, ax: Any = None) -> Any:
    """Engine torque of the tip-in, crank-angle resolved and as it drives the drivetrain
    (paper Figure 12). Lines: ``gid`` ``"torque:resolved"``, ``"torque:drive"``."""
    d = result.dataset
    with style():
        fig, ax = figure_axes(ax, 6.5, 3.2)
        ax.plot(d["engine_time"].values, d["engine_torque_resolved"].values, color="0.7",
                linewidth=0.5, label="crank-angle resolved", gid="torque:resolved")
        ax.plot(d["time"].values, d["engine_torque"].values, color=color(0),
                label=f"driving the drivetrain ({d.attrs['torque']})", gid="torque:drive")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("engine torque [N*m]")
        ax.set_title(f"Tip-in, engine '{d.attrs['engine']}'")
        legend_outside(ax, "below")
    return fig


def shuffle_figure(result: ShuffleVerification, ax: Any = None) -> Any:
    """Longitudinal acceleration of every variant after the tip-in (paper Figures 13, 15).
    Lines: ``gid`` ``"acceleration:<variant>"``."""
    d = result.dataset
    t = d["time"].values
    with style():
        fig, ax = figure_axes(ax, 6.5, 3.6)
        for i, name in enumerate(d["variant"].values):
            f = float(d["frequency"][i])
            rel = 100.0 * float(d["peak_to_peak_relative"][i])
            ax.plot(t, d["acceleration"].values[i], color=color(i), linestyle=linestyle(i),
                    label=f"{name}: {f:.2f} Hz, first peak-to-peak {rel:.0f} % of the mean",
                    gid=f"acceleration:{name}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("longitudinal acceleration [m/s$^2$]")
        ax.set_title(f"Shuffle after a tip-in, gear {d.attrs['gear']}")
        legend_outside(ax, "below", ncol=1)
    return fig


def cyclic_irregularity_figure(result: CyclicIrregularityVerification, ax: Any = None) -> Any:
    """Torque of the chosen shaft over the last cycles at steady speed, every variant (paper
    Figures 14, 16). Lines: ``gid`` ``"shaft:<variant>"``."""
    d = result.dataset
    t = d["time"].values
    with style():
        fig, ax = figure_axes(ax, 6.5, 3.6)
        for i, name in enumerate(d["variant"].values):
            amp = float(d["amplitude"].sel(variant=name, spring=result.shaft))
            ax.plot(t - t[0], d["shaft_torque"].values[i], color=color(i),
                    linestyle=linestyle(i), label=f"{name}: amplitude {amp:.0f} N*m",
                    gid=f"shaft:{name}")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"torque of {result.shaft} [N*m]")
        ax.set_title(f"Cyclic irregularity at {d.attrs['engine_speed_rpm']:.0f} rpm, "
                     f"gear {d.attrs['gear']}")
        legend_outside(ax)
        ax.margins(x=0)
    return fig


def amplitude_bars(result: CyclicIrregularityVerification, ax: Any = None) -> Any:
    """Torque amplitude of every shaft, variants side by side. Bars: ``gid``
    ``"amplitude:<variant>:<spring>"``."""
    d = result.dataset
    springs = [str(s) for s in d["spring"].values]
    variants = [str(v) for v in d["variant"].values]
    x = np.arange(len(springs))
    width = 0.8 / len(variants)
    with style():
        fig, ax = figure_axes(ax, 6.5, 3.2)
        for i, name in enumerate(variants):
            bars = ax.bar(x + (i - (len(variants) - 1) / 2) * width,
                          d["amplitude"].sel(variant=name).values, width, color=color(i),
                          label=name)
            for bar, spring in zip(bars, springs, strict=True):
                bar.set_gid(f"amplitude:{name}:{spring}")
        ax.set_xticks(x, springs)
        ax.set_ylabel("torque amplitude [N*m]")
        ax.set_title("Torque oscillation of every shaft")
        legend_outside(ax)
    return fig


def drivability_figure(result: ShuffleVerification) -> Any:
    """Tip-in with the non-linear elements: vehicle acceleration (top) and the torque of the
    lashed spring (bottom) of every run, linear references dashed, the first contact on the
    drive flank marked. Lines: ``gid`` ``"acceleration:<run>"``, ``"lash:<run>"``; markers
    ``"contact:<run>"``."""
    import matplotlib.pyplot as plt

    d = result.dataset
    t = d["time"].values
    runs = [str(v) for v in d["variant"].values]
    vehicles = list(dict.fromkeys(str(v) for v in d["vehicle"].values))
    lash = d.attrs.get("lash_spring", "")
    with style():
        fig, axes = plt.subplots(2 if lash else 1, 1, figsize=(6.5, 5.6 if lash else 3.4),
                                 sharex=True, squeeze=False, layout="constrained")
        top = axes[0, 0]
        for i, run in enumerate(runs):
            k = vehicles.index(str(d["vehicle"].values[i]))
            dashed = str(d["elements"].values[i]) == "linear"
            kw = {"color": color(k), "linestyle": "--" if dashed else "-",
                  "linewidth": 0.9 if dashed else 1.3}
            top.plot(t, d["acceleration"].values[i], label=run, gid=f"acceleration:{run}", **kw)
            if lash:
                bottom = axes[1, 0]
                bottom.plot(t, d["lash_torque"].values[i], gid=f"lash:{run}", **kw)
                tc = float(d["first_contact_time"].values[i])
                if np.isfinite(tc):
                    bottom.plot([tc], [float(np.interp(tc, t, d["lash_torque"].values[i]))],
                                marker="o", color=color(k), linestyle="none",
                                gid=f"contact:{run}")
        top.set_ylabel("longitudinal acceleration [m/s$^2$]")
        top.set_title(f"Tip-in from overrun with the non-linear elements, gear {d.attrs['gear']}")
        if lash:
            bottom = axes[1, 0]
            bottom.axhline(0.0, color="0.6", linewidth=0.6)
            bottom.set_ylabel(f"torque of {lash} [N*m]")
            bottom.set_xlabel("time [s] (circles: backlash closed on the drive flank)")
        else:
            top.set_xlabel("time [s]")
        legend_outside(top, "right", ncol=1)
        top.margins(x=0)
    return fig
