"""MkDocs hook: the cheap figures of the Validation page, computed at build time (about 2 s).

Each figure sets a result of the package beside an independent answer, as the tests do:

- ``figures/validation-sensitivities.png``: ``phi_k / 2`` and ``-kappa_l / 2`` of the reference
  chain (eq. (20), (21)) against central finite differences of the exact eigenfrequencies
  (``tests/foundation/test_modal.py``);
- ``figures/validation-receptance.png``: the forced response of a one-inertia oscillator
  against the closed-form receptance (``tests/response/test_closed_forms.py``).
"""

from __future__ import annotations

import numpy as np
from mkdocs.structure.files import File, Files

STEP = 1e-4  # relative step of the central differences


def _sensitivity_figure() -> bytes:
    from matplotlib.figure import Figure

    from drivetrain.modal import modal_analysis
    from drivetrain.plotting.save import figure_bytes
    from drivetrain.vehicles import load_vehicle

    car = load_vehicle("reference-6cyl")
    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for gear, mode, marker in ((1, 1, "o"), (5, 2, "s")):
        base = modal_analysis(car, gear=gear)
        names = base.to_xarray()["spring"].values.tolist()
        inertias = base.to_xarray()["inertia"].values.tolist()
        i = mode - 1
        exact, fd = [], []
        for elements, coeff, sign in ((names, base.phi, 1.0), (inertias, base.kappa, -1.0)):
            for k, name in enumerate(elements):
                up = modal_analysis(car.modify(f"{name}*={1 + STEP}"), gear=gear)
                down = modal_analysis(car.modify(f"{name}*={1 - STEP}"), gear=gear)
                fd.append((np.log(up.frequencies_hz[i]) - np.log(down.frequencies_hz[i]))
                          / (np.log(1 + STEP) - np.log(1 - STEP)))
                exact.append(sign * coeff[k, i] / 2.0)
        ax.plot(fd, exact, marker, fillstyle="none", label=f"gear {gear}, mode {mode}")
    ax.plot([-0.5, 0.5], [-0.5, 0.5], color="0.5", linewidth=0.8, label="equal")
    ax.set_xlabel("central difference of ln f [1]")
    ax.set_ylabel(r"$\varphi/2$ and $-\kappa/2$ [1]")
    ax.set_title("Sensitivities (eq. (20), (21)) against finite differences")
    ax.legend()
    return figure_bytes(fig, "png", dpi=110)


def _receptance_figure() -> bytes:
    from matplotlib.figure import Figure

    from drivetrain.network import Inertia, Network, Spring
    from drivetrain.plotting.save import figure_bytes
    from drivetrain.response import forced_response

    j, c, d = 0.1, 1000.0, 1.0  # [kg*m^2], [N*m/rad], [N*m*s/rad]
    net = Network([Inertia("j", j), Spring("c", "j", "ground", c, damping=d)])
    res = forced_response(net, orders=[1.0], excitation="1 N*m", damping="elements",
                          rpm="60:3000:5", node="j", refine=False, superpose=False)
    omega = 2.0 * np.pi * res.rpm / 60.0
    closed = np.abs((c + 1j * omega * d) / (c - omega**2 * j + 1j * omega * d))
    fig = Figure(figsize=(6.4, 3.8), layout="constrained")
    ax = fig.add_subplot()
    ax.semilogy(res.rpm / 60.0, closed, color="0.6", linewidth=4, label="closed form")
    ax.semilogy(res.rpm / 60.0, res.amplitude("c", order=1.0), color="C0", linewidth=1,
                label="drivetrain.response")
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel("spring torque per N*m [1]")
    ax.set_title("One inertia on a spring-damper against the receptance")
    ax.legend()
    return figure_bytes(fig, "png", dpi=110)


def on_files(files: Files, config) -> Files:
    for uri, make in (("figures/validation-sensitivities.png", _sensitivity_figure),
                      ("figures/validation-receptance.png", _receptance_figure)):
        files.append(File.generated(config, uri, content=make()))
    return files
