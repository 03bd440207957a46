"""Checks shared by the problem-file readers: known keys, numbers in range (one-line errors)."""

from __future__ import annotations

from .errors import ParameterError

__all__ = ["check_keys", "number", "positive_interval"]


def check_keys(data: dict, keys: dict[str, set[str]], where: str) -> None:
    """Every section of ``data`` a table with only the allowed keys ('' is the top level)."""
    for section, allowed in keys.items():
        table = data if not section else data.get(section, {})
        if not isinstance(table, dict):
            raise ParameterError(f"{where}[{section}]: must be a table")
        unknown = sorted(set(table) - allowed)
        if unknown:
            raise ParameterError(f"{where}{(section + '.') if section else ''}{unknown[0]}: "
                                 f"unknown key (allowed: {', '.join(sorted(allowed))})")


def number(table: dict, key: str, where: str, lo: float, hi: float, unit: str, default=None):
    """table[key] as a float within [lo, hi] (``default`` when absent; None stays None)."""
    value = table.get(key, default)
    if value is None:
        return None
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not lo <= value <= hi:
        raise ParameterError(f"{where}{key} = {value!r} {unit}: must be a number from {lo:g} "
                             f"to {hi:g} {unit}")
    return float(value)


def positive_interval(table: dict, key: str, where: str, unit: str, default) -> tuple[float, float]:
    """table[key] as [LOW, HIGH] with 0 < LOW < HIGH (``default`` when absent)."""
    value = table.get(key, default)
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in value)
            or not 0 < value[0] < value[1]):
        raise ParameterError(f"{where}{key} = {value!r} {unit}: must be [LOW, HIGH] with "
                             "0 < LOW < HIGH")
    return float(value[0]), float(value[1])
