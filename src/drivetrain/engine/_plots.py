"""Matplotlib figures of an EngineResult (imported lazily; numerics never import this)."""

from __future__ import annotations

import math

import numpy as np

KINDS = ("torque", "manifold", "turbo", "pressure", "pv", "spectrum")


def _axes(ax, figsize=(7.0, 4.0)):
    if ax is not None:
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=100)  # per figure: global rcParams stay untouched
    return fig, fig.add_subplot(1, 1, 1)


def plot(result, kind: str, *, cylinder: int = 1, ax=None, **kwargs):
    if kind not in KINDS:
        raise ValueError(f"unknown plot kind {kind!r}; choose one of {', '.join(KINDS)}")
    ds = result.dataset
    fig, ax = _axes(ax)
    name = ds.attrs.get("engine", "")
    if kind == "torque":
        ax.plot(result.time, result.torque, lw=0.8, label=name, **kwargs)
        ax.set_xlabel("time [s]")
        ax.set_ylabel("engine torque [N m]")
        ax.set_title(f"engine torque: {ds.attrs.get('manoeuvre', '')}")
    elif kind == "manifold":
        ax.plot(result.time, ds["intake_manifold_pressure"].values / 1e5, lw=0.8,
                label="intake manifold", **kwargs)
        ax.plot(result.time, ds["charge_pressure"].values / 1e5, lw=0.8, label="charge air")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("pressure [bar]")
        ax.set_title("intake manifold pressure")
    elif kind == "turbo":
        ax.plot(result.time, ds["turbo_speed"].values * 30.0 / math.pi / 1000.0, lw=0.8,
                label="turbo speed [1000 rpm]", **kwargs)
        ax2 = ax.twinx()
        ax2.plot(result.time, ds["wastegate_opening"].values, "C1", lw=0.8, label="wastegate")
        ax2.plot(result.time, ds["throttle_opening"].values, "C2", lw=0.8, label="throttle")
        ax2.set_ylabel("opening [-]")
        ax2.legend(loc="lower right")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("turbo speed [1000 rpm]")
    elif kind == "pressure":
        k = cylinder - 1
        offset = result.crank_angle[0]
        deg = np.degrees(result.crank_angle - offset)
        ax.plot(deg, ds["cylinder_pressure"].values[:, k] / 1e5, lw=0.8,
                label=f"cylinder {cylinder}", **kwargs)
        ax.set_xlabel("crank angle from start of record [deg]")
        ax.set_ylabel("cylinder pressure [bar]")
    elif kind == "pv":
        k = cylinder - 1
        theta = result.crank_angle
        mask = theta >= theta[-1] - 4.0 * math.pi
        v = ds["cylinder_volume"].values[mask, k]
        p = ds["cylinder_pressure"].values[mask, k]
        ax.loglog(v * 1e6, p / 1e5, lw=0.8, label=f"cylinder {cylinder}, last cycle", **kwargs)
        ax.set_xlabel("volume [cm^3]")
        ax.set_ylabel("pressure [bar]")
        ax.set_title("p-V diagram")
    else:
        spec = result.order_spectrum()
        shown = spec.orders <= 12.0  # one bar per order line of the visible range only
        ax.bar(spec.orders[shown], spec.amplitudes[shown], width=0.2, **kwargs)
        ax.set_xlim(0, 12)
        ax.set_xlabel("order [per revolution]")
        ax.set_ylabel("torque amplitude [N m]")
        ax.set_title(f"order spectrum ({name})")
    ax.grid(True, alpha=0.3)
    if kind not in ("spectrum",):
        ax.legend(loc="best")
    return fig
