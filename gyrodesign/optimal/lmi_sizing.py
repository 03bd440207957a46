"""Gyroscope sizing by robust LMI feasibility: the smallest I_g Omega for which the synthesis of
``robust/synthesis.py`` finds verified gains over a speed/acceleration region within
swing-angle and torque limits from an initial roll.

Bisection on log(I_g Omega) with the rotor scaled by ``sizing.rotor_parameters``: each trial
is a full synthesis whose inequalities are re-checked with numpy (``Synthesis.feasible``); a
solver error or a failed re-check counts as infeasible (so the answer errs on the large
side).  Feasibility is assumed to grow with I_g Omega -- a bigger rotor gives the same
feedback more authority -- and that is checked where it matters: the result carries the
verified synthesis at the answer and the infeasible trial just below it.

This answers a different question from the OCP sizing (``problems/min_angular_momentum``):
one linear feedback law on the design model, for every initial state in an ellipsoid through
the given roll and every speed history in a region of u > 0, against one trajectory of the
non-linear model at standstill planned with full knowledge of the future.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ..errors import ParameterError
from ..robust.synthesis import Limits, Synthesis, synthesise
from .sizing import rotor_parameters

__all__ = ["LMISizing", "vehicle_with_momentum", "minimum_momentum_lmi"]


@dataclass(frozen=True)
class LMISizing:
    """The smallest feasible I_g Omega found, the largest infeasible one, every trial."""

    angular_momentum: float          # N m s, verified feasible (nan: none in the interval)
    infeasible_below: float          # N m s, the largest infeasible trial (nan: none)
    synthesis: Synthesis | None      # at ``angular_momentum``
    trials: tuple[tuple[float, bool, str], ...]
    tolerance: float

    @property
    def found(self) -> bool:
        return self.synthesis is not None


def vehicle_with_momentum(vehicle, angular_momentum: float):
    """``vehicle`` with its rotor rescaled to ``angular_momentum`` (N m s) by the sizing law."""
    if vehicle.gyroscope is None:
        raise ParameterError(f"vehicle '{vehicle.name}' has no [gyroscope] to size")
    return dataclasses.replace(vehicle, gyroscope=dataclasses.replace(
        vehicle.gyroscope, **rotor_parameters(vehicle.gyroscope, angular_momentum)))


def minimum_momentum_lmi(vehicle, speeds, accelerations, limits: Limits, *,
                         bounds=(5.0, 400.0), tolerance: float = 0.02, nodes: int = 5,
                         decay: float = 0.0, progress=lambda H, ok: None) -> LMISizing:
    """Bisect I_g Omega in ``bounds`` (N m s) to a relative ``tolerance`` (see module doc)."""
    lo, hi = (float(b) for b in bounds)
    if not 0 < lo < hi:
        raise ParameterError(f"bounds = {bounds!r} N m s: need 0 < LOW < HIGH")
    if not 0 < tolerance < 1:
        raise ParameterError(f"tolerance = {tolerance}: must be between 0 and 1 (relative)")
    trials = []

    def trial(H):
        syn = synthesise(vehicle_with_momentum(vehicle, H), speeds, accelerations, nodes=nodes,
                         decay=decay, limits=limits)
        trials.append((H, syn.feasible, syn.status))
        progress(H, syn.feasible)
        return syn

    best = trial(hi)
    if not best.feasible:
        return LMISizing(math.nan, hi, None, tuple(trials), tolerance)
    below = math.nan
    low = trial(lo)
    if low.feasible:
        return LMISizing(lo, math.nan, low, tuple(trials), tolerance)
    below = lo
    while hi / lo > 1 + tolerance:
        mid = math.sqrt(lo * hi)
        syn = trial(mid)
        if syn.feasible:
            hi, best = mid, syn
        else:
            lo, below = mid, mid
    return LMISizing(hi, below, best, tuple(trials), tolerance)
