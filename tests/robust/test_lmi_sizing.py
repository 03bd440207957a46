"""LMI sizing by bisection: the answer is verified feasible, the trial just below it is not,
and the bracket is as tight as asked (slow: about ten syntheses).

A passive unit: its spring and damper as the fixed feedback T = -k_s sigma - c_s sigma' give
the passive vehicle's own eigenvalues (the sign and coordinates of the fixed gains); the
passive sizing's answer keeps the design loop within its limits from the initial roll, and
needs at least the rotor the active sizing needs over the same region (a spring and damper
are one of the feedbacks the synthesis may choose, so up to the bisection's tolerance)."""

import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from gyrodesign.errors import ParameterError
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.robust.region import Region
from gyrodesign.robust.lmi_sizing import (PassiveSearch, minimum_momentum_lmi,
                                           with_scaled_rotor)
from gyrodesign.robust.synthesis import Limits, synthesise
from gyrodesign.stabilisers import with_stabiliser
from gyrodesign.stabilisers.active import active_vehicle, closed_loop
from tests.helpers import peak_swing_and_torque, with_gyroscope

LIMITS = Limits(math.radians(20.0), 100.0, math.radians(2.0))

pytestmark = pytest.mark.slow


def test_bisection_brackets_the_smallest_feasible_momentum(paper_like):
    said = []
    r = minimum_momentum_lmi(paper_like, Region((5.0, 60.0)), LIMITS, tolerance=0.05,
                             progress=said.append)
    assert r.found and r.synthesis.feasible and r.synthesis.verified
    # one line of text per trial (the progress protocol: progress(text))
    assert len(said) == len(r.trials) and all(isinstance(t, str) for t in said)
    assert said[-1].startswith(f"I_g Omega = {r.trials[-1][0]:.2f} N m s: ")
    assert r.angular_momentum / r.infeasible_below <= 1.05
    tried = dict((H, ok) for H, ok, _ in r.trials)
    assert tried[r.angular_momentum] and not tried[r.infeasible_below]
    # the rotor the answer stands for has that momentum (sizing law)
    g = with_scaled_rotor(paper_like, r.angular_momentum).gyroscope
    assert g.angular_momentum == pytest.approx(r.angular_momentum, rel=1e-12)
    # the shipped 99.9 N m s unit is feasible for these limits, so the answer is below it
    assert r.angular_momentum < paper_like.gyroscope.angular_momentum


def test_bad_bounds_fail_with_one_line(paper_like):
    with pytest.raises(ParameterError, match=r"bounds = \(50, 10\) N m s"):
        minimum_momentum_lmi(paper_like, Region((5.0, 60.0)), Limits(), bounds=(50, 10))


def test_cli_solves_an_lmi_sizing_problem(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    from gyrodesign.stabilisers.active import load_schedule

    path = Path(__file__).resolve().parents[2] / "problems" / "lmi_min_angular_momentum.toml"
    cli = subprocess.run([sys.executable, "-m", "gyrodesign", "solve", str(path), "--json",
                          "--quiet", "--out", str(tmp_path)], capture_output=True, text=True)
    assert cli.returncode == 0, cli.stderr
    out = json.loads(cli.stdout)
    for key in ("status", "objective", "max_violation", "solve_time_s", "angular_momentum",
                "impulse_bound"):
        assert key in out
    assert out["verified"] and out["angular_momentum"] / out["infeasible_below"] <= 1.02
    load_schedule(tmp_path / "schedule.json")   # the gains at the answer, usable as they are


def test_fixed_passive_gains_are_the_passive_unit(paper_like):
    k_s, c_s = 100.0, 2.65
    syn = synthesise(paper_like, Region((10.0, 60.0)), nodes=3, limits=LIMITS,
                     passive=(k_s, c_s))
    assert syn.feasible, syn.notes
    speeds = [10.0, 35.0, 60.0]
    passive = with_stabiliser(with_gyroscope(paper_like, swing_stiffness=k_s,
                                             swing_damping=c_s), "passive")
    ours = np.linalg.eigvals(closed_loop(linearise(vehicle_model(active_vehicle(paper_like)),
                                                   speeds), syn.schedule).standard_form()[0])
    theirs = np.linalg.eigvals(linearise(vehicle_model(passive), speeds).standard_form()[0])
    for a, b in zip(ours, theirs):
        cost = np.abs(a[:, None] - b[None, :])
        rows, cols = linear_sum_assignment(cost)
        assert cost[rows, cols].max() < 1e-6 * max(1.0, np.abs(b).max())


def test_passive_sizing_needs_at_least_the_active_rotor(paper_like):
    # 6.5-60 m/s: the bare motorcycle's weave is unstable below 7.8 m/s, so the unit must act
    search = PassiveSearch((2.0, 200.0), 3, 1.0)
    passive = minimum_momentum_lmi(paper_like, Region((6.5, 60.0)), LIMITS,
                                   tolerance=0.1, nodes=3, passive=search, probes=2)
    assert passive.found and passive.synthesis.feasible and not passive.not_feasible_above
    k_s, c_s = passive.spring
    g = with_scaled_rotor(paper_like, passive.angular_momentum).gyroscope
    assert np.isclose(k_s, np.geomspace(2.0, 200.0, 3), rtol=1e-12).any()
    assert c_s == pytest.approx(2.0 * math.sqrt(k_s * g.diametral_inertia))
    below = dict((H, (ok, note)) for H, ok, note in passive.trials)[passive.infeasible_below]
    assert not below[0] and "none of 3 springs" in below[1]
    nodes = passive.synthesis.nodes
    for u, (swing, torque) in zip(nodes, peak_swing_and_torque(
            with_scaled_rotor(paper_like, passive.angular_momentum),
            passive.synthesis.schedule, nodes, LIMITS.initial_roll)):
        assert swing <= LIMITS.swing_angle * (1 + 1e-6) and \
            torque <= LIMITS.swing_torque * (1 + 1e-6), u
    active = minimum_momentum_lmi(paper_like, Region((6.5, 60.0)), LIMITS,
                                  tolerance=0.1, nodes=3, probes=2)
    assert active.found and not active.not_feasible_above
    assert active.angular_momentum <= passive.angular_momentum * 1.1
