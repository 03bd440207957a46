"""Load, validate and save vehicle parameter files (TOML).

Validation is driven by the field specifications in ``parameters.py``: every
key must be known, every required key present, every number a number in its
range.  A failure raises :class:`ParameterError` with one line such as
``rear_tyre.relaxation_length = -0.2 m: must be > 0 m``.
"""

from __future__ import annotations

import dataclasses
import functools
import tomllib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomlkit

from ..errors import ParameterError
from ..files import atomic_write_text, is_file, parse_text, read_text
from ..validate import is_number, shown
from . import geometry
from .parameters import Vehicle

__all__ = [
    "load_vehicle",
    "parse_vehicle",
    "dump_vehicle",
    "vehicle_text",
    "save_vehicle",
    "shipped_vehicles",
    "vehicle_from_dict",
    "vehicle_to_dict",
    "field_unit",
    "vehicle_source",
]

_TRAIL_TOLERANCE = 1e-3  # m: stated and derived trail must agree to a millimetre


def shipped_vehicles() -> list[str]:
    """Names of the parameter sets shipped with gyrodesign.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.shipped_vehicles()
    ['benchmark_bicycle', 'paper_calibrated', 'reference', 'scooter', 'touring']
    """
    folder = resources.files("gyrodesign.vehicle") / "vehicles"
    return sorted(p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml"))


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load a shipped set by name (``"reference"``) or a TOML file by path (read by the one
    reader of input files, so that a directory or a binary file is one line too).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> bike = gd.load_vehicle("reference")
    >>> bike.name, bike.gyroscope.layout
    ('reference', 'single')
    """
    return parse_vehicle(vehicle_text(name_or_path), source=str(name_or_path))


def vehicle_text(name_or_path: str | Path) -> str:
    """The TOML text of a shipped set (by name) or of a vehicle file (by path)."""
    if not isinstance(name_or_path, (str, Path)):
        raise ParameterError(f"vehicle = {shown(name_or_path)}: must be the name of a shipped "
                             f"set ({', '.join(shipped_vehicles())}) or a file path")
    if str(name_or_path) in shipped_vehicles():
        resource = resources.files("gyrodesign.vehicle") / "vehicles" / f"{name_or_path}.toml"
        return resource.read_text(encoding="utf-8")
    hint = f" and not a shipped set (shipped: {', '.join(shipped_vehicles())})"
    return read_text(Path(name_or_path), "vehicle", hint)


def vehicle_source(name_or_path: str) -> str:
    """A ``--vehicle`` as a file names it: a shipped set's name, or an existing file's
    absolute path (so that it means the same from a study's or problem's own folder)."""
    path = Path(name_or_path)
    return str(path.resolve()) if is_file(path) else str(name_or_path)


def parse_vehicle(text: str, source: str = "<string>") -> Vehicle:
    """Parse and validate TOML text."""
    return vehicle_from_dict(parse_text(text, source, tomllib.loads, "TOML"))


def vehicle_from_dict(data: dict[str, Any]) -> Vehicle:
    """Build a validated :class:`Vehicle` from a dict in file units."""
    vehicle = _load_section(Vehicle, data, "")
    _check_vehicle(vehicle)
    return vehicle


def vehicle_to_dict(vehicle: Vehicle) -> dict[str, Any]:
    """The file representation (file units, file keys) of a vehicle."""
    return _dump_section(vehicle)


def dump_vehicle(vehicle: Vehicle, template: str | None = None) -> str:
    """TOML text of a vehicle; ``parse_vehicle(dump_vehicle(v)) == v`` up to round-off.

    Written to be read: arrays on one line, a matrix one row to a line.  With ``template``
    (the text of a vehicle file, e.g. the one it was read from) that file's comments and
    layout are kept and only what differs is rewritten (tomlkit keeps what tomllib drops).
    """
    document = tomlkit.document()
    if template is not None:
        try:
            document = tomlkit.parse(template)
        except tomlkit.exceptions.TOMLKitError:   # read by tomllib but not tomlkit: afresh
            pass
    _merge(document, vehicle_to_dict(vehicle))
    return tomlkit.dumps(document)


def _merge(table, data: dict) -> None:
    """``table`` (tomlkit) made to hold ``data``: equal values keep their text and comments."""
    for key in [k for k in table if k not in data]:
        del table[key]
    for key, value in data.items():
        if isinstance(value, dict):
            if not isinstance(table.get(key), dict):
                table[key] = tomlkit.table()
            _merge(table[key], value)
        elif key not in table or _plain(table[key]) != value:
            table[key] = _item(value)


def _plain(item):
    return item.unwrap() if hasattr(item, "unwrap") else item


def _item(value):
    """A value as tomlkit writes it readably: a matrix one row to a line."""
    if isinstance(value, list) and value and all(isinstance(row, list) for row in value):
        rows = tomlkit.array()
        rows.extend(value)
        return rows.multiline(True)
    return value


def file_fields(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A vehicle's file representation (``vehicle_to_dict``) as dotted field -> value."""
    if isinstance(tree, dict):
        return {k: v for key, sub in tree.items()
                for k, v in file_fields(sub, f"{prefix}{key}.").items()}
    return {prefix.rstrip("."): tree}


def differing_fields(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """The dotted fields, sorted, where two vehicles' file representations differ (numbers
    and arrays to 1e-12 relative; names and choices exactly; a field in one only)."""
    a, b = file_fields(a), file_fields(b)
    return [key for key in sorted(set(a) | set(b)) if not _same(a.get(key), b.get(key))]


def _same(x, y) -> bool:
    if x == y:
        return True
    try:
        x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    except (TypeError, ValueError):      # a name, a choice: equal or not
        return False
    return x.shape == y.shape and bool(np.allclose(x, y, rtol=1e-12, atol=0))


def save_vehicle(vehicle: Vehicle, path: str | Path) -> Path:
    """Write a vehicle to a TOML file atomically.

    Examples
    --------
    >>> import tempfile, pathlib, gyrodesign as gd
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> path = gd.save_vehicle(gd.load_vehicle("reference"), folder / "bike.toml")
    >>> gd.load_vehicle(path) == gd.load_vehicle("reference")
    True
    """
    return atomic_write_text(path, dump_vehicle(vehicle))


def field_unit(dotted: str) -> str:
    """The file unit of a dotted vehicle field (``"gyroscope.swing_stiffness"`` -> ``"N m/rad"``)."""
    if dotted == "gyroscope.angular_momentum":
        return "N m s"
    f = _field(dotted)
    return "" if f is None else _file_unit(f)


def field_label(dotted: str) -> str:
    """What a dotted vehicle field is, in words, for an axis or a legend
    (``"gyroscope.swing_stiffness"`` -> ``"swing spring k_s"``); the dotted name if unknown."""
    if dotted == "gyroscope.angular_momentum":
        return "angular momentum I_g Omega"
    f = _field(dotted)
    return dotted if f is None or not f.metadata.get("doc") else f.metadata["doc"]


def _field(dotted: str):
    """The dataclass field a dotted file name names, or None."""
    cls = Vehicle
    *tables, key = dotted.split(".")
    for t in tables:
        hints = _hints(cls)
        if t not in hints:
            return None
        cls = hints[t]
    if not dataclasses.is_dataclass(cls):
        return None
    return next((f for f in dataclasses.fields(cls) if (f.metadata.get("key") or f.name) == key),
                None)


# -- generic spec-driven conversion -------------------------------------------------------------

def _file_unit(f: dataclasses.Field) -> str:
    key = f.metadata.get("key") or f.name
    if key.endswith("_deg"):
        return "deg"
    if key.endswith("_rpm"):
        return "rpm"
    return f.metadata.get("unit", "")


def _strip_optional(tp):
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return next(a for a in typing.get_args(tp) if a is not type(None))
    return tp


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


@functools.cache
def _hints(cls) -> dict:
    """The field types of a dataclass of the file, Optional removed (cached: resolving the
    annotations was half the cost of building a vehicle, 4 ms, and a design map builds one
    per point)."""
    return {name: _strip_optional(tp) for name, tp in typing.get_type_hints(cls).items()}


@functools.cache
def _by_key(cls) -> dict:
    """The fields of a dataclass of the file by their key in the file."""
    return {(f.metadata.get("key") or f.name): f for f in dataclasses.fields(cls)}


def _load_section(cls, data: Any, path: str):
    if not isinstance(data, dict):
        raise ParameterError(f"{path or 'file'}: must be a table, got {type(data).__name__}")
    hints, by_key = _hints(cls), _by_key(cls)
    unknown = sorted(set(data) - set(by_key))
    if unknown:
        raise ParameterError(
            f"{_join(path, unknown[0])}: unknown key (allowed: {', '.join(sorted(by_key))})")
    values = {}
    for key, f in by_key.items():
        fpath = _join(path, key)
        if key not in data:
            if f.metadata.get("optional"):
                values[f.name] = f.default
                continue
            what = f.metadata.get("doc", "")
            unit = _file_unit(f)
            raise ParameterError(f"{fpath}: missing (required: {what}{', ' + unit if unit else ''})")
        values[f.name] = _convert(hints[f.name], f, data[key], fpath)
    return cls(**values)


def _convert(tp, f: dataclasses.Field, value: Any, path: str):
    if dataclasses.is_dataclass(tp):
        return _load_section(tp, value, path)
    if tp is str:
        if not isinstance(value, str):
            raise ParameterError(f"{path} = {shown(value)}: must be a string")
        choices = f.metadata.get("choices")
        if choices and value not in choices:
            raise ParameterError(f"{path} = {shown(value)}: must be one of {', '.join(choices)}")
        return value
    if tp is float:
        return _number(f, value, path)
    if tp == tuple[float, float]:
        return _position(f, value, path)
    return _tensor(f, value, path)


def _number(f: dataclasses.Field, value: Any, path: str) -> float:
    unit = _file_unit(f)
    what = f"{path} = {shown(value)}{' ' + unit if unit else ''}"
    scale = f.metadata.get("scale", 1.0)
    if not is_number(value):
        raise ParameterError(f"{what}: must be a finite number"
                             f"{_range_text(f.metadata, scale, unit)}")
    si = float(value) * scale
    _check_bounds(si, f.metadata, scale, unit, what)
    return si


def _check_bounds(si: float, m: dict, scale: float, unit: str, what: str) -> None:
    """``si`` within the field's gt/ge/lt/le bounds (SI); the message in file units."""
    for bound, ok, word in (("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">="),
                            ("lt", lambda a, b: a < b, "<"), ("le", lambda a, b: a <= b, "<=")):
        limit = m.get(bound)
        if limit is not None and not ok(si, limit):
            raise ParameterError(f"{what}: must be {word} {_fmt(limit / scale)}"
                                 f"{' ' + unit if unit else ''}{_range_text(m, scale, unit)}")


def _range_text(meta: dict, scale: float, unit: str) -> str:
    lo = meta["gt"] if meta.get("gt") is not None else meta.get("ge")
    hi = meta["lt"] if meta.get("lt") is not None else meta.get("le")
    if lo is None or hi is None:
        return ""
    return f" (allowed range {_fmt(lo / scale)} to {_fmt(hi / scale)}{' ' + unit if unit else ''})"


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def _position(f: dataclasses.Field, value: Any, path: str) -> tuple[float, float]:
    if not (isinstance(value, list) and len(value) == 2 and all(is_number(v) for v in value)):
        raise ParameterError(f"{path} = {shown(value)} m: must be [b, h], two numbers in m")
    for name, x in zip("bh", value):
        _check_bounds(float(x), f.metadata, 1.0, "m", f"{path} = {shown(value)} m: {name}")
    return (float(value[0]), float(value[1]))


def _tensor(f: dataclasses.Field, value: Any, path: str):
    what = f"{path} = {shown(value)} kg m^2"
    if not (isinstance(value, list) and len(value) == 3
            and all(isinstance(r, list) and len(r) == 3 and all(is_number(x) for x in r)
                    for r in value)):
        raise ParameterError(f"{what}: must be a 3x3 matrix of numbers")
    inertia = np.array(value, dtype=float)
    largest = float(np.abs(inertia).max())
    limit = f.metadata["le"]
    if largest > limit:
        raise ParameterError(f"{what}: entries must be between {_fmt(-limit)} and "
                             f"{_fmt(limit)} kg m^2 (largest {_fmt(largest)})")
    scale = max(largest, 1e-300)
    if np.abs(inertia - inertia.T).max() > 1e-9 * scale:
        raise ParameterError(f"{what}: must be symmetric")
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0.0:
        raise ParameterError(f"{path}: principal moments {_fmt_list(moments)} kg m^2: "
                             "must all be > 0 (positive definite)")
    if moments[2] > (moments[0] + moments[1]) * (1 + 1e-9):
        raise ParameterError(f"{path}: principal moments {_fmt_list(moments)} kg m^2: "
                             "the largest must be <= the sum of the other two (triangle inequality)")
    return tuple(tuple(float(x) for x in row) for row in inertia)


def _fmt_list(values) -> str:
    return "[" + ", ".join(_fmt(v) for v in values) + "]"


def _dump_section(obj) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None:
            continue
        key = f.metadata.get("key") or f.name
        if dataclasses.is_dataclass(value):
            out[key] = _dump_section(value)
        elif isinstance(value, float):
            out[key] = value / f.metadata.get("scale", 1.0)
        elif isinstance(value, tuple):
            out[key] = [list(r) if isinstance(r, tuple) else r for r in value]
        else:
            out[key] = value
    return out


# -- cross-field checks ------------------------------------------------------------------------

def _check_vehicle(v: Vehicle) -> None:
    for name in ("rear", "front"):
        wheel = getattr(v, f"{name}_wheel")
        tyre = getattr(v, f"{name}_tyre")
        path = f"{name}_wheel"
        spin_only = wheel.mass == 0.0 and wheel.diametral_inertia == 0.0
        if not spin_only and (wheel.mass == 0.0 or wheel.diametral_inertia == 0.0):
            raise ParameterError(
                f"{path}: mass = {_fmt(wheel.mass)} kg and diametral_inertia = "
                f"{_fmt(wheel.diametral_inertia)} kg m^2: must be both 0 (spin-only wheel, "
                "carried in the frame) or both > 0 (separate body)")
        if not spin_only and wheel.spin_inertia > 2.0 * wheel.diametral_inertia * (1 + 1e-9):
            raise ParameterError(
                f"{path}.spin_inertia = {_fmt(wheel.spin_inertia)} kg m^2: must be <= "
                f"2 x diametral_inertia = {_fmt(2 * wheel.diametral_inertia)} kg m^2 "
                "(triangle inequality)")
        if tyre.crown_radius >= wheel.radius:
            raise ParameterError(
                f"{name}_tyre.crown_radius = {_fmt(tyre.crown_radius)} m: must be < "
                f"{path}.radius = {_fmt(wheel.radius)} m")
    for path, body in (("rear_frame", v.rear_frame), ("front_frame", v.front_frame)):
        if body.position[1] <= 0.0:
            raise ParameterError(f"{path}.position = {list(body.position)} m: height h must be > 0 m")
    s = v.steering
    derived = geometry.normal_trail(v.front_wheel.radius, s.caster, s.fork_offset)
    if s.normal_trail is not None and abs(derived - s.normal_trail) > _TRAIL_TOLERANCE:
        raise ParameterError(
            f"steering.normal_trail = {_fmt(s.normal_trail)} m: disagrees with the trail "
            f"R_f sin(caster) - fork_offset = {_fmt(derived)} m derived from the geometry "
            f"(allowed difference {_TRAIL_TOLERANCE} m)")
    g = v.gyroscope
    if g is not None and g.spin_inertia > 2.0 * g.diametral_inertia * (1 + 1e-9):
        raise ParameterError(
            f"gyroscope.spin_inertia = {_fmt(g.spin_inertia)} kg m^2: must be <= 2 x "
            f"diametral_inertia = {_fmt(2 * g.diametral_inertia)} kg m^2 (triangle inequality)")
    r = v.rider
    if r is not None and r.pivot_distance >= r.position[1]:
        raise ParameterError(
            f"rider.pivot_distance = {_fmt(r.pivot_distance)} m: must be < the upper body's "
            f"height h_s = {_fmt(r.position[1])} m (the pivot is above the ground)")
