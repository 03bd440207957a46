"""gyrodesign explore: the interactive design explorer in the browser.

The library is imported inside the command (lazy on purpose: ``gyrodesign --help`` stays
under a second, and Bokeh is imported only here)."""

from __future__ import annotations

import typer

from .app import app
from .options import checked
from .terminal import console


@app.command()
def explore(
    vehicle: str = typer.Option("reference", help="Shipped set name or vehicle TOML file."),
    port: int = typer.Option(5006, help="Port on 127.0.0.1 (0: a free one)."),
    no_browser: bool = typer.Option(False, "--no-browser", help="Do not open a browser: "
                                    "print the address only (headless use)."),
) -> None:
    """Start the design explorer, a local web page: move the gyroscope's angular momentum,
    swing stiffness and damping, swing axis, the stabiliser and the speeds, and watch the
    modes, critical speeds, a frequency response and the design-map point move. Ctrl-C stops it.

    Example: gyrodesign explore --vehicle reference --port 5006
    """
    import webbrowser

    from ..explorer.server import start_server
    from ..explorer.state import Settings
    from ..vehicle import load_vehicle

    checked("port", port, "", 0, 65535)
    base = load_vehicle(vehicle)
    settings = Settings(base, vehicle, "passive" if base.gyroscope is not None else "none")
    settings.configured()
    server = start_server(settings, port)
    address = f"http://127.0.0.1:{server.port}/"
    console.print(f"gyrodesign explorer at {address} (Ctrl-C stops it)", highlight=False)
    if not no_browser:
        webbrowser.open(address)
    try:
        server.io_loop.start()
    except KeyboardInterrupt:
        console.print("explorer stopped", highlight=False)
    finally:
        server.stop()
