"""The optimal lean-in problem: reach a steady turn at a given roll in minimum time.

    kind = "optimal_lean_in"
    title = "..."
    vehicle = "reference"
    stabiliser = "passive"         # none | fixed | free | passive (stabilisers/passive.py)
    [scenario]
    speed = 15.0                   # m/s, held by the longitudinal force
    target_roll_deg = 40.0         # the steady turn's roll
    duration = 1.0                 # s, the first horizon tried
    max_duration = 6.0             # s, the longest
    [rider]
    lean = "locked"                # or "free"
    [limits]
    steer_torque = 50.0            # N m, the rider's steer torque
    [objective]
    steer_torque = 1.0             # weight of (T_delta / T_max)^2, times 1e-3: a regulariser
    [transcription]                # as in problems.py

From straight running upright, the rider's steer torque is decided and the end is a steady
turn (the plant's equilibrium under the last steer torque) at the target roll, reached in
the least time T.  The problem states T as a design variable (``lean_in_problem``), but it is
solved by bisection on fixed horizons (``minimum_time``: the free-horizon NLP has local
optima here).  The stabiliser keeps the vehicle file's spring and damper (passive): the
study ``lean_in_cost`` solves it with and without the gyroscope, and the ratio of the two
times is the stabiliser's handling cost.
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import ParameterError
from ..validate import number, shown
from ..model import FALLEN_ROLL
from .ocp import DesignVariable, Limit, OptimalControlProblem
from .plant import plant

__all__ = ["lean_in_problem", "minimum_time", "KEYS"]

OVERSHOOT = math.radians(10.0)  # the roll cap of the reach problems above the target
# A solution is a warm start for horizons within this ratio of its own (stretched onto the
# new horizon it is then near the answer); further away the LQR guess is the better start
# (quick study: the original's 1 -> 0.55 s step 240 iterations warm, 12 cold)
WARM_RATIO = 1.5
KEYS = {"": {"kind", "title", "vehicle", "overrides", "stabiliser", "scenario", "rider", "limits",
             "objective", "transcription"},
        "scenario": {"speed", "target_roll_deg", "duration", "max_duration"},
        "rider": {"lean"},
        "limits": {"steer_torque"},
        "objective": {"steer_torque"},
        "transcription": {"method", "intervals", "degree", "steps", "stages"}}


def lean_in_problem(name: str, data: dict, vehicle, configured: bool = False
                    ) -> OptimalControlProblem:
    """The OCP of a validated ``optimal_lean_in`` table on ``vehicle``, its gyroscope set up
    as the table's ``stabiliser`` says (unless ``configured``: a study's variant is)."""
    from ..stabilisers import STABILISERS, with_stabiliser

    scenario, rider, limits, objective = (data.get(k, {}) for k in ("scenario", "rider",
                                                                     "limits", "objective"))
    stabiliser = data.get("stabiliser", "passive")
    if stabiliser not in STABILISERS or stabiliser == "active":
        raise ParameterError(f"stabiliser = {shown(stabiliser)}: must be one of none, fixed, free, "
                             "passive")
    if configured:
        stabiliser = "as configured" if vehicle.gyroscope is not None else "none"
    elif vehicle.gyroscope is not None:
        vehicle = with_stabiliser(vehicle, stabiliser)
    lean = rider.get("lean", "locked")
    if vehicle.rider is not None:
        if lean not in ("locked", "free"):
            raise ParameterError(f"rider.lean = {shown(lean)}: must be 'locked' or 'free'")
        vehicle = dataclasses.replace(vehicle, rider=dataclasses.replace(vehicle.rider, lean=lean))
    speed = number(scenario, "speed", "scenario.", 1.0, 80.0, "m/s", 15.0)
    roll = math.radians(number(scenario, "target_roll_deg", "scenario.", 1.0, 55.0, "deg", 40.0))
    longest = number(scenario, "max_duration", "scenario.", 0.2, 60.0, "s", 6.0)
    guess = number(scenario, "duration", "scenario.", 0.1, longest, "s", min(2.0, longest))
    torque = number(limits, "steer_torque", "limits.", 1e-3, 1e4, "N m", 50.0)
    weight = number(objective, "steer_torque", "objective.", 0.0, 1e6, "", 1.0)
    ocp_plant = plant(vehicle, controls=("steer_torque",), steer=None, speed=speed)
    return OptimalControlProblem(
        name=name, plant=ocp_plant, duration=guess, initial={}, final={"roll": roll},
        limits=(Limit("roll", -FALLEN_ROLL, FALLEN_ROLL, "rad", "roll_angle", relaxable=False),
                Limit("steer_torque", -torque, torque, "N m", "steer_torque")),
        effort={"steer_torque": 1e-3 * weight} if weight > 0 else {},
        design=(DesignVariable("duration", 0.05 * longest, longest, guess, "s"),),
        design_objective={"duration": 1.0}, steady_end=True,
        settings=dict(kind="optimal_lean_in", vehicle=vehicle.name, stabiliser=stabiliser
                      if vehicle.gyroscope is not None else "none", speed_m_s=speed,
                      target_roll_deg=math.degrees(roll), steer_torque_limit_N_m=torque,
                      max_duration_s=longest, rider_lean=lean))


def minimum_time(problem: OptimalControlProblem, transcription, *, tolerance: float = 0.01,
                 progress=lambda T, roll: None):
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
    from .transcription import solve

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
        progress(T, roll)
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
