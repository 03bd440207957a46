"""Non-linear simulation against the linear model, tolerance independence, power, bad input.

References: the linear closed loop (the exact Jacobian of the same model) for small
manoeuvres, where the non-linear response must approach it with an error that shrinks
with the amplitude; the same run at two integrator tolerances; the power balance identity.
"""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from gyrodesign.errors import ParameterError
from gyrodesign.model import FALLEN_ROLL, linearise, vehicle_model
from gyrodesign.simulation import Manoeuvre, RiderGains, braking, load_manoeuvre, simulate
from gyrodesign.simulation.integrate import CHUNK_S, Stop, _integrate
from gyrodesign.simulation.rider import close_rider_loop
from gyrodesign.stabilisers import with_stabiliser

RIDER = RiderGains(-300.0, -60.0, 0.0)


@pytest.fixture(scope="module")
def passive(reference):
    locked = dataclasses.replace(reference, rider=dataclasses.replace(reference.rider, lean="locked"))
    return with_stabiliser(locked, "passive")


def small_turn(roll_deg):
    return Manoeuvre("small turn", 15.0, math.radians(roll_deg), 0.2, 0.6, 0.4, 2.0)


def linear_roll(vehicle, man, times):
    """Roll of the linear closed loop (rider PD on the target) from the same start."""
    lin = close_rider_loop(linearise(vehicle_model(vehicle), [man.speed]), RIDER)
    a, b = lin.standard_form()
    a, b = a[0], b[0][:, 0]
    i_roll = lin.state_names.index("roll")
    h = 1e-6

    def rhs(t, x):
        ref = man.roll_target(t)
        ref_rate = (man.roll_target(t + h) - man.roll_target(t - h)) / (2 * h)
        torque = RIDER.proportional * ref + RIDER.derivative * ref_rate
        return a @ x + b * torque

    sol = solve_ivp(rhs, (0, man.duration), np.zeros(a.shape[0]), t_eval=times, rtol=1e-10,
                    atol=1e-12, method="LSODA")
    return sol.y[i_roll]


def test_small_manoeuvres_follow_the_linear_model(passive):
    errors = []
    for roll_deg in (0.5, 2.0):
        man = small_turn(roll_deg)
        run = simulate(passive, man, RIDER, samples_per_second=100)
        assert run.completed and run.stop is Stop.COMPLETED and run.stopped_by == "completed"
        lin = linear_roll(passive, man, run.time)
        errors.append(np.abs(run.states["roll"] - lin).max() / np.abs(lin).max())
    assert errors[0] < 2e-3                 # within 0.2 % of the linear response at 0.5 deg
    assert errors[0] < 0.5 * errors[1]      # and the error shrinks with the amplitude


def test_results_do_not_depend_on_the_integrator_tolerance(passive):
    man = small_turn(20.0)
    a = simulate(passive, man, RIDER, samples_per_second=50, rtol=1e-6, atol=1e-8)
    b = simulate(passive, man, RIDER, samples_per_second=50, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.states["roll"], b.states["roll"], atol=1e-4)  # rad
    np.testing.assert_allclose(a.states["swing"], b.states["swing"], atol=1e-4)


def test_power_balance_holds_along_a_run(passive):
    run = simulate(passive, small_turn(30.0), RIDER, samples_per_second=50)
    rate, power = run.outputs["energy_rate"], run.outputs["total_power"]
    np.testing.assert_allclose(rate, power, rtol=0, atol=1e-8 * np.abs(power).max())


def test_events_stop_a_run_and_say_why(passive):
    """Hands off at walking pace from a small lean: the motorcycle falls over."""
    original = with_stabiliser(passive, "none")
    model = vehicle_model(original)
    x0 = model.zero_state(1.0)
    x0[model.index("roll")] = 0.05
    man = Manoeuvre("hands off", 1.0, 0.0, 0.0, 1.0, 0.0, 5.0)
    run = simulate(original, man, RiderGains(0.0, 0.0, 0.0), initial_state=x0)
    assert run.stop is Stop.FELL and not run.completed
    assert "fell" in run.stopped_by and run.time[-1] < 5.0
    assert abs(run.states["roll"][-1]) > FALLEN_ROLL


def _scalar_rhs(expression):
    """x' = expression(x) as the closed loop's (x, t, theta) right-hand side."""
    x, t, theta = ca.SX.sym("x"), ca.SX.sym("t"), ca.SX.sym("theta")
    return ca.Function("rhs", [x, t, theta], [expression(x) + 0 * t + 0 * theta])


def test_integration_ends_with_the_chunk_of_the_first_event():
    """x' = 1 from 0 crosses its limit 1 just after t = 1: the integration stops with the
    chunk that holds the crossing and the states are x = t."""
    grid = np.linspace(0.0, 5.0, 501)
    opts = (("abstol", 1e-10), ("reltol", 1e-10))
    traj, times, failure = _integrate(_scalar_rhs(lambda x: 1 + 0 * x), [0.0], grid, [0.0],
                                      opts, [(0, 1.0)])
    assert failure == ""
    assert times[-1] == pytest.approx(math.ceil(1.01 / CHUNK_S) * CHUNK_S)
    np.testing.assert_allclose(traj[0], times, atol=1e-8)


def test_integration_reports_where_the_solver_failed():
    """x' = x^2 from 1 blows up at t = 1 (x = 1 / (1 - t)): the states up to there are kept
    and the failure names the output interval it happened in."""
    grid = np.linspace(0.0, 2.0, 201)
    opts = (("abstol", 1e-10), ("reltol", 1e-10), ("max_num_steps", 500))
    traj, times, failure = _integrate(_scalar_rhs(lambda x: x ** 2), [0.0], grid, [1.0],
                                      opts, [])
    assert "integrator failed at t = 0.99" in failure
    assert times[-1] == pytest.approx(0.99)
    np.testing.assert_allclose(traj[0], 1 / (1 - times), rtol=1e-5)


@pytest.mark.parametrize("field, value, message", [
    ("duration", 0.0, "manoeuvre.duration = 0.0 s: must be a number from 0.001 to 600 s"),
    ("duration", 1e5, "manoeuvre.duration = 100000.0 s: must be a number from 0.001 to 600 s"),
    ("speed", -1.0, "manoeuvre.speed = -1.0 m/s: must be a number from 0 to 100 m/s"),
    ("speed", True, "manoeuvre.speed = true m/s: must be a number from 0 to 100 m/s"),
    ("speed", math.nan, "manoeuvre.speed = nan m/s: must be a number from 0 to 100 m/s"),
    ("hold", "2", "manoeuvre.hold = '2' s: must be a number from 0 to 600 s"),
])
def test_bad_manoeuvre(field, value, message):
    args = dict(name="m", speed=15.0, roll=0.1, start=0.0, ramp=1.0, hold=0.0, duration=2.0)
    args[field] = value
    with pytest.raises(ParameterError) as info:
        Manoeuvre(**args)
    assert str(info.value) == message


def test_simulate_cli_writes_results_and_rejects_bad_input(tmp_path):
    import subprocess
    import sys

    import json

    ok = subprocess.run([sys.executable, "-m", "gyrodesign", "simulate", "--roll", "5",
                         "--duration", "1.5", "--out", str(tmp_path), "--json"],
                        capture_output=True, text=True, timeout=300)
    assert ok.returncode == 0, ok.stderr
    result = json.loads(ok.stdout)
    assert result["stopped_by"] == "completed" and result["end_time_s"] == 1.5
    assert 4.0 < result["peaks"]["roll_deg"] < 7.0          # the rider tracks the 5 deg target
    assert (tmp_path / "simulation.csv").stat().st_size > 0
    assert (tmp_path / "simulation.png").stat().st_size > 0
    def fails(*args):
        bad = subprocess.run([sys.executable, "-m", "gyrodesign", "simulate", *args],
                             capture_output=True, text=True, timeout=120)
        assert bad.returncode == 2, bad.stderr
        return bad.stderr

    assert "manoeuvre.duration = 0.0 s: must be a number from 0.001 to 600 s" in fails(
        "--duration", "0")
    assert "no such file (named manoeuvres: cornering, braking" in fails("--manoeuvre", "loop")
    assert "--roll: not an option of the braking manoeuvre" in fails("--manoeuvre", "braking",
                                                                      "--roll", "5")
    assert "manoeuvre.deceleration = 20.0 m/s^2: must be a number from 0.01 to 15" in fails(
        "--manoeuvre", "braking", "--deceleration", "20")


def test_manoeuvre_files(tmp_path):
    path = tmp_path / "brake.toml"
    path.write_text("[manoeuvre]\nspeed = 10.0\nduration = 6.0\ndeceleration = 3.0\n"
                    "brake_start = 0.5\ninitial_roll_deg = 2.0\n")
    man = load_manoeuvre(path)
    assert (man.name, man.speed, man.deceleration) == ("brake", 10.0, 3.0)
    assert man.initial_roll == pytest.approx(np.radians(2.0))
    path.write_text("[manoeuvre]\nspeed = 10.0\nduration = 6.0\nbrakes = 3.0\n")
    with pytest.raises(ParameterError, match="brakes: unknown key"):
        load_manoeuvre(path)
    path.write_text("[manoeuvre]\nduration = 6.0\n")
    with pytest.raises(ParameterError, match="speed: missing"):
        load_manoeuvre(path)


@pytest.mark.parametrize("line, message", [
    ("speed = true", r"^manoeuvre\.speed = true m/s: must be a number from 0 to 100 m/s$"),
    ("speed = nan", r"^manoeuvre\.speed = nan m/s: must be a number"),
    ("roll_deg = true", r"^manoeuvre\.roll_deg = true deg: must be a number from -68\.75 to "
                        r"68\.75 deg$"),
    ("initial_roll_deg = 'x'", r"^manoeuvre\.initial_roll_deg = 'x' deg: must be a number"),
    ("roll_deg = " + "9" * 400, r"^manoeuvre\.roll_deg = <a 400-digit integer> deg"),
    ("duration = 100000", r"^manoeuvre\.duration = 100000 s: must be a number from 0\.001 "
                          r"to 600 s$"),
    ("name = 5", r"^manoeuvre\.name = 5: must be a string$"),
])
def test_manoeuvre_file_values(tmp_path, line, message):
    """Booleans are not numbers (``speed = true`` ran at 1 m/s), degrees are checked before
    they are converted, and a run has an end (at most 600 s)."""
    values = {"speed": "10.0", "duration": "6.0"}
    key = line.split(" = ")[0]
    values[key] = line.split(" = ", 1)[1]
    path = tmp_path / "m.toml"
    path.write_text("[manoeuvre]\n" + "".join(f"{k} = {v}\n" for k, v in values.items()))
    with pytest.raises(ParameterError, match=message):
        load_manoeuvre(path)


@pytest.mark.parametrize("deceleration", [0.0, math.nan])
def test_braking_needs_a_deceleration(deceleration):
    """A zero deceleration divided by zero (a traceback) when the braking time was computed."""
    with pytest.raises(ParameterError, match=r"^manoeuvre\.deceleration = .* m/s\^2: must be a "
                                             r"number from 0\.01 to 15 m/s\^2$"):
        braking(20.0, deceleration)


def test_unreadable_manoeuvre_file(tmp_path):
    with pytest.raises(ParameterError, match=r"^manoeuvre '.*': is a directory, not a file$"):
        load_manoeuvre(tmp_path)


def test_braking_profile_integrates_to_a_stop():
    """u_ref is the integral of a_ref (finite differences) and ends at rest."""
    man = braking(20.0, 4.0)
    t = np.linspace(0.0, man.duration, 400)
    u = np.array([float(man.speed_target(x)) for x in t])
    a = np.array([float(man.acceleration_target(x)) for x in t])
    np.testing.assert_allclose(np.gradient(u, t)[5:-5], a[5:-5], atol=0.05)
    assert u[0] == 20.0 and u[-1] == 0.0 and a.min() == pytest.approx(-4.0)
