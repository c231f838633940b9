"""Sensitivity coefficients of the use cases side by side: the data of paper Figures 7-10.

For every use case (a gear, a mode, an objective) the modal analysis of the simplified chain gives
the stiffness coefficients ``phi`` (eq. (20)) and the inertia coefficients ``kappa`` (eq. (21)).
They are the exact logarithmic derivatives of the eigenvalue, so

.. math::  \\frac{\\partial \\ln f_i}{\\partial \\ln c_k} = \\frac{\\varphi_{ki}}{2}, \\qquad
           \\frac{\\partial \\ln f_i}{\\partial \\ln j_l} = -\\frac{\\kappa_{li}}{2}

(eq. (19) to first order). Multiplied by the sign of the objective (+1 raise, -1 lower) this is
the *gain*: the relative improvement of a use case per relative increase of a parameter. The
conflict map plots the gains of two use cases against each other.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import xarray as xr

from drivetrain.methodology.use_cases import ResolvedUseCase, resolve_use_cases, select_use_cases
from drivetrain.modal import ModalResult
from drivetrain.results import DatasetResult
from drivetrain.vehicles import UseCase, Vehicle

__all__ = ["UseCaseSensitivities", "use_case_sensitivities"]


class UseCaseSensitivities(DatasetResult):
    """``phi`` and ``kappa`` of several use cases, per element of the simplified chain.

    Dataset (coordinates ``use_case`` and ``element``):

    ``coefficient`` (use_case, element)
        ``phi`` (eq. (20)) of a spring or ``kappa`` (eq. (21)) of an inertia, in [0, 1].
    ``log_sensitivity`` (use_case, element)
        ``d ln f / d ln p``: ``phi/2`` or ``-kappa/2``.
    ``gain`` (use_case, element)
        ``sign(objective) * log_sensitivity``: relative improvement per relative increase.
    ``kind``, ``title``, ``group`` (element); ``frequency`` [Hz], ``gear``, ``mode``,
    ``objective``, ``label`` (use_case).

    Attributes
    ----------
    use_cases
        The resolved use cases, in order.
    modes
        Gear -> modal analysis of the vehicle in that gear.
    """

    _state_attrs = ("use_cases", "modes", "vehicle")  # saved with the dataset, as JSON

    def __init__(self, dataset: xr.Dataset, use_cases: list[ResolvedUseCase],
                 modes: dict[int, ModalResult], vehicle: Vehicle) -> None:
        super().__init__(dataset)
        self.use_cases = use_cases
        self.modes = modes
        self.vehicle = vehicle

    @property
    def elements(self) -> list[str]:
        return [str(e) for e in self.dataset["element"].values]

    def elements_of(self, kind: str) -> list[str]:
        """Element names of one kind (``"inertia"`` or ``"stiffness"``), in file order."""
        kinds = self.dataset["kind"].values
        return [e for e, k in zip(self.elements, kinds, strict=True) if k == kind]

    def coefficients(self, use_case: str, kind: str | None = None) -> dict[str, float]:
        """Element -> coefficient (``phi`` or ``kappa``) of one use case."""
        row = self.dataset["coefficient"].sel(use_case=use_case)
        names = self.elements if kind is None else self.elements_of(kind)
        return {n: float(row.sel(element=n)) for n in names}

    def gain(self, use_case: str, names: Iterable[str]) -> float:
        """Gain of increasing all ``names`` together by the same relative amount."""
        return float(self.dataset["gain"].sel(use_case=use_case, element=list(names)).sum())

    def table(self) -> Any:
        """A wide :class:`pandas.DataFrame`: one row per element, one column per use case."""
        import pandas as pd

        rows = []
        d = self.dataset
        for j, element in enumerate(self.elements):
            row: dict[str, Any] = {"element": element, "kind": str(d["kind"].values[j]),
                                   "title": str(d["title"].values[j])}
            for i, case in enumerate(self.use_cases):
                row[f"{case.name} coefficient"] = float(d["coefficient"].values[i, j])
                row[f"{case.name} gain"] = float(d["gain"].values[i, j])
            rows.append(row)
        return pd.DataFrame(rows)

    def summary(self) -> list[str]:
        lines = [case.describe() for case in self.use_cases]
        for case in self.use_cases:
            top = sorted(self.coefficients(case.name).items(), key=lambda kv: -kv[1])[:4]
            lines.append(f"{case.name} largest: "
                         + ", ".join(f"{n} {v:.3f}" for n, v in top))
        return lines

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: vehicle, use cases and every element's coefficients and gains
        (``drivetrain sensitivity --json``)."""
        d = self.dataset
        return {
            "vehicle": self.vehicle.name,
            "modifications": list(self.vehicle.applied),
            "use_cases": [{"name": c.name, "gear": c.gear, "mode": c.mode_number,
                           "label": c.label, "objective": c.objective,
                           "frequency_hz": c.frequency_hz} for c in self.use_cases],
            "elements": [{"name": e, "kind": str(d["kind"].values[j]),
                          "title": str(d["title"].values[j]),
                          "coefficient": {c.name: float(d["coefficient"].values[i, j])
                                          for i, c in enumerate(self.use_cases)},
                          "gain": {c.name: float(d["gain"].values[i, j])
                                   for i, c in enumerate(self.use_cases)}}
                         for j, e in enumerate(self.elements)],
        }

    def plot(self, kind: str = "stiffness", ax: Any = None) -> Any:
        """Bar chart of one kind of coefficient, use cases side by side (Figures 7-10)."""
        from drivetrain.plotting.sensitivity import sensitivity_bars

        return sensitivity_bars(self, kind, ax=ax)


def use_case_sensitivities(
    vehicle: Vehicle,
    use_cases: Iterable[str | UseCase] | None = None,
    *,
    modes: dict[int, ModalResult] | None = None,
) -> UseCaseSensitivities:
    """Sensitivity coefficients of every use case (paper §4.3, Figures 7-10).

    Parameters
    ----------
    vehicle
        The vehicle; its simplified chain (paper §4.1) is analysed in each use case's gear.
    use_cases
        Use cases (see :func:`~drivetrain.methodology.use_cases.select_use_cases`); default:
        those of the vehicle file, else the paper's shuffle and cyclic irregularity.
    modes
        Optional cache gear -> modal analysis.

    Examples
    --------
    >>> from drivetrain.vehicles import load_vehicle
    >>> s = use_case_sensitivities(load_vehicle("reference-6cyl"))
    >>> max(s.coefficients("cyclic_irregularity", "stiffness").items(), key=lambda kv: kv[1])[0]
    'c2'
    """
    modes = {} if modes is None else modes
    cases = resolve_use_cases(vehicle, select_use_cases(vehicle, use_cases), modes)
    present: set[str] = set()
    for case in cases:
        network = modes[case.gear].network
        present |= set(network.spring_names) | set(network.inertia_names)
    elements = [n for n in vehicle.parameter_names if n in present]
    coefficient = np.zeros((len(cases), len(elements)))
    log_sens = np.zeros_like(coefficient)
    for i, case in enumerate(cases):
        result = modes[case.gear]
        springs = [str(s) for s in result.dataset["spring"].values]
        inertias = [str(s) for s in result.dataset["inertia"].values]
        for j, name in enumerate(elements):
            if name in springs:
                value = result.phi[springs.index(name), case.index]
                coefficient[i, j], log_sens[i, j] = value, value / 2.0  # eq. (19), (20)
            elif name in inertias:
                value = result.kappa[inertias.index(name), case.index]
                coefficient[i, j], log_sens[i, j] = value, -value / 2.0  # eq. (19), (21)
    signs = np.array([case.sign for case in cases], dtype=float)
    info = vehicle.info
    dataset = xr.Dataset(
        {
            "coefficient": (("use_case", "element"), coefficient,
                            {"units": "1", "long_name": "phi (eq. 20) or kappa (eq. 21)"}),
            "log_sensitivity": (("use_case", "element"), log_sens,
                                {"units": "1", "long_name": "d ln f / d ln p"}),
            "gain": (("use_case", "element"), signs[:, None] * log_sens,
                     {"units": "1", "long_name": "sign(objective) d ln f / d ln p"}),
            "kind": ("element", [info[n].kind for n in elements]),
            "title": ("element", [info[n].title for n in elements]),
            "group": ("element", [info[n].group for n in elements]),
            "frequency": ("use_case", [c.frequency_hz for c in cases], {"units": "Hz"}),
            "gear": ("use_case", [c.gear for c in cases]),
            "mode": ("use_case", [c.mode_number for c in cases]),
            "objective": ("use_case", [c.objective for c in cases]),
            "label": ("use_case", [c.label for c in cases]),
        },
        coords={"use_case": [c.name for c in cases], "element": elements},
        attrs={"vehicle": vehicle.name, "modifications": "; ".join(vehicle.applied)},
    )
    return UseCaseSensitivities(dataset, cases, modes, vehicle)
