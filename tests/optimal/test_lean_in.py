"""Minimum-time lean-in (free horizon, steady end) on the bare reference motorcycle at 15 m/s.

What is asserted and why:
- the optimum ends in a steady turn at the target roll: the plant's residual with x' = 0
  vanishes at the last mesh point under the last steer torque (evaluated here, not taken
  from IPOPT), and the re-simulation follows the plan;
- the horizon is minimal: the bisection brackets it to 1 %, every trial horizon at or
  above the bracket reached the target and none below it, and the lean-in with the target
  roll imposed and the horizon fixed 5 % below the bracket cannot be solved.  (The largest
  roll reachable grows with the horizon, riding upright first being always possible, but
  below the bracket the reach problems stop in local optima near upright whose rolls
  need not grow: that is not asserted.)

The 40 deg lean-in of ``problems/optimal_lean_in.toml`` has several local optima (README,
"Known limits"); 10 deg on 20 intervals is the part that is tested.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from gyrodesign.problems.ocp import load_problem, run_problem
from gyrodesign.optimal.transcription import solve
from gyrodesign.stabilisers import with_stabiliser

pytestmark = pytest.mark.slow

LEAN_IN = Path(__file__).resolve().parents[2] / "problems" / "optimal_lean_in.toml"
TARGET = math.radians(10.0)


@pytest.fixture(scope="module")
def bare(reference):
    pf = load_problem(LEAN_IN, intervals=20, vehicle=with_stabiliser(reference, "none"))
    assert pf.problem.plant.model.vehicle.gyroscope is None
    problem = dataclasses.replace(pf.problem, final={"roll": TARGET})
    pf = dataclasses.replace(pf, problem=problem)
    return pf, run_problem(pf)


def test_lean_in_ends_in_a_steady_turn_at_the_target_roll(bare):
    pf, r = bare
    assert r.success, r.message
    plant = pf.problem.plant
    assert r.states["roll"][-1] == pytest.approx(TARGET, abs=1e-8)
    x_end = r.state_matrix(plant.state_names)[:, -1]
    c_end = r.control_matrix(plant.control_names)[:, -1]
    rate = np.linalg.solve(np.asarray(plant.jacobians(x_end, 0, c_end, [])[0]),
                           -np.asarray(plant.residual(x_end, 0, c_end, [])).ravel())
    assert np.abs(rate).max() < 1e-6   # x' at the end: an equilibrium (a steady turn)
    assert r.states["yaw_rate"][-1] > 0.05       # turning, not upright
    assert np.abs(r.controls["steer_torque"]).max() <= 50.0 * (1 + 1e-6)
    assert r.checks["replay"]["holds"], r.checks["replay"]


def test_lean_in_horizon_is_minimal(bare):
    pf, r = bare
    bracket = r.checks["minimum_time"]
    lo, hi = bracket["lower_s"], bracket["upper_s"]
    assert 0.3 < lo < hi <= 1.01 * lo and r.time[-1] == pytest.approx(hi)
    target = math.degrees(TARGET)
    for t in bracket["trials"]:
        reached = np.isfinite(t["roll_reached_deg"]) and t["roll_reached_deg"] >= target
        assert reached == (t["duration_s"] >= hi), bracket["trials"]
    shorter = dataclasses.replace(pf.problem, design=(), design_objective={},
                                  duration=0.95 * lo)
    assert not solve(shorter, pf.transcription, diagnose=False, max_iter=300).success


def test_free_horizon_solve_lands_in_the_bracket(bare):
    # the same minimum time by the other formulation: the horizon a decision variable
    # (started from the bisection's answer, which it must not leave by more than the
    # bracket and the effort regulariser's pull, stated as 2 %)
    pf, r = bare
    lo, hi = r.checks["minimum_time"]["lower_s"], r.checks["minimum_time"]["upper_s"]
    free = solve(pf.problem, pf.transcription, diagnose=False,
                 guess=dataclasses.replace(r, design={"duration": hi}))
    assert free.success, free.message
    assert 0.98 * lo <= free.design["duration"] <= 1.02 * hi
    assert free.time[-1] == pytest.approx(free.design["duration"])
