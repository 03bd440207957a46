"""Manoeuvres: what the rider aims for (a roll-angle target) at what speed, for how long.

The reference manoeuvre of the paper (Figs. 8, 13): at 15 m/s, lean from straight running
into a 40 deg turn in about 1 s, hold it 2 s, straighten up.  The roll target is a smooth
cosine ramp, so its rate is continuous.  Two more of the active-stabilisation issue:
braking to a standstill (a deceleration profile whose onset and end are the same cosine
ramps, so the commanded acceleration is continuous) and recovering from an initial roll
at standstill or walking pace.

Named manoeuvres are ``MANOEUVRES``; any other comes from a TOML file (``load_manoeuvre``)
whose ``[manoeuvre]`` table takes the fields of :class:`Manoeuvre` with angles in degrees
(``roll_deg``, ``initial_roll_deg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path

import casadi as ca

from ..errors import ParameterError
from ..files import read_toml
from ..validate import real, text

__all__ = ["Manoeuvre", "cornering", "braking", "standstill_recovery", "lean_in_profile",
           "MANOEUVRES", "resolve_manoeuvre", "load_manoeuvre", "LIMITS"]

# Each number of a manoeuvre, (unit, low, high) in SI: times at most 10 minutes (a run of
# 100000 s had no end in sight), speeds those of the models.
LIMITS = {"speed": ("m/s", 0.0, 100.0), "roll": ("rad", -1.2, 1.2),
          "start": ("s", 0.0, 600.0), "ramp": ("s", 1e-3, 600.0), "hold": ("s", 0.0, 600.0),
          "duration": ("s", 1e-3, 600.0), "deceleration": ("m/s^2", 0.0, 15.0),
          "brake_start": ("s", 0.0, 600.0), "initial_roll": ("rad", -1.2, 1.2)}
_DEGREES = {"roll_deg": "roll", "initial_roll_deg": "initial_roll"}   # file key -> field


@dataclass(frozen=True)
class Manoeuvre:
    """A roll-angle target phi_ref(t) and a speed target u_ref(t).

    ``roll`` (rad) is reached over ``ramp`` s starting at ``start``, held for ``hold`` s and
    released over another ``ramp`` s; ``duration`` is the simulated time.  With
    ``deceleration`` > 0 the speed target falls from ``speed`` to zero at that rate from
    ``brake_start`` on (onset and end over ``ramp`` s each); otherwise it is held.  The run
    starts upright at ``speed`` except for ``initial_roll`` (rad).
    """

    name: str
    speed: float
    roll: float
    start: float
    ramp: float
    hold: float
    duration: float
    deceleration: float = 0.0
    brake_start: float = 0.0
    initial_roll: float = 0.0

    def __post_init__(self):
        """Every number within ``LIMITS`` (a bool is not a number: ``speed = true`` ran at
        1 m/s), whether it came from a file, an option or code."""
        for name, (unit, lo, hi) in LIMITS.items():
            object.__setattr__(self, name, real(getattr(self, name), f"manoeuvre.{name}", unit,
                                                lo, hi))
        if self.deceleration > 0 and self.speed / self.deceleration < self.ramp:
            raise ParameterError(f"manoeuvre.deceleration = {self.deceleration:g} m/s^2: too "
                                 f"high to stop from {self.speed:g} m/s with a {self.ramp:g} s "
                                 f"onset (at most {self.speed / self.ramp:g} m/s^2)")

    def roll_target(self, t):
        """phi_ref(t) (works on floats and CasADi symbols)."""
        return lean_in_profile(t, self.roll, self.start, self.ramp, self.hold)

    @property
    def braking(self) -> bool:
        return self.deceleration > 0

    # The targets read only attributes, so they also work on an object whose fields are CasADi
    # symbols (simulation/integrate.py makes one, so that one compiled integrator serves many runs).
    def acceleration_target(self, t):
        """a_ref(t) = du_ref/dt (m/s^2): -deceleration between two cosine ramps."""
        if not self.braking:
            return 0.0 * t
        return -lean_in_profile(t, self.deceleration, self.brake_start, self.ramp, _plateau(self))

    def speed_target(self, t):
        """u_ref(t) (m/s): the integral of ``acceleration_target`` from ``speed``."""
        if not self.braking:
            return self.speed + 0.0 * t
        r, d = self.ramp, self.deceleration
        t1 = self.brake_start + r + _plateau(self)

        def ramp_integral(x):  # int_0^x of the half-cosine ramp, in units of the ramp time
            x = ca.fmin(ca.fmax(x, 0), 1)
            return x / 2 - ca.sin(math.pi * x) / (2 * math.pi)

        def ramp_area(t0):  # int of the ramp that starts at t0 and then stays at 1
            return r * ramp_integral((t - t0) / r) + ca.fmax(t - t0 - r, 0)

        return ca.fmax(self.speed - d * (ramp_area(self.brake_start) - ramp_area(t1)), 0.0)


def _plateau(m):
    """Time at full deceleration: the two ramps together take off d * ramp."""
    return m.speed / m.deceleration - m.ramp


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
    """The paper's cornering manoeuvre: into ``roll_deg`` in about 1 s, hold 2 s, straighten.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.cornering(speed=15.0, roll_deg=40.0).duration
    5.0
    """
    return Manoeuvre("cornering", speed, math.radians(roll_deg), 0.5, 1.0, 2.0, duration)


def braking(speed: float = 20.0, deceleration: float = 4.0, initial_roll_deg: float = 1.0
            ) -> Manoeuvre:
    """Upright braking from ``speed`` to a standstill, then 3 s at rest; a small initial roll
    makes the lateral dynamics take part (a deceleration of 0 would never stop).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.braking(speed=20.0, deceleration=4.0).duration > 5.0
    True
    """
    deceleration = real(deceleration, "manoeuvre.deceleration", "m/s^2", 0.01,
                        LIMITS["deceleration"][2])
    speed = real(speed, "manoeuvre.speed", "m/s", *LIMITS["speed"][1:])
    ramp = min(0.5, speed / deceleration)
    return Manoeuvre("braking", speed, 0.0, 0.0, ramp, 0.0, 0.5 + speed / deceleration + 3.0,
                     deceleration, 0.5, math.radians(initial_roll_deg))


def standstill_recovery(speed: float = 0.0, initial_roll_deg: float = 5.0,
                        duration: float = 5.0) -> Manoeuvre:
    """From an initial roll at standstill (or walking pace), back upright.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.standstill_recovery(initial_roll_deg=2.0).speed
    0.0
    """
    return Manoeuvre("standstill recovery", speed, 0.0, 0.0, 1.0, 0.0, duration,
                     initial_roll=math.radians(initial_roll_deg))


MANOEUVRES = {"cornering": cornering, "braking": braking,
              "standstill_recovery": standstill_recovery}


def load_manoeuvre(path: str | Path) -> Manoeuvre:
    """A manoeuvre from the ``[manoeuvre]`` table of a TOML file (angles in degrees)."""
    path = Path(path)
    data = read_toml(path, "manoeuvre", f" (named manoeuvres: {', '.join(MANOEUVRES)})")
    table = data.get("manoeuvre")
    if not isinstance(table, dict):
        raise ParameterError(f"manoeuvre '{path}': needs a [manoeuvre] table")
    keys = {f.name for f in fields(Manoeuvre)} - {"roll", "initial_roll"} \
        | {"roll_deg", "initial_roll_deg"}
    unknown = sorted(set(table) - keys)
    if unknown:
        raise ParameterError(f"manoeuvre '{path}': {unknown[0]}: unknown key (allowed: "
                             f"{', '.join(sorted(keys))})")
    values = dict(name=path.stem, roll_deg=0.0, start=0.0, ramp=1.0, hold=0.0) | table
    for key in ("speed", "duration"):
        if key not in values:
            raise ParameterError(f"manoeuvre '{path}': {key}: missing")
    text(values, "name", "manoeuvre.")
    for key, name in _DEGREES.items():   # in degrees in the file: checked before converting
        unit, lo, hi = LIMITS[name]
        values[name] = math.radians(real(values.pop(key, 0.0), f"manoeuvre.{key}", "deg",
                                         round(math.degrees(lo), 2), round(math.degrees(hi), 2)))
    return Manoeuvre(**values)


def resolve_manoeuvre(name_or_path: str) -> Manoeuvre:
    """A named manoeuvre with its defaults, or a TOML file."""
    if name_or_path in MANOEUVRES:
        return MANOEUVRES[name_or_path]()
    return load_manoeuvre(name_or_path)
