"""Engine mount and housed gear stages: hand formulas of the rocking mode, the static mount
torque by virtual work, the reference vehicle's rocking mode, the vehicle file section."""

from __future__ import annotations

import copy
import math
import tomllib
from importlib.resources import files

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.errors import ParameterError
from drivetrain.modal.analysis import modal_analysis
from drivetrain.network import Gear, Ground, Inertia, Network, NetworkError, Spring
from drivetrain.vehicles import load_vehicle
from drivetrain.vehicles.loader import vehicle_from_dict
from drivetrain.vehicles.mount import (
    REFERENCE_MOUNT,
    Mount,
    engine_torque_map,
    parse_mount,
    with_mount,
)


def reference_data() -> dict:
    path = files("drivetrain.vehicles") / "data" / "reference-6cyl.toml"
    return tomllib.loads(path.read_text())


MOUNT_SECTION = {"block_inertia": "10 kg*m^2", "roll_stiffness": "43.5 kN*m/rad",
                 "roll_damping": "66 N*m*s/rad", "housed": ["u3"]}


# -- housed gear kinematics ---------------------------------------------------------------------
@settings(max_examples=30, deadline=None)
@given(ratio=st.floats(0.3, 6.0).filter(lambda r: abs(r - 1) > 1e-3), j_b=st.floats(0.5, 30.0),
       j_in=st.floats(0.01, 2.0), k=st.floats(1e3, 1e5))
def test_housed_stage_refers_its_input_inertia_to_the_housing(ratio, j_b, j_in, k):
    # output held: phi_in - phi_h = i (0 - phi_h) -> phi_in = (1 - i) phi_h, so the input inertia
    # adds (1 - i)^2 j_in to the block (kinetic energy), f = sqrt(k / (j_b + (1 - i)^2 j_in))
    net = Network([Inertia("block", j_b), Inertia("j_in", j_in), Ground("out"),
                   Gear("u", "j_in", "out", ratio, housing="block"),
                   Spring("mount", "block", "ground", k)])
    assert net.n_dofs == 1
    m = modal_analysis(net)
    expected = math.sqrt(k / (j_b + (1 - ratio) ** 2 * j_in)) / (2 * math.pi)
    assert m.frequencies_hz[0] == pytest.approx(expected, rel=1e-10)


def test_housing_on_ground_is_the_plain_gear():
    parts = [Inertia("a", 1.0), Inertia("b", 2.0), Spring("c", "b", "ground", 50.0)]
    plain = Network([*parts, Gear("u", "a", "b", 3.0)])
    grounded = Network([*parts, Gear("u", "a", "b", 3.0, housing="ground")])
    np.testing.assert_array_equal(plain.kinematics, grounded.kinematics)
    # and a rotating housing gives other kinematics (the memo keys on the housing)
    housed = Network([*parts, Inertia("h", 1.0), Spring("m", "h", "ground", 10.0),
                      Gear("u", "a", "b", 3.0, housing="h")])
    # a - h = 3 (b - h): the housing angle is h = (3 b - a) / 2 with a and b the coordinates
    assert housed.dofs == ("a", "b")
    np.testing.assert_array_equal(housed.node_map("h"), [-0.5, 1.5])


def test_gear_housed_in_its_own_shaft_is_refused():
    with pytest.raises(NetworkError, match="housed in its own shaft"):
        Network([Inertia("a", 1.0), Gear("u", "a", "b", 2.0, housing="b")])


# -- the reference vehicle with a mount ---------------------------------------------------------
@pytest.fixture(scope="module")
def mounted():
    data = reference_data()
    data["mount"] = dict(MOUNT_SECTION)
    return vehicle_from_dict(data, source="mounted.toml")


def test_without_a_mount_section_nothing_changes():
    car = load_vehicle("reference-6cyl")
    assert car.mount is None
    net = car.network(1)
    assert "block" not in net.nodes and all(not g.housing for g in net.gears)


def test_file_section_equals_the_reference_mount(mounted):
    m = mounted.mount
    assert (m.block_inertia, m.roll_stiffness, m.roll_damping, m.housed) == (
        REFERENCE_MOUNT.block_inertia, REFERENCE_MOUNT.roll_stiffness,
        REFERENCE_MOUNT.roll_damping, REFERENCE_MOUNT.housed)
    again = with_mount(load_vehicle("reference-6cyl"), REFERENCE_MOUNT)
    np.testing.assert_array_equal(again.simplified(1).stiffness_matrix(),
                                  mounted.simplified(1).stiffness_matrix())


@pytest.mark.parametrize("gear", [1, 3, 6])
def test_rocking_mode_with_the_crank_locked_is_the_hand_formula(gear):
    # no stage housed: with the crank locked only the mount holds the block, whatever the
    # drivetrain does; a mode at sqrt(k / J) carries all its kinetic energy in the block
    k, j = 43.5e3, 10.0
    car = with_mount(load_vehicle("reference-6cyl"), Mount(j, k, 66.0))
    net = car.simplified(gear).grounded(["j2"])
    m = modal_analysis(net)
    kappa = m.dataset["kappa"].sel(inertia="block").values
    mode = int(np.argmax(kappa))
    assert kappa[mode] == pytest.approx(1.0, abs=1e-12)
    assert m.frequencies_hz[mode] == pytest.approx(math.sqrt(k / j) / (2 * math.pi), rel=1e-12)
    assert REFERENCE_MOUNT.rocking_frequency == pytest.approx(10.497, abs=1e-3)


@pytest.mark.parametrize("gear", [1, 2, 5])
def test_reference_with_a_mount_rocks_at_10_to_12_hz(mounted, gear):
    m = modal_analysis(mounted, gear)
    kappa = m.dataset["kappa"].sel(inertia="block").values
    mode = int(np.argmax(kappa))
    assert kappa[mode] > 0.9
    assert 10.0 <= m.frequencies_hz[mode] <= 12.0
    # the coupling to the drivetrain moves it by a few per cent from the hand formula
    assert m.frequencies_hz[mode] == pytest.approx(REFERENCE_MOUNT.rocking_frequency, rel=0.08)
    # shuffle stays shuffle (mode 1, within 0.1 Hz of the unmounted chain)
    plain = modal_analysis(load_vehicle("reference-6cyl"), gear)
    assert m.frequencies_hz[0] == pytest.approx(plain.frequencies_hz[0], abs=0.1)


@pytest.mark.parametrize("gear", [1, 4])
def test_static_mount_torque_is_the_reaction_of_the_housed_stage(mounted, gear):
    # rims held, engine torque T between crank and block. Torques on the block: the engine's
    # reaction -T and the housed gearbox's (1 - i) T (input torque T); equilibrium with the mount
    # torque tau_m acting -tau_m on the block: tau_m = -i T = -(propshaft torque).
    net = mounted.simplified(gear)
    torque = 250.0
    k_eng = engine_torque_map(net, mounted.engine.torque_node, "block")
    q = np.linalg.solve(net.stiffness_matrix(), k_eng * torque)
    tau = dict(zip(net.spring_names, net.spring_torques(q), strict=True))
    ratio = mounted.value_in_gear("u3", gear)
    assert tau["mount"] == pytest.approx(-ratio * torque, rel=1e-9)
    assert tau["c5"] == pytest.approx(ratio * torque, rel=1e-9)
    assert tau["c2"] == pytest.approx(torque, rel=1e-9)  # the DMF carries the engine torque
    # the block's balance term by term: engine reaction, stage reaction (1 - i) tau_in, mount
    assert tau["c4"] == pytest.approx(ratio * tau["c3"], rel=1e-12)
    assert -torque + (1 - ratio) * tau["c3"] - tau["mount"] == pytest.approx(0.0, abs=1e-8)


def test_without_reaction_the_block_carries_only_the_stage_reaction(mounted):
    net = mounted.simplified(1)
    k = engine_torque_map(net, "j2", None)
    q = np.linalg.solve(net.stiffness_matrix(), 100.0 * k)
    tau = dict(zip(net.spring_names, net.spring_torques(q), strict=True))
    assert tau["mount"] == pytest.approx(-(mounted.value_in_gear("u3", 1) - 1) * 100.0, rel=1e-9)


# -- the file section ---------------------------------------------------------------------------
@pytest.mark.parametrize(("change", "key", "message"), [
    ({"stiff": "1 N*m/rad"}, "mount.stiff", "unknown key"),
    ({"roll_stiffness": None}, "mount.roll_stiffness", "required"),
    ({"block_inertia": "10 kg"}, "mount.block_inertia", "wrong dimension"),
    ({"block_inertia": "-1 kg*m^2"}, "mount.block_inertia", "must be positive"),
    ({"housed": ["u9"]}, "mount.housed", "names no gear stage"),
    ({"housed": "u3"}, "mount.housed", "list of gear names"),
    ({"node": "j3"}, "mount.node", "new element name"),
    ({"spring": "block"}, "mount.spring", "different names"),
])
def test_bad_mount_sections_name_file_and_key(change, key, message):
    section = dict(MOUNT_SECTION)
    for k, v in change.items():
        if v is None:
            section.pop(k)
        else:
            section[k] = v
    data = reference_data()
    data["mount"] = section
    with pytest.raises(ParameterError, match=message) as info:
        vehicle_from_dict(data, source="bad.toml")
    assert info.value.key == key and "bad.toml" in str(info.value)


def test_parse_without_section_is_none_and_with_mount_checks():
    assert parse_mount(None) is None
    car = load_vehicle("reference-6cyl")
    with pytest.raises(ParameterError, match="names no gear stage"):
        with_mount(car, Mount(1.0, 1.0, housed=("u7",)))
    with pytest.raises(ParameterError, match="new element name"):
        with_mount(car, Mount(1.0, 1.0, housed=("u3",), node="j2"))
    assert with_mount(with_mount(car, REFERENCE_MOUNT), None).mount is None


def test_reference_mount_copy_is_independent():
    data = reference_data()
    before = copy.deepcopy(data)
    data["mount"] = dict(MOUNT_SECTION)
    vehicle_from_dict(data, source="x.toml")
    assert "mount" not in before


def test_mount_values_are_parameters_of_the_vehicle(mounted):
    # block, mount and mount.damping are named parameters: modifications reach them. Doubling
    # the roll stiffness raises the (nearly decoupled, 5th gear) rocking mode by sqrt(2)
    assert (mounted["block"], mounted["mount"], mounted["mount.damping"]) == (10.0, 43.5e3, 66.0)
    stiff = mounted.modify("mount*=2")
    f0 = modal_analysis(mounted, 5).frequencies_hz
    f1 = modal_analysis(stiff, 5).frequencies_hz
    k0 = int(np.argmin(np.abs(f0 - 10.5)))
    k1 = int(np.argmin(np.abs(f1 - 10.5 * math.sqrt(2))))
    assert f1[k1] / f0[k0] == pytest.approx(math.sqrt(2), rel=2e-3)
    assert stiff.network(1).element("mount").stiffness == 87e3
    with pytest.raises(ParameterError, match="must be positive"):
        mounted.with_values({"block": -1.0})
    plain = with_mount(mounted, None)
    assert "mount" not in plain.info and "block" not in plain.values and plain.mount is None


def test_the_model_of_a_mounted_vehicle_reacts_on_the_block(mounted):
    """``from_vehicle`` puts the reaction on the block (virtual work of the torque pair:
    ``k_e = K[crank] - K[block]``), and every derived model keeps it."""
    from drivetrain.simulation import DrivetrainModel

    model = DrivetrainModel.from_vehicle(mounted, 2)
    net = model.network
    expected = net.node_map("j2") - net.node_map("block")
    assert np.array_equal(model.k_eng, expected)
    assert model.reaction_node == "block" and model.attrs["mount"] == "block"
    assert np.array_equal(model.with_grade(0.05).k_eng, expected)
    assert np.array_equal(model.with_network(net).k_eng, expected)
    fixed = DrivetrainModel.from_vehicle(mounted, 2, rims="fixed")
    assert np.array_equal(fixed.k_eng, fixed.network.node_map("j2")
                          - fixed.network.node_map("block"))
    # without a mount nothing changes
    plain = DrivetrainModel.from_vehicle(with_mount(mounted, None), 2)
    assert plain.reaction_node is None
    assert np.array_equal(plain.k_eng, plain.network.node_map("j2"))


def test_a_derived_model_keeps_the_tire_relaxation():
    from drivetrain.simulation import DrivetrainModel

    car = load_vehicle("reference-6cyl").with_nonlinear_elements()
    model = DrivetrainModel.from_vehicle(car, 1)
    assert model.relaxation[0] > 0.0 and model.nu == 2
    for derived in (model.with_grade(0.1), model.with_network(model.network)):
        assert derived.relaxation == model.relaxation and derived.nu == 2
        assert derived.state_names == model.state_names
