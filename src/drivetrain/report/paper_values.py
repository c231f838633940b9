"""Values the paper publishes, for comparison in reports and tests.

Source: "Eigenfrequency based sensitivity analysis of vehicle drivetrain oscillations", §3-§4.5.
"""

from __future__ import annotations

PAPER_FREQUENCIES_HZ: dict[tuple[str, str], float] = {
    ("original", "shuffle"): 2.5,  # §3 and §4.3: "approximately 2.5 Hz", omega_1 = 2.5 Hz
    ("original", "cyclic_irregularity"): 17.1,  # §4.3: omega_2 = 17.1 Hz
    ("mod1", "shuffle"): 2.8,  # §4.4: omega_1^mod1 = 2.8 Hz
    ("mod1", "cyclic_irregularity"): 15.5,  # §4.4: omega_2^mod1 = 15.5 Hz
    ("mod2", "shuffle"): 2.6,  # §4.4: omega_1^mod2 = 2.6 Hz
    ("mod2", "cyclic_irregularity"): 16.9,  # §4.4: omega_2^mod2 = 16.9 Hz
}
"""(variant, use case) -> eigenfrequency [Hz] of the simplified chain."""

PAPER_TORQUE_AMPLITUDE_NM: dict[str, float] = {
    "original": 70.0,  # §4.5, Figure 14: torque oscillation of a drivetrain shaft, 1000 rpm
    "mod1": 30.0,
}
"""Cyclic irregularity at 1000 rpm, three-cylinder engine, 5th gear (Figure 14)."""

PAPER_VEHICLE = "reference-6cyl"

PAPER_SENSITIVITY_CLAIMS: dict[tuple[str, str], tuple[str, ...]] = {
    # §4.3: "For the shuffle eigenfrequency, there is a high sensitivity for the crankshaft inertia
    # and the inertia of the dual-mass flywheel j2 and j3" (Figure 7)
    ("shuffle", "inertia"): ("j2", "j3"),
    # §4.3: "Furthermore, there is a high sensitivity for the rubber joint and the sideshaft
    # stiffness c4, c7 and c8" (Figure 8)
    ("shuffle", "stiffness"): ("c4", "c7", "c8"),
    # §4.3: "a high sensitivity [...] for the secondary mass of the dual-mass flywheel j3"
    # (Figure 9)
    ("cyclic_irregularity", "inertia"): ("j3",),
    # §4.3: "the stiffness of the dual-mass flywheel c2 also shows high sensitivity" (Figure 10)
    ("cyclic_irregularity", "stiffness"): ("c2",),
}
"""(use case, kind) -> the elements the paper names as the most sensitive (Figures 7-10)."""

PAPER_MEASURES: dict[str, dict[str, str]] = {
    "mod1": {"c7+c8": "raise", "c2": "lower"},  # eq. (22): c2*0.5, c7*2, c8 = c7
    "mod2": {"c4": "raise", "c7+c8": "lower"},  # eq. (23): c4*2, c7*0.8, c8 = c7
}
"""The paper's palliation measures as parameter groups and directions (§4.4)."""

PAPER_CAMPBELL_ORDERS: tuple[float, ...] = (3.0, 1.5)
"""Figure 11: the firing order of the six-cylinder (3) and of its three-cylinder derivative
(1.5, §4.5: "it excites the drivetrain with the 1.5 order")."""

PAPER_CYCLIC_IRREGULARITY_RPM = 1000.0
"""§4.5: "n = 1,000 rpm is used as excitation" (close to the eigenfrequency, Figure 11)."""
