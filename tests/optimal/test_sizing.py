"""Rotor-sizing law and the eq. (7) impulse bound, from first principles."""

import math

import numpy as np
import pytest

from gyrodesign.optimal import sizing
from gyrodesign.vehicle.rotor import rotor_parameters


@pytest.mark.parametrize("factor", [0.25, 1.0, 3.7])
def test_rotor_law_gives_the_momentum_at_constant_rim_speed(reference, factor):
    g = reference.gyroscope
    H = factor * g.angular_momentum
    p = rotor_parameters(g, H)
    assert p["spin_inertia"] * p["spin_speed"] == pytest.approx(H, rel=1e-12)
    # geometric similarity: I ~ m R^2, so R ~ sqrt(I/m); rim speed Omega R unchanged
    rim = p["spin_speed"] * math.sqrt(p["spin_inertia"] / p["mass"])
    assert rim == pytest.approx(g.spin_speed * math.sqrt(g.spin_inertia / g.mass), rel=1e-12)
    assert p["diametral_inertia"] / p["spin_inertia"] == pytest.approx(
        g.diametral_inertia / g.spin_inertia, rel=1e-12)
    # mass ~ R^3 ~ H^(3/4): doubling H costs 2^0.75 in mass
    assert p["mass"] / g.mass == pytest.approx(factor ** 0.75, rel=1e-12)


def test_impulse_capacity_is_eq7():
    # eq. (7): a quarter swing delivers exactly I_g Omega; sigma_max less, sin(sigma_max) of it
    assert sizing.impulse_capacity(100.0, math.pi / 2) == pytest.approx(100.0)
    assert sizing.impulse_capacity(100.0, math.radians(30.0)) == pytest.approx(50.0)
    assert sizing.impulse_capacity(100.0, 3.0) == pytest.approx(100.0)  # past 90 deg: no gain


def test_impulse_check_integrates_the_gravity_moment():
    t = np.linspace(0.0, 2.0, 2001)
    roll = 0.1 * (1 - t / 2.0)                   # a straight ramp to upright: integral 0.1 rad s
    check = sizing.impulse_check(t, roll, 1500.0, 100.0, math.radians(90.0))
    assert check["needed_N_m_s"] == pytest.approx(150.0, rel=1e-9)
    assert not check["holds"]                     # 150 N m s needed, 100 available
    assert sizing.impulse_check(t, roll, 1500.0, 200.0, math.radians(90.0))["holds"]


# -- the pendulum bound: least roll impulse of a rigid inverted pendulum -------------------

K, I, U = 1413.2, 84.2, 500.0   # the reference's a(3,7), roll inertia, 99.9 N m s x 5 rad/s


def _pendulum(phi0, law, duration):
    """Integrate I phi'' = k phi - u(phi, phi', t); return the end state and int u dt."""
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        u = law(y[0], y[1], t)
        return [y[1], (K * y[0] - u) / I, u]
    sol = solve_ivp(rhs, (0.0, duration), [phi0, 0.0, 0.0], rtol=1e-11, atol=1e-13,
                    max_step=duration / 2000)
    return sol.y[:, -1]


def test_least_impulse_is_the_bang_bang_recovery():
    from gyrodesign.optimal.sizing import least_impulse

    phi0 = math.radians(8.0)
    J = least_impulse(phi0, K, I, U)
    # rebuild the switch time from J: the +U arc lasts t1, the -U arc t2 = t1 - J/U
    A, w = U / K, math.sqrt(K / I)
    phi_s = phi0 / 2 - phi0 ** 2 / (4 * A)
    t1 = math.acosh((A - phi_s) / (A - phi0)) / w
    t2 = t1 - J / U
    end = _pendulum(phi0, lambda p, r, t: U if t < t1 else -U, t1 + t2)
    assert abs(end[0]) < 1e-6 * phi0 and abs(end[1]) < 1e-6 * phi0 * w   # upright at rest
    assert end[2] == pytest.approx(J, rel=1e-6)                       # the impulse it used


def test_least_impulse_is_below_any_other_recovery():
    from gyrodesign.optimal.sizing import least_impulse

    phi0 = math.radians(8.0)
    J = least_impulse(phi0, K, I, U)
    for kp, kd in ((2500.0, 400.0), (4000.0, 600.0), (1800.0, 150.0)):
        end = _pendulum(phi0, lambda p, r, t: float(np.clip(kp * p + kd * r, -U, U)), 12.0)
        assert abs(end[0]) < 1e-4 * phi0        # recovered (the gains stabilise k = 1413)
        assert end[2] >= J * (1 - 1e-9), (kp, kd, end[2], J)
    assert least_impulse(U / K * 1.01, K, I, U) == math.inf   # more than U can hold


def test_pendulum_limits_invert_the_least_impulse():
    from gyrodesign.optimal.sizing import (impulse_capacity, least_impulse,
                                           pendulum_largest_roll, pendulum_minimum_momentum)

    sigma, rate = math.radians(60.0), 5.0
    H = pendulum_minimum_momentum(math.radians(5.0), sigma, rate, lambda h: (K, I))
    assert least_impulse(math.radians(5.0), K, I, H * rate) == pytest.approx(
        impulse_capacity(H, sigma), rel=1e-7)
    roll = pendulum_largest_roll(99.9, sigma, rate, lambda h: (K, I))
    assert least_impulse(roll, K, I, 99.9 * rate) == pytest.approx(
        impulse_capacity(99.9, sigma), rel=1e-7)
