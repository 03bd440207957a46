"""Mirror symmetry of the non-linear model, and standstill (property tests with hypothesis).

The vehicle is symmetric about its x-z plane.  Reflecting in that plane negates
every lateral coordinate and rate (Y, yaw, roll, steer, lean, swing and their
rates, v, the tyre slips) and the three torques, and keeps X, u and the
longitudinal force.  The rotor and wheel spins are along y, normal to the mirror:
as axial vectors they are unchanged, and a rotation about an in-plane swing axis
(sin a, 0, cos a) reverses, so sigma -> -sigma for every alpha.  Hence
f(M x, M_w w) = M f(x, w) exactly (to round-off) for any state.
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gyrodesign.model import linearise, vehicle_model

from tests.helpers import slip_force_trail, with_gyroscope

KEEP = {"X", "speed"}


def mirror(model):
    return np.array([1.0 if n in KEEP else -1.0 for n in model.state_names])


MIRROR_INPUTS = np.array([-1.0, -1.0, -1.0, 1.0])

angles = st.floats(-0.6, 0.6)
rates = st.floats(-2.0, 2.0)


@settings(max_examples=40, deadline=None)
@given(state=st.lists(st.floats(-0.5, 0.5), min_size=16, max_size=16),
       speed=st.floats(0.0, 60.0), torques=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
       force=st.floats(-2000, 2000), alpha=st.floats(-1.5, 1.5), twin=st.booleans(),
       slip_trail=st.booleans())
def test_mirror_symmetry(reference, state, speed, torques, force, alpha, twin, slip_trail):
    vehicle = with_gyroscope(reference, swing_axis_angle=alpha, layout="twin" if twin else "single",
                             swing_spring_scale=0.1)
    if slip_trail:
        vehicle = slip_force_trail(vehicle)
    model = vehicle_model(vehicle)
    x = np.array(state[: len(model.state_names)])
    x[model.index("speed")] = speed
    w = np.array([*torques, force])
    M = mirror(model)
    f = model.state_derivative(x, w)
    f_mirrored = model.state_derivative(M * x, MIRROR_INPUTS * w)
    scale = max(1.0, np.abs(f).max())
    np.testing.assert_allclose(f_mirrored, M * f, rtol=0, atol=1e-10 * scale)


def test_standstill_is_well_defined(reference_model):
    """At u = 0 the tyres are lateral springs: derivatives and matrices are finite."""
    model = reference_model
    x = model.zero_state(0.0)
    for name, value in (("roll", 0.3), ("lateral_velocity", 0.2), ("roll_rate", -0.4),
                        ("rear_slip", 0.01)):
        x[model.index(name)] = value
    assert np.all(np.isfinite(model.state_derivative(x, np.zeros(4))))
    lin = linearise(model, [0.0])
    assert np.all(np.isfinite(lin.A)) and np.all(np.isfinite(lin.E))
    # The rear tyre row keeps its spring: sigma Y' = -N C_lambda v at u = 0.
    i = {n: k for k, n in enumerate(lin.state_names)}
    assert lin.A[0][i["rear_lateral_force"], i["lateral_velocity"]] < -1e4
