"""A gyroscope on a clamped chassis reproduces the paper's eqs. (5)-(7).

With the chassis held still (every chassis speed zero) and the gimbal swinging
about the yaw axis (alpha = 0), the torque the clamp must give the chassis is
the gyroscopic torque G = I_g Omega sigma' (cos sigma, sin sigma, 0) of eq. (6)
(the gyroscope pushes on the chassis with -G).  It is read from the model in two
independent ways: the model's ``gyroscopic_torque`` output (eq. 3 summed over
rotors), and the residual of the roll and yaw equations of motion, which is
the generalised force the clamp must supply.  Integrated over a swing from 0 to
pi/2 the roll component equals I_g Omega whatever the swing history (eq. 7).
"""

import numpy as np
import pytest
from scipy.integrate import quad

from gyrodesign.model import vehicle_model

from tests.helpers import with_gyroscope


def clamped_state(model, swing, swing_rate):
    x = model.zero_state(0.0)
    x[model.index("swing")] = swing
    x[model.index("swing_rate")] = swing_rate
    return x


def clamp_torques(model, swing, swing_rate, swing_accel):
    """Generalised forces on the roll and yaw rows needed to keep the chassis still."""
    x = clamped_state(model, swing, swing_rate)
    xdot = np.zeros_like(x)
    xdot[model.index("swing")] = swing_rate
    xdot[model.index("swing_rate")] = swing_accel
    r = np.asarray(model.derivation.residual(x, xdot, np.zeros(4), model.p)).ravel()
    return r[model.index("roll_rate")], r[model.index("yaw_rate")]


@pytest.fixture(scope="module", params=["single", "twin"])
def yaw_swing_model(request, reference):
    # No spring or gravity effect on the chassis rows at upright; swing axis vertical.
    return vehicle_model(with_gyroscope(reference, layout=request.param, swing_axis_angle=0.0))


@pytest.mark.parametrize("swing", [0.0, 0.4, 1.1])
def test_gyroscopic_torque_is_eq6(yaw_swing_model, swing):
    model = yaw_swing_model
    H = model.vehicle.gyroscope.angular_momentum
    rate = 2.5
    G = model.outputs(clamped_state(model, swing, rate), np.zeros(4))["gyroscopic_torque"]
    if model.vehicle.gyroscope.layout == "single":
        expected = H * rate * np.array([np.cos(swing), np.sin(swing), 0.0])
    else:  # eq. (11): the y components of counter-swinging rotors cancel, x adds up
        expected = H * rate * np.array([np.cos(swing), 0.0, 0.0])
    np.testing.assert_allclose(G, expected, rtol=0, atol=1e-10 * H)


@pytest.mark.parametrize("swing", [0.0, 0.4, 1.1])
def test_equations_of_motion_transmit_eq6_to_the_chassis(yaw_swing_model, swing):
    model = yaw_swing_model
    H = model.vehicle.gyroscope.angular_momentum
    roll, yaw = clamp_torques(model, swing, 2.5, 0.0)
    assert roll == pytest.approx(H * 2.5 * np.cos(swing), abs=1e-9 * H)
    assert yaw == pytest.approx(0.0, abs=1e-9 * H)


def test_roll_impulse_of_a_quarter_swing_is_the_angular_momentum(yaw_swing_model):
    """eq. (7): int G_x dt over sigma = 0 -> pi/2 equals I_g Omega, for any swing profile."""
    model = yaw_swing_model
    H = model.vehicle.gyroscope.angular_momentum
    duration = 0.7

    def profile(t):  # smooth, non-uniform swing from 0 to pi/2
        s = t / duration
        angle = np.pi / 2 * (s - np.sin(2 * np.pi * s) / (2 * np.pi))
        rate = np.pi / 2 * (1 - np.cos(2 * np.pi * s)) / duration
        accel = np.pi / 2 * 2 * np.pi * np.sin(2 * np.pi * s) / duration ** 2
        return angle, rate, accel

    impulse, _ = quad(lambda t: clamp_torques(model, *profile(t))[0], 0.0, duration,
                      epsabs=1e-10 * H, limit=200)
    assert impulse == pytest.approx(H, rel=1e-9)
