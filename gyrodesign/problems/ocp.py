"""Optimal-control problem files (``problems/*.toml``), validated, and their runs.

    kind = "standstill_recovery"     # or "min_angular_momentum", "largest_recoverable_roll",
                                     # "braking_to_stop" ("optimal_lean_in": below)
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

Each kind is one builder of ``gyrodesign.optimal`` (``scenarios.py``: what is decided,
what ends at rest, the effort's normalisation); the file gives its keywords in the
file's units, validated here, and a builder's error comes back naming the file's field.

    kind = "optimal_lean_in"         # ``optimal.cornering.lean_in``
    title = "..."
    vehicle = "reference"
    stabiliser = "passive"           # none | fixed | free | passive (stabilisers/passive.py)
    [scenario]
    speed = 15.0                     # m/s, held by the longitudinal force
    target_roll_deg = 40.0           # the steady turn's roll
    duration = 1.0                   # s, the first horizon tried
    max_duration = 6.0               # s, the longest
    [rider]
    lean = "locked"                  # or "free"
    [limits]
    steer_torque = 50.0              # N m, the rider's steer torque
    [objective]
    steer_torque = 1.0               # weight of (T_delta / T_max)^2, times 1e-3: a regulariser
    [transcription]                  # as above
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import ParameterError
from ..files import read_toml
from ..optimal import scenarios, sizing
from ..optimal.cornering import lean_in, minimum_time
from ..optimal.guess import initial_guess
from ..optimal.ocp import OptimalControlProblem, Pulse
from ..optimal.plant import SteerLaw
from ..optimal.replay import replay
from ..optimal.scenarios import ARMS
from ..optimal.transcription import Collocation, MultipleShooting, solve
from ..stabilisers import STABILISERS, with_stabiliser
from ..validate import check_keys, integer, number, positive_interval, shown, text, whole
from ..vehicle.io import vehicle_source
from ..vehicle.overrides import file_vehicle

__all__ = ["KINDS", "ProblemFile", "load_problem", "run_problem"]

RECOVERIES = ("standstill_recovery", "min_angular_momentum", "largest_recoverable_roll")
KINDS = RECOVERIES + ("braking_to_stop", "optimal_lean_in")
METHODS = ("collocation", "multiple_shooting")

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
LEAN_IN_KEYS = {"": {"kind", "title", "vehicle", "overrides", "stabiliser", "scenario", "rider",
                     "limits", "objective", "transcription"},
                "scenario": {"speed", "target_roll_deg", "duration", "max_duration"},
                "rider": {"lean"},
                "limits": {"steer_torque"},
                "objective": {"steer_torque"},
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
    keys = LEAN_IN_KEYS if kind == "optimal_lean_in" else _KEYS
    check_keys(data, keys, where)
    if limits:
        data = dict(data, limits={**data.get("limits", {}), **limits})
    try:
        text(data, "title", "", "")
        if kind == "optimal_lean_in":
            return _lean_in_file(path, data, method, intervals, vehicle)
        return _problem_file(path, kind, data, method, intervals, vehicle)
    except ParameterError as exc:
        message = str(exc)
        raise ParameterError(message if message.startswith(where) else where + message) from None


# a builder's keyword -> the file's field, so that its one-line error names the latter
_FIELDS = {"duration": "scenario.duration", "rider_lean": "rider.lean"}


def _problem_file(path, kind, data, method, intervals, vehicle):
    scenario, rider = data.get("scenario", {}), data.get("rider", {})
    if vehicle is None:
        vehicle = file_vehicle(data)
    braking = kind == "braking_to_stop"
    common = dict(
        name=path.stem,
        speed=number(scenario, "speed", "scenario.", 0.0, 80.0, "m/s", 20.0 if braking else 0.0),
        duration=number(scenario, "duration", "scenario.", 0.1, 30.0, "s", 3.0),
        limits=_swing_limits(data.get("limits", {})), rider_lean=rider.get("lean", "locked"),
        steer=SteerLaw(number(rider, "steer_stiffness", "rider.", 0.0, 1e5, "N m/rad",
                              ARMS.stiffness),
                       number(rider, "steer_damping", "rider.", 0.0, 1e4, "N m s/rad",
                              ARMS.damping)),
        swing_damping=number(data.get("gyroscope", {}), "swing_damping", "gyroscope.", 0.0, 1e4,
                             "N m s/rad"),
        effort=_effort(data.get("objective", {}), braking))
    roll = math.radians(number(scenario, "initial_roll_deg", "scenario.", 0.0, 45.0, "deg",
                               0.0 if braking else 5.0))
    sizing_ = data.get("sizing", {})
    bounds = (positive_interval(sizing_, "angular_momentum", "sizing.", "N m s", None)
              if kind == "min_angular_momentum" and "angular_momentum" in sizing_ else None)
    with _in_file_terms():
        if kind == "min_angular_momentum":
            problem = scenarios.minimum_angular_momentum(vehicle, bounds=bounds, roll=roll,
                                                         **common)
        elif kind == "largest_recoverable_roll":
            problem = scenarios.largest_recoverable_roll(vehicle, max_roll=roll, **common)
        elif braking:
            problem = scenarios.braking_to_stop(
                vehicle, roll=roll, max_deceleration=number(
                    scenario, "max_deceleration", "scenario.", 0.1, 15.0, "m/s^2", 8.0),
                disturbance=_disturbance(data.get("disturbance", {}), common["duration"]),
                **common)
        else:
            problem = scenarios.standstill_recovery(vehicle, roll=roll, **common)
    limits = common["limits"]
    return ProblemFile(path, kind, data.get("title") or path.stem, problem,
                       _transcription(data.get("transcription", {}), method, intervals),
                       limits.swing_angle, limits.swing_rate)


def _swing_limits(table) -> scenarios.SwingLimits:
    """The [limits] table (deg, N m, rad/s)."""
    return scenarios.SwingLimits(
        math.radians(number(table, "swing_angle_deg", "limits.", 1.0, 90.0, "deg", 60.0)),
        number(table, "swing_torque", "limits.", 1e-3, 1e5, "N m", 150.0),
        number(table, "swing_rate", "limits.", 1e-3, 1e3, "rad/s", 5.0))


def _effort(table, braking: bool) -> dict:
    """The [objective] weights by the plant's names (``braking_force`` is the longitudinal
    force's; the builders' defaults where absent)."""
    keys = {"swing_torque": "swing_torque", "swing_rate": "swing_rate"}
    if braking:
        keys["braking_force"] = "longitudinal_force"
    return {name: number(table, key, "objective.", 0.0, 1e6, "")
            for key, name in keys.items() if key in table}


@contextlib.contextmanager
def _in_file_terms():
    """A builder's error on a keyword re-worded on the file's field (``_FIELDS``)."""
    try:
        yield
    except ParameterError as exc:
        message = str(exc)
        for keyword, field in _FIELDS.items():
            if message.startswith(keyword + " ="):
                raise ParameterError(field + message[len(keyword):]) from None
        raise


def _disturbance(table, duration) -> Pulse:
    """The [disturbance] table: a rider lean-torque pulse (N m from start, length s)."""
    return Pulse(number(table, "lean_torque", "disturbance.", -1e3, 1e3, "N m", 0.0),
                 number(table, "start", "disturbance.", 0.0, duration, "s", 0.0),
                 number(table, "length", "disturbance.", 0.0, duration, "s", 0.0))


def _lean_in_file(path, data, method, intervals, vehicle):
    """An ``optimal_lean_in`` file (``LEAN_IN_KEYS``): a caller's ``vehicle`` comes with its
    stabiliser set up, else the file's ``stabiliser`` is set up on the file's vehicle."""
    scenario = data.get("scenario", {})
    stabiliser = data.get("stabiliser", "passive")
    if stabiliser not in STABILISERS or stabiliser == "active":
        raise ParameterError(f"stabiliser = {shown(stabiliser)}: must be one of none, fixed, free, "
                             "passive")
    if vehicle is not None:
        stabiliser = "as configured"
    else:
        vehicle = file_vehicle(data)
        if vehicle.gyroscope is not None:
            vehicle = with_stabiliser(vehicle, stabiliser)
    longest = number(scenario, "max_duration", "scenario.", 0.2, 60.0, "s", 6.0)
    with _in_file_terms():
        problem = lean_in(
            vehicle, name=path.stem, stabiliser=stabiliser,
            speed=number(scenario, "speed", "scenario.", 1.0, 80.0, "m/s", 15.0),
            target_roll=math.radians(number(scenario, "target_roll_deg", "scenario.", 1.0, 55.0,
                                            "deg", 40.0)),
            max_duration=longest,
            duration=number(scenario, "duration", "scenario.", 0.1, longest, "s",
                            min(2.0, longest)),
            steer_torque=number(data.get("limits", {}), "steer_torque", "limits.", 1e-3, 1e4,
                                "N m", 50.0),
            weight=number(data.get("objective", {}), "steer_torque", "objective.", 0.0, 1e6, "",
                          1.0),
            rider_lean=data.get("rider", {}).get("lean", "locked"))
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
    """Solve, then re-simulate (``replay``) and check eq. (7) (``sizing.recovery_impulse``)."""
    if pf.kind == "optimal_lean_in":
        return _run_lean_in(pf, replay, **options)
    result = solve(pf.problem, pf.transcription, **options)
    if not result.success:
        return result
    if pf.kind not in RECOVERIES:  # eq. (7)'s balance is that of a vehicle at rest
        return result.with_checks(replay=replay(pf.problem, result))
    return result.with_checks(replay=replay(pf.problem, result),
                              impulse_bound=sizing.recovery_impulse(pf.problem, result))


def _run_lean_in(pf: ProblemFile, replay, tolerance: float = 0.01):
    """The minimum time by bisection to a relative ``tolerance``
    (``optimal.cornering.minimum_time``), then the replay check."""
    result, (lo, hi), trials = minimum_time(pf.problem, pf.transcription, tolerance=tolerance)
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
