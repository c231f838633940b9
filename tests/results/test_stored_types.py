"""Every type registered for result files round-trips exactly through the state codec, and the
instances below cover every registered type (a type added to the registry needs an instance
here). Decoding uses the registry only (:mod:`drivetrain.stored`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from drivetrain import stored
from drivetrain.results import decode_state, encode_state


def _tags(value, out: set[str]) -> set[str]:
    if isinstance(value, list):
        for v in value:
            _tags(v, out)
    elif isinstance(value, dict):
        for tag in ("__object__", "__dataclass__"):
            if tag in value:
                out.add(value[tag])
        for v in value.values():
            _tags(v, out)
    return out


@pytest.fixture(scope="module")
def instances() -> list:
    from drivetrain.engine import three_cylinder
    from drivetrain.methodology.groups import groups_from
    from drivetrain.methodology.measures import Measure
    from drivetrain.methodology.use_cases import resolve_use_cases, select_use_cases
    from drivetrain.network import Friction, Ground
    from drivetrain.response.damping import parse_damping
    from drivetrain.response.excitation import (
        EngineExcitation,
        FlatExcitation,
        TableExcitation,
    )
    from drivetrain.response.system import chain_system, linearised_system
    from drivetrain.simulation.model import DrivetrainModel
    from drivetrain.vehicles import load_vehicle
    from drivetrain.vehicles.brakes import Brakes
    from drivetrain.vehicles.embedded import EmbeddedVehicle
    from drivetrain.vehicles.mount import REFERENCE_MOUNT, with_mount

    car = load_vehicle("reference-6cyl")
    engine = three_cylinder()
    groups = tuple(groups_from(car, ["c2", "c7+c8"]))
    rpm = np.array([1000.0, 3000.0])
    return [
        car, with_mount(car, REFERENCE_MOUNT), car.chassis, car.tire, EmbeddedVehicle.of(car),
        Brakes(max_torque=1500.0, pad_stiffness=2e5, rims=("wheel_l",)),
        Friction(capacity=(120.0, 80.0), times=(0.0, 0.5)), Ground("j1"),
        DrivetrainModel.from_vehicle(car, 2), engine,
        parse_damping("zeta=0.05"), FlatExcitation(100.0),
        TableExcitation({3.0: (rpm, np.array([50.0, 80.0]), np.array([0.0, 0.3]))}, "table"),
        EngineExcitation(engine, grid_rpm=(1000.0, 2000.0)),
        chain_system(car, 5), linearised_system(car, 2, rpm_nodes=[2000.0]),
        groups, Measure(groups, (0.1, -0.2), 1.5, (2.5,), (2.6,), (2.61,), (1,)),
        resolve_use_cases(car, select_use_cases(car, None)),
    ]


def test_every_registered_type_round_trips_exactly(instances):
    covered: set[str] = set()
    for value in instances:
        text = encode_state(value)
        back = decode_state(text)
        assert type(back) is type(value)
        assert encode_state(back) == text  # the same data, bit for bit
        _tags(json.loads(text), covered)
    assert covered == set(stored.all_registered())


def test_frozen_values_come_back_equal(instances):
    """Frozen dataclasses compare by value (those without arrays, which compare element-wise)."""
    compared = 0
    for value in instances:
        text = encode_state(value)
        frozen = getattr(getattr(type(value), "__dataclass_params__", None), "frozen", False)
        if frozen and "__ndarray__" not in text:
            assert decode_state(text) == value
            compared += 1
    assert compared >= 8
