"""Power balance: d/dt (kinetic + potential energy) = power of non-conservative forces and inputs.

This is the check that the derivation is right: the kinetic energy and the
equations of motion are computed by different routes (Kane's inertia forces
versus 1/2 m v^2 + 1/2 w.I w), so an error in any velocity, inertia, partial
velocity or Coriolis term breaks the balance.  The power includes tyre forces
and moments at their points, drag, the front normal load, dampers, the three
torques, the longitudinal force and the motors that hold each rotor's spin.

Two checks: pointwise along the trajectory (exact identity: round-off, 1e-9 of
the largest power term), and integrated, E(t) - E(0) = int P dt, to the
integrator's tolerance (CVODES, rtol = atol = 1e-10 on states in SI units:
1e-6 of the energy exchanged).

Gyroscopic forces (omega x I omega) do no work, so no energy balance can see
them; they are checked by the linear coupling structure (test_linearise.py),
the clamped gyroscope (test_gyroscope.py) and the benchmark bicycle, whose
critical speeds depend on the wheels' gyroscopic terms (test_other_vehicles.py).
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from gyrodesign.model import vehicle_model
from gyrodesign.vehicle import load_vehicle

from tests.helpers import slip_force_trail, with_gyroscope


def inputs_of_time(t):
    """All four inputs active and varying: steer, swing and lean torques, longitudinal force."""
    return ca.vertcat(8 * ca.sin(3 * t), 15 * ca.sin(5 * t + 0.3), 20 * ca.cos(2 * t),
                      400 * ca.sin(1.5 * t) - 150)


def initial_state(model, speed):
    x = model.zero_state(speed)
    for name, value in (("roll", 0.08), ("steer", -0.03), ("roll_rate", 0.2),
                        ("lateral_velocity", 0.1), ("swing", 0.2), ("swing_rate", -0.5),
                        ("lean", 0.05), ("yaw_rate", 0.1), ("rear_slip", 0.004)):
        if name in model.state_names:
            x[model.index(name)] = value
    return x


def simulate_energy(model, speed, t_final=1.0, samples=21):
    n = len(model.state_names)
    x = ca.MX.sym("x", n)
    t = ca.MX.sym("t")
    e = ca.MX.sym("e")
    w = inputs_of_time(t)
    xdot = model.derivation.state_derivative(x, w, model.p)
    out = model.derivation.outputs(x=x, w=w, p=model.p)
    dae = {"x": ca.vertcat(x, e, t), "ode": ca.vertcat(xdot, out["total_power"], 1)}
    grid = np.linspace(0, t_final, samples)
    integrator = ca.integrator("energy", "cvodes", dae, 0.0, grid,
                               {"abstol": 1e-10, "reltol": 1e-10, "max_num_steps": 100000})
    x0 = initial_state(model, speed)
    traj = np.asarray(integrator(x0=np.concatenate([x0, [0.0, 0.0]]))["xf"])
    energy_fn = ca.Function("energy", [x, t], [out["kinetic_energy"] + out["potential_energy"],
                                               out["energy_rate"], out["total_power"]])
    energies, rates, powers = [], [], []
    for k in range(samples):
        E, dE, P = energy_fn(traj[:n, k], traj[n + 1, k])
        energies.append(float(E))
        rates.append(float(dE))
        powers.append(float(P))
    return grid, traj, np.array(energies), np.array(rates), np.array(powers), traj[n, :]


VARIANTS = {
    "reference (single gyroscope, rider lean free)": lambda v: v,
    "twin gyroscopes, swing axis 40 deg, non-linear spring": lambda v: with_gyroscope(
        v, layout="twin", swing_axis_angle=np.radians(40.0), swing_spring_scale=0.05),
    "gyroscope rigidly fixed": lambda v: with_gyroscope(v, mounting="fixed"),
    "trail on the slip force only": slip_force_trail,
    "no gyroscope, rider locked": lambda v: dataclasses.replace(
        v, gyroscope=None, rider=dataclasses.replace(v.rider, lean="locked")),
}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_power_balance_along_a_trajectory(reference, variant):
    model = vehicle_model(VARIANTS[variant](reference))
    grid, traj, energy, rate, power, work = simulate_energy(model, speed=8.0)
    # The trajectory is genuinely non-linear: roll and swing move well away from zero.
    assert np.abs(traj[model.index("roll")]).max() > 0.05
    scale = np.abs(power).max()
    assert scale > 100.0  # watts: the inputs do real work
    np.testing.assert_allclose(rate, power, rtol=0, atol=1e-9 * scale)
    exchanged = np.abs(work).max()
    np.testing.assert_allclose(energy - energy[0], work, rtol=0, atol=1e-6 * exchanged)


def test_power_balance_for_the_benchmark_bicycle():
    """Separate wheel bodies, full inertia tensors (I_xz), knife edges, no rider or gyroscope."""
    model = vehicle_model(load_vehicle("benchmark_bicycle"))
    x = initial_state(model, 5.0)
    rng = np.random.default_rng(1)
    for _ in range(5):
        xs = x + rng.normal(scale=0.05, size=x.size) * (np.arange(x.size) > 2)
        w = rng.normal(scale=[5, 0, 0, 50])
        out = model.outputs(xs, w)
        # exact identity: round-off only (observed ~1e-12 W on ~300 W)
        assert out["energy_rate"] == pytest.approx(out["total_power"], abs=1e-9 * 1e3)
