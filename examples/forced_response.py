"""Forced response: how large the sideshaft torque oscillation is at every engine speed, and
which parameter makes it smaller.

The 1.5th engine order (a three-cylinder's firing order) excites the simplified chain of the
reference vehicle in 5th gear with 100 N m on the crankshaft; the vehicle file's dampers act.
Then: the exact sensitivities of the sideshaft amplitude over 900-1500 rpm, the palliation
measures ranked by that amplitude, and how much c2 must change to halve it.

Run:  python examples/forced_response.py [OUT_DIR]
"""

import sys
from pathlib import Path

from drivetrain.plotting.save import save_figure
from drivetrain.response import forced_response
from drivetrain.response.sensitivity import (
    AmplitudeTarget,
    rank_by_amplitude,
    required_amplitude_variation,
)
from drivetrain.vehicles import load_vehicle

car = load_vehicle("reference-6cyl")
result = forced_response(car, gear=5, orders=[1.5, 3.0], excitation="100 N*m",
                         damping="elements", rpm="600:7000:10")
print(result)
for peak in result.peaks(["c7"]):
    print(f"c7 peak: {peak['amplitude_nm']:7.1f} N m at {peak['rpm']:5.0f} rpm "
          f"(order {peak['order']:g}, {peak['mode_label']})")

sens = result.sensitivities("c7", order=1.5, rpm=(900, 1500))
print(sens)

target = AmplitudeTarget("c7", 1.5, 5, (900.0, 1500.0))
print(rank_by_amplitude(car, target))
fit = required_amplitude_variation(car, target, ["c2"], reduction=0.5)
print(f"halve the c7 amplitude: {fit['modification']} "
      f"({fit['original']:.1f} -> {fit['amplitude']:.1f} N m)")

if len(sys.argv) > 1:
    out = Path(sys.argv[1])
    save_figure(result.plot(springs=["c2", "c7"]), out / "forced_response_cuts", ["png"])
    save_figure(result.plot_map("c7"), out / "forced_response_map", ["png"])
    print(f"wrote {out}")
