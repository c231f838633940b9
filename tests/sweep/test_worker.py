"""What a local pool worker loads and computes: the lazy ``drivetrain.methodology`` package keeps
its public API, a worker's import path stays free of the heavy libraries it does not use, its
dataset-free tip-in equals ``simulate(...).shuffle()`` bit for bit, and the spawn fallback of the
pool gives the same numbers as this process."""

from __future__ import annotations

import json
import multiprocessing
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivetrain.sweep import run
from drivetrain.sweep.spec import QUANTITIES
from sweep.test_execution import TIPIN, _same

# the public names of drivetrain.methodology as published before the package became lazy
PUBLIC = {
    "campbell": ["CampbellResult", "ConstantChain", "SpeedModel", "campbell", "engine_orders",
                 "order_name"],
    "groups": ["ParameterGroup", "make_groups", "scaled_vehicle"],
    "measures": ["Measure", "MeasureRanking", "balanced_step", "gain_matrix", "rank_measures"],
    "pareto": ["ParetoFront", "non_dominated", "pareto_front"],
    "sensitivities": ["UseCaseSensitivities", "use_case_sensitivities"],
    "tradeoff": ["TradeOff", "best_tradeoff", "variation_for_targets"],
    "use_cases": ["ResolvedUseCase", "default_use_cases", "parse_use_case",
                  "resolve_use_cases", "select_use_cases"],
    "variants": ["parse_named_modification", "variants"],
}


def _fresh(code: str) -> object:
    """Run ``code`` in a fresh interpreter; it prints one JSON value."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_methodology_package_is_lazy_and_every_public_name_is_the_submodules_object():
    code = f"""
import importlib, inspect, json, sys
import drivetrain.methodology.groups
light = [m for m in ("xarray", "scipy.optimize", "pandas") if m in sys.modules]
import drivetrain.methodology as pkg
public = {PUBLIC!r}
wrong = []
for sub, names in public.items():
    module = importlib.import_module("drivetrain.methodology." + sub)
    for name in names:
        exec(f"from drivetrain.methodology import {{name}} as value")
        if value is not getattr(module, name) or inspect.ismodule(value):
            wrong.append(name)
star = {{}}
exec("from drivetrain.methodology import *", star)
print(json.dumps([light, wrong, sorted(k for k in star if not k.startswith("__")),
                  sorted(pkg.__all__)]))
"""
    light, wrong, star, names = _fresh(code)
    assert light == []
    assert wrong == []
    expected = sorted(n for names in PUBLIC.values() for n in names)
    assert names == expected and star == expected


def test_names_shared_with_submodules_stay_the_functions_in_either_import_order():
    # the import system binds a loaded submodule to its package: campbell / variants must
    # still be the functions, whether the submodule or the name is imported first
    code = """
import inspect, json
import drivetrain.methodology.campbell, drivetrain.methodology.variants
from drivetrain.methodology import campbell, variants
import drivetrain.methodology as pkg
first = [inspect.isfunction(campbell), inspect.isfunction(variants),
         inspect.isfunction(pkg.campbell), inspect.isfunction(pkg.variants)]
print(json.dumps(first))
"""
    assert _fresh(code) == [True] * 4
    code = """
import inspect, json, sys
from drivetrain.methodology import campbell, variants
import drivetrain.methodology.campbell as c
from drivetrain.methodology.campbell import CampbellResult
import drivetrain.methodology as pkg
module = sys.modules["drivetrain.methodology.campbell"]
print(json.dumps([inspect.isfunction(pkg.campbell), pkg.campbell is module.campbell,
                  inspect.isfunction(pkg.variants), CampbellResult is module.CampbellResult]))
"""
    assert _fresh(code) == [True] * 4


def test_a_tipin_workers_import_path_loads_no_unused_heavy_library():
    from drivetrain.sweep.evaluate import problem_for

    spec = problem_for(TIPIN).spec.model_dump(mode="json")
    spec["evaluate"] = spec["evaluate"][:1]  # the tip-in only
    quantities = {f"{k[0]}\x00{k[1]}": v for k, v in QUANTITIES.items()}
    code = f"""
import json, sys
import numpy as np
from drivetrain.sweep.evaluate import warm_worker, worker_task
q = {{tuple(k.split("\\x00")): v for k, v in {quantities!r}.items()}}
warm_worker({spec!r}, q)
block = worker_task(0, 1, np.full((1, 2), 0.5))
heavy = ["xarray", "pandas", "pint", "SALib", "matplotlib", "zarr", "dask.array"]
print(json.dumps([[m for m in heavy if m in sys.modules], block.errors,
                  float(block.values["tipin_frequency"][0])]))
"""
    loaded, errors, frequency = _fresh(code)
    assert loaded == []
    assert errors == [""]
    assert 1.0 < frequency < 10.0  # a shuffle frequency (paper: 2-8 Hz)


@settings(max_examples=6, deadline=None)
@given(st.lists(st.floats(-0.4, 0.4), min_size=2, max_size=2))
def test_dataset_free_tipin_equals_simulate_shuffle_bit_for_bit(x):
    from drivetrain.simulation import TipIn, simulate
    from drivetrain.sweep.evaluate import _tipin_metrics, problem_for

    problem = problem_for(TIPIN)
    car = problem._scaled(np.array(x))
    tipin = TipIn(gear=1, vehicle_speed=20 / 3.6, torque=150.0, t_tip=0.3, duration=1.5)
    assert _tipin_metrics(car, tipin) == simulate(car, tipin).shuffle().to_dict()


def test_the_fork_servers_warm_up_runs_without_error():
    # its import swallows errors (a failed warm-up only slows the workers): call it directly
    from drivetrain.sweep import _warm

    _warm.warm()


@pytest.mark.slow
def test_spawn_fallback_pool_equals_this_process(monkeypatch):
    # platforms without a fork server (Windows) spawn every worker
    monkeypatch.setattr(multiprocessing, "get_all_start_methods", lambda: ["spawn"])
    spec = {**TIPIN, "evaluate": TIPIN["evaluate"][:1]}
    _same(run(spec, workers=2), run(spec, workers=1))
