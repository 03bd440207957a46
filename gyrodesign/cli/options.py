"""Options checked before any computation: numbers finite and in range, output paths
writable, and the vehicle with its stabiliser.

The library is imported inside each function (lazy on purpose: ``gyrodesign --help`` stays
under a second)."""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..errors import ParameterError

__all__ = ["checked", "configured_vehicle", "output_file", "output_folder"]


def checked(name: str, value, unit: str = "", low: float = -math.inf, high: float = math.inf,
            above: bool = False):
    """``value`` of option ``name`` if finite and within [low, high] (``above``: > low);
    ``ParameterError`` otherwise.  Click accepts "nan" and "inf" as floats and its ranges let
    NaN through, so every numeric option of every command comes here.  None (not given)
    passes."""
    from ..validate import is_number, shown

    if value is None:
        return value
    if not (is_number(value) and (value > low if above else value >= low) and value <= high):
        unit = f" {unit}" if unit else ""
        bound = ("" if low == -math.inf else f" {'>' if above else '>='} {low:g}{unit}") \
            if high == math.inf else f" from {low:g} to {high:g}{unit}"
        raise ParameterError(f"--{name} = {shown(value)}{unit}: must be a finite number{bound}")
    return value


def _nearest_existing(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    path = Path(os.path.abspath(path))
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    """``ParameterError`` unless a file can be created in ``folder`` (tried, then removed:
    permission bits say nothing when running as root, nor about a read-only file system)."""
    import tempfile

    if not folder.is_dir():
        raise ParameterError(f"--{option} '{target}': '{folder}' is a file, not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".gyrodesign-probe-"):
            pass
    except OSError as exc:
        raise ParameterError(f"--{option} '{target}': cannot write in '{folder}': "
                             f"{exc.strerror or exc}") from None


def output_folder(path, option: str = "out") -> Path:
    """``path`` as an output folder, checked before any computation: not an existing file,
    and it or its nearest existing ancestor a folder we can write in (the folder itself is
    made later, by the first write)."""
    if not str(path).strip():
        raise ParameterError(f"--{option} '': an empty path: give a folder")
    path = Path(path)
    if path.is_symlink() and not path.exists():
        raise ParameterError(f"--{option} '{path}': a symbolic link to nothing")
    if path.exists() and not path.is_dir():
        raise ParameterError(f"--{option} '{path}': is a file, not a folder")
    _probe_writable(_nearest_existing(path), option, path)
    return path


def output_file(path, option: str = "out") -> Path:
    """``path`` as an output file, checked before any computation: not an existing folder,
    and its folder writable or creatable (see ``_output_folder``)."""
    path = Path(path)
    if path.is_dir():
        raise ParameterError(f"--{option} '{path}': is a folder, not a file")
    _probe_writable(_nearest_existing(path.parent), option, path)
    return path


def configured_vehicle(vehicle: str, stabiliser: str, schedule: str, settings=()):
    """The vehicle with ``settings`` (``FIELD=VALUE`` texts, file units) and its stabiliser,
    and the gain schedule when that is active."""
    from ..stabilisers import with_stabiliser
    from ..stabilisers.active import resolve_schedule
    from ..studies.spec import parse_setting
    from ..vehicle import load_vehicle
    from ..vehicle.overrides import with_overrides

    base = load_vehicle(vehicle)
    if settings:
        base = with_overrides(base, dict(parse_setting(text) for text in settings))
    configured = with_stabiliser(base, stabiliser)
    gains = resolve_schedule(configured, schedule) if stabiliser == "active" else None
    return configured, gains
