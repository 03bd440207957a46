"""Passive gyroscopic stabilisers: the configurations of the paper's section 4.

``none`` (the original motorcycle, no gyroscope mass), ``fixed`` (rotor rigidly on
the chassis, Fig. 5a), ``free`` (free precession about the swing axis, k_s = c_s = 0,
Fig. 5b) and ``passive`` (swing spring and damper as the vehicle file gives them,
Fig. 6; the non-linear spring through ``swing_spring_scale``); ``active`` (an actuated gimbal
without spring or damper, controlled by a gain schedule: ``active.py``).
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import ParameterError
from ..vehicle.parameters import Vehicle
from .active import active_vehicle

__all__ = ["STABILISERS", "with_stabiliser", "critical_damping", "natural_frequency"]

STABILISERS = ("none", "fixed", "free", "passive", "active")


def with_stabiliser(vehicle: Vehicle, stabiliser: str) -> Vehicle:
    """``vehicle`` with its gyroscope configured as one of ``STABILISERS``.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> original = gd.with_stabiliser(gd.load_vehicle("reference"), "none")
    >>> original.gyroscope is None
    True
    """
    if stabiliser not in STABILISERS:
        raise ParameterError(f"stabiliser = {stabiliser!r}: must be one of {', '.join(STABILISERS)}")
    if stabiliser == "none":
        return dataclasses.replace(vehicle, gyroscope=None)
    if stabiliser == "active":  # the gimbal driven by its actuator (stabilisers/active.py)
        return active_vehicle(vehicle)
    gyro = vehicle.gyroscope
    if gyro is None:
        raise ParameterError(f"stabiliser = {stabiliser!r}: vehicle '{vehicle.name}' has no "
                             "[gyroscope] table to configure")
    if stabiliser == "fixed":
        gyro = dataclasses.replace(gyro, mounting="fixed")
    elif stabiliser == "free":
        gyro = dataclasses.replace(gyro, mounting="swinging", swing_stiffness=0.0,
                                   swing_damping=0.0, swing_spring_scale=None)
    else:
        gyro = dataclasses.replace(gyro, mounting="swinging")
    return dataclasses.replace(vehicle, gyroscope=gyro)


def critical_damping(swing_stiffness: float, diametral_inertia: float) -> float:
    """c_s = 2 sqrt(k_s I_d), critical damping of the swing equation's left side (eq. 16).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> round(gd.critical_damping(160.0, 0.0175), 2)      # k_s (N m/rad), I_d (kg m^2)
    3.35
    """
    return 2.0 * math.sqrt(swing_stiffness * diametral_inertia)


def natural_frequency(swing_stiffness: float, diametral_inertia: float) -> float:
    """sqrt(k_s / I_d) / 2 pi in Hz: the swing's own frequency on a fixed chassis."""
    return math.sqrt(swing_stiffness / diametral_inertia) / (2.0 * math.pi)
