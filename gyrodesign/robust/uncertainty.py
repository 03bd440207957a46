"""Uncertain vehicle parameters: fields known only to lie in an interval (issue 20, item 1).

A stabiliser ships on a motorcycle whose rider, load and tyres are not the ones it was
designed on.  ``Uncertainty`` declares some vehicle fields uncertain, each over an interval
of its own file unit (``rear_tyre.cornering_stiffness=11:16`` or, relative to the vehicle's
value, ``=-20%:+20%``); a certificate over it speaks of every vehicle of the box.

The parameters are constant in time (a rider does not change weight mid-corner), so they
are scheduling-free coordinates of the LPV form: P may depend on them without a rate term.
In the normalised coordinates rho in [0, 1]^k of the box, the model's parameter vector is
affine, p(rho) = p_lo + sum_k rho_k (p_hi,k - p_lo) (checked: a field that reaches the model
non-affinely, the caster through the front frame's rotated inertia, is refused), so the
model's matrices are polynomials in rho wherever they are polynomials in those fields.

Besides the file's own fields, ``rider.scaled_mass`` (kg) is the upper body's mass with its
inertia scaled in proportion (the same build, heavier or lighter: radii of gyration kept).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model.parameters import flatten
from ..validate import shown
from ..vehicle.io import field_unit, file_fields, vehicle_to_dict
from ..vehicle.overrides import with_overrides

__all__ = ["MAX_SAMPLED", "MAX_UNCERTAIN", "UncertainParameter", "Uncertainty", "parse_uncertain",
           "scaled_rider", "vehicle_with"]

MAX_UNCERTAIN = 4    # in a certificate: its cells grow as (degree + 1)^k, beyond 4 nothing stays interactive
MAX_SAMPLED = 16     # in a Monte-Carlo study
_USAGE = ("must be FIELD=LOW:HIGH (the field's file unit) or FIELD=-20%:+20% (of the "
          "vehicle's value), e.g. rear_tyre.cornering_stiffness=-20%:+20%")


def scaled_rider(vehicle, mass: float):
    """``vehicle`` with its rider's upper body of ``mass`` kg and inertia scaled in proportion."""
    rider = vehicle_to_dict(vehicle).get("rider")
    if rider is None:
        raise ParameterError("rider.scaled_mass: the vehicle has no [rider] table")
    ratio = float(mass) / rider["mass"]
    inertia = [[x * ratio for x in row] for row in rider["inertia"]]
    return with_overrides(vehicle, {"rider.mass": mass, "rider.inertia": inertia})


# fields that are not in the file: name -> (unit, the vehicle's value, vehicle at a value)
DERIVED = {"rider.scaled_mass": ("kg", lambda v: v.rider.mass if v.rider else None,
                                 scaled_rider)}


@dataclass(frozen=True)
class UncertainParameter:
    """A vehicle field in [low, high] (file unit)."""

    field: str
    low: float
    high: float
    unit: str = ""

    def text(self) -> str:
        units = f" {self.unit}" if self.unit else ""
        return f"{self.field} in [{self.low:.6g}, {self.high:.6g}]{units}"

    def at(self, rho: float) -> float:
        """The value at the normalised coordinate ``rho`` in [0, 1]."""
        return self.low + rho * (self.high - self.low)


def vehicle_with(vehicle, values: dict):
    """``vehicle`` with the uncertain fields at ``values`` (field -> file value)."""
    plain = {k: v for k, v in values.items() if k not in DERIVED}
    out = with_overrides(vehicle, plain) if plain else vehicle
    for name, value in values.items():
        if name in DERIVED:
            out = DERIVED[name][2](out, value)
    return out


@dataclass(frozen=True)
class Uncertainty:
    """The box: uncertain parameters, each over its interval; empty = the exact vehicle.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> bike = gd.load_vehicle("reference")
    >>> box = gd.Uncertainty((gd.parse_uncertain("rider.scaled_mass=-20%:+20%", bike),
    ...                       gd.parse_uncertain("rear_tyre.cornering_stiffness=11:16", bike)))
    >>> print(box.text())
    rider.scaled_mass in [28, 42] kg; rear_tyre.cornering_stiffness in [11, 16] 1/rad
    >>> box.vehicle_at(bike, [1.0, 0.0]).rider.mass
    42.0
    """

    parameters: tuple[UncertainParameter, ...] = ()

    def __post_init__(self):
        names = [p.field for p in self.parameters]
        if len(set(names)) != len(names):
            twice = next(n for n in names if names.count(n) > 1)
            raise ParameterError(f"uncertain {twice}: declared twice")
        if len(names) > MAX_SAMPLED:
            raise ParameterError(f"uncertain: {len(names)} parameters; at most {MAX_SAMPLED}")
        if "rider.scaled_mass" in names and {"rider.mass", "rider.inertia"} & set(names):
            raise ParameterError("uncertain rider.scaled_mass: sets rider.mass and "
                                 "rider.inertia, which are declared uncertain too")

    def __len__(self) -> int:
        return len(self.parameters)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.field for p in self.parameters)

    def vehicle_at(self, vehicle, rho) -> "object":
        """``vehicle`` at the normalised point ``rho`` in [0, 1]^k of the box."""
        rho = np.atleast_1d(np.asarray(rho, dtype=float))
        return vehicle_with(vehicle, {p.field: p.at(float(r))
                                     for p, r in zip(self.parameters, rho)})

    def values_at(self, rho) -> dict[str, float]:
        return {p.field: p.at(float(r)) for p, r in zip(self.parameters, np.atleast_1d(rho))}

    def affine_parameters(self, vehicle) -> tuple[np.ndarray, np.ndarray]:
        """(p_lo, D): the model's parameter vector p(rho) = p_lo + D^T rho over the box (D of
        shape (k, len(p))), checked affine at the middle of each parameter's interval and at
        the box's centre; a field that reaches the model otherwise is refused."""
        names = list(flatten(vehicle))

        def p(rho):
            return np.fromiter(flatten(self.vehicle_at(vehicle, rho)).values(), dtype=float)

        k = len(self)
        low = p(np.zeros(k))
        D = np.array([p(np.eye(k)[j]) - low for j in range(k)]).reshape(k, low.size)
        for j, param in enumerate(self.parameters):
            if not np.any(D[j]):
                raise ParameterError(f"uncertain {param.field}: the model does not use it "
                                     "(nothing to be uncertain about)")
        for rho in [0.5 * np.eye(k)[j] for j in range(k)] + [np.full(k, 0.5)]:
            err = np.abs(p(rho) - (low + rho @ D))
            scale = np.abs(low) + np.abs(D).sum(axis=0) + 1e-300
            bad = np.flatnonzero(err > 1e-12 * scale)
            if bad.size:
                which = [self.parameters[j].field for j in np.flatnonzero(rho)]
                raise ParameterError(
                    f"uncertain {' and '.join(which)}: the model's parameter {names[bad[0]]} "
                    "does not depend affinely on it, so the LPV form cannot be exact in it")
        return low, D

    def text(self) -> str:
        return "; ".join(p.text() for p in self.parameters) or "no uncertain parameter"

    def to_dict(self) -> list:
        return [{"field": p.field, "low": p.low, "high": p.high, "unit": p.unit}
                for p in self.parameters]

    @classmethod
    def from_dict(cls, items) -> "Uncertainty":
        if not isinstance(items, list):
            raise ParameterError("uncertain: must be a list of {field, low, high, unit}")
        for d in items:
            if not (isinstance(d, dict) and isinstance(d.get("field"), str)
                    and all(isinstance(d.get(end), (int, float))
                            and not isinstance(d.get(end), bool) for end in ("low", "high"))
                    and isinstance(d.get("unit", ""), str)):
                raise ParameterError(f"uncertain: {shown(d)}: every entry needs field (text), "
                                     "low and high (numbers) and unit (text)")
        return cls(tuple(UncertainParameter(d["field"], float(d["low"]), float(d["high"]),
                                            d.get("unit", "")) for d in items))


def _nominal(vehicle, field: str) -> float:
    """The vehicle's value of an uncertain field (file unit), or one line why it cannot be."""
    if field in DERIVED:
        value = DERIVED[field][1](vehicle)
        if value is None:
            raise ParameterError(f"uncertain {field}: the vehicle has no [rider] table")
        return float(value)
    fields = file_fields(vehicle_to_dict(vehicle))
    if field not in fields:
        close = (difflib.get_close_matches(field, list(fields), n=3, cutoff=0.8) or
                 sorted(k for k in fields if k.split(".")[-1] == field.split(".")[-1])[:3])
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ParameterError(f"uncertain {field}: no such field of vehicle "
                             f"'{vehicle.name}'{hint}")
    value = fields[field]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"uncertain {field} = {shown(value)}: not a number (only a "
                             "numeric field can be uncertain)")
    return float(value)


def _end(text: str, nominal: float, spec: str) -> float:
    """One end of an interval: a value, or a percentage of the nominal's size added to it (so
    -20%:+20% is the lower end first whatever the nominal's sign)."""
    text = text.strip()
    try:
        if text.endswith("%"):
            return nominal + abs(nominal) * float(text[:-1]) / 100.0
        return float(text)
    except ValueError:
        raise ParameterError(f"uncertain {shown(spec)}: {_USAGE}") from None


def parse_uncertain(spec: str, vehicle) -> UncertainParameter:
    """``"FIELD=LOW:HIGH"`` or ``"FIELD=-20%:+20%"`` -> the parameter, validated against
    ``vehicle``: the field exists and is a number, LOW < HIGH, both ends finite and within
    the field's allowed range (the vehicle's own validation, at each end).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.parse_uncertain("front_tyre.relaxation_length=-20%:+20%",
    ...                    gd.load_vehicle("reference")).text()
    'front_tyre.relaxation_length in [0.132, 0.198] m'
    >>> gd.parse_uncertain("rider.mass=40:30", gd.load_vehicle("reference"))
    Traceback (most recent call last):
    ...
    gyrodesign.errors.ParameterError: uncertain rider.mass = [40, 30] kg: an empty interval (need LOW < HIGH; a fixed value is an override)
    """
    if not isinstance(spec, str) or spec.count("=") != 1:
        raise ParameterError(f"uncertain {shown(spec)}: {_USAGE}")
    field, interval = (s.strip() for s in spec.split("="))
    nominal = _nominal(vehicle, field)
    parts = interval.split(":")
    if len(parts) != 2:
        raise ParameterError(f"uncertain {shown(spec)}: {_USAGE}")
    unit = DERIVED[field][0] if field in DERIVED else field_unit(field)
    units = f" {unit}" if unit else ""
    percent = [x.strip().endswith("%") for x in parts]
    if percent[0] != percent[1]:       # "-20%:+20" is a forgotten %, not an interval
        raise ParameterError(f"uncertain {shown(spec)}: both ends percentages of the "
                             "vehicle's value or both values in the field's unit")
    if percent[0] and nominal == 0.0:
        raise ParameterError(f"uncertain {field}: the vehicle's value is 0{units}, so a "
                             f"percentage of it is 0: give LOW:HIGH{units}")
    low, high = (_end(x, nominal, spec) for x in parts)
    # the field's own range, as a file would be checked: a NaN end is refused with the range
    for value in (low, high):
        try:
            vehicle_with(vehicle, {field: value})
        except ParameterError as exc:
            raise ParameterError(f"uncertain {field} = [{low:.6g}, {high:.6g}]{units}: "
                                 f"{exc}") from None
    if not (math.isfinite(low) and math.isfinite(high)):
        raise ParameterError(f"uncertain {field} = {interval}: LOW and HIGH must be finite"
                             f"{units}")
    if not low < high:
        raise ParameterError(f"uncertain {field} = [{low:.6g}, {high:.6g}]{units}: an empty "
                             "interval (need LOW < HIGH; a fixed value is an override)")
    return UncertainParameter(field, low, high, unit)
