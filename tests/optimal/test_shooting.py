"""The multiple-shooting integrator from first principles: the Gauss-Legendre tableau, and
the interval flow on the non-linear plant converging to CVODES at the method's order.

The flow is what the shooting NLP differentiates, so an error here would be an error in
every shooting result; the replay check only sees it after a solve.
"""

import dataclasses
import math

import casadi as ca
import numpy as np
import pytest

from gyrodesign.optimal import MultipleShooting, SteerLaw, plant
from gyrodesign.optimal.shooting import _gauss_legendre
from gyrodesign.stabilisers.active import active_vehicle


def test_gauss_legendre_tableau():
    a, b = _gauss_legendre(2)
    r3 = math.sqrt(3.0)  # Hairer, Norsett & Wanner, Table 7.4 (order 4)
    assert a == pytest.approx(np.array([[0.25, 0.25 - r3 / 6], [0.25 + r3 / 6, 0.25]]), abs=1e-14)
    assert b == pytest.approx([0.5, 0.5], abs=1e-14)
    a3, b3 = _gauss_legendre(3)
    tau = np.asarray(ca.collocation_points(3, "legendre"), dtype=float)
    assert a3.sum(axis=1) == pytest.approx(tau, abs=1e-14)   # row sums are the nodes
    for k in range(6):  # order 6: b integrates t^k exactly for k < 2s
        assert b3 @ tau ** k == pytest.approx(1.0 / (k + 1), abs=1e-13)


@pytest.fixture(scope="module")
def moving(reference):
    v = active_vehicle(reference)
    v = dataclasses.replace(v, rider=dataclasses.replace(v.rider, lean="locked"),
                            gyroscope=dataclasses.replace(v.gyroscope, swing_damping=3.35))
    return plant(v, steer=SteerLaw(300.0, 30.0), speed=5.0)


def test_interval_flow_converges_to_cvodes_at_fourth_order(moving):
    p = moving
    x0 = p.reference_state.copy()
    x0[p.index("roll")], x0[p.index("swing")] = 0.05, -0.1
    torque, h = [20.0], 0.05
    x, c = ca.SX.sym("x", len(x0)), ca.SX.sym("c", 1)
    # reference: CVODES at tight tolerance, with the integral of x^2 as a quadrature
    reference = ca.integrator("ref", "cvodes", {"x": x, "p": c, "ode": p.derivative(x, c, []),
                                                 "quad": x ** 2}, 0.0, h,
                              {"abstol": 1e-13, "reltol": 1e-13})
    exact = reference(x0=x0, p=torque)
    rows = np.ones(len(x0))
    errors, quad_errors = [], []
    for steps in (4, 8, 16):  # h |lambda| of the gimbal's root: 2, 1, 0.5
        flow = MultipleShooting(1, steps, 2).flow(p, rows)
        end, squares = flow(x0, torque, ca.DM(0, 1), h)
        errors.append(np.abs(np.asarray(end - exact["xf"])).max())
        quad_errors.append(np.abs(np.asarray(squares - exact["qf"])).max())
    # halving the step divides the error by about 2^4 (order 4); 12 leaves room for the
    # asymptotic regime not being reached exactly at the largest step
    assert errors[0] / errors[1] > 12 and errors[1] / errors[2] > 12, errors
    assert quad_errors[0] / quad_errors[1] > 12 and quad_errors[1] / quad_errors[2] > 12
