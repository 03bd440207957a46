"""Transcription of an ``OptimalControlProblem`` into an NLP (``nlp.SparseNLP``, IPOPT, MUMPS).

The transcription is chosen by the caller (the problem does not know it) and imposes the
dynamics; everything else (boundary conditions, limits, objective, scaling, solving,
diagnosis) is shared here:

- ``Collocation(intervals, degree)`` (``collocation.py``): Radau collocation, the plant's
  implicit residual at the collocation points, limits there and at the mesh points;
- ``MultipleShooting(intervals, steps, stages)`` (``shooting.py``): each interval
  integrated by an implicit Gauss-Legendre method inside the NLP's functions, limits at
  the mesh points.

Controls are constant on each interval in both, so the two solve the same
finite-dimensional control problem with different integrators: their agreement is a
check on each.  Variables are scaled by the problem's scales, residual rows by the
size of their x' coefficients times the state scales, so that every row and column is
O(1); limits on states and controls go to IPOPT as simple bounds.  Each transcription
maps one interval function over the mesh, and the NLP's derivatives are assembled from
that function's own (``nlp.py``): the NLP is ready in a fraction of a second at any mesh
size, where CasADi's differentiation of the expanded NLP took 29 s at 200 intervals.

A failed solve is diagnosed: the problem is solved again, from the LQR recovery without
its saturation (it meets the dynamics and the end conditions), with each relaxable limit
widened by a non-negative slack whose sum (in units of each limit's scale) is minimised,
an L1 penalty that leaves the binding limits, and only those, with slack; the boundary
conditions stay hard (they are the task).  A relaxed problem that needs no slack says the
limits were not the trouble, the solver was.
"""

from __future__ import annotations

import collections
import time

import casadi as ca
import numpy as np

from .collocation import Collocation
from .guess import initial_guess, linear_plant
from .nlp import SparseNLP
from .ocp import OptimalControlProblem
from .result import OCPResult
from .shooting import MultipleShooting

__all__ = ["Collocation", "MultipleShooting", "solve", "fastest_rate", "forget_transcriptions"]

SLACK_TOLERANCE = 1e-5   # a relaxed limit is binding when its slack exceeds this (scaled)
IPOPT_TOLERANCE = 1e-6  # on the scaled NLP (objective, rows and variables O(1))
IPOPT_OPTIONS = {
    "sb": "yes", "linear_solver": "mumps", "tol": IPOPT_TOLERANCE,
    # METIS ordering for MUMPS and the adaptive barrier update: on the standstill recovery
    # at 200 intervals 12 iterations and 1.9 s (``gyrodesign bench``), against 17-32
    # iterations and up to 7.5 s with the defaults
    "mumps_pivot_order": 5, "mu_strategy": "adaptive"}
# A solve warm-started from an earlier solution (the lean-in's bisection) starts near the
# answer: a fixed barrier from 1e-2 converges from there, where the adaptive rule first
# drifts away (passive lean-in: the final fixed-roll solve 182 -> 21 iterations, once failing
# after 168; quick study 18 -> 8 s of IPOPT, the same brackets)
IPOPT_WARM_START = {"mu_strategy": "monotone", "mu_init": 1e-2}


def solve(problem: OptimalControlProblem, transcription=Collocation(), *, guess=None,
          max_iter: int = 500, diagnose: bool = True, print_level: int = 0) -> OCPResult:
    """Transcribe, solve with IPOPT and return the result (never raises on a failed solve).

    ``guess`` is an ``OCPResult`` (or None for a forward simulation of the plant under an
    LQR stabiliser, ``guess.py``).  Problems are built by ``gyrodesign.optimal``'s
    builders (``standstill_recovery``, ``minimum_angular_momentum``,
    ``largest_recoverable_roll``, ``braking_to_stop``, ``lean_in``) or read from a
    problem file (``gyrodesign.problems.ocp.load_problem``).

    Examples
    --------
    Right the reference motorcycle from 5 deg at rest with the swing torque alone (the
    paper's low-speed use, §4), on a coarse mesh:

    >>> import math
    >>> import gyrodesign as gd
    >>> from gyrodesign.optimal import Collocation, standstill_recovery
    >>> bike = gd.load_vehicle("reference")
    >>> r = gd.solve(standstill_recovery(bike, roll=math.radians(5.0)), Collocation(20, 3))
    >>> r.success, bool(abs(r.states["roll"][-1]) < 1e-8)   # ends upright
    (True, True)
    >>> bool(abs(r.states["swing"]).max() <= math.radians(60.0) + 1e-9)   # within the limit
    True
    """
    start = time.perf_counter()
    nlp = _transcribed(problem, transcription)
    nlp.set_guess(guess if guess is not None else initial_guess(
        problem, transcription.intervals, held=transcription.held_guess))
    nlp.prepare(max_iter, print_level, warm=guess is not None)
    build_time = time.perf_counter() - start
    stats, values = nlp.solve()
    rate = fastest_rate(problem)
    result = nlp.result(values, stats, build_time)
    h = float(result.time[1] - result.time[0])
    result = result.with_checks(mesh=dict(
        interval_s=h, fastest_root_per_s=rate, h_times_root=h * rate,
        statement="the mesh resolves the plant's fastest root when h |lambda| is below about 1"))
    if not result.success and diagnose:
        relaxed = _transcribed(problem, transcription, relax=True)
        # from the unsaturated LQR recovery: it meets the dynamics and the end conditions,
        # and its excess over each limit is a feasible starting slack
        relaxed.set_guess(initial_guess(problem, transcription.intervals, saturate=False,
                                        held=transcription.held_guess))
        relaxed.prepare(max_iter, print_level)
        r_stats, r_values = relaxed.solve()
        result = result.with_binding(relaxed.binding(r_values), r_stats["return_status"])
    return result


def fastest_rate(problem: OptimalControlProblem) -> float:
    """Largest |lambda| (1/s) of the plant linearised at its reference state."""
    a, _ = linear_plant(problem)
    return float(np.abs(np.linalg.eigvals(a)).max())


_CACHE: "collections.OrderedDict[tuple, _Transcribed]" = collections.OrderedDict()
CACHE_SIZE = 8


def forget_transcriptions() -> None:
    """Drop the cached NLPs (the next solve builds its NLP again: ``gyrodesign bench`` times
    that)."""
    _CACHE.clear()


def _structure(problem: OptimalControlProblem, transcription, relax: bool) -> tuple:
    """What fixes the NLP's graph, with the scales it is built with; the other numbers
    (limits, initial state, final targets, design bounds, objective weights) are NLP
    parameters and may differ between solves.  The scales are in the key because they are
    fixed when the NLP is built: an NLP scaled for another problem solves this one to a
    slightly different optimum, so a sweep's results depended on which of its problems came
    first (the swing-torque sizing moved by 1e-5 with the studies run before it)."""
    plant = problem.plant
    scales = (tuple(problem.scale(q) for q in (*plant.state_names, *plant.control_names)),
              tuple(d.scale for d in problem.design),
              tuple(problem.design[k].guess for k in problem.plant_design),
              tuple(lim.scale for lim in problem.limits))
    return (scales, plant.model.vehicle, plant.steer, plant.speed, plant.control_names,
            plant.design_names, problem.free_duration is None, transcription, relax,
            tuple((lim.quantity, lim.label, lim.relaxable) for lim in problem.limits),
            tuple(problem.initial), tuple(problem.final), tuple(problem.effort),
            tuple(d.name for d in problem.design), tuple(sorted(problem.design_objective)),
            tuple(sorted(problem.final_objective)), problem.steady_end, tuple(problem.known))


def _transcribed(problem: OptimalControlProblem, transcription, relax: bool = False):
    """The NLP of this problem's structure, built once and kept (its solver and derivative
    functions are generated once), with this problem's numbers bound."""
    key = _structure(problem, transcription, relax)
    nlp = _CACHE.pop(key, None) or _Transcribed(problem, transcription, relax)
    _CACHE[key] = nlp
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    nlp.bind(problem)
    return nlp


class _Transcribed:
    """One transcription of one problem structure as a sparse NLP (optionally L1-relaxed)."""

    def __init__(self, problem: OptimalControlProblem, transcription, relax: bool = False):
        self.problem, self.transcription, self.relax = problem, transcription, relax
        self.numbers: list[tuple[ca.MX, object]] = []   # (parameter, problem -> its value)
        self.solvers = {}   # (max_iter, print_level, warm) -> the IPOPT solver generated
        plant = problem.plant
        N = transcription.intervals
        nx, nc, nd = len(plant.state_names), len(plant.control_names), len(problem.design)
        program = self.program = SparseNLP()
        self.sx = np.array([problem.scale(s) for s in plant.state_names])
        self.sc = np.array([problem.scale(c) for c in plant.control_names])
        self.X = program.variable(nx, N + 1, self.sx[:, None])
        self.U = program.variable(nc, N, self.sc[:, None])
        self.D = (program.variable(nd, 1, np.array([d.scale for d in problem.design])[:, None])
                  if nd else ca.MX(0, 1))
        # the horizon T and the interval h = T / N: numbers, or the designed horizon
        k_T = problem.free_duration
        # a fixed horizon is a parameter too: sweeps over it keep the NLP
        self.T = self._number(lambda pr: pr.duration) if k_T is None else self.D[k_T]
        self.h = self.T / N
        # the plant's own design values (all but the horizon), one column per interval
        self.plant_design = (ca.vertcat(*[self.D[k] for k in problem.plant_design])
                             if problem.plant_design else ca.MX(0, 1))
        self.rows = _residual_scale(problem, self.sx)
        self.row_scale = self._number(lambda pr, rows=self.rows: rows, nx)   # fixed (key)
        # the states between mesh points that are NLP variables (limits hold there too)
        ends, self.inner, self._guess_inner, self.squares = transcription.impose(self)
        # each interval's end meets the next mesh state, in units of the state scales
        program.subject_to((ends - self.X[:, 1:]) / ca.repmat(ca.DM(self.sx), 1, N))
        self.slacks: dict[str, ca.MX] = {}
        self._boundary()
        self._limits()
        self._objective()

    # -- boundary conditions, limits, objective --------------------------------------------
    def _number(self, value_of, size: int = 1) -> ca.MX:
        """An NLP parameter whose value ``value_of(problem)`` is bound before each solve."""
        par = self.program.parameter(size)
        self.numbers.append((par, value_of))
        return par

    def bind(self, problem: OptimalControlProblem) -> None:
        """Set every parameter from ``problem`` (of this NLP's structure)."""
        self.problem = problem
        for par, value_of in self.numbers:
            self.program.set_value(par, value_of(problem))

    def _x0(self):
        problem = self.problem
        x0 = self._number(lambda pr: pr.initial_state(), len(problem.plant.state_names))
        for k, dv in enumerate(problem.design):
            if dv.name == "initial_roll":
                x0 = ca.vertcat(x0[:problem.plant.index("roll")], self.D[k],
                                x0[problem.plant.index("roll") + 1:])
        return x0

    def _boundary(self):
        problem, program, plant = self.problem, self.program, self.problem.plant
        program.subject_to((self.X[:, 0] - self._x0()) / ca.DM(self.sx))
        N = self.transcription.intervals
        for key in problem.known:  # given, not decided: bounds equal to the profile
            j = plant.control_names.index(key)
            profile = self._number(lambda pr, key=key: pr.known_controls(N)[key], N)
            program.bound(self.U[j, :], profile, profile)
        if problem.steady_end:  # at rest in the plant's coordinates: x' = 0 at the end
            program.subject_to(self.rows * plant.residual(self.X[:, -1], 0, self.U[:, -1],
                                                          self.plant_design))
        for key in problem.final:
            i = plant.index(key)
            target = self._number(lambda pr, key=key: pr.final[key])
            program.subject_to((self.X[i, -1] - target) / self.sx[i])
        for k in range(len(problem.design)):
            lower = self._number(lambda pr, k=k: pr.design[k].lower)
            upper = self._number(lambda pr, k=k: pr.design[k].upper)
            program.bound(self.D[k], lower, upper)

    def _trajectory(self, quantity):
        plant = self.problem.plant
        if quantity in plant.control_names:
            return self.U[plant.control_names.index(quantity), :]
        i = plant.index(quantity)
        return ca.horzcat(self.X[i, :], self.inner[i, :])

    def _limits(self):
        program = self.program
        self.slack_scale = {}
        for k, lim in enumerate(self.problem.limits):
            q = self._trajectory(lim.quantity)
            lower = self._number(lambda pr, k=k: pr.limits[k].lower)
            upper = self._number(lambda pr, k=k: pr.limits[k].upper)
            if self.relax and lim.relaxable:
                self.slack_scale[lim.label] = lim.scale   # the slack's unit, fixed at build
                e = self._slack(lim.label) * lim.scale
                program.subject_to(q - upper - e, -np.inf, 0)
                program.subject_to(q - lower + e, 0, np.inf)
            else:
                program.bound(q, lower, upper)

    def _slack(self, name: str) -> ca.MX:
        e = self.program.variable(1)
        self.program.bound(e, 0, np.inf)
        self.slacks[name] = e
        return e

    def _objective(self):
        problem, plant = self.problem, self.problem.plant
        J = 0
        for quantity in problem.effort:
            if quantity in plant.control_names:  # constant on each interval
                square = self.h * ca.sumsqr(self.U[plant.control_names.index(quantity), :])
            else:  # the transcription's quadrature
                square = self.squares[plant.index(quantity)]
            weight = self._number(lambda pr, q=quantity: pr.effort[q] / pr.scale(q) ** 2)
            J += weight * square / self.T
        for k, dv in enumerate(problem.design):
            coefficient = self._number(lambda pr, k=k: pr.design_objective.get(
                pr.design[k].name, 0.0) / pr.design[k].scale)
            J += coefficient * self.D[k]
        for key in sorted(problem.final_objective):
            i = plant.index(key)
            weight = self._number(lambda pr, key=key: pr.final_objective[key] / pr.scale(key))
            J += weight * self.X[i, -1]
        self.objective = J
        if self.relax:  # the L1 penalty first; the objective only breaks ties
            self.program.minimize(sum(self.slacks.values()) + 1e-3 * J)
        else:
            self.program.minimize(J)

    # -- solving ---------------------------------------------------------------------------------
    def set_guess(self, guess):
        program = self.program
        program.set_initial(self.X, guess.state_matrix(self.problem.plant.state_names))
        program.set_initial(self.U, guess.control_matrix(self.problem.plant.control_names))
        if self.problem.design:
            program.set_initial(self.D, [guess.design[d.name] for d in self.problem.design])
        for lim in self.problem.limits:
            if lim.label in self.slacks:
                q = guess.states.get(lim.quantity, guess.controls.get(lim.quantity))
                excess = max(0.0, float(np.max(q)) - lim.upper, lim.lower - float(np.min(q)))
                program.set_initial(self.slacks[lim.label], excess / lim.scale + 1e-3)
        self._guess_inner(guess.state_matrix(self.problem.plant.state_names))

    def prepare(self, max_iter: int, print_level: int = 0, warm: bool = False) -> None:
        """The solver (and the NLP's derivatives) for these options, generated once each
        (the lean-in's bisection alternates cold and warm starts)."""
        options = (max_iter, print_level, warm)
        if options not in self.solvers:
            self.solvers[options] = self.program.solver(
                dict(IPOPT_OPTIONS, **(IPOPT_WARM_START if warm else {}),
                     print_level=print_level, max_iter=max_iter))
        self.solver = self.solvers[options]

    def solve(self):
        start = time.perf_counter()
        stats, solution = self.solver()
        return dict(stats, solve_time_s=time.perf_counter() - start), solution

    def result(self, value, stats, build_time) -> OCPResult:
        problem, plant = self.problem, self.problem.plant
        X, U = np.atleast_2d(value(self.X)), np.atleast_2d(value(self.U))
        D = value(self.D).ravel() if problem.design else np.zeros(0)
        g, lbg, ubg = value.g, value.lbg, value.ubg
        violations = {}
        for lim in problem.limits:
            q = np.asarray(value(self._trajectory(lim.quantity)), dtype=float).ravel()
            violations[lim.label] = float(max(0.0, (q - lim.upper).max(), (lim.lower - q).max()))
        for key, target in problem.final.items():
            violations[f"final {key}"] = float(abs(X[plant.index(key), -1] - target))
        return OCPResult(
            problem=problem.name, transcription=self.transcription.name,
            status=stats["return_status"], success=bool(stats["success"]),
            iterations=int(stats["iter_count"]), build_time_s=build_time,
            solve_time_s=float(stats["solve_time_s"]),
            objective=float(value(self.objective).item()),
            time=np.linspace(0.0, float(value(self.T).item()), self.transcription.intervals + 1),
            states={n: X[i] for i, n in enumerate(plant.state_names)},
            controls={n: U[j] for j, n in enumerate(plant.control_names)},
            design={d.name: float(D[k]) for k, d in enumerate(problem.design)},
            max_violation=float(max(0.0, (lbg - g).max(initial=0.0), (g - ubg).max(initial=0.0))),
            violations=violations, units={lim.label: lim.unit for lim in problem.limits},
            settings=dict(problem.settings))

    def binding(self, value) -> dict[str, float]:
        """Relaxed limits with slack, in their own units (the L1 diagnosis)."""
        return {name: float(value(e).item()) * self.slack_scale[name] for name, e in self.slacks.items()
                if float(value(e).item()) > SLACK_TOLERANCE}


def _residual_scale(problem, state_scale) -> np.ndarray:
    """1 / max_j |dr_i/dx'_j s_j| at the reference state: each defect row in scaled x'."""
    plant = problem.plant
    guess = [problem.design[k].guess for k in problem.plant_design]
    slopes = plant.jacobians(plant.reference_state, 0, 0, guess)[0]
    m = np.abs(np.asarray(slopes))
    return 1.0 / np.maximum((m * state_scale[None, :]).max(axis=1), 1e-12)
