"""Braking to a stop from 20 m/s under a known rider lean disturbance (slow).

What is asserted and why:
- the plan stops the vehicle upright and at rest at the end of the horizon, never braking
  harder than the stated deceleration (read from the speed trajectory, not the force);
- the known input is applied as given: the lean torque on each interval is the pulse's
  average over it (computed here independently of ``Pulse.averages``);
- the re-simulation follows the plan and the roll stays small through the disturbance.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from gyrodesign.problems.ocp import load_problem, run_problem

pytestmark = pytest.mark.slow

BRAKING = Path(__file__).resolve().parents[2] / "problems" / "braking_to_stop.toml"


@pytest.fixture(scope="module")
def braked():
    pf = load_problem(BRAKING, intervals=30)
    return pf, run_problem(pf)


def test_stops_upright_at_rest_within_the_deceleration_limit(braked):
    pf, r = braked
    assert r.success, r.message
    assert r.states["speed"][0] == pytest.approx(20.0) and abs(r.states["speed"][-1]) < 1e-8
    for name in ("roll", "roll_rate", "steer", "steer_rate", "swing_rate"):
        assert abs(r.states[name][-1]) < 1e-8, name
    deceleration = -np.diff(r.states["speed"]) / np.diff(r.time)
    assert deceleration.max() <= 8.0 * 1.02          # 2 %: the drag and tyre forces add to F_x
    assert deceleration.min() > -0.1                  # it never speeds up
    assert r.checks["replay"]["holds"], r.checks["replay"]
    assert np.abs(r.states["roll"]).max() < math.radians(3.0)


def test_the_lean_disturbance_is_applied_as_given(braked):
    pf, r = braked
    start, length, amplitude = 1.0, 0.3, 100.0       # problems/braking_to_stop.toml
    t = r.time
    fine = np.linspace(0.0, t[-1], 350001)
    pulse = np.where((fine >= start) & (fine < start + length), amplitude, 0.0)
    expected = [pulse[(fine >= a) & (fine < b)].mean() for a, b in zip(t[:-1], t[1:])]
    assert r.controls["lean_torque"] == pytest.approx(expected, abs=0.05)
    assert np.abs(r.states["lean"]).max() > math.radians(2.0)   # and the rider did move
