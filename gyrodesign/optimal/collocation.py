"""Direct collocation at Radau points (a transcription of the OCP's dynamics).

On each interval the state is the Lagrange polynomial through its start and ``degree``
collocation points, and the plant's implicit residual r(x, x', c, d) = 0 is imposed at
the collocation points (Radau IIA: L-stable, so the stiff tyre relaxation is no trouble,
but a lightly damped mode faster than about 2/h is damped numerically: the mesh must
resolve the gyroscope's nutation, ``transcription.fastest_rate``).  The collocation
states are NLP variables, so limits hold at every collocation point too.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Collocation"]


@dataclass(frozen=True)
class Collocation:
    """Direct collocation at ``degree`` Radau points on each of ``intervals`` intervals."""

    intervals: int = 100
    degree: int = 3
    held_guess = False  # the guess's controls follow the continuous LQR

    @property
    def name(self) -> str:
        return f"Radau collocation, degree {self.degree}, {self.intervals} intervals"

    def impose(self, nlp):
        """Add the collocation states and defect rows to ``nlp``; return each interval's
        end state (the polynomial at 1), the collocation states (limits are imposed there
        too), how to guess them from mesh values, and the integral of each state squared
        over the horizon."""
        plant, program, N, deg = nlp.problem.plant, nlp.program, self.intervals, self.degree
        nx = len(plant.state_names)
        tau = np.asarray(ca.collocation_points(deg, "radau"), dtype=float)
        C, D_end, B = ca.collocation_coeff(list(tau))
        XC = program.variable(nx, deg * N, nlp.sx[:, None])
        xk, xc = ca.SX.sym("xk", nx), ca.SX.sym("xc", nx, deg)
        ck = ca.SX.sym("c", len(plant.control_names))
        d, h = ca.SX.sym("d", len(plant.design_names)), ca.SX.sym("h")
        # the defect rows' scales an input, not numbers: then the interval function (and its
        # compiled code, ``native``) is one for every problem of the plant and transcription
        rows = ca.SX.sym("rows", nx)
        Z = ca.horzcat(xk, xc)
        slopes = Z @ C / h
        defects = ca.vertcat(*[rows * plant.residual(xc[:, j], slopes[:, j], ck, d)
                               for j in range(deg)])
        squares = h * (xc ** 2 @ B)   # the Radau quadrature of x_i^2 over the interval
        interval = ca.Function("interval", [xk, xc, ck, d, h, rows],
                               [defects, Z @ D_end, squares])
        # one column per interval: its collocation states stacked
        defects, ends, squares = program.mapped(interval, [
            nlp.X[:, :N], ca.reshape(XC, nx * deg, N), nlp.U,
            ca.repmat(nlp.plant_design, 1, N), ca.repmat(nlp.h, 1, N),
            ca.repmat(nlp.row_scale, 1, N)])
        program.subject_to(defects)

        def guess(x):  # collocation points interpolated between the mesh values
            t = (np.arange(N)[:, None] + tau[None, :]).ravel()
            program.set_initial(XC, np.stack([np.interp(t, np.arange(x.shape[1]), row)
                                           for row in x]))
        return ends, XC, guess, ca.sum2(squares)
