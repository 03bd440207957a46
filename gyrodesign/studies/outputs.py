"""What a study's analysis produces, and how its data files are named."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["KindResult", "slug"]


@dataclass
class KindResult:
    """What a kind produced: measurements per variant, data files and figures."""

    measurements: dict[str, Any]
    data: dict[str, str] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)


def slug(name: str) -> str:
    """A variant's name as its data files name it (``modes_<slug>.csv``)."""
    return "".join(c if c.isalnum() else "_" for c in name).strip("_").lower()
