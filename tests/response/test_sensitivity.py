"""Exact amplitude sensitivities against central finite differences of the same definition
(modal damping: zeta of every mode held fixed, the modes re-solved), and the measure ranking."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drivetrain.response import DampingModel, chain_system
from drivetrain.response.damping import modal_damping_derivative, modal_damping_matrix
from drivetrain.response.sensitivity import amplitude_sensitivities
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")
NET = CAR.network(5).grounded(CAR.wheel_nodes)
MODELS = {
    "elements": DampingModel(elements=True),
    "modal": DampingModel(elements=False, zeta=0.05),
    "combined": DampingModel(elements=True, zeta=0.02, zeta_by_label=(("2", 0.08),),
                             rayleigh=(0.3, 2e-5)),
}


def _amplitude(network, model, element, order, rpm, node="j2"):
    system = chain_system(network, damping=model, node=node)
    w = order * rpm * math.pi / 30
    q = system.solve(np.array([w]), np.array([100.0]))
    stiff, damp = system.spring_parts(np.array([w]), q)
    k = network.spring_names.index(element)
    return abs(stiff[0, k] + damp[0, k])


def _perturbed(model, name, factor, zetas):
    """The network and damping model with parameter ``name`` scaled by ``factor``."""
    if name.startswith("zeta["):
        i = int(name[5:-1])
        z = [(str(k + 1), float(v)) for k, v in enumerate(zetas)]
        z[i - 1] = (str(i), zetas[i - 1] * factor)
        return NET, DampingModel(elements=model.elements, zeta_by_label=tuple(z),
                                 rayleigh=model.rayleigh)
    if name.startswith("rayleigh."):
        a, b = model.rayleigh
        ray = (a * factor, b) if name.endswith("alpha") else (a, b * factor)
        return NET, DampingModel(elements=model.elements, zeta=model.zeta,
                                 zeta_by_label=model.zeta_by_label, rayleigh=ray)
    if name.endswith(".damping"):
        spring = NET.element(name.split(".")[0])
        return NET.with_values({name: spring.damping * factor}), model
    element = NET.element(name)
    value = element.stiffness if hasattr(element, "stiffness") else element.inertia
    return NET.with_values({name: value * factor}), model


@pytest.mark.parametrize("key", list(MODELS))
@pytest.mark.parametrize("rpm", [700.0, 1000.0, 1400.0])
def test_exact_against_central_differences(key, rpm):
    model = MODELS[key]
    system = chain_system(NET, damping=model, node="j2")
    sens = amplitude_sensitivities(system, "c7", 1.5, [rpm], "100 N*m")
    names = [str(p) for p in sens.dataset["parameter"].values]
    assert any(n.startswith("zeta[") for n in names) == model.modal
    h = 1e-5
    for i, name in enumerate(names):
        value = float(sens.dataset["value"].values[i])
        if value == 0.0:
            continue
        up = _amplitude(*_perturbed(model, name, 1 + h, system.zetas), "c7", 1.5, rpm)
        down = _amplitude(*_perturbed(model, name, 1 - h, system.zetas), "c7", 1.5, rpm)
        fd = (math.log(up) - math.log(down)) / (math.log(1 + h) - math.log(1 - h))
        exact = float(sens.dataset["sensitivity"].values[i, 0])
        assert exact == pytest.approx(fd, rel=2e-4, abs=2e-6), name


def test_modal_damping_derivative_against_differences():
    m, c = NET.mass_matrix(), NET.stiffness_matrix()
    zetas = np.linspace(0.02, 0.09, NET.n_dofs)
    rng = np.random.default_rng(3)
    dm = np.diag(rng.uniform(0.1, 1.0, NET.n_dofs)) * 0.01
    dc = NET.spring_outer[2] * 1e3
    h = 1e-6
    fd = (modal_damping_matrix(m + h * dm, c + h * dc, zetas)
          - modal_damping_matrix(m - h * dm, c - h * dc, zetas)) / (2 * h)
    exact = modal_damping_derivative(m, c, zetas, dm[None], dc[None])[0]
    np.testing.assert_allclose(exact, fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_band_statistics():
    system = chain_system(CAR, 5, "elements")
    sens = amplitude_sensitivities(system, "c7", 1.5, np.linspace(900, 1500, 13), "100 N*m")
    d = sens.dataset
    np.testing.assert_allclose(d["mean"], d["sensitivity"].mean("rpm"))
    ipk = int(np.argmax(d["amplitude"].values))
    np.testing.assert_array_equal(d["at_peak"], d["sensitivity"].isel(rpm=ipk))
    assert np.all(np.abs(d["max_abs"]) >= np.abs(d["sensitivity"]).max("rpm") - 1e-15)
    # scaling every stiffness and every inertia by one factor leaves sqrt(c/j) and, with the
    # element dampers scaled too, the receptance times the factor; the torque is unchanged:
    # sum over stiffness, inertia and damping sensitivities is 0 (homogeneity of degree 0)
    total = d["sensitivity"].sum("parameter").values
    np.testing.assert_allclose(total, 0.0, atol=1e-9)


def test_forced_response_result_sensitivities_and_peak():
    from drivetrain.response import forced_response

    res = forced_response(CAR, 5, orders=[1.5], damping="zeta=0.05", rpm="900:1500:50")
    s = res.sensitivities("c7", rpm=(900, 1500))
    assert s.dataset.attrs["peak_rpm"] == pytest.approx(900.0)
    ranking = s.ranking()
    assert ranking.index[0] == "c2"  # the DMF spring dominates the 1.5th-order sideshaft torque


def test_how_much_reaches_the_amplitude_target():
    from drivetrain.methodology.groups import ParameterGroup, scaled_vehicle
    from drivetrain.response.sensitivity import AmplitudeTarget, required_amplitude_variation

    target = AmplitudeTarget("c7", 1.5, 5, (900.0, 1500.0), points=31)
    fit = required_amplitude_variation(CAR, target, ["c2"], reduction=0.5)
    assert fit["converged"]
    assert fit["factors"]["c2"] < 1.0  # a softer DMF spring
    # re-computed independently of the iteration: the band maximum is halved
    car = scaled_vehicle(CAR, {ParameterGroup(("c2",), "stiffness"): fit["factors"]["c2"]})
    value, _ = target.value(car)
    assert value == pytest.approx(0.5 * fit["original"], rel=2e-4)


def test_amplitude_ranking_first_order_agrees_in_sign_for_small_steps():
    from drivetrain.methodology.measures import rank_measures
    from drivetrain.response.sensitivity import AmplitudeTarget, rank_by_amplitude

    target = AmplitudeTarget("c7", 1.5, 5, (900.0, 1500.0), points=31)
    ranking = rank_by_amplitude(CAR, target, ranking=rank_measures(CAR, factor=1.05))
    d = ranking.dataset
    # 5 % changes: the exact change and the first-order prediction agree closely
    np.testing.assert_allclose(d["predicted_change"], d["change"], atol=0.01)
    assert np.all(np.diff(d["change"].values) >= 0)


@pytest.mark.parametrize("damping", ["elements", "zeta=0.04", "elements, rayleigh=0.2,1e-5"])
def test_linearised_boundary_against_central_differences(damping):
    from drivetrain.response import linearised_system

    rpm, mean = 1000.0, 150.0
    system = linearised_system(CAR, 5, damping, rpm_nodes=[rpm], torque=mean)
    sens = amplitude_sensitivities(system, "c7", 1.5, [rpm], "100 N*m")

    def amplitude(car):
        s = linearised_system(car, 5, damping, rpm_nodes=[rpm], torque=mean)
        w = np.array([1.5 * rpm * math.pi / 30])
        y = s.solve(w, np.array([100.0]), np.array([rpm]))
        stiff, damp = s.spring_parts(w, y)
        return abs(stiff[0, 6] + damp[0, 6])

    h = 1e-5
    per_gear = {n for n, i in CAR.info.items() if i.per_gear}
    for i, name in enumerate(str(p) for p in sens.dataset["parameter"].values):
        value = float(sens.dataset["value"].values[i])
        if value == 0.0:
            continue
        key = f"{name}[5]" if name in per_gear else name
        up = amplitude(CAR.with_values({key: value * (1 + h)}))
        down = amplitude(CAR.with_values({key: value * (1 - h)}))
        fd = (math.log(up) - math.log(down)) / (math.log(1 + h) - math.log(1 - h))
        exact = float(sens.dataset["sensitivity"].values[i, 0])
        assert exact == pytest.approx(fd, rel=1e-3, abs=1e-5), name
