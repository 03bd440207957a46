"""Lyapunov certificates over speed/acceleration cells, as LMIs (cvxpy, Clarabel or SCS).

The closed loop x' = A(u, a_x) x with u' = a_x is exponentially stable with rate alpha for
every trajectory of (u, a_x) in the region if there is V = x^T P(u) x with

    P(u) >= I,       A^T P(u) + P(u) A + a_x P'(u) + 2 alpha P(u) <= -eps I

for every (u, a_x) of the region (then V' <= -2 alpha V along any such trajectory).  Two
forms (Boyd, El Ghaoui, Feron, Balakrishnan, "Linear Matrix Inequalities in System and
Control Theory", SIAM 1994, ch. 5):

- quadratic stability: one constant P; then a_x P' vanishes and the rate of change of the
  parameters is arbitrary;
- a parameter-dependent P(u), continuous and affine in u on each speed segment (the
  piecewise form of Gahinet, Apkarian and Chilali, "Affine parameter-dependent Lyapunov
  functions and real parametric uncertainty", IEEE TAC 41(3), 1996, with the rate bound
  entering through a_x P'(u); Wu and Packard's gridded LPV analysis checks the same
  inequality on grid points only).

A grid would not be a proof.  Here, on each cell [u_a, u_b] x [a_lo, a_hi] the matrix A is
a polynomial (``robust/lpv.py``), so the left side is a matrix polynomial in the cell's
coordinates (t, s) and is bounded by its Bernstein coefficients (``robust/bernstein.py``):
requiring each coefficient <= -eps I proves the inequality at every point of the cell.
Every block is built symmetric (M + M^T) and the solved blocks are checked to be so.
A solver error means "unknown", never "infeasible" or "proved"; a solution is reported
valid only after ``verify`` has re-checked every inequality with numpy.

A first-order solver (SCS) ends about 1e-4 (relative) from the boundary, and this
certificate's margin is smaller than that relative to P (4e-5 of P's largest eigenvalue on
Table 2 over 20-60 m/s), so its answers failed the re-check.  It is therefore asked for a
decay rate ``BACKOFF`` above the one to prove, and its P is then scaled up until P >= I
holds (every inequality but P >= I is homogeneous in P, so scaling keeps the others, only
stricter); what counts is still the re-check at the asked decay rate.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from . import bernstein

__all__ = ["Cell", "Certificate", "certify", "lmi_blocks", "verify"]

BACKOFF = {"SCS": 0.01}   # 1/s of decay asked above the one to prove (module doc)


@dataclass(frozen=True)
class Cell:
    """A region cell and the Bernstein coefficients (d_u+1, d_a+1, n, n) of A on it."""

    speeds: tuple[float, float]
    accelerations: tuple[float, float]
    coefficients: np.ndarray
    piece: str = ""                   # which polynomial piece of the model (robust/lpv.py)


@dataclass
class Certificate:
    """What was tried, what the solver said, and what the independent check found."""

    form: str                                  # "quadratic" or "parameter-dependent"
    decay: float
    margin: float
    nodes: np.ndarray                          # speed nodes of P(u)
    cells: list[Cell]
    P: np.ndarray | None = None                # (len(nodes), n, n), or None if no solution
    status: str = "not solved"                 # solver status or the reason for "unknown"
    solver: str = ""
    solve_time_s: float = 0.0
    variables: int = 0
    blocks: int = 0
    verified: bool = False
    worst: list[float] = field(default_factory=list)     # per cell: largest coefficient eig
    notes: list[str] = field(default_factory=list)

    @property
    def proved(self) -> bool:
        return self.P is not None and self.verified


def _node_indices(cells, nodes):
    return [(int(np.searchsorted(nodes, c.speeds[0])), int(np.searchsorted(nodes, c.speeds[1])))
            for c in cells]


def lmi_blocks(cell: Cell, Pa, Pb, decay: float, quadratic: bool):
    """Bernstein coefficients of A^T P + P A + a_x P' + 2 alpha P on ``cell`` for P affine
    from Pa (at u_a) to Pb (at u_b); works on numpy arrays and on cvxpy expressions."""
    C = cell.coefficients
    du, da = C.shape[0] - 1, C.shape[1] - 1
    DU, DA = du + 1, max(da, 1)
    w = bernstein.product_weights(du, 1)
    Rs = bernstein.elevate(da, DA)
    Rt1, Rs1 = bernstein.elevate(1, DU), bernstein.elevate(1, DA)
    P = (Pa, Pb)
    (u_a, u_b), (a_lo, a_hi) = cell.speeds, cell.accelerations
    dP = 0 if quadratic else (Pb - Pa) / (u_b - u_a)
    blocks = []
    for m in range(DU + 1):
        for n in range(DA + 1):
            terms = []
            for k in range(du + 1):
                i = m - k
                if not 0 <= i <= 1:
                    continue
                for l in range(da + 1):
                    if Rs[n, l] != 0:
                        M = P[i] @ C[k, l]
                        terms.append((w[k, i] * Rs[n, l]) * (M + M.T))
            # a_x P': degree (0, 1) in (t, s), elevated (constant in t).
            a_n = sum(Rs1[n, j] * (a_lo, a_hi)[j] for j in range(2))
            if not quadratic:
                terms.append(a_n * dP)
            if decay:
                terms.append(sum(Rt1[m, i] * 2 * decay * P[i] for i in range(2)))
            blocks.append(sum(terms[1:], terms[0]))
    return blocks


def certify(cells: list[Cell], *, quadratic: bool = False, decay: float = 0.0,
            margin: float = 1e-3, solver: str = "CLARABEL",
            solver_options: dict | None = None) -> Certificate:
    """Solve the LMIs for a Lyapunov function over ``cells`` and verify the answer."""
    import cvxpy as cp

    nodes = np.unique(np.concatenate([c.speeds for c in cells]))
    n = cells[0].coefficients.shape[-1]
    cert = Certificate("quadratic" if quadratic else "parameter-dependent", decay, margin,
                       nodes, list(cells), solver=solver)
    count = 1 if quadratic else nodes.size
    P = [cp.Variable((n, n), symmetric=True) for _ in range(count)]
    bound = cp.Variable()
    eye = np.eye(n)
    constraints = [p >> eye for p in P] + [p << bound * eye for p in P]
    asked = decay + BACKOFF.get(solver.upper(), 0.0)
    for cell, (ia, ib) in zip(cells, _node_indices(cells, nodes)):
        Pa, Pb = (P[0], P[0]) if quadratic else (P[ia], P[ib])
        constraints += [b << -margin * eye for b in lmi_blocks(cell, Pa, Pb, asked, quadratic)]
    cert.variables = count * n * (n + 1) // 2 + 1
    cert.blocks = len(constraints)
    problem = cp.Problem(cp.Minimize(bound), constraints)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():   # "may be inaccurate": the status says so, verify decides
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **(solver_options or {}))
        cert.status = problem.status
    except cp.error.SolverError as exc:
        cert.status = f"unknown (solver error: {str(exc).splitlines()[0]})"
    cert.solve_time_s = time.perf_counter() - start
    if problem.status in ("optimal", "optimal_inaccurate"):
        values = [p.value for p in P]
        cert.P = np.array(values if not quadratic else values * nodes.size)
        if not verify(cert) and solver.upper() in BACKOFF:
            _scale_to_identity(cert)
    return cert


def _scale_to_identity(cert: Certificate) -> None:
    """P scaled by 1 / its smallest eigenvalue (when positive and below 1), re-verified."""
    P = 0.5 * (cert.P + np.transpose(cert.P, (0, 2, 1)))
    low = min(np.linalg.eigvalsh(p).min() for p in P)
    if 0 < low < 1:
        cert.P = P / low
        if verify(cert):
            cert.notes = [f"P scaled by {1 / low:.6g} to P >= I (module doc)"]


def verify(cert: Certificate, grid: int = 25) -> bool:
    """Re-check every inequality of ``cert`` with numpy: P(u) >= I (1e-6) at every node, every
    Bernstein coefficient block <= -margin/2 (the proof), and the inequality itself on a
    ``grid`` x 3 sample of each cell (a sanity check of the proof's algebra)."""
    cert.notes, cert.worst = [], []
    if cert.P is None:
        cert.verified = False
        return False
    P = np.asarray(cert.P)
    ok = True
    asym = max(np.abs(p - p.T).max() for p in P)
    if asym > 1e-9 * max(np.abs(P).max(), 1.0):
        cert.notes.append(f"P is not symmetric (by {asym:.1e})")
        ok = False
    Ps = 0.5 * (P + P.transpose(0, 2, 1))
    low = min(np.linalg.eigvalsh(p).min() for p in Ps)
    if low < 1 - 1e-6:
        cert.notes.append(f"P(u) >= I fails: smallest eigenvalue {low:.6g}")
        ok = False
    quadratic = cert.form == "quadratic"
    for cell, (ia, ib) in zip(cert.cells, _node_indices(cert.cells, cert.nodes)):
        blocks = lmi_blocks(cell, Ps[ia], Ps[ib], cert.decay, quadratic)
        worst = max(np.linalg.eigvalsh(0.5 * (b + b.T)).max() for b in blocks)
        cert.worst.append(float(worst))
        if worst > -0.5 * cert.margin:
            ok = False
            cert.notes.append(f"cell {cell.speeds[0]:g}-{cell.speeds[1]:g} m/s, a_x "
                              f"{cell.accelerations[0]:g}..{cell.accelerations[1]:g}: a "
                              f"coefficient block has eigenvalue {worst:+.3g} > "
                              f"-{0.5 * cert.margin:g}")
        # Sample the inequality itself (independent of the Bernstein algebra).
        t = np.repeat(np.linspace(0, 1, grid), 3)
        s = np.tile([0.0, 0.5, 1.0], grid)
        A = bernstein.evaluate(cell.coefficients, t, s)
        (u_a, u_b), (a_lo, a_hi) = cell.speeds, cell.accelerations
        for tk, sk, Ak in zip(t, s, A):
            Pk = (1 - tk) * Ps[ia] + tk * Ps[ib]
            dP = 0 if quadratic else (Ps[ib] - Ps[ia]) / (u_b - u_a)
            L = Ak.T @ Pk + Pk @ Ak + (a_lo + sk * (a_hi - a_lo)) * dP + 2 * cert.decay * Pk
            if np.linalg.eigvalsh(0.5 * (L + L.T)).max() >= 0:
                ok = False
                cert.notes.append(f"sampled inequality fails at u = {u_a + tk * (u_b - u_a):.4g}")
                break
    cert.verified = ok
    return ok
