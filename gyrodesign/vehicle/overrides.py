"""A vehicle with some of its file fields replaced: the one meaning of an override.

``with_overrides(vehicle, {"gyroscope.swing_axis_angle_deg": 30.0})`` replaces dotted file
keys (the names ``gyrodesign vehicle show`` prints, file units) and validates the result
like a file.  Besides the file's own keys, ``gyroscope.angular_momentum`` (N m s) is an
override: it sets the rotor's spin speed and keeps its inertias (the rotor stays the same
rotor; the scaled rotor of a sizing sweep is ``vehicle.rotor.with_scaled_rotor``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ..errors import ParameterError
from ..validate import real, shown, text
from .io import load_vehicle, vehicle_from_dict, vehicle_to_dict
from .parameters import SPIN_SPEED_MAX, Vehicle

__all__ = ["DERIVED_FIELDS", "file_vehicle", "set_angular_momentum", "with_overrides",
           "with_rider_lean"]


def set_angular_momentum(data: dict, value) -> None:
    """I_g Omega (N m s) through the spin speed, keeping the rotor's inertias: at most the
    rotor's I_g times the largest spin speed."""
    gyro = data.get("gyroscope")
    if gyro is None:
        raise ParameterError("gyroscope.angular_momentum: the vehicle has no [gyroscope] table")
    largest = gyro["spin_inertia"] * SPIN_SPEED_MAX
    value = real(value, "gyroscope.angular_momentum", "N m s", 0.0, largest)
    gyro["spin_speed_rpm"] = value / gyro["spin_inertia"] * 60.0 / (2.0 * math.pi)


# Fields that are not in the file but follow from it: name -> setter on the file dict.
DERIVED_FIELDS = {"gyroscope.angular_momentum": set_angular_momentum}


def with_overrides(vehicle: Vehicle, overrides: dict[str, Any]) -> Vehicle:
    """``vehicle`` with dotted file keys replaced (``{"gyroscope.swing_axis_angle_deg": 30}``).

    Besides the file's own keys, ``gyroscope.angular_momentum`` (N m s) sets the spin speed.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> bike = gd.with_overrides(gd.load_vehicle("reference"), {"steering.damping": 9.0})
    >>> bike.steering.damping
    9.0
    """
    if not isinstance(overrides, dict):
        raise ParameterError(f"overrides = {shown(overrides)}: must be a table of dotted vehicle "
                             "fields, e.g. { \"gyroscope.layout\" = \"twin\" }")
    # no copy needed: vehicle_to_dict builds new dicts and lists (a deepcopy of them was a
    # fifth of this function's time, and a design map builds 1600 vehicles)
    data = vehicle_to_dict(vehicle)
    for dotted, value in overrides.items():
        if dotted in DERIVED_FIELDS:
            DERIVED_FIELDS[dotted](data, value)
            continue
        keys = dotted.split(".")
        node = data
        for k in keys[:-1]:
            if not isinstance(node.get(k), dict):
                raise ParameterError(f"{dotted}: unknown vehicle field ('{k}' is not a table of "
                                     f"vehicle '{vehicle.name}')")
            node = node[k]
        node[keys[-1]] = value  # unknown keys are refused by the validation below
    return vehicle_from_dict(data)


def with_rider_lean(vehicle: Vehicle, lean: str) -> Vehicle:
    """The vehicle with its rider's upper body ``lean`` = 'locked' or 'free' (one without a
    rider is returned as it is): the design models lock it (the lean is not measured)."""
    if vehicle.rider is None:
        return vehicle
    if lean not in ("locked", "free"):
        raise ParameterError(f"rider.lean = {shown(lean)}: must be 'locked' or 'free'")
    return dataclasses.replace(vehicle, rider=dataclasses.replace(vehicle.rider, lean=lean))


def file_vehicle(data: dict[str, Any]) -> Vehicle:
    """The vehicle a problem file names (``vehicle``, a shipped set or file; default the
    reference) with its ``overrides`` applied: the three problem readers' one way to it."""
    source = text(data, "vehicle", "", "reference")
    return with_overrides(load_vehicle(source), data.get("overrides", {}))
