"""Optimal-control problem files (``problems/*.toml``), validated, and their runs.

    kind = "standstill_recovery"     # or "min_angular_momentum", "largest_recoverable_roll",
                                     # "braking_to_stop" ("optimal_lean_in": its own
                                     # format, lean_in.py)
    title = "..."
    vehicle = "reference"            # shipped name or TOML file
    overrides = { "gyroscope.layout" = "twin" }   # optional, dotted vehicle fields
    [scenario]
    speed = 0.0                      # m/s, held by the longitudinal force
    initial_roll_deg = 5.0           # deg (the upper bound of the search for
                                     #      largest_recoverable_roll; braking: 0)
    duration = 3.0                   # s
    max_deceleration = 8.0           # m/s^2, braking_to_stop only
    [disturbance]                    # braking_to_stop only: a known rider lean push
    lean_torque = 100.0              # N m (needs rider.lean = "free")
    start = 1.0                      # s
    length = 0.3                     # s
    [rider]
    lean = "locked"                  # or "free" (the vehicle file's lean spring and damper)
    steer_stiffness = 300.0          # N m/rad: the arms holding the bars
    steer_damping = 30.0             # N m s/rad
    [gyroscope]
    swing_damping = 3.35             # N m s/rad of the gimbal (default: the vehicle file's)
    [limits]
    swing_angle_deg = 60.0
    swing_torque = 150.0             # N m
    swing_rate = 5.0                 # rad/s
    [objective]                      # weights of (q / q_max)^2 in the effort
    swing_torque = 1.0
    swing_rate = 1.0
    braking_force = 0.01             # braking_to_stop only
    [sizing]                         # min_angular_momentum only
    angular_momentum = [20.0, 400.0] # N m s, the search interval
    [transcription]
    method = "collocation"           # or "multiple_shooting"
    intervals = 60
    degree = 3                       # collocation: Radau points per interval
    steps = 3                        # multiple shooting: Gauss-Legendre steps per interval
    stages = 2                       #   and stages per step

The braking run decides the braking force (at most the whole mass times max_deceleration,
never driving) beside the swing torque, and the rider's lean torque is the known pulse;
it ends at a standstill.  Every run ends upright and at rest: roll, roll rate, steer,
steer rate and swing rate zero at the end of the horizon (the swing angle is free: upright with the gimbal turned
is an equilibrium, and where it ends says how much of eq. (7)'s impulse was used).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..files import read_toml
from ..optimal import lean_in, sizing
from ..optimal.guess import initial_guess
from ..model import FALLEN_ROLL
from ..optimal.ocp import DesignVariable, Limit, OptimalControlProblem, Pulse
from ..optimal.plant import SteerLaw, plant, total_mass
from ..optimal.replay import replay
from ..optimal.transcription import Collocation, MultipleShooting, solve
from ..stabilisers.active import active_vehicle
from ..validate import check_keys, integer, number, positive_interval, shown, text, whole
from ..vehicle.io import vehicle_source
from ..vehicle.overrides import file_vehicle

__all__ = ["KINDS", "ProblemFile", "load_problem", "run_problem"]

RECOVERIES = ("standstill_recovery", "min_angular_momentum", "largest_recoverable_roll")
KINDS = RECOVERIES + ("braking_to_stop", "optimal_lean_in")
METHODS = ("collocation", "multiple_shooting")
FINAL_AT_REST = ("roll", "roll_rate", "steer", "steer_rate", "swing_rate")

_KEYS = {"": {"kind", "title", "vehicle", "overrides", "scenario", "rider", "gyroscope",
              "limits", "objective", "sizing", "transcription", "disturbance"},
         "scenario": {"speed", "initial_roll_deg", "duration", "max_deceleration"},
         "disturbance": {"lean_torque", "start", "length"},
         "rider": {"lean", "steer_stiffness", "steer_damping"},
         "gyroscope": {"swing_damping"},
         "limits": {"swing_angle_deg", "swing_torque", "swing_rate"},
         "objective": {"swing_torque", "swing_rate", "braking_force"},
         "sizing": {"angular_momentum"},
         "transcription": {"method", "intervals", "degree", "steps", "stages"}}


@dataclass(frozen=True)
class ProblemFile:
    """A problem file read: the OCP, its transcription, and what the checks need."""

    path: Path
    kind: str
    title: str
    problem: OptimalControlProblem
    transcription: object
    swing_limit: float  # rad
    swing_rate_limit: float  # rad/s


def load_problem(path: str | Path, *, method: str | None = None, intervals: int | None = None,
                 vehicle=None, limits: dict | None = None,
                 base_vehicle: str | None = None) -> ProblemFile:
    """Read and validate an OCP problem file; one line on the first error.

    ``method`` and ``intervals`` override the file's [transcription], ``vehicle`` (a
    ``Vehicle``, its stabiliser already set up) its vehicle and overrides, ``base_vehicle``
    (a shipped set or file) only its vehicle (its overrides still applied), ``limits``
    entries of its [limits] table (in the file's units, e.g. ``{"swing_angle_deg": 45.0}``),
    validated like the file's.
    """
    path = Path(path)
    data = read_toml(path, "problem")
    if base_vehicle:
        data["vehicle"] = vehicle_source(base_vehicle)
    where = f"{path}: "
    kind = data.get("kind")
    if kind not in KINDS:
        hint = " (synthesis problems run with gyrodesign synthesise)" if kind == "synthesis" else ""
        raise ParameterError(f"{where}kind = {shown(kind)}: must be one of "
                             f"{', '.join(KINDS)}{hint}")
    keys = lean_in.KEYS if kind == "optimal_lean_in" else _KEYS
    check_keys(data, keys, where)
    if limits:
        data = dict(data, limits={**data.get("limits", {}), **limits})
    try:
        text(data, "title", "", "")
        if kind == "optimal_lean_in":
            return _lean_in_file(path, data, method, intervals, vehicle)
        return _problem_file(path, kind, data, where, method, intervals, vehicle)
    except ParameterError as exc:
        message = str(exc)
        raise ParameterError(message if message.startswith(where) else where + message) from None


def _problem_file(path, kind, data, where, method, intervals, vehicle):
    scenario, rider, gyro, limits, objective, tr = (
        data.get(k, {}) for k in ("scenario", "rider", "gyroscope", "limits", "objective",
                                  "transcription"))
    if vehicle is None:
        vehicle = file_vehicle(data)
    if vehicle.gyroscope is None:
        raise ParameterError(f"vehicle: '{vehicle.name}' has no [gyroscope] to size or swing")
    damping = number(gyro, "swing_damping", "gyroscope.", 0.0, 1e4, "N m s/rad",
                     vehicle.gyroscope.swing_damping)
    vehicle = active_vehicle(vehicle)
    vehicle = dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, swing_damping=damping))
    lean = rider.get("lean", "locked")
    if vehicle.rider is not None:
        if lean not in ("locked", "free"):
            raise ParameterError(f"rider.lean = {shown(lean)}: must be 'locked' or 'free'")
        vehicle = dataclasses.replace(vehicle, rider=dataclasses.replace(vehicle.rider, lean=lean))
    steer = SteerLaw(number(rider, "steer_stiffness", "rider.", 0.0, 1e5, "N m/rad", 300.0),
                     number(rider, "steer_damping", "rider.", 0.0, 1e4, "N m s/rad", 30.0))
    braking = kind == "braking_to_stop"
    speed = number(scenario, "speed", "scenario.", 0.0, 80.0, "m/s", 20.0 if braking else 0.0)
    roll = math.radians(number(scenario, "initial_roll_deg", "scenario.", 0.0, 45.0, "deg",
                               0.0 if braking else 5.0))
    duration = number(scenario, "duration", "scenario.", 0.1, 30.0, "s", 3.0)
    swing = math.radians(number(limits, "swing_angle_deg", "limits.", 1.0, 90.0, "deg", 60.0))
    torque = number(limits, "swing_torque", "limits.", 1e-3, 1e5, "N m", 150.0)
    rate = number(limits, "swing_rate", "limits.", 1e-3, 1e3, "rad/s", 5.0)

    design, design_objective, initial = (), {}, {"roll": roll}
    H = vehicle.gyroscope.angular_momentum
    if kind == "min_angular_momentum":
        bounds = positive_interval(data.get("sizing", {}), "angular_momentum", "sizing.",
                                   "N m s", [0.1 * H, 4.0 * H])
        design = (DesignVariable("angular_momentum", bounds[0], bounds[1],
                                 min(max(H, bounds[0]), bounds[1]), "N m s"),)
        design_objective = {"angular_momentum": 1.0}
    elif kind == "largest_recoverable_roll":
        # guessed small: the LQR forward simulation from a large roll may already fall
        design = (DesignVariable("initial_roll", 0.0, roll, min(roll, math.radians(2.0)), "rad"),)
        design_objective = {"initial_roll": -1.0}
        initial = {}
    effort = {k: number(objective, k, "objective.", 0.0, 1e6, "", 1.0)
              for k in ("swing_torque", "swing_rate")}
    if braking:  # a small weight makes the braking profile unique (else any would do)
        effort["longitudinal_force"] = number(objective, "braking_force", "objective.", 0.0,
                                              1e6, "", 0.01)
    if design:  # the effort then only regularises the design objective
        effort = {k: 1e-3 * v for k, v in effort.items()}
    controls = ("swing_torque",) + (("longitudinal_force", "lean_torque") if braking else ())
    ocp_plant = plant(vehicle, controls=controls, steer=steer, speed=speed,
                      design=tuple(d.name for d in design))
    final = {k: 0.0 for k in FINAL_AT_REST if k in ocp_plant.state_names}
    extra, known, settings = (), {}, {}
    if braking:  # to a standstill, braking at most so hard, under a known lean disturbance
        deceleration = number(scenario, "max_deceleration", "scenario.", 0.1, 15.0, "m/s^2", 8.0)
        if speed <= 0 or speed / deceleration > duration:
            raise ParameterError(f"scenario.duration = {duration:g} s: too short to stop from "
                                 f"{speed:g} m/s at {deceleration:g} m/s^2 (and speed > 0)")
        force = deceleration * total_mass(ocp_plant)
        extra = (Limit("longitudinal_force", -force, 0.0, "N", "braking_force"),
                 Limit("speed", 0.0, 1.05 * speed, "m/s", "speed", relaxable=False))
        final["speed"] = 0.0
        pulse = _disturbance(data.get("disturbance", {}), duration)
        if pulse.amplitude and lean == "locked":
            raise ParameterError("rider.lean = 'locked': a lean-torque disturbance needs "
                                 "lean = 'free'")
        known = {"lean_torque": pulse}
        settings = dict(max_deceleration_m_s2=deceleration, disturbance=dataclasses.asdict(pulse))
    problem = OptimalControlProblem(
        name=path.stem, plant=ocp_plant, duration=duration, initial=initial, final=final,
        limits=(Limit("roll", -FALLEN_ROLL, FALLEN_ROLL, "rad", "roll_angle", relaxable=False),
                Limit("swing", -swing, swing, "rad", "swing_angle"),
                Limit("swing_torque", -torque, torque, "N m", "swing_torque"),
                Limit("swing_rate", -rate, rate, "rad/s", "swing_rate")) + extra,
        effort={k: v for k, v in effort.items() if v > 0},
        design=design, design_objective=design_objective, known=known,
        settings=dict(settings, kind=kind, vehicle=vehicle.name, speed_m_s=speed,
                      initial_roll_deg=math.degrees(roll), duration_s=duration,
                      swing_angle_limit_deg=math.degrees(swing), swing_torque_limit_N_m=torque,
                      swing_rate_limit_rad_s=rate, rider_lean=lean,
                      steer_hold=dataclasses.asdict(steer), swing_damping_N_m_s_rad=damping,
                      angular_momentum_N_m_s=H))
    return ProblemFile(path, kind, data.get("title") or path.stem, problem,
                       _transcription(tr, method, intervals), swing, rate)


def _disturbance(table, duration) -> Pulse:
    """The [disturbance] table: a rider lean-torque pulse (N m from start, length s)."""
    return Pulse(number(table, "lean_torque", "disturbance.", -1e3, 1e3, "N m", 0.0),
                 number(table, "start", "disturbance.", 0.0, duration, "s", 0.0),
                 number(table, "length", "disturbance.", 0.0, duration, "s", 0.0))


def _lean_in_file(path, data, method, intervals, vehicle):
    configured = vehicle is not None   # a caller's vehicle comes with its stabiliser set up
    if vehicle is None:
        vehicle = file_vehicle(data)
    problem = lean_in.lean_in_problem(path.stem, data, vehicle, configured)
    return ProblemFile(path, "optimal_lean_in", data.get("title") or path.stem, problem,
                       _transcription(data.get("transcription", {}), method, intervals),
                       math.nan, math.nan)


def _transcription(table, method, intervals):
    """The file's [transcription], ``method`` and ``intervals`` (the command line's) in place
    of its own when given: ``intervals = 0`` is refused, not taken for "the file's"."""
    method = method if method is not None else table.get("method", "collocation")
    if method not in METHODS:
        raise ParameterError(f"transcription.method = {shown(method)}: must be one of "
                             f"{', '.join(METHODS)}")
    n = (whole(intervals, "intervals", "intervals", 2, 5000) if intervals is not None
         else integer(table, "intervals", "transcription.", 2, 5000, "intervals", 60))
    if method == "collocation":
        return Collocation(n, integer(table, "degree", "transcription.", 1, 9, "points", 3))
    return MultipleShooting(n, integer(table, "steps", "transcription.", 1, 50, "steps", 3),
                            integer(table, "stages", "transcription.", 1, 5, "stages", 2))


def run_problem(pf: ProblemFile, **options):
    """Solve, then re-simulate (``replay``) and check eq. (7) (``sizing.impulse_check``)."""
    if pf.kind == "optimal_lean_in":
        return _run_lean_in(pf, replay, **options)
    result = solve(pf.problem, pf.transcription, **options)
    if not result.success:
        return result
    if pf.kind not in RECOVERIES:  # eq. (7)'s balance is that of a vehicle at rest
        return result.with_checks(replay=replay(pf.problem, result))
    H = result.design.get("angular_momentum",
                          pf.problem.plant.model.vehicle.gyroscope.angular_momentum)
    k_roll, _ = pendulum(pf.problem)(H)
    impulse = sizing.impulse_check(result.time, result.states["roll"], k_roll, H, pf.swing_limit)
    return result.with_checks(replay=replay(pf.problem, result), impulse_bound=impulse)


def _run_lean_in(pf: ProblemFile, replay, tolerance: float = 0.01):
    """The minimum time by bisection to a relative ``tolerance`` (``lean_in.minimum_time``),
    then the replay check."""
    result, (lo, hi), trials = lean_in.minimum_time(pf.problem, pf.transcription,
                                                    tolerance=tolerance)
    bracket = dict(lower_s=lo, upper_s=hi, trials=[dict(duration_s=T, roll_reached_deg=
                                                         math.degrees(roll)) for T, roll in trials],
                   statement="the least horizon reaching the steady turn lies in [lower, upper]: "
                             "bisection on the largest steady roll reachable in a fixed time")
    if result is None:   # nothing reached: report the last trial's failure
        failed = dataclasses.replace(initial_guess(pf.problem, pf.transcription.intervals),
                                     status="target roll not reached within max_duration")
        return failed.with_checks(minimum_time=bracket)
    result = result.with_checks(minimum_time=bracket)
    return result.with_checks(replay=replay(pf.problem, result)) if result.success else result


def pendulum(problem: OptimalControlProblem):
    """H -> (k, I): the plant's roll equation at rest upright, read from its exact Jacobians.

    k = -dr_roll/dphi is the gravity roll stiffness, the paper's a(3,7) = m g h - rho_r N_r -
    rho_f N_f; I = dr_roll/dphi'' the roll inertia about the ground line (the other
    coordinates held), with the rotor scaled to H when H is a design variable.
    """
    plant_ = problem.plant
    row, roll = plant_.index("roll_rate"), plant_.index("roll")

    def at(H):
        design = [H if problem.design[k].name == "angular_momentum" else problem.design[k].guess
                  for k in problem.plant_design]
        E, A, _ = (np.asarray(m) for m in plant_.jacobians(plant_.reference_state, 0, 0, design))
        return float(-A[row, roll]), float(E[row, row])
    return at
