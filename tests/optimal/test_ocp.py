"""Standstill recovery, minimum angular momentum and the diagnosis of an infeasible problem,
solved on the non-linear model (slow: each solve builds an NLP of 30-60 intervals).

What is asserted and why:
- the optimum respects every limit and ends upright at rest (IPOPT's word is not taken:
  the limits are re-checked on the trajectory);
- refining the mesh from 30 to 60 intervals moves the objective and the roll trajectory
  by less than stated bounds;
- multiple shooting (Gauss-Legendre inside the NLP, limits at the mesh points) and Radau
  collocation, on the same 120 control intervals, agree on the objective and the
  trajectories within stated bounds;
- re-simulated with CVODES under the optimal controls, the slow states (roll, swing
  angle) stay on the plan within a stated fraction of their scale;
- eq. (7): the roll impulse the recovery needed is within I_g Omega sin sigma_max;
- the minimum angular momentum is binding: 10 % less cannot right the vehicle;
- a torque limit too small is reported with that limit named, not as an exception.
"""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.optimal import Collocation, MultipleShooting
from gyrodesign.problems.ocp import load_problem, run_problem

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
STANDSTILL = ROOT / "problems" / "standstill_recovery.toml"


def _run(path, transcription, **changes):
    pf = load_problem(path)
    problem = dataclasses.replace(pf.problem, **changes) if changes else pf.problem
    return run_problem(dataclasses.replace(pf, problem=problem, transcription=transcription))


@pytest.fixture(scope="module")
def collocation():
    return _run(STANDSTILL, Collocation(30, 3))


def test_standstill_recovery_respects_limits_and_ends_upright(collocation):
    r = collocation
    assert r.success, r.message
    pf = load_problem(STANDSTILL)
    for lim in pf.problem.limits:
        q = r.controls.get(lim.quantity, r.states.get(lim.quantity))
        assert lim.lower - 1e-6 * lim.scale <= q.min() and q.max() <= lim.upper + 1e-6 * lim.scale
    for name in ("roll", "roll_rate", "steer", "swing_rate"):
        assert abs(r.states[name][-1]) < 1e-8
    assert r.states["roll"][0] == pytest.approx(math.radians(5.0))


def test_mesh_refinement_moves_the_objective_by_little(collocation):
    # 30 -> 60 intervals: 0.01 % measured, 60 -> 120: 0.5 % (the gimbal's 163 rad/s
    # transient after the first torque step is resolved by neither mesh; README "Known
    # limits"); 2 % is the stated bound
    finer = _run(STANDSTILL, Collocation(60, 3))
    assert finer.success, finer.message
    assert finer.objective == pytest.approx(collocation.objective, rel=0.02)
    roll = np.interp(collocation.time, finer.time, finer.states["roll"])
    assert np.abs(roll - collocation.states["roll"]).max() < 0.05 * math.radians(5.0)


def test_multiple_shooting_and_collocation_agree():
    # the same 120 piecewise-constant controls, two integrators: measured 0.22 % apart in
    # the objective (0.01438 / 0.01441), 0.23 % of the initial roll, 0.24 deg of swing,
    # 0.96 N m of torque at most; the bounds below are 2-10 times these
    colloc = _run(STANDSTILL, Collocation(120, 3))
    shooting = _run(STANDSTILL, MultipleShooting(120, 1, 2))
    assert colloc.success and shooting.success, (colloc.message, shooting.message)
    assert shooting.objective == pytest.approx(colloc.objective, rel=0.01)
    assert np.array_equal(shooting.time, colloc.time)
    roll = np.abs(shooting.states["roll"] - colloc.states["roll"]).max()
    swing = np.abs(shooting.states["swing"] - colloc.states["swing"]).max()
    torque = np.abs(shooting.controls["swing_torque"] - colloc.controls["swing_torque"]).max()
    print(f"objective {colloc.objective:.5f} / {shooting.objective:.5f}, roll "
          f"{roll / math.radians(5.0):.4f} of phi0, swing {math.degrees(swing):.3f} deg, "
          f"torque {torque:.3f} N m")
    assert roll < 0.02 * math.radians(5.0)
    assert swing < math.radians(1.0)
    assert torque < 0.05 * 150.0          # 5 % of the torque limit
    assert shooting.checks["replay"]["holds"] and colloc.checks["replay"]["holds"]


def test_replay_follows_the_plan_and_eq7_holds(collocation):
    replay = collocation.checks["replay"]
    # roll and swing angle over any one interval within 1 % of their scales
    assert replay["defects"]["roll"] < 1e-2 and replay["defects"]["swing"] < 1e-2
    assert replay["holds"]
    impulse = collocation.checks["impulse_bound"]
    assert impulse["holds"] and impulse["needed_N_m_s"] > 0.3 * impulse["capacity_N_m_s"]


def test_minimum_angular_momentum_is_binding():
    path = ROOT / "problems" / "min_angular_momentum.toml"
    sized = _run(path, Collocation(30, 3))
    assert sized.success, sized.message
    H = sized.design["angular_momentum"]
    assert sized.checks["impulse_bound"]["holds"]
    # the same recovery with a rotor 10 % smaller (by the same sizing law) is infeasible
    pf = load_problem(path)
    smaller = dataclasses.replace(pf.problem.design[0], lower=0.9 * H, upper=0.9 * H,
                                  guess=0.9 * H)
    r = _run(path, Collocation(30, 3), design=(smaller,))
    assert not r.success


def test_too_small_torque_limit_names_the_binding_limit(tmp_path):
    result = _run(ROOT / "tests" / "data" / "infeasible_standstill.toml", Collocation(30, 3))
    assert not result.success
    assert "swing_torque" in result.binding and result.binding["swing_torque"] > 1.0
    assert "swing_torque" in result.message
    cli = subprocess.run([sys.executable, "-m", "gyrodesign", "solve",
                          str(ROOT / "tests" / "data" / "infeasible_standstill.toml"),
                          "--out", str(tmp_path), "--json", "--quiet"],
                         capture_output=True, text=True)
    assert cli.returncode == 1
    summary = json.loads(cli.stdout)
    assert summary["success"] is False and "swing_torque" in summary["binding"]
    assert (tmp_path / "result.json").exists() and (tmp_path / "trajectory.png").exists()


@pytest.mark.parametrize("text, message", [
    ('kind = "standstill_recovery"\n[limits]\nswing_torque = -3.0\n',
     "limits.swing_torque = -3.0 N m: must be a number from"),
    ('kind = "standstill_recovery"\n[scenario]\nroll = 3\n', "scenario.roll: unknown key"),
    ('kind = "sizing"\n', "kind = 'sizing': must be one of"),
    ('kind = "min_angular_momentum"\n[sizing]\nangular_momentum = [50, 10]\n',
     "sizing.angular_momentum = [50, 10] N m s: must be [LOW, HIGH]"),
    ('kind = "braking_to_stop"\n[scenario]\nduration = 1.0\n',
     "scenario.duration = 1 s: too short to stop from 20 m/s at 8 m/s^2"),
    ('kind = "braking_to_stop"\n[disturbance]\nlean_torque = 50.0\n',
     "rider.lean = 'locked': a lean-torque disturbance needs lean = 'free'"),
])
def test_malformed_problem_fails_before_solving_with_one_line(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    cli = subprocess.run([sys.executable, "-m", "gyrodesign", "solve", str(path), "--quiet"],
                         capture_output=True, text=True)
    assert cli.returncode == 2
    err = cli.stderr.strip()
    assert message in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("text, message", [
    ('kind = "standstill_recovery"\noverrides = "x"\n',
     "overrides = 'x': must be a table of dotted vehicle fields"),
    ('kind = "standstill_recovery"\nvehicle = 5\n', "vehicle = 5: must be a string"),
    ('kind = "standstill_recovery"\ntitle = [1]\n', "title = [1]: must be a string"),
    ('kind = "standstill_recovery"\noverrides = { "gyroscope.spin_speed_rpm" = 1e300 }\n',
     "gyroscope.spin_speed_rpm = 1e+300 rpm: must be <= 100000 rpm"),
    ('kind = "standstill_recovery"\n[scenario]\nspeed = true\n',
     "scenario.speed = true m/s: must be a number from 0 to 80 m/s"),
    ('kind = "standstill_recovery"\n[scenario]\nduration = nan\n',
     "scenario.duration = nan s: must be a number from 0.1 to 30 s"),
    ('kind = "standstill_recovery"\n[limits]\nswing_torque = ' + "9" * 400 + "\n",
     "limits.swing_torque = <a 400-digit integer> N m: must be a number from"),
    ('kind = "standstill_recovery"\n[transcription]\nintervals = 2.5\n',
     "transcription.intervals = 2.5 intervals: must be a whole number from 2 to 5000"),
    ('kind = "standstill_recovery"\n[transcription]\nmethod = 3\n',
     "transcription.method = 3: must be one of collocation, multiple_shooting"),
    ('kind = "standstill_recovery"\nlimits = 3\n', "[limits]: must be a table"),
    ('kind = "optimal_lean_in"\noverrides = "x"\n', "overrides = 'x': must be a table"),
    ('kind = "optimal_lean_in"\nvehicle = 5\n', "vehicle = 5: must be a string"),
    ('kind = "optimal_lean_in"\n[scenario]\ntarget_roll_deg = true\n',
     "scenario.target_roll_deg = true deg: must be a number from 1 to 55 deg"),
    ('kind = "optimal_lean_in"\n[transcription]\nintervals = 0\n',
     "transcription.intervals = 0 intervals: must be a whole number from 2 to 5000"),
])
def test_wrong_types_in_a_problem_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_problem(path)
    assert message in str(info.value) and "\n" not in str(info.value), str(info.value)
    assert str(info.value).startswith(f"{path}: ")


@pytest.mark.parametrize("intervals", [0, -5, 1, 2.5, True])
def test_intervals_below_the_files_range_are_refused_not_ignored(intervals):
    """``--intervals 0`` solved with the file's 60 (0 is falsy): now it is refused."""
    with pytest.raises(ParameterError, match=r"intervals = .* intervals: must be a whole number "
                                             r"from 2 to 5000 intervals"):
        load_problem(STANDSTILL, intervals=intervals)


def test_given_intervals_replace_the_files():
    assert load_problem(STANDSTILL, intervals=7).transcription.intervals == 7


def test_unreadable_problem_file(tmp_path):
    path = tmp_path / "p.toml"
    path.write_bytes("kind = 'standstill_recovery' # caf\u00e9".encode("utf-16"))
    with pytest.raises(ParameterError, match=r"^problem '.*p\.toml': not UTF-8 text"):
        load_problem(path)
    with pytest.raises(ParameterError, match=r"^problem '.*': is a directory, not a file"):
        load_problem(tmp_path)


def test_every_shipped_problem_still_loads():
    """The readers' stricter types and the vehicle bounds accept every shipped problem."""
    import tomllib

    from gyrodesign.problems.calibration import load_calibration
    from gyrodesign.problems.synthesis import load_problem as load_synthesis

    for path in sorted((ROOT / "problems").glob("*.toml")):
        kind = tomllib.loads(path.read_text())["kind"]
        loader = {"synthesis": load_synthesis, "lmi_sizing": load_synthesis,
                  "calibration": load_calibration}.get(kind, load_problem)
        assert loader(path).title, path


def test_vehicle_option_replaces_the_problems_vehicle(tmp_path):
    """--vehicle puts another vehicle under the problem (its overrides still applied): a file
    that is the reference under another name gives the same NLP; a vehicle without a
    gyroscope is refused before solving."""
    bike = tmp_path / "bike.toml"
    bike.write_text((ROOT / "gyrodesign" / "vehicle" / "vehicles" / "reference.toml")
                    .read_text().replace('name = "reference"', 'name = "my bike"'))
    mine = load_problem(STANDSTILL, intervals=20, base_vehicle=str(bike))
    theirs = load_problem(STANDSTILL, intervals=20)
    mine, theirs = mine.problem.plant.model.vehicle, theirs.problem.plant.model.vehicle
    assert mine.name == "my bike" and mine != theirs
    assert dataclasses.replace(mine, name="reference", source=theirs.source) == theirs
    cli = subprocess.run([sys.executable, "-m", "gyrodesign", "solve", str(STANDSTILL),
                          "--vehicle", "benchmark_bicycle", "--quiet"],
                         capture_output=True, text=True)
    assert cli.returncode == 2 and "has no [gyroscope]" in cli.stderr


def test_kept_nlp_with_new_numbers_solves_like_a_fresh_one():
    """The NLP is built once per structure and scales: a new horizon (a parameter) keeps it
    and solves to a fresh NLP's bits; a new swing limit (the swing's scale) builds another,
    so that no result depends on the problems solved before it."""
    import math as m

    from gyrodesign.optimal import transcription

    tr = Collocation(20, 3)
    wide = load_problem(STANDSTILL).problem
    shorter = dataclasses.replace(wide, duration=2.5)
    narrow = load_problem(STANDSTILL, limits={"swing_angle_deg": 30.0}).problem  # binds: 39 deg free
    transcription._CACHE.clear()
    first = transcription.solve(wide, tr, diagnose=False)
    kept = transcription.solve(shorter, tr, diagnose=False)
    assert len(transcription._CACHE) == 1          # the second solve reused the first NLP
    after = transcription.solve(narrow, tr, diagnose=False)
    assert len(transcription._CACHE) == 2          # another scale, another NLP
    for solved, problem in ((kept, shorter), (after, narrow)):
        transcription._CACHE.clear()
        fresh = transcription.solve(problem, tr, diagnose=False)
        assert solved.success and fresh.success and solved.objective == fresh.objective
        for name, series in fresh.states.items():
            assert np.array_equal(series, solved.states[name]), name
    assert after.peak("swing") <= m.radians(30.0) * (1 + 1e-6) < first.peak("swing")


def test_recovery_at_walking_pace(tmp_path):
    # the "0 (and 0.5) m/s": the same file with the speed held at 0.5 m/s
    text = STANDSTILL.read_text().replace("speed = 0.0 ", "speed = 0.5 ")
    assert "speed = 0.5 " in text
    path = tmp_path / "walking_pace.toml"
    path.write_text(text)
    r = _run(path, Collocation(30, 3))
    assert r.success, r.message
    # held by a proportional law of 1/s bandwidth: measured within 0.4 %; 1 % stated
    assert r.states["speed"] == pytest.approx(0.5, abs=0.005)
    for name in ("roll", "roll_rate", "steer", "swing_rate"):
        assert abs(r.states[name][-1]) < 1e-8
    assert r.checks["replay"]["holds"] and r.checks["impulse_bound"]["holds"]
