"""Initial guess of an OCP: a forward simulation of the plant under a saturated LQR.

The plant is linearised exactly at its reference state (E = dr/dx', A = -dr/dx,
B = -dr/dc) and an LQR with Bryson weights (1/scale^2 on every state and control) is
designed on it, shifted by ``SHIFT`` so that the tyre slips' zero root at standstill (not
controllable) does not stop the Riccati solver.  The non-linear plant is then integrated
by CVODES from the initial state under c = sat(-K (x - x_ref)), either

- continuously (``held=False``): the controls on the mesh are the law's values there;
- sampled and held (``held=True``, and whenever the problem has known inputs): the LQR is
  designed for the plant discretised with the controls held over each interval (exact
  zero-order hold, ``scipy.linalg.expm``), and each interval is integrated with its
  control constant, so the guess meets the dynamics of a transcription with
  piecewise-constant controls (multiple shooting starts with its matching conditions
  already met, up to the integrator's error).  When the speed has a final target (a
  braking run), the LQR tracks a straight line to it (regulating the other states to the
  upright reference; tracking a straight line in roll as well spoiled the standstill
  recovery's guess: 500 iterations instead of 12); the known inputs
  (``OptimalControlProblem.known``) are applied and only the other controls fed back.

A guess that falls over is still a guess; one that the integrator cannot carry (it fails)
falls back to holding the state where the integrator stopped.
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


def initial_guess(problem, intervals: int, saturate: bool = True,
                  held: bool = False) -> OCPResult:
    """Mesh values of the LQR forward simulation (see module doc); ``saturate=False``
    lets the controls exceed their limits (the start of the infeasibility diagnosis)."""
    plant = problem.plant
    held = held or bool(problem.known)
    free = [j for j, n in enumerate(plant.control_names) if n not in problem.known]
    a, b = linear_plant(problem)
    b = b[:, free]
    h = problem.duration / intervals
    Q = np.diag(np.array([problem.scale(s) for s in plant.state_names]) ** -2.0)
    R = np.diag(np.array([problem.scale(plant.control_names[j]) for j in free]) ** -2.0)
    lower, upper = _control_bounds(problem) if saturate else (
        np.full(len(plant.control_names), -np.inf), np.full(len(plant.control_names), np.inf))
    lower, upper = lower[free], upper[free]
    design = _design_guess(problem)
    x, c = ca.SX.sym("x", len(a)), ca.SX.sym("c", len(plant.control_names))
    ode = {"x": x, "p": c, "ode": plant.derivative(x, c, design)}
    grid = np.linspace(0.0, problem.duration, intervals + 1)
    X = np.repeat(problem.initial_state()[:, None], intervals + 1, axis=1)
    C = np.zeros((len(plant.control_names), intervals))
    for name, values in problem.known_controls(intervals).items():
        C[plant.control_names.index(name)] = values
    target = np.repeat(plant.reference_state[:, None], intervals + 1, axis=1)
    if held:
        ad, bd = _zero_order_hold(a, b, h)
        decay = np.exp(-SHIFT * h)
        P = scipy.linalg.solve_discrete_are(decay * ad, decay * bd, Q * h, R * h)
        K = np.linalg.solve(R * h + bd.T @ P @ bd, bd.T @ P @ ad)
        step = ca.integrator("guess", "cvodes", ode, 0.0, h, {"abstol": 1e-8})
        if "speed" in problem.final:  # a braking run: the speed on a straight line to its end
            i = plant.index("speed")
            target[i] = np.linspace(X[i, 0], problem.final["speed"], intervals + 1)
    else:
        P = scipy.linalg.solve_continuous_are(a - SHIFT * np.eye(len(a)), b, Q, R)
        K = np.linalg.solve(R, b.T @ P)
        law = ca.fmin(ca.fmax(-ca.DM(K) @ (x - plant.reference_state), lower), upper)
        flow = ca.integrator("guess", "cvodes", dict(ode, ode=ca.substitute(ode["ode"], c, law),
                                                     p=ca.SX(0, 1)), 0.0, grid[1:],
                             {"abstol": 1e-8})

    def law_at(k):
        C[free, k] = np.clip(-K @ (X[:, k] - target[:, k]), lower, upper)
        return C[:, k]

    try:
        if held:
            for k in range(intervals):
                X[:, k + 1:] = np.asarray(step(x0=X[:, k], p=law_at(k))["xf"])
        else:
            X[:, 1:] = np.asarray(flow(x0=X[:, 0])["xf"])
    except RuntimeError:
        pass
    for k in range(intervals):
        law_at(k)
    return OCPResult(problem=problem.name,
                     transcription="LQR forward simulation" + (", controls held" if held else ""),
                     status="guess", success=False, iterations=0, build_time_s=0.0,
                     solve_time_s=0.0, objective=float("nan"), time=grid,
                     states={n: X[i] for i, n in enumerate(plant.state_names)},
                     controls={n: C[j] for j, n in enumerate(plant.control_names)},
                     design={d.name: d.guess for d in problem.design},  # the horizon's too
                     max_violation=float("nan"), violations={})


def _zero_order_hold(a, b, h):
    """(a_d, b_d) of x_{k+1} = a_d x_k + b_d c_k with c held over the interval h."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n], block[:n, n:] = a, b
    phi = scipy.linalg.expm(block * h)
    return phi[:n, :n], phi[:n, n:]


def _design_guess(problem):
    """The plant's design values at their guesses (the horizon is not the plant's)."""
    return [problem.design[k].guess for k in problem.plant_design]


def _control_bounds(problem):
    lims = [problem.limit(c) for c in problem.plant.control_names]
    lower = np.array([-np.inf if lim is None else lim.lower for lim in lims])
    upper = np.array([np.inf if lim is None else lim.upper for lim in lims])
    return lower, upper
