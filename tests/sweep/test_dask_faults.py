"""Issue 17, sweeps on a real Dask cluster (scheduler and workers started as processes on
127.0.0.1, the workers' current folder elsewhere): the vehicle file travels as content; a
scheduler without workers, a lost worker and an unreachable scheduler end in one line, the first
two leaving a store that ``--resume`` continues, the last leaving nothing."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from typer.testing import CliRunner

from drivetrain.cli import app
from drivetrain.cli.sweep_cmd import partial_store
from drivetrain.sweep import run
from drivetrain.sweep.execute import ClusterError
from sweep.test_execution import _dask_cli, _free_port, _same
from sweep.test_resume_vehicle import _car

pytestmark = pytest.mark.slow  # starts a scheduler and workers (about a minute)

runner = CliRunner()

SPEC = '''vehicle = "my-car.toml"
seed = 4
[design]
method = "sobol"
samples = {samples}
chunk = {chunk}
[parameters]
c4 = {{ dist = "lognormal", rel_sd = 0.1 }}
c7 = {{ dist = "lognormal", rel_sd = 0.1, tie = ["c8"] }}
[[evaluate]]
kind = "modal"
use_case = "shuffle=1:1"
'''


class Cluster:
    """A ``dask scheduler`` and ``dask worker --no-nanny`` processes (cwd: ``elsewhere``)."""

    def __init__(self, folder):
        self.folder = folder
        self.elsewhere = folder / "elsewhere"
        self.elsewhere.mkdir(exist_ok=True)
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.log = open(folder / "dask.log", "a")
        self.env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
        self.scheduler = self._start(["scheduler", "--host", "127.0.0.1", "--port",
                                      str(self.port), "--no-dashboard"])
        self.workers: list[subprocess.Popen] = []
        self._wait_for_scheduler()

    def _wait_for_scheduler(self) -> None:
        import socket

        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1).close()
                return
            except OSError:
                time.sleep(0.2)
        raise RuntimeError("the scheduler did not start")

    def _start(self, args):
        return subprocess.Popen([*_dask_cli(), *args], stdout=self.log, stderr=self.log,
                                env=self.env, cwd=self.elsewhere)

    def add_worker(self, wait: bool = True) -> subprocess.Popen:
        worker = self._start(["worker", self.address, "--nthreads", "1", "--no-nanny",
                              "--no-dashboard", "--local-directory", str(self.elsewhere)])
        self.workers.append(worker)
        if wait:
            from distributed import Client

            with Client(self.address, timeout="30s") as client:
                client.wait_for_workers(len([w for w in self.workers if w.poll() is None]),
                                        timeout=60)
        return worker

    def close(self):
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self.log.close()


@pytest.fixture
def cluster(tmp_path):
    c = Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


@pytest.fixture
def client_folder(tmp_path, monkeypatch):
    """The client's folder: the vehicle file and the sweep file (no copy on the workers)."""
    folder = tmp_path / "client"
    folder.mkdir()
    monkeypatch.chdir(folder)
    _car(folder, c4="3000 N*m/rad")
    spec = folder / "spec.toml"
    spec.write_text(SPEC.format(samples=3000, chunk=500))
    return folder


def _one_line(output: str) -> str:
    lines = output.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in output, output
    return lines[0]


def test_the_vehicle_file_travels_as_content(cluster, client_folder):
    cluster.add_worker()
    assert not (cluster.elsewhere / "my-car.toml").exists()
    on_cluster = run("spec.toml", client=cluster.address)
    _same(on_cluster, run("spec.toml"))
    assert not on_cluster.errors


def test_no_workers_is_one_line_and_leaves_nothing(cluster, client_folder):
    started = time.monotonic()
    out = runner.invoke(app, ["sweep", "spec.toml", "-o", "result", "--scheduler",
                              cluster.address, "--worker-timeout", "3"])
    assert out.exit_code == 1, out.output
    line = _one_line(out.output)
    assert "has no workers" in line and cluster.address in line and "3 s" in line, line
    assert time.monotonic() - started < 60
    assert not (client_folder / "result").exists()
    assert not partial_store(client_folder / "result").exists()


def test_an_unreachable_scheduler_is_one_line_and_leaves_nothing(client_folder):
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = runner.invoke(app, ["sweep", "spec.toml", "-o", "result", "--scheduler", address,
                              "--worker-timeout", "3"])
    assert out.exit_code == 2
    line = _one_line(out.output)
    assert "--scheduler" in line and address in line and "cannot reach" in line, line
    assert not (client_folder / "result").exists()
    assert not partial_store(client_folder / "result").exists()


def test_losing_every_worker_is_one_line_and_resume_continues(cluster, client_folder):
    worker = cluster.add_worker()
    store = partial_store(client_folder / "result")

    def kill_the_worker(done, total, samples):
        if done == 1:
            os.kill(worker.pid, signal.SIGKILL)

    with pytest.raises(ClusterError) as err:
        run("spec.toml", client=cluster.address, store=store, on_block=kill_the_worker,
            worker_timeout=3)
    assert "lost every Dask worker" in str(err.value) and "\n" not in str(err.value)
    import xarray as xr

    done = int(xr.open_zarr(store, consolidated=False)["done"].sum())
    assert 1 <= done < 6
    cluster.add_worker()
    out = runner.invoke(app, ["sweep", "spec.toml", "-o", "result", "--resume", "--json",
                              "--scheduler", cluster.address])
    assert out.exit_code == 0, out.output
    stored = xr.open_zarr(client_folder / "result" / "sweep.zarr", consolidated=False)
    assert np.array_equal(stored["shuffle"].values, run("spec.toml").values("shuffle"))


def test_the_cli_reports_a_lost_cluster_in_one_line(cluster, client_folder):
    """The only worker is killed during a run of tip-in simulations: one line, exit 1, the
    store is kept for --resume."""
    cluster.add_worker()
    (client_folder / "spec.toml").write_text(
        SPEC.format(samples=64, chunk=2).replace('kind = "modal"\nuse_case = "shuffle=1:1"',
                                                 'kind = "tip-in"\nduration = 1.5'))
    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", "sweep", "spec.toml", "-o",
                             "result", "--scheduler", cluster.address, "--worker-timeout", "3"],
                            cwd=client_folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    store = partial_store(client_folder / "result")
    deadline = time.monotonic() + 90
    while not (store / "done").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    os.kill(cluster.workers[0].pid, signal.SIGKILL)
    try:
        _, err = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    line = _one_line(err)
    assert "Dask" in line and "--resume" in line, line
    assert store.exists()
