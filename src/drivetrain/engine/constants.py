"""Physical constants and validity limits of the engine model: one definition each.

Imported by the compiled kernels (``_kernels*.py``, where numba freezes them into the machine code)
and by the numpy references (``heat_transfer.py``, ``pipes.py``, ``reference.py``). The kernels'
cache is keyed by the kernel files only (:mod:`drivetrain._numba_cache`), not by this one, so
``_kernels_base.py`` (imported by every engine kernel module) repeats the tuple
:data:`KERNEL_STAMP` and refuses to import when the two differ: whoever changes a value here must
touch ``_kernels_base.py`` too, which invalidates the cache.
"""

from __future__ import annotations

# Woschni (1967), SAE 670931, SI form as given by Heywood (1988), "Internal Combustion Engine
# Fundamentals", ch. 12: h = 3.26 B^-0.2 p[kPa]^0.8 T^-0.55 w^0.8 [W/(m^2 K)].
WOSCHNI_SCALE = 3.26
WOSCHNI_EXP_BORE = -0.2
WOSCHNI_EXP_PRESSURE_VELOCITY = 0.8
WOSCHNI_EXP_TEMPERATURE = -0.55
WOSCHNI_C1_GAS_EXCHANGE = 6.18
"""``C1`` while a valve is open [-]."""
WOSCHNI_C1_HIGH_PRESSURE = 2.28
"""``C1`` of compression, combustion and expansion [-]."""
WOSCHNI_C2_COMBUSTION = 3.24e-3
"""``C2`` from the start of combustion to exhaust valve opening [m/(s K)]; zero otherwise."""

PRANDTL_NUMBER = 0.7
"""Prandtl number of air and exhaust gas in the Reynolds-Colburn analogy of the pipe wall heat
``St Pr^(2/3) = f/2`` (Chilton-Colburn; Incropera & DeWitt, "Fundamentals of Heat and Mass
Transfer", ch. 6)."""
COLBURN_FACTOR = PRANDTL_NUMBER ** (-2.0 / 3.0)
"""``Pr^(-2/3)``."""

REYNOLDS_LAMINAR = 2300.0
"""Laminar-turbulent switch of the pipe friction factor (``16/Re`` below, Haaland above)."""

SUTHERLAND_MU_REF = 1.716e-5
SUTHERLAND_T_REF = 273.15
SUTHERLAND_S = 110.4
"""Sutherland's law of air: 1.716e-5 Pa s at 273.15 K, S = 110.4 K (White 2006, Table 1-2)."""

T_GAS_MAX = 6000.0
"""Validity limit [K] of the gas temperature in volumes and cylinders: a plausibility bound far
above any engine gas (the GRI-Mech 3.0 polynomials of :mod:`.gas` are fitted up to 3500 K); a
state beyond it, or at or below 0 K, stops the run with an error naming the part."""

KERNEL_STAMP = (WOSCHNI_SCALE, WOSCHNI_EXP_BORE, WOSCHNI_EXP_PRESSURE_VELOCITY,
                WOSCHNI_EXP_TEMPERATURE, WOSCHNI_C1_GAS_EXCHANGE, WOSCHNI_C1_HIGH_PRESSURE,
                WOSCHNI_C2_COMBUSTION, PRANDTL_NUMBER, REYNOLDS_LAMINAR, SUTHERLAND_MU_REF,
                SUTHERLAND_T_REF, SUTHERLAND_S, T_GAS_MAX)
