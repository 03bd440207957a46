"""The ``gyrodesign`` command line: parses, calls the library, prints with Rich.

One module per verb group, each registering its commands on the root ``app``
(``app.py``: exit codes and one-line errors); no domain logic here: a command checks its
options, calls one library or application function and prints what it returns.
"""

from .app import app, main
from . import vehicle, studies, analysis, robust, solve, bench, export, explore  # noqa: F401,E402 - register

__all__ = ["app", "main"]
