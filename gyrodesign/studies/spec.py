"""Study files (``studies/*.toml``): a declarative description of one analysis and its claims.

::

    title = "Figure 5a: root loci of the original motorcycle and a fixed gyroscope"
    figure = "5a"                   # the paper's figure, if any
    description = "..."
    discussion = "..."              # where and why our numbers differ from the paper's
    kind = "modes"                  # modes | frequency_response | cornering |
                                    # gyroscopic_torque | design_map
    vehicle = "reference"           # shipped set or a path relative to the study file

    [settings]                      # the kind's settings (see ``kinds.py``)
    speeds = "0.5:80:200"

    [[variants]]                    # each a configured vehicle
    name = "original"
    stabiliser = "none"             # none | fixed | free | passive
    overrides = { "steering.damping" = 9.0 }   # dotted file keys of the vehicle

    [[checks]]                      # claims, each met / not met with our number
    claim = "wobble unstable above about 53 m/s"
    type = "critical_speed"         # see ``checks.py``
    variant = "original"
    mode = "wobble"
    paper = 53.0
    tolerance = 0.2

Everything is validated before any computation: unknown keys, kinds, check
types, variant names or vehicle fields fail with one line naming them.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ParameterError
from ..files import is_file, read_toml
from ..problems.synthesis import load_problem
from ..robust.synthesis import synthesise
from ..stabilisers import STABILISERS, with_stabiliser
from ..stabilisers.active import (NAMED_SETPOINTS, design_schedule, resolve_schedule,
                                  validated_setpoints)
from ..validate import is_number, number_array, shown
from ..vehicle import load_vehicle
from ..vehicle.io import field_unit, vehicle_source
from ..vehicle.overrides import with_overrides
from ..vehicle.parameters import Vehicle
from .checks import CheckSpec, validate_check
from .kinds import KINDS, validate_on_vehicle, validate_settings
from .outputs import slug

__all__ = ["Variant", "StudySpec", "load_study", "parse_study"]

_TOP_KEYS = {"title", "figure", "description", "discussion", "kind", "vehicle", "settings",
             "variants", "checks"}
_VARIANT_KEYS = {"name", "stabiliser", "overrides", "schedule"}
# A study's name is its results folder and a variant's slug part of its data files' names:
# "...toml" would be the folder "..", "<img ...>" markup in the report.
SAFE_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Variant:
    """A named vehicle configuration of a study."""

    name: str
    stabiliser: str
    overrides: dict[str, Any]
    vehicle: Vehicle = field(repr=False)
    schedule: Any = field(default=None, repr=False)  # GainSchedule for an active stabiliser
    schedule_source: str = ""

    @property
    def legend(self) -> str:
        """The name as a figure's legend shows it: with the unit of the field it sets when
        it ends in that field's value ("k_s = 160" -> "k_s = 160 N m/rad"; "C_a x 0.25",
        a factor, stays as it is)."""
        match = re.search(r"(-?\d+(?:\.\d+)?)$", self.name)
        if match is None:
            return self.name
        for dotted, value in self.overrides.items():
            unit = field_unit(dotted)
            if (unit and is_number(value) and not isinstance(value, bool)
                    and math.isclose(float(match.group(1)), float(value), rel_tol=1e-9)):
                return f"{self.name} {unit}"
        return self.name


@dataclass(frozen=True)
class StudySpec:
    """A validated study."""

    name: str
    title: str
    figure: str | None
    description: str
    kind: str
    vehicle_source: str
    settings: dict[str, Any]
    variants: tuple[Variant, ...]
    checks: tuple[CheckSpec, ...]
    path: str | None = None
    discussion: str = ""

    def variant(self, name: str) -> Variant:
        for v in self.variants:
            if v.name == name:
                return v
        raise KeyError(name)

    def legend(self, name: str) -> str:
        """Variant ``name`` as the legends show it (``Variant.legend``); "k_s = 0", the base
        value, set by no override, takes the unit its siblings "k_s = 160 N m/rad" show."""
        own = self.variant(name).legend
        prefix = re.match(r"^(.*=)\s*-?\d+(?:\.\d+)?$", name)
        if own != name or prefix is None:
            return own
        for other in self.variants:
            legend = other.legend
            if other.name.startswith(prefix.group(1)) and legend != other.name:
                return f"{name}{legend[len(other.name):]}"
        return own


def load_study(path: str | Path, settings: dict[str, Any] | None = None,
               vehicle: str | None = None, design: bool = True) -> StudySpec:
    """Read and validate a study file, with ``settings`` in place of the file's own and
    ``vehicle`` (a shipped set or a file, relative to the working folder) in place of its
    base vehicle.  ``design=False`` validates an active variant's schedule without
    designing it (its ``schedule`` is None): the report checks every file so before any
    study runs (the LQR designs and LMI syntheses of the shipped studies took 5 s).

    Examples
    --------
    >>> import pathlib, gyrodesign as gd
    >>> studies = pathlib.Path(gd.__file__).parents[1] / "studies"     # the repository's
    >>> study = gd.load_study(studies / "fig06c_swing_axis.toml")
    >>> study.kind, len(study.variants)
    ('modes', 4)
    """
    path = Path(path)
    data = read_toml(path, "study")
    own = data.get("settings", {})
    if settings and isinstance(own, dict):   # (a file's non-table settings are refused below)
        data["settings"] = {**own, **settings}
    if vehicle:
        data["vehicle"] = vehicle_source(vehicle)
    return parse_study(data, name=path.stem, base_dir=path.parent, path=str(path),
                       design=design, overridden=frozenset(settings or ()))


def parse_setting(text: str) -> tuple[str, Any]:
    """``KEY=VALUE`` from the command line, VALUE read as a TOML value (a bare word is a
    string): ``pieces=8``, ``speeds="5:20"``, ``solver=SCS``."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ParameterError(f"--set {shown(text)}: must be KEY=VALUE, e.g. --set solver=SCS")
    try:
        return key.strip(), tomllib.loads(f"v = {value.strip()}")["v"]
    except (ValueError, RecursionError):   # not a TOML value (or a pathological one)
        return key.strip(), value.strip()


def parse_study(data: dict[str, Any], name: str, base_dir: Path | None = None,
                path: str | None = None, design: bool = True,
                overridden: frozenset[str] = frozenset()) -> StudySpec:
    """Validate a study given as a dict (as read from TOML); ``design``: as ``load_study``;
    ``overridden``: the settings given with ``--set``, which an error names."""

    where = path or name
    if not SAFE_NAME.fullmatch(name):
        raise ParameterError(f"{where}: study name {shown(name)}: must be a safe file name "
                             "(letters, digits, '_', '.', '-', starting with a letter or digit)")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise ParameterError(f"{where}: {unknown[0]}: unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})")
    for key in ("title", "kind", "vehicle"):
        if not isinstance(data.get(key), str):
            raise ParameterError(f"{where}: {key}: missing or not a string")
    for key in ("figure", "description", "discussion"):
        if not isinstance(data.get(key, ""), str):
            raise ParameterError(f"{where}: {key} = {shown(data[key])}: must be a string")
    for key in ("variants", "checks"):
        if not isinstance(data.get(key, []), list):
            raise ParameterError(f"{where}: {key}: must be an array of tables ([[{key}]])")
    kind = data["kind"]
    if kind not in KINDS:
        raise ParameterError(f"{where}: kind = {shown(kind)}: unknown analysis (allowed: "
                             f"{', '.join(KINDS)})")
    settings = validate_settings(kind, data.get("settings", {}), where, overridden)
    base = _base_vehicle(data["vehicle"], base_dir, where)
    raw_variants = data.get("variants") or [{"name": base.name, "stabiliser": "passive"
                                             if base.gyroscope else "none"}]
    variants = tuple(_variant(v, i, base, where, base_dir, design)
                     for i, v in enumerate(raw_variants))
    names = [v.name for v in variants]
    _unique_slugs(names, where)
    if kind == "design_map" and len(variants) > 1:
        raise ParameterError(f"{where}: variants: {len(variants)} variants ({', '.join(names)});"
                             " a design map maps one vehicle (one study per variant)")
    for variant in variants:         # every variant's box and axes before anything computes
        validate_on_vehicle(kind, settings, variant.vehicle, where if len(variants) == 1
                            else f"{where}: variant {shown(variant.name)}")
    checks = []
    for i, c in enumerate(data.get("checks", [])):
        checks.append(validate_check(c, f"{where}: checks[{i}]", names, kind,
                                     {v.name: v.vehicle for v in variants}))
    return StudySpec(name, data["title"], data.get("figure"), data.get("description", ""), kind,
                     data["vehicle"], settings, variants, tuple(checks), path,
                     data.get("discussion", ""))


def _unique_slugs(names: list[str], where: str) -> None:
    """Variant names unique, also as data file names: "Twin" and "twin" (or "a b" and "a_b")
    would overwrite each other's files."""
    seen: dict[str, str] = {}
    for name in names:
        other = seen.get(slug(name))
        seen[slug(name)] = name
        if other is not None:
            raise ParameterError(f"{where}: variants: names {shown(other)} and {shown(name)} "
                                 f"would share the data files *_{slug(name)}.* (names must differ other "
                                 "than in case and punctuation)")


def _base_vehicle(source: str, base_dir: Path | None, where: str) -> Vehicle:
    candidate = (base_dir / source) if base_dir is not None else Path(source)
    try:
        return load_vehicle(candidate if is_file(candidate) else source)
    except ParameterError as exc:
        raise ParameterError(f"{where}: vehicle: {exc}") from None


def _variant(raw: Any, index: int, base: Vehicle, where: str, base_dir: Path | None,
             design: bool = True) -> Variant:
    label = f"{where}: variants[{index}]"
    if not isinstance(raw, dict):
        raise ParameterError(f"{label}: must be a table")
    unknown = sorted(set(raw) - _VARIANT_KEYS)
    if unknown:
        raise ParameterError(f"{label}: {unknown[0]}: unknown key (allowed: {', '.join(sorted(_VARIANT_KEYS))})")
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        raise ParameterError(f"{label}: name: missing or not a string")
    stabiliser = raw.get("stabiliser", "passive" if base.gyroscope else "none")
    if stabiliser not in STABILISERS:
        raise ParameterError(f"{label} '{name}': stabiliser = {shown(stabiliser)}: must be one of "
                             f"{', '.join(STABILISERS)}")
    overrides = raw.get("overrides", {})
    if not isinstance(overrides, dict):
        raise ParameterError(f"{label} '{name}': overrides: must be a table of dotted vehicle fields")
    try:
        vehicle = with_stabiliser(with_overrides(base, overrides), stabiliser)
    except ParameterError as exc:
        raise ParameterError(f"{label} '{name}': overrides: {exc}") from None
    if "schedule" in raw and stabiliser != "active":
        raise ParameterError(f"{label} '{name}': schedule: only for stabiliser = 'active'")
    schedule, source = None, ""
    if stabiliser == "active":
        try:
            schedule, source = _schedule(raw.get("schedule", "table2"), vehicle, base_dir,
                                         design)
        except ParameterError as exc:
            raise ParameterError(f"{label} '{name}': schedule: {exc}") from None
    return Variant(name, stabiliser, dict(overrides), vehicle, schedule, source)


def _schedule(value: Any, vehicle: Vehicle, base_dir: Path | None, design: bool = True):
    """A schedule name (``"table2"``, ``"dense"``, ``"braking"``), a JSON file, or
    ``{ setpoints = [[u, q, r], ...], design_acceleration = a or [a, ...] }``; ``design``
    False: the input validated (the synthesis problem read, not solved), (None, "")."""
    if isinstance(value, str):
        if not design and value in NAMED_SETPOINTS:
            return None, ""
        sched = resolve_schedule(vehicle, value, base_dir)
        return sched, sched.source if value in NAMED_SETPOINTS else f"file {value}"
    if isinstance(value, dict) and set(value) == {"synthesis"}:
        # LMI synthesis from a problem file (relative to the study): its region and limits,
        # this variant's vehicle.

        if not isinstance(value["synthesis"], str):
            raise ParameterError(f"synthesis = {shown(value['synthesis'])}: must be the path of "
                                 "a synthesis problem file")
        path = Path(value["synthesis"])
        problem = load_problem(path if base_dir is None else Path(base_dir) / path)
        if not design:
            return None, ""
        result = synthesise(vehicle, problem.region, nodes=problem.nodes,
                            decay=problem.decay, limits=problem.limits,
                            uncertainty=problem.uncertainty(vehicle),
                            box_pieces=problem.box_pieces)
        if not result.feasible:
            raise ParameterError(f"synthesis from {path}: no gains ({result.status}"
                                 + (f"; {'; '.join(result.notes)}" if result.notes else "") + ")")
        return result.schedule, f"{result.schedule.source} (problem {path})"
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"setpoints", "design_acceleration"})
        if unknown:
            raise ParameterError(f"{unknown[0]}: unknown key (allowed: setpoints, "
                                 "design_acceleration, or synthesis alone)")
        points = value.get("setpoints")
        array = number_array(points, "setpoints", "") if isinstance(points, list) else None
        if array is None or array.ndim != 2 or array.shape[0] == 0 or array.shape[1] != 3:
            raise ParameterError("setpoints: must be a list of [speed m/s, q, r] triples")
        points = array.tolist()
        speeds = [p[0] for p in points]
        if len(set(speeds)) != len(speeds):
            raise ParameterError(f"setpoints: duplicate speeds {sorted(speeds)}")
        accel = value.get("design_acceleration", 0.0)
        accel = number_array(accel if isinstance(accel, list) else [accel],
                             "design_acceleration", "m/s^2")
        if accel.ndim != 1 or not accel.size:
            raise ParameterError("design_acceleration: must be a number or a list of numbers (m/s^2)")
        accel = accel.tolist()
        if not design:
            validated_setpoints(points, accel)
            return None, ""
        text = ", ".join(f"{u:g}" for u in sorted(speeds))
        return (design_schedule(vehicle, points, acceleration=accel),
                f"LQR at set-points {text} m/s (design a_x = "
                f"{', '.join(f'{a:g}' for a in accel)} m/s^2)")
    raise ParameterError(f"{shown(value)}: must be 'table2', 'dense', 'braking', a JSON file, or "
                         "a table of setpoints")
