"""The OCP plant is the shared model: its implicit and explicit forms agree, its
linearisation is the model's with the steer law closed, and bad settings fail early."""

import dataclasses

import numpy as np
import pytest

from gyrodesign.errors import ParameterError
from gyrodesign.model import linearise
from gyrodesign.optimal import Limit, OptimalControlProblem, SteerLaw, plant
from gyrodesign.optimal.ocp import Pulse
from gyrodesign.optimal.guess import linear_plant
from gyrodesign.stabilisers.active import active_vehicle

HOLD = SteerLaw(300.0, 30.0)


@pytest.fixture(scope="module")
def vehicle(reference):
    v = active_vehicle(reference)
    return dataclasses.replace(v, rider=dataclasses.replace(v.rider, lean="locked"),
                               gyroscope=dataclasses.replace(v.gyroscope, swing_damping=3.35))


def _problem(p, design=()):
    return OptimalControlProblem("t", p, 1.0, {}, {}, (Limit("swing_torque", -100, 100, "N m",
                                                             "swing_torque"),), {}, design)


def test_explicit_derivative_solves_the_implicit_residual(vehicle):
    p = plant(vehicle, steer=HOLD, speed=3.0, design=("angular_momentum",))
    rng = np.random.default_rng(1)
    for _ in range(5):
        x = p.reference_state + rng.normal(size=len(p.state_names)) * 0.1
        c, d = rng.normal(size=1) * 20, [rng.uniform(30, 200)]
        xdot = np.asarray(p.derivative(x, c, d)).ravel()
        r = np.asarray(p.residual(x, xdot, c, d)).ravel()
        assert np.abs(r).max() < 1e-9 * max(1.0, np.abs(xdot).max())


@pytest.mark.parametrize("speed", [0.0, 5.0])
def test_linear_plant_is_the_model_linearisation_with_the_steer_held(vehicle, speed):
    p = plant(vehicle, steer=HOLD, speed=speed)
    a, _ = linear_plant(_problem(p))
    lin = linearise(p.model, [speed])
    A, B = lin.standard_form()
    K = np.zeros(len(lin.state_names))
    K[lin.state_names.index("steer")] = HOLD.stiffness
    K[lin.state_names.index("steer_rate")] = HOLD.damping
    lateral = np.linalg.eigvals(A[0] - np.outer(B[0][:, 0], K))
    # the plant adds the speed state, held by m (u_0 - u) with m the total mass: one more
    # root at -m / (m + I_r/R_r^2 + I_f/R_f^2), the wheels' spin adding to the inertia
    v = p.model.vehicle
    m = sum(b.mass for b in (v.rear_frame, v.front_frame, v.rear_wheel, v.front_wheel,
                             v.rider, v.gyroscope))
    spin = sum(w.spin_inertia / w.radius ** 2 for w in (v.rear_wheel, v.front_wheel))
    expected = np.sort_complex(np.append(lateral, -m / (m + spin)))
    ours = np.sort_complex(np.linalg.eigvals(a))
    assert np.abs(ours - expected).max() < 1e-6 * np.abs(expected).max()


def test_design_momentum_enters_through_the_sizing_law(vehicle):
    p = plant(vehicle, steer=HOLD, design=("angular_momentum",))
    H0 = vehicle.gyroscope.angular_momentum
    names = p.model.derivation.parameter_names
    pv = np.asarray(p.parameters([2 * H0])).ravel()
    spin = pv[names.index("gyroscope.spin_inertia")] * pv[names.index("gyroscope.spin_speed")]
    assert spin == pytest.approx(2 * H0, rel=1e-12)
    np.testing.assert_allclose(np.asarray(p.parameters([H0])).ravel(), p.model.p, rtol=1e-12)


def test_bad_plant_settings_fail_with_one_line(vehicle):
    with pytest.raises(ParameterError, match="controls: 'pitch_torque' is not a control"):
        plant(vehicle, controls=("pitch_torque",))
    with pytest.raises(ParameterError, match="design: 'mass' is not a design variable"):
        plant(vehicle, design=("mass",))
    with pytest.raises(ParameterError, match="the steer torque is a control"):
        plant(vehicle, controls=("swing_torque", "steer_torque"), steer=HOLD)
    p = plant(vehicle, steer=HOLD)
    with pytest.raises(ParameterError, match="known: 'lean_torque' is not a control"):
        OptimalControlProblem("t", p, 1.0, {}, {}, (), {}, known={"lean_torque": Pulse(1, 0, 1)})
    with pytest.raises(ParameterError, match="final: 'pitch' is not a state or control"):
        OptimalControlProblem("t", p, 1.0, {}, {"pitch": 0.0}, (), {})
    with pytest.raises(ParameterError, match=r"limits.swing_torque = \[5, -5\] N m"):
        OptimalControlProblem("t", p, 1.0, {}, {}, (Limit("swing_torque", 5, -5, "N m",
                                                          "swing_torque"),), {})


def test_pulse_averages_are_exact():
    from gyrodesign.optimal.ocp import Pulse

    pulse = Pulse(10.0, 0.25, 0.5)   # on over [0.25, 0.75) s
    np.testing.assert_allclose(pulse.averages([0.0, 0.5, 1.0]), [5.0, 5.0])
    np.testing.assert_allclose(pulse.averages([0.0, 0.25, 0.75, 1.0]), [0.0, 10.0, 0.0])
    edges = np.linspace(0.0, 1.0, 7)
    assert np.sum(pulse.averages(edges) * np.diff(edges)) == pytest.approx(10.0 * 0.5)
