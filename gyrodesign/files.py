"""Atomic file output: write to a temporary file beside the target, then rename.

An interrupted run therefore never leaves a half-written result behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_text", "atomic_write_bytes", "csv_text"]


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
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


def csv_text(columns: dict) -> str:
    """CSV text of named, equally long numeric columns (10 significant digits)."""
    import numpy as np

    data = np.column_stack([np.asarray(v, dtype=float) for v in columns.values()])
    lines = [",".join(columns)] + [",".join(f"{x:.10g}" for x in row) for row in data]
    return "\n".join(lines) + "\n"
