"""Torque-free steady turns: at those operating points every swing-torque feedback leaves a
closed-loop eigenvalue at zero (the argument in analysis/steady_turn.py), and nowhere else."""

import numpy as np
import pytest

from gyrodesign.analysis.steady_turn import steady_turn_speeds
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.stabilisers.active import GainSchedule, active_vehicle, closed_loop
from gyrodesign.stabilisers.passive import with_stabiliser

# Gains of the size the LQR designs produce, per controlled state (random signs and sizes).
SCALE = np.array([100, 1000, 300, 100, 1e-3, 1e-3, 1e4, 500, 5, 1000])


def smallest_root(model, speed, acceleration, gains):
    lin = closed_loop(linearise(model, [speed], acceleration), GainSchedule((speed,), gains[None]))
    return np.abs(np.linalg.eigvals(lin.standard_form()[0][0])).min()


@pytest.mark.parametrize("acceleration", [0.0, -4.0])
def test_no_feedback_moves_the_zero_root_of_a_torque_free_turn(reference, acceleration):
    speeds = steady_turn_speeds(reference, np.linspace(0.5, 80.0, 120), acceleration)
    assert speeds, "the reference motorcycle has torque-free steady turns in 0.5-80 m/s"
    fixed = vehicle_model(with_stabiliser(reference, "fixed"))
    active = vehicle_model(active_vehicle(reference))
    rng = np.random.default_rng(1)
    for u in speeds:
        # The clamped-gyroscope vehicle has a zero root there (what the function claims) ...
        a_fixed = linearise(fixed, [u], acceleration).standard_form()[0][0]
        assert np.abs(np.linalg.eigvals(a_fixed)).min() < 1e-6
        for _ in range(3):
            gains = rng.normal(size=10) * SCALE
            # ... and so does the active closed loop for any gains (round-off is ~1e-13) ...
            assert smallest_root(active, u, acceleration, gains) < 1e-8
            # ... but not a little away from the point.
            assert smallest_root(active, u + 1.0, acceleration, gains) > 1e-5
