"""Parsing of ranges given on the command line and in study files (``START:STOP:N``)."""

from __future__ import annotations

import numpy as np

from .errors import ParameterError
from .validate import shown

__all__ = ["parse_range", "MAX_POINTS"]

MAX_POINTS = 100_000


def parse_range(text: str, field: str = "speeds", unit: str = "m/s", minimum: float = 0.0,
                maximum: float = 200.0, most: int = MAX_POINTS) -> np.ndarray:
    """``"0.5:80:200"`` -> 200 evenly spaced values from 0.5 to 80, validated (2 to ``most``
    values)."""
    ends = f"{unit}, {unit}, count" if unit else "two numbers and a count"
    usage = f"must be START:STOP:N ({ends}), e.g. 0.5:80:200"
    parts = str(text).split(":")
    if len(parts) != 3:
        raise ParameterError(f"{field} = {shown(text)}: {usage}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = int(parts[2])
    except ValueError:
        raise ParameterError(f"{field} = {shown(text)}: {usage}") from None
    if not (np.isfinite(start) and np.isfinite(stop)):
        raise ParameterError(f"{field} = {shown(text)}: START and STOP must be finite"
                             + (f" ({unit})" if unit else ""))
    if not minimum <= start < stop <= maximum:
        raise ParameterError(f"{field} = {shown(text)}: need {minimum:g} <= START < STOP <= "
                             f"{maximum:g}" + (f" {unit}" if unit else ""))
    if not 2 <= count <= most:
        raise ParameterError(f"{field} = {shown(text)}: N = {shown(count)} must be between 2 "
                             f"and {most}")
    return np.linspace(start, stop, count)


def parse_interval(text: str, field: str, unit: str, minimum: float, maximum: float
                   ) -> tuple[float, float]:
    """``"-4:0"`` -> (-4.0, 0.0), validated (a single value ``"-4"`` is the interval [-4, -4])."""
    usage = f"must be LOW:HIGH in {unit} (or one value), e.g. -4:0"
    parts = str(text).split(":")
    try:
        values = [float(x) for x in parts]
    except ValueError:
        raise ParameterError(f"{field} = {shown(text)}: {usage}") from None
    if len(values) == 1:
        values *= 2
    if len(values) != 2:
        raise ParameterError(f"{field} = {shown(text)}: {usage}")
    if not all(np.isfinite(values)):
        raise ParameterError(f"{field} = {shown(text)}: LOW and HIGH must be finite ({unit})")
    low, high = values
    if not minimum <= low <= high <= maximum:
        raise ParameterError(f"{field} = {shown(text)}: need {minimum:g} <= LOW <= HIGH <= "
                             f"{maximum:g} {unit}")
    return low, high
