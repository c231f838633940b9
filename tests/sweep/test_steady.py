"""The steady-periodic evaluation (``kind = "steady"``): per sample the same number as a direct
simulation of the same variant, the linear frequency-domain model for a small sinusoidal drive,
the engine-model drive as the paper's cyclic-irregularity verification, and one-line errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.sweep import run
from drivetrain.sweep.evaluate import Problem
from drivetrain.sweep.spec import load_spec
from drivetrain.vehicles import load_vehicle

RPM = math.pi / 30.0
SINE = {"kind": "steady", "gear": 5, "speed": "1000 rpm", "order": 1.5,
        "amplitude": "5 N*m", "mean_torque": "100 N*m", "element": "c7",
        "duration": 3.0, "settle": 2.0}


def _spec(evaluation: dict, samples: int = 3) -> dict:
    return {"vehicle": "reference-6cyl", "seed": 4,
            "design": {"method": "montecarlo", "samples": samples, "chunk": 2},
            "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.15},
                           "c2": {"dist": "lognormal", "rel_sd": 0.15}},
            "evaluate": [evaluation]}


def _variant(result, i: int):
    """The sample's vehicle built here from its log factors (not through the sweep code)."""
    base = load_vehicle("reference-6cyl")
    x = result.dataset["log_factor"].values[i]
    return base.with_values({"c4": base.get("c4") * math.exp(float(x[0])),
                             "c2": base.get("c2") * math.exp(float(x[1]))})


@pytest.fixture(scope="module")
def sine_sweep():
    return run(_spec(SINE), workers=1)


def test_each_sample_equals_a_direct_simulation(sine_sweep):
    from drivetrain.simulation import SteadyPeriodic, TorqueInput, simulate

    omega = 1000 * RPM
    torque = TorqueInput.harmonic(100.0, omega, {1.5: 5.0})
    amp = sine_sweep.values("steady")
    assert amp.shape == (3,) and not sine_sweep.errors
    for i in range(3):
        direct = simulate(_variant(sine_sweep, i),
                          SteadyPeriodic(gear=5, engine_speed=omega, torque=torque,
                                         duration=3.0, settle=2.0))
        assert amp[i] == float(direct.amplitude().sel(spring="c7"))  # bit for bit


def test_small_sinusoidal_drive_agrees_with_the_forced_response(sine_sweep):
    # an independent frequency-domain model: the full model linearised about steady driving at
    # the same mean torque, the complex harmonic response to 5 N*m of order 1.5 at 1000 rpm
    from drivetrain.response import forced_response

    amp = sine_sweep.values("steady")
    for i in range(3):
        fr = forced_response(_variant(sine_sweep, i), [5], orders=[1.5], excitation="5 N*m",
                             damping="elements", rpm=[1000.0], boundary="linearised",
                             operating_torque=100.0, operating_rpm=[1000.0], refine=False,
                             superpose=False)
        linear = float(fr.dataset["torque_amplitude"].sel(spring="c7").values.ravel()[0])
        assert amp[i] == pytest.approx(linear, rel=0.02)
    # the scatter of c2 and c4 moves the amplitude by more than the tolerance (not a constant)
    assert np.ptp(amp) > 0.04 * np.mean(amp)


def test_engine_drive_equals_the_cyclic_irregularity_verification():
    from drivetrain.engine import load_engine
    from drivetrain.methodology.verification import verify_cyclic_irregularity

    ev = {"kind": "steady", "gear": 5, "speed": "1000 rpm", "engine": "three-cylinder",
          "pedal": 1.0, "element": "c7", "duration": 1.5, "settle": 1.0}
    sweep = run(_spec(ev, samples=1), workers=1)
    car = _variant(sweep, 0)
    reference = verify_cyclic_irregularity(car, load_engine("three-cylinder"),
                                           variants={"sample": car}, gear=5,
                                           engine_speed_rpm=1000.0, pedal=1.0, shaft="c7",
                                           duration=1.5, settle=1.0)
    expected = float(reference.dataset["amplitude"].sel(variant="sample", spring="c7"))
    assert sweep.values("steady")[0] == expected
    assert expected > 10.0  # the firing pulses of full load, not a trickle


@pytest.mark.parametrize(("change", "key"), [
    ({"element": "c99"}, "evaluate.0.element"),
    ({"speed": "1000 kg"}, "evaluate.0.speed"),
    ({"speed": "-5 rpm"}, "evaluate.0.speed"),
    ({"amplitude": "5 m"}, "evaluate.0.amplitude"),
    ({"amplitude": None}, "evaluate.0.amplitude"),
    ({"order": None}, "evaluate.0.order"),
    ({"order": 1.3}, "evaluate.0.order"),
    ({"engine": "three-cylinder"}, "evaluate.0.engine"),
    ({"order": None, "amplitude": None, "engine": "nine-cylinder"}, "evaluate.0.engine"),
    ({"settle": 3.0}, "evaluate.0.settle"),
    ({"pedal": 1.5}, "evaluate.0.pedal"),
    ({"gear": 9}, "evaluate.0.gear"),
    ({"torque": "5 N*m"}, "evaluate.0.torque"),
])
def test_bad_steady_input_names_the_key(change, key):
    ev = {k: v for k, v in (SINE | change).items() if v is not None}
    with pytest.raises(ParameterError) as err:
        Problem(load_spec(_spec(ev)))
    text = str(err.value)
    assert f"'{key}" in text and "\n" not in text


def test_engine_drive_in_a_pool_equals_this_process():
    # every worker runs the engine model itself: the drive, and so every sample, must not
    # depend on the process (spawned workers, the engine's compiled kernel loaded from cache)
    ev = {"kind": "steady", "engine": "three-cylinder", "pedal": 0.5, "duration": 1.0,
          "settle": 0.5, "sample_rate": 2000.0}
    spec = _spec(ev, samples=4)
    serial, pooled = run(spec, workers=1), run(spec, workers=2)
    assert not serial.errors
    assert np.array_equal(serial.values("steady"), pooled.values("steady"))
