"""A gearbox rattle rig driven by the exact harmonic driver: the input gear turns at a mean speed
with the firing order's fluctuation, a loose gear sits on it through the backlash of the mesh
and is braked by a constant drag torque (churning and bearing drag, taken constant as in the
rattle literature).

Closed form (rigid mesh; the rattle criterion of Fujimoto & Kizuka, SAE 2003-01-1733, and Singh,
Xie & Comparin, J. Sound Vib. 130 (1989) 487): in contact the loose gear follows the input,
``w(t) = W + A Omega cos(Omega t)``, so the mesh must carry ``T(t) = J dw/dt + T_d = T_d - J A
Omega^2 sin(Omega t)``. It reaches zero, and the gear lifts off, only when the amplitude exceeds
the threshold ``A* = T_d / (J Omega^2)``: below it the contact never opens, above it opens in
every period, first at ``sin(Omega t) = A* / A``. The mesh is stiff (``(Omega / w_n)^2 = 0.35 %``),
so the rigid-mesh threshold holds to well within the +-10 % margins tested.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.errors import ParameterError
from drivetrain.network import Inertia, Network, Spring
from drivetrain.simulation import CompiledSolver, DrivetrainModel, TorqueInput
from drivetrain.simulation.driver import PrescribedMotion
from drivetrain.simulation.reference import ReferenceRHS
from drivetrain.simulation.result import SimulationResult

J, T_DRAG, W = 0.01, 0.2, 100.0             # loose gear [kg m^2], drag [N m], speed [rad/s]
K_MESH, LASH = 1e5, 2e-3                    # mesh stiffness [N m/rad], backlash [rad]
D_MESH = 2 * 0.05 * math.sqrt(K_MESH * J)  # 5 % of critical on the mesh
F = 30.0                                    # the fluctuation's frequency [Hz]
OMEGA = 2 * math.pi * F
THRESHOLD = T_DRAG / (J * OMEGA**2)
DRAG = TorqueInput.constant(-T_DRAG)


def _rig(motion: PrescribedMotion) -> DrivetrainModel:
    # "in" is the driven input gear; the drag is the torque input on the loose gear
    net = Network([Inertia("in", 1.0), Inertia("gear", J),
                   Spring("mesh", "in", "gear", K_MESH, D_MESH, lash=LASH)])
    return DrivetrainModel(net, "gear", driver=motion)


def _run(amplitude: float, periods: int = 15, solver: CompiledSolver | None = None):
    model = _rig(PrescribedMotion.harmonic("in", W, [(amplitude, F, 0.0)]))
    # start in contact on the drive flank, carrying the closed-form mesh torque T(0) = T_d
    y0 = model.state(twist={"mesh": 0.5 * LASH + T_DRAG / K_MESH},
                     speed={"gear": W + amplitude * OMEGA})
    t = np.linspace(0.0, periods / F, 20 * periods + 1)
    solver = solver or CompiledSolver(rtol=1e-9, atol_torque=1e-9, atol_speed=1e-10)
    out = solver.solve(model, y0, DRAG, t)
    return model, SimulationResult.from_output(model, out, DRAG), out


def _opens(result: SimulationResult) -> list[float]:
    return [e["time"] for e in result.events()
            if e["element"] == "mesh" and e["kind"] == "contact opens"]


def test_below_the_rattle_threshold_the_mesh_never_opens():
    _, result, _ = _run(0.9 * THRESHOLD)
    assert _opens(result) == []


def test_above_the_threshold_the_mesh_opens_every_period_where_the_torque_first_vanishes():
    amplitude = 1.1 * THRESHOLD
    _, result, _ = _run(amplitude)
    opens = np.array(_opens(result))
    # in every period of the fluctuation the loose gear lifts off (and bounces between the
    # flanks before it rides again: several openings per period)
    assert set(np.floor(opens * F).astype(int)) == set(range(15))
    # the first opening where the rigid mesh's torque first vanishes (the stiff mesh follows
    # within a fraction of its own period, 1 / 503 Hz: a few % of the fluctuation's)
    expected = math.asin(THRESHOLD / amplitude) / OMEGA
    assert opens[0] == pytest.approx(expected, abs=0.02 / F)


@pytest.mark.parametrize("method", ["rk43", "dopri5"])
@pytest.mark.parametrize("tight", [True, False], ids=["tight", "default-rtol"])
def test_the_harmonic_driver_closes_the_energy_balance_through_the_impacts(method, tight):
    # input work (driver and drag) = stored energy + mesh dashpot, to 1e-6 of the input work
    # through ~20 impacts, each contact pulled open by its dashpot while the twist still
    # overlaps the flank (the ledger's kink at the overlap's end is a step stop)
    solver = (CompiledSolver(method=method, rtol=1e-9, atol_torque=1e-9, atol_speed=1e-10)
              # the default rtol 1e-6; the torque tolerance scaled to the rig's 0.2 N m (the
              # default 1e-3 N m is sized for a vehicle's hundreds of N m)
              if tight else CompiledSolver(method=method, atol_torque=1e-6))
    model, result, out = _run(1.5 * THRESHOLD, periods=10, solver=solver)
    assert len(_opens(result)) >= 10
    names = model.state_names
    led = {name: out.y[:, names.index(name)] for name in model.ledger_names}
    energy = model.energy(out.y)
    spent = sum(v for k, v in led.items() if k != "work_input")
    work = led["work_input"]
    residual = work - (energy - energy[0]) - spent
    assert np.max(np.abs(work)) > 0.1
    assert np.max(np.abs(residual)) < 1e-6 * np.max(np.abs(work))
    # no dissipation is ever negative: the dashpot's work never falls
    assert np.all(np.diff(led["dissipation_dampers"]) >= -1e-12)


def test_kernel_and_reference_agree_on_the_harmonic_driver():
    rng = np.random.default_rng(5)
    model = _rig(PrescribedMotion.harmonic("in", 3.0, [(0.01, 30.0, 0.3), (0.002, 90.0, -1.0)]))
    torque = TorqueInput.constant(0.7)
    for _ in range(20):
        y = rng.standard_normal(model.ny) * np.r_[[1e-3] * model.m, [50.0] * model.n,
                                                   [0.0] * (model.ny - model.m - model.n)]
        modes = rng.integers(-1, 2, model.n_lash)
        t = float(rng.uniform(0.0, 1.0))
        fast = model.rhs(t, y, torque, modes)
        slow = ReferenceRHS(model, torque, modes)(t, y)
        np.testing.assert_allclose(fast, slow, rtol=1e-11, atol=1e-9)


def test_the_harmonic_speed_is_the_derivative_of_its_angle():
    motion = PrescribedMotion.harmonic("in", 7.0, [(0.01, 30.0, 0.3), (0.002, 90.0, -1.0)])

    def angle(t):
        return 7.0 * t + 0.01 * np.sin(OMEGA * t + 0.3) + 0.002 * np.sin(3 * OMEGA * t - 1.0)

    t = np.linspace(0.0, 0.1, 57)
    h = 1e-6  # central difference: error (3 Omega h)^2 / 6 * 3 Omega A < 1e-8 rad/s
    np.testing.assert_allclose(motion.speed(t), (angle(t + h) - angle(t - h)) / (2 * h),
                               rtol=0.0, atol=1e-6)


@pytest.mark.parametrize("bad", [(0.01, 0.0, 0.0), (0.01, -3.0, 0.0), (math.nan, 30.0, 0.0),
                                 (0.01, 30.0)])
def test_bad_harmonics_are_refused(bad):
    with pytest.raises(ParameterError, match="driver.harmonics"):
        PrescribedMotion.harmonic("in", 1.0, [bad])
