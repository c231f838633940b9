"""The live explorer in the browser (``drivetrain explore``).

:class:`~drivetrain.explore.state.ExplorerState` holds the vehicle, its modification and every
number the views show, without any web framework (unit-tested on its own);
:mod:`drivetrain.explore.app` lays it out with Panel and Bokeh; :func:`serve` runs the local
server. Panel is imported only by the app and the server.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drivetrain._exports import lazy_exports

if TYPE_CHECKING:
    from drivetrain.explore.server import serve
    from drivetrain.explore.state import ExplorerState

__getattr__, __dir__, __all__ = lazy_exports(
    __name__, {"ExplorerState": "state", "serve": "server"})
