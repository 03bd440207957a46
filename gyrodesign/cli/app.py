"""The root command: its one-line errors and exit codes, ``--version``, and ``main``.

Exit codes: 0 success, 1 a failed check or an infeasible/unsolved problem,
2 bad input (the message names the field, value, unit and allowed range) or an output path
that cannot be written, 3 an internal error (a bug: one line, the traceback with
``GYRODESIGN_DEBUG=1``).  Every error is one line on stderr starting ``error:``.
"""

from __future__ import annotations

import os
import sys

import typer
from typer.core import TyperGroup

from .. import __version__
from ..errors import ParameterError
from .terminal import console, error_line

try:   # the base of Click's errors: Typer's vendored Click's (recent Typer), or Click's own
    from typer import TyperException as _ClickError
except ImportError:   # pragma: no cover - older Typer on Click
    from click import ClickException as _ClickError

__all__ = ["app", "main"]


def internal_error(exc: BaseException) -> int:
    """A bug, not bad input: one line naming it (exit 3), or with GYRODESIGN_DEBUG=1 the
    traceback, so that genuine bugs surface without looking like the user's fault."""
    if os.environ.get("GYRODESIGN_DEBUG", "") not in ("", "0"):
        raise exc
    error_line(f"internal error (a bug in gyrodesign, please report it): "
               f"{type(exc).__name__}: {exc} (GYRODESIGN_DEBUG=1 shows the traceback)")
    return 3


class _OneLineErrors(TyperGroup):
    """The root command: every bad input ends as one ``error:`` line and exit 2, whatever
    raised it: a ``ParameterError`` from the library (wherever in a command it is raised), an
    ``OSError`` (an output that cannot be written, a full disk) and Click's own usage errors
    (``--decay abc``, an unknown option: one line instead of Typer's usage box)."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):
        if not standalone_mode:
            return super().main(*args, standalone_mode=False, **kwargs)
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
        except _ClickError as exc:
            # no arguments: Typer has printed the help already (its own test, by class name)
            if type(exc).__name__ != "NoArgsIsHelpError":
                error_line(exc.format_message())
            code = exc.exit_code
        except typer.Abort:
            error_line("aborted")
            code = 1
        except ParameterError as exc:
            error_line(exc)
            code = 2
        except OSError as exc:
            error_line(os_message(exc))
            code = 2
        except Exception as exc:   # noqa: BLE001 - a bug: see _internal_error
            code = internal_error(exc)
        sys.exit(code if isinstance(code, int) else 0)


def os_message(exc: OSError) -> str:
    """'<path>: <reason>' for an OSError (no errno number: it says nothing to a user)."""
    where = f"'{exc.filename}': " if exc.filename else ""
    return f"{where}{exc.strerror or exc}"


app = typer.Typer(add_completion=False, no_args_is_help=True, cls=_OneLineErrors,
                  pretty_exceptions_enable=False,
                  help="Design gyroscopic stabilisers for motorcycles (Lot & Fleming).")


def _version(value: bool) -> None:
    if value:
        console.print(f"gyrodesign {__version__}", highlight=False)
        raise typer.Exit()


@app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="Print the version and exit.")) -> None:
    """Design gyroscopic stabilisers for motorcycles (Lot & Fleming)."""
    if os.environ.get("GYRODESIGN_COMPILE"):   # checked before any work, not deep in a run
        from ..native import mode   # lazy on purpose: native imports CasADi

        mode()


vehicle_app = typer.Typer(no_args_is_help=True, help="Check, show and list vehicle parameter sets.")
app.add_typer(vehicle_app, name="vehicle")
study_app = typer.Typer(no_args_is_help=True, help="Run and list design studies (studies/*.toml).")
app.add_typer(study_app, name="study")
report_app = typer.Typer(no_args_is_help=True, help="Reproduce the paper into one report.")
app.add_typer(report_app, name="report")
export_app = typer.Typer(no_args_is_help=True, help="Export a designed stabiliser for hardware.")
app.add_typer(export_app, name="export")


def main() -> None:  # pragma: no cover - console entry point
    app()
