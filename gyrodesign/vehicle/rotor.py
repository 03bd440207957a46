"""The rotor-scaling law: a gyroscope resized to another angular momentum.

A stated choice, not from the paper: the rotor is scaled geometrically
similar to the vehicle file's rotor at the same rim speed v = Omega R, the limit a
spinning disc's hoop stress sets.  With R scaled by s, I_g = I_g0 s^5, I_d = I_d0 s^5,
Omega = Omega_0 / s and the unit's mass m_g = m_g0 s^3, so the angular momentum
H = I_g Omega = H_0 s^4 and, in terms of H,

    I_g = I_g0 (H/H_0)^(5/4),  I_d = I_d0 (H/H_0)^(5/4),  Omega = Omega_0 (H/H_0)^(-1/4),
    m_g = m_g0 (H/H_0)^(3/4).

This is what sizing means by "a rotor of I_g Omega = H" (the OCPs' design variable, the LMI
sizing, the sizing studies).  Setting ``gyroscope.angular_momentum`` as an override
(``vehicle.overrides``) is something else: the same rotor spun faster or slower.
"""

from __future__ import annotations

import dataclasses

from ..errors import ParameterError

__all__ = ["rotor_parameters", "with_scaled_rotor"]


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


def with_scaled_rotor(vehicle, angular_momentum: float):
    """``vehicle`` with its rotor rescaled to ``angular_momentum`` (N m s) by the law above.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> big = gd.with_scaled_rotor(gd.load_vehicle("reference"), 200.0)
    >>> round(big.gyroscope.angular_momentum, 6)
    200.0
    """
    if vehicle.gyroscope is None:
        raise ParameterError(f"vehicle '{vehicle.name}' has no [gyroscope] to size")
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, **rotor_parameters(vehicle.gyroscope, angular_momentum)))
