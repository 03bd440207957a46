"""An optimal-control problem stated apart from its transcription (``transcription.py``).

    minimise   (1/T) integral sum_i w_i (q_i / s_i)^2 dt  +  sum_j v_j d_j / s_j
                 +  sum_k u_k x_k(T) / s_k
    subject to r(x, x', c, d) = 0                 (the plant, ``plant.py``)
               x(0) = x_0(d),  x_k(T) = x_k,T      (named initial and final conditions)
               r(x(T), 0, c(T), d) = 0            (optionally: the end is an equilibrium)
               lower_l <= q_l(t) <= upper_l        (named limits on states and controls)
               d_lower <= d <= d_upper             (design variables, ``sizing.DESIGN_VARIABLES``)

q are states or controls by name, s their scales (a limit's bound when there is one);
the effort term is normalised by the horizon T so that its size does not depend on it.
Controls named in ``known`` are not decided: they follow a given ``Pulse`` (a disturbance
such as the rider shifting his weight), averaged over each interval (controls are
constant on each interval).  The horizon is a design variable too when ``design`` holds
one named ``duration`` (s; ``duration`` is then its guess): minimum-time problems put a
weight on it.  A ``steady_end`` asks the final state to be an equilibrium of the plant
under the last control (for a cornering problem: a steady turn, not a roll reached in
passing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError
from .plant import Plant

__all__ = ["Limit", "Pulse", "DesignVariable", "OptimalControlProblem", "default_scale"]


@dataclass(frozen=True)
class Limit:
    """lower <= quantity <= upper for all t; ``unit`` and ``label`` are for messages.

    A ``relaxable`` limit is a design limit the diagnosis of an infeasible problem may
    relax; the others (the model's range of validity) stay hard.
    """

    quantity: str
    lower: float
    upper: float
    unit: str
    label: str
    relaxable: bool = True

    @property
    def scale(self) -> float:
        return max(abs(self.lower), abs(self.upper))


@dataclass(frozen=True)
class Pulse:
    """A known input: ``amplitude`` from ``start`` (s) for ``length`` s, zero elsewhere."""

    amplitude: float
    start: float
    length: float

    def averages(self, edges: np.ndarray) -> np.ndarray:
        """Its mean over each interval between consecutive ``edges`` (s): exact."""
        edges = np.asarray(edges, dtype=float)
        overlap = np.clip(np.minimum(edges[1:], self.start + self.length)
                          - np.maximum(edges[:-1], self.start), 0.0, None)
        return self.amplitude * overlap / np.diff(edges)


@dataclass(frozen=True)
class DesignVariable:
    """A constant decided by the optimiser (``initial_roll`` rad, ``angular_momentum`` N m s)."""

    name: str
    lower: float
    upper: float
    guess: float
    unit: str

    @property
    def scale(self) -> float:
        return max(abs(self.lower), abs(self.upper))


@dataclass(frozen=True)
class OptimalControlProblem:
    """A plant, a horizon, boundary conditions, limits and an objective (see module doc)."""

    name: str
    plant: Plant
    duration: float
    initial: dict[str, float]
    final: dict[str, float]
    limits: tuple[Limit, ...]
    effort: dict[str, float]
    design: tuple[DesignVariable, ...] = ()
    design_objective: dict[str, float] = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    steady_end: bool = False
    final_objective: dict[str, float] = field(default_factory=dict)   # u_k, by state
    known: dict[str, Pulse] = field(default_factory=dict)   # controls given, not decided

    def __post_init__(self):
        names = self.plant.state_names + self.plant.control_names
        for where, keys in (("initial", self.initial), ("final", self.final),
                            ("final_objective", self.final_objective),
                            ("effort", self.effort),
                            ("limits", [lim.quantity for lim in self.limits])):
            for key in keys:
                if key not in names:
                    raise ParameterError(f"{where}: '{key}' is not a state or control of the "
                                         f"plant; allowed: {', '.join(names)}")
        for lim in self.limits:
            if not lim.lower < lim.upper:
                raise ParameterError(f"limits.{lim.label} = [{lim.lower}, {lim.upper}] {lim.unit}:"
                                     " lower must be below upper")
        for key in self.known:
            if key not in self.plant.control_names:
                raise ParameterError(f"known: '{key}' is not a control of the plant; allowed: "
                                     f"{', '.join(self.plant.control_names)}")
        if self.known and self.free_duration is not None:
            raise ParameterError("known: a known input needs a fixed horizon")
        if self.plant.design_names != tuple(d.name for d in self.design if d.name != "duration"):
            raise ParameterError("design variables of the problem and its plant differ")
        if not self.duration > 0:
            raise ParameterError(f"duration = {self.duration} s: must be > 0")

    @property
    def plant_design(self) -> list[int]:
        """Indices of the design variables the plant takes (all but the horizon)."""
        return [k for k, d in enumerate(self.design) if d.name != "duration"]

    @property
    def free_duration(self) -> int | None:
        """Index of the horizon among the design variables, None when it is fixed."""
        return next((k for k, d in enumerate(self.design) if d.name == "duration"), None)

    def known_controls(self, intervals: int) -> dict[str, np.ndarray]:
        """Each known control's value on each of ``intervals`` equal intervals."""
        edges = np.linspace(0.0, self.duration, intervals + 1)
        return {k: pulse.averages(edges) for k, pulse in self.known.items()}

    def limit(self, quantity: str) -> Limit | None:
        return next((lim for lim in self.limits if lim.quantity == quantity), None)

    def scale(self, quantity: str) -> float:
        """The size the transcription divides ``quantity`` by: the initial roll for the roll,
        else the quantity's limit, else a default."""
        if quantity == "roll":
            return max(abs(self.initial.get("roll", 0.0)), abs(self.final.get("roll", 0.0)),
                       math.radians(1.0),
                       *(d.scale for d in self.design if d.name == "initial_roll"))
        lim = self.limit(quantity)
        return default_scale(quantity, self.plant.speed) if lim is None else lim.scale

    def initial_state(self, design_values=None) -> np.ndarray:
        """x_0 as numbers (with ``design_values`` for a designed initial roll)."""
        x0 = np.array(self.plant.reference_state, dtype=float)
        for key, value in self.initial.items():
            x0[self.plant.index(key)] = value
        for k, dv in enumerate(self.design):
            if dv.name == "initial_roll":
                x0[self.plant.index("roll")] = dv.guess if design_values is None else design_values[k]
        return x0


def default_scale(quantity: str, speed: float) -> float:
    """Typical magnitudes of the model's states (rad, m/s, rad/s; slips are angles)."""
    if quantity == "speed":
        return max(speed, 1.0)
    if quantity.endswith("_slip"):
        return 0.01
    if quantity in ("steer", "lean", "yaw"):
        return 0.05
    if quantity == "lateral_velocity":
        return 0.1
    if quantity.endswith("_rate"):
        return 1.0
    return 1.0
