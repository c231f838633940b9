"""Plotting leaves matplotlib's global settings alone (per-figure settings or a style context)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr

mpl = pytest.importorskip("matplotlib")


def _snapshot() -> dict:
    return {k: repr(v) for k, v in mpl.rcParams.items()}


def _engine_like_result() -> SimpleNamespace:
    """The fields the engine's plots read, on a synthetic two-revolution record."""
    n = 200
    theta = np.linspace(0.0, 8.0 * math.pi, n)
    t = theta / 200.0
    volume = 4e-4 + 2e-4 * (1.0 - np.cos(theta))[:, None] * np.ones((1, 3))
    pressure = 1e5 * (6e-4 / volume) ** 1.3
    ds = xr.Dataset({
        "intake_manifold_pressure": ("time", np.full(n, 1.2e5)),
        "charge_pressure": ("time", np.full(n, 1.3e5)),
        "turbo_speed": ("time", np.full(n, 1e4)),
        "wastegate_opening": ("time", np.zeros(n)),
        "throttle_opening": ("time", np.ones(n)),
        "cylinder_pressure": (("time", "cylinder"), pressure),
        "cylinder_volume": (("time", "cylinder"), volume),
    }, attrs={"engine": "synthetic", "manoeuvre": "none"})
    return SimpleNamespace(dataset=ds, time=t, torque=100.0 + 10.0 * np.sin(3 * theta),
                           crank_angle=theta)


def test_snapshot_sees_a_change():
    before = _snapshot()
    with mpl.rc_context({"lines.linewidth": 7.5}):
        assert _snapshot() != before
    assert _snapshot() == before


@pytest.mark.parametrize("kind", ["torque", "manifold", "turbo", "pressure", "pv"])
def test_engine_plots_keep_rcparams(kind):
    from drivetrain.engine import _plots

    before = _snapshot()
    fig = _plots.plot(_engine_like_result(), kind)
    assert fig.get_dpi() == 100
    assert _snapshot() == before


def test_result_plots_keep_rcparams():
    from drivetrain.modal import modal_analysis
    from drivetrain.vehicles import load_vehicle

    before = _snapshot()
    modal_analysis(load_vehicle("reference-6cyl"), gear=1).plot()
    assert _snapshot() == before
