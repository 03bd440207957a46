"""What every result of the library has: one success property, a dict, a file and its reader.

A result (``SimulationResult``, ``OCPResult``, ``ScheduleCertificate``, ``Synthesis``) is an
immutable value.  ``ok`` says whether it succeeded, in the result's own sense (the run
completed, IPOPT solved, the certificate is proved, the gains were found and re-checked);
``to_dict()`` is its JSON-ready content; ``save(path)`` writes that atomically and
``Type.load(path)`` reads it back, so that ``Type.load(r.save(p)).to_dict() == r.to_dict()``
(floats survive JSON exactly).  What a reader cannot trust -- a certificate's proof -- is
checked again on loading, never read.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from pathlib import Path

import numpy as np

from .errors import ParameterError
from .files import atomic_write_text, read_json

__all__ = ["Result", "plain"]


class Result:
    """The protocol (module doc): subclasses define ``ok``, ``to_dict`` and ``from_dict``."""

    @property
    def ok(self) -> bool:
        raise NotImplementedError

    def to_dict(self) -> dict:
        raise NotImplementedError

    @classmethod
    def from_dict(cls, data: dict):
        raise NotImplementedError

    def save(self, path: str | Path) -> Path:
        """Write ``to_dict()`` as JSON to ``path`` (atomically) and return the path."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | Path):
        """The result ``save`` wrote to ``path``; anything else is one ``ParameterError``
        line naming the file."""
        data = read_json(Path(path), cls.__name__)
        try:
            if not isinstance(data, dict):
                raise TypeError(f"a JSON object is needed, not {type(data).__name__}")
            return cls.from_dict(data)
        except (KeyError, TypeError, ValueError) as exc:
            what = f"missing {exc}" if isinstance(exc, KeyError) else str(exc)
            raise ParameterError(f"{path}: not a {cls.__name__} as gyrodesign saves one "
                                 f"({what})") from None


def plain(value):
    """A JSON-ready copy: numpy scalars and arrays to numbers and lists, dataclasses to
    dicts, enumerations to their values, a non-finite float to its name ("nan", "inf")."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist()) if value.dtype.kind == "f" else value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def array(value) -> np.ndarray:
    """A float array from its ``plain`` form (the names "nan", "inf", "-inf" included)."""
    return np.asarray(_floats(value), dtype=float)


def arrays(table: dict) -> dict[str, np.ndarray]:
    return {name: array(v) for name, v in table.items()}


def _floats(value):
    if isinstance(value, list):
        return [_floats(v) for v in value]
    return float(value) if isinstance(value, str) else value
