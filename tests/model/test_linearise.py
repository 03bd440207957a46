"""The linear model is the exact Jacobian of the non-linear one (paper eq. 18).

Reference: central finite differences of the explicit non-linear state derivative
x' = f(x, w) at the straight-running operating point.  Step h = 1e-6 (scaled per
state); truncation error O(h^2) ~ 1e-12 and round-off O(eps/h) ~ 1e-10 relative,
so agreement to 1e-6 relative leaves four orders of margin.
"""

import numpy as np
import pytest

from gyrodesign.model import linearise, vehicle_model
from gyrodesign.model.linearise import LATERAL_STATES, operating_point_function

from tests.helpers import slip_force_trail, with_gyroscope


def finite_difference_jacobian(model, x0, w0, step=1e-6):
    n = x0.size
    jac = np.zeros((n, n))
    for j in range(n):
        h = step * max(1.0, abs(x0[j]))
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        jac[:, j] = (model.state_derivative(xp, w0) - model.state_derivative(xm, w0)) / (2 * h)
    return jac


def operating_point(model, speed, acceleration):
    x0, xdot0, w0 = operating_point_function(model.derivation)(speed, acceleration, model.p)
    return (np.asarray(x).ravel() for x in (x0, xdot0, w0))


def paper_coordinates(model, jac, speed, acceleration):
    """Lateral block of a model-coordinate Jacobian in the paper's states (Y = N C s)."""
    x0, _, w0 = operating_point(model, speed, acceleration)
    normal = model.outputs(x0, w0)["normal_load"]
    names = [(p, m) for p, m in LATERAL_STATES if m in model.state_names]
    idx = [model.index(m) for _, m in names]
    scale = np.ones(len(idx))
    for k, (paper, _) in enumerate(names):
        if paper == "rear_lateral_force":
            scale[k] = normal[0] * model.vehicle.rear_tyre.cornering_stiffness
        if paper == "front_lateral_force":
            scale[k] = normal[1] * model.vehicle.front_tyre.cornering_stiffness
    block = scale[:, None] * jac[np.ix_(idx, idx)] / scale[None, :]
    # v_p = v - rho_r w_phi (the paper's v): x_p = T x, so J_p = T J T^-1.
    T = np.eye(len(idx))
    names = [p for p, _ in names]
    T[names.index("lateral_velocity"), names.index("roll_rate")] = \
        -model.vehicle.rear_tyre.crown_radius
    return T @ block @ np.linalg.inv(T)


@pytest.mark.parametrize("speed", [0.5, 15.0, 60.0])
@pytest.mark.parametrize("acceleration", [0.0, -4.0])
@pytest.mark.parametrize("trail", ["total_force", "slip_force"])
def test_linearisation_equals_finite_differences(reference_model, speed, acceleration, trail):
    model = reference_model if trail == "total_force" else \
        vehicle_model(slip_force_trail(reference_model.vehicle))
    x0, xdot0, w0 = operating_point(model, speed, acceleration)
    # The operating point really is straight running at the requested acceleration.
    f0 = model.state_derivative(x0, w0)
    assert f0[model.index("speed")] == pytest.approx(acceleration, abs=1e-9)
    lateral = [model.index(m) for _, m in LATERAL_STATES if m in model.state_names]
    assert np.abs(f0[lateral]).max() < 1e-9

    jac = finite_difference_jacobian(model, x0, w0)
    expected = paper_coordinates(model, jac, speed, acceleration)
    lin = linearise(model, [speed], acceleration)
    a_std, _ = lin.standard_form()
    err = np.abs(a_std[0] - expected).max() / np.abs(expected).max()
    assert err < 1e-6, f"relative error {err:.2e}"


def test_lateral_block_decouples_from_longitudinal_and_position(reference_model):
    """At straight running the lateral states neither drive nor feel X, Y, yaw, u (first order)."""
    model = reference_model
    x0, _, w0 = operating_point(model, 30.0, -3.0)
    jac = finite_difference_jacobian(model, x0, w0)
    lateral = [model.index(m) for _, m in LATERAL_STATES if m in model.state_names]
    others = [model.index(n) for n in ("X", "Y", "yaw", "speed")]
    scale = np.abs(jac).max()
    assert np.abs(jac[np.ix_(lateral, others)]).max() < 1e-7 * scale
    assert np.abs(jac[np.ix_([model.index("speed")], lateral)]).max() < 1e-7 * scale


def test_mass_matrix_is_symmetric_and_speed_independent(reference_model):
    lin = linearise(reference_model, [0.5, 20.0, 80.0], acceleration=-4.0)
    for E in lin.E:
        np.testing.assert_allclose(E, E.T, rtol=0, atol=1e-12)
        np.testing.assert_allclose(E, lin.E[0], rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(E).min() > 0


def test_batched_evaluation_equals_one_at_a_time(reference_model):
    speeds = np.array([0.5, 7.0, 33.0, 80.0])
    batch = linearise(reference_model, speeds, 2.0)
    for i, u in enumerate(speeds):
        single = linearise(reference_model, [u], 2.0)
        np.testing.assert_array_equal(batch.A[i], single.A[0])
        np.testing.assert_array_equal(batch.E[i], single.E[0])


def test_paper_state_order_and_reduced_model(reference_model):
    lin = linearise(reference_model, [10.0])
    assert lin.state_names == tuple(p for p, _ in LATERAL_STATES)
    reduced = lin.reduced()
    assert reduced.state_names == lin.state_names[:10]
    np.testing.assert_array_equal(reduced.A[0], lin.A[0][:10, :10])
    np.testing.assert_array_equal(reduced.B[0], lin.B[0][:10])
    # Inputs drive their own rows only: steer row 4, swing row 9, lean row 11 (paper's B).
    expected_b = np.zeros((12, 3))
    expected_b[3, 0] = expected_b[8, 1] = expected_b[10, 2] = 1.0
    np.testing.assert_array_equal(lin.B[0], expected_b)
    sys = lin.state_space(0)
    assert sys.nstates == 12 and sys.ninputs == 3


@pytest.mark.parametrize("layout", ["single", "twin"])
@pytest.mark.parametrize("alpha_deg", [0.0, 30.0, 60.0, 90.0])
def test_gyroscopic_couplings_match_paper_structure(reference, original, layout, alpha_deg):
    """a(2,9) = H sin(a), a(3,9) = -H cos(a), a(9,2) = -a(2,9), a(9,3) = -a(3,9);
    a(2,3) gains (i1+i2)/2 H; E(2,9), E(3,9) = (i1+i2)/2 I_d cos(a), sin(a)  (eqs. 15b, 16, 20).

    Sign convention: SAE axes, rotor spin along -y (as the wheels), swing axis
    (sin a, 0, cos a); with it the printed signs hold as they stand.
    """
    alpha = np.radians(alpha_deg)
    vehicle = with_gyroscope(reference, layout=layout, swing_axis_angle=alpha)
    g = vehicle.gyroscope
    H = g.angular_momentum
    mean_i = 1.0 if layout == "single" else 0.0
    speed = 25.0
    lin = linearise(vehicle_model(vehicle), [speed])
    base = linearise(vehicle_model(original), [speed])
    E, A = lin.E[0], lin.A[0]
    i = {n: k for k, n in enumerate(lin.state_names)}
    yaw, roll, swing = i["yaw_rate"], i["roll_rate"], i["swing_rate"]
    tol = 1e-9 * H
    assert A[yaw, swing] == pytest.approx(H * np.sin(alpha), abs=tol)
    assert A[roll, swing] == pytest.approx(-H * np.cos(alpha), abs=tol)
    assert A[swing, yaw] == pytest.approx(-H * np.sin(alpha), abs=tol)
    assert A[swing, roll] == pytest.approx(H * np.cos(alpha), abs=tol)
    assert A[yaw, roll] - base.A[0][yaw, roll] == pytest.approx(mean_i * H, abs=tol)
    assert E[yaw, swing] == pytest.approx(mean_i * g.diametral_inertia * np.cos(alpha), abs=1e-12)
    assert E[roll, swing] == pytest.approx(mean_i * g.diametral_inertia * np.sin(alpha), abs=1e-12)
    assert E[swing, swing] == pytest.approx(g.diametral_inertia, abs=1e-12)


def test_swing_spring_and_damper_rows(reference):
    """a(9,9) = -c_s and a(9,10) = -k_s (the paper's printed a(9,9) twice is a typo)."""
    vehicle = with_gyroscope(reference, swing_stiffness=123.0, swing_damping=4.5)
    lin = linearise(vehicle_model(vehicle), [10.0])
    i = {n: k for k, n in enumerate(lin.state_names)}
    assert lin.A[0][i["swing_rate"], i["swing_rate"]] == pytest.approx(-4.5)
    assert lin.A[0][i["swing_rate"], i["swing"]] == pytest.approx(-123.0)


def test_nonlinear_spring_linearises_to_the_linear_one(reference):
    """T_s = k_s (1 + sigma^2/sigma_0^2) sigma has the same linearisation as k_s sigma."""
    linear = linearise(vehicle_model(reference), [15.0])
    cubic = linearise(vehicle_model(with_gyroscope(reference, swing_spring_scale=0.02)), [15.0])
    np.testing.assert_allclose(cubic.A, linear.A, rtol=0, atol=1e-12)


def test_paper_zero_pattern_in_paper_coordinates(reference_model):
    """The derived model has the paper's structure (eq. 20 and the printed A): no tyre force in
    the roll row (a(3,5) = a(3,6) = 0), no roll rate in the tyre rows (a(5,3) = a(6,3) = 0),
    E(1,3) = m h with h the centre-of-mass height above the ground, and
    a(3,7) = m g h - rho_f N_f - rho_r N_r (gravity and the crown-shifted normal loads)."""
    model = reference_model
    speed = 20.0
    lin = linearise(model, [speed])
    E, A = lin.E[0], lin.A[0]
    i = {n: k for k, n in enumerate(lin.state_names)}
    scale = np.abs(A).max()
    for row, col in (("roll_rate", "rear_lateral_force"), ("roll_rate", "front_lateral_force"),
                     ("rear_lateral_force", "roll_rate"), ("front_lateral_force", "roll_rate")):
        assert abs(A[i[row], i[col]]) < 1e-12 * scale, (row, col)
    v = model.vehicle
    parts = [(v.rear_frame.mass, v.rear_frame.position[1]),
             (v.front_frame.mass, v.front_frame.position[1]),
             (v.rider.mass, v.rider.position[1]), (v.gyroscope.mass, v.gyroscope.position[1])]
    m_h = sum(m * h for m, h in parts)
    assert E[i["lateral_velocity"], i["roll_rate"]] == pytest.approx(m_h, rel=1e-12)
    x0, _, w0 = operating_point(model, speed, 0.0)
    N_r, N_f = model.outputs(x0, w0)["normal_load"]
    expected = (m_h * v.gravity - v.front_tyre.crown_radius * N_f
                - v.rear_tyre.crown_radius * N_r)
    assert A[i["roll_rate"], i["roll"]] == pytest.approx(expected, rel=1e-9)


def test_tyre_rows_have_the_relaxation_form(reference_model):
    """sigma Y' = -N C_lambda V_sy + u N C_phi gamma - u Y (a(5,1), a(5,5), a(5,7))."""
    speed = 12.0
    lin = linearise(reference_model, [speed])
    v = reference_model.vehicle
    x0, _, w0 = operating_point(reference_model, speed, 0.0)
    N_r = reference_model.outputs(x0, w0)["normal_load"][0]
    i = {n: k for k, n in enumerate(lin.state_names)}
    r = i["rear_lateral_force"]
    assert lin.E[0][r, r] == pytest.approx(v.rear_tyre.relaxation_length)
    assert lin.A[0][r, r] == pytest.approx(-speed)
    assert lin.A[0][r, i["lateral_velocity"]] == pytest.approx(-N_r * v.rear_tyre.cornering_stiffness)
    assert lin.A[0][r, i["roll"]] == pytest.approx(speed * N_r * v.rear_tyre.camber_stiffness)
