"""The explorer's local web server: a Bokeh server on localhost, one ``page.Explorer`` per
browser session.

Bokeh rather than Panel: the explorer needs widgets, linked figures with hover and Python
callbacks on a server, which Bokeh has itself; Panel is a layer over Bokeh that would add its
own dependencies and nothing this page uses.  The server serves BokehJS itself (``server``
resources), so the page needs no network beyond localhost.
"""

from __future__ import annotations

import functools
import os
import socket

from bokeh.application import Application
from bokeh.application.handlers.function import FunctionHandler
from bokeh.server.server import Server

from ..errors import ParameterError
from .page import Explorer
from .state import Settings

__all__ = ["start_server"]


def _document(settings: Settings, doc) -> None:
    Explorer(doc, settings)


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def start_server(settings: Settings, port: int) -> Server:
    """A started Bokeh server on 127.0.0.1:``port`` (0: a free one) showing ``settings``;
    run it with ``server.io_loop.start()``, stop it with ``server.stop()``."""
    os.environ.setdefault("BOKEH_RESOURCES", "server")     # BokehJS from this server
    port = port or _free_port()
    app = Application(FunctionHandler(functools.partial(_document, settings)))
    try:
        server = Server({"/": app}, address="127.0.0.1", port=port,
                        allow_websocket_origin=[f"127.0.0.1:{port}", f"localhost:{port}"])
    except OSError as exc:
        raise ParameterError(f"--port {port}: cannot listen on 127.0.0.1:{port} "
                             f"({exc.strerror or exc}): choose another port") from None
    server.start()
    return server
