"""Atomic file output (write to a temporary file beside the target, then rename, so an
interrupted run never leaves a half-written result behind), output folders marked
``INCOMPLETE`` while a run changes them, and the one reader of the JSON and TOML inputs:
whatever is wrong with a file is one line naming it.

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
           "remove_temporaries",
           "is_file", "parse_text", "read_json", "read_text", "read_toml", "start_output"]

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
    remove_temporaries(folder)
    atomic_write_text(folder / INCOMPLETE, f"{what} is being written here, or its run was "
                      "stopped: the files beside this one may be partly from an earlier run. "
                      "A finished run removes this file.\n")
    for name in remove:
        (folder / name).unlink(missing_ok=True)
    return folder / INCOMPLETE


def remove_temporaries(folder: str | os.PathLike) -> None:
    """Remove the temporary files of atomic writes a stopped process left under ``folder``."""
    folder = Path(folder)
    if folder.is_dir():
        for path in folder.rglob(".*.tmp"):
            if _TEMPORARY.fullmatch(path.name) and path.is_file():
                path.unlink(missing_ok=True)


def finish_output(folder: str | os.PathLike) -> None:
    """After a run's last file: the folder holds its complete set, so the marker goes."""
    (Path(folder) / INCOMPLETE).unlink(missing_ok=True)


def csv_text(columns: dict) -> str:
    """CSV text of named, equally long numeric columns (10 significant digits)."""
    import numpy as np

    data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    lines = [",".join(columns)] + [",".join(f"{x:.10g}" for x in row) for row in data]
    return "\n".join(lines) + "\n"


MAX_INPUT_BYTES = 16 * 2 ** 20   # an input file larger than this is not a parameter file


def read_text(path, what: str, hint: str = "") -> str:
    """The UTF-8 text of a user's input file (a UTF-8 byte-order mark is dropped); every way
    reading it can fail (missing, a directory, no permission, not UTF-8, a device that never
    ends) is one ``ParameterError`` line naming ``what`` and the file, never a traceback."""
    path = Path(path)
    label = f"{what} '{path}'"
    try:
        with open(path, "rb") as handle:
            data = handle.read(MAX_INPUT_BYTES + 1)
    except FileNotFoundError:
        raise ParameterError(f"{label}: no such file{hint}") from None
    except IsADirectoryError:
        raise ParameterError(f"{label}: is a directory, not a file") from None
    except PermissionError:
        raise ParameterError(f"{label}: permission denied") from None
    except OSError as exc:
        raise ParameterError(f"{label}: cannot be read ({exc.strerror or exc})") from None
    except ValueError:   # a NUL byte in the name
        raise ParameterError(f"{label}: not a valid file name") from None
    if len(data) > MAX_INPUT_BYTES:
        raise ParameterError(f"{label}: larger than {MAX_INPUT_BYTES // 2 ** 20} MB, not a "
                             "parameter file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{label}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                             f"{exc.start}; save the file as UTF-8)") from None


def is_file(path) -> bool:
    """Whether ``path`` names an existing regular file; a name no file can have (a NUL byte,
    longer than the system allows) is simply not one, instead of an OSError or ValueError."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


def parse_text(text: str, label: str, parse, kind: str):
    """``parse(text)``, any failure of the parser one ``ParameterError`` line: malformed
    input, a number too long to convert (ValueError), nesting deeper than Python's stack
    (RecursionError)."""
    try:
        return parse(text)
    except RecursionError:
        raise ParameterError(f"{label}: not valid {kind}: nested too deeply") from None
    except ValueError as exc:   # JSONDecodeError and TOMLDecodeError are ValueErrors
        raise ParameterError(f"{label}: not valid {kind}: {exc}") from None


def read_json(path, what: str, hint: str = ""):
    """The parsed JSON file; ``ParameterError`` naming ``what`` if unreadable or malformed."""
    return parse_text(read_text(path, what, hint), f"{what} '{path}'", json.loads, "JSON")


def read_toml(path, what: str, hint: str = "") -> dict:
    """The parsed TOML file; ``ParameterError`` naming ``what`` if unreadable or malformed."""
    return parse_text(read_text(path, what, hint), f"{what} '{path}'", tomllib.loads, "TOML")
