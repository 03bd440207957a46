"""Direct multiple shooting (a transcription of the OCP's dynamics).

The NLP keeps only the mesh states and the controls (constant on each interval); each
interval is integrated inside one CasADi function and its end must meet the next mesh
state.  The integrator is an implicit Runge-Kutta method of Gauss-Legendre type (``stages``
stages, order 2 ``stages``, A-stable) taking ``steps`` equal steps per interval on the
plant's implicit residual: the stage slopes K_i solve

    r(x_k + h_s sum_j a_ij K_j, K_i, c_k, d) = 0,   i = 1..stages,

by Newton's method (CasADi ``rootfinder``, started from the explicit x' at the step's
start), and its derivatives come from the implicit-function theorem, so the NLP sees the
integrator's exact sensitivities.  Gauss-Legendre rather than Radau so that this
transcription shares no discretisation with ``Collocation``: when the two agree, neither
is an artefact of its scheme.  (An explicit Runge-Kutta method needs the mass-matrix
inverse in the graph and steps below the 2.8/|lambda| of the gimbal's fast root; an
adaptive integrator (CVODES) inside the NLP took over 14 minutes for 30 intervals.)

Limits are imposed at the mesh states only (between them the trajectory is the
integrator's), so a coarse mesh can overshoot a limit between mesh points.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["MultipleShooting"]

NEWTON_TOLERANCE = 1e-8  # on the residual rows scaled to x' / state scale


@dataclass(frozen=True)
class MultipleShooting:
    """Multiple shooting on ``intervals`` intervals, ``steps`` Gauss-Legendre steps each."""

    intervals: int = 100
    steps: int = 3
    stages: int = 2
    held_guess = True  # the guess meets the matching conditions (``guess.py``)

    @property
    def name(self) -> str:
        return (f"multiple shooting, {self.intervals} intervals of {self.steps} Gauss-Legendre "
                f"steps ({self.stages} stages)")

    def impose(self, nlp):
        """Return each interval's end Phi(x_k, c_k, d) (the transcription matches it to the
        next mesh state), no states between the mesh points, and the integral of each
        state squared over the horizon (the integrator's quadrature)."""
        N = self.intervals
        flow = self.flow(nlp.problem.plant, nlp.rows)
        ends, squares = nlp.program.mapped(flow, [nlp.X[:, :N], nlp.U,
                                                  ca.repmat(nlp.plant_design, 1, N),
                                                  ca.repmat(nlp.h, 1, N)])
        return ends, ca.MX(len(nlp.sx), 0), lambda x: None, ca.sum2(squares)

    def flow(self, plant, rows) -> ca.Function:
        """Phi(x, c, d, h): the state one interval of length h later, controls held, and
        the integral of each state squared over the interval (Gauss quadrature on the
        stages, of the method's order)."""
        nx, nc, s = len(plant.state_names), len(plant.control_names), self.stages
        n_design = len(plant.design_names)
        a, b = _gauss_legendre(s)
        K, x0 = ca.SX.sym("K", nx, s), ca.SX.sym("x0", nx)
        c, d, h = ca.SX.sym("c", nc), ca.SX.sym("d", n_design), ca.SX.sym("h")
        hs = h / self.steps
        stages = [rows * plant.residual(x0 + hs * (K @ a[i]), K[:, i], c, d) for i in range(s)]
        equations = ca.Function("stage_equations", [ca.vec(K), ca.vertcat(x0, c, d, h)],
                                [ca.vertcat(*stages)])
        # a Newton that does not converge (far from the optimum, on a wild iterate) returns
        # its last iterate rather than stopping IPOPT; the optimum is re-simulated by
        # CVODES (``replay``), which is what vouches for the integration
        newton = ca.rootfinder("stages", "newton", equations,
                               {"abstol": NEWTON_TOLERANCE, "abstolStep": 1e-10, "max_iter": 50,
                                "error_on_fail": False})
        x, cm, dm = ca.MX.sym("x", nx), ca.MX.sym("c", nc), ca.MX.sym("d", n_design)
        hm = ca.MX.sym("h")
        hs = hm / self.steps
        end, squares = x, 0
        for _ in range(self.steps):
            slopes = ca.reshape(newton(ca.repmat(plant.derivative(end, cm, dm), s, 1),
                                       ca.vertcat(end, cm, dm, hm)), nx, s)
            stage_states = end + hs * (slopes @ a.T)
            squares += hs * (stage_states ** 2 @ b)
            end = end + hs * (slopes @ b)
        return ca.Function("interval_flow", [x, cm, dm, hm], [end, squares],
                           ["x", "c", "d", "h"], ["xf", "squares"])


def _gauss_legendre(stages: int):
    """Butcher tableau (a, b) of the ``stages``-stage Gauss-Legendre method."""
    tau = np.asarray(ca.collocation_points(stages, "legendre"), dtype=float)
    # a_ij = integral_0^tau_i of the j-th Lagrange polynomial on tau; b_j = up to 1
    basis = np.linalg.inv(np.vander(tau, stages, increasing=True))  # Lagrange coefficients
    powers = np.arange(1, stages + 1)

    def integral_to(t):  # [i, k] = t_i^(k+1) / (k+1)
        return t[:, None] ** powers[None, :] / powers[None, :]
    return integral_to(tau) @ basis, (integral_to(np.ones(1)) @ basis).ravel()
