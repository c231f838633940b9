"""The knees of a piecewise-linear characteristic are events (energy of a two-stage spring over
100 free periods), and every result lists its events (time, element, kind) in the dataset and
in ``--json``: contact closes / opens against the free-flight closed form, knees at the knee
angle, phase switches of a phased run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.network import Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel, TorqueInput
from drivetrain.simulation.result import SimulationResult

ZERO = TorqueInput.constant(0.0)
METHODS = ("rk43", "dopri5")
J, C1 = 0.1, 844.4
ANGLE = (-0.5, -0.2, 0.0, 0.2, 0.5)
TORQUE = (-C1 * 0.2 - 2 * C1 * 0.3, -C1 * 0.2, 0.0, C1 * 0.2, C1 * 0.2 + 2 * C1 * 0.3)


def _drift(spring: Spring, solver: CompiledSolver, periods: int = 100) -> float:
    """Largest relative change of the energy of a free inertia on ``spring`` (launched through
    both stages of the curve: the amplitude 0.35 rad passes the knee at 0.2 rad)."""
    model = DrivetrainModel(Network([Inertia("j", J), spring]), "j")
    y0 = model.state(speed={"j": 0.35 * math.sqrt(C1 / J)})
    t = np.linspace(0.0, periods * 2 * math.pi / math.sqrt(C1 / J), 20001)
    out = solver.solve(model, y0, ZERO, t)
    e = model.energy(out.y)
    return float(np.max(np.abs(e / e[0] - 1.0)))


@pytest.mark.parametrize("method", METHODS)
def test_two_stage_spring_keeps_its_energy(method):
    curve = Spring("k", "j", "ground", C1, curve_angle=ANGLE, curve_torque=TORQUE)
    # at tight tolerances the knees cost nothing: 1e-6 over 100 periods (measured 2e-8)
    tight = CompiledSolver(method=method, rtol=1e-10, atol_torque=1e-8, atol_speed=1e-10)
    assert _drift(curve, tight) < 1e-6
    # at the default tolerances no spring keeps 1e-6: the linear springs of either stage
    # drift by 0.9e-4 .. 5e-4 over these 100 periods (rtol 1e-6 per step, every step of the
    # explicit pair dissipating). The knees add nothing to that: steps end at the predicted
    # knee, so the state at the event comes from a step, not from the dense output, and the
    # two-stage spring drifts less than the stiffer stage alone (measured 0.82 x rk43, 0.68 x
    # dopri5; with the event state from the dense output 2.6 x and 0.5 x; with the knees inside
    # the steps it lost 0.73 % and 0.17 %).
    default = CompiledSolver(method=method)
    linear = max(_drift(Spring("k", "j", "ground", c), default) for c in (C1, 2 * C1))
    assert _drift(curve, default) < linear


@pytest.mark.parametrize("method", METHODS)
def test_events_are_listed_with_time_element_and_kind(method):
    # an inertia at w0 in the middle of a backlash gap b = 0.01 rad on a two-stage spring
    # elsewhere: the contact closes after b / w0, the knee of the curve at 0.2 rad
    lash, w0 = 0.02, 2.0
    net = Network([Inertia("j", 0.5), Spring("k", "j", "ground", 2000.0, lash=lash),
                   Inertia("p", J), Spring("dmf", "p", "ground", C1, curve_angle=ANGLE,
                                           curve_torque=TORQUE)])
    model = DrivetrainModel(net, "j")
    w_p = 0.35 * math.sqrt(C1 / J)
    y0 = model.state(speed={"j": w0, "p": w_p})
    t = np.linspace(0.0, 0.1, 1001)
    solver = CompiledSolver(method=method, rtol=1e-10, atol_torque=1e-9, atol_speed=1e-10)
    out = solver.solve(model, y0, ZERO, t)
    res = SimulationResult.from_output(model, out, ZERO)
    events = res.events()
    first_contact = next(e for e in events if e["element"] == "k")
    assert first_contact["kind"] == "contact closes"
    assert first_contact["time"] == pytest.approx(0.5 * lash / w0, rel=1e-9)
    opens = [e for e in events if e["element"] == "k" and e["kind"] == "contact opens"]
    # the contact lasts half a period of the contact spring (undamped)
    assert opens[0]["time"] - first_contact["time"] == pytest.approx(
        math.pi / math.sqrt(2000.0 / 0.5), rel=1e-8)
    knee = next(e for e in events if e["element"] == "dmf")
    assert knee["kind"] == "knee"
    # the first stage is linear: the twist reaches 0.2 rad at asin(0.2 om / w_p) / om
    om = math.sqrt(C1 / J)
    assert knee["time"] == pytest.approx(math.asin(0.2 * om / w_p) / om, rel=1e-9)
    ds = res.dataset
    assert ds["event_time"].size == len(events) and np.all(np.diff(ds["event_time"]) >= 0)
    assert set(ds["curve_segment"].values.ravel()) <= {0, 1, 2, 3}


def test_a_phased_run_lists_its_phase_switches():
    from drivetrain.simulation.shifts import GearShift
    from drivetrain.vehicles import load_vehicle

    shift = GearShift(from_gear=1, to_gear=2, vehicle_speed=5.0, torque_after=100.0,
                      rev_match=False, sample_rate=2000.0)
    run = shift.run(load_vehicle("reference-6cyl").with_nonlinear_elements("c3"))
    events = run.result.events()
    switches = [e for e in events if e["kind"] == "phase switch"]
    assert [e["time"] for e in switches] == pytest.approx([s.time for s in run.switches])
    assert {"stick", "slip"} <= {e["kind"] for e in events}


def test_simulate_json_lists_the_events():
    runner = CliRunner()
    res = runner.invoke(app, ["simulate", "tip-out", "--gear", "2", "--nonlinear", "c6",
                              "--duration", "0.6", "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    kinds = {e["kind"] for e in data["events"]}
    assert {"contact opens", "contact closes"} <= kinds
    assert all(e["element"] == "c6" for e in data["events"])
