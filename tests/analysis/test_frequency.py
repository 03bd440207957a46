"""Frequency responses and steady cornering against python-control on the same linear model.

python-control evaluates the standard-form state space (E^-1 A, E^-1 B) with its own
code (``evalfr``, ``dcgain``); we solve the descriptor resolvent directly.  Agreement
to 1e-9 relative is round-off.
"""

import control
import numpy as np
import pytest

from gyrodesign.analysis.cornering import steer_torque_per_roll
from gyrodesign.analysis.frequency import frequency_response
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.stabilisers import with_stabiliser


@pytest.mark.parametrize("stabiliser", ["none", "passive"])
@pytest.mark.parametrize("input_name", ["steer_torque", "lean_torque", "swing_torque"])
def test_frequency_response_matches_python_control(reference, stabiliser, input_name):
    lin = linearise(vehicle_model(with_stabiliser(reference, stabiliser)), [15.0, 45.0])
    freqs = np.array([0.05, 0.5, 2.0, 8.0])
    fr = frequency_response(lin, input_name, "roll", freqs)
    for i in range(2):
        sys = lin.state_space(i)
        for k, f in enumerate(freqs):
            ref = control.evalfr(sys, 2j * np.pi * f)[lin.state_names.index("roll"),
                                                        lin.input_names.index(input_name)]
            assert fr.response[i, k] == pytest.approx(ref, rel=1e-9, abs=1e-14)


def test_steady_cornering_ratio_is_reciprocal_dc_gain(original):
    lin = linearise(vehicle_model(original), [10.0, 20.0, 40.0])
    ratio = steer_torque_per_roll(lin).torque_per_roll
    for i in range(3):
        gain = control.dcgain(lin.state_space(i))[lin.state_names.index("roll"), 0]
        assert ratio[i] == pytest.approx(1.0 / gain, rel=1e-9)


def test_free_gyroscope_has_no_steady_turn(reference):
    """k_s = 0: the swing is an integrator, so neither a DC gain nor a steady turn exists."""
    lin = linearise(vehicle_model(with_stabiliser(reference, "free")), [20.0])
    assert np.isnan(steer_torque_per_roll(lin).torque_per_roll[0])
    fr = frequency_response(lin, "steer_torque", "roll", [0.0, 1.0])
    assert np.isnan(fr.response[0, 0]) and np.isfinite(fr.response[0, 1])
