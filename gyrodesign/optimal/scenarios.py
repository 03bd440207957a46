"""The paper's stabiliser manoeuvres as optimal-control problems, built in code.

Each builder takes a ``Vehicle`` and SI keywords and returns an ``OptimalControlProblem``
(``ocp.py``) to hand to ``transcription.solve``; the problem files (``problems/*.toml``,
read by ``gyrodesign.problems.ocp``) are one way of calling them::

    from gyrodesign.optimal import Collocation, SwingLimits, solve, standstill_recovery
    problem = standstill_recovery(bike, roll=math.radians(5.0), duration=3.0,
                                  limits=SwingLimits(swing_torque=100.0))
    result = solve(problem, Collocation(60, 3))

- ``standstill_recovery``: right the vehicle from a roll at (nearly) rest with the swing
  torque T_sigma alone -- the paper's §4 low-speed use of the gyroscope, whose roll impulse
  eq. (7) bounds by I_g Omega sin sigma_max;
- ``minimum_angular_momentum``: the least I_g Omega that still rights it (the rotor
  rescaled by ``vehicle/rotor.py``'s law);
- ``largest_recoverable_roll``: the largest initial roll the stabiliser rights;
- ``braking_to_stop``: brake to a standstill upright under a known rider lean push.

Every recovery ends upright and at rest: roll, roll rate, steer, steer rate and swing rate
zero at the end of the horizon (the swing angle is free: upright with the gimbal turned is
an equilibrium, and where it ends says how much of eq. (7)'s impulse was used).  The
effort weights multiply (q / q_max)^2; with a design variable they only regularise it
(times 1e-3).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..model import FALLEN_ROLL
from ..stabilisers.active import active_vehicle
from ..vehicle.overrides import with_rider_lean
from .ocp import DesignVariable, Limit, OptimalControlProblem, Pulse
from .plant import SteerLaw, plant, total_mass

__all__ = ["SwingLimits", "ARMS", "FINAL_AT_REST", "standstill_recovery",
           "minimum_angular_momentum", "largest_recoverable_roll", "braking_to_stop"]

FINAL_AT_REST = ("roll", "roll_rate", "steer", "steer_rate", "swing_rate")
ARMS = SteerLaw(300.0, 30.0)   # N m/rad, N m s/rad: the rider's arms holding the bars
DESIGN_REGULARISATION = 1e-3   # the effort's weight beside a design objective
BRAKING_WEIGHT = 0.01          # a small weight makes the braking profile unique


@dataclass(frozen=True)
class SwingLimits:
    """The gimbal's limits: |sigma| (rad), |T_sigma| (N m), |sigma'| (rad/s)."""

    swing_angle: float = math.radians(60.0)
    swing_torque: float = 150.0
    swing_rate: float = 5.0

    def as_limits(self) -> tuple[Limit, ...]:
        """The three as OCP limits, with the fallen-roll bound the model is valid within."""
        a, t, r = self.swing_angle, self.swing_torque, self.swing_rate
        return (Limit("roll", -FALLEN_ROLL, FALLEN_ROLL, "rad", "roll_angle", relaxable=False),
                Limit("swing", -a, a, "rad", "swing_angle"),
                Limit("swing_torque", -t, t, "N m", "swing_torque"),
                Limit("swing_rate", -r, r, "rad/s", "swing_rate"))

    def settings(self) -> dict:
        return dict(swing_angle_limit_deg=math.degrees(self.swing_angle),
                    swing_torque_limit_N_m=self.swing_torque,
                    swing_rate_limit_rad_s=self.swing_rate)


def standstill_recovery(vehicle, *, roll: float = math.radians(5.0), duration: float = 3.0,
                        speed: float = 0.0, limits: SwingLimits = SwingLimits(),
                        steer: SteerLaw = ARMS, rider_lean: str = "locked",
                        swing_damping: float | None = None, effort: dict | None = None,
                        name: str = "standstill_recovery") -> OptimalControlProblem:
    """Right ``vehicle`` from ``roll`` (rad) at ``speed`` (m/s) within ``duration`` (s).

    The swing torque is decided, the steer held by ``steer``, the speed by the longitudinal
    force; ``swing_damping`` (N m s/rad) replaces the vehicle's gimbal damping, and
    ``effort`` the weights ``{"swing_torque": 1, "swing_rate": 1}``.
    """
    return _recovery(vehicle, "standstill_recovery", roll, duration, speed, limits, steer,
                     rider_lean, swing_damping, effort, name, bounds=None)


def minimum_angular_momentum(vehicle, *, bounds: tuple[float, float] | None = None,
                             roll: float = math.radians(5.0), duration: float = 3.0,
                             speed: float = 0.0, limits: SwingLimits = SwingLimits(),
                             steer: SteerLaw = ARMS, rider_lean: str = "locked",
                             swing_damping: float | None = None, effort: dict | None = None,
                             name: str = "min_angular_momentum") -> OptimalControlProblem:
    """The least I_g Omega (N m s, searched in ``bounds``, default 0.1 to 4 times the
    vehicle's) that rights ``vehicle`` from ``roll``; the rest as ``standstill_recovery``."""
    return _recovery(vehicle, "min_angular_momentum", roll, duration, speed, limits, steer,
                     rider_lean, swing_damping, effort, name, bounds=bounds)


def largest_recoverable_roll(vehicle, *, max_roll: float = math.radians(5.0),
                             duration: float = 3.0, speed: float = 0.0,
                             limits: SwingLimits = SwingLimits(), steer: SteerLaw = ARMS,
                             rider_lean: str = "locked", swing_damping: float | None = None,
                             effort: dict | None = None,
                             name: str = "largest_recoverable_roll") -> OptimalControlProblem:
    """The largest initial roll (rad, at most ``max_roll``) the stabiliser rights."""
    return _recovery(vehicle, "largest_recoverable_roll", max_roll, duration, speed, limits,
                     steer, rider_lean, swing_damping, effort, name, bounds=None)


def braking_to_stop(vehicle, *, speed: float = 20.0, roll: float = 0.0, duration: float = 3.0,
                    max_deceleration: float = 8.0, disturbance: Pulse = Pulse(0.0, 0.0, 0.0),
                    limits: SwingLimits = SwingLimits(), steer: SteerLaw = ARMS,
                    rider_lean: str = "locked", swing_damping: float | None = None,
                    effort: dict | None = None, name: str = "braking_to_stop"
                    ) -> OptimalControlProblem:
    """Brake from ``speed`` (m/s) and ``roll`` (rad) to a standstill upright within
    ``duration`` (s).

    The braking force is decided too (at most the whole mass times ``max_deceleration``,
    m/s^2, never driving), the rider's lean torque is the known ``disturbance`` (N m; it
    needs ``rider_lean="free"``).  Default effort weights: swing torque and rate 1,
    longitudinal force 0.01.
    """
    if speed <= 0 or speed / max_deceleration > duration:
        raise ParameterError(f"duration = {duration:g} s: too short to stop from {speed:g} m/s "
                             f"at {max_deceleration:g} m/s^2 (and speed > 0)")
    if disturbance.amplitude and rider_lean == "locked":
        raise ParameterError("rider_lean = 'locked': a lean-torque disturbance needs "
                             "lean = 'free'")
    vehicle = _actuated(vehicle, swing_damping, rider_lean)
    weights = {"swing_torque": 1.0, "swing_rate": 1.0, "longitudinal_force": BRAKING_WEIGHT}
    ocp_plant = plant(vehicle, controls=("swing_torque", "longitudinal_force", "lean_torque"),
                      steer=steer, speed=speed)
    force = max_deceleration * total_mass(ocp_plant)
    final = {k: 0.0 for k in FINAL_AT_REST if k in ocp_plant.state_names}
    return OptimalControlProblem(
        name=name, plant=ocp_plant, duration=duration, initial={"roll": roll},
        final=dict(final, speed=0.0),
        limits=limits.as_limits() + (
            Limit("longitudinal_force", -force, 0.0, "N", "braking_force"),
            Limit("speed", 0.0, 1.05 * speed, "m/s", "speed", relaxable=False)),
        effort=_weights(weights, effort, 1.0), known={"lean_torque": disturbance},
        settings=dict(max_deceleration_m_s2=max_deceleration,
                      disturbance=dataclasses.asdict(disturbance),
                      **_settings("braking_to_stop", vehicle, speed, roll, duration, limits,
                                  rider_lean, steer)))


def _recovery(vehicle, kind, roll, duration, speed, limits, steer, rider_lean, swing_damping,
              effort, name, bounds):
    vehicle = _actuated(vehicle, swing_damping, rider_lean)
    H = vehicle.gyroscope.angular_momentum
    design, design_objective, initial = (), {}, {"roll": roll}
    if kind == "min_angular_momentum":
        lo, hi = bounds if bounds is not None else (0.1 * H, 4.0 * H)
        design = (DesignVariable("angular_momentum", lo, hi, min(max(H, lo), hi), "N m s"),)
        design_objective = {"angular_momentum": 1.0}
    elif kind == "largest_recoverable_roll":
        # guessed small: the LQR forward simulation from a large roll may already fall
        design = (DesignVariable("initial_roll", 0.0, roll, min(roll, math.radians(2.0)), "rad"),)
        design_objective = {"initial_roll": -1.0}
        initial = {}
    ocp_plant = plant(vehicle, controls=("swing_torque",), steer=steer, speed=speed,
                      design=tuple(d.name for d in design))
    return OptimalControlProblem(
        name=name, plant=ocp_plant, duration=duration, initial=initial,
        final={k: 0.0 for k in FINAL_AT_REST if k in ocp_plant.state_names},
        limits=limits.as_limits(),
        effort=_weights({"swing_torque": 1.0, "swing_rate": 1.0}, effort,
                        DESIGN_REGULARISATION if design else 1.0),
        design=design, design_objective=design_objective,
        settings=_settings(kind, vehicle, speed, roll, duration, limits, rider_lean, steer))


def _actuated(vehicle, swing_damping, rider_lean):
    """The vehicle with its gimbal driven by the decided torque (no spring), damped by
    ``swing_damping`` (N m s/rad; None: the vehicle's own), the rider's lean ``rider_lean``."""
    if vehicle.gyroscope is None:
        raise ParameterError(f"vehicle: '{vehicle.name}' has no [gyroscope] to size or swing")
    if swing_damping is None:
        swing_damping = vehicle.gyroscope.swing_damping
    elif not swing_damping >= 0:
        raise ParameterError(f"swing_damping = {swing_damping!r} N m s/rad: must be >= 0")
    vehicle = active_vehicle(vehicle)
    vehicle = dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, swing_damping=swing_damping))
    return with_rider_lean(vehicle, rider_lean)


def _weights(defaults: dict, given: dict | None, factor: float) -> dict:
    """The effort weights (``given`` over ``defaults``), zeros dropped, times ``factor``."""
    weights = dict(defaults, **(given or {}))
    return {k: factor * v for k, v in weights.items() if v > 0}


def _settings(kind, vehicle, speed, roll, duration, limits, rider_lean, steer) -> dict:
    """What a result records of how its problem was posed (``OCPResult.settings``)."""
    return dict(kind=kind, vehicle=vehicle.name, speed_m_s=speed,
                initial_roll_deg=math.degrees(roll), duration_s=duration, **limits.settings(),
                rider_lean=rider_lean, steer_hold=dataclasses.asdict(steer),
                swing_damping_N_m_s_rad=vehicle.gyroscope.swing_damping,
                angular_momentum_N_m_s=vehicle.gyroscope.angular_momentum)
