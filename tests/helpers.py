"""Helpers shared by the tests."""

import dataclasses


def without_aligning_moment(vehicle):
    """``vehicle`` with both tyres' aligning moment removed: its capsize is then stable over
    the paper's speed range, as the paper's is (studies/capsize_pneumatic_trail.toml)."""
    tyres = {k: dataclasses.replace(getattr(vehicle, k), aligning_coefficient=0.0)
             for k in ("front_tyre", "rear_tyre")}
    return dataclasses.replace(vehicle, **tyres)


def with_gyroscope(vehicle, **changes):
    """``vehicle`` with fields of its gyroscope replaced (SI units, angles in radians)."""
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(vehicle.gyroscope, **changes))
