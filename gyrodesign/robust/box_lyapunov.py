"""Lyapunov certificates over speed x acceleration x a box of uncertain parameters (issue 20,
item 2).

On a cell of ``box.py`` the closed loop is the descriptor system E(rho) z' = A(u, a_x, rho) z
with rho constant in time.  V = z^T E^T P E z with P(u, [a_x,] rho) > 0 and E nonsingular
is a Lyapunov function when

    A^T P E + E^T P A + E^T (a_x dP/du + a_x' dP/da + 2 alpha P) E <= -eps I

on the whole cell (V' = z^T (...) z since E' = 0: rho does not move).  E is nonsingular on
the cell where det E > 0, which is proved by its Bernstein coefficients
(``box.nonsingular``).  With no uncertain parameter E = I and this is the inequality of
``lyapunov.py``.

P on a cell is given by its values at the cell's corners: affine in u (between the speed
nodes, continuous along speed: u moves), bilinear in (u, a_x) with a jerk bound (continuous
along a_x too), and in each rho either constant over the sub-box ("common": one Lyapunov
function for every vehicle of it) or multilinear between its vertices ("multilinear": the
parameter-dependent Lyapunov function of Gahinet, Apkarian and Chilali, IEEE TAC 41(3),
1996, with no rate term since rho is constant).  P need not be continuous across sub-boxes
of rho (no trajectory crosses from one vehicle to another), nor along u in the frozen-speed
form (u' = 0).

The dual form (``p_over_box = "dual"``) is the Lyapunov function the synthesis over the box
builds (``box_synthesis.py``): V = x^T Q(u)^-1 x with one Q for every vehicle of each
sub-box, affine in u, for which (the congruence of V' < 0 with E, linear in Q since E is known)

    A Q E^T + E Q A^T + E (2 alpha Q - a_x dQ/du) E^T <= -eps I.

One P of V = z^T E^T P E z for the whole box is a different class (E^-T Q^-1 E^-1 is rational
in rho), so neither form contains the other: on the calibrated reading the synthesised gains
are proved by the dual form and by neither P.  With a jerk bound Q(u, a_x) is bilinear and
the term -a_x' E dQ/da_x E^T is imposed at a_x' = -jerk and +jerk.

The left side is a polynomial on the cell; its Bernstein coefficients (``bernstein.tensor_*``)
all <= -margin I prove it on the cell.  ``verify_box`` re-checks every inequality with numpy,
the continuity of P where the form needs it, det E > 0, and samples the inequality itself.
"""

from __future__ import annotations

import time
import warnings
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, replace

import numpy as np

from ..errors import ParameterError
from ..processes import free_threads
from . import bernstein
from .box import BoxCell, nonsingular
from .lyapunov import ROUND_OFF, Check, Verdict, solver_defaults, verdict_of
from .unknowns import Unknowns

__all__ = ["BOX_FORMS", "P_OVER_BOX", "BoxCertificate", "box_blocks", "certify_box", "verify_box"]

BOX_FORMS = ("frozen-speed", "parameter-dependent", "jerk-bounded")
P_OVER_BOX = ("common", "multilinear", "dual")
# solvers whose Python binding releases the GIL while it solves, so that the LMI problems of
# a certificate run side by side on threads (two Clarabel solves of the bench's box, 28 s
# each alone: 39 s together on 2 cores; two SCS solves took twice one)
SIDE_BY_SIDE = ("CLARABEL",)
_CONTINUITY = 1e-9       # relative: P at a shared node, seen from the two cells


def _t(M):
    return np.swapaxes(M, -1, -2)


@dataclass(frozen=True)
class BoxCertificate:
    """A certificate attempt over cells of speed x acceleration x parameter box: P at every
    cell's corners (cells, 2, 1|2, (1|2,)*k, n, n) in the cell's coordinates."""

    form: str
    p_over_box: str
    decay: float
    margin: float
    cells: tuple[BoxCell, ...]
    jerk: float | None = None
    P: np.ndarray | None = None
    status: str = "not solved"
    solver: str = ""
    solve_time_s: float = 0.0     # wall clock: the LMI problems built and solved
    variables: int = 0
    blocks: int = 0
    check: Check = Check()
    failing: tuple[int, ...] = ()      # cells of the groups (LMI problems) not solved

    @property
    def proved(self) -> bool:
        return self.P is not None and self.check.ok

    @property
    def verdict(self) -> Verdict:
        return verdict_of(self.proved, self.status)


def _corner_shape(cell: BoxCell, form: str, p_over_box: str) -> tuple[int, ...]:
    k = len(cell.box)
    return (2, 2 if form == "jerk-bounded" else 1) + ((2,) * k if p_over_box == "multilinear"
                                                        else (1,) * k)


def _ratio(cell_scale, node_scale, p_over_box: str) -> np.ndarray:
    """S with (the variable in the cell's coordinates) = S X S from a node's: D_cell / D_node
    for P (V = z^T E^T P E z, z = D^-1 x), its inverse for the dual form's Q (x^T Q^-1 x)."""
    ratio = cell_scale / node_scale
    return 1 / ratio if p_over_box == "dual" else ratio


def dual_polynomial(cell: BoxCell, Q: np.ndarray, decay: float, rate: bool,
                    feedback=None) -> np.ndarray:
    """The dual form's left side on ``cell`` (module text) as Bernstein coefficients over the
    cell's coordinates, Q by its corner values (``_corner_shape`` + (b, n, n)); ``rate``:
    the -a_x E dQ/du E^T term; ``feedback`` = (b, Y): minus b Y E^T + E Y^T b^T, the
    synthesis's (b as E's coefficients with one column, Y as Q's with one row)."""
    dims = 2 + len(cell.box)
    E, Et = cell.E, _t(cell.E)
    AQE = bernstein.tensor_product(bernstein.tensor_product(cell.A, Q, dims), Et, dims)
    terms = [AQE, _t(AQE)]
    if feedback is not None:
        bYE = bernstein.tensor_product(bernstein.tensor_product(*feedback, dims), Et, dims)
        terms += [-bYE, -_t(bYE)]
    inner = [2 * decay * Q] if decay else []
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    if rate and not a_lo == a_hi == 0.0:
        accel = np.zeros((1, 2) + (1,) * (Q.ndim - 2))
        accel[0, 0], accel[0, 1] = a_lo, a_hi       # a_x in Bernstein form along its axis
        inner.append(-bernstein.tensor_product(
            accel, bernstein.tensor_derivative(Q, 0, u_b - u_a), dims))
    for X in inner:
        terms.append(bernstein.tensor_product(bernstein.tensor_product(E, X, dims), Et, dims))
    degrees = [max(t.shape[d] - 1 for t in terms) for d in range(dims)]
    return sum(bernstein.tensor_elevate(t, degrees, dims) for t in terms)


def box_blocks(cell: BoxCell, P: np.ndarray, decay: float, jerk: float | None,
               rate: bool, dual: bool = False) -> list:
    """Bernstein coefficients of the decrease condition on ``cell`` for P given by its corner
    values (shape ``_corner_shape`` + (b, n, n), b a batch axis), at a_x' = -jerk and +jerk
    with a jerk bound; ``rate``: the a_x dP/du term (not in the frozen-speed form); ``dual``:
    the dual form's, P being Q (its a_x' term is -a_x' E dQ/da E^T: both signs are imposed, so
    the sign does not matter)."""
    dims = 2 + len(cell.box)
    base = dual_polynomial(cell, P, decay, rate) if dual else \
        _primal_polynomial(cell, P, decay, rate)
    if jerk is None:
        return list(base.reshape((-1,) + base.shape[dims:]))
    dPa = bernstein.tensor_derivative(P, 1, cell.acceleration_range[1] - cell.acceleration_range[0])
    first, last = (cell.E, _t(cell.E)) if dual else (_t(cell.E), cell.E)
    slope = bernstein.tensor_product(bernstein.tensor_product(first, dPa, dims), last, dims)
    degrees = [max(base.shape[d], slope.shape[d]) - 1 for d in range(dims)]
    base, slope = (bernstein.tensor_elevate(t, degrees, dims) for t in (base, slope))
    flat, slope = (t.reshape((-1,) + t.shape[dims:]) for t in (base, slope))
    return [x for b, s in zip(flat, slope) for x in (b - jerk * s, b + jerk * s)]


def _primal_polynomial(cell: BoxCell, P: np.ndarray, decay: float, rate: bool) -> np.ndarray:
    """A^T P E + E^T P A + E^T (a_x dP/du + 2 alpha P) E on ``cell`` (module text) as
    Bernstein coefficients (``rate``: with the a_x dP/du term)."""
    dims = 2 + len(cell.box)
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    Et = _t(cell.E)
    main = bernstein.tensor_product(bernstein.tensor_product(Et, P, dims), cell.A, dims)
    terms = [main, _t(main)]
    inner = [2 * decay * P] if decay else []
    if rate and not (a_lo == a_hi == 0.0):
        accel = np.zeros((1, 2) + (1,) * (P.ndim - 2))
        accel[0, 0], accel[0, 1] = a_lo, a_hi        # a_x in Bernstein form along its axis
        inner.append(bernstein.tensor_product(
            accel, bernstein.tensor_derivative(P, 0, u_b - u_a), dims))
    for X in inner:
        terms.append(bernstein.tensor_product(bernstein.tensor_product(Et, X, dims), cell.E,
                                              dims))
    degrees = [max(t.shape[d] - 1 for t in terms) for d in range(dims)]
    return sum(bernstein.tensor_elevate(t, degrees, dims) for t in terms)


def _node_keys(cells, form: str, p_over_box: str):
    """Per cell, the key of the P variable at each corner (cells that share a key share P)."""
    keys = []
    for i, cell in enumerate(cells):
        shape = _corner_shape(cell, form, p_over_box)
        ends = [cell.speed_range[0], cell.speed_range[1]]
        accels = cell.acceleration_range if shape[1] == 2 else (None,)
        corner = {}
        for index in np.ndindex(shape):
            where = (cell.box, ends[index[0]], accels[index[1]], index[2:])
            # frozen speed: P per speed cell (every speed its own time-invariant system)
            corner[index] = where + ((cell.speed_range,) if form == "frozen-speed" else ())
        keys.append(corner)
    return keys


def _node_scales(cells, keys):
    """The coordinates of each variable: those of the first cell that has it."""
    scales = {}
    for cell, corner in zip(cells, keys):
        for key in corner.values():
            scales.setdefault(key, cell.scale)
    return scales


def _cell_corners(P_of, cell: BoxCell, corner: dict, scales, shape,
                  p_over_box: str) -> np.ndarray:
    """The cell's corner tensor from the variables (in its own coordinates, S P S with
    S = ``_ratio``: the same Lyapunov function of the physical state)."""
    ratio = {key: _ratio(cell.scale, scales[key], p_over_box) for key in corner.values()}
    values = {index: ratio[key][:, None] * P_of[key] * ratio[key][None, :]
              for index, key in corner.items()}
    batch = np.broadcast_shapes(*(v.shape for v in values.values()))
    out = np.zeros(shape + batch)
    for index, value in values.items():
        out[index] = value
    return out


def _groups(keys) -> list[list[int]]:
    """The cells in groups that share no P variable (each an LMI problem of its own: the
    frozen-speed cells, the sub-boxes of rho), by union-find on the corner keys."""
    parent = list(range(len(keys)))

    def root(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    owner = {}
    for i, corner in enumerate(keys):
        for key in corner.values():
            if key in owner:
                parent[root(i)] = root(owner[key])
            else:
                owner[key] = i
    groups = {}
    for i in range(len(keys)):
        groups.setdefault(root(i), []).append(i)
    return list(groups.values())


def certify_box(cells: list[BoxCell], *, form: str, p_over_box: str = "multilinear",
                decay: float = 0.0, margin: float = 1e-3, jerk: float | None = None,
                solver: str = "CLARABEL", solver_options: dict | None = None,
                progress=lambda text: None) -> BoxCertificate:
    """Solve the LMIs for P over ``cells`` as feasibility problems, one per group of cells
    that share no variable (every group, so that the failing ones are all named:
    ``BoxCertificate.failing``), and verify the answer with numpy (``verify_box``).
    ``solver_options`` go to the solver on top of ours; a ``time_limit_secs`` among them is
    one budget of wall-clock time for all the groups (a group it stops is "unknown").  The
    groups are solved side by side on ``processes.free_threads()`` threads with a solver of
    ``SIDE_BY_SIDE``, else one after another; the least stable group starts first
    (``_least_stable_first``)."""
    if form not in BOX_FORMS or p_over_box not in P_OVER_BOX:
        raise ParameterError(f"form = {form!r}, p_over_box = {p_over_box!r}: must be one of "
                             f"{', '.join(BOX_FORMS)} and of {', '.join(P_OVER_BOX)}")
    cert = BoxCertificate(form, p_over_box, decay, margin, tuple(cells), jerk, solver=solver)
    keys = _node_keys(cells, form, p_over_box)
    groups = _groups(keys)
    options = {**solver_defaults(solver), **(solver_options or {})}
    budget = options.pop("time_limit_secs", None)
    start = time.perf_counter()

    def solve(members):
        group_options = dict(options)
        if budget is not None:
            group_options["time_limit_secs"] = budget - (time.perf_counter() - start)
            if group_options["time_limit_secs"] <= 0:
                return None, "unknown (time limit)", (0, 0)
        return _solve_group([cells[i] for i in members], [keys[i] for i in members], cert,
                            group_options)

    threads = min(len(groups), free_threads() if solver.upper() in SIDE_BY_SIDE else 1)
    progress(f"{len(groups)} LMI problems, {threads} at a time")
    first = _least_stable_first(cells, groups)
    # cvxpy's notes on its canonicalisation silenced here, in the calling thread: the
    # warning filters are global, and catch_warnings in threads side by side restores them
    # out of order
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        ordered = _side_by_side(solve, [groups[g] for g in first], threads, progress)
    outcomes = [None] * len(groups)
    for g, outcome in zip(first, ordered):
        outcomes[g] = outcome
    cert = replace(cert, solve_time_s=time.perf_counter() - start)
    corners, statuses = [None] * len(cells), []
    for members, (found, status, sizes) in zip(groups, outcomes):
        cert = replace(cert, variables=cert.variables + sizes[0], blocks=cert.blocks + sizes[1])
        statuses.append(status)
        if found is None:    # the region is not proved; the other groups say where else
            cert = replace(cert, failing=cert.failing + tuple(members))
            continue
        for i, P in zip(members, found):
            corners[i] = P
    cert = replace(cert, status="; ".join(dict.fromkeys(statuses)))
    if cert.failing:
        return cert
    cert = replace(cert, P=np.array(corners))
    return replace(cert, check=verify_box(cert))


def _least_stable_first(cells, groups) -> list[int]:
    """The groups in the order to start them: the least stable first, by the largest real
    part of the closed loop at any corner of its cells (a corner's Bernstein coefficients
    are the loop there).  The least stable group is the one likely infeasible, and an
    infeasible problem takes Clarabel about 3x the iterations of a feasible one (36 against
    12-13 on the bench's box): started last, it would run on alone at the end."""
    def worst(cell):
        dims = 2 + len(cell.box)

        def at(M, pick):       # M at the corner pick (0: the low end, 1: the high end per axis)
            return M[tuple(k * (size - 1) for k, size in zip(pick, M.shape[:dims]))]
        try:
            return max(np.linalg.eigvals(np.linalg.solve(at(cell.E, pick), at(cell.A, pick)))
                       .real.max() for pick in np.ndindex((2,) * dims))
        except np.linalg.LinAlgError:      # E singular at a corner: surely not proved
            return np.inf
    return sorted(range(len(groups)), key=lambda g: -max(worst(cells[i]) for i in groups[g]))


def _side_by_side(solve, groups, threads: int, progress) -> list:
    """``solve`` of every group, in the groups' order, ``threads`` at a time.  Each answer is
    the group's alone (no group waits for or reads another), so the threads change no
    number; once one raises or the user interrupts, no further group starts."""
    if threads <= 1:
        outcomes = []
        for done, members in enumerate(groups, 1):
            outcomes.append(solve(members))
            progress(f"LMI problems solved: {done}/{len(groups)}")
        return outcomes
    pool = ThreadPoolExecutor(threads, thread_name_prefix="lmi")
    try:
        futures = [pool.submit(solve, members) for members in groups]
        for done, _ in enumerate(as_completed(futures), 1):
            progress(f"LMI problems solved: {done}/{len(groups)}")
        return [f.result() for f in futures]
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _solve_group(cells, keys, cert: BoxCertificate, options: dict):
    """(corner tensors per cell or None, status, (variables, blocks)) of one group."""
    import cvxpy as cp

    n = cells[0].A.shape[-1]
    order = list(dict.fromkeys(k for corner in keys for k in corner.values()))
    scales = _node_scales(cells, keys)
    shapes = [_corner_shape(c, cert.form, cert.p_over_box) for c in cells]
    unknowns = Unknowns([(n, n, True)] * len(order))

    index = {key: v for v, key in enumerate(order)}

    def part(cell, corner, shape):        # a cell's blocks, of its corners' P alone
        used = list(dict.fromkeys(corner.values()))

        def blocks(*Ps):
            P_of = dict(zip(used, Ps))
            return box_blocks(cell, _cell_corners(P_of, cell, corner, scales, shape,
                                                  cert.p_over_box),
                              cert.decay, cert.jerk, cert.form != "frozen-speed",
                              cert.p_over_box == "dual")
        return blocks, [index[key] for key in used]

    blocks = unknowns.affine_parts([part(*c) for c in zip(cells, keys, shapes)], stacked=True)
    eye = np.eye(n)
    problem = cp.Problem(cp.Minimize(0), [blocks << -cert.margin * eye]
                         + [p >> eye for p in unknowns.matrices])
    sizes = (unknowns.size, blocks.shape[0] + len(order))
    try:
        problem.solve(solver=cert.solver, **options)
        status = problem.status
    except cp.error.SolverError as exc:
        status = f"unknown (solver error: {str(exc).splitlines()[0]})"
    if status not in ("optimal", "optimal_inaccurate"):
        return None, status, sizes
    P_of = dict(zip(order, unknowns.values()))
    return ([_cell_corners(P_of, c, corner, scales, shape, cert.p_over_box)
             for c, corner, shape in zip(cells, keys, shapes)], status, sizes)


def verify_box(cert: BoxCertificate, samples: int = 12) -> Check:
    """Re-check ``cert`` with numpy: P >= I at every corner, P continuous where the form
    needs it, det E > 0 (E nonsingular) and every coefficient block <= -margin/2 on every
    cell, and the inequality itself at random points of each cell."""
    if cert.P is None:
        return Check()
    notes, worsts = [], []
    if cert.form not in BOX_FORMS or cert.p_over_box not in P_OVER_BOX:
        return Check(False, (), (f"form {cert.form!r} / {cert.p_over_box!r}: unknown",))
    if not (np.isfinite(cert.decay) and cert.decay >= 0 and np.isfinite(cert.margin)
            and cert.margin > 0):
        return Check(False, (), ("decay must be >= 0 and margin > 0, both finite",))
    if (cert.form == "jerk-bounded") != (cert.jerk is not None):
        return Check(False, (), ("a jerk bound belongs to the jerk-bounded form, and only to it",))
    P = np.asarray(cert.P, dtype=float)
    if P.shape[0] != len(cert.cells) or not np.all(np.isfinite(P)):
        return Check(False, (), ("P: one finite corner tensor per cell needed",))
    notes += _continuity(cert, P)
    rng = np.random.default_rng(0)
    for cell, Pc in zip(cert.cells, P):
        shape = _corner_shape(cell, cert.form, cert.p_over_box)
        if Pc.shape[:len(shape)] != shape:
            return Check(False, (), (f"P: corner tensor of shape {Pc.shape[:len(shape)]}, "
                                     f"the form needs {shape}",))
        where = (f"cell {cell.speed_range[0]:g}-{cell.speed_range[1]:g} m/s, rho in "
                 + " x ".join(f"[{lo:g}, {hi:g}]" for lo, hi in cell.box))
        Ps = 0.5 * (Pc + _t(Pc))
        if np.abs(Pc - Ps).max() > 1e-9 * max(np.abs(Pc).max(), 1.0):
            notes.append(f"{where}: P is not symmetric")
        if np.linalg.eigvalsh(Ps.reshape((-1,) + Ps.shape[-2:])).min() < 1 - 1e-6:
            notes.append(f"{where}: P >= I fails at a corner")
        if not nonsingular(cell.E, 2 + len(cell.box)):
            notes.append(f"{where}: det E > 0 not shown (E may be singular)")
        blocks = box_blocks(cell, Ps[..., None, :, :], cert.decay, cert.jerk,
                            cert.form != "frozen-speed", cert.p_over_box == "dual")
        worst = float(max(np.linalg.eigvalsh(0.5 * (b + _t(b))).max() for b in blocks))
        worsts.append(worst)
        needed = max(0.5 * cert.margin, ROUND_OFF * np.abs(Ps).max() * np.abs(cell.A).max())
        if worst > -needed:
            notes.append(f"{where}: a coefficient block has eigenvalue {worst:+.3g} > "
                         f"-{needed:.3g}")
        if _sampled_fails(cert, cell, Ps, rng, samples):
            notes.append(f"{where}: the sampled inequality fails")
    return Check(not notes, tuple(worsts), tuple(notes))


def _continuity(cert: BoxCertificate, P: np.ndarray) -> list[str]:
    """P at every shared corner the same seen from each cell (physical coordinates D^-1 P D^-1)."""
    keys = _node_keys(cert.cells, cert.form, cert.p_over_box)
    seen, notes = {}, []
    for cell, corner, Pc in zip(cert.cells, keys, P):
        for index, key in corner.items():
            outer = cell.scale[:, None] * cell.scale[None, :]
            physical = Pc[index] * outer if cert.p_over_box == "dual" else Pc[index] / outer
            if key in seen:
                other = seen[key]
                if np.abs(physical - other).max() > _CONTINUITY * np.abs(other).max():
                    notes.append(f"P is not continuous at u = {key[1]:g} m/s (it must be: "
                                 "the speed moves)")
                    return notes
            else:
                seen[key] = physical
    return notes


def _sampled_fails(cert: BoxCertificate, cell: BoxCell, Ps, rng, samples: int) -> bool:
    """The inequality at random points of the cell (independent of the Bernstein algebra)."""
    dims = 2 + len(cell.box)
    (u_a, u_b), (a_lo, a_hi) = cell.speed_range, cell.acceleration_range
    rate = cert.form != "frozen-speed"
    for x in rng.uniform(0, 1, (samples, dims)):
        E = bernstein.tensor_evaluate(cell.E, x, dims)[0]
        A = bernstein.tensor_evaluate(cell.A, x, dims)[0]
        Pm = bernstein.tensor_evaluate(Ps, x, dims)
        dPu = bernstein.tensor_evaluate(bernstein.tensor_derivative(Ps, 0, u_b - u_a), x, dims)
        a = a_lo + x[1] * (a_hi - a_lo)
        if cert.p_over_box == "dual":
            AQE = A @ Pm @ E.T
            base = AQE + AQE.T + E @ (2 * cert.decay * Pm - (a * dPu if rate else 0)) @ E.T
        else:
            inner = 2 * cert.decay * Pm + (a * dPu if rate else 0)
            base = A.T @ Pm @ E + E.T @ Pm @ A + E.T @ inner @ E
        sides = [base]
        if cert.jerk is not None:
            dPa = bernstein.tensor_evaluate(bernstein.tensor_derivative(Ps, 1, a_hi - a_lo),
                                            x, dims)
            slope = E @ dPa @ E.T if cert.p_over_box == "dual" else E.T @ dPa @ E
            sides = [base - cert.jerk * slope, base + cert.jerk * slope]
        if any(np.linalg.eigvalsh(0.5 * (L + L.T)).max() >= 0 for L in sides):
            return True
    return False
