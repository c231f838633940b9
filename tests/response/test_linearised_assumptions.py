"""The linearised boundary of the forced response linearises what the simulation simulates: the
engine torque acts as in the time simulation (with a mount: between crank and block, the virtual
work of the torque pair) and the non-linear elements enter in a stated state."""

import numpy as np

from drivetrain.response import linearised_system
from drivetrain.vehicles import load_vehicle
from drivetrain.vehicles.mount import REFERENCE_MOUNT, with_mount


def test_the_input_of_a_mounted_vehicle_is_the_torque_pair():
    car = with_mount(load_vehicle("reference-6cyl"), REFERENCE_MOUNT)
    system = linearised_system(car, 3, rpm_nodes=[1500])
    model = system.model
    net = model.network
    pair = net.node_map("j2") - net.node_map(REFERENCE_MOUNT.node)
    _, ws, _ = model.slices()
    assert np.allclose(system.input[ws], model.minv @ pair, rtol=0, atol=1e-12)
    # an excitation at another node is that node's map alone
    other = linearised_system(car, 3, node="j1", rpm_nodes=[1500])
    assert np.allclose(other.input[ws], model.minv @ net.node_map("j1"), rtol=0, atol=1e-12)


def test_the_assumed_states_of_the_non_linear_elements_are_stated():
    plain = linearised_system(load_vehicle("reference-6cyl"), 5, rpm_nodes=[1000])
    assert plain.attrs["assumed_states"] == "all springs linear"
    car = load_vehicle("reference-6cyl").with_nonlinear_elements()
    system = linearised_system(car, 5, rpm_nodes=[1000, 2000])
    text = system.attrs["assumed_states"]
    for name, state in (("c3", "clutch locked"), ("c6", "backlash contact engaged")):
        assert f"{name}: " in text and state in text
    # driving at road load the final-drive flanks are in contact and the clutch locked
    assert system.attrs["not_linearisable"] == "none"


def test_locked_clutch_and_engaged_lash_linearise_to_the_linear_chain():
    """Locked, the clutch's series spring (c3) carries the twist of the linear spring; in
    contact, the lash is a shift of the twist only: the oscillatory eigenvalues are the linear
    model's (the clutch deflection adds a zero eigenvalue, nothing else)."""
    car = load_vehicle("reference-6cyl")
    lam = np.linalg.eigvals(linearised_system(car, 5, rpm_nodes=[1000]).jacobians[0])
    nl = car.with_nonlinear_elements("c3", "c6")
    lam_nl = np.linalg.eigvals(linearised_system(nl, 5, rpm_nodes=[1000]).jacobians[0])
    osc = np.sort_complex(lam[lam.imag > 1e-6])
    osc_nl = np.sort_complex(lam_nl[lam_nl.imag > 1e-6])
    assert osc_nl.size == osc.size
    assert np.allclose(osc_nl, osc, rtol=1e-7)
