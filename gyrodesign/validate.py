"""Checks shared by every reader of user input: known keys, numbers in range, strings,
arrays of numbers, and how a bad value is shown (one-line errors).

Python's ``bool`` is an ``int``, TOML and JSON integers have no size limit and JSON has
``NaN``: a value counts as a number only if it is an ``int`` or ``float``, not a ``bool``,
and finite as a float (a 400-digit integer is not), so that ``speed = true`` or a
``1e400`` mass can never pass as a number.
"""

from __future__ import annotations

import math
import re
import sys

from .errors import ParameterError

__all__ = ["check_keys", "shown", "is_number", "real", "whole", "number", "integer", "text",
           "number_array", "positive_interval"]

_SHOWN_CHARS = 60   # a value in a message: longer reprs are cut (a message stays one line)
_ARRAY_DEPTH = 4    # the deepest number array any input has (gains: accelerations, speeds, states)


def shown(value) -> str:
    """``value`` as an error message shows it: its repr (a boolean ``true`` or ``false``), at
    most 60 characters, a huge integer by its digit count (its repr would fill the screen)."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 10 ** 18:
        return f"<a {len(str(abs(value)))}-digit integer>"
    try:
        text = _spelt(value)
    except RecursionError:   # lists nested hundreds deep (JSON and TOML allow it)
        return f"<{type(value).__name__} nested too deeply>"
    return text if len(text) <= _SHOWN_CHARS else text[:_SHOWN_CHARS - 3] + "..."


def _spelt(value) -> str:
    """``repr``, but a boolean as the files and the command line spell it (``true``: TOML and
    JSON), also in a list of numbers: ``speed = True`` named a word the user never wrote."""
    if isinstance(value, bool):
        return "true" if value else "false"
    text = repr(value)
    if isinstance(value, (list, tuple)) and not any(q in text for q in "'\""):  # no strings
        text = re.sub(r"\b(True|False)\b", lambda m: m.group().lower(), text)
    return text


def is_number(value) -> bool:
    """An ``int`` or ``float`` (not a ``bool``) that is a finite float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    if isinstance(value, int):
        return abs(value) <= sys.float_info.max
    return math.isfinite(value)


def real(value, field: str, unit: str, lo: float, hi: float) -> float:
    """``value`` as a float within [lo, hi]; else one line naming field, value, unit, range."""
    if not is_number(value) or not lo <= value <= hi:
        units = f" {unit}" if unit else ""
        raise ParameterError(f"{field} = {shown(value)}{units}: must be a number from {lo:g} "
                             f"to {hi:g}{units}")
    return float(value)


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
    return None if value is None else real(value, f"{where}{key}", unit, lo, hi)


def whole(value, field: str, unit: str, lo: int, hi: int) -> int:
    """``value`` as an int within [lo, hi]: a whole number, so that ``intervals = 2.5`` is
    refused rather than cut to 2."""
    if not is_number(value) or not lo <= value <= hi or not float(value).is_integer():
        units = f" {unit}" if unit else ""
        raise ParameterError(f"{field} = {shown(value)}{units}: must be a whole number from "
                             f"{lo:g} to {hi:g}{units}")
    return int(value)


def integer(table: dict, key: str, where: str, lo: int, hi: int, unit: str, default=None):
    """table[key] as an int within [lo, hi] (``default`` when absent; None stays None)."""
    value = table.get(key, default)
    return None if value is None else whole(value, f"{where}{key}", unit, lo, hi)


def text(table: dict, key: str, where: str, default=None) -> str:
    """table[key] as a string (``default`` when absent); a number or table is refused."""
    value = table.get(key, default)
    if not isinstance(value, str):
        raise ParameterError(f"{where}{key} = {shown(value)}: must be a string")
    return value


def number_array(value, field: str, unit: str, lo: float = -math.inf, hi: float = math.inf):
    """``value`` (nested lists of numbers, as read from JSON or TOML) as a float array, every
    entry within [lo, hi]: a ragged nesting, a bool, a string, a non-finite number or lists
    nested deeper than ``_ARRAY_DEPTH`` (no recursion to Python's limit) is refused."""
    import numpy as np

    what = f"{field} = {shown(value)}{' ' + unit if unit else ''}"

    def leaves(v, depth):
        if isinstance(v, (list, tuple)) and depth < _ARRAY_DEPTH:
            return [leaves(x, depth + 1) for x in v]
        if depth == 0 or not is_number(v):
            raise ParameterError(f"{what}: must be a list of finite numbers")
        return float(v)

    nested = leaves(value, 0)
    try:
        array = np.array(nested, dtype=float)
    except ValueError:   # ragged: rows of different lengths
        raise ParameterError(f"{what}: rows must all have the same length") from None
    if array.size and not (lo <= array.min() and array.max() <= hi):
        raise ParameterError(f"{what}: every entry must be from {lo:g} to {hi:g}"
                             f"{' ' + unit if unit else ''}")
    return array


def positive_interval(table: dict, key: str, where: str, unit: str, default) -> tuple[float, float]:
    """table[key] as [LOW, HIGH] with 0 < LOW < HIGH (``default`` when absent)."""
    value = table.get(key, default)
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(is_number(b) for b in value) or not 0 < value[0] < value[1]):
        raise ParameterError(f"{where}{key} = {shown(value)} {unit}: must be [LOW, HIGH] with "
                             "0 < LOW < HIGH")
    return float(value[0]), float(value[1])
