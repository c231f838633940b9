"""The live explorer in the browser (``drivetrain explore``).

:class:`~drivetrain.explore.state.ExplorerState` holds the vehicle, its modification and every
number the views show, without any web framework (unit-tested on its own);
:mod:`drivetrain.explore.app` lays it out with Panel and Bokeh; :func:`serve` runs the local
server. Panel is imported only by the app and the server.
"""

from __future__ import annotations

from drivetrain.explore.state import ExplorerState

__all__ = ["ExplorerState", "serve"]


def __getattr__(name: str) -> object:
    if name == "serve":
        from drivetrain.explore.server import serve

        return serve
    raise AttributeError(f"module 'drivetrain.explore' has no attribute {name!r}")
