"""Software in the loop (issue 24): the exported C library, compiled with the system's C
compiler and ``-std=c99 -O2 -Wall -Wextra -Werror``, called through ctypes in place of the
Python controller in the non-linear closed loop, at the controller's rate with a
zero-order hold: the swing torque must match the Python discrete controller's to 1e-9 at
every sample, and the run must end the same way.

Rates: each at or above ``slowest_rate`` of its schedule over the speeds it meets (Table 2
at 0.5-80 m/s: 222 Hz; the braking schedule, full state, down to standstill: 1103 Hz; with
the observer: 156 Hz), as ``gyrodesign export controller --slowest`` prints them."""

import dataclasses

import numpy as np
import pytest

import gyrodesign as gd
from gyrodesign.export import CompiledController, build_library, write_controller_library
from gyrodesign.export.compiled import compiler
from gyrodesign.simulation import RiderGains, tune_rider
from gyrodesign.simulation.sampled import simulate_sampled
from gyrodesign.stabilisers.active import active_vehicle, named_schedule
from gyrodesign.stabilisers.discrete import discrete_controller

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(compiler() is None, reason="no C compiler (cc, gcc or clang) "
                                 "on this machine: .ci/run installs gcc where it can")]
HANDS_OFF = RiderGains(0.0, 0.0, 0.0)


def _braking(speed: float, rest: float):
    """Braking to a stop from ``speed`` at 4 m/s^2, ``rest`` seconds at standstill."""
    m = gd.braking(speed=speed, deceleration=4.0)
    return dataclasses.replace(m, duration=0.5 + speed / 4.0 + rest)


# name: (schedule, observer, rate (Hz), manoeuvre, rider, how the run ends)
CASES = {
    "cornering-table2-full-state": ("table2", False, 400.0, lambda b: gd.cornering(15.0, 10.0, 2.0),
                                    lambda b: tune_rider(b, 15.0), "completed"),
    "braking-to-stop-full-state": ("braking", False, 1200.0, lambda b: _braking(4.0, 0.5),
                                   lambda b: HANDS_OFF, "completed"),
    # stable at every frozen speed and acceleration, the observer-based loop lets the gimbal
    # reach its stop just after the standstill in hands-off braking (at 1000 Hz too: the
    # estimate, not the rate; issue 24's closing note)
    "braking-to-stop-observer": ("braking", True, 250.0, lambda b: _braking(6.0, 1.5),
                                 lambda b: HANDS_OFF, "the swing reached its stop"),
}


@pytest.fixture(scope="module")
def bike(reference):
    return active_vehicle(reference)


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_controller_in_the_loop_matches_python(bike, case, tmp_path):
    schedule, observer, rate, manoeuvre, rider, ending = CASES[case]
    controller = discrete_controller(bike, named_schedule(bike, schedule), rate,
                                     observer=observer)
    write_controller_library(controller, tmp_path)
    build_library(tmp_path)                                   # strict flags: -Werror
    compiled = CompiledController(tmp_path)
    m, r = manoeuvre(bike), rider(bike)
    python = simulate_sampled(bike, m, r, controller)
    c = simulate_sampled(bike, m, r, controller, compiled.step, implementation="C")
    assert python.stopped_by == c.stopped_by
    assert python.stopped_by.startswith(ending)
    assert python.time.size == c.time.size
    torque_python = python.outputs["swing_torque_command"]
    np.testing.assert_allclose(c.outputs["swing_torque_command"], torque_python, rtol=0,
                               atol=1e-9 * max(1.0, np.abs(torque_python).max()))
    assert np.abs(torque_python).max() > 0.1                  # the controller acted
    assert c.settings["controller"]["implementation"] == "C"
