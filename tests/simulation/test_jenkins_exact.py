"""The exact Jenkins element (a Kelvin-Voigt spring in series with a massless Coulomb slider),
the energy ledger and the prescribed-motion driver, against closed forms and conservation:

* the hysteresis loop of an imposed sinusoidal twist, ``4 T_f (A - T_f / k_f)`` (Pust, Pesek,
  Radolfova, Eng. Mech. 18 (2011) 203; the parameters of issue 21: 1.350 J, not 4 T_f A);
* the breakaway jump of an undamped series spring, ``(T_s^2 - T_k^2) / (2 k_f)``, booked as
  slider dissipation;
* input work = stored energy + every dissipation, to 1e-6 of the input work, with 200
  breakaways of a damped series spring, a clutch switching stick/slip at 400 Hz and a launch;
  the dissipation never falls between two output instants.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.network import Friction, Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel, TorqueInput
from drivetrain.simulation.driver import PrescribedMotion
from drivetrain.simulation.reference import ReferenceRHS
from drivetrain.simulation.result import SimulationResult

METHODS = ("rk43", "dopri5")
ZERO = TorqueInput.constant(0.0)


def _tight(method: str = "rk43") -> CompiledSolver:
    return CompiledSolver(method=method, rtol=1e-10, atol_torque=1e-9, atol_speed=1e-10)


def _ledger(model: DrivetrainModel, y: np.ndarray) -> dict[str, np.ndarray]:
    names = model.state_names
    return {name: y[:, names.index(name)] for name in model.ledger_names}


def _balance(model: DrivetrainModel, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(input work, input work - change of energy - every dissipation)`` per sample."""
    led = _ledger(model, y)
    energy = model.energy(y)
    spent = sum(v for k, v in led.items() if k != "work_input")
    return led["work_input"], led["work_input"] - (energy - energy[0]) - spent


def _rig(stiffness: float, damping: float, capacity: float, ratio: float,
         motion: PrescribedMotion) -> DrivetrainModel:
    """The clutch between the driven node ``d`` and ground: its twist is the imposed angle
    (a light dummy oscillator gives the model a coordinate for the engine-torque node)."""
    net = Network([Inertia("x", 1.0), Spring("s", "x", "ground", 100.0), Inertia("d", 1.0),
                   Spring("clutch", "d", "ground", stiffness, damping,
                          friction=Friction(capacity=(capacity,), static_ratio=ratio))])
    return DrivetrainModel(net, "x", driver=motion)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("damping", [0.0, 2.0])
def test_imposed_sinusoidal_twist_encloses_the_jenkins_loop(method, damping):
    k_f, t_f, a, f = 2000.0, 15.0, 0.03, 1.0
    model = _rig(k_f, damping, t_f, 1.0, PrescribedMotion.sinusoid("d", a, f, points=20001))
    t = np.linspace(0.0, 3.0 / f, 3001)
    out = _tight(method).solve(model, model.state(), ZERO, t)
    res = SimulationResult.from_output(model, out, ZERO)
    ds = res.dataset
    # the twist is the imposed angle: the integral of the speed table, exact to the
    # trapezoid's A (Omega dt)^2 / 8 = 1.5e-9 rad
    np.testing.assert_allclose(ds["twist"].sel(spring="clutch").values,
                               a * np.sin(2 * math.pi * f * t), atol=3e-9)
    # the driver's reaction is the element torque
    np.testing.assert_allclose(ds["driver_reaction"].values,
                               res.spring_torque("clutch"), rtol=1e-12, atol=1e-12)
    area = 4.0 * t_f * (a - t_f / k_f)
    assert area == pytest.approx(1.350, abs=1e-12)
    slider = ds["slider_dissipation"].sel(friction_spring="clutch").values
    # steady loop from the second period on: the slider takes the loop's area
    assert slider[2000] - slider[1000] == pytest.approx(area, rel=1e-7)
    if damping == 0.0:
        work = ds["input_work"].values
        assert work[2000] - work[1000] == pytest.approx(area, rel=1e-7)
    # the torque never exceeds the capacity (slipping it is the capacity, stuck below it)
    assert np.max(np.abs(res.spring_torque("clutch"))) <= t_f * (1 + 1e-9)
    kinds = set(ds["event_kind"].values)
    assert kinds == {"stick", "slip"}


@pytest.mark.parametrize("method", METHODS)
def test_breakaway_jump_is_slider_dissipation(method):
    # constant twist rate from rest, undamped series spring: stuck until k z = T_s, then the
    # massless slider jumps (the spring unloads from T_s to T_k at once) and slides
    k_f, t_k, ratio, om = 2000.0, 12.0, 1.5, 0.2
    t_s = ratio * t_k
    model = _rig(k_f, 0.0, t_k, ratio, PrescribedMotion.speed_table("d", [0.0], [om]))
    t_b = t_s / (k_f * om)
    t = np.array([0.0, 0.5 * t_b, t_b * (1 - 1e-9), t_b * (1 + 1e-9), 2 * t_b, 3 * t_b])
    out = _tight(method).solve(model, model.state(), ZERO, t)
    led = _ledger(model, out.y)
    slider = led["dissipation_slider_clutch"]
    jump = (t_s**2 - t_k**2) / (2 * k_f)
    np.testing.assert_allclose(slider[:3], 0.0, atol=1e-12)
    expected = jump + t_k * om * (t[3:] - t_b)
    np.testing.assert_allclose(slider[3:], expected, rtol=1e-9)
    np.testing.assert_allclose(out.event_times, [t_b], rtol=1e-10)
    _, balance = _balance(model, out.y)
    np.testing.assert_allclose(balance, 0.0, atol=1e-9 * t_s**2 / k_f)


def _pulled_mass(damping: float) -> DrivetrainModel:
    """A unit mass pulled at 0.05 rad/s through a spring (k = 100) by a driven node, rubbing
    on ground through a Jenkins element (series spring 1e4 N*m/rad, static 10, kinetic 8)."""
    net = Network([Inertia("mass", 1.0), Inertia("d", 1.0),
                   Spring("pull", "d", "mass", 100.0),
                   Spring("rub", "mass", "ground", 1e4, damping,
                          friction=Friction(capacity=(8.0,), static_ratio=10.0 / 8.0))])
    return DrivetrainModel(net, "mass",
                           driver=PrescribedMotion.speed_table("d", [0.0], [0.05]))


@pytest.mark.parametrize("damping", [20.0, 200.0])
def test_energy_balance_over_200_breakaways(damping):
    # (undamped, the ringing of the stuck series spring sets this mass into steady sliding
    # after two cycles: the undamped jumps are checked above and at 400 Hz below)
    model = _pulled_mass(damping)
    # one stick-slip cycle lasts t_slip + t_stick = 0.363 + 0.80 s (test_friction_elements)
    t = np.linspace(0.0, 240.0, 48001)
    out = _tight().solve(model, model.state(), ZERO, t)
    kinds = [k for _, k in out.event_codes]
    breakaways = kinds.count(4)
    assert breakaways >= 200
    work, balance = _balance(model, out.y)
    assert work[-1] > 30.0
    assert np.max(np.abs(balance)) <= 1e-6 * work[-1]
    # no switch adds energy: the dissipation (input work - change of energy) never falls
    # (tolerance: the balance's own integration error, 1e-8 of the input work here)
    energy = model.energy(out.y)
    dissipation = work - (energy - energy[0])
    assert np.min(np.diff(dissipation)) >= -1e-8 * work[-1]


@pytest.mark.parametrize("damping", [0.0, 20.0])
@pytest.mark.parametrize("method", METHODS)
def test_a_clutch_switching_at_400_hz_closes_its_energy_balance(method, damping):
    # an engine inertia driven at 400 Hz through a stiff clutch (its locked mode at 870 Hz,
    # so it carries 2/3 of the torque, above its static capacity at the peaks) into a sprung
    # load: it sticks and slips twice in every cycle
    f = 400.0
    net = Network([Inertia("e", 0.05), Inertia("g", 0.1),
                   Spring("clutch", "e", "g", 1e6, damping,
                          friction=Friction(capacity=(60.0,), static_ratio=1.2)),
                   Spring("shaft", "g", "ground", 5e3, 2.0)])
    model = DrivetrainModel(net, "e")
    tt = np.linspace(0.0, 1.0 / f, 201)[:-1]
    torque = TorqueInput.table(tt, 300.0 * np.sin(2 * math.pi * f * tt), period=1.0 / f)
    t = np.linspace(0.0, 0.1, 4001)
    out = _tight(method).solve(model, model.state(), torque, t)
    kinds = [k for _, k in out.event_codes]
    assert kinds.count(3) >= 0.1 * f and kinds.count(4) >= 0.1 * f  # >= a lock, a slip a cycle
    work, balance = _balance(model, out.y)
    scale = np.max(np.abs(work))
    assert np.max(np.abs(balance)) <= 1e-6 * scale
    energy = model.energy(out.y)
    dissipation = work - (energy - energy[0])
    assert np.min(np.diff(dissipation)) >= -1e-8 * scale


def test_launch_energy_balance_and_slider_dissipation():
    from drivetrain.simulation.launch import Launch
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    solver = CompiledSolver(rtol=1e-9, atol_torque=1e-6, atol_speed=1e-9)
    run = Launch(duration=1.5, sample_rate=4000.0).run(car, solver)
    model = run.result.model
    ds = run.result.dataset
    work = ds["input_work"].values
    energy = ds["energy"].values
    spent = (ds["damper_dissipation"].values + ds["external_dissipation"].values
             + ds["slider_dissipation"].sum("friction_spring").values
             + ds["series_damper_dissipation"].sum("friction_spring").values)
    balance = work - (energy - energy[0]) - spent
    assert work[-1] > 5000.0
    assert np.max(np.abs(balance)) <= 1e-6 * work[-1]
    # the slider's dissipation is what the clutch metric integrates (T ds/dt) - the spring's
    # load at the lock stays in the stored energy, not in the slider
    slider = ds["slider_dissipation"].sel(friction_spring="c3").values[-1]
    clutch = run.metrics().clutch_energy
    t = run.result.time
    # tolerance: the trapezoid of T ds/dt at 4 kHz (the capacity ramp's kinks, the lock)
    assert clutch == pytest.approx(slider, rel=1e-4)
    locked = ds["friction_state"].sel(friction_spring="c3").values == 2
    first = int(np.flatnonzero(locked)[0])
    assert t[first] > 0.2 and model.n_led == 3 + 2 * model.n_fric


def test_kernel_and_reference_agree_with_a_driver_and_the_ledger():
    rng = np.random.default_rng(11)
    angle = (-0.5, -0.2, 0.0, 0.2, 0.5)
    torque_curve = (-600.0, -168.88, 0.0, 168.88, 600.0)
    net = Network([Inertia("p", 0.1), Inertia("s", 0.2), Inertia("d", 1.0),
                   Spring("dmf", "p", "s", 844.4, 1.5, curve_angle=angle,
                          curve_torque=torque_curve,
                          friction=Friction(capacity=(20.0,), series=False, stiffness=4000.0,
                                            kappa=1e-4, speed_node="p")),
                   Spring("clutch", "s", "d", 2e4, 3.0,
                          friction=Friction(capacity=(0.0, 300.0), times=(0.0, 1.0),
                                            static_ratio=1.3)),
                   Spring("k", "d", "p", 500.0, 1.0, lash=0.02)])
    motion = PrescribedMotion.speed_table("d", [0.0, 1.0, 2.0], [5.0, -3.0, 4.0])
    model = DrivetrainModel(net, "p", driver=motion)
    torque = TorqueInput.constant(50.0)
    for _ in range(30):
        y = rng.standard_normal(model.ny) * np.r_[[0.3] * model.m, [50.0] * model.n, [0.0],
                                                   [1e-3] * model.n_fric, [1.0] * model.n_led]
        modes = np.r_[rng.integers(-1, 2, model.n_lash + model.n_fric),
                      rng.integers(0, 4, model.n_curve)]
        t = float(rng.uniform(0.0, 1.5))
        fast = model.rhs(t, y, torque, modes)
        slow = ReferenceRHS(model, torque, modes)(t, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-9)


def test_states_by_name_and_bad_names():
    model = _pulled_mass(0.0)
    y = model.state(twist={"pull": 0.02, "rub": 1e-3}, speed={"mass": 0.5},
                    slider={"rub": 2e-4})
    names = model.state_names
    assert y[names.index("twist_pull")] == 0.02
    assert y[names.index("deflection_rub")] == pytest.approx(8e-4)
    assert y[names.index("speed_mass")] == 0.5
    with pytest.raises(ParameterError, match="twist"):
        model.state(twist={"nope": 1.0})
    with pytest.raises(ParameterError, match="slider"):
        model.state(slider={"pull": 0.0})
    with pytest.raises(ParameterError, match="driver"):
        PrescribedMotion.speed_table("d", [0.0, 0.0], [1.0, 2.0])
