"""Serving the explorer: a local Panel (Bokeh) server, bound to 127.0.0.1 unless told otherwise.

Why Panel on Bokeh: a maintained framework of the scientific Python ecosystem (HoloViz) that
keeps the state in Python, next to the analyses, and sends only the changed properties of the
page over a websocket - a slider move costs one message each way and a redraw of the changed
data sources. Dash (Plotly) re-sends whole figures through stateless HTTP callbacks; Voila and
Streamlit re-run a notebook or a script per interaction; none of them is lighter.
"""

from __future__ import annotations

import errno
import gc
import signal
import socket
import sys
from typing import TYPE_CHECKING, Any

from drivetrain.errors import ParameterError

if TYPE_CHECKING:
    from drivetrain.vehicles import Vehicle

__all__ = ["LOCAL_HOSTS", "check_port", "serve"]

LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
"""Addresses that only this machine reaches (no warning)."""


def check_port(host: str, port: int) -> int:
    """The port to serve on: ``port`` if it is free on ``host``, a free one for ``port`` 0.

    Raises
    ------
    ParameterError
        Naming ``--port`` when the port is in use or out of range, ``--host`` when the address
        cannot be bound.
    """
    if not 0 <= port <= 65535:
        raise ParameterError("out of range", key="--port", value=port, expected="0 .. 65535")
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    with socket.socket(family, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise ParameterError("is in use by another program; choose another port or "
                                     "--port 0 for a free one", key="--port",
                                     value=port) from None
            if exc.errno in (errno.EACCES, errno.EPERM):
                raise ParameterError("needs privileges (ports below 1024); choose a port "
                                     "above 1024", key="--port", value=port) from None
            raise ParameterError(f"cannot listen on this address: {exc.strerror or exc}",
                                 key="--host", value=host,
                                 expected="an address of this machine, e.g. 127.0.0.1") from None
        except (socket.gaierror, UnicodeError) as exc:
            raise ParameterError(f"unknown address: {exc}", key="--host", value=host,
                                 expected="an address of this machine, e.g. 127.0.0.1") from None
        return int(probe.getsockname()[1])


def serve(vehicle: Vehicle, *, port: int = 5006, host: str = "127.0.0.1",
          browser: bool = True, save_folder: str = "", out: Any = None) -> None:
    """Serve the explorer of ``vehicle`` until Ctrl-C (or SIGTERM).

    Parameters
    ----------
    vehicle
        The vehicle as loaded.
    port
        TCP port; 0: a free one.
    host
        Address to listen on; anything but 127.0.0.1, localhost or ::1 is reachable from other
        machines (a warning is printed: the page has no log-in and can write files).
    browser
        Open the page in the default web browser.
    save_folder
        Default folder of the page's "Save" button.
    out
        Stream for the URL line (default standard output).
    """
    out = out or sys.stdout
    port = check_port(host, port)
    if host not in LOCAL_HOSTS:
        sys.stderr.write(f"warning: --host {host}: the explorer is reachable from other "
                         "machines; it has no log-in and its Save button writes files on "
                         "this one\n")
    import panel as pn
    from panel.io.server import get_server

    from drivetrain.explore.app import ExplorerApp, browser_setup

    def page() -> Any:
        app = ExplorerApp(vehicle, save_folder=save_folder)
        browser_setup(pn.state.curdoc)
        return app.layout

    ExplorerApp(vehicle, save_folder=save_folder)  # warm-up: imports, compiled kernels
    # what is loaded now (modules, compiled kernels) stays for the server's life: out of the
    # garbage collector's way. A full collection went through all of it (~1e6 objects) every
    # few updates and held one up by 0.1-0.2 s; now it goes through the sessions' objects.
    gc.collect()
    gc.freeze()
    shown = "localhost" if host in ("127.0.0.1", "localhost") else (
        f"[{host}]" if ":" in host else host)
    origins = ([f"localhost:{port}", f"127.0.0.1:{port}"] if host in LOCAL_HOSTS
               else ["*"])
    server = get_server(page, port=port, address=host, websocket_origin=origins, show=False,
                        start=False, title=f"drivetrain explore: {vehicle.name}",
                        verbose=False)
    url = f"http://{shown}:{server.port}/"
    stop_requested = []

    def stop(signum: int, frame: Any) -> None:
        stop_requested.append(signum)
        server.io_loop.add_callback_from_signal(server.io_loop.stop)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        server.start()
        out.write(f"drivetrain explore: {vehicle.name} at {url} (Ctrl-C stops it)\n")
        out.flush()
        if browser:
            server.io_loop.add_callback(_open, url)
        server.io_loop.start()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        server.stop()
        pn.state.kill_all_servers() if hasattr(pn.state, "kill_all_servers") else None
    out.write("drivetrain explore: stopped\n")
    out.flush()


def _open(url: str) -> None:
    import webbrowser

    webbrowser.open(url)
