"""Helpers shared by the tests."""

import dataclasses


def with_gyroscope(vehicle, **changes):
    """``vehicle`` with fields of its gyroscope replaced (SI units, angles in radians)."""
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(vehicle.gyroscope, **changes))
