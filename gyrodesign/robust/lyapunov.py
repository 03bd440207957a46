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
  inequality on grid points only);
- with a jerk bound |a_x'| <= J, P(u, a_x) continuous and bilinear on each cell: then
  V' = x^T (A^T P + P A + a_x dP/du + a_x' dP/da + 2 alpha P) x, affine in a_x', so the
  inequality at a_x' = -J and +J suffices (the same Gahinet-Apkarian-Chilali argument with
  a_x a parameter of bounded rate).  Without a jerk bound a_x may switch arbitrarily fast
  and P cannot depend on it.

A grid would not be a proof.  Here, on each cell [u_a, u_b] x [a_lo, a_hi] the matrix A is
a polynomial (``robust/lpv.py``), so the left side is a matrix polynomial in the cell's
coordinates (t, s) and is bounded by its Bernstein coefficients (``robust/bernstein.py``):
requiring each coefficient <= -eps I proves the inequality at every point of the cell.
Every block is built symmetric (M + M^T) and the solved blocks are checked to be so.
A solver error means "unknown", never "infeasible" or "proved"; a solution is reported
valid only after ``verify`` has re-checked every inequality with numpy.

Coordinates: each cell carries its diagonal balancing D (z = D^-1 x, ``Cell.scale``; the
closed loop's fast and slow states trade places over 0.5-80 m/s, so no one D suits every
speed).  A node's P is stored in the coordinates of the cell that starts there and enters a
neighbour balanced differently as S P S, S = D_cell / D_node (``in_cell``): the Lyapunov
function x^T D^-1 P D^-1 x is then one continuous function of the physical state.

A first-order solver (SCS) ends about 1e-4 (relative) from the boundary, and the
least-conditioned certificate (the objective below) sits on it: its margin is 4e-5 of P's
largest eigenvalue on Table 2 over 20-60 m/s, so SCS's answers to that problem failed the
re-check.  SCS is therefore given the same LMIs as a maximum-margin problem: maximise t
with every block <= -t I, I <= P <= kappa I, for kappa = 1e2, 1e3, ... in turn (a larger
spread of P is allowed only when the smaller one leaves no margin).  Every inequality but
P >= I is homogeneous in P, so the answer is then scaled by a constant until its blocks
are <= -margin I and P >= I; what counts is the re-check.  Clarabel (interior point,
accurate) solves the least-conditioned problem: minimise kappa with the blocks <= -margin I,
which also decides infeasibility exactly; the same scaling rescues its answers that end
"inaccurate" just outside P >= I (Table 2 braking at 4 m/s^2 over 0.5-80 m/s: smallest
eigenvalue 0.999991 with Clarabel on one thread).
"""

from __future__ import annotations

import enum
import time
import warnings
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from . import bernstein
from .region import Region
from .unknowns import Unknowns

__all__ = ["FORMS", "Cell", "Certificate", "Check", "Verdict", "certify", "lmi_blocks",
           "proved_statement", "verify"]

FORMS = ("quadratic", "parameter-dependent", "jerk-bounded", "frozen-speed")

# relative to |P| |A| (largest entries): forming P A and its eigenvalues costs about n eps of
# that (3e-15 for n = 12); a coefficient must be further below zero than this to count,
# whatever margin a certificate claims
ROUND_OFF = 1e-13
FIRST_ORDER = {"SCS": {"eps_abs": 1e-3, "eps_rel": 1e-3}}   # solver: its default options
SPREADS = (1e2, 1e3, 1e4, 1e5)   # kappa tried in turn by a first-order solver (module doc)
# Clarabel's factorisation on one thread: faster here even alone (the jerk-bounded study
# 17.8 s against 22.0 s on two threads, a synthesis trial 0.41 against 0.56 s), and the
# report runs two solves side by side on two cores
DEFAULTS = {**FIRST_ORDER, "CLARABEL": {"max_threads": 1}}


def solver_defaults(solver: str) -> dict:
    """Our default options of ``solver`` (the caller's own go on top)."""
    return dict(DEFAULTS.get(solver.upper(), {}))


@dataclass(frozen=True)
class Cell:
    """A region cell and the Bernstein coefficients (d_u+1, d_a+1, n, n) of A on it."""

    speed_range: tuple[float, float]          # m/s
    acceleration_range: tuple[float, float]   # m/s^2
    coefficients: np.ndarray
    piece: str = ""                   # which polynomial piece of the model (robust/lpv.py)
    scale: np.ndarray | None = None   # its coordinates z = D^-1 x, D = diag(scale); None: I


class Verdict(str, enum.Enum):
    """A certificate's outcome (``Certificate.verdict``; a schedule's, with its search for a
    counterexample: ``certificate.ScheduleCertificate.verdict``).

    Infeasible LMIs show only that no Lyapunov function of the form tried exists on those
    cells, not that the loop is unstable: that is "not proved".  "refuted" needs a
    counterexample, a history of the region along which the loop provably does not decay
    (``counterexample``)."""

    PROVED = "proved"            # P found and every inequality re-checked by numpy
    NOT_PROVED = "not proved"    # infeasible, or a P the re-check refuses; no counterexample
    REFUTED = "refuted"          # a counterexample, re-checked: no certificate can exist
    UNKNOWN = "unknown"          # the solver stopped without deciding (error, limit)


# the solver's words for "stopped without deciding"
_UNDECIDED = ("not solved", "user_limit", "solver_error")


def verdict_of(proved: bool, status: str) -> Verdict:
    """Proved (P found and re-checked), unknown (the solver stopped without deciding: an
    error, a limit) or not proved."""
    if proved:
        return Verdict.PROVED
    if status.startswith("unknown") or status in _UNDECIDED:
        return Verdict.UNKNOWN
    return Verdict.NOT_PROVED


@dataclass(frozen=True)
class Check:
    """What ``verify`` found: every inequality holds (``ok``), the largest coefficient
    eigenvalue per cell (``worst``), and why not (``notes``)."""

    ok: bool = False
    worst: tuple[float, ...] = ()
    notes: tuple[str, ...] = ()

    def noted(self, note: str) -> "Check":
        return replace(self, notes=(*self.notes, note))


UNCHECKED = Check()


@dataclass(frozen=True)
class Certificate:
    """What was tried, what the solver said, and what the independent check found."""

    form: str            # "quadratic", "parameter-dependent", "jerk-bounded" or "frozen-speed"
    decay: float
    margin: float
    nodes: np.ndarray                          # speed nodes of P(u)
    cells: tuple[Cell, ...]
    P: np.ndarray | None = None                # (len(nodes), n, n), or None if no solution
    status: str = "not solved"                 # solver status or the reason for "unknown"
    solver: str = ""
    solve_time_s: float = 0.0
    variables: int = 0
    blocks: int = 0
    check: Check = UNCHECKED                   # ``verify``'s finding on P
    jerk: float | None = None                  # J, m/s^3: P(u, a_x) (form "jerk-bounded")
    accel_nodes: np.ndarray | None = None      # acceleration nodes of P(u, a_x)
    # the problem that gave P: "feasibility", "least-conditioned" (min kappa) or
    # "maximum-margin" (first-order solvers; certify's doc)
    formulation: str = ""

    @property
    def verified(self) -> bool:
        return self.check.ok

    @property
    def worst(self) -> tuple[float, ...]:
        return self.check.worst

    @property
    def notes(self) -> tuple[str, ...]:
        return self.check.notes

    @property
    def proved(self) -> bool:
        return self.P is not None and self.check.ok

    @property
    def verdict(self) -> Verdict:
        return verdict_of(self.proved, self.status)


def proved_statement(cert: "Certificate", region: Region) -> str:
    """What a proved ``cert`` over ``region`` proves, in one sentence: written from its form,
    decay rate, jerk bound and cells, so a reader can regenerate it from checked contents."""
    rate = f"exponentially with rate {cert.decay:g} 1/s" if cert.decay else "asymptotically"
    kinds = {
        "quadratic": "one quadratic Lyapunov function (any rate of change)",
        "jerk-bounded": (f"a Lyapunov function P(u, a_x) continuous and piecewise bilinear, "
                         f"with |a_x'| <= {cert.jerk if cert.jerk is not None else 0:g} m/s^3"),
        "frozen-speed": ("a Lyapunov function P(u) affine on each speed cell, each cell in its "
                         "own balanced coordinates (u' = 0: every speed is a time-invariant "
                         "system, so P need not be continuous)"),
        "parameter-dependent": "a Lyapunov function P(u) continuous and piecewise affine in speed",
    }
    return (f"proved: the closed loop is stable {rate} for "
            f"{region.text()}, by {kinds[cert.form]}, checked by numpy on "
            f"{len(cert.cells)} cells")


def node_scales(cells, nodes) -> list:
    """The coordinates each speed node's P is stored in: those of the first cell starting
    there (of the last cell, for the region's end); None where the cells have none."""
    out = [None] * len(nodes)
    for cell in reversed(cells):
        out[int(np.searchsorted(nodes, cell.speed_range[1]))] = cell.scale
    for cell in reversed(cells):
        out[int(np.searchsorted(nodes, cell.speed_range[0]))] = cell.scale
    return out


def in_cell(P, node_scale, cell: Cell):
    """A node's P in ``cell``'s coordinates: V = x^T D_n^-1 P D_n^-1 x = z^T S P S z with
    S = D_c / D_n (diagonal), so the Lyapunov function is the same across cells balanced
    differently; numpy arrays, batched over leading axes."""
    if cell.scale is None or node_scale is None or np.array_equal(cell.scale, node_scale):
        return P
    S = np.diag(cell.scale / node_scale)
    return S @ P @ S


def _node_indices(cells, nodes):
    return [tuple(int(np.searchsorted(nodes, u)) for u in c.speed_range) for c in cells]


def _t(M):
    """The transpose of each matrix of a stack (numpy arrays batched over leading axes)."""
    return np.swapaxes(M, -1, -2)


def lmi_blocks(cell: Cell, Pa, Pb, decay: float, quadratic: bool):
    """Bernstein coefficients of A^T P + P A + a_x P' + 2 alpha P on ``cell`` for P affine
    from Pa (at u_a) to Pb (at u_b); numpy arrays, batched over leading axes (the solver
    sees the affine map this is: ``unknowns.py``)."""
    C = cell.coefficients
    du, da = C.shape[0] - 1, C.shape[1] - 1
    DU, DA = du + 1, max(da, 1)
    w = bernstein.product_weights(du, 1)
    Rs = bernstein.elevate(da, DA)
    Rt1, Rs1 = bernstein.elevate(1, DU), bernstein.elevate(1, DA)
    P = (Pa, Pb)
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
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
                        terms.append((w[k, i] * Rs[n, l]) * (M + _t(M)))
            # a_x P': degree (0, 1) in (t, s), elevated (constant in t).
            a_n = sum(Rs1[n, j] * (a_lo, a_hi)[j] for j in range(2))
            if not quadratic:
                terms.append(a_n * dP)
            if decay:
                terms.append(sum(Rt1[m, i] * 2 * decay * P[i] for i in range(2)))
            blocks.append(sum(terms[1:], terms[0]))
    return blocks


def jerk_blocks(cell: Cell, P, decay: float, jerk: float):
    """Bernstein coefficients of A^T P + P A + a_x dP/du + j dP/da + 2 alpha P on ``cell``
    for P bilinear from its corners ``P[i][k]`` (i: u_a, u_b; k: a_lo, a_hi), at j = -jerk and
    j = +jerk; numpy arrays, batched over leading axes."""
    C = cell.coefficients
    du, da = C.shape[0] - 1, C.shape[1] - 1
    DU, DS = du + 1, max(da + 1, 2)
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    wu, ws, w11 = bernstein.product_weights(du, 1), bernstein.product_weights(da, 1), \
        bernstein.product_weights(1, 1)
    Ru1, Rs = bernstein.elevate(1, DU), {q: bernstein.elevate(q, DS) for q in (0, 1, 2, da + 1)}
    # A^T P + P A: degree (du + 1, da + 1)
    AP = [[0] * (da + 2) for _ in range(du + 2)]
    for k in range(du + 1):
        for i in range(2):
            for l in range(da + 1):
                for j in range(2):
                    M = P[i][j] @ C[k, l]
                    AP[k + i][l + j] = AP[k + i][l + j] + wu[k, i] * ws[l, j] * (M + _t(M))
    # a_x dP/du: degree (0, 2); dP/da: degree (1, 0); 2 alpha P: degree (1, 1)
    dPu = [(P[1][j] - P[0][j]) / (u_b - u_a) for j in range(2)]
    rate = [sum(w11[l, j] * (a_lo, a_hi)[l] * dPu[j] for l in range(2) for j in range(2)
                if l + j == q) for q in range(3)]
    dPa = [(P[i][1] - P[i][0]) / (a_hi - a_lo) for i in range(2)]
    blocks = []
    for m in range(DU + 1):
        for n in range(DS + 1):
            terms = [Rs[da + 1][n, q] * AP[m][q] for q in range(da + 2) if Rs[da + 1][n, q]]
            terms += [Rs[2][n, q] * rate[q] for q in range(3) if Rs[2][n, q]]
            if decay:
                terms += [Ru1[m, i] * Rs[1][n, j] * 2 * decay * P[i][j]
                          for i in range(2) for j in range(2) if Ru1[m, i] * Rs[1][n, j]]
            base = sum(terms[1:], terms[0])
            slope = sum(Ru1[m, i] * dPa[i] for i in range(2))
            blocks += [base - jerk * slope, base + jerk * slope]
    return blocks


def certify(cells: list[Cell], *, quadratic: bool = False, decay: float = 0.0,
            margin: float = 1e-3, solver: str = "CLARABEL",
            solver_options: dict | None = None, jerk: float | None = None,
            polish: bool = False) -> Certificate:
    """Solve the LMIs for a Lyapunov function over ``cells`` and verify the answer (with
    ``jerk``, P(u, a_x) under |a_x'| <= jerk m/s^3).

    Clarabel solves the LMIs as a feasibility problem first (the verdict: 12-19 iterations
    where the least-conditioned problem took 29-44, ending "inaccurate"); ``polish`` then
    solves the least-conditioned one (min kappa, P <= kappa I) for a better conditioned P, as
    it does when the feasible answer fails the re-check."""
    import cvxpy as cp

    nodes = np.unique(np.concatenate([c.speed_range for c in cells]))
    n = cells[0].coefficients.shape[-1]
    form = "quadratic" if quadratic else "parameter-dependent" if jerk is None else "jerk-bounded"
    if jerk is not None and (jerk < 0 or any(c.acceleration_range[0] == c.acceleration_range[1]
                                             for c in cells)):
        raise ParameterError(f"jerk = {jerk:g} m/s^3: needs jerk >= 0 and an acceleration "
                             "interval (a_min < a_max)")
    accel_nodes = None if jerk is None else \
        np.unique(np.concatenate([c.acceleration_range for c in cells]))
    cert = Certificate(form, decay, margin, nodes, tuple(cells), solver=solver, jerk=jerk,
                       accel_nodes=accel_nodes)
    eye = np.eye(n)
    count, all_blocks = _block_function(cert, quadratic)
    unknowns = Unknowns([(n, n, True)] * count)
    P, blocks = unknowns.matrices, unknowns.affine(all_blocks, stacked=True)
    first_order = solver.upper() in FIRST_ORDER
    options = {**solver_defaults(solver), **(solver_options or {})}
    tried = []
    if first_order:        # the maximum-margin problem at each kappa of SPREADS in turn
        t, kappa = cp.Variable(), cp.Parameter(nonneg=True)
        constraints = [blocks << -t * eye] + [p << kappa * eye for p in P]
        objective, spreads = cp.Maximize(t), SPREADS
        formulation = "maximum-margin"
    else:                  # feasibility first; the least-conditioned problem if needed
        spread = cp.Variable()
        feasible = [blocks << -margin * eye] + [p >> eye for p in P]
        cert = replace(cert, variables=unknowns.size, blocks=blocks.shape[0] + len(P),
                       formulation="feasibility")
        cert = _solve(cert, cp.Problem(cp.Minimize(0), feasible), unknowns, dict(options),
                      quadratic)
        # infeasible decides (min kappa has the same feasible set); a proof ends it unless
        # the well-conditioned P is asked for
        if cert.status in ("infeasible", "infeasible_inaccurate") or (cert.proved and
                                                                       not polish):
            return cert
        proof = cert.P if cert.proved else None
        cert = replace(cert, P=None, check=replace(cert.check, ok=False))
        constraints = [blocks << -margin * eye] + [p << spread * eye for p in P]
        objective, spreads = cp.Minimize(spread), (None,)
        formulation = "least-conditioned"
    constraints += [p >> eye for p in P]
    cert = replace(cert, variables=unknowns.size + 1, blocks=blocks.shape[0] + 2 * len(P),
                   formulation=formulation)
    problem = cp.Problem(objective, constraints)
    budget = options.pop("time_limit_secs", None)     # SCS: one budget for all the kappas
    for value in spreads:
        if budget is not None:
            if cert.solve_time_s >= budget:
                break
            options["time_limit_secs"] = budget - cert.solve_time_s
        if first_order:
            kappa.value = value
            tried.append(value)
        cert = _solve(cert, problem, unknowns, options, quadratic)
        if cert.proved:
            break
    if tried:
        margin_found = "" if cert.proved or t.value is None else f", best margin {t.value:.3g}"
        cert = replace(cert, status=cert.status + f" (kappa = {tried[-1]:g}{margin_found})")
    elif not first_order and not cert.proved and proof is not None:
        # the polish failed: the proof stands
        cert = replace(cert, P=proof, formulation="feasibility")
        cert = replace(cert, check=verify(cert))
    return cert


def _block_function(cert: Certificate, quadratic: bool):
    """(the number of P's, Ps -> every Bernstein block of the decrease condition): one P
    (quadratic), one per speed node, or with a jerk bound one per (speed, acceleration) node
    (``cert.accel_nodes``)."""
    cells, nodes, decay, jerk = cert.cells, cert.nodes, cert.decay, cert.jerk
    if jerk is not None:
        width = cert.accel_nodes.size

        def all_blocks(*Ps):
            grid = [Ps[i * width:(i + 1) * width] for i in range(nodes.size)]
            return [b for cell, corners in zip(cells, _corners(grid, cells, nodes,
                                                                cert.accel_nodes))
                    for b in jerk_blocks(cell, corners, decay, jerk)]
        return nodes.size * width, all_blocks
    if quadratic and len({None if c.scale is None else c.scale.tobytes() for c in cells}) > 1:
        raise ParameterError("quadratic stability: one P needs one balancing for all cells")

    def all_blocks(*Ps):
        return [b for cell, (Pa, Pb) in zip(cells, _ends(
            list(Ps) * nodes.size if quadratic else Ps, cells, nodes))
            for b in lmi_blocks(cell, Pa, Pb, decay, quadratic)]
    return 1 if quadratic else nodes.size, all_blocks


def _solve(cert: Certificate, problem, unknowns, options: dict, quadratic: bool) -> Certificate:
    """``cert`` with ``problem`` solved: its status and time, and for a solution its P and
    the check of it (rescaled if need be: ``_rescale``)."""
    import cvxpy as cp

    start = time.perf_counter()
    try:
        with warnings.catch_warnings():   # "may be inaccurate": verify decides
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=cert.solver, **options)
        status = problem.status
    except cp.error.SolverError as exc:
        status = f"unknown (solver error: {str(exc).splitlines()[0]})"
    cert = replace(cert, status=status,
                   solve_time_s=cert.solve_time_s + time.perf_counter() - start)
    if problem.status not in ("optimal", "optimal_inaccurate"):
        return cert
    values, n, nodes = unknowns.values(), cert.cells[0].coefficients.shape[-1], cert.nodes
    P = (np.array(values).reshape(nodes.size, len(cert.accel_nodes), n, n)
         if cert.jerk is not None else np.array(values if not quadratic
                                                else values * nodes.size))
    cert = replace(cert, P=P)
    cert = replace(cert, check=verify(cert))
    return cert if cert.proved else (_rescale(cert) or cert)


def _ends(P, cells, nodes):
    """Per cell, P at its two speed ends in the cell's own coordinates (``in_cell``)."""
    scales = node_scales(cells, nodes)
    return [tuple(in_cell(P[i], scales[i], cell) for i in ends)
            for cell, ends in zip(cells, _node_indices(cells, nodes))]


def _corners(grid, cells, nodes, accel_nodes):
    """Per cell, P at its four corners, [i][k] for u_a/u_b and a_lo/a_hi, in its coordinates."""
    scales = node_scales(cells, nodes)
    out = []
    for cell in cells:
        iu = [int(np.searchsorted(nodes, u)) for u in cell.speed_range]
        ia = [int(np.searchsorted(accel_nodes, a)) for a in cell.acceleration_range]
        out.append([[in_cell(grid[i][k], scales[i], cell) for k in ia] for i in iu])
    return out


def _symmetric(P: np.ndarray) -> np.ndarray:
    return 0.5 * (P + _t(P))


def _rescale(cert: Certificate) -> Certificate | None:
    """``cert`` with P scaled by the constant that brings it to P >= I and its blocks to
    <= -margin I (every inequality but P >= I is homogeneous in P), and checked again; None
    if no scale can."""
    P = _symmetric(cert.P)
    low, worst = np.linalg.eigvalsh(P).min(), max(cert.worst, default=0.0)
    if low <= 0 or worst >= 0:
        return None
    scale = max(1 / low, cert.margin / -worst, 1.0)
    scaled = replace(cert, P=P * scale)
    return replace(scaled, check=verify(scaled).noted(
        f"P scaled by {scale:.6g} (homogeneous inequalities, module doc)"))


def verify(cert: Certificate, grid: int = 25) -> Check:
    """Re-check every inequality of ``cert`` with numpy: P(u) >= I (1e-6) at every node, every
    Bernstein coefficient block <= -margin/2 (the proof), and the inequality itself on a
    ``grid`` x 3 sample of each cell (a sanity check of the proof's algebra).  A pure
    function: the certificate is not changed (``replace(cert, check=verify(cert))``)."""
    if cert.P is None:
        return UNCHECKED
    P = np.asarray(cert.P, dtype=float)
    terms = _terms_problems(cert, P)
    if terms:
        return Check(False, (), tuple(terms))
    notes, worsts = [], []
    asym = np.abs(P - _t(P)).max()
    if asym > 1e-9 * max(np.abs(P).max(), 1.0):
        notes.append(f"P is not symmetric (by {asym:.1e})")
    Ps = _symmetric(P)
    low = np.linalg.eigvalsh(Ps).min()
    if low < 1 - 1e-6:
        notes.append(f"P(u) >= I fails: smallest eigenvalue {low:.6g}")
    quadratic = cert.form == "quadratic"
    if cert.jerk is not None:                        # P(u, a_x) at each cell's corners
        ends = _corners(Ps, cert.cells, cert.nodes, cert.accel_nodes)
    elif cert.form == "frozen-speed":                # P per cell: (cells, 2, n, n)
        ends = Ps
    else:
        ends = _ends(Ps, cert.cells, cert.nodes)
    for cell, at in zip(cert.cells, ends):
        if cert.jerk is None:
            Pa, Pb = at
            blocks = lmi_blocks(cell, Pa, Pb, cert.decay, quadratic)
            sides = _affine_sides(cell, Pa, Pb, cert.decay, quadratic)
        else:
            corners = at
            blocks = jerk_blocks(cell, corners, cert.decay, cert.jerk)
            sides = _bilinear_sides(cell, corners, cert.decay, cert.jerk)
        worst = max(np.linalg.eigvalsh(0.5 * (b + b.T)).max() for b in blocks)
        worsts.append(float(worst))
        # below round-off no eigenvalue is known to be negative, whatever margin is claimed
        needed = max(0.5 * cert.margin,
                     ROUND_OFF * np.abs(at).max() * np.abs(cell.coefficients).max())
        if worst > -needed:
            notes.append(f"cell {cell.speed_range[0]:g}-{cell.speed_range[1]:g} m/s, a_x "
                         f"{cell.acceleration_range[0]:g}..{cell.acceleration_range[1]:g}: a "
                         f"coefficient block has eigenvalue {worst:+.3g} > -{needed:.3g}")
        # Sample the inequality itself (independent of the Bernstein algebra).
        t = np.repeat(np.linspace(0, 1, grid), 3)
        s = np.tile([0.0, 0.5, 1.0], grid)
        A = bernstein.evaluate(cell.coefficients, t, s)
        u_a, u_b = cell.speed_range
        for tk, sk, Ak in zip(t, s, A):
            if any(np.linalg.eigvalsh(0.5 * (L + L.T)).max() >= 0 for L in sides(tk, sk, Ak)):
                notes.append(f"sampled inequality fails at u = {u_a + tk * (u_b - u_a):.4g}")
                break
    return Check(not notes, tuple(worsts), tuple(notes))


def _terms_problems(cert: Certificate, P: np.ndarray) -> list[str]:
    """What makes ``cert`` no proof before any inequality is looked at: an unknown form, a
    decay rate < 0 or a margin <= 0 (or either not finite: NaN compares False, which would
    switch the coefficient check off), P not finite, or the quadratic form's P not one."""
    notes = []
    if cert.form not in FORMS:
        notes.append(f"form {cert.form!r}: not one of {', '.join(FORMS)}")
    if not (np.isfinite(cert.decay) and cert.decay >= 0):
        notes.append(f"decay rate {cert.decay:g} 1/s: must be finite and >= 0")
    if not (np.isfinite(cert.margin) and cert.margin > 0):
        notes.append(f"margin {cert.margin:g}: must be finite and > 0")
    if (cert.form == "jerk-bounded") != (cert.jerk is not None) or (
            cert.jerk is not None and not (np.isfinite(cert.jerk) and cert.jerk >= 0)):
        notes.append("a finite jerk bound >= 0 belongs to the jerk-bounded form, and only to it")
    if not np.all(np.isfinite(P)):
        notes.append("P has entries that are not finite")
    elif cert.form == "quadratic" and not np.all(P == P[:1]):
        notes.append("the quadratic form has one P: the P given at the nodes differ")
    return notes


def _affine_sides(cell: Cell, Pa, Pb, decay: float, quadratic: bool):
    """(t, s, A) -> the left side A^T P + P A + a_x P' + 2 alpha P there (P affine in u)."""
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    dP = 0 if quadratic else (Pb - Pa) / (u_b - u_a)

    def sides(t, s, A):
        P = (1 - t) * Pa + t * Pb
        return [A.T @ P + P @ A + (a_lo + s * (a_hi - a_lo)) * dP + 2 * decay * P]
    return sides


def _bilinear_sides(cell: Cell, corners, decay: float, jerk: float):
    """(t, s, A) -> the left sides at a_x' = -jerk and +jerk there (P bilinear)."""
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    (P00, P01), (P10, P11) = corners

    def sides(t, s, A):
        P = (1 - t) * ((1 - s) * P00 + s * P01) + t * ((1 - s) * P10 + s * P11)
        dPu = ((1 - s) * (P10 - P00) + s * (P11 - P01)) / (u_b - u_a)
        dPa = ((1 - t) * (P01 - P00) + t * (P11 - P10)) / (a_hi - a_lo)
        base = A.T @ P + P @ A + (a_lo + s * (a_hi - a_lo)) * dPu + 2 * decay * P
        return [base - jerk * dPa, base + jerk * dPa]
    return sides
