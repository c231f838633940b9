"""The built-in reference vehicle reproduces the paper's published numbers (§4.3, §4.4)."""

import numpy as np
import pytest

from drivetrain.modal import modal_analysis
from drivetrain.sensitivity import compare_variation, run_calibration
from drivetrain.vehicles import load_vehicle

CAR = load_vehicle("reference-6cyl")

# paper §4.3-4.4: (modification, gear, mode, published eigenfrequency [Hz])
PUBLISHED = [
    (None, 1, 1, 2.5), (None, 5, 2, 17.1),
    ("c2*=0.5, c7*=2, c8=c7", 1, 1, 2.8), ("c2*=0.5, c7*=2, c8=c7", 5, 2, 15.5),  # eq. (22)
    ("c4*=2, c7*=0.8, c8=c7", 1, 1, 2.6), ("c4*=2, c7*=0.8, c8=c7", 5, 2, 16.9),  # eq. (23)
]


@pytest.mark.parametrize("modification, gear, mode, published", PUBLISHED)
def test_paper_eigenfrequencies_within_0_05_hz(modification, gear, mode, published):
    car = CAR.modify(modification) if modification else CAR
    f = modal_analysis(car, gear).frequencies_hz[mode - 1]
    assert abs(f - published) <= 0.05, f


def _top(values: dict[str, float], n: int) -> set[str]:
    return set(sorted(values, key=values.get, reverse=True)[:n])


def test_paper_sensitivity_findings():
    shuffle = modal_analysis(CAR, 1).sensitivities(1)
    ci = modal_analysis(CAR, 5).sensitivities(2)
    kappa = lambda s: {k: v for k, v in s.items() if k.startswith("j")}  # noqa: E731
    phi = lambda s: {k: v for k, v in s.items() if k.startswith("c")}  # noqa: E731
    # shuffle: inertias j2 and j3, stiffnesses c4, c7, c8 dominate (Figures 7, 8)
    assert _top(kappa(shuffle), 2) == {"j2", "j3"}
    assert _top(phi(shuffle), 3) == {"c4", "c7", "c8"}
    # cyclic irregularity: j3 and c2 dominate (Figures 9, 10)
    assert _top(kappa(ci), 1) == {"j3"}
    assert _top(phi(ci), 1) == {"c2"} and ci["c2"] > 0.5
    # c7 major for shuffle, minor for cyclic irregularity; c2 the reverse (§4.4)
    assert shuffle["c7"] > 2 * ci["c7"]
    assert ci["c2"] > 10 * shuffle["c2"]
    assert shuffle["c7"] > 5 * shuffle["c2"]


def test_the_modifications_move_both_frequencies_the_wanted_way():
    for mod in ("mod1", "mod2"):
        variant = CAR.modify(mod)
        shuffle = compare_variation(CAR, variant, 1).dataset
        ci = compare_variation(CAR, variant, 5).dataset
        assert float(shuffle["exact"][0]) > float(shuffle["original"][0])
        assert float(ci["exact"][1]) < float(ci["original"][1])


def test_simplification_grounds_rims_and_drops_damping():
    full = CAR.network(1)
    chain = CAR.simplified(1)
    assert set(full.dofs) - set(chain.dofs) == {"j9", "j10"}
    assert np.all(chain.damping == 0.0) and np.any(full.damping > 0.0)
    # the free network has two rigid-body modes (vehicle and rims roll freely; the wheels turn
    # against each other through the open differential), counted from the topology and not
    # numbered, so mode 1 stays elastic
    free = modal_analysis(CAR, 1, simplified=False)
    assert free.rigid_body_modes == 2 and len(free.frequencies_hz) == full.n_dofs - 2
    assert free.frequencies_hz[0] > 0.0


def test_calibration_reproduces_the_shipped_values():
    """The fitted values in the file come from the calibration spec (model updating)."""
    fit = run_calibration("reference-6cyl")
    assert fit.success
    for name, new in zip(fit.dataset["parameter"].values, fit.dataset["new"].values,
                         strict=True):
        assert CAR[str(name)] == pytest.approx(float(new), rel=2e-3), name
