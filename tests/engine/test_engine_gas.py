"""Caloric properties: NASA-7 mixtures against Cantera (gri30) numbers of the research note,
stoichiometry against textbook values, thermodynamic identities, kernel against numpy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from drivetrain.engine import _kernels as K
from drivetrain.engine.gas import GasModel, species_mixture, stoichiometric_products

# Computed with Cantera 3.2.0 (gri30.yaml,
# frozen composition): T, air cp, air gamma, burned (CO2:H2O:N2 = 8:9:47) cp, burned gamma.
CANTERA_TABLE = [
    (300.0, 1003.5, 1.4007, 1074.2, 1.3709),
    (800.0, 1097.7, 1.3541, 1221.0, 1.3124),
    (1500.0, 1210.2, 1.3110, 1381.1, 1.2665),
    (2000.0, 1250.9, 1.2978, 1442.0, 1.2524),
    (2500.0, 1276.7, 1.2901, 1478.5, 1.2447),
    (3000.0, 1294.9, 1.2848, 1501.4, 1.2401),
]

GAS = GasModel.for_fuel()


def _burned_8_9_47() -> GasModel:
    c, r = species_mixture({"CO2": 8, "H2O": 9, "N2": 47})
    return GasModel(coefficients=np.stack([c, c]), gas_constants=np.array([r, r]))


@pytest.mark.parametrize("t, cp_air, g_air, cp_b, g_b", CANTERA_TABLE)
def test_properties_match_cantera(t, cp_air, g_air, cp_b, g_b):
    burned = _burned_8_9_47()
    assert GAS.cp(t, 0.0) == pytest.approx(cp_air, abs=0.1)
    assert GAS.gamma(t, 0.0) == pytest.approx(g_air, abs=1e-4)
    assert burned.cp(t) == pytest.approx(cp_b, abs=0.1)
    assert burned.gamma(t) == pytest.approx(g_b, abs=1e-4)


def test_gas_constants_match_research_note():
    assert GAS.gas_constants[0] == pytest.approx(287.06, rel=2e-5)
    assert _burned_8_9_47().gas_constants[0] == pytest.approx(290.64, rel=2e-5)


def test_stoichiometric_air_fuel_ratios():
    # Heywood (1988), App. D: isooctane 15.1 (15.13), gasoline CH1.87 14.6
    _, afr_iso, m_iso = stoichiometric_products(18 / 8)
    _, afr_gasoline, _ = stoichiometric_products(1.87)
    assert afr_iso == pytest.approx(15.13, rel=3e-3)
    assert afr_gasoline == pytest.approx(14.6, rel=3e-3)
    assert 8 * m_iso == pytest.approx(0.11423, rel=1e-3)  # C8H18, 114.23 g/mol


def test_products_conserve_atoms():
    products, _, _ = stoichiometric_products(1.87, 0.1)
    # carbon: 1 from fuel + CO2 of the air; hydrogen: 1.87 -> H2O
    assert products["H2O"] == pytest.approx(1.87 / 2)
    o2 = 1 + 1.87 / 4 - 0.05
    # oxygen atoms: fuel 0.1 + 2 O2 + 2 CO2 of air = 2 CO2 + H2O
    air_co2 = products["CO2"] - 1.0
    assert 0.1 + 2 * o2 + 2 * air_co2 == pytest.approx(2 * products["CO2"] + products["H2O"])


@settings(max_examples=60, deadline=None)
@given(t=st.floats(320.0, 3400.0), b=st.floats(0.0, 1.0))
def test_enthalpy_derivative_is_cp_and_entropy_derivative_is_cp_over_t(t, b):
    if abs(t - GAS.t_mid) < 1.0:
        t += 2.0
    d = 1e-3
    dh = (GAS.h(t + d, b) - GAS.h(t - d, b)) / (2 * d)
    ds = (GAS.s0(t + d, b) - GAS.s0(t - d, b)) / (2 * d)
    assert dh == pytest.approx(GAS.cp(t, b), rel=1e-7)
    assert ds == pytest.approx(GAS.cp(t, b) / t, rel=1e-6)


def test_sensible_reference_and_continuity_at_mid_temperature():
    assert abs(GAS.h(298.15, 0.0)) < 1e-9 and abs(GAS.h(298.15, 1.0)) < 1e-9
    lo, hi = 1000.0 - 1e-9, 1000.0
    for b in (0.0, 0.5, 1.0):
        assert GAS.h(lo, b) == pytest.approx(GAS.h(hi, b), rel=1e-5, abs=1.0)
        assert GAS.cp(lo, b) == pytest.approx(GAS.cp(hi, b), rel=1e-4)


@settings(max_examples=60, deadline=None)
@given(t=st.floats(250.0, 3500.0), b=st.floats(0.0, 1.0), guess=st.floats(300.0, 3000.0))
@example(t=999.99985, b=0.0, guess=300.0)  # inside the jump of u at T_mid (found by hypothesis)
@example(t=1000.0, b=1.0, guess=3000.0)
def test_temperature_inversion_roundtrip_numpy_and_kernel(t, b, guess):
    """T(u(T)) = T. The two NASA-7 fits meet at T_mid = 1000 K with a small jump of u (the
    fits are independent least-squares fits); within jump/cv of T_mid no temperature solves
    u(T) = u exactly, so there the round trip holds to that width and u to the jump."""
    u = float(GAS.u(t, b))
    jump = abs(float(GAS.u(1000.0, b)) - float(GAS.u(1000.0 - 1e-9, b)))
    width = 2.0 * jump / float(GAS.cv(1000.0, b)) + 1e-9 * t
    tol = width if abs(t - 1000.0) < width else 1e-9 * t
    gas, rgas, tmid = GAS.kernel_arrays()
    for found in (float(GAS.temperature_from_u(u, b, guess=guess)),
                  K.gas_temperature_from_e(u, b, guess, gas, rgas, tmid)):
        assert abs(found - t) <= tol
        assert float(GAS.u(found, b)) == pytest.approx(u, rel=1e-9, abs=jump + 1e-9)


@settings(max_examples=80, deadline=None)
@given(t=st.floats(200.0, 4000.0), b=st.floats(0.0, 1.0))
def test_kernel_properties_equal_numpy(t, b):
    gas, rgas, tmid = GAS.kernel_arrays()
    cp, h = K.gas_cp_h(t, b, gas, tmid)
    assert cp == pytest.approx(float(GAS.cp(t, b)), rel=1e-12)
    assert h == pytest.approx(float(GAS.h(t, b)), rel=1e-12, abs=1e-6)
    assert K.gas_s0(t, b, gas, tmid) == pytest.approx(float(GAS.s0(t, b)), rel=1e-12)
    cp_a, h_a, cp_b, h_b = K.gas_components(t, gas, tmid)
    assert cp_a + b * (cp_b - cp_a) == pytest.approx(cp, rel=1e-12)


def test_calorically_perfect_gas_is_constant():
    perfect = GasModel.calorically_perfect(1.4, 287.0)
    t = np.array([200.0, 900.0, 1800.0])
    np.testing.assert_allclose(perfect.gamma(t), 1.4, rtol=1e-14)
    np.testing.assert_allclose(perfect.cp(t), 1004.5, rtol=1e-14)
