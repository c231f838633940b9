"""Every public function and class has a numpydoc docstring, as python-control checks its API.

Public: the functions and classes named in ``__all__`` of each public package. Checked:

- a docstring that numpydoc parses;
- with arguments, a ``Parameters`` section (for a class also ``Attributes``, the numpydoc form for
  dataclass fields) that names every argument (``a, b`` lines count for both);
- a dimensional argument states its unit in brackets in its description (``[Hz]``, ``[N*m]``).
  Dimensional: annotated with ``float`` and named like a physical quantity (``DIMENSIONAL``:
  speed, rpm, frequency, time, torque, stiffness, ...); tolerances, factors and ratios are not.

``ALLOWED`` lists what fails today, with the reason; an entry that passes must be removed, so
the list only shrinks.
"""

from __future__ import annotations

import importlib
import inspect
import re
import warnings

import pytest

docscrape = pytest.importorskip("numpydoc.docscrape")

PACKAGES = ["drivetrain", "drivetrain.analysis", "drivetrain.chassis", "drivetrain.engine",
            "drivetrain.explore", "drivetrain.io", "drivetrain.methodology", "drivetrain.modal",
            "drivetrain.naming",
            "drivetrain.network", "drivetrain.plotting", "drivetrain.report",
            "drivetrain.response", "drivetrain.sensitivity", "drivetrain.simulation",
            "drivetrain.sweep", "drivetrain.tires", "drivetrain.units", "drivetrain.vehicles"]
UNIT = re.compile(r"\[[^\]\s][^\]]*\]")
DIMENSIONAL = re.compile(
    r"rpm|hz|speed|frequenc|time|duration|torque|mass|stiffness|inertia|damping|length|radius|"
    r"pressure|temperature|angle|omega|velocity|force|load|settle|period$|_s$|_m$|_nm$|_deg$")
DIMENSIONLESS = re.compile(r"changes|factor|ratio|tol|fraction|periods|weight")

# Debt, written before this check existed: the docstring describes the object in prose (or in
# the class's own comments) but lacks a complete Parameters/Attributes section or the units in
# brackets. Fix the docstring and delete its line here.
_UNDOCUMENTED_FIELDS = "dataclass/result fields described in prose, no Attributes section"
_PROSE = "arguments described in prose, no complete Parameters section"
_UNITS = "float arguments without a unit in brackets"
ALLOWED: dict[str, str] = {
    "drivetrain.analysis.ShuffleMetrics": _UNDOCUMENTED_FIELDS,
    "drivetrain.analysis.shuffle_metrics": _UNITS,
    "drivetrain.methodology.campbell": _UNITS,
    "drivetrain.simulation.steady_state": _UNITS,
    "drivetrain.engine.EngineParameters": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.CampbellResult": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.Measure": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.MeasureRanking": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.ParameterGroup": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.ParetoFront": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.TradeOff": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.UseCaseSensitivities": _UNDOCUMENTED_FIELDS,
    "drivetrain.methodology.best_tradeoff": _PROSE,
    "drivetrain.methodology.scaled_vehicle": _PROSE,
    "drivetrain.report.Study": _UNDOCUMENTED_FIELDS,
    "drivetrain.simulation.ScipySolver": _UNDOCUMENTED_FIELDS,
    "drivetrain.simulation.SimulationResult": _UNDOCUMENTED_FIELDS,
    "drivetrain.simulation.SteadyPeriodic": _UNDOCUMENTED_FIELDS,
    "drivetrain.simulation.SteadyState": _UNDOCUMENTED_FIELDS,
    "drivetrain.simulation.TorqueInput": _UNDOCUMENTED_FIELDS,
    "drivetrain.sweep.SweepResult": _UNDOCUMENTED_FIELDS,
    "drivetrain.sweep.SweepSpec": _UNDOCUMENTED_FIELDS,
    "drivetrain.vehicles.Vehicle": _UNDOCUMENTED_FIELDS,
}


def _public() -> list[tuple[str, object]]:
    out = []
    for package in PACKAGES:
        module = importlib.import_module(package)
        for name in getattr(module, "__all__", []):
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                out.append((f"{package}.{name}", obj))
    return out


def _arguments(obj: object) -> list[inspect.Parameter]:
    try:
        signature = inspect.signature(obj)  # a class: its __init__ without self
    except (TypeError, ValueError):
        return []
    return [p for p in signature.parameters.values()
            if p.name not in ("self", "cls") and not p.name.startswith("_")
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def problems(obj: object) -> list[str]:
    """What the docstring of ``obj`` lacks (empty: it passes)."""
    doc = obj.__doc__ if inspect.isclass(obj) else inspect.getdoc(obj)
    if not doc or not doc.strip():
        return ["no docstring"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            parsed = docscrape.NumpyDocString(inspect.cleandoc(doc))
        except Exception as exc:  # numpydoc raises ValueError subclasses on bad sections
            return [f"numpydoc cannot parse it: {exc}"]
    if inspect.isclass(obj) and issubclass(obj, BaseException):
        return []
    entries = list(parsed["Parameters"])
    if inspect.isclass(obj):
        entries += list(parsed["Attributes"])
    described: dict[str, str] = {}
    for entry in entries:
        for name in entry.name.split(","):
            described[name.strip().lstrip("*")] = " ".join(entry.desc) + " " + entry.type
    found = []
    for arg in _arguments(obj):
        if arg.name not in described:
            found.append(f"argument {arg.name!r} not in Parameters")
        elif ("float" in str(arg.annotation) and DIMENSIONAL.search(arg.name.lower())
              and not DIMENSIONLESS.search(arg.name.lower())
              and not UNIT.search(described[arg.name])):
            found.append(f"dimensional argument {arg.name!r} without a unit in brackets")
    return found


PUBLIC = _public()


def test_the_public_api_is_found():
    names = {name for name, _ in PUBLIC}
    assert {"drivetrain.modal.modal_analysis", "drivetrain.response.forced_response",
            "drivetrain.vehicles.Vehicle"} <= names
    assert len(PUBLIC) > 100


def test_the_checker_sees_missing_parameters_and_units():
    def bad(speed: float, gear: int) -> None:
        """Something.

        Parameters
        ----------
        speed
            The speed.
        """

    def good(speed: float, gear: int) -> None:
        """Something.

        Parameters
        ----------
        speed
            Vehicle speed [m/s].
        gear
            Gear number.
        """

    assert problems(bad) == ["dimensional argument 'speed' without a unit in brackets",
                             "argument 'gear' not in Parameters"]
    assert problems(good) == []


@pytest.mark.parametrize(("name", "obj"), PUBLIC, ids=[name for name, _ in PUBLIC])
def test_public_docstring(name, obj):
    found = problems(obj)
    if name in ALLOWED:
        assert found, f"{name} passes now: remove it from ALLOWED"
        return
    assert not found, f"{name}: {'; '.join(found)}"


def test_allowed_names_exist():
    names = {name for name, _ in PUBLIC}
    assert set(ALLOWED) <= names
