"""The optimal lean-in problem: reach a steady turn at a given roll in minimum time.

From straight running upright, the rider's steer torque is decided and the end is a steady
turn (the plant's equilibrium under the last steer torque) at the target roll, reached in
the least time T.  The problem states T as a design variable (``lean_in``), but it is
solved by bisection on fixed horizons (``minimum_time``: the free-horizon NLP has local
optima here).  The study ``lean_in_cost`` solves it with and without the gyroscope, and
the ratio of the two times is the stabiliser's handling cost; its file format
(``kind = "optimal_lean_in"``) is read by ``gyrodesign.problems.ocp``.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import ParameterError
from ..model import FALLEN_ROLL
from ..vehicle.overrides import with_rider_lean
from .ocp import DesignVariable, Limit, OptimalControlProblem
from .plant import plant
from .transcription import solve

__all__ = ["lean_in", "minimum_time"]

OVERSHOOT = math.radians(10.0)  # the roll cap of the reach problems above the target
# A solution is a warm start for horizons within this ratio of its own (stretched onto the
# new horizon it is then near the answer); further away the LQR guess is the better start
# (quick study: the original's 1 -> 0.55 s step 240 iterations warm, 12 cold)
WARM_RATIO = 1.5


def lean_in(vehicle, *, speed: float = 15.0, target_roll: float = math.radians(40.0),
            duration: float = 2.0, max_duration: float = 6.0, steer_torque: float = 50.0,
            weight: float = 1.0, rider_lean: str = "locked", stabiliser: str = "as configured",
            name: str = "optimal_lean_in") -> OptimalControlProblem:
    """From straight running at ``speed`` (m/s) to a steady turn at ``target_roll`` (rad) in
    least time, the rider's steer torque (|T_delta| <= ``steer_torque``, N m) decided.

    ``duration`` (s) is the first horizon tried, ``max_duration`` the longest; ``weight``
    that of (T_delta / T_max)^2, times 1e-3 (a regulariser).  The vehicle's gyroscope is
    taken as set up (``stabiliser`` only labels it in the settings); solve with
    ``minimum_time``.
    """
    vehicle = with_rider_lean(vehicle, rider_lean)
    if not 0 < duration <= max_duration:
        raise ParameterError(f"duration = {duration!r} s: must be > 0 and at most "
                             f"max_duration = {max_duration!r} s")
    ocp_plant = plant(vehicle, controls=("steer_torque",), steer=None, speed=speed)
    return OptimalControlProblem(
        name=name, plant=ocp_plant, duration=duration, initial={}, final={"roll": target_roll},
        limits=(Limit("roll", -FALLEN_ROLL, FALLEN_ROLL, "rad", "roll_angle", relaxable=False),
                Limit("steer_torque", -steer_torque, steer_torque, "N m", "steer_torque")),
        effort={"steer_torque": 1e-3 * weight} if weight > 0 else {},
        design=(DesignVariable("duration", 0.05 * max_duration, max_duration, duration, "s"),),
        design_objective={"duration": 1.0}, steady_end=True,
        settings=dict(kind="optimal_lean_in", vehicle=vehicle.name, stabiliser=stabiliser
                      if vehicle.gyroscope is not None else "none", speed_m_s=speed,
                      target_roll_deg=math.degrees(target_roll),
                      steer_torque_limit_N_m=steer_torque, max_duration_s=max_duration,
                      rider_lean=rider_lean))


def minimum_time(problem: OptimalControlProblem, transcription, *, tolerance: float = 0.01,
                 progress=lambda text: None):
    """The least horizon that reaches the target steady turn, bracketed by bisection.

    Minimising the free horizon directly has several local optima here (a lazy roll-in
    with the steer torque off its limit is one), so the horizon is bisected instead on
    the largest steady roll reachable in a fixed time T, a problem that starts feasible
    (straight running upright is a steady state) and whose answer grows with T (riding
    upright first and leaning in later is always possible).  Each solve is warm-started
    from the last one when their horizons are within ``WARM_RATIO``, the NLP kept (T is a
    parameter).  IPOPT failing counts as "not reached", so the bracket errs on the long
    side.  Returns (result, bracket, trials):
    the lean-in with the horizon fixed at the bracket's upper end and the target roll,
    minimising the steer effort; bracket = (longest T found too short, shortest found
    long enough); trials = (T, largest roll reached or nan) for each solve.

    The search starts at the horizon's guess and doubles it until the target is reached;
    in the reach problems the roll is capped at the target plus ``OVERSHOOT`` (a lean-in
    that reaches the cap has reached the target; the vehicle lying on its side is not an
    answer worth solving for).
    """
    k = problem.free_duration
    target = problem.final["roll"]
    lo, longest, hi = problem.design[k].lower, problem.design[k].upper, problem.design[k].guess
    fixed = dataclasses.replace(problem, design=(), design_objective={})
    cap = Limit("roll", -(target + OVERSHOOT), target + OVERSHOOT, "rad", "roll_angle",
                relaxable=False)
    reach = dataclasses.replace(fixed, final={}, final_objective={"roll": -1.0}, limits=tuple(
        cap if lim.quantity == "roll" else lim for lim in fixed.limits))
    trials, guess, reached = [], None, None

    def reaches(T):
        nonlocal guess, reached
        near = guess is not None and \
            max(T, guess.time[-1]) <= WARM_RATIO * min(T, guess.time[-1])
        r = solve(dataclasses.replace(reach, duration=T), transcription,
                  guess=guess if near else None, diagnose=False)
        roll = float(r.states["roll"][-1]) if r.success else math.nan
        trials.append((T, roll))
        progress(f"horizon {T:.3g} s: " + ("not solved" if math.isnan(roll) else
                                           f"roll {math.degrees(roll):.1f} deg reached"))
        if r.success:
            guess = r              # the next solve starts from the last one
            if roll >= target:
                reached = r        # the final one from the shortest that reached
        return r.success and roll >= target

    while not reaches(hi):
        lo, hi = hi, 2.0 * hi
        if hi > longest:
            return None, (lo, math.nan), tuple(trials)
    while hi / lo > 1 + tolerance:
        mid = math.sqrt(lo * hi)
        if reaches(mid):
            hi = mid
        else:
            lo = mid
    result = solve(dataclasses.replace(fixed, duration=hi), transcription, guess=reached)
    return result, (lo, hi), tuple(trials)
