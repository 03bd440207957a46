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
from ..stabilisers.active import GainSchedule
from .lyapunov import solver_defaults
from .region import Region
from .box_synthesis import BoxSynthesisLMIs
from .synthesis_lmis import Limits, SynthesisLMIs
from .uncertainty import Uncertainty

__all__ = ["Limits", "Synthesis", "synthesise"]

# the limits a diagnosis relaxes, each with the unit it is shown in and the factor to it
RELAXABLE = {"swing_angle": ("deg", 180.0 / np.pi), "swing_torque": ("N m", 1.0),
             "disturbance_to_swing": ("rad/(N m s^0.5)", 1.0)}
_SOLVED = ("optimal", "optimal_inaccurate")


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
    uncertainty: tuple = ()    # the box the gains hold over (``Uncertainty.to_dict``), or ()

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
                "diagnosis_time_s": self.diagnosis_time_s,
                "uncertainty": list(self.uncertainty)}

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
                   data["diagnosis_time_s"], tuple(data.get("uncertainty", ())))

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
        box = "" if not self.uncertainty else (
            ", for every vehicle of the box " + Uncertainty.from_dict(list(self.uncertainty)).text()
            + " in the model's coordinates (the paper's tyre-force gains are the model's at the "
            "box's centre: certify the schedule over the box)")
        return ("the linear design model (rider lean locked), with no saturation and no rate "
                "limit" + box + (f"; its gains hold {', '.join(held)} from every initial roll "
                                 f"up to {np.degrees(lim.initial_roll):g} deg" if held else ""))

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
               feasibility: bool = False, diagnose: bool = False,
               uncertainty: Uncertainty | None = None, box_pieces: int = 1) -> Synthesis:
    """Gains K(u) for ``vehicle``'s active gyroscope over ``region`` (the smallest, or with
    ``feasibility`` any), or with ``passive = (k_s, c_s)`` (N m/rad, N m s/rad) the check of
    that spring and damper (module text).  With ``diagnose``, a synthesis that fails is
    re-solved with each limit relaxed to say which binds (``_diagnosis``: a few trials, so
    off for the sizing's bisection).  With ``uncertainty`` (a box of uncertain fields) the
    gains hold for every vehicle of the box on the design model (``box_synthesis.py``),
    ``box_pieces`` cells along each parameter.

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
                              feasibility=feasibility,
                              uncertainty=uncertainty if uncertainty else None,
                              box_pieces=box_pieces)
    result = trial(limits)
    if diagnose and not result.feasible:
        start = time.perf_counter()
        relaxations, witnesses = _diagnosis(trial, limits)
        result = dataclasses.replace(result, relaxations=relaxations, witnesses=witnesses,
                                     diagnosis_time_s=time.perf_counter() - start)
    return result


def _synthesise(vehicle, region: Region, limits: Limits, *, nodes, decay, margin,
                solver, passive, feasibility, uncertainty, box_pieces,
                relax: str | None = None) -> Synthesis:
    """One synthesis (``synthesise``); with ``relax`` (a name of ``RELAXABLE``) that limit's
    squared bound is a variable, minimised with the other limits kept, and the result's
    ``limits`` carry the value the gains found reach (so the re-check holds it to that)."""
    import cvxpy as cp

    if uncertainty is None:
        lmis = SynthesisLMIs.of(vehicle, region, limits, nodes=nodes, decay=decay,
                                margin=margin, passive=passive)
    else:
        lmis = BoxSynthesisLMIs.of_box(vehicle, region, limits, uncertainty, nodes=nodes,
                                       decay=decay, margin=margin, passive=passive,
                                       box_pieces=box_pieces)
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
                       decrease.shape[0] + len(constraints) - 1, lmis.edges, decay, limits,
                       uncertainty=() if uncertainty is None else tuple(uncertainty.to_dict()))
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
