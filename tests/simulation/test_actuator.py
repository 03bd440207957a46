"""Actuator limits of the active loop (issue 19, item 5): the gyroscope table's
``max_swing_torque`` saturates the swing torque and ``max_swing_torque_rate`` limits its rate
(a 5 ms servo); a run says how long it spent at each; without limits nothing changes."""

import dataclasses
import math

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign.errors import ParameterError
from gyrodesign.model.parameters import flatten
from gyrodesign.simulation import Stop
from gyrodesign.simulation.rider import RiderGains
from gyrodesign.vehicle.io import dump_vehicle, parse_vehicle

HANDS_OFF = RiderGains(0.0, 0.0, float("nan"))
SAMPLES = 100


@pytest.fixture(scope="module")
def setup():
    """The reference, active, Table 2's gains, the walking-pace recovery of a 2 deg roll
    (study active_standstill_recovery) and the run without limits."""
    active = gd.with_stabiliser(gd.load_vehicle("reference"), "active")
    schedule = gd.table2_schedule(active)
    recovery = gd.standstill_recovery(speed=0.5, initial_roll_deg=2.0, duration=3.0)
    free = gd.simulate(active, recovery, HANDS_OFF, schedule, samples_per_second=SAMPLES)
    return active, schedule, recovery, free


def _limited(vehicle, torque=None, rate=None, tau=None):
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, max_swing_torque=torque, max_swing_torque_rate=rate,
        actuator_time_constant=tau))


def test_a_limit_that_is_never_reached_changes_nothing(setup):
    active, schedule, recovery, free = setup
    assert free.completed and set(free.time_at_limits().values()) == {0.0}
    above = gd.simulate(_limited(active, torque=10 * free.peak("swing_torque")), recovery,
                        HANDS_OFF, schedule, samples_per_second=SAMPLES)
    for name in free.states:
        np.testing.assert_array_equal(above.states[name], free.states[name])
    assert above.time_at_limits()["torque"] == 0.0
    # the limits are the simulation's: the model's parameters do not see them
    assert list(flatten(_limited(active, 1.0, 1.0))) == list(flatten(active))


def test_the_torque_saturates_at_its_limit_and_the_time_there_is_reported(setup):
    active, schedule, recovery, free = setup
    limit = 0.5 * free.peak("swing_torque")
    run = gd.simulate(_limited(active, torque=limit), recovery, HANDS_OFF, schedule,
                      samples_per_second=SAMPLES)
    applied, command = run.inputs["swing_torque"], run.outputs["swing_torque_command"]
    assert np.abs(applied).max() <= limit * (1 + 1e-12)
    at_limit = np.abs(command) > limit
    assert at_limit.any()
    np.testing.assert_allclose(applied[at_limit], np.sign(command[at_limit]) * limit)
    np.testing.assert_array_equal(applied[~at_limit], command[~at_limit])
    assert run.time_at_limits()["torque"] == pytest.approx(at_limit.sum() / SAMPLES)
    assert not np.array_equal(run.states["swing"], free.states["swing"])   # the limit acts


def test_the_rate_limit_bounds_how_fast_the_torque_moves(setup):
    active, schedule, recovery, free = setup
    rate = 200.0
    run = gd.simulate(_limited(active, rate=rate), recovery, HANDS_OFF, schedule,
                      samples_per_second=SAMPLES)
    moved = np.abs(np.diff(run.inputs["swing_torque"])) * SAMPLES
    assert moved.max() <= rate * (1 + 1e-3)       # bounded in the ODE; CVODES's rtol 1e-6
    assert run.time_at_limits()["rate"] > 0
    fast = gd.simulate(_limited(active, rate=1e7, tau=2e-4), recovery, HANDS_OFF, schedule,
                       samples_per_second=SAMPLES)
    # a fast servo without a rate limit to speak of is nearly none: the same roll history
    # (the torque cannot jump at t = 0 as the ideal one does, so compare the roll)
    np.testing.assert_allclose(fast.states["roll"], free.states["roll"], atol=5e-3 *
                               np.abs(free.states["roll"]).max())
    assert fast.time_at_limits()["rate"] == 0.0


def test_table2_at_walking_pace_does_not_tolerate_a_5_ms_actuator(setup):
    """A finding, kept as a test: a first-order actuator of 5 ms (no rate limit to speak of)
    sends Table 2's walking-pace recovery to the swing stop; 2 ms (the default) recovers."""
    active, schedule, recovery, _ = setup
    slow, default = (gd.simulate(_limited(active, rate=1e7, tau=tau), recovery, HANDS_OFF,
                                 schedule, samples_per_second=SAMPLES) for tau in (5e-3, None))
    assert slow.stop is Stop.SWING_STOP
    assert default.completed and abs(default.states["roll"][-1]) < abs(recovery.initial_roll)


def test_standstill_recovery_within_a_150_n_m_limit(setup):
    """The issue's acceptance: on the reference, within 150 N m, it succeeds or says the
    limit is what fails."""
    active, schedule, recovery, _ = setup
    run = gd.simulate(_limited(active, torque=150.0), recovery, HANDS_OFF, schedule,
                      samples_per_second=SAMPLES)
    if run.time_at_limits()["torque"] == 0.0:
        assert run.completed and abs(math.degrees(run.states["roll"][-1])) < 0.5
    else:
        assert not run.completed or run.peak("swing_torque") == pytest.approx(150.0)


def test_the_limits_are_vehicle_fields_with_units_and_ranges():
    text = dump_vehicle(_limited(gd.load_vehicle("reference"), 120.0, 3000.0))
    assert "max_swing_torque = 120.0" in text and "max_swing_torque_rate = 3000.0" in text
    again = parse_vehicle(text)
    assert again.gyroscope.max_swing_torque == 120.0
    bad = text.replace("max_swing_torque = 120.0", "max_swing_torque = -5.0")
    with pytest.raises(ParameterError, match=r"gyroscope.max_swing_torque = -5.*N m"):
        parse_vehicle(bad)


def test_certify_says_the_limits_are_not_part_of_its_proof():
    bike = gd.with_overrides(gd.load_vehicle("reference"),
                             {"front_tyre.aligning_coefficient": 0.0,
                              "rear_tyre.aligning_coefficient": 0.0})
    limited = _limited(gd.with_stabiliser(bike, "active"), torque=150.0)
    cert = gd.certify_schedule(limited, gd.table2_schedule(limited), gd.Region((20.0, 30.0)),
                               pieces=1)
    assert "unsaturated" in cert.summary()["assumes"]
    assert "|T_sigma| <= 150 N m" in cert.assumptions()


def _stopped(vehicle, deg, stiffness, damping):
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, end_stop=math.radians(deg), end_stop_stiffness=stiffness,
        end_stop_damping=damping))


def test_a_soft_end_stop_pushes_back_as_stated_and_can_save_a_recovery(setup):
    """From 5.5 deg the walking-pace recovery reaches the hard stop (85 deg); a rubber stop
    from 70 deg (2000 N m/rad, 50 N m s/rad) holds the swing below it and the run recovers.
    Beyond the stop the gimbal torque is the command plus exactly
    -k_e (|sigma| - sigma_e) sign(sigma) - c_e sigma'."""
    active, schedule, _, _ = setup
    recovery = gd.standstill_recovery(speed=0.5, initial_roll_deg=5.5, duration=3.0)
    hard = gd.simulate(active, recovery, HANDS_OFF, schedule, samples_per_second=SAMPLES)
    assert hard.stop is Stop.SWING_STOP
    k_e, c_e = 2000.0, 50.0
    run = gd.simulate(_stopped(active, 70.0, k_e, c_e), recovery, HANDS_OFF, schedule,
                      samples_per_second=SAMPLES)
    assert run.completed and 70.0 < math.degrees(run.peak("swing")) < 85.0
    assert run.time_at_limits()["end_stop"] > 0
    sigma, rate = run.states["swing"], run.states["swing_rate"]
    over = np.maximum(np.abs(sigma) - math.radians(70.0), 0.0)
    expected = np.where(over > 0, -(k_e * over * np.sign(sigma) + c_e * rate), 0.0)
    np.testing.assert_allclose(run.inputs["swing_torque"] - run.outputs["swing_torque_command"],
                               expected, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("deg, stiffness, damping, message", [
    (70.0, None, None, "needs end_stop_stiffness"),
    (85.0, 1000.0, 0.0, "must be below the run's hard swing stop 85 deg"),
])
def test_a_soft_end_stop_that_cannot_work_is_refused(setup, deg, stiffness, damping, message):
    active, schedule, recovery, _ = setup
    with pytest.raises(ParameterError, match=message):
        gd.simulate(_stopped(active, deg, stiffness, damping), recovery, HANDS_OFF, schedule)
