"""Manoeuvres: what the rider aims for (a roll-angle target) at what speed, for how long.

The reference manoeuvre of the paper (Figs. 8, 13): at 15 m/s, lean from straight running
into a 40 deg turn in about 1 s, hold it 2 s, straighten up.  The roll target is a smooth
cosine ramp, so its rate is continuous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca

from ..errors import ParameterError

__all__ = ["Manoeuvre", "cornering", "lean_in_profile"]


@dataclass(frozen=True)
class Manoeuvre:
    """A roll-angle target phi_ref(t) at a held speed.

    ``roll`` (rad) is reached over ``ramp`` s starting at ``start``, held for ``hold`` s and
    released over another ``ramp`` s; ``duration`` is the simulated time.
    """

    name: str
    speed: float
    roll: float
    start: float
    ramp: float
    hold: float
    duration: float

    def __post_init__(self):
        checks = [("speed", self.speed, "m/s", 0.0, 100.0), ("roll", self.roll, "rad", -1.2, 1.2),
                  ("start", self.start, "s", 0.0, 1e4), ("ramp", self.ramp, "s", 1e-3, 1e4),
                  ("hold", self.hold, "s", 0.0, 1e4), ("duration", self.duration, "s", 1e-3, 1e5)]
        for name, value, unit, lo, hi in checks:
            if not (isinstance(value, (int, float)) and lo <= value <= hi) or \
                    (name == "duration" and value <= 0):
                raise ParameterError(f"manoeuvre.{name} = {value!r} {unit}: must be "
                                     f"{'> 0' if name == 'duration' else f'from {lo:g} to {hi:g}'} {unit}")

    def roll_target(self, t):
        """phi_ref(t) (works on floats and CasADi symbols)."""
        return lean_in_profile(t, self.roll, self.start, self.ramp, self.hold)


def _ramp(x):
    """0 -> 1 smoothly for x in [0, 1] (half cosine), clamped outside."""
    x = ca.fmin(ca.fmax(x, 0), 1)
    return 0.5 - 0.5 * ca.cos(math.pi * x)


def lean_in_profile(t, roll, start, ramp, hold):
    """Roll target: up over ``ramp`` from ``start``, hold, down over ``ramp``."""
    up = _ramp((t - start) / ramp)
    down = _ramp((t - start - ramp - hold) / ramp)
    return roll * (up - down)


def cornering(speed: float = 15.0, roll_deg: float = 40.0, duration: float = 5.0) -> Manoeuvre:
    """The paper's cornering manoeuvre: into ``roll_deg`` in about 1 s, hold 2 s, straighten."""
    return Manoeuvre("cornering", speed, math.radians(roll_deg), 0.5, 1.0, 2.0, duration)
