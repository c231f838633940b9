"""``drivetrain simulate launch | shift | tip-out`` and ``--nonlinear``: the metrics printed
as JSON agree with the API run of the same manoeuvre, ``--nonlinear`` activates the named
elements, bad names exit 2 with one line naming the flag."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from drivetrain.analysis.drivability import clunk_of
from drivetrain.cli import app
from drivetrain.simulation import GearShift, Launch, TipOut, simulate
from drivetrain.vehicles import load_vehicle

runner = CliRunner()


def _json(args: list[str]) -> dict:
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


def test_launch_json_is_the_api_run():
    metrics = _json(["simulate", "launch", "--duration", "1.5", "--json"])
    run = Launch(duration=1.5).run(load_vehicle("reference-6cyl"))
    assert metrics["clutch_energy"] == run.metrics().clutch_energy
    assert metrics["time_to_lock"] == run.time_to_lock


def test_shift_json_uses_the_clutch_with_nonlinear():
    plain = _json(["simulate", "shift", "--duration", "2", "--no-rev-match", "--json"])
    clutch = _json(["simulate", "shift", "--duration", "2", "--no-rev-match", "--nonlinear",
                    "c3", "--json"])
    # the plastic engagement takes the speed difference as an impulse, the clutch slips
    assert plain["engagement_energy_lost_J"] > 1.0
    assert abs(clutch["engagement_energy_lost_J"]) < 1e-3
    assert abs(clutch["peak_jerk"]) < abs(plain["peak_jerk"])
    car = load_vehicle("reference-6cyl").with_nonlinear_elements("c3")
    run = GearShift(vehicle_speed=5.0, torque_after=100.0, rev_match=False,
                    duration=2.0).run(car)
    assert clutch["engagement_energy_lost_J"] == pytest.approx(
        sum(s.energy_lost for s in run.switches), abs=1e-12)


def test_tip_out_with_backlash_reports_the_clunk():
    metrics = _json(["simulate", "tip-out", "--nonlinear", "c6", "--duration", "1.5", "--json"])
    assert metrics["gap_time"] > 0.0 and metrics["peak_torque"] < 0.0
    # the default element is the final-drive lash (the gap that closes), not the propshaft c5
    assert metrics["spring"] == "c6"
    api = clunk_of(simulate(load_vehicle("reference-6cyl").with_nonlinear_elements("c6"),
                            TipOut(gear=1, vehicle_speed=5.0, torque_before=100.0,
                                   torque=-45.0, duration=1.5)), "c6")
    assert metrics["torque_rate"] == pytest.approx(api.torque_rate, rel=1e-12)


def test_tip_out_without_backlash_says_so():
    metrics = _json(["simulate", "tip-out", "--duration", "0.8", "--json"])
    assert set(metrics) == {"note", "events"} and metrics["events"] == []
    assert "no element of this run has backlash" in metrics["note"]
    assert "--nonlinear c6" in metrics["note"]


@pytest.mark.parametrize("command", [["tip-in"], ["steady"], ["launch"], ["shift"],
                                     ["tip-out"]], ids=" ".join)
def test_unknown_nonlinear_element_exits_2_naming_the_flag(command):
    result = runner.invoke(app, ["simulate", *command, "--nonlinear", "c9"])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "--nonlinear" in lines[0] and "c9" in lines[0], result.output
