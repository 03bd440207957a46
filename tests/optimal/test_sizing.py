"""Rotor-sizing law and the eq. (7) impulse bound, from first principles."""

import math

import numpy as np
import pytest

from gyrodesign.optimal import sizing


@pytest.mark.parametrize("factor", [0.25, 1.0, 3.7])
def test_rotor_law_gives_the_momentum_at_constant_rim_speed(reference, factor):
    g = reference.gyroscope
    H = factor * g.angular_momentum
    p = sizing.rotor_parameters(g, H)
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
