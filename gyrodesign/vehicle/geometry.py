"""Steering geometry shared by validation and the symbolic model (paper Fig. 3).

The functions use CasADi's elementary functions, which accept plain floats
(returning floats) as well as symbols, so the numbers that ``vehicle check``
prints and the expressions inside the model are the same formulas.

Geometry in the upright reference configuration, vehicle axes (x forward, z down,
origin at the rear contact point): the front wheel centre is at (w, 0, -R_f); the
steering axis has direction (sin eps, 0, cos eps) and meets the ground a ground
trail ahead of the front contact point; the wheel centre lies the fork offset d
ahead of the axis, so the mechanical (normal) trail is a_n = R_f sin eps - d.
"""

from __future__ import annotations

import casadi as ca

__all__ = [
    "normal_trail",
    "ground_trail",
    "steering_axis_ground_point",
    "distance_ahead_of_steering_axis",
]


def normal_trail(front_radius, caster, fork_offset):
    """Mechanical trail a_n, normal to the steering axis (Table 1: 0.112 m)."""
    return front_radius * ca.sin(caster) - fork_offset


def ground_trail(front_radius, caster, fork_offset):
    """Trail measured along the ground, a_n / cos(eps)."""
    return normal_trail(front_radius, caster, fork_offset) / ca.cos(caster)


def steering_axis_ground_point(wheelbase, front_radius, caster, fork_offset):
    """x of the point where the steering axis meets the ground (upright vehicle)."""
    return wheelbase + ground_trail(front_radius, caster, fork_offset)


def distance_ahead_of_steering_axis(b, h, wheelbase, front_radius, caster, fork_offset):
    """Perpendicular distance of the point (b, h) ahead of the steering axis.

    For the front frame's centre of mass this is the paper's e_x (Table 1's
    'eccentricity' e = 0.0408 m).
    """
    x0 = steering_axis_ground_point(wheelbase, front_radius, caster, fork_offset)
    return (b - x0) * ca.cos(caster) + h * ca.sin(caster)
