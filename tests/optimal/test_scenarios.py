"""The OCP builders (``gyrodesign.optimal.scenarios``) and the problem files built on them.

What is asserted and why:
- a shipped problem file is the builder called with the file's numbers: the reference
  standstill recovery file equals ``standstill_recovery`` with its defaults (so the
  bench, which uses the builder, times the shipped problem);
- the builders state what the module says: the recovery ends at rest with the swing angle
  free, a sizing's search interval defaults to 0.1-4 times the vehicle's I_g Omega, a
  design variable turns the effort into a regulariser (x 1e-3), braking decides the
  longitudinal force within the whole mass times the deceleration;
- inconsistent keywords fail with one line naming the keyword, and the file's reader
  names the file's field instead.
"""

import dataclasses
import math
from pathlib import Path

import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.optimal import (Pulse, SwingLimits, braking_to_stop, minimum_angular_momentum,
                                standstill_recovery)
from gyrodesign.optimal.plant import total_mass
from gyrodesign.problems.ocp import load_problem
from gyrodesign.vehicle import load_vehicle

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def bike():
    return load_vehicle("reference")


def _posed(problem):
    return (repr(problem.settings), problem.limits, problem.effort, problem.initial,
            problem.final, problem.design, problem.known, problem.duration,
            repr(problem.plant.model.vehicle))


def test_the_shipped_file_is_the_builder_with_its_defaults(bike):
    from_file = load_problem(ROOT / "problems" / "standstill_recovery.toml").problem
    assert _posed(from_file) == _posed(standstill_recovery(bike))


def test_a_recovery_ends_at_rest_with_the_swing_free(bike):
    p = standstill_recovery(bike, roll=math.radians(3.0), limits=SwingLimits(swing_torque=80.0))
    assert set(p.final) == {"roll", "roll_rate", "steer", "steer_rate", "swing_rate"}
    assert p.initial == {"roll": math.radians(3.0)}
    assert p.limit("swing_torque").upper == 80.0 and p.limit("swing").upper == math.radians(60)
    # the decided torque drives the gimbal: no spring, the vehicle's own damper kept
    gyro = p.plant.model.vehicle.gyroscope
    assert gyro.swing_stiffness == 0.0 and gyro.swing_damping == bike.gyroscope.swing_damping


def test_a_sizing_searches_round_the_vehicles_rotor(bike):
    p = minimum_angular_momentum(bike)
    (H,) = p.design
    assert (H.lower, H.upper) == pytest.approx((0.1 * bike.gyroscope.angular_momentum,
                                                4.0 * bike.gyroscope.angular_momentum))
    assert p.effort == pytest.approx({"swing_torque": 1e-3, "swing_rate": 1e-3})


def test_braking_decides_the_force_within_the_deceleration(bike):
    free = dataclasses.replace(bike, rider=dataclasses.replace(bike.rider, lean="free"))
    p = braking_to_stop(free, speed=20.0, duration=4.0, max_deceleration=6.0,
                        disturbance=Pulse(50.0, 1.0, 0.3), rider_lean="free")
    force = p.limit("longitudinal_force")
    assert force.upper == 0.0
    assert force.lower == pytest.approx(-6.0 * total_mass(p.plant))
    assert p.final["speed"] == 0.0 and p.known["lean_torque"].amplitude == 50.0


@pytest.mark.parametrize("build, message", [
    (lambda b: braking_to_stop(b, speed=20.0, duration=1.0),
     "duration = 1 s: too short to stop from 20 m/s at 8 m/s^2"),
    (lambda b: braking_to_stop(b, disturbance=Pulse(50.0, 1.0, 0.3)),
     "rider_lean = 'locked': a lean-torque disturbance needs lean = 'free'"),
    (lambda b: standstill_recovery(b, rider_lean="loose"),
     "rider.lean = 'loose': must be 'locked' or 'free'"),
    (lambda b: standstill_recovery(dataclasses.replace(b, gyroscope=None)),
     "has no [gyroscope] to size or swing"),
])
def test_inconsistent_keywords_fail_naming_the_keyword(bike, build, message):
    with pytest.raises(ParameterError) as err:
        build(bike)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_reader_names_the_files_field(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('kind = "standstill_recovery"\n[rider]\nlean = "loose"\n')
    with pytest.raises(ParameterError) as err:
        load_problem(path)
    assert str(err.value).startswith(f"{path}: rider.lean = 'loose': must be")
