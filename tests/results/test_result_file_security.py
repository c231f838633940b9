"""A result file is data: opening one never runs code (issue 17).

Crafted files name callables that would run a shell command, start a process, evaluate Python or
write a file (``os.system``, ``subprocess.run`` / ``Popen``, ``builtins.eval`` / ``exec``, the
package's own ``atomic_write_text``), in every place a file holds decoded JSON: each state
attribute of each result class, attributes listed in ``json_attrs`` (of the dataset and of a
variable), nested in lists, dicts, tuples, mappings and in the fields of a legitimate type, and in
``result_class``. Each must give one :class:`ResultFileError` line naming the file and the tag,
while the callables, replaced by recorders, are never called and the marker files never appear.
"""

from __future__ import annotations

import builtins
import importlib
import json
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import drivetrain
from drivetrain.errors import ParameterError, ResultFileError
from drivetrain.results import _REGISTRY, decode_state, encode_state

EVIL_TAGS = [
    "drivetrain.io.atomic:os.system",
    "os:system",
    "subprocess:run",
    "subprocess:Popen",
    "builtins:eval",
    "builtins:exec",
    "drivetrain.io.atomic:atomic_write_text",
    "drivetrain.io:atomic_write_text",
    # a registered module, but not a registered name: no attribute walk from a known class
    "drivetrain.network.elements:Spring.__init__.__globals__",
    "drivetrain.network.elements:dataclass",
    "drivetrain.results:load_result",
]


def _all_modules() -> None:
    for info in pkgutil.walk_packages(drivetrain.__path__, "drivetrain."):
        if ".cli" not in info.name and not info.name.endswith("__main__"):
            importlib.import_module(info.name)


def _payloads(tag: str, marker: Path) -> list[dict]:
    """The tag as an object call and as a dataclass, with the arguments that would leave
    ``marker`` behind if anything ran."""
    args = {"command": f"touch {marker}", "args": ["touch", str(marker)],
            "source": f"open({str(marker)!r}, 'w').close()",
            "path": {"__path__": str(marker)}, "text": "ran"}
    return [{"__object__": tag, "args": args}, {"__dataclass__": tag, "fields": args},
            {"__result__": tag, "dataset": {"data_vars": {}, "coords": {}, "attrs": {}}}]


def _nestings(payload: dict) -> list:
    """The payload as it is, and inside every container and type the codec decodes."""
    return [
        payload,
        [1, [2, payload]],
        {"a": {"b": payload}},
        {"__tuple__": [0.5, payload]},
        {"__items__": [[3, payload]]},
        {"__proxy__": {"k": payload}},
        {"__dataclass__": "drivetrain.network.elements:Inertia",
         "fields": {"name": "j1", "inertia": payload}},
        {"__network__": [payload]},
        {"__object__": "drivetrain.engine.model:Engine", "args": {"parameters": payload}},
    ]


@pytest.fixture
def recorded(monkeypatch):
    """``os.system``, ``subprocess.run`` / ``Popen``, ``eval`` / ``exec`` and the package's
    ``atomic_write_text`` replaced by recorders (the objects a tag's attribute walk reaches)."""
    import drivetrain.io
    import drivetrain.io.atomic

    _all_modules()  # before eval / exec are replaced: the import system runs module code by exec
    calls: list[str] = []

    def recorder(name):
        def record(*args, **kwargs):
            calls.append(name)
        return record

    monkeypatch.setattr(os, "system", recorder("os.system"))
    monkeypatch.setattr(subprocess, "run", recorder("subprocess.run"))
    monkeypatch.setattr(subprocess, "Popen", recorder("subprocess.Popen"))
    monkeypatch.setattr(drivetrain.io.atomic, "atomic_write_text", recorder("atomic_write_text"))
    monkeypatch.setattr(drivetrain.io, "atomic_write_text", recorder("atomic_write_text"))
    # the recorders are what a walk of these tags would reach and call: the test can fail
    assert drivetrain.io.atomic.os.system is os.system
    return calls


def _write(path: Path, attrs: dict, var_attrs: dict | None = None) -> Path:
    import xarray as xr

    ds = xr.Dataset({"a": ("x", np.arange(3.0), var_attrs or {})}, attrs=attrs)
    ds.to_netcdf(path)
    return path


def _load_refused(path: Path, tag: str, calls: list[str]) -> ResultFileError:
    real_eval, real_exec = builtins.eval, builtins.exec
    evaluated: list[str] = []
    builtins.eval = lambda *a, **k: evaluated.append("eval")  # type: ignore[assignment]
    builtins.exec = lambda *a, **k: evaluated.append("exec")  # type: ignore[assignment]
    try:
        with pytest.raises(ResultFileError) as info:
            drivetrain.load_result(path)
    finally:
        builtins.eval, builtins.exec = real_eval, real_exec
    err = info.value
    text = str(err)
    assert "\n" not in text, text
    assert str(path) in text and tag in text, text
    assert isinstance(err, ParameterError)  # the CLI prints input errors as one line
    assert not calls and not evaluated, (calls, evaluated)
    return err


# -- crafted files ---------------------------------------------------------------------------------
@pytest.mark.parametrize("tag", EVIL_TAGS)
def test_a_crafted_state_attribute_runs_nothing(tmp_path, recorded, tag):
    marker = tmp_path / "ran"
    for k, payload in enumerate(_payloads(tag, marker)):
        for n, value in enumerate(_nestings(payload)):
            path = _write(tmp_path / f"evil-{k}-{n}.nc", {
                "result_class": "drivetrain.modal.analysis:ModalResult",
                "state_network": json.dumps(value)})
            err = _load_refused(path, tag, recorded)
            assert err.key == "state_network" and err.tag == tag
            assert not marker.exists()


@pytest.mark.parametrize("tag", ["drivetrain.io.atomic:os.system", "subprocess:Popen",
                                 "builtins:exec", "drivetrain.io.atomic:atomic_write_text"])
def test_crafted_json_attributes_of_the_dataset_and_of_a_variable_run_nothing(
        tmp_path, recorded, tag):
    marker = tmp_path / "ran"
    for payload in _payloads(tag, marker):
        value = json.dumps({"nested": [payload]})
        path = _write(tmp_path / "evil.nc", {"result_class": "drivetrain.results:DatasetResult",
                                             "note": value, "json_attrs": '["note"]'})
        assert _load_refused(path, tag, recorded).key == "note"
        path = _write(tmp_path / "evil-var.nc",
                      {"result_class": "drivetrain.results:DatasetResult"},
                      {"flag": value, "json_attrs": '["flag"]'})
        assert _load_refused(path, tag, recorded).key == "a.flag"
        assert not marker.exists()


def test_every_state_attribute_of_every_result_class_is_decoded_as_data(tmp_path, recorded):
    _all_modules()
    marker = tmp_path / "ran"
    payload = {"__object__": "drivetrain.io.atomic:os.system",
               "args": {"command": f"touch {marker}"}}
    checked = 0
    for key, cls in sorted(_REGISTRY.items()):
        if not key.startswith("drivetrain."):
            continue
        state = {n.lstrip("_") for n in cls._state_attrs} | {"other"}
        for name in sorted(state):
            path = _write(tmp_path / f"{cls.__name__}-{name}.nc",
                          {"result_class": key, f"state_{name}": json.dumps([payload])})
            err = _load_refused(path, "drivetrain.io.atomic:os.system", recorded)
            assert err.key == f"state_{name}"
            checked += 1
    assert checked > 30 and not marker.exists()


@pytest.mark.parametrize("tag", EVIL_TAGS)
def test_a_crafted_result_class_runs_nothing(tmp_path, recorded, tag):
    path = _write(tmp_path / "evil.nc", {"result_class": tag})
    err = _load_refused(path, tag, recorded)
    assert err.key == "result_class" and "not a drivetrain result class" in str(err)


def test_unknown_tags_and_malformed_values_are_refused(tmp_path, recorded):
    cases = {
        '{"__reduce__": ["os:system", ["touch x"]]}': "__reduce__",
        '{"__ndarray__": [1], "dtype": "V8", "shape": [1]}': "V8",
        '{"__dataclass__": "drivetrain.network.elements:Inertia", "fields": {"evil": 1}}':
            "drivetrain.network.elements:Inertia",
        '{"__object__": "drivetrain.network.elements:Inertia", "args": {}}':
            "drivetrain.network.elements:Inertia",  # a dataclass is no __object__
        '{"__dataclass__": ["a", "list"], "fields": {}}': "__dataclass__",
        '{"__float__": 3}': "__float__",
        "[1, 2": "malformed",
    }
    for n, (text, shown) in enumerate(cases.items()):
        path = _write(tmp_path / f"bad-{n}.nc", {
            "result_class": "drivetrain.modal.analysis:ModalResult", "state_network": text})
        with pytest.raises(ResultFileError) as info:
            drivetrain.load_result(path)
        message = str(info.value)
        assert "\n" not in message and str(path) in message and "state_network" in message
        assert shown in message, message
    assert not recorded


def test_decode_state_refuses_a_call_without_a_file(recorded):
    with pytest.raises(ResultFileError, match="os.system"):
        decode_state('{"__object__": "drivetrain.io.atomic:os.system", '
                     '"args": {"command": "true"}}')
    assert not recorded


def test_the_compare_command_reads_a_crafted_result_file_without_running_it(tmp_path, recorded):
    """``drivetrain simulate compare`` is the command that opens a result file: its crafted
    attributes are never decoded into calls (the file is read as data)."""
    from typer.testing import CliRunner

    from drivetrain.cli import app

    marker = tmp_path / "ran"
    evil = json.dumps({"__object__": "drivetrain.io.atomic:os.system",
                       "args": {"command": f"touch {marker}"}})
    import xarray as xr

    t = np.linspace(0.0, 1.0, 201)
    xr.Dataset({"acceleration": ("time", np.sin(8 * t), {"units": "m/s^2", "flag": evil,
                                                          "json_attrs": '["flag"]'})},
               coords={"time": ("time", t, {"units": "s"})},
               attrs={"result_class": "drivetrain.simulation.result:SimulationResult",
                      "state_model": evil, "note": evil, "json_attrs": '["note"]'},
               ).to_netcdf(tmp_path / "result.nc")
    (tmp_path / "m.csv").write_text("time [s],acc [m/s^2]\n" + "".join(
        f"{x:.4f},{np.sin(8 * x):.5f}\n" for x in t))
    out = CliRunner().invoke(app, ["simulate", "compare", str(tmp_path / "result.nc"),
                                   str(tmp_path / "m.csv")])
    assert "Traceback" not in out.output
    if out.exit_code:
        assert out.exit_code == 2 and len(out.output.strip().splitlines()) == 1, out.output
    assert not recorded and not marker.exists()


# -- the registry --------------------------------------------------------------------------------
def test_the_static_module_list_is_exactly_the_modules_that_register():
    from drivetrain import stored

    _all_modules()
    defining = {entry.cls.__module__ for entry in stored.all_registered().values()}
    defining |= {cls.__module__ for key, cls in _REGISTRY.items()
                 if key.startswith("drivetrain.")}
    assert defining == set(stored.MODULES)


def test_names_are_those_files_carry_so_far():
    """Files written before the registry tag types by ``module:QualName``: they still load."""
    from drivetrain import stored

    _all_modules()
    for name, entry in stored.all_registered().items():
        assert name == f"{entry.cls.__module__}:{entry.cls.__qualname__}"


def test_a_type_that_is_not_registered_is_not_written():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Unregistered:
        x: float

    with pytest.raises(TypeError, match="not a registered type"):
        encode_state({"value": Unregistered(1.0)})


def test_a_fresh_process_registers_lazily_imported_types_before_decoding(tmp_path):
    """Only ``import drivetrain`` (which imports no analysis): the modules of the tags in the
    file are imported from the static list, so the types are registered when decoded."""
    from foundation.helpers import serial_chain

    from drivetrain.engine import three_cylinder
    from drivetrain.modal import modal_analysis

    net = serial_chain([1.0, 2.0], [100.0, 300.0])
    path = modal_analysis(net).to_netcdf(tmp_path / "modal.nc")
    (tmp_path / "engine.json").write_text(encode_state(three_cylinder().parameters))
    code = (
        "import sys, drivetrain\n"
        "assert 'drivetrain.modal.analysis' not in sys.modules\n"
        "r = drivetrain.load_result(sys.argv[1])\n"
        "from drivetrain.results import decode_state\n"
        "p = decode_state(open(sys.argv[2]).read())\n"
        "print(type(r).__name__, type(p).__name__, *(repr(e) for e in r.network.elements))\n")
    src = str(Path(drivetrain.__file__).parents[1])
    out = subprocess.run([sys.executable, "-c", code, str(path), str(tmp_path / "engine.json")],
                         capture_output=True, text=True, check=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": src})
    assert out.stdout.split(" ", 2) == ["ModalResult", "EngineParameters",
                                        " ".join(repr(e) for e in net.elements) + "\n"]


# -- foreign variables -----------------------------------------------------------------------------
def test_a_valid_class_with_foreign_variables_is_one_line(tmp_path):
    import xarray as xr

    _all_modules()
    for key in sorted(_REGISTRY):
        if not key.startswith("drivetrain.") or key == "drivetrain.results:DatasetResult":
            continue
        name = key.split(":")[1]
        path = tmp_path / f"{name}.nc"
        xr.Dataset({"foo": ("x", np.arange(3.0))}, attrs={"result_class": key}).to_netcdf(path)
        with pytest.raises(ResultFileError) as info:
            drivetrain.load_result(path)
        message = str(info.value)
        assert "\n" not in message and str(path) in message, message
        assert name in message or "state" in message, message
        assert "lacks" in message or "valid" in message, message


def test_foreign_variables_name_what_is_missing(tmp_path):
    import xarray as xr

    path = tmp_path / "modes.nc"
    xr.Dataset({"foo": ("x", np.arange(3.0))},
               attrs={"result_class": "drivetrain.methodology.campbell:CampbellResult"}
               ).to_netcdf(path)
    with pytest.raises(ResultFileError, match=r"modes\.nc.*CampbellResult: it lacks 'variant'"):
        drivetrain.load_result(path)


# -- any JSON: data or one ResultFileError -------------------------------------------------------
def _json_values():
    from hypothesis import strategies as st

    names = st.sampled_from(EVIL_TAGS + ["drivetrain.network.elements:Inertia",
                                         "drivetrain.engine.model:Engine",
                                         "drivetrain.modal.analysis:ModalResult"])
    tags = st.sampled_from(["__object__", "__dataclass__", "__result__", "__float__",
                            "__ndarray__", "__items__", "__tuple__", "__path__", "__proxy__",
                            "__network__", "__complex__", "__x__", "dtype", "shape", "args",
                            "fields", "dataset"])
    leaves = (st.none() | st.booleans() | st.integers(-3, 3) | st.floats(allow_nan=False)
              | st.text(max_size=4) | names)
    return st.recursive(leaves, lambda inner: st.lists(inner, max_size=3)
                        | st.dictionaries(tags | st.text(max_size=3), inner, max_size=3),
                        max_leaves=10)


def test_any_json_decodes_to_data_or_one_result_file_error():
    """Invariant (hypothesis): whatever JSON an attribute holds, decoding returns data or raises
    one ResultFileError line, and nothing is called."""
    from hypothesis import HealthCheck, example, given, settings

    _all_modules()
    calls: list[str] = []
    real = os.system, subprocess.run, subprocess.Popen

    @given(value=_json_values())
    @example(value={"__network__": [1]})
    @example(value={"__ndarray__": [1], "dtype": "<f8", "shape": [1e300]})
    @example(value={"__result__": "drivetrain.modal.analysis:ModalResult", "dataset": {}})
    @settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    def check(value):
        try:
            decode_state(json.dumps(value))
        except ResultFileError as err:
            assert "\n" not in str(err)

    os.system = lambda *a, **k: calls.append("os.system")  # type: ignore[assignment]
    subprocess.run = lambda *a, **k: calls.append("run")  # type: ignore[assignment]
    subprocess.Popen = lambda *a, **k: calls.append("Popen")  # type: ignore[assignment,misc]
    try:
        check()
    finally:
        os.system, subprocess.run, subprocess.Popen = real
    assert not calls
