"""Gyroscope sizing by robust LMI feasibility: the smallest I_g Omega for which the synthesis of
``robust/synthesis.py`` finds verified gains over a speed/acceleration region within
swing-angle and torque limits from an initial roll.

Bisection on log(I_g Omega) with the rotor scaled by ``vehicle.rotor.rotor_parameters``: each trial
is a full synthesis whose inequalities are re-checked with numpy (``Synthesis.feasible``); a
solver error or a failed re-check counts as infeasible (so the answer errs on the large
side).  The bisection assumes feasibility grows with I_g Omega -- a bigger rotor gives the
same feedback more authority -- and the result carries the verified synthesis at the answer
and the infeasible trial just below it.  The solver's verdicts once broke the assumption
(verified 26 and 50 N m s, "infeasible" 45 N m s, from a state balancing that jumped with the
rotor: ``synthesis._balancing``); on a 19-point grid from 5 to 230 N m s (paper-like vehicle,
5-60 m/s, 20 deg, 100 N m, 2 deg) they are now monotone.  The assumption is still checked:
``probes`` momenta log-spaced between the answer and the interval's top are synthesised too,
and any without verified gains are listed (``not_feasible_above``).  Trials are pure
feasibility problems (``synthesise(feasibility=True)``): only existence matters here.

A passive unit (``PassiveSearch``) has no gains to design: its swing spring and damper are
a fixed feedback T_sigma = -k_s sigma - c_s sigma', so each trial checks a set of springs
(stiffnesses log-spaced over an interval, damping at a fixed ratio of critical for the
trial's rotor, c_s = zeta 2 sqrt(k_s I_d)) and is feasible when one of them is; the answer
carries the spring that made it feasible.

This answers a different question from the OCP sizing (``problems/min_angular_momentum``):
one linear feedback law on the design model, for every initial state in an ellipsoid through
the given roll and every speed history in a region of u > 0, against one trajectory of the
non-linear model at standstill planned with full knowledge of the future.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..stabilisers.passive import critical_damping
from ..vehicle.rotor import with_scaled_rotor
from .region import Region
from .synthesis import Limits, Synthesis, synthesise

__all__ = ["LMISizing", "PassiveSearch", "minimum_momentum_lmi"]


@dataclass(frozen=True)
class PassiveSearch:
    """The springs tried at each I_g Omega of a passive unit's sizing."""

    stiffness: tuple[float, float] = (10.0, 2000.0)   # N m/rad, log-spaced
    points: int = 8
    damping_ratio: float = 1.0                          # of critical, 2 sqrt(k_s I_d)

    def __post_init__(self):
        lo, hi = self.stiffness
        if not 0 < lo < hi:
            raise ParameterError(f"passive.stiffness = {list(self.stiffness)!r} N m/rad: need "
                                 "0 < LOW < HIGH")
        if not 1 <= self.points <= 64:
            raise ParameterError(f"passive.points = {self.points!r}: must be from 1 to 64")
        if not 0 <= self.damping_ratio <= 10:
            raise ParameterError(f"passive.damping_ratio = {self.damping_ratio!r}: must be from "
                                 "0 to 10 (of critical damping)")

    def springs(self, diametral_inertia: float) -> list[tuple[float, float]]:
        """(k_s, c_s) pairs for a rotor of diametral inertia I_d."""
        return [(float(k), self.damping_ratio * critical_damping(float(k), diametral_inertia))
                for k in np.geomspace(*self.stiffness, self.points)]


@dataclass(frozen=True)
class LMISizing:
    """The smallest feasible I_g Omega found, the largest infeasible one, every trial."""

    angular_momentum: float          # N m s, verified feasible (nan: none in the interval)
    infeasible_below: float          # N m s, the largest infeasible trial (nan: none)
    synthesis: Synthesis | None      # at ``angular_momentum``
    trials: tuple[tuple[float, bool, str], ...]
    tolerance: float
    spring: tuple[float, float] | None = None   # passive: (k_s, c_s) at the answer
    not_feasible_above: tuple[float, ...] = ()  # probed momenta above the answer, no gains

    @property
    def found(self) -> bool:
        return self.synthesis is not None


def minimum_momentum_lmi(vehicle, region: Region, limits: Limits, *,
                         bounds=(5.0, 400.0), tolerance: float = 0.02, nodes: int = 5,
                         decay: float = 0.0, passive: PassiveSearch | None = None,
                         probes: int = 3, uncertainty=None, box_pieces: int = 1,
                         progress=lambda text: None) -> LMISizing:
    """Bisect I_g Omega in ``bounds`` (N m s) to a relative ``tolerance`` over ``region``, the gains
    synthesised or (``passive``) a spring searched (see module doc); ``progress(text)``
    after each trial.  With ``uncertainty`` (a box of uncertain fields, not the rotor's) every
    trial's gains or spring must hold for every vehicle of the box (``box_synthesis.py``)."""
    if uncertainty and any(p.field.startswith("gyroscope.") for p in uncertainty.parameters):
        raise ParameterError("uncertain: a gyroscope field cannot be uncertain in a sizing "
                             "(the sizing chooses the rotor)")
    lo, hi = (float(b) for b in bounds)
    if not 0 < lo < hi:
        raise ParameterError(f"bounds = {bounds!r} N m s: need 0 < LOW < HIGH")
    if not 0 < tolerance < 1:
        raise ParameterError(f"tolerance = {tolerance}: must be between 0 and 1 (relative)")
    trials, springs = [], {}   # springs: I_g Omega -> the spring that made it feasible

    def trial(H):
        sized = with_scaled_rotor(vehicle, H)
        candidates = [None] if passive is None else \
            passive.springs(sized.gyroscope.diametral_inertia)
        if springs:  # nearest the stiffness that worked last first: it moves little with H
            k_last = next(reversed(springs.values()))[0]
            candidates.sort(key=lambda spring: abs(math.log(spring[0] / k_last)))
        for spring in candidates:
            syn = synthesise(sized, region, nodes=nodes, decay=decay,
                             limits=limits, passive=spring, feasibility=True,
                             uncertainty=uncertainty, box_pieces=box_pieces)
            if syn.feasible:
                break
        status = syn.status if passive is None else (
            f"k_s = {spring[0]:.4g} N m/rad, c_s = {spring[1]:.4g} N m s/rad" if syn.feasible
            else f"none of {len(candidates)} springs ({syn.status})")
        if syn.feasible and passive is not None:
            springs[H] = spring
        trials.append((H, syn.feasible, status))
        progress(f"I_g Omega = {H:.2f} N m s: {'feasible' if syn.feasible else 'infeasible'}")
        return syn

    best = trial(hi)
    if not best.feasible:
        return LMISizing(math.nan, hi, None, tuple(trials), tolerance)
    top = hi
    low = trial(lo)
    if low.feasible:
        hi, below, best = lo, math.nan, low
    else:
        below = lo
        while hi / lo > 1 + tolerance:
            mid = math.sqrt(lo * hi)
            syn = trial(mid)
            if syn.feasible:
                hi, best = mid, syn
            else:
                lo, below = mid, mid
    answer = hi
    not_feasible = tuple(float(H) for H in np.geomspace(answer, top, probes + 2)[1:-1]
                         if not trial(float(H)).feasible)
    return LMISizing(answer, below, best, tuple(trials), tolerance, springs.get(answer),
                     not_feasible)
