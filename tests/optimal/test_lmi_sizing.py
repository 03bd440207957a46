"""LMI sizing by bisection: the answer is verified feasible, the trial just below it is not,
and the bracket is as tight as asked (slow: about ten syntheses)."""

import math

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.optimal.lmi_sizing import minimum_momentum_lmi, vehicle_with_momentum
from gyrodesign.robust.synthesis import Limits

pytestmark = pytest.mark.slow


def test_bisection_brackets_the_smallest_feasible_momentum(paper_like):
    limits = Limits(math.radians(20.0), 100.0, math.radians(2.0))
    r = minimum_momentum_lmi(paper_like, (5.0, 60.0), (0.0, 0.0), limits, tolerance=0.05)
    assert r.found and r.synthesis.feasible and r.synthesis.verified
    assert r.angular_momentum / r.infeasible_below <= 1.05
    tried = dict((H, ok) for H, ok, _ in r.trials)
    assert tried[r.angular_momentum] and not tried[r.infeasible_below]
    # the rotor the answer stands for has that momentum (sizing law)
    g = vehicle_with_momentum(paper_like, r.angular_momentum).gyroscope
    assert g.angular_momentum == pytest.approx(r.angular_momentum, rel=1e-12)
    # the shipped 99.9 N m s unit is feasible for these limits, so the answer is below it
    assert r.angular_momentum < paper_like.gyroscope.angular_momentum


def test_bad_bounds_fail_with_one_line(paper_like):
    with pytest.raises(ParameterError, match=r"bounds = \(50, 10\) N m s"):
        minimum_momentum_lmi(paper_like, (5.0, 60.0), (0.0, 0.0), Limits(), bounds=(50, 10))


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
