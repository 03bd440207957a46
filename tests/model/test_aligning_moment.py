"""The two readings of the tyres' aligning moment (model/tyres.py): the pneumatic trail on the
whole relaxed lateral force ("total_force") or on its slip-generated part ("slip_force")."""

import dataclasses

import numpy as np

from gyrodesign.analysis import vehicle_modes
from gyrodesign.model import linearise, vehicle_model
from gyrodesign.vehicle import parse_vehicle
from gyrodesign.vehicle.io import dump_vehicle

from tests.helpers import slip_force_trail

SPEEDS = [0.5, 8.0, 30.0, 75.0]


def _no_camber_stiffness(vehicle):
    return dataclasses.replace(vehicle, **{k: dataclasses.replace(getattr(vehicle, k),
                                                                  camber_stiffness=0.0)
                                           for k in ("front_tyre", "rear_tyre")})


def test_without_camber_stiffness_the_readings_coincide(reference):
    base = _no_camber_stiffness(reference)
    total, slip = vehicle_model(base), vehicle_model(slip_force_trail(base))
    for accel in (0.0, -4.0):
        a, b = linearise(total, SPEEDS, accel), linearise(slip, SPEEDS, accel)
        np.testing.assert_array_equal(a.E, b.E)
        np.testing.assert_allclose(b.A, a.A, rtol=0, atol=1e-12 * np.abs(a.A).max())
    rng = np.random.default_rng(3)                      # and away from straight running
    for _ in range(5):
        x = rng.uniform(-0.4, 0.4, len(total.state_names))
        x[total.index("speed")] = 12.0
        w = rng.uniform(-20, 20, 4)
        np.testing.assert_allclose(slip.state_derivative(x, w), total.state_derivative(x, w),
                                   rtol=1e-12, atol=1e-12)


def test_the_readings_differ_only_in_the_camber_yaw_moment(reference):
    """A tyre moment about the ground normal acts in the yaw and steer rows only, and a
    camber is made of roll and steer: the linear models differ in those rows and columns
    alone, and there by t C_phi N (positive: the camber yaw moment the trail no longer
    cancels, so it turns into the lean)."""
    total = linearise(vehicle_model(reference), SPEEDS)
    slip = linearise(vehicle_model(slip_force_trail(reference)), SPEEDS)
    np.testing.assert_array_equal(total.E, slip.E)
    names = total.state_names
    diff = slip.A - total.A
    rows = [names.index(n) for n in ("yaw_rate", "steer_rate")]
    cols = [names.index(n) for n in ("roll", "steer")]
    outside = diff.copy()
    outside[np.ix_(range(len(SPEEDS)), rows, cols)] = 0.0
    assert np.abs(outside).max() <= 1e-12 * np.abs(total.A).max()
    assert np.all(diff[:, rows[0], cols[0]] > 0)       # yaw into the roll


def test_the_reading_round_trips_through_the_file(reference):
    slip = slip_force_trail(reference)
    text = dump_vehicle(slip)
    assert 'aligning_moment = "slip_force"' in text
    assert parse_vehicle(text) == slip
    omitted = dump_vehicle(reference).replace('aligning_moment = "total_force"\n', "")
    assert parse_vehicle(omitted).front_tyre.aligning_moment == "total_force"   # the default


def test_with_the_slip_force_trail_capsize_is_stable_as_the_paper_says(original):
    """The finding of the December analysis (paper-notes.md): with the trail on the whole
    force the camber yaw moment (C_t - t C_phi) N is negative on both tyres of Table 1 and
    our capsize is unstable up to 75 m/s; with the trail on the slip force only it is stable
    over the paper's whole range, as the paper's is (Fig. 5a)."""
    def capsize(vehicle):
        sweep = vehicle_modes(vehicle, np.linspace(0.5, 80.0, 160))
        return next(m for m in sweep.modes if m.label == "capsize")
    for tyre in (original.front_tyre, original.rear_tyre):
        assert tyre.twisting_coefficient < tyre.aligning_coefficient / \
            tyre.cornering_stiffness * tyre.camber_stiffness
    assert capsize(original).eigenvalues.real.max() > 0
    assert capsize(slip_force_trail(original)).eigenvalues.real.max() < 0
