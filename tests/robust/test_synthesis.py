"""LMI synthesis: the gains are found, certified on the full model, and at the node speeds the
design model started from the initial roll keeps within the swing-angle and torque limits
(the invariant-ellipsoid guarantee, checked by simulating the linear loop); an impossible
torque limit is refused; bad problem files fail with one line.

The disturbance bound |sigma| <= gamma ||w||_2 (energy-to-peak) is checked against first
principles: for a frozen speed the loop is LTI and its energy-to-peak gain from w to sigma is
sqrt(c W c^T), W the controllability Gramian of (A, b_w) (Boyd et al. 1994, sec. 6.3.2);
the synthesised bound must hold at the nodes and between them."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg

from gyrodesign.errors import ParameterError
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.robust.problem import load_problem
from gyrodesign.robust.synthesis import Limits, synthesise
from tests.helpers import design_loop, peak_swing_and_torque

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


def _energy_to_peak(vehicle, schedule, speeds, disturbance="steer_torque"):
    lin = design_loop(vehicle, schedule, speeds)
    a, b = lin.standard_form()
    i, j = lin.state_names.index("swing"), lin.input_names.index(disturbance)
    gains = []
    for a_k, b_k in zip(a, b):
        W = scipy.linalg.solve_continuous_lyapunov(a_k, -np.outer(b_k[:, j], b_k[:, j]))
        gains.append(math.sqrt(W[i, i]))
    return np.array(gains)


def test_disturbance_to_swing_bound_holds_frozen(paper_like):
    gamma = 0.1   # rad per N m s^0.5: a 10 N m, 0.5 s steer push swings at most 0.71 rad
    limits = dataclasses.replace(LIMITS, disturbance="steer_torque", disturbance_to_swing=gamma)
    syn = synthesise(paper_like, (5.0, 60.0), (0.0, 0.0), nodes=3, limits=limits,
                     feasibility=True)
    assert syn.feasible, syn.notes
    speeds = [5.0, 12.0, 20.0, 32.5, 47.0, 60.0]
    gains = _energy_to_peak(paper_like, syn.schedule, speeds)
    assert (gains <= gamma).all(), gains
    # the bound binds somewhere (the same synthesis without it gives 0.15-0.16 rad/(N m s^0.5))
    free = synthesise(paper_like, (5.0, 60.0), (0.0, 0.0), nodes=3, limits=LIMITS)
    assert _energy_to_peak(paper_like, free.schedule, speeds).max() > gamma
    tight = dataclasses.replace(limits, disturbance_to_swing=1e-3)
    assert not synthesise(paper_like, (5.0, 60.0), (0.0, 0.0), nodes=3, limits=tight,
                          feasibility=True).feasible


@pytest.mark.parametrize("disturbance, gamma, message", [
    ("swing_torque", 0.1, "limits.disturbance = 'swing_torque': must be one of steer_torque"),
    ("lean_torque", 0.1, "it does not act on the design model"),
    ("steer_torque", None, "disturbance and disturbance_to_swing go together"),
    ("steer_torque", -1.0, "disturbance_to_swing = -1.0"),
])
def test_bad_disturbance_fails_with_one_line(paper_like, disturbance, gamma, message):
    with pytest.raises(ParameterError, match=message):
        synthesise(paper_like, (5.0, 60.0), (0.0, 0.0), nodes=3,
                   limits=Limits(disturbance=disturbance, disturbance_to_swing=gamma))


@pytest.mark.parametrize("text, message", [
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\ncolour = 1\n', "region.colour: unknown key"),
    ('kind = "synthesis"\n', "region.speeds: missing"),
    ('kind = "solve"\n[region]\nspeeds = "5:60"\n', "kind = 'solve': must be 'synthesis'"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[limits]\nswing_torque = -1\n',
     "limits.swing_torque = -1 N m: must be a number from"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[design]\ngains = "big"\n',
     "design.gains = 'big': must be 'smallest' or 'any'"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[limits]\ndisturbance = 3\n',
     "limits.disturbance = 3: must be an input name"),
    ('kind = "synthesis"\noverrides = "x"\n[region]\nspeeds = "5:60"\n',
     "overrides = 'x': must be a table of dotted vehicle fields"),
    ('kind = "synthesis"\nvehicle = 5\n[region]\nspeeds = "5:60"\n',
     "vehicle = 5: must be a string"),
    ('kind = "synthesis"\ntitle = 5\n[region]\nspeeds = "5:60"\n', "title = 5: must be a string"),
    ('kind = "synthesis"\n[region]\nspeeds = "nan:60"\n', "region.speeds = 'nan:60': LOW and HIGH must be finite (m/s)"),
    ('kind = "synthesis"\n[region]\nspeeds = true\n', "region.speeds = True: must be"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[design]\nnodes = 2.5\n',
     "design.nodes = 2.5 nodes: must be a whole number from 2 to 65 nodes"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[design]\ndecay = true\n',
     "design.decay = True 1/s: must be a number from 0 to 100 1/s"),
    ('kind = "lmi_sizing"\n[region]\nspeeds = "5:60"\n[sizing]\nangular_momentum = [true, 9]\n',
     "sizing.angular_momentum = [True, 9] N m s: must be [LOW, HIGH]"),
])
def test_bad_problem_files(tmp_path, text, message):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_problem(path)
    assert message in str(info.value) and "\n" not in str(info.value)
