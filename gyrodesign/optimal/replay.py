"""Re-simulation of an optimal trajectory with the non-linear integrator (CVODES).

Two numbers, because the vehicle is open-loop unstable (at standstill the capsize grows
like e^(t sqrt(m g h / I)), a factor of about 10^5 over 3 s):

- ``interval_defect`` (and ``defects`` per state): each interval integrated from the
  OCP's own state at its start under its control, compared with the OCP's state at its
  end, the largest difference in units of each state's scale: the transcription's error,
  which refining the mesh drives down (the fast gimbal rates last: their transient after
  each step of the torque needs intervals shorter than their time constant);
- ``holds``: the slow states (roll, swing angle) within ``DEFECT_BOUND`` of their scale
  over every interval;
- ``open_loop_deviation``: the whole horizon integrated from x_0 under the controls
  alone, the largest scaled difference: how far the unstable vehicle strays from the
  plan without feedback, reported but not a measure of the transcription.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["replay", "SLOW_STATES", "DEFECT_BOUND"]

SLOW_STATES = ("roll", "swing")   # what a recovery is about; the fast rates are reported
DEFECT_BOUND = 1e-2               # of each slow state's scale, over any one interval


def replay(problem, result, rtol: float = 1e-10, atol: float = 1e-12) -> dict:
    """Interval defects and open-loop deviation of ``result`` (see module doc)."""
    plant = problem.plant
    X = result.state_matrix(plant.state_names)
    U = result.control_matrix(plant.control_names)
    design = [result.design[problem.design[k].name] for k in problem.plant_design]
    scale = np.array([problem.scale(s) for s in plant.state_names])
    h = float(result.time[1] - result.time[0])
    x, c = ca.SX.sym("x", X.shape[0]), ca.SX.sym("c", U.shape[0])
    step = ca.integrator("interval", "cvodes",
                         {"x": x, "p": c, "ode": plant.derivative(x, c, design)}, 0.0, h,
                         # a diverging open-loop replay is recorded (inf), not printed
                         {"abstol": atol, "reltol": rtol, "disable_internal_warnings": True})
    ends = np.asarray(step.map(U.shape[1])(x0=X[:, :-1], p=U)["xf"])
    defect = np.abs(ends - X[:, 1:]) / scale[:, None]
    state = X[:, 0]
    deviation = 0.0
    try:
        for k in range(U.shape[1]):
            state = np.asarray(step(x0=state, p=U[:, k])["xf"]).ravel()
            deviation = max(deviation, float((np.abs(state - X[:, k + 1]) / scale).max()))
    except RuntimeError:
        deviation = float("inf")
    worst = np.unravel_index(int(np.argmax(defect)), defect.shape)
    slow = max(float(defect[plant.index(n)].max()) for n in SLOW_STATES if n in plant.state_names)
    return dict(holds=slow <= DEFECT_BOUND, slow_state_defect=slow, bound=DEFECT_BOUND,
                interval_defect=float(defect.max()),
                defects={n: float(defect[i].max()) for i, n in enumerate(plant.state_names)},
                worst_state=plant.state_names[worst[0]], worst_time_s=float(result.time[worst[1] + 1]),
                open_loop_deviation=deviation, integrator=f"CVODES rtol {rtol:g} atol {atol:g}",
                statement="largest |x_sim - x_ocp| / scale over one interval from the OCP's "
                          f"state; holds when roll and swing stay within {DEFECT_BOUND:g}")
