"""What a study's analysis produces, and how its data files are named."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["KindResult", "netcdf_bytes", "slug"]


@dataclass
class KindResult:
    """What a kind produced: measurements per variant, data files (text, or bytes for
    NetCDF), figures, and the sweep tasks that failed (each named with its error)."""

    measurements: dict[str, Any]
    data: dict[str, str | bytes] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    failures: tuple[str, ...] = ()


def netcdf_bytes(dataset) -> bytes:
    """``dataset`` (an ``xarray.Dataset``) as NetCDF 3 by scipy's writer: no library beyond
    the dependencies, and no date in the file, so equal data gives equal bytes."""
    return bytes(dataset.to_netcdf(engine="scipy"))


def slug(name: str) -> str:
    """A variant's name as its data files name it (``modes_<slug>.csv``)."""
    return "".join(c if c.isalnum() else "_" for c in name).strip("_").lower()
