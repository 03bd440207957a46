"""Initial guess of an OCP: a forward simulation of the plant under a saturated LQR.

The plant is linearised exactly at its reference state (E = dr/dx', A = -dr/dx,
B = -dr/dc), an LQR with Bryson weights (1/scale^2 on every state and control) is
designed on it, shifted by ``SHIFT`` so that the tyre slips' zero root at standstill (not
controllable) does not stop the Riccati solver, and the non-linear plant is integrated by
CVODES under c = sat(-K (x - x_ref)) from the initial state.  A guess that falls over is
still a guess; one that the integrator cannot carry (it fails) falls back to holding the
initial state.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.linalg

from .result import OCPResult

__all__ = ["linear_plant", "initial_guess"]

SHIFT = 0.01  # 1/s


def linear_plant(problem):
    """(a, b) of x' = a x + b c at the plant's reference state and the design guess."""
    plant = problem.plant
    E, Ax, Bc = (np.asarray(v) for v in plant.jacobians(plant.reference_state, 0, 0,
                                                          _design_guess(problem)))
    return np.linalg.solve(E, -Ax), np.linalg.solve(E, -Bc)


def initial_guess(problem, intervals: int, saturate: bool = True) -> OCPResult:
    """Mesh values of the LQR forward simulation (see module doc); ``saturate=False``
    lets the controls exceed their limits (the start of the infeasibility diagnosis)."""
    plant = problem.plant
    a, b = linear_plant(problem)
    sx = np.array([problem.scale(s) for s in plant.state_names])
    sc = np.array([problem.scale(c) for c in plant.control_names])
    P = scipy.linalg.solve_continuous_are(a - SHIFT * np.eye(len(a)), b, np.diag(sx ** -2.0),
                                          np.diag(sc ** -2.0))
    K = np.diag(sc ** 2.0) @ b.T @ P
    lower, upper = _control_bounds(problem) if saturate else (np.full(len(sc), -np.inf),
                                                              np.full(len(sc), np.inf))
    design = _design_guess(problem)
    x = ca.SX.sym("x", len(sx))
    control = ca.fmin(ca.fmax(-ca.DM(K) @ (x - plant.reference_state), lower), upper)
    grid = np.linspace(0.0, problem.duration, intervals + 1)
    x0 = problem.initial_state()
    try:
        ode = {"x": x, "ode": plant.derivative(x, control, design)}
        sim = ca.integrator("guess", "cvodes", ode, 0.0, grid[1:], {"abstol": 1e-8})
        X = np.column_stack([x0, np.asarray(sim(x0=x0)["xf"])])
    except RuntimeError:
        X = np.repeat(x0[:, None], intervals + 1, axis=1)
    C = np.clip(-K @ (X[:, :-1] - plant.reference_state[:, None]), lower[:, None],
                upper[:, None])
    return OCPResult(problem=problem.name, transcription="LQR forward simulation", status="guess",
                     success=False, iterations=0, build_time_s=0.0, solve_time_s=0.0,
                     objective=float("nan"), time=grid,
                     states={n: X[i] for i, n in enumerate(plant.state_names)},
                     controls={n: C[j] for j, n in enumerate(plant.control_names)},
                     design={d.name: d.guess for d in problem.design},
                     max_violation=float("nan"), violations={})


def _design_guess(problem):
    return [d.guess for d in problem.design]


def _control_bounds(problem):
    lims = [problem.limit(c) for c in problem.plant.control_names]
    lower = np.array([-np.inf if lim is None else lim.lower for lim in lims])
    upper = np.array([np.inf if lim is None else lim.upper for lim in lims])
    return lower, upper
