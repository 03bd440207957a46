"""Gyroscope sizing: the rotor-scaling law and the impulse bound of eq. (7).

Rotor-sizing law (a stated choice, not from the paper): the rotor is scaled geometrically
similar to the vehicle file's rotor at the same rim speed v = Omega R, the limit a
spinning disc's hoop stress sets.  With R scaled by s, I_g = I_g0 s^5, I_d = I_d0 s^5,
Omega = Omega_0 / s and the unit's mass m_g = m_g0 s^3, so the angular momentum
H = I_g Omega = H_0 s^4 and, in terms of H,

    I_g = I_g0 (H/H_0)^(5/4),  I_d = I_d0 (H/H_0)^(5/4),  Omega = Omega_0 (H/H_0)^(-1/4),
    m_g = m_g0 (H/H_0)^(3/4).

Impulse bound (eq. 7): the roll torque of a yaw-axis gyroscope is G_x = I_g Omega sigma'
cos sigma, so while |sigma| <= sigma_max the roll impulse it delivers from sigma_0 = 0 is

    |integral G_x dt| = I_g Omega |sin sigma(T)| <= I_g Omega sin sigma_max,

whatever the torque history: a recovery that needs more roll impulse than that is
impossible with that gyroscope, and every sizing result is checked against it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["DESIGN_VARIABLES", "rotor_parameters", "impulse_capacity", "impulse_check"]

DESIGN_VARIABLES = ("angular_momentum", "initial_roll")


def rotor_parameters(gyroscope, angular_momentum):
    """Rotor inertias, spin speed and unit mass at ``angular_momentum`` (N m s), by the law above.

    Works on numbers and on CasADi symbols alike.
    """
    ratio = angular_momentum / gyroscope.angular_momentum
    return {
        "spin_inertia": gyroscope.spin_inertia * ratio ** 1.25,
        "diametral_inertia": gyroscope.diametral_inertia * ratio ** 1.25,
        "spin_speed": gyroscope.spin_speed * ratio ** -0.25,
        "mass": gyroscope.mass * ratio ** 0.75,
    }


def impulse_capacity(angular_momentum: float, swing_limit: float) -> float:
    """I_g Omega sin sigma_max (N m s): the most roll impulse the swing range can deliver."""
    return angular_momentum * math.sin(min(abs(swing_limit), math.pi / 2))


def impulse_check(time, roll, roll_stiffness: float, angular_momentum: float,
                  swing_limit: float, tolerance: float = 0.05) -> dict:
    """The roll impulse a recovery needed against what the gyroscope can give (eq. 7).

    Roll momentum about the ground line changes by the gravity moment k phi (k =
    m g h - rho_r N_r - rho_f N_f, the paper's a(3,7)) and by the gyroscope's G_x, so a
    recovery that starts and ends at rest needed |integral k phi dt| from the gyroscope,
    which eq. (7) caps at I_g Omega sin sigma_max.  The balance is that of a rigid vehicle
    (steer, tyre and rider motion neglected), so it is checked with a relative
    ``tolerance``.  ``time`` (s) and ``roll`` (rad) are the trajectory's grid and roll.
    """
    time, roll = np.asarray(time, dtype=float), np.asarray(roll, dtype=float)
    needed = abs(float(np.sum(np.diff(time) * 0.5 * (roll[1:] + roll[:-1])))) * roll_stiffness
    capacity = impulse_capacity(angular_momentum, swing_limit)
    return dict(needed_N_m_s=needed, capacity_N_m_s=capacity,
                holds=bool(needed <= capacity * (1.0 + tolerance)), tolerance=tolerance,
                statement="|integral of k phi dt| <= I_g Omega sin(sigma_max), eq. (7)")
