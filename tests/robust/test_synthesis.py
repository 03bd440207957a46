"""LMI synthesis: the gains are found, certified on the full model, and at the node speeds the
design model started from the initial roll keeps within the swing-angle and torque limits
(the invariant-ellipsoid guarantee, checked by simulating the linear loop); an impossible
torque limit is refused; bad problem files fail with one line.

The disturbance bound |sigma| <= gamma ||w||_2 (energy-to-peak) is checked against first
principles: for a frozen speed the loop is LTI and its energy-to-peak gain from w to sigma is
sqrt(c W c^T), W the controllability Gramian of (A, b_w) (Boyd et al. 1994, sec. 6.3.2);
the synthesised bound must hold at the nodes and between them.

An infeasible synthesis (the shipped problem with a 0.2 deg swing and a 0.01 N m torque limit)
names the limit that binds; each "feasible without it" is backed by gains that pass the numpy
re-check and, simulated, keep every other limit."""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from gyrodesign.errors import ParameterError
from gyrodesign.robust.region import Region
from gyrodesign.robust.certificate import certify_schedule
from gyrodesign.problems.synthesis import load_problem
from gyrodesign.robust.synthesis import RELAXABLE, Limits, Synthesis, synthesise
from tests.helpers import design_loop, peak_swing_and_torque

LIMITS = Limits(math.radians(20.0), 100.0, math.radians(2.0))
SHIPPED = Path(__file__).resolve().parents[2] / "problems" / "synthesis_limits.toml"
TIGHT = {"swing_angle": math.radians(0.2), "swing_torque": 0.01}   # issue 16, item 7


@pytest.fixture(scope="module")
def synthesis(paper_like):
    return synthesise(paper_like, Region((5.0, 60.0)), nodes=5, limits=LIMITS)


def test_synthesised_gains_respect_the_limits_and_are_certified(paper_like, synthesis):
    assert synthesis.feasible, synthesis.notes
    cert = certify_schedule(paper_like, synthesis.schedule, Region((5.0, 60.0)), pieces=2,
                            refine=1)
    assert cert.proved, cert.statement()
    for u, (swing, torque) in zip(synthesis.nodes, peak_swing_and_torque(
            paper_like, synthesis.schedule, synthesis.nodes, LIMITS.initial_roll)):
        assert swing <= LIMITS.swing_angle * (1 + 1e-6), u
        assert torque <= LIMITS.swing_torque * (1 + 1e-6), u


def test_an_impossible_torque_limit_is_refused(paper_like):
    tight = Limits(math.radians(20.0), 0.05, math.radians(2.0))
    result = synthesise(paper_like, Region((20.0, 40.0)), nodes=3, limits=tight)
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
    syn = synthesise(paper_like, Region((5.0, 60.0)), nodes=3, limits=limits,
                     feasibility=True)
    assert syn.feasible, syn.notes
    speeds = [5.0, 12.0, 20.0, 32.5, 47.0, 60.0]
    gains = _energy_to_peak(paper_like, syn.schedule, speeds)
    assert (gains <= gamma).all(), gains
    # the bound binds somewhere (the same synthesis without it gives 0.15-0.16 rad/(N m s^0.5))
    free = synthesise(paper_like, Region((5.0, 60.0)), nodes=3, limits=LIMITS)
    assert _energy_to_peak(paper_like, free.schedule, speeds).max() > gamma
    tight = dataclasses.replace(limits, disturbance_to_swing=1e-3)
    assert not synthesise(paper_like, Region((5.0, 60.0)), nodes=3, limits=tight,
                          feasibility=True).feasible


@pytest.mark.parametrize("disturbance, gamma, message", [
    ("swing_torque", 0.1, "limits.disturbance = 'swing_torque': must be one of steer_torque"),
    ("lean_torque", 0.1, "it does not act on the design model"),
    ("steer_torque", None, "disturbance and disturbance_to_swing go together"),
    ("steer_torque", -1.0, "disturbance_to_swing = -1.0"),
])
def test_bad_disturbance_fails_with_one_line(paper_like, disturbance, gamma, message):
    with pytest.raises(ParameterError, match=message):
        synthesise(paper_like, Region((5.0, 60.0)), nodes=3,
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
    ('kind = "synthesis"\n[region]\nspeeds = true\n', "region.speeds = true: must be"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[design]\nnodes = 2.5\n',
     "design.nodes = 2.5 nodes: must be a whole number from 2 to 65 nodes"),
    ('kind = "synthesis"\n[region]\nspeeds = "5:60"\n[design]\ndecay = true\n',
     "design.decay = true 1/s: must be a number from 0 to 100 1/s"),
    ('kind = "lmi_sizing"\n[region]\nspeeds = "5:60"\n[sizing]\nangular_momentum = [true, 9]\n',
     "sizing.angular_momentum = [true, 9] N m s: must be [LOW, HIGH]"),
])
def test_bad_problem_files(tmp_path, text, message):
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_problem(path)
    assert message in str(info.value) and "\n" not in str(info.value)


@pytest.fixture(scope="module")
def shipped():
    """The shipped synthesis problem with the issue's tight limits."""
    spec = load_problem(SHIPPED)
    return dataclasses.replace(spec, limits=dataclasses.replace(spec.limits, **TIGHT))


def _synthesise(spec, limits, **options):
    return synthesise(spec.vehicle, spec.region, nodes=spec.nodes,
                      decay=spec.decay, limits=limits, feasibility=not spec.smallest_gains,
                      **options)


def test_an_infeasible_synthesis_names_the_binding_limit(shipped):
    """The verdict is "infeasible" naming each binding limit, never the solver's error; each
    is backed by verified gains without it that, simulated at the nodes from the initial
    roll, keep every other limit and reach no more than the value the diagnosis states; a
    fresh synthesis without it is feasible too."""
    limits = shipped.limits
    result = _synthesise(shipped, limits, diagnose=True)
    assert not result.feasible and result.schedule is None
    assert result.binding and result.verdict.startswith("infeasible: "), result.verdict
    for r in (r for r in result.relaxations if r["unit"]):
        assert f"{r['relaxed'][0]} limit {r['asked']:.4g} {r['unit']}" in result.verdict
    for r in result.binding:
        name = r["relaxed"][0]
        assert r["least"] > r["asked"]     # the solver's least value, the other limits kept
        witness = result.witnesses[result.relaxations.index(r)]
        assert witness.feasible, witness.notes      # every inequality re-checked with numpy
        kept = {k for k in TIGHT if k != name}
        assert all(getattr(witness.limits, k) == getattr(limits, k) for k in kept)
        reach = {"swing_angle": r["verified_at"] / RELAXABLE["swing_angle"][1],
                 "swing_torque": r["verified_at"]}
        bound = {k: getattr(limits, k) for k in kept} | {name: reach[name]}
        for swing, torque in peak_swing_and_torque(shipped.vehicle, witness.schedule,
                                                   witness.nodes, limits.initial_roll):
            assert swing <= bound["swing_angle"] * (1 + 1e-6)
            assert torque <= bound["swing_torque"] * (1 + 1e-6)
        assert _synthesise(shipped, dataclasses.replace(limits, **{name: None})).feasible


@pytest.mark.parametrize("relaxations, verdict", [
    ([("swing_angle", "unknown (solver error: x)", False, None)],
     "unknown (solver error: x): without the swing_angle limit 20 deg: solver error; no "
     "relaxed problem was verified feasible"),
    ([("swing_angle", "infeasible", False, None)],
     "infeasible even without any limit"),
    ([("swing_angle", "unknown (solver error: x)", False, None),
      ("swing_torque", "optimal_inaccurate", False, None)],
     "unknown (solver error: x): without the swing_angle limit 20 deg: solver error; without "
     "the swing_torque limit 20 N m: not verified"),
    ([("swing_angle", "optimal", True, 10.0)], "feasible after all"),
])
def test_the_verdict_is_never_a_solver_error(relaxations, verdict):
    """"infeasible" only on the solver's word on a relaxed problem (its least value or its
    infeasibility certificate); otherwise "unknown", with what was and was not feasible."""
    entries = tuple({"relaxed": [name], "unit": RELAXABLE[name][0], "asked": 20.0,
                     "least": least, "least_verified": ok, "status": status,
                     "feasible_without": ok, "verified_at": least}
                    for name, status, ok, least in relaxations)
    result = Synthesis(None, "unknown (solver error: x)", 0.0, 0, 0, np.zeros(2), 0.0, LIMITS,
                       relaxations=entries)
    assert result.verdict.startswith(verdict), result.verdict


def test_synthesise_command_names_the_binding_limit_and_exits_1(tmp_path, shipped):
    """``gyrodesign synthesise`` on the tight problem: exit 1, the verdict in the text and
    in --json (with the binding list), writing no gains."""
    path = tmp_path / "tight.toml"
    path.write_text(SHIPPED.read_text().replace("swing_angle_deg = 20.0", "swing_angle_deg = 0.2")
                    .replace("swing_torque = 100.0", "swing_torque = 0.01"))
    assert load_problem(path).limits == shipped.limits
    runs = [subprocess.run([sys.executable, "-m", "gyrodesign", "synthesise", str(path),
                            "--out", str(tmp_path / "out"), "--quiet", *json_option],
                           capture_output=True, text=True) for json_option in ([], ["--json"])]
    assert [cli.returncode for cli in runs] == [1, 1], runs[0].stderr + runs[1].stderr
    summary = json.loads(runs[1].stdout)
    assert not summary["feasible"] and summary["binding"]
    assert summary["verdict"].startswith("infeasible: ")
    text = " ".join(runs[0].stdout.split())   # the terminal's line breaks undone
    assert summary["verdict"] in text
    for r in summary["binding"]:
        assert f"the {r['relaxed'][0]} limit {r['asked']:.4g} {r['unit']} binds" \
            in summary["verdict"]
    assert not (tmp_path / "out" / "schedule.json").exists()
