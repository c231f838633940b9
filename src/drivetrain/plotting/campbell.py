"""Campbell diagram in the style of paper Figure 11: eigenfrequencies (EF) against engine speed
with engine order lines, the original and the modifications overlaid, resonances marked."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from drivetrain.plotting.style import linestyle, mode_color, new_figure, style

if TYPE_CHECKING:
    from drivetrain.methodology.campbell import CampbellResult

__all__ = ["campbell_figure"]


def campbell_figure(result: CampbellResult, gears: Sequence[int] | None = None, *,
                    variants: Sequence[str] | None = None, max_frequency: float | None = None,
                    max_speed: float | None = None, mark_crossings: bool = True) -> Any:
    """One panel per gear: every mode of every variant over engine speed, and the order lines.

    Parameters
    ----------
    result
        :class:`~drivetrain.methodology.campbell.CampbellResult`.
    gears
        Gears to draw (default all of the result).
    variants
        Variants to draw (default all): line style per variant, colour per mode.
    max_frequency
        Upper frequency limit [Hz]; default the highest excitation frequency in the speed range
        (modes above it are drawn as well, outside the visible range, and named in the legend:
        no mode is dropped).
    max_speed
        Upper engine-speed limit of the axes [rpm]; default the end of the result's speed grid.
    mark_crossings
        Mark the resonance speeds (crossings of orders and modes).

    Returns
    -------
    matplotlib.figure.Figure
        Lines with ``gid`` ``"mode:<variant>:<gear>:<mode>"`` and ``"order:<order>"``; crossing
        markers with ``gid`` ``"crossings:<gear>"``. Under each panel the legend of its modes;
        beside the panels one legend of the orders, the variants (line styles) and the
        resonance marker.
    """
    from drivetrain.naming import order_name

    gears = list(result.gears if gears is None else gears)
    variants = list(result.variants if variants is None else variants)
    speeds = result.speeds_rpm
    d = result.dataset
    top = max(result.orders) * speeds[-1] / 60.0
    ylim = float(max_frequency) if max_frequency is not None else 1.05 * top
    crossings = result.crossings() if mark_crossings else None
    with style():
        fig = new_figure(4.2 * len(gears) + 2.0, 6.4)
        axes = fig.subplots(1, len(gears), sharey=True, squeeze=False)[0]
        shared: dict[str, Any] = {}  # legend entries common to the panels: orders, variants
        for ax, gear in zip(axes, gears, strict=True):
            idle = float(d.attrs.get("idle_rpm", speeds[0]))
            if speeds[0] < idle:
                ax.axvspan(speeds[0], idle, color="0.85", alpha=0.5, zorder=0, linewidth=0)
                ax.text(idle, 0.99 * ylim, " idle", fontsize=7, va="top", color="0.4")
            for o, order in enumerate(result.orders):
                line, = ax.plot(speeds, order * speeds / 60.0, color="0.15",
                                linestyle=linestyle(o), linewidth=1.0)
                line.set_gid(f"order:{order:g}")
                shared.setdefault(f"{order_name(order)} order", line)
            hidden_modes = []
            for v, variant in enumerate(variants):
                freqs = d["frequency"].sel(variant=variant, gear=gear).values
                labels = d["label"].sel(variant=variant, gear=gear).values
                for m in range(freqs.shape[1]):
                    hidden = float(np.min(freqs[:, m])) > ylim
                    label = None
                    if v == 0 and not hidden:
                        label = f"EF{m + 1} {float(freqs[0, m]):.1f} Hz {labels[m]}"
                    elif v == 0:
                        hidden_modes.append(f"EF{m + 1} {float(freqs[0, m]):.0f}")
                    line, = ax.plot(speeds, freqs[:, m], color=mode_color(m),
                                    linestyle=linestyle(v),
                                    linewidth=1.4 if v == 0 else 1.1, label=label)
                    line.set_gid(f"mode:{variant}:{gear}:{m + 1}")
            if hidden_modes:  # drawn, outside the visible range; named so that none is lost
                ax.plot([], [], color="none",
                        label=f"above {ylim:.0f} Hz: {', '.join(hidden_modes)} Hz")
            if crossings is not None:
                chosen = crossings[(crossings["gear"] == gear)
                                   & crossings["variant"].isin(variants)]
                marks = ax.scatter(chosen["speed_rpm"], chosen["frequency_hz"], s=14,
                                   facecolor="white", edgecolor="black", linewidth=0.8,
                                   zorder=4)
                marks.set_gid(f"crossings:{gear}")
                shared.setdefault("resonance", marks)
            for v, variant in enumerate(variants):
                shared.setdefault(f"variant {variant}", ax.plot(
                    [], [], color="0.3", linestyle=linestyle(v))[0])
            name = result.gears.index(gear)
            gear_name = d.attrs.get("gear_names", "").split(",")[name] if d.attrs.get(
                "gear_names") else f"gear {gear}"
            ax.set_title(f"{gear_name}")
            right = speeds[-1] if max_speed is None else min(float(max_speed), speeds[-1])
            ax.set_xlim(speeds[0], right)
            ax.set_ylim(0.0, ylim)
            ax.set_xlabel("engine speed [rpm]")
            # the modes differ per gear: their legend under each panel, one entry a line
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=1,
                      handlelength=2.5)
        axes[0].set_ylabel("frequency [Hz]")
        fig.legend(list(shared.values()), list(shared), loc="outside right upper",
                   handlelength=2.5)
        fig.suptitle("Campbell diagram: eigenfrequencies (EF) and engine orders")
    return fig
