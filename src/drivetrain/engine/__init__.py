"""Thermodynamic engine model (paper §2.1): cylinders, valves, combustion, heat transfer, crank
drive, 1D finite-volume manifolds, throttle and a turbocharger from maps.

The engine produces the crankshaft torque that drives the drivetrain (inertia ``j2``) and the
intake manifold pressure of the paper's Figures 3, 4 and 12.

>>> from drivetrain.engine import three_cylinder
>>> result = three_cylinder().steady(speed="1000 rpm", pedal=1.0, cycles=2)
>>> float(result.order_spectrum().dominant())        # the firing order of three cylinders
1.5
>>> result["torque"].attrs["units"]
'N*m'
"""

from drivetrain.engine.manoeuvres import Manoeuvre, prescribed, steady, tip_in
from drivetrain.engine.model import (
    Engine,
    derive_three_cylinder,
    derive_three_cylinder_engine,
    load_engine,
    six_cylinder,
    three_cylinder,
)
from drivetrain.engine.parameters import EngineParameters, builtin_engines, load_parameters
from drivetrain.engine.result import EngineResult
from drivetrain.engine.spectrum import OrderSpectrum, order_spectrum

__all__ = [
    "Engine", "EngineParameters", "EngineResult", "Manoeuvre", "OrderSpectrum",
    "builtin_engines", "derive_three_cylinder", "derive_three_cylinder_engine", "load_engine",
    "load_parameters", "order_spectrum", "prescribed", "six_cylinder", "steady",
    "three_cylinder", "tip_in",
]
