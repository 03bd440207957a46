"""Gain-scheduled LQR: the gains solve the Riccati equation, interpolation, files, closed loop.

References are first principles: scipy's independent Riccati solver (the LQR gain is
K = R^-1 B^T P), LQR's guarantee of a stable closed loop at each set-point, and the
definition T_sigma = -K x of the closed loop.
"""

import json

import numpy as np
import pytest
import scipy.linalg

from gyrodesign.analysis.steady_turn import steady_turn_speeds
from gyrodesign.errors import ParameterError
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.stabilisers.active import (CONTROLLED_STATES, TABLE2, GainSchedule, active_vehicle,
                                           closed_loop, design_schedule, load_schedule,
                                           named_schedule, table2_schedule)
from tests.helpers import with_gyroscope


@pytest.fixture(scope="module")
def active(reference):
    return active_vehicle(reference)


@pytest.fixture(scope="module")
def table2(active):
    return table2_schedule(active)


def test_gains_are_the_riccati_solution(active, table2):
    lin = linearise(vehicle_model(active), list(table2.speeds)).reduced()
    a, b = lin.standard_form()
    for k, (u, q, r) in enumerate(sorted(TABLE2)):
        Q = np.zeros((10, 10))
        Q[CONTROLLED_STATES.index("roll"), CONTROLLED_STATES.index("roll")] = 1.0
        Q[CONTROLLED_STATES.index("swing"), CONTROLLED_STATES.index("swing")] = q
        bs = b[k][:, 1:2]
        P = scipy.linalg.solve_continuous_are(a[k], bs, Q, np.array([[r]]))
        expected = (bs.T @ P / r)[0]
        np.testing.assert_allclose(table2.gains[k], expected, rtol=1e-6,
                                   atol=1e-8 * np.abs(expected).max())
        # LQR's guarantee at its own set-point, on its own (reduced) model.
        closed = a[k] - bs @ table2.gains[k][None, :]
        assert np.linalg.eigvals(closed).real.max() < 0


def test_schedule_interpolates_linearly_and_clamps(table2):
    s, K = np.array(table2.speeds), table2.gains
    np.testing.assert_array_equal(table2.at(s[1]), K[1])
    np.testing.assert_allclose(table2.at(0.5 * (s[1] + s[2])), 0.5 * (K[1] + K[2]), rtol=1e-12)
    np.testing.assert_array_equal(table2.at(0.0), K[0])
    np.testing.assert_array_equal(table2.at(200.0), K[-1])
    assert table2.at(np.array([1.0, 2.0])).shape == (2, 10)


def test_acceleration_schedule_interpolates_bilinearly_and_clamps():
    rng = np.random.default_rng(2)
    table = rng.normal(size=(3, 2, 10))                 # accelerations x speeds x states
    sched = GainSchedule((2.0, 10.0), table, accelerations=(-4.0, -2.0, 0.0))
    np.testing.assert_array_equal(sched.at(10.0, -2.0), table[1, 1])
    np.testing.assert_allclose(sched.at(6.0, -3.0), 0.25 * table[:2].sum(axis=(0, 1)),
                               rtol=1e-12)
    np.testing.assert_array_equal(sched.at(0.0, -9.0), table[0, 0])     # clamped both ways
    np.testing.assert_array_equal(sched.at(99.0, 5.0), table[2, 1])
    assert sched.at(np.array([2.0, 3.0, 4.0]), -1.0).shape == (3, 10)


def test_closed_loop_is_a_minus_b_k(active, table2):
    lin = linearise(vehicle_model(active), [3.0, 25.0])
    cl = closed_loop(lin, table2)
    x = np.random.default_rng(0).normal(size=len(lin.state_names))
    idx = [lin.state_names.index(s) for s in CONTROLLED_STATES]
    for i, u in enumerate(lin.speeds):
        torque = -table2.at(u) @ x[idx]
        np.testing.assert_allclose(cl.A[i] @ x, lin.A[i] @ x + lin.B[i][:, 1] * torque,
                                   rtol=1e-12, atol=1e-9)
    assert cl.A[0][lin.state_names.index("lean_rate"), lin.state_names.index("lean")] == \
        lin.A[0][lin.state_names.index("lean_rate"), lin.state_names.index("lean")]


def test_save_and_load_round_trip(table2, tmp_path):
    path = table2.save(tmp_path / "k.json")
    again = load_schedule(path)
    assert again.speeds == table2.speeds
    np.testing.assert_array_equal(again.gains, table2.gains)
    table = np.arange(60.0).reshape(2, 3, 10)
    two = GainSchedule((1.0, 2.0, 3.0), table, accelerations=(-1.0, 0.0))
    again = load_schedule(two.save(tmp_path / "k2.json"))
    assert again.accelerations == (-1.0, 0.0)
    np.testing.assert_array_equal(again.gains, table)


@pytest.mark.parametrize("speeds, gains, message", [
    ((4.0, 0.5), np.zeros((2, 10)), "must be strictly increasing"),
    ((0.5, 0.5), np.zeros((2, 10)), "must be strictly increasing"),
    ((0.5, 4.0), np.zeros((2, 9)), "shape (2, 9): must be (2, 10)"),
    ((0.5, 4.0), np.zeros((2, 2, 10)), "shape (2, 2, 10): must be (2, 10)"),
])
def test_bad_schedules_fail_with_one_line(speeds, gains, message):
    with pytest.raises(ParameterError) as info:
        GainSchedule(speeds, gains)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_bad_acceleration_axis():
    with pytest.raises(ParameterError, match=r"schedule.accelerations = \[0.0, -1.0\] m/s\^2: "
                                             "must be strictly increasing"):
        GainSchedule((1.0, 2.0), np.zeros((2, 2, 10)), accelerations=(0.0, -1.0))
    with pytest.raises(ParameterError, match=r"shape \(2, 10\): must be \(3, 2, 10\)"):
        GainSchedule((1.0, 2.0), np.zeros((2, 10)), accelerations=(-2.0, -1.0, 0.0))


def test_bad_schedule_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"speeds": [1, 2], "gains": [[0] * 10, [0] * 10], "colour": 1}))
    with pytest.raises(ParameterError, match="colour: unknown key"):
        load_schedule(path)
    with pytest.raises(ParameterError, match="no such file"):
        load_schedule(tmp_path / "missing.json")


GOOD = {"speeds": [1, 2], "gains": [[0] * 10, [0] * 10]}


@pytest.mark.parametrize("content, message", [
    ("[[1, 2]]", "must be a JSON object with speeds and gains (as gyrodesign writes it), not "
                 "[[1, 2]]"),
    ("42", "must be a JSON object with speeds and gains"),
    (json.dumps({"gains": GOOD["gains"]}), "speeds: missing"),
    (json.dumps({**GOOD, "speeds": 42}), "schedule.speeds = 42 m/s: must be a list of finite"),
    (json.dumps({**GOOD, "speeds": [[1, 2]]}), "schedule.speeds = [[1.0, 2.0]] m/s: must be a "
                                               "list of at least one finite number"),
    (json.dumps({**GOOD, "speeds": [1, True]}), "schedule.speeds = [1, true] m/s: must be a list"),
    (json.dumps({**GOOD, "gains": [[0] * 10, [0] * 9]}), "schedule.gains = [[0, 0, 0, 0, 0"),
    (json.dumps({**GOOD, "gains": [[0] * 10, ["x"] * 10]}), "must be a list of finite numbers"),
    ('{"speeds": [1, NaN], "gains": ' + json.dumps(GOOD["gains"]) + "}",
     "schedule.speeds = [1, nan] m/s: must be a list of finite numbers"),
    ('{"speeds": [1, 2], "gains": [[Infinity' + ", 0" * 9 + "], " + json.dumps([0] * 10) + "]}",
     "schedule.gains = [[inf, 0"),
    (json.dumps({**GOOD, "gains": [[1e308] + [0] * 9, [0] * 10]}),
     "schedule.gains = [[1e+308, 0, 0, 0, 0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0, ... N m per unit "
     "state: every entry must be from -1e+08 to 1e+08 N m per unit state"),
    (json.dumps({**GOOD, "speeds": [1, 1e300]}),
     "schedule.speeds = [1, 1e+300] m/s: every entry must be from 0 to 200 m/s"),
    (json.dumps({**GOOD, "accelerations": [-100]}),
     "schedule.accelerations = [-100] m/s^2: every entry must be from -20 to 20 m/s^2"),
    ('{"speeds": [1], "gains": ' + "[" * 900 + "]" * 900 + "}",
     "schedule.gains = " + "[" * 57 + "... N m per unit state: must be a list of finite"),
    (json.dumps({**GOOD, "weights": [1, 2]}), "schedule.weights = [1, 2]: must be a list of [q, r]"),
    (json.dumps({**GOOD, "source": 5}), "schedule.source = 5: must be a string"),
    ('{"speeds": [1, 2], "gains": [[1' + "0" * 400 + ", 0" * 9 + "], " + json.dumps([0] * 10)
     + "]}", "0... N m per unit state: must be a list of finite numbers"),
])
def test_schedule_files_of_the_wrong_structure(tmp_path, content, message):
    path = tmp_path / "k.json"
    path.write_text(content)
    with pytest.raises(ParameterError) as info:
        load_schedule(path)
    assert message in str(info.value) and "\n" not in str(info.value), str(info.value)
    assert str(info.value).startswith(f"schedule '{path}': ")


def test_a_schedule_file_as_written_loads(tmp_path):
    path = tmp_path / "k.json"
    path.write_text(json.dumps({**GOOD, "weights": [[1, 1], [1, 1]], "source": "mine"}))
    assert load_schedule(path).weights == ((1.0, 1.0), (1.0, 1.0))


def test_design_rejects_bad_weights(active):
    with pytest.raises(ParameterError, match="r = 0 > 0"):
        design_schedule(active, [(5.0, 1.0, 0.0)])
    with pytest.raises(ParameterError, match="q = nan must be >= 0"):
        design_schedule(active, [(5.0, float("nan"), 1.0)])
    with pytest.raises(ParameterError, match="schedule = 'fancy'"):
        named_schedule(active, "fancy")


@pytest.mark.slow
def test_table2_closed_loop_on_a_dense_grid(active, table2):
    """What Fig. 9's study reports, checked on a dense grid of the full 12-state model: Table 2
    stabilises every root from walking pace to 4.3 m/s and from 7.7 to 34 m/s; between 4.5 and
    7.5 m/s (interpolated gains) and between 35 and 74 m/s (the weave) it does not."""
    def worst(lo, hi):
        speeds = np.linspace(lo, hi, 800)
        a, _ = closed_loop(linearise(vehicle_model(active), speeds), table2).standard_form()
        return np.linalg.eigvals(a).real.max()

    assert worst(0.5, 4.3) < 0 and worst(7.7, 34.0) < 0
    assert worst(4.5, 7.5) > 0 and worst(35.0, 74.0) > 0


def _unstable_speeds(vehicle, schedule, speeds, acceleration):
    lin = closed_loop(linearise(vehicle_model(vehicle), speeds, acceleration), schedule)
    return speeds[np.linalg.eigvals(lin.standard_form()[0]).real.max(axis=1) >= 0.0]


@pytest.mark.parametrize("layout", ["single", "twin"])
def test_table2_holds_the_whole_range_where_capsize_is_stable(paper_like, layout):
    """With the aligning moment removed our capsize is stable 0.5-80 m/s as the paper's is, and
    Table 2 then stabilises every root of the full model at constant speed on a dense grid, and
    under 4 m/s^2 braking from 2.5 m/s up (paper sec. 5; studies fig09, fig10)."""
    vehicle = active_vehicle(with_gyroscope(paper_like, layout=layout))
    schedule = table2_schedule(vehicle)
    assert _unstable_speeds(vehicle, schedule, np.linspace(0.5, 80.0, 800), 0.0).size == 0
    assert _unstable_speeds(vehicle, schedule, np.linspace(2.5, 80.0, 800), -4.0).size == 0


@pytest.mark.parametrize("layout", ["single", "twin"])
def test_braking_schedule_fails_only_next_to_torque_free_turns(reference, layout):
    """On the reference no feedback can stabilise at a torque-free steady turn (tested in
    tests/analysis/test_steady_turn.py); our acceleration-scheduled gains are stable at every
    other speed of a dense grid but in windows of at most 6 m/s beside those speeds."""
    vehicle = with_gyroscope(reference, layout=layout)
    active = active_vehicle(vehicle)
    schedule = named_schedule(active, "braking")
    speeds = np.linspace(0.5, 80.0, 800)
    for acceleration in (0.0, -4.0):
        bad = _unstable_speeds(active, schedule, speeds, acceleration)
        turns = np.array(steady_turn_speeds(vehicle, speeds, acceleration))
        assert bad.size and turns.size
        assert np.abs(bad[:, None] - turns[None, :]).min(axis=1).max() < 6.0
