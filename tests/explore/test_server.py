"""The explorer's command line and server checks, without a browser."""

from __future__ import annotations

import socket

import pytest

from drivetrain.errors import ParameterError
from drivetrain.explore.server import check_port


def test_a_free_port_is_kept_and_port_zero_picks_one():
    port = check_port("127.0.0.1", 0)
    assert 0 < port < 65536
    assert check_port("127.0.0.1", port) == port


def test_a_port_in_use_names_the_flag():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ParameterError, match="in use") as info:
            check_port("127.0.0.1", port)
    assert info.value.key == "--port" and info.value.value == port


@pytest.mark.parametrize(("host", "port", "key"), [("127.0.0.1", 70000, "--port"),
                                                   ("127.0.0.1", -1, "--port"),
                                                   ("no.such.host.invalid", 0, "--host"),
                                                   ("192.0.2.7", 0, "--host")])
def test_bad_host_or_port(host, port, key):
    with pytest.raises(ParameterError) as info:
        check_port(host, port)
    assert info.value.key == key


def test_cli_port_in_use_is_one_line_exit_2():
    import subprocess
    import sys

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        run = subprocess.run([sys.executable, "-m", "drivetrain", "explore", "--port",
                              str(port), "--no-browser"], capture_output=True, text=True,
                             timeout=120)
    assert run.returncode == 2
    assert run.stderr.count("\n") == 1 and f"'--port' = {port}" in run.stderr
    assert "Traceback" not in run.stderr and run.stdout == ""


@pytest.mark.slow
def test_another_host_warns_and_ctrl_c_stops_cleanly():
    import signal
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "drivetrain", "explore", "--host", "0.0.0.0",
                             "--port", "0", "--no-browser"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        warning = proc.stderr.readline()
        line = proc.stdout.readline()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert warning.startswith("warning: --host 0.0.0.0") and "no log-in" in warning
    assert "http://0.0.0.0:" in line
    assert proc.returncode == 0 and "stopped" in out and "Traceback" not in err
