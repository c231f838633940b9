"""The same blocks through every executor: this process, a local spawn pool, a real Dask
cluster (scheduler and two workers started as processes on 127.0.0.1): equal bit for bit."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from drivetrain.sweep import run
from sweep.support import modal_spec

TIPIN = {"vehicle": "reference-6cyl", "seed": 5,
         "design": {"method": "sobol", "samples": 6, "chunk": 2},
         "parameters": {"c4": {"dist": "lognormal", "rel_sd": 0.1},
                        "c7": {"dist": "lognormal", "rel_sd": 0.1, "tie": ["c8"]}},
         "evaluate": [{"kind": "tip-in", "duration": 1.5},
                      {"kind": "response", "rpm": "800:3000:50"}]}


def _same(a, b) -> None:
    assert a.output_names == b.output_names
    assert np.array_equal(a.dataset["log_factor"].values, b.dataset["log_factor"].values)
    for name in a.output_names:
        assert np.array_equal(a.values(name), b.values(name), equal_nan=True), name
    assert np.array_equal(a.dataset["failed"].values, b.dataset["failed"].values)
    assert a.errors == b.errors


def test_local_pool_equals_this_process():
    spec = modal_spec(samples=3000, chunk=500)
    _same(run(spec, workers=2), run(spec, workers=1))


def test_time_simulations_pool_equals_this_process_and_are_physical():
    serial = run(TIPIN, workers=1)
    _same(run(TIPIN, workers=2), serial)
    # the tip-in shuffle frequency lies near the modal shuffle frequency of the simplified
    # chain (2.48 Hz for the nominal reference vehicle; the full model with tires shifts it)
    f = serial.values("tipin_frequency")
    assert np.all((f > 1.5) & (f < 4.0))
    assert np.all(serial.values("response") > 0)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask_cli() -> list[str]:
    exe = Path(sys.executable).with_name("dask")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


@pytest.mark.slow  # a real scheduler and workers, ~8 s: the full run (CI) starts them
def test_dask_cluster_equals_the_local_run(tmp_path):
    from distributed import Client

    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    log = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([*_dask_cli(), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], stdout=log, stderr=log, env=env)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [*_dask_cli(), "worker", address, "--nworkers", "1", "--nthreads", "1",
                 "--no-dashboard", "--local-directory", str(tmp_path)],
                stdout=log, stderr=log, env=env))
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            spec = modal_spec(samples=4000, chunk=500)
            _same(run(spec, client=client), run(spec, workers=1))
            _same(run(TIPIN, client=client), run(TIPIN, workers=1))
        # an address instead of a client: run() connects and disconnects itself
        spec = modal_spec(method="saltelli", samples=256, chunk=300)
        on_cluster = run(spec, client=address)
        _same(on_cluster, run(spec))
        assert on_cluster.to_dict() == run(spec).to_dict()
    finally:
        for p in procs[::-1]:
            p.terminate()
        deadline = time.monotonic() + 20
        for p in procs:
            try:
                p.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()
