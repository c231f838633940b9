"""Bad input gives clear errors; a diverging run stops with the time and the state named."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.errors import ParameterError, SimulationError
from drivetrain.simulation import (
    DrivetrainModel,
    ScipySolver,
    TipIn,
    TorqueInput,
    simulate,
    steady_state,
)


def test_torque_file_without_time_column(tmp_path):
    path = tmp_path / "torque.csv"
    path.write_text("speed,torque [N*m]\n1,10\n2,20\n")
    with pytest.raises(ParameterError, match="no time column") as info:
        TorqueInput.from_file(path)
    assert str(path) in str(info.value) and "speed" in str(info.value)


def test_torque_file_with_non_monotonic_time(tmp_path):
    path = tmp_path / "torque.csv"
    path.write_text("time [s],torque [N*m]\n0.0,10\n0.1,20\n0.1,25\n0.3,30\n")
    with pytest.raises(ParameterError, match="not strictly increasing at sample 2"):
        TorqueInput.from_file(path)
    with pytest.raises(ParameterError, match="not strictly increasing"):
        TorqueInput.table([0.0, 0.2, 0.1], [1.0, 2.0, 3.0])


def test_torque_file_units_are_converted_and_wrong_units_refused(tmp_path):
    path = tmp_path / "torque.csv"
    path.write_text("time [ms],torque [kN*m]\n0,0.1\n500,0.2\n")
    tq = TorqueInput.from_file(path)
    assert np.allclose(tq.time, [0.0, 0.5]) and np.allclose(tq.values, [100.0, 200.0])
    bad = tmp_path / "bad.csv"
    bad.write_text("time,torque [m/s]\n0,1\n1,2\n")
    with pytest.raises(ParameterError, match="cannot convert the unit"):
        TorqueInput.from_file(bad)


def test_zero_speed_has_no_steady_slip(vehicle):
    model = DrivetrainModel.from_vehicle(vehicle, 1)
    with pytest.raises(ParameterError, match="slip of eq. \\(4\\) is undefined") as info:
        steady_state(model, vehicle_speed=0.0)
    assert "vehicle_speed" in str(info.value)
    with pytest.raises(ParameterError, match="exactly one"):
        steady_state(model, vehicle_speed=3.0, engine_speed=100.0)


def test_torque_the_tires_cannot_carry(vehicle):
    with pytest.raises(ParameterError, match="spin"):
        TipIn(gear=1, vehicle_speed=5.0, base_torque=300.0).prepare(vehicle)


def test_diverging_run_names_time_and_state(vehicle):
    """A torque of 1 MN*m spins everything up until a speed passes the divergence limit."""
    tip = TipIn(gear=1, vehicle_speed=5.0, torque=1e6, t_tip=0.01, rise_time=1e-3,
                duration=2.0)
    with pytest.raises(SimulationError, match=r"diverged at t = [0-9.]+ s.*offending state: "
                                              r"(speed of j\d+|twist of spring c\d)") as info:
        simulate(vehicle, tip)
    t_stop = float(str(info.value).split("t = ")[1].split(" s")[0])
    assert 0.01 < t_stop < 2.0
    with pytest.raises(SimulationError, match="offending state"):
        simulate(vehicle, TipIn(gear=1, vehicle_speed=5.0, torque=1e6, t_tip=0.01,
                                rise_time=1e-3, duration=0.5),
                 ScipySolver(max_speed=2000.0))


def test_bad_manoeuvre_values(vehicle):
    with pytest.raises(ParameterError, match="duration"):
        TipIn(gear=1, vehicle_speed=5.0, duration=0.0).prepare(vehicle)
    with pytest.raises(ParameterError, match="gear"):
        TipIn(gear=9, vehicle_speed=5.0).prepare(vehicle)
    with pytest.raises(ParameterError, match="rise_time"):
        TorqueInput.step(0.5, 10.0, 100.0, rise_time=0.0)


# -- issue 17: refused before any computation --------------------------------------------------

@pytest.mark.parametrize("nonlinear", [(), ("c2", "c3", "c6", "tire")])
def test_result_size_estimate_counts_every_stored_value(vehicle, nonlinear):
    # the estimate behind the --duration limit is exact: per output sample the dataset holds
    # its variables and the time, the solver the state vector
    from drivetrain.simulation.limits import output_bytes, values_per_sample

    car = vehicle.with_nonlinear_elements(*nonlinear) if nonlinear else vehicle
    result = simulate(car, TipIn(gear=1, vehicle_speed=5.0, duration=0.05))
    ds = result.dataset
    n = ds.sizes["time"]
    stored = sum(v.size for v in ds.data_vars.values() if "time" in v.dims) / n
    model = DrivetrainModel.from_vehicle(car, 1)
    assert values_per_sample(model) == stored + 1 + model.ny
    assert output_bytes(0.05, 1000.0, model) == n * values_per_sample(model) * 8


def test_a_result_above_the_limit_is_refused_with_the_estimate(vehicle):
    from drivetrain.simulation.limits import MAX_OUTPUT_BYTES, output_times, values_per_sample

    model = DrivetrainModel.from_vehicle(vehicle, 1)
    longest = MAX_OUTPUT_BYTES / (values_per_sample(model) * 8.0 * 1000.0)
    assert output_times(0.9 * longest, 1000.0, model).size == round(0.9 * longest * 1000) + 1
    with pytest.raises(ParameterError, match=r"key 'duration' = 1000000000.0: the result "
                                             r"would need about [0-9.]+ TiB.*limit of 1 GiB"):
        output_times(1e9, 1000.0, model)
    with pytest.raises(ParameterError, match="duration"):
        output_times(math.inf, 1000.0, model)


def test_manoeuvres_refuse_a_huge_duration_before_computing(vehicle, monkeypatch):
    from drivetrain.simulation import GearShift, Launch, TipOut, manoeuvres, shifts, solvers

    def refuse(*args, **kwargs):
        raise AssertionError("computation started")

    monkeypatch.setattr(solvers.CompiledSolver, "solve", refuse)
    monkeypatch.setattr(manoeuvres, "steady_state", refuse)
    monkeypatch.setattr(shifts, "_steady", refuse)
    for run in (lambda: TipIn(gear=1, vehicle_speed=5.0, duration=1e9).prepare(vehicle),
                lambda: TipOut(duration=1e9).prepare(vehicle),
                lambda: GearShift(duration=1e9).run(vehicle),
                lambda: Launch(duration=1e9).run(vehicle)):
        with pytest.raises(ParameterError, match="TiB"):
            run()


def test_a_tip_out_after_the_end_is_refused(vehicle):
    from drivetrain.simulation import TipOut

    with pytest.raises(ParameterError, match=r"key 't_tip' = 5.0: lies after the end of the "
                                             r"simulated time \(1 s\)"):
        TipOut(t_tip=5.0, duration=1.0).prepare(vehicle)
    with pytest.raises(ParameterError, match="t_tip.*negative"):
        TipOut(t_tip=-1.0).prepare(vehicle)


@pytest.mark.parametrize("pedal, why", [(-80.0, "must not be negative"),
                                        (1e6, "full-load torque of 400 N\\*m"),
                                        (math.nan, "must not be negative")])
def test_launch_pedal_outside_the_engine_range_is_refused(vehicle, pedal, why):
    from drivetrain.simulation import Launch

    with pytest.raises(ParameterError, match=f"pedal_torque.*{why}"):
        Launch(pedal_torque=pedal).run(vehicle)


def test_a_launch_that_ends_before_the_engagement_is_refused(vehicle):
    from drivetrain.simulation import Launch

    with pytest.raises(ParameterError, match="engagement starts at 2 s"):
        Launch(t_engage=2.0, duration=1.0).run(vehicle)


def test_spring_torque_of_an_unknown_spring_names_the_springs(tip_in):
    with pytest.raises(ParameterError, match="'c99'.*c1, c2"):
        tip_in.spring_torque("c99")


@pytest.mark.parametrize("header", ["time,torque", "time [s],torque", "time;torque"])
def test_a_torque_trace_without_unit_is_refused(tmp_path, header):
    # N*m or kN*m: a factor of 1000 that a guess must not decide
    path = tmp_path / "trace.csv"
    sep = ";" if ";" in header else ","
    path.write_text(header + "\n" + "\n".join(f"{t}{sep}{q}" for t, q in
                                              [(0, 4), (0.5, 4), (0.52, 150), (3, 150)]))
    with pytest.raises(ParameterError, match=r"key 'torque': states no unit: write it in the "
                                             r"header, e.g. 'torque \[N\*m\]'") as info:
        TorqueInput.from_file(path)
    assert str(path) in str(info.value)
