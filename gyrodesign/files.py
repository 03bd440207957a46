"""Atomic file output (write to a temporary file beside the target, then rename, so an
interrupted run never leaves a half-written result behind), output folders marked
``INCOMPLETE`` while a run changes them, and reading the JSON and TOML inputs with one-line
errors.

A run killed outright (SIGKILL, a power cut) cannot remove its temporary file, and leaves a
folder with some files new and some from the run before: ``start_output`` removes such
temporaries and writes the marker before a run's first file, ``finish_output`` removes the
marker after its last one, so a folder without the marker holds one run's complete set.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
import tomllib
from pathlib import Path

from .errors import ParameterError

__all__ = ["INCOMPLETE", "atomic_write_text", "atomic_write_bytes", "csv_text", "finish_output",
           "read_json", "read_toml", "start_output"]

# The marker file of a folder that a run is changing (or that a killed run left part-written).
INCOMPLETE = "INCOMPLETE"

# The temporary files of atomic_write_bytes: ".NAME." + mkstemp's 8 random characters + ".tmp".
_TEMPORARY = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.chmod(tmp, 0o644)   # mkstemp's 0600 would keep results from their readers
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically and return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def start_output(folder: str | os.PathLike, what: str, remove: tuple[str, ...] = ()) -> Path:
    """Before a run writes into ``folder`` (``what`` it will hold): remove the temporary files
    a killed run left in its tree, write the ``INCOMPLETE`` marker, then delete ``remove``
    (an earlier run's summaries, which would describe data this run replaces)."""
    folder = Path(folder)
    for path in folder.rglob(".*.tmp"):
        if _TEMPORARY.fullmatch(path.name) and path.is_file():
            path.unlink(missing_ok=True)
    atomic_write_text(folder / INCOMPLETE, f"{what} is being written here, or its run was "
                      "stopped: the files beside this one may be partly from an earlier run. "
                      "A finished run removes this file.\n")
    for name in remove:
        (folder / name).unlink(missing_ok=True)
    return folder / INCOMPLETE


def finish_output(folder: str | os.PathLike) -> None:
    """After a run's last file: the folder holds its complete set, so the marker goes."""
    (Path(folder) / INCOMPLETE).unlink(missing_ok=True)


def csv_text(columns: dict) -> str:
    """CSV text of named, equally long numeric columns (10 significant digits)."""
    import numpy as np

    data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    lines = [",".join(columns)] + [",".join(f"{x:.10g}" for x in row) for row in data]
    return "\n".join(lines) + "\n"


def _read(path, what: str, parse, error, kind: str, hint: str):
    path = Path(path)
    try:
        return parse(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"{what} '{path}': no such file{hint}") from None
    except error as exc:
        raise ParameterError(f"{what} '{path}': not valid {kind}: {exc}") from None


def read_json(path, what: str, hint: str = ""):
    """The parsed JSON file; ``ParameterError`` naming ``what`` if missing or malformed."""
    return _read(path, what, json.loads, json.JSONDecodeError, "JSON", hint)


def read_toml(path, what: str, hint: str = "") -> dict:
    """The parsed TOML file; ``ParameterError`` naming ``what`` if missing or malformed."""
    return _read(path, what, tomllib.loads, tomllib.TOMLDecodeError, "TOML", hint)
