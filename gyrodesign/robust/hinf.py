"""H-infinity state feedback by LMIs: the generic layer's known-answer check.

For x' = A x + B u + B_w w, z = C x + D u, the state feedback u = K x achieves
||T_zw||_inf < gamma iff there are Q > 0 and Y (K = Y Q^-1) with (bounded real lemma after
the change of variables; Boyd et al. 1994, sec. 7.5.1)

    [[A Q + Q A^T + B Y + Y^T B^T,  B_w,       (C Q + D Y)^T],
     [B_w^T,                        -gamma I,   0           ],
     [C Q + D Y,                    0,         -gamma I     ]]  < 0.

Minimising gamma is one semidefinite programme.  ``riccati_gamma`` finds the same optimum
independently, by bisection on the existence of the stabilising solution X >= 0 of
A^T X + X A + C^T C - X (B B^T - B_w B_w^T / gamma^2) X = 0 (valid for D^T C = 0,
D^T D = I; Zhou, Doyle and Glover, "Robust and Optimal Control", 1996, ch. 16).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .lyapunov import solver_defaults

__all__ = ["hinf_state_feedback", "riccati_gamma"]


def hinf_state_feedback(A, B, Bw, C, D, backoff: float = 0.05, solver: str = "CLARABEL"
                        ) -> tuple[float, np.ndarray]:
    """(gamma*, K): the optimal H-infinity level from w to z under u = K x, and a gain that
    achieves (1 + backoff) gamma*, from a second solve at that level (gains at the exact
    optimum come from a near-singular Q)."""
    import cvxpy as cp

    n, m = B.shape
    nw, nz = Bw.shape[1], C.shape[0]

    def problem(level):
        Q = cp.Variable((n, n), symmetric=True)
        Y = cp.Variable((m, n))
        gamma = cp.Variable() if level is None else level
        AQ = A @ Q + B @ Y
        CQ = C @ Q + D @ Y
        # Symmetric by construction: AQ + AQ^T and transposed off-diagonal pairs.
        M = cp.bmat([[AQ + AQ.T, Bw, CQ.T],
                     [Bw.T, -gamma * np.eye(nw), np.zeros((nw, nz))],
                     [CQ, np.zeros((nz, nw)), -gamma * np.eye(nz)]])
        constraints = [Q >> 1e-6 * np.eye(n), M << -1e-9 * np.eye(n + nw + nz)]
        objective = cp.Minimize(gamma) if level is None else cp.Minimize(cp.norm(Y))
        cp.Problem(objective, constraints).solve(solver=solver, **solver_defaults(solver))
        return gamma, Q, Y

    gamma, _, _ = problem(None)
    best = float(gamma.value)
    _, Q, Y = problem((1 + backoff) * best)
    return best, Y.value @ np.linalg.inv(Q.value)


def _riccati_ok(A, B, Bw, C, gamma) -> bool:
    R = scipy.linalg.block_diag(np.eye(B.shape[1]), -gamma ** 2 * np.eye(Bw.shape[1]))
    try:
        X = scipy.linalg.solve_continuous_are(A, np.hstack([B, Bw]), C.T @ C, R)
    except (np.linalg.LinAlgError, ValueError):
        return False
    closed = A - (B @ B.T - Bw @ Bw.T / gamma ** 2) @ X
    return bool(np.linalg.eigvalsh(0.5 * (X + X.T)).min() >= -1e-9
                and np.linalg.eigvals(closed).real.max() < 0)


def riccati_gamma(A, B, Bw, C, lo: float = 1e-3, hi: float = 1e3, tol: float = 1e-6) -> float:
    """The optimal H-infinity level by bisection on the Riccati condition (D^T C = 0, D^T D = I)."""
    if not _riccati_ok(A, B, Bw, C, hi):
        raise ValueError(f"no stabilising Riccati solution at gamma = {hi:g}")
    while hi - lo > tol * hi:
        mid = np.sqrt(lo * hi)
        lo, hi = (lo, mid) if _riccati_ok(A, B, Bw, C, mid) else (mid, hi)
    return hi
