"""``drivetrain explore``: the live explorer in the browser (:mod:`drivetrain.explore`)."""

from __future__ import annotations

from typing import Annotated

import typer

from drivetrain.cli._common import DEFAULT_VEHICLE, print_error, user_errors, vehicle_from_cli


def register(app: typer.Typer) -> None:
    app.command("explore")(explore)


def explore(
    vehicle: Annotated[str, typer.Argument(help="Built-in vehicle name or TOML file.")] =
    DEFAULT_VEHICLE,
    port: Annotated[int, typer.Option(
        "--port", help="TCP port of the page; 0: a free one.")] = 5006,
    host: Annotated[str, typer.Option(
        "--host", help="Address to listen on. Default 127.0.0.1 (this machine only); any other "
                       "address makes the page reachable from other machines (a warning is "
                       "printed: it has no log-in and its Save button writes files).")]
    = "127.0.0.1",
    no_browser: Annotated[bool, typer.Option(
        "--no-browser", help="Do not open the page in the web browser.")] = False,
    save_folder: Annotated[str, typer.Option(
        "--save-folder", help="Default folder of the page's Save button.")] = "",
) -> None:
    """A live explorer in the browser: move a parameter, see every view follow.

    Sliders for every inertia, stiffness and damping (factor 0.1-10, log scale), the gear, the
    file's modifications as presets and a field for modification expressions; the
    eigenfrequency table of every gear with the use cases highlighted, the phi/kappa bars of a
    use case (paper Fig. 7-10), a mode shape, the Campbell diagram (Figure 11), the
    forced-response order cut of a spring, "how much" for a target frequency, a quick Monte
    Carlo, and Save (the modification as an expression and as a vehicle file). Prints its URL
    and opens it in the web browser (not with --no-browser); Ctrl-C stops it. Examples:

    \b
    drivetrain explore --no-browser
    drivetrain explore reference-6cyl --port 0 --no-browser
    """
    from drivetrain.explore.server import check_port, serve

    try:
        import panel  # noqa: F401
    except ImportError:
        print_error("drivetrain explore needs Panel: pip install 'drivetrain[explore]'")
        raise typer.Exit(code=2) from None
    with user_errors():
        car = vehicle_from_cli(vehicle)
        check_port(host, port)
        serve(car, port=port, host=host, browser=not no_browser, save_folder=save_folder)
