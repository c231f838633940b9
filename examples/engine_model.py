"""The thermodynamic engine (paper §2.1): tip-in torque of the six- and the three-cylinder, and the
order spectrum of the three-cylinder at 1000 rpm (the 1.5th order dominates).

Run:  python examples/engine_model.py
"""

import numpy as np

from drivetrain.engine import six_cylinder, three_cylinder

for engine in (six_cylinder(), three_cylinder()):
    result = engine.tip_in(speed="2000 rpm", pedal_from=0.25, duration=1.5)
    t, torque = result.torque_series()
    late = t > 1.3
    print(f"{engine.name}: {np.mean(torque[t < 0.4]):.0f} N*m before, "
          f"{np.mean(torque[late]):.0f} N*m 0.8 s after the tip-in")

steady = three_cylinder().steady(speed="1000 rpm", pedal=1.0, cycles=4)
spectrum = steady.order_spectrum()
order = spectrum.orders[1 + np.argmax(spectrum.amplitudes[1:])]
print(f"three-cylinder at 1000 rpm: dominant order {order:g}")
