"""Counterexamples to a certificate (issue 20, item 3): where no Lyapunov function was found,
a point of the region at which the closed loop is provably not stable -- or none, said so.

Infeasible LMIs show only that no Lyapunov function of the form tried exists.  A
counterexample shows that none of any form can: a trajectory of the region along which the
linear loop does not decay.  The one kind this module looks for is a constant speed: u(t) = u*
inside the speed interval, with a_x = 0 inside the acceleration interval, is a history the
region admits for all time, and along it the loop is the time-invariant E x' = (A(u*) - b K(u*)) x
of the full linearisation (the model itself, not the LPV form).  An eigenvalue lambda of it with
Re lambda > -decay is a solution x(t) = Re(v e^(lambda t)) that does not decay at the rate the
certificate asks for (decay 0: does not decay at all), so no certificate of the region can hold.

The search maximises the largest real part over the speeds of the cells that fail on their own
(over the whole interval when none does): a grid of ``GRID`` speeds per cell, then Brent's
bounded search around the best grid point (in one parameter the largest real part is piecewise
smooth and needs no gradient).  A point is kept only if its real part clears -decay by
``REFUTE_MARGIN`` (relative to |lambda|, so round-off cannot make one) and its eigenpair's
residual is at round-off level: ``Counterexample.recheck`` repeats both from the vehicle and the
schedule alone, as a loaded certificate file does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import linearise, vehicle_model
from ..stabilisers.active import GainSchedule, active_vehicle, closed_loop
from .region import Region
from .uncertainty import vehicle_with

__all__ = ["Counterexample", "find_counterexample", "GRID", "REFUTE_MARGIN"]

GRID = 16               # speeds per cell searched
REFUTE_MARGIN = 1e-6    # Re lambda must exceed -decay by this times (1 + |lambda|)
_RESIDUAL = 1e-8        # |(A - lambda E) v| / (|A| |v|) of an eigenpair that counts


@dataclass(frozen=True)
class Counterexample:
    """A constant speed of the region at which the frozen closed loop does not decay at
    ``decay``: its eigenvalue (1/s) and the residual of its eigenpair."""

    speed: float            # m/s
    acceleration: float     # m/s^2 (0: the speed held)
    eigenvalue: complex     # 1/s
    decay: float            # 1/s, the rate the certificate asked for
    residual: float
    # the vehicle of an uncertain box it was found at: (field, file value) pairs
    parameters: tuple[tuple[str, float], ...] = ()

    def text(self) -> str:
        lam = self.eigenvalue
        rate = "" if self.decay == 0 else f" (the certificate asks for decay at {self.decay:g} 1/s)"
        vehicle = ("" if not self.parameters else " with " + ", ".join(
            f"{name} = {value:.6g}" for name, value in self.parameters))
        return (f"at the constant speed {self.speed:.6g} m/s (a_x = 0){vehicle} the closed "
                f"loop has the eigenvalue {lam.real:+.4g} {'+' if lam.imag >= 0 else '-'} "
                f"{abs(lam.imag):.4g}i 1/s{rate}")

    def to_dict(self) -> dict:
        out = {"speed": self.speed, "acceleration": self.acceleration,
               "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
               "decay": self.decay, "residual": self.residual}
        if self.parameters:
            out["parameters"] = {name: value for name, value in self.parameters}
        return out

    @classmethod
    def from_dict(cls, data: dict) -> "Counterexample":
        re, im = data["eigenvalue"]
        # a table {field: value}, or (field, value) pairs
        parameters = tuple((str(k), float(v)) for k, v in dict(data.get("parameters", {})).items())
        return cls(float(data["speed"]), float(data["acceleration"]), complex(re, im),
                   float(data["decay"]), float(data["residual"]), parameters)

    def recheck(self, vehicle, schedule: GainSchedule) -> bool:
        """The eigenvalue recomputed from ``vehicle`` (at the counterexample's parameters)
        and ``schedule``: it still does not decay at the rate, with an eigenpair of round-off
        residual."""
        if self.parameters:
            vehicle = vehicle_with(vehicle, dict(self.parameters))
        again = _worst(_loop(vehicle), schedule, self.speed)
        return again is not None and _counts(again[0], again[1], self.decay)


def _loop(vehicle):
    return vehicle_model(active_vehicle(vehicle))


def _worst(model, schedule, speed: float):
    """(eigenvalue of largest real part, residual of its eigenpair) of the closed loop frozen
    at ``speed`` with a_x = 0."""
    lin = closed_loop(linearise(model, [speed], 0.0), schedule)
    a = np.linalg.solve(lin.E[0], lin.A[0])
    values, vectors = np.linalg.eig(a)
    k = int(np.argmax(values.real))
    v = vectors[:, k]
    residual = (np.linalg.norm(lin.A[0] @ v - values[k] * (lin.E[0] @ v))
                / max(np.linalg.norm(lin.A[0]) * np.linalg.norm(v), 1e-300))
    return complex(values[k]), float(residual)


def _counts(eigenvalue: complex, residual: float, decay: float) -> bool:
    return (eigenvalue.real + decay > REFUTE_MARGIN * (1.0 + abs(eigenvalue))
            and residual <= _RESIDUAL)


def find_counterexample(vehicle, schedule: GainSchedule, region: Region, cells=(),
                        decay: float = 0.0) -> Counterexample | None:
    """A constant speed of ``region`` where the loop of ``vehicle`` (active) with ``schedule``
    does not decay at ``decay``, searched over ``cells`` ((u_a, u_b, ...) tuples: the cells
    that fail on their own) or the whole speed interval; None when the region holds no
    constant speed (a_x = 0 outside its accelerations) or none was found."""
    low, high = region.acceleration_range
    if not low <= 0.0 <= high:
        return None
    from scipy.optimize import minimize_scalar   # lazy on purpose: 0.5 s of a study's start

    model = _loop(vehicle)
    spans = sorted({(float(c[0]), float(c[1])) for c in cells}) or [region.speed_range]
    best = None
    for ua, ub in spans:
        grid = np.linspace(ua, ub, GRID)
        lin = closed_loop(linearise(model, grid, 0.0), schedule)
        a, _ = lin.standard_form()
        largest = np.linalg.eigvals(a).real.max(axis=1)
        k = int(np.argmax(largest))
        step = grid[1] - grid[0]
        found = minimize_scalar(lambda u: -_worst(model, schedule, u)[0].real,
                                bounds=(max(ua, grid[k] - step), min(ub, grid[k] + step)),
                                method="bounded", options={"xatol": 1e-6 * max(1.0, ub)})
        u = float(found.x) if -found.fun >= largest[k] else float(grid[k])
        eigenvalue, residual = _worst(model, schedule, u)
        if best is None or eigenvalue.real > best[1].real:
            best = (u, eigenvalue, residual)
    u, eigenvalue, residual = best
    if not _counts(eigenvalue, residual, decay):
        return None
    return Counterexample(u, 0.0, eigenvalue, decay, residual)
