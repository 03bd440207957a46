"""Rotations and vector helpers on CasADi SX (right-handed, SAE: x forward, y right, z down)."""

from __future__ import annotations

import casadi as ca

__all__ = ["rot_x", "rot_z", "axis_angle", "unit", "vec3", "E_X", "E_Y", "E_Z"]

E_X = ca.DM([1.0, 0.0, 0.0])
E_Y = ca.DM([0.0, 1.0, 0.0])
E_Z = ca.DM([0.0, 0.0, 1.0])


def vec3(x, y, z) -> ca.SX:
    """A 3x1 column from three scalars."""
    return ca.vertcat(x, y, z)


def rot_x(angle) -> ca.SX:
    """Rotation by ``angle`` about x (roll: the y axis turns towards z, i.e. downwards)."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_z(angle) -> ca.SX:
    """Rotation by ``angle`` about z (yaw: x turns towards y, i.e. to the right)."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def axis_angle(axis, angle) -> ca.SX:
    """Rotation by ``angle`` about the unit vector ``axis`` (Rodrigues' formula)."""
    k = ca.SX(axis)
    kx = ca.skew(k)
    return ca.SX.eye(3) + ca.sin(angle) * kx + (1 - ca.cos(angle)) * (kx @ kx)


def unit(v) -> ca.SX:
    """``v`` scaled to unit length."""
    return v / ca.norm_2(v)
