"""LMI synthesis: the gains are found, certified on the full model, and at the node speeds the
design model started from the initial roll keeps within the swing-angle and torque limits
(the invariant-ellipsoid guarantee, checked by simulating the linear loop); an impossible
torque limit is refused; bad problem files fail with one line."""

import math

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.problem import load_problem
from gyrodesign.robust.synthesis import Limits, synthesise
from tests.helpers import peak_swing_and_torque

LIMITS = Limits(math.radians(20.0), 100.0, math.radians(2.0))


@pytest.fixture(scope="module")
def synthesis(paper_like):
    return synthesise(paper_like, (5.0, 60.0), (0.0, 0.0), nodes=5, limits=LIMITS)


def test_synthesised_gains_respect_the_limits_and_are_certified(paper_like, synthesis):
    assert synthesis.feasible, synthesis.notes
    cert = certify_schedule(paper_like, synthesis.schedule, (5.0, 60.0), (0.0, 0.0), pieces=2,
                            refine=1)
    assert cert.proved, cert.statement()
    for u, (swing, torque) in zip(synthesis.nodes, peak_swing_and_torque(
            paper_like, synthesis.schedule, synthesis.nodes, LIMITS.initial_roll)):
        assert swing <= LIMITS.swing_angle * (1 + 1e-6), u
        assert torque <= LIMITS.swing_torque * (1 + 1e-6), u


def test_an_impossible_torque_limit_is_refused(paper_like):
    tight = Limits(math.radians(20.0), 0.05, math.radians(2.0))
    result = synthesise(paper_like, (20.0, 40.0), (0.0, 0.0), nodes=3, limits=tight)
    assert not result.feasible and result.schedule is None


@pytest.mark.parametrize("text, message", [
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\ncolour = 1\n', "region.colour: unknown key"),
    ('kind = "synthesis"\n', "region.speeds: missing"),
    ('kind = "solve"\n[region]\nspeeds = "5:60"\n', "kind = 'solve': must be 'synthesis'"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[limits]\nswing_torque = -1\n',
     "limits.swing_torque = -1 N m: must be a number from"),
])
def test_bad_problem_files(tmp_path, text, message):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_problem(path)
    assert message in str(info.value) and "\n" not in str(info.value)
