"""The region a certificate or a synthesis speaks of: speeds, accelerations and a jerk bound.

Every trajectory (u(t), a_x(t)) with u' = a_x that stays in ``speed_range`` x
``acceleration_range`` (and, with ``jerk``, has |a_x'| <= J) is covered.  Naming follows the
package's rule: ``speed_range`` is an interval, ``speeds`` (elsewhere) a grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

__all__ = ["Region"]


@dataclass(frozen=True)
class Region:
    """Speed interval (m/s), acceleration interval (m/s^2, u' = a_x) and optional jerk bound
    (m/s^3, |a_x'| <= J).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> print(gd.Region((20.0, 40.0)).text())
    every constant speed in 20-40 m/s (u' = 0)
    >>> gd.Region((5.0, 60.0), (-4.0, 0.0), jerk=2.0).frozen
    False
    >>> gd.Region((40.0, 20.0))
    Traceback (most recent call last):
    ...
    gyrodesign.errors.ParameterError: region.speed_range = (40.0, 20.0) m/s: need 0 < LOW < HIGH, both finite
    """

    speed_range: tuple[float, float]
    acceleration_range: tuple[float, float] = (0.0, 0.0)
    jerk: float | None = None

    def __post_init__(self):
        u, a = _pair(self.speed_range, "speed_range"), _pair(self.acceleration_range,
                                                             "acceleration_range")
        if not (all(map(math.isfinite, u)) and 0 < u[0] < u[1]):
            raise ParameterError(f"region.speed_range = {u} m/s: need 0 < LOW < HIGH, both "
                                 "finite")
        if not (all(map(math.isfinite, a)) and a[0] <= a[1]):
            raise ParameterError(f"region.acceleration_range = {a} m/s^2: need LOW <= HIGH, "
                                 "both finite")
        if self.jerk is not None:
            if not (math.isfinite(self.jerk) and self.jerk >= 0):
                raise ParameterError(f"region.jerk = {self.jerk!r} m/s^3: must be finite and "
                                     ">= 0")
            if a[0] == a[1]:
                raise ParameterError(f"region.jerk = {self.jerk:g} m/s^3: a jerk bound needs "
                                     f"an acceleration interval (LOW < HIGH), not {a}")
        object.__setattr__(self, "speed_range", u)
        object.__setattr__(self, "acceleration_range", a)
        if self.jerk is not None:
            object.__setattr__(self, "jerk", float(self.jerk))

    @property
    def frozen(self) -> bool:
        """Constant speed only (u' = 0 and no jerk bound): every speed is its own
        time-invariant system."""
        return self.acceleration_range == (0.0, 0.0) and self.jerk is None

    def text(self) -> str:
        """The region in words (u' = a_x)."""
        (u0, u1), (a0, a1) = self.speed_range, self.acceleration_range
        if a0 == a1:
            return (f"every constant speed in {u0:g}-{u1:g} m/s (u' = 0)" if a0 == 0 else
                    f"every speed in {u0:g}-{u1:g} m/s with u' = a_x = {a0:g} m/s^2 throughout")
        return f"every speed in {u0:g}-{u1:g} m/s with u' = a_x in [{a0:g}, {a1:g}] m/s^2"


def _pair(value, name: str) -> tuple[float, float]:
    try:
        low, high = value
        return float(low), float(high)
    except (TypeError, ValueError):
        raise ParameterError(f"region.{name} = {value!r}: must be two numbers (LOW, HIGH)") \
            from None
