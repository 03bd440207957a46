"""Gyroscope sizing: the impulse bound of eq. (7) and its pendulum companion.

The rotor-scaling law is ``vehicle.rotor`` (one place: the OCPs, the LMI sizing and the
sizing studies scale the rotor by it).

Impulse bound (eq. 7): the roll torque of a yaw-axis gyroscope is G_x = I_g Omega sigma'
cos sigma, so while |sigma| <= sigma_max the roll impulse it delivers from sigma_0 = 0 is

    |integral G_x dt| = I_g Omega |sin sigma(T)| <= I_g Omega sin sigma_max,

whatever the torque history: a recovery that needs more roll impulse than that is
impossible with that gyroscope, and every sizing result is checked against it.

Pendulum bound (an analytic companion of eq. (7), not from the paper): how much impulse
does a recovery need at least?  Model the vehicle as a rigid inverted pendulum about the
ground line, I phi'' = k phi - G_x, with the gyroscope's roll torque |G_x| <= U =
I_g Omega sigma'_max (the swing-rate limit; the swing-torque limit and the gimbal's
inertia, which only slow the swing rate down, are left out, so the pendulum is more
capable than the vehicle).  Righting from phi_0 at rest to upright at rest needs
integral G_x dt = integral k phi dt (the roll momentum starts and ends at zero).  By
Pontryagin's principle the least of it is bang-bang: the costate multiplying G_x is
-k/a + C_1 e^(w t) + C_2 e^(-w t), w = sqrt(k/I), so G_x switches at most twice, and
from phi_0 > 0 the cheapest sequence is G_x = +U (right the vehicle) then -U (stop it
upright).  With A = U/k (the roll the full torque can hold) the two arcs meet at

    phi_s = phi_0/2 - phi_0^2/(4A),   cosh(w t_1) = (A - phi_s)/(A - phi_0),
                                      cosh(w t_2) = (A + phi_s)/A,

and the least impulse is J = U (t_1 - t_2).  A gyroscope with I_g Omega sin sigma_max < J
cannot right the pendulum, let alone the vehicle; nor can any with U <= k phi_0.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["DESIGN_VARIABLES", "impulse_capacity", "impulse_check", "recovery_impulse",
           "pendulum", "least_impulse", "pendulum_minimum_momentum", "pendulum_largest_roll"]

DESIGN_VARIABLES = ("angular_momentum", "initial_roll")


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


def least_impulse(roll: float, stiffness: float, inertia: float, torque: float) -> float:
    """J (N m s): the least roll impulse that rights the rigid pendulum from ``roll`` (rad)
    with |G_x| <= ``torque`` (N m); k = ``stiffness`` (N m/rad), I = ``inertia`` (kg m^2)
    (module doc).  ``inf`` when the torque cannot even hold the roll."""
    phi0, U = abs(roll), torque
    A = U / stiffness
    if phi0 >= A:
        return math.inf
    if phi0 == 0.0:
        return 0.0
    w = math.sqrt(stiffness / inertia)
    phi_s = phi0 / 2 - phi0 ** 2 / (4 * A)
    t1 = math.acosh((A - phi_s) / (A - phi0)) / w
    t2 = math.acosh((A + phi_s) / A) / w
    return U * (t1 - t2)


def pendulum_minimum_momentum(roll, swing_limit, swing_rate_limit, pendulum,
                              bounds=(0.1, 1e4)) -> float:
    """The least I_g Omega (N m s) with which the pendulum can be righted from ``roll`` within
    the swing-angle and swing-rate limits; ``pendulum(H)`` gives (k, I) with that rotor."""
    import scipy.optimize

    def margin(H):  # capacity minus need, positive when rightable
        stiffness, inertia = pendulum(H)
        need = least_impulse(roll, stiffness, inertia, H * swing_rate_limit)
        return impulse_capacity(H, swing_limit) - min(need, 1e12)

    lo, hi = bounds
    if margin(hi) <= 0:
        return math.nan
    return float(scipy.optimize.brentq(margin, lo, hi, xtol=1e-9, rtol=1e-10)) \
        if margin(lo) < 0 else lo


def pendulum_largest_roll(H, swing_limit, swing_rate_limit, pendulum) -> float:
    """The largest initial roll (rad) from which the pendulum with rotor ``H`` can be righted."""
    import scipy.optimize

    stiffness, inertia = pendulum(H)
    capacity, U = impulse_capacity(H, swing_limit), H * swing_rate_limit
    hold = U / stiffness   # J grows without bound as the roll approaches what U can hold
    return float(scipy.optimize.brentq(
        lambda phi: capacity - min(least_impulse(phi, stiffness, inertia, U), 1e12),
        1e-12, hold * (1 - 1e-12), xtol=1e-12, rtol=1e-12))


def pendulum(problem):
    """H -> (k, I): the plant's roll equation at rest upright, read from its exact Jacobians.

    k = -dr_roll/dphi is the gravity roll stiffness, the paper's a(3,7) = m g h - rho_r N_r -
    rho_f N_f; I = dr_roll/dphi'' the roll inertia about the ground line (the other
    coordinates held), with the rotor scaled to H when H is a design variable.
    """
    plant_ = problem.plant
    row, roll = plant_.index("roll_rate"), plant_.index("roll")

    def at(H):
        design = [H if problem.design[k].name == "angular_momentum" else problem.design[k].guess
                  for k in problem.plant_design]
        E, A, _ = (np.asarray(m) for m in plant_.jacobians(plant_.reference_state, 0, 0, design))
        return float(-A[row, roll]), float(E[row, row])
    return at


def recovery_impulse(problem, result) -> dict:
    """Eq. (7) on a solved recovery (``impulse_check``): the roll impulse its trajectory
    needed against I_g Omega sin sigma_max, at the designed I_g Omega if it was designed."""
    H = result.design.get("angular_momentum",
                          problem.plant.model.vehicle.gyroscope.angular_momentum)
    k_roll, _ = pendulum(problem)(H)
    return impulse_check(result.time, result.states["roll"], k_roll, H,
                         problem.limit("swing").upper)
