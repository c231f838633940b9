"""Campbell diagram: crossings against n = 60 f / order computed by hand, no mode dropped, the
vehicle's speed range, every gear, and a speed-dependent model plugged in."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drivetrain.errors import ParameterError
from drivetrain.methodology import ConstantChain, campbell, engine_orders, order_name
from drivetrain.modal import modal_analysis
from methodology.support import eigen_rtol, frequencies, reference


@pytest.fixture(scope="module")
def result():
    return campbell(reference(), [1, 5], orders=[3.0, 1.5], from_rpm=0.0, points=71)


def test_crossings_are_at_60_f_over_order(result):
    table = result.crossings()
    car = reference()
    expected = []
    for variant, vehicle in (("original", car), ("mod1", car.modify("mod1")),
                             ("mod2", car.modify("mod2"))):
        for gear in (1, 5):
            for mode, f in enumerate(frequencies(vehicle, gear), start=1):
                for order in (3.0, 1.5):
                    n = 60.0 * f / order  # by hand
                    if n <= car.engine.max_rpm:
                        expected.append((variant, gear, mode, order, n))
    assert len(table) == len(expected)
    for variant, gear, mode, order, n in expected:
        row = table[(table.variant == variant) & (table.gear == gear) & (table["mode"] == mode)
                    & (table.order == order)]
        assert len(row) == 1
        assert float(row.speed_rpm.iloc[0]) == pytest.approx(n, rel=1e-9)
        assert float(row.frequency_hz.iloc[0]) == pytest.approx(order * n / 60, rel=1e-9)
        operating = car.engine.idle_rpm <= n <= car.engine.max_rpm
        assert bool(row.operating.iloc[0]) == operating


def test_the_paper_case_cyclic_irregularity_of_the_three_cylinder(result):
    table = result.crossings()
    row = table[(table.variant == "original") & (table.gear == 5) & (table["mode"] == 2)
                & (table.order == 1.5)]
    f2 = modal_analysis(reference(), 5).frequencies_hz[1]
    assert float(row.speed_rpm.iloc[0]) == pytest.approx(40.0 * f2)  # 60 f / 1.5
    mod1 = table[(table.variant == "mod1") & (table.gear == 5) & (table["mode"] == 2)
                 & (table.order == 1.5)]
    # mod1 lowers the mode, so its resonance moves to lower engine speed
    assert float(mod1.speed_rpm.iloc[0]) < float(row.speed_rpm.iloc[0])


def test_no_mode_is_dropped(result):
    car = reference()
    for gear in (1, 5):
        n_dofs = car.simplified(gear).n_dofs
        assert result.dataset.sizes["mode"] == n_dofs
        for variant, vehicle in (("original", car), ("mod1", car.modify("mod1"))):
            curves = result.dataset["frequency"].sel(variant=variant, gear=gear).values
            assert curves.shape[1] == n_dofs
            # the lowest (shuffle) mode is there, at every speed
            # two eigensolvers, each within eigen_rtol (LAPACK's bound, ~1e-10 for shuffle)
            np.testing.assert_allclose(curves, np.broadcast_to(frequencies(vehicle, gear),
                                                               curves.shape),
                                       rtol=2 * float(eigen_rtol(vehicle, gear).max()))
    assert np.all(result.dataset["mac"].values > 0.999)


def test_defaults_cover_every_gear_and_the_vehicle_speed_range():
    car = reference()
    full = campbell(car, points=11)
    assert full.gears == list(range(1, car.n_gears + 1))
    assert full.speeds_rpm[0] == pytest.approx(car.engine.idle_rpm)
    assert full.speeds_rpm[-1] == pytest.approx(car.engine.max_rpm)
    # the six-cylinder four-stroke fires 3 times a revolution; the file adds the 1.5th order of
    # its three-cylinder derivative ([engine] extra_orders)
    assert full.orders == (3.0, 1.5)
    assert full.variants == ["original", "mod1", "mod2"]
    assert bool(full.crossings()["operating"].all())


def test_firing_orders():
    car = reference()
    plain = dataclasses.replace(car.engine, extra_orders=())
    three = dataclasses.replace(car, engine=dataclasses.replace(plain, cylinders=3))
    assert engine_orders(three) == (1.5,)
    two_stroke = dataclasses.replace(car, engine=dataclasses.replace(plain, strokes=2))
    assert engine_orders(two_stroke) == (6.0,)
    assert engine_orders(car) == (3.0, 1.5)
    assert engine_orders(car, [1.5, 3.0, 6]) == (3.0, 1.5, 6.0)
    assert [order_name(o) for o in (1, 2, 3, 4, 1.5, 11, 12, 13, 21)] == [
        "1st", "2nd", "3rd", "4th", "1.5th", "11th", "12th", "13th", "21st"]
    with pytest.raises(ParameterError, match="positive"):
        engine_orders(car, [-1])


def test_bad_input():
    car = reference()
    with pytest.raises(ParameterError, match="gear 9 does not exist"):
        campbell(car, [9])
    with pytest.raises(ParameterError, match="speed"):
        campbell(car, [1], speeds_rpm=[1000, 900, 1200])
    with pytest.raises(ParameterError, match="speed range"):
        campbell(car, [1], from_rpm=8000)


@dataclasses.dataclass(frozen=True)
class StiffeningDMF(ConstantChain):
    """A speed-dependent model: the DMF arc springs stiffen with engine speed (centrifugal
    friction), c2(n) = c2 (1 + (omega / omega_max)^2)."""

    omega_max: float = 733.0

    def values(self, vehicle, gear, speeds):
        stiffness, inertia = super().values(vehicle, gear, speeds)
        network = self.network(vehicle, gear)
        k = network.spring_names.index("c2")
        stiffness[:, k] *= 1.0 + (speeds / self.omega_max) ** 2
        return stiffness, inertia


def test_a_speed_dependent_model_plugs_in():
    car = reference()
    model = StiffeningDMF()
    result = campbell(car, [5], variants={"original": car}, orders=[1.5], points=301,
                      from_rpm=0.0, model=model)
    curve = result.curve("original", 5, 2)
    assert curve[-1] > 1.2 * curve[0]  # the DMF mode rises with speed
    row = result.crossings().query("mode == 2").iloc[0]

    def mismatch(n_rpm):
        omega = n_rpm * math.pi / 30
        c = car.with_values({"c2": car["c2"] * (1 + (omega / model.omega_max) ** 2)})
        return frequencies(c, 5)[1] - 1.5 * n_rpm / 60

    root = brentq(mismatch, 100.0, 3000.0, xtol=1e-9)
    assert row.speed_rpm == pytest.approx(root, abs=0.05)  # linear interpolation on the grid


def test_plot_has_every_mode_and_order(result):
    fig = result.plot()
    gids = [line.get_gid() for ax in fig.axes for line in ax.get_lines()]
    modes = [g for g in gids if g and g.startswith("mode:")]
    orders = [g for g in gids if g and g.startswith("order:")]
    assert len(modes) == 3 * 2 * 8  # variants x gears x modes
    assert sorted(set(orders)) == ["order:1.5", "order:3"] and len(orders) == 2 * 2
    for ax, gear in zip(fig.axes, (1, 5), strict=True):
        marks = [c for c in ax.collections if c.get_gid() == f"crossings:{gear}"]
        table = result.crossings()
        assert len(marks) == 1 and len(marks[0].get_offsets()) == int((table.gear == gear).sum())
