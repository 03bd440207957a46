"""LMI synthesis of a scheduled swing-torque state feedback, with swing-angle and torque limits.

With Q(u) = P(u)^-1 and Y(u) = K(u) Q(u), both continuous and affine in speed on each cell,
the closed loop x' = (A - b K) x with u' = a_x has V = x^T Q(u)^-1 x decreasing at rate
2 alpha for every trajectory of the region if (congruence of the analysis inequality of
``lyapunov.py`` with Q; Boyd et al. 1994, sec. 7.2; Gahinet, Apkarian, Chilali 1996 for the
rate term)

    A Q + Q A^T - b Y - Y^T b^T - a_x Q'(u) + 2 alpha Q  <=  -eps I,

which is linear in (Q, Y) and is imposed on the Bernstein coefficients of every cell, as in
the analysis.  The ellipsoid E(u) = {x : x^T Q(u)^-1 x <= 1} is then invariant along any
trajectory, and on it (Schur complements; Boyd et al. 1994, sec. 7.2.3)

    swing angle  |sigma| <= sigma_max   if  c_sigma^T Q(u) c_sigma <= sigma_max^2,
    swing torque |T_sigma| <= T_max     if  [[T_max^2, Y(u)], [Y(u)^T, Q(u)]] >= 0,
    initial states x0 lie in E(u)       if  [[1, x0^T], [x0, Q(u)]] >= 0,

all affine in speed on a cell, so their values at the speed nodes suffice.  A disturbance
w entering through b_w (``Limits.disturbance``, an input of the model such as the rider's
steer torque) is bounded in its effect on the swing angle by augmenting the decrease
condition (Boyd et al. 1994, sec. 6.3.2, energy-to-peak gain)

    [[A Q + Q A^T - b Y - Y^T b^T - a_x Q' + 2 alpha Q, b_w], [b_w^T, -1]]  <=  -eps I,
    c_sigma^T Q c_sigma <= gamma^2:

then V = x^T Q^-1 x grows by at most the energy int w^2 dt, so from rest |sigma(t)| <=
gamma ||w||_2 for every disturbance and every speed history of the region (gamma in rad per
N m s^0.5 for a torque).  b_w is constant, so the augmented Bernstein coefficients are the
decrease condition's with b_w beside them.  For a passive
unit (``passive = (k_s, c_s)``) the feedback is not designed but given, T_sigma =
-k_s sigma - c_s sigma' (a swing spring and damper are that state feedback), so Y(u) =
K Q(u) is fixed by Q and the same inequalities are a feasibility problem in Q alone: an
analysis of the passive loop with the swing-angle and spring-torque limits.  The initial set
is an initial roll of +-phi_0 with every rate zero.  The design model is the reduced one
(rider lean locked, as for the LQR: the lean is not measured); the gains K(u) = Y Q^-1 at
the nodes, in the paper's coordinates, form a ``GainSchedule`` that is then certified on the
full model by ``certificate.certify_schedule`` -- the synthesis proposes, the certificate
proves.  A synthesis at an optimum is backed off: the decay rate used is the one asked, not
a maximised one, so Q is not near-singular.
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..results import Result, array, plain
from ..stabilisers.active import CONTROLLED_STATES, GainSchedule, active_vehicle
from ..vehicle.overrides import with_rider_lean
from .bernstein import elevate
from .lpv import closed_loop_cells, closed_loop_matrix, lpv_form
from .lyapunov import Cell, lmi_blocks, solver_defaults
from .region import Region
from .unknowns import Unknowns

__all__ = ["Limits", "Synthesis", "synthesise"]

# the limits a diagnosis relaxes, each with the unit it is shown in and the factor to it
RELAXABLE = {"swing_angle": ("deg", 180.0 / np.pi), "swing_torque": ("N m", 1.0),
             "disturbance_to_swing": ("rad/(N m s^0.5)", 1.0)}
_SOLVED = ("optimal", "optimal_inaccurate")


@dataclass(frozen=True)
class Limits:
    """What the synthesised loop must respect for every initial roll up to ``initial_roll``."""

    swing_angle: float | None = None        # sigma_max, rad
    swing_torque: float | None = None       # T_max, N m
    initial_roll: float = 0.0               # phi_0, rad
    disturbance: str | None = None          # an input of the model, e.g. "steer_torque"
    disturbance_to_swing: float | None = None   # gamma: |sigma| <= gamma ||w||_2, rad/(N m s^0.5)

    def __post_init__(self):
        for name, value, unit in (("swing_angle", self.swing_angle, "rad"),
                                  ("swing_torque", self.swing_torque, "N m")):
            if value is not None and not value > 0:
                raise ParameterError(f"limits.{name} = {value!r} {unit}: must be > 0")
        if not 0 <= self.initial_roll < 1.5:
            raise ParameterError(f"limits.initial_roll = {self.initial_roll!r} rad: must be "
                                 "from 0 to 1.5 rad")
        if (self.swing_angle or self.swing_torque) and self.initial_roll == 0:
            raise ParameterError("limits: a swing-angle or torque limit needs initial_roll > 0 "
                                 "(the initial set it holds for)")
        if (self.disturbance is None) != (self.disturbance_to_swing is None):
            raise ParameterError("limits: disturbance and disturbance_to_swing go together "
                                 "(the input and the bound on its gain to the swing angle)")
        if self.disturbance_to_swing is not None and not self.disturbance_to_swing > 0:
            raise ParameterError(f"limits.disturbance_to_swing = {self.disturbance_to_swing!r} "
                                 "rad/(N m s^0.5): must be > 0")


@dataclass(frozen=True)
class Synthesis(Result):
    """The result: the schedule (or None), the solver's word, the problem size (``ok``:
    feasible; ``save``/``load``: ``results.Result``)."""

    schedule: GainSchedule | None
    status: str
    solve_time_s: float
    variables: int
    blocks: int
    nodes: np.ndarray
    decay: float
    limits: Limits
    verified: bool = False
    notes: tuple[str, ...] = ()
    reached: dict = dataclasses.field(default_factory=dict)   # ``_reached``, the gains' values
    relaxations: tuple[dict, ...] = ()   # the diagnosis's re-solves (``_diagnosis``)
    witnesses: tuple = ()   # for each, the verified Synthesis its "feasible" rests on, or None
    diagnosis_time_s: float = 0.0

    @property
    def feasible(self) -> bool:
        """Gains found and every synthesis inequality re-checked with numpy."""
        return self.schedule is not None and self.verified

    @property
    def ok(self) -> bool:
        return self.feasible

    def to_dict(self) -> dict:
        return {"schedule": None if self.schedule is None else self.schedule.to_dict(),
                "status": self.status, "verdict": self.verdict,
                "solve_time_s": self.solve_time_s, "variables": self.variables,
                "lmi_blocks": self.blocks, "nodes_m_s": plain(self.nodes),
                "decay_rate_1_s": self.decay, "limits": plain(self.limits),
                "verified": self.verified, "notes": list(self.notes),
                "reached": plain(self.reached), "relaxations": plain(self.relaxations),
                "witnesses": [None if w is None else w.to_dict() for w in self.witnesses],
                "diagnosis_time_s": self.diagnosis_time_s}

    @classmethod
    def from_dict(cls, data: dict) -> "Synthesis":
        k = data["schedule"]
        schedule = None if k is None else GainSchedule(
            tuple(k["speeds"]), np.asarray(k["gains"], dtype=float),
            tuple(map(tuple, k["weights"])), k["source"], tuple(k["accelerations"]))
        return cls(schedule, data["status"], data["solve_time_s"], data["variables"],
                   data["lmi_blocks"], array(data["nodes_m_s"]), data["decay_rate_1_s"],
                   Limits(**data["limits"]), data["verified"], tuple(data["notes"]),
                   data["reached"], tuple(data["relaxations"]),
                   tuple(None if w is None else cls.from_dict(w) for w in data["witnesses"]),
                   data["diagnosis_time_s"])

    @property
    def binding(self) -> list[dict]:
        """The relaxed re-solves that name a binding limit: verified gains exist without it,
        and the least value they can reach with the other limits kept exceeds the one asked."""
        return [r for r in self.relaxations if r["feasible_without"] and r["least"] is not None
                and r["least"] ** 2 > r["asked"] ** 2 * (1 + 1e-6)]   # the re-check's tolerance

    def assumptions(self) -> str:
        """What the synthesis takes for granted and which limits its gains hold (module
        text): the linear design model, and the limits on the invariant ellipsoid of the
        initial rolls, so for every trajectory from them."""
        lim = self.limits
        held = [f"{text} {value:g} {unit}" for text, value, unit in (
            ("|sigma| <=", lim.swing_angle and np.degrees(lim.swing_angle), "deg"),
            ("|T_sigma| <=", lim.swing_torque, "N m")) if value]
        return ("the linear design model (rider lean locked), with no saturation and no rate "
                "limit" + (f"; its gains hold {', '.join(held)} from every initial roll up to "
                           f"{np.degrees(lim.initial_roll):g} deg" if held else ""))

    @property
    def verdict(self) -> str:
        """One line: feasible, or infeasible naming what binds, or unknown (solver error)
        with what the diagnosis found feasible; never a solver error as a verdict."""
        if self.feasible:
            return f"feasible ({self.status}; every inequality re-checks)"
        if not self.relaxations:
            return self.status if self.status not in _SOLVED else \
                f"unknown ({self.status} but the re-check fails)"
        return _verdict(self.status, self.relaxations, self.binding)


def synthesise(vehicle, region: Region = Region((5.0, 60.0)), *, nodes: int = 5,
               decay: float = 0.0, limits: Limits = Limits(), margin: float = 1e-3,
               solver: str = "CLARABEL", passive: tuple[float, float] | None = None,
               feasibility: bool = False, diagnose: bool = False) -> Synthesis:
    """Gains K(u) for ``vehicle``'s active gyroscope over ``region`` (the smallest, or with
    ``feasibility`` any), or with ``passive = (k_s, c_s)`` (N m/rad, N m s/rad) the check of
    that spring and damper (module text).  With ``diagnose``, a synthesis that fails is
    re-solved with each limit relaxed to say which binds (``_diagnosis``: a few trials, so
    off for the sizing's bisection).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> paper_like = {"front_tyre.aligning_coefficient": 0.0,     # capsize as the paper's
    ...               "rear_tyre.aligning_coefficient": 0.0}
    >>> bike = gd.with_overrides(gd.load_vehicle("reference"), paper_like)
    >>> result = gd.synthesise(bike, gd.Region((20.0, 40.0)), nodes=2)
    >>> result.feasible
    True
    """
    if not isinstance(region, Region):
        raise ParameterError(f"region = {region!r}: must be a Region(speed_range, "
                             "acceleration_range)")
    if region.jerk is not None:
        raise ParameterError(f"region.jerk = {region.jerk:g} m/s^3: the synthesis has no jerk "
                             "bound (Q(u) depends on speed only); certify its gains with one")
    trial = functools.partial(_synthesise, vehicle, region, nodes=nodes,
                              decay=decay, margin=margin, solver=solver, passive=passive,
                              feasibility=feasibility)
    result = trial(limits)
    if diagnose and not result.feasible:
        start = time.perf_counter()
        relaxations, witnesses = _diagnosis(trial, limits)
        result = dataclasses.replace(result, relaxations=relaxations, witnesses=witnesses,
                                     diagnosis_time_s=time.perf_counter() - start)
    return result


def _synthesise(vehicle, region: Region, limits: Limits, *, nodes, decay, margin,
                solver, passive, feasibility, relax: str | None = None) -> Synthesis:
    """One synthesis (``synthesise``); with ``relax`` (a name of ``RELAXABLE``) that limit's
    squared bound is a variable, minimised with the other limits kept, and the result's
    ``limits`` carry the value the gains found reach (so the re-check holds it to that)."""
    import cvxpy as cp

    lmis = _SynthesisLMIs.of(vehicle, region, limits, nodes=nodes, decay=decay,
                             margin=margin, passive=passive)
    Q, Y = lmis.split(*lmis.unknowns.matrices)
    decrease = lmis.unknowns.affine(lambda *M: lmis.stability_blocks(*lmis.split(*M)),
                                    stacked=True)
    constraints = [decrease << -margin * np.eye(lmis.n if lmis.b_w is None else lmis.n + 1)]
    # each limit's squared bound: a number, or for the relaxed one the variable minimised
    square = {name: getattr(limits, name) ** 2 for name in RELAXABLE
              if getattr(limits, name) is not None}
    if relax is not None:
        square[relax] = cp.Variable(nonneg=True)
    constraints += lmis.limit_constraints(Q, Y, limits, square)
    # the smallest gains that meet the limits, or any (sizing asks only whether they exist:
    # without the objective's pull to the boundary Clarabel ends accurate more often)
    small = passive is None and not feasibility
    objective = square[relax] if relax is not None else \
        sum(cp.norm(y) for y in Y) if small else 0
    problem = cp.Problem(cp.Minimize(objective), constraints)
    start = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=solver, **solver_defaults(solver))
        status = problem.status
    except cp.error.SolverError as exc:
        status = f"unknown (solver error: {str(exc).splitlines()[0]})"
    elapsed = time.perf_counter() - start
    result = Synthesis(None, status, elapsed, lmis.unknowns.size,
                       decrease.shape[0] + len(constraints) - 1, lmis.edges, decay, limits)
    if status not in _SOLVED:
        return result
    Qv, Yv = lmis.split(*lmis.unknowns.values())
    reached = _reached(Qv, Yv, lmis.c_sigma, limits)
    if relax is not None:         # the re-check holds the gains to what they reach
        limits = dataclasses.replace(limits, **{relax: max(reached[relax], 1e-300)})  # not 0
    notes = tuple(lmis.check(Qv, Yv, limits))
    return dataclasses.replace(result, limits=limits, reached=reached, notes=notes,
                               verified=not notes,
                               schedule=lmis.schedule(Qv, Yv, region))


@dataclass(frozen=True)
class _SynthesisLMIs:
    """The data of the synthesis inequalities on one region (module text), in balanced
    coordinates z = D^-1 x: the design model, its cells, the unknowns Q(u), Y(u) at the
    speed nodes, and the vectors the limits are written with."""

    lpv: object
    edges: np.ndarray
    cells: tuple
    scale: np.ndarray            # D
    b: np.ndarray                # the swing-torque column, balanced
    b_w: np.ndarray | None       # the disturbance's column, balanced
    unknowns: Unknowns
    k_balanced: np.ndarray | None   # a passive unit's fixed gain K D
    x0: np.ndarray               # the initial roll
    c_sigma: np.ndarray          # sigma = c_sigma^T z
    decay: float
    margin: float

    @property
    def n(self) -> int:
        return len(self.lpv.state_names)

    @classmethod
    def of(cls, vehicle, region: Region, limits, *, nodes, decay, margin, passive):
        if not 2 <= nodes <= 65:
            raise ParameterError(f"nodes = {nodes}: must be from 2 to 65 speeds")
        lpv = lpv_form(active_vehicle(with_rider_lean(vehicle, "locked")), region)
        if lpv.state_names != CONTROLLED_STATES:
            raise ParameterError(f"synthesis needs the states {', '.join(CONTROLLED_STATES)}")
        edges = np.linspace(*region.speed_range, nodes)
        j = lpv.input_names.index("swing_torque")
        scale = _balancing(lpv, region, j)   # one for the region: Q(u) and Y(u)
        cells = closed_loop_cells(lpv, None, region, edges=edges, scale=scale)
        n = len(lpv.state_names)
        # Q(u) and Y(u) at the nodes, one vector of unknowns (``unknowns.py``)
        unknowns = Unknowns([(n, n, True)] * len(edges)
                            + ([(1, n, False)] * len(edges) if passive is None else []))
        # T = -K x, K = (k_s, c_s) on (sigma, sigma'); balanced: K D
        k_balanced = None if passive is None else \
            _passive_gain(lpv, passive, edges, region.acceleration_range) * scale
        index = {s: k for k, s in enumerate(lpv.state_names)}
        x0, c_sigma = np.zeros(n), np.zeros(n)
        x0[index["roll"]] = limits.initial_roll / scale[index["roll"]]
        c_sigma[index["swing"]] = scale[index["swing"]]
        return cls(lpv, edges, tuple(cells), scale, (lpv.B[:, j] / scale)[:, None],
                   _disturbance_column(lpv, limits, scale), unknowns, k_balanced, x0, c_sigma,
                   decay, margin)

    def split(self, *M):
        """(Q's, Y's) of the unknowns (numpy, batched, or cvxpy)."""
        Qs = list(M[:len(self.edges)])
        return Qs, (list(M[len(self.edges):]) if self.k_balanced is None
                    else [self.k_balanced[None, :] @ q for q in Qs])

    def stability_blocks(self, Qs, Ys):
        """Every Bernstein block of the decrease condition (numpy, batched over leading
        axes), with the disturbance's column beside it when there is one (module text)."""
        out = []
        for cell in self.cells:
            ia = int(np.searchsorted(self.edges, cell.speed_range[0]))
            ib = int(np.searchsorted(self.edges, cell.speed_range[1]))
            # A Q + Q A^T - a Q' + 2 alpha Q: the analysis blocks with A^T and -a_x ...
            a_lo, a_hi = cell.acceleration_range
            dual = Cell(cell.speed_range, (-a_lo, -a_hi), np.swapaxes(cell.coefficients, -1, -2),
                        cell.piece)
            blocks = lmi_blocks(dual, Qs[ia], Qs[ib], self.decay, quadratic=False)
            du, da = cell.coefficients.shape[0], max(cell.coefficients.shape[1] - 1, 1)
            Rt = elevate(1, du)
            for m in range(du + 1):
                # ... minus b Y + Y^T b^T, affine in speed, constant in a_x.
                BY = sum(Rt[m, i] * (self.b @ (Ys[ia], Ys[ib])[i]) for i in range(2))
                out += [blocks[m * (da + 1) + k] - BY - np.swapaxes(BY, -1, -2)
                        for k in range(da + 1)]
        if self.b_w is None:
            return out
        return [_bordered(blk, self.b_w) for blk in out]

    def limit_constraints(self, Q, Y, limits: Limits, square: dict) -> list:
        """At each node: the initial set inside E(u) (or Q's scale fixed), and the
        swing-angle, disturbance-to-swing and torque bounds (``square``: their squares)."""
        import cvxpy as cp

        eye, x0, c_sigma, constraints = np.eye(self.n), self.x0, self.c_sigma, []
        for q, y in zip(Q, Y):
            if limits.initial_roll > 0:
                constraints.append(cp.bmat([[np.ones((1, 1)), x0[None, :]],
                                            [x0[:, None], q]]) >> 0)
            elif limits.disturbance is not None:  # Q's scale is the disturbance's: as is
                constraints.append(q >> self.margin * eye)
            else:  # the conditions are homogeneous in (Q, Y): Q >= I only fixes the scale
                constraints.append(q >> eye)
            for name in ("swing_angle", "disturbance_to_swing"):
                if name in square:
                    constraints.append(c_sigma @ q @ c_sigma <= square[name])
            if "swing_torque" in square:
                corner = cp.reshape(square["swing_torque"], (1, 1), order="C")
                constraints.append(cp.bmat([[corner, y], [y.T, q]]) >> 0)
        return constraints

    def check(self, Qs, Ys, limits: Limits) -> list[str]:
        """The synthesis inequalities re-checked with numpy (stated tolerances)."""
        notes, x0, c_sigma = [], self.x0, self.c_sigma
        worst = max(np.linalg.eigvalsh(0.5 * (m + m.T)).max()
                    for m in self.stability_blocks(Qs, Ys))
        if worst > -0.5 * self.margin:
            notes.append(f"decrease condition: a block has eigenvalue {worst:+.3g}")
        for u, q, y in zip(self.edges, Qs, Ys):
            q = 0.5 * (q + q.T)
            low = np.linalg.eigvalsh(q).min()
            if limits.initial_roll > 0:
                inside = x0 @ np.linalg.solve(q, x0)
                if low <= 0 or inside > 1 + 1e-6:
                    notes.append(f"{u:g} m/s: the initial roll is outside the ellipsoid "
                                 f"({inside:.6g} > 1)")
            elif low < (self.margin if limits.disturbance is not None else 1) * (1 - 1e-6):
                notes.append(f"{u:g} m/s: Q is not positive definite enough ({low:.6g})")
            swing = c_sigma @ q @ c_sigma
            if limits.swing_angle is not None and swing > limits.swing_angle ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the swing-angle bound fails")
            if limits.disturbance_to_swing is not None and \
                    swing > limits.disturbance_to_swing ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the disturbance-to-swing bound fails")
            if limits.swing_torque is not None and \
                    (y @ np.linalg.solve(q, y.T)).item() > limits.swing_torque ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the torque bound fails")
        return notes

    def schedule(self, Qv, Yv, region: Region) -> GainSchedule:
        """K = Y Q^-1 in balanced model coordinates -> model -> the paper's coordinates at
        each node and acceleration end (T depends on the normal loads, so on a_x)."""
        (u0, u1), accelerations = region.speed_range, region.acceleration_range
        accels = sorted(set(accelerations))
        table = []
        for a_x in accels:
            row = []
            for u, q, y in zip(self.edges, Qv, Yv):
                k_model = (y @ np.linalg.inv(q)).ravel() / self.scale
                row.append(k_model @ np.linalg.inv(self.lpv.coordinates(u, a_x)))
            table.append(row)
        gains = np.array(table[0]) if len(accels) == 1 else np.array(table)
        return GainSchedule(tuple(float(u) for u in self.edges), gains, (),
                            f"LMI synthesis over {u0:g}-{u1:g} m/s, a_x "
                            f"{accelerations[0]:g}..{accelerations[1]:g} m/s^2", tuple(accels))


def _diagnosis(trial, limits: Limits) -> tuple[tuple[dict, ...], tuple]:
    """Which limit binds: each limit in turn relaxed (``_relaxation``), and when none of them
    can go one more synthesis without any limit -- whether the region can be stabilised at
    this decay rate at all.  ``trial(limits, relax=...)`` is one synthesis of the problem.
    Returns the relaxations and, for each, the verified synthesis it rests on (or None)."""
    present = [name for name in RELAXABLE if getattr(limits, name) is not None]
    out = [_relaxation(trial, limits, name) for name in present]
    if len(present) > 1 and not any(r["feasible_without"] for r, _ in out):
        syn = trial(_without(limits, present))
        out.append(({"relaxed": present, "unit": None, "asked": None, "least": None,
                     "least_verified": False, "status": syn.status,
                     "feasible_without": syn.feasible, "verified_at": None},
                    syn if syn.feasible else None))
    return tuple(r for r, _ in out), tuple(w for _, w in out)


def _relaxation(trial, limits: Limits, name: str, trials: int = 2) -> tuple[dict, object]:
    """One limit relaxed, the others kept: its least value (the squared bound minimised; the
    solver's word, re-checked at the value its gains reach), and when those gains fail the
    re-check a synthesis without the limit (feasible without it?) whose gains' value is then
    lowered by at most ``trials`` bisection steps towards the least.  Returns the entry (in
    the limit's unit, ``RELAXABLE``) and the verified synthesis whose gains reach
    ``verified_at`` (or None)."""
    unit, factor = RELAXABLE[name]
    low = trial(limits, relax=name)
    least = getattr(low.limits, name) if low.status in _SOLVED else None
    witness = low if low.feasible else None
    if witness is None:
        free = trial(_without(limits, [name]))
        witness = free if free.feasible else None
        if free.feasible and name in free.reached:
            witness = _lowered(trial, limits, name, least, free, trials)
    reached = None if witness is None else witness.reached.get(name)
    entry = {"relaxed": [name], "unit": unit, "asked": getattr(limits, name) * factor,
             "least": None if least is None else least * factor,
             "least_verified": low.feasible, "status": low.status,
             "feasible_without": witness is not None,
             "verified_at": None if reached is None else reached * factor}
    return entry, witness


def _lowered(trial, limits: Limits, name: str, least, witness, trials: int):
    """The verified synthesis with the smallest value of limit ``name`` found: ``witness``
    and ``trials`` syntheses with the limit at the geometric middle of its value and the
    lowest not yet tried-and-failed (from ``least``, or the value asked)."""
    low = max(least or 0.0, getattr(limits, name))
    for _ in range(trials):
        high = witness.reached[name]
        if not high > 1.1 * low:
            break
        middle = float(np.sqrt(low * high))
        syn = trial(dataclasses.replace(limits, **{name: middle}))
        if syn.feasible:
            witness = syn
        else:
            low = middle
    return witness


def _without(limits: Limits, names) -> Limits:
    """``limits`` with the named ones dropped (the disturbance goes with its bound)."""
    dropped = {n: None for n in names}
    if "disturbance_to_swing" in names:
        dropped["disturbance"] = None
    return dataclasses.replace(limits, **dropped)


def _verdict(status: str, relaxations, binding) -> str:
    """The diagnosis in words (``Synthesis.verdict``).  "infeasible" only on the solver's
    word on a relaxed problem -- its least value above the one asked, or its infeasibility
    certificate -- with gains verified without that limit; never on a failed solve."""
    def asked(r):
        return f"the {r['relaxed'][0]} limit {r['asked']:.4g} {r['unit']}"

    def verified_at(r):
        return "" if r["verified_at"] is None else \
            f"verified feasible at {r['verified_at']:.4g} {r['unit']}"

    def needs(r):
        if r["least_verified"]:
            return f"needs at least {r['least']:.4g} {r['unit']}, verified there"
        return "; ".join(filter(None, [f"needs at least {r['least']:.4g} {r['unit']} (the "
                                       f"solver's least, {r['status']})", verified_at(r)]))

    def other(r):
        if r["feasible_without"]:
            return " ".join(filter(None, [f"feasible without {asked(r)}", verified_at(r)]))
        word = "not verified" if r["status"] in _SOLVED else \
            "solver error" if "solver error" in r["status"] else r["status"]
        return "without " + (asked(r) if r["unit"] else "any limit") + f": {word}"
    met = [r for r in relaxations if r["least_verified"] and r not in binding]
    if met:  # a relaxed solve met every limit: the first solve's failure was the solver's
        return (f"feasible after all: with the {met[0]['relaxed'][0]} bound minimised the "
                f"gains meet every limit (verified); the first solve gave {status}")
    rest = [other(r) for r in relaxations if r not in binding]
    if binding:
        return "; ".join(["infeasible: " + "; ".join(
            f"{asked(r)} binds (feasible without it; {needs(r)})" for r in binding)] + rest)
    last = relaxations[-1]   # without any limit (or without the only one)
    if last["status"] == "infeasible":
        return ("infeasible even without any limit: the region cannot be stabilised by "
                "these gains with this decay rate")
    if last["unit"] is None and last["feasible_without"] and \
            any(r["status"] == "infeasible" for r in relaxations):
        return "; ".join(["infeasible: the limits " + ", ".join(last["relaxed"]) + " bind "
                          "together (feasible without all of them, verified)", *rest[:-1]])
    unknown = status if status.startswith("unknown") else f"unknown ({status})"
    return (f"{unknown}: " + "; ".join(rest)
            + ("" if any(r["feasible_without"] for r in relaxations)
               else "; no relaxed problem was verified feasible"))


def _reached(Qs, Ys, c_sigma, limits: Limits) -> dict[str, float]:
    """The largest swing angle (rad) and torque (N m) the invariant ellipsoids allow over the
    nodes from the initial roll, and the disturbance-to-swing gain (module text): the values
    the gains reach, each only where Q's scale gives it a meaning."""
    swing = max(float(np.sqrt(max(c_sigma @ q @ c_sigma, 0.0))) for q in Qs)
    out = {}
    if limits.initial_roll > 0:
        out["swing_angle"] = swing
        out["swing_torque"] = max(float(np.sqrt(max((y @ np.linalg.solve(q, y.T)).item(), 0.0)))
                                  for q, y in zip(Qs, Ys))
    if limits.disturbance is not None:
        out["disturbance_to_swing"] = swing
    return out


def _passive_gain(lpv, passive, edges, accelerations) -> np.ndarray:
    """K in the model's coordinates for T_sigma = -k_s sigma - c_s sigma' (the paper's gains
    mapped by its coordinate change, which must leave the swing states alone: checked)."""
    k_s, c_s = passive
    if not (k_s >= 0 and c_s >= 0):
        raise ParameterError(f"passive = ({k_s!r}, {c_s!r}): swing stiffness (N m/rad) and "
                             "damping (N m s/rad) must be >= 0")
    k_paper = np.zeros(len(lpv.state_names))
    k_paper[lpv.state_names.index("swing")] = k_s
    k_paper[lpv.state_names.index("swing_rate")] = c_s
    gains = []
    for u in edges:
        for a_x in sorted(set(accelerations)):
            gains.append(k_paper @ lpv.coordinates(u, a_x))
    if np.ptp(gains, axis=0).max() > 1e-9 * max(1.0, k_s, c_s):
        raise ParameterError("passive gains: the model's coordinates mix the swing states "
                             "with speed-dependent ones")
    return gains[0]


def _balancing(lpv, region: Region, j) -> np.ndarray:
    """The diagonal balancing of the design model closed by an LQR (Q = I, R = 1) at the
    region's middle.  Not the open loop's: there the swing angle is an integrator the
    dynamics hardly feel (its column is zero or nearly), and the open-loop balancing gave it
    any scale from 1 to 1e6 as the rotor changed, and the solver's verdicts jumped with it
    (measured: verified 26 and 50 N m s, "infeasible" 45 N m s)."""
    import scipy.linalg

    (u0, u1), (a0, a1) = region.speed_range, region.acceleration_range
    u, a = 0.5 * (u0 + u1), 0.5 * (a0 + a1)
    A = closed_loop_matrix(lpv, None, u, a, lpv.piece_at(u, a))[0]
    b = lpv.B[:, [j]]
    P = scipy.linalg.solve_continuous_are(A, b, np.eye(len(A)), np.eye(1))
    _, (scale, _) = scipy.linalg.matrix_balance(A - b @ (b.T @ P), permute=False, separate=True)
    return np.asarray(scale, dtype=float)


def _disturbance_column(lpv, limits: Limits, scale) -> np.ndarray | None:
    """b_w of ``limits.disturbance`` in balanced coordinates (None without one)."""
    if limits.disturbance is None:
        return None
    if limits.disturbance not in lpv.input_names or limits.disturbance == "swing_torque":
        raise ParameterError(f"limits.disturbance = {limits.disturbance!r}: must be one of "
                             + ", ".join(k for k in lpv.input_names if k != "swing_torque"))
    b_w = (lpv.B[:, lpv.input_names.index(limits.disturbance)] / scale)[:, None]
    if not np.any(b_w):
        raise ParameterError(f"limits.disturbance = {limits.disturbance!r}: it does not act "
                             "on the design model (the rider's lean is locked there)")
    return b_w


def _bordered(block, b_w):
    """[[block, b_w], [b_w^T, -1]] for each block of a stack (numpy, leading axes batched)."""
    lead = block.shape[:-2]
    column = np.broadcast_to(b_w, lead + b_w.shape)
    corner = np.broadcast_to(-np.ones((1, 1)), lead + (1, 1))
    return np.concatenate([np.concatenate([block, column], axis=-1),
                           np.concatenate([np.swapaxes(column, -1, -2), corner], axis=-1)],
                          axis=-2)
