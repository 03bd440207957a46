"""Design maps: worst-case damping over a speed range across two design parameters.

Beyond the paper, which varies one parameter at a time (Figs. 5-6).  At each
point of a grid of two vehicle fields (e.g. angular momentum x swing
stiffness) the vehicle is linearised at every speed of the range and the
*least damping ratio* of all its eigenvalues is recorded (structurally zero
eigenvalues, such as a free swing angle, excluded; by default only the
oscillatory modes): positive means every such mode decays at every speed.  The model is derived once; each point only changes the
parameter vector.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..files import csv_text
from ..model import linearise, vehicle_model
from ..vehicle.parameters import Vehicle
from .eig import stacked_eigvals

__all__ = ["DesignMap", "design_map", "oscillatory", "spectrum", "worst_damping"]

_NEUTRAL = 1e-6
_OSCILLATORY_HZ = 0.05


@dataclass(frozen=True)
class DesignMap:
    """Least damping ratio (and largest real part) on an (x, y) grid of two vehicle fields."""

    x_field: str
    y_field: str
    x: np.ndarray
    y: np.ndarray
    speeds: np.ndarray
    worst_damping: np.ndarray   # (len(y), len(x))
    worst_real: np.ndarray      # (len(y), len(x)), 1/s
    modes: str = "oscillatory"

    @property
    def stable(self) -> np.ndarray:
        return self.worst_real < 0

    def to_csv(self) -> str:
        xx, yy = np.meshgrid(self.x, self.y)  # row-major: y outer, x inner
        return csv_text({self.x_field: xx.ravel(), self.y_field: yy.ravel(),
                         "worst_damping_ratio": self.worst_damping.ravel(),
                         "worst_real_part_per_s": self.worst_real.ravel()})


def spectrum(vehicle: Vehicle, speeds) -> np.ndarray:
    """Every eigenvalue at all ``speeds`` but the structurally zero ones (a free swing angle)."""
    a, _ = linearise(vehicle_model(vehicle), speeds).standard_form()
    ev = stacked_eigvals(a)
    return ev[np.abs(ev) > _NEUTRAL]


def oscillatory(ev: np.ndarray) -> np.ndarray:
    """The mask of the oscillatory eigenvalues (above 0.05 Hz)."""
    return np.abs(ev.imag) > 2 * np.pi * _OSCILLATORY_HZ


def worst_damping(vehicle: Vehicle, speeds, oscillatory_only: bool = True,
                  ev: np.ndarray | None = None) -> tuple[float, float]:
    """(least damping ratio, largest real part) over the eigenvalues at all ``speeds``
    (``ev``: that ``spectrum``, computed already).

    ``oscillatory_only`` counts only oscillatory modes (above 0.05 Hz: weave, wobble, swing
    nutation...): the slow real capsize root, which a rider controls, then does not hide
    what the stabiliser does to the oscillations.
    """
    ev = spectrum(vehicle, speeds) if ev is None else ev
    if oscillatory_only:
        ev = ev[oscillatory(ev)]
    zeta = -ev.real / np.abs(ev)
    return float(zeta.min()), float(ev.real.max())


def design_map(make_vehicle, x_field: str, x, y_field: str, y, speeds,
               oscillatory_only: bool = True, progress=lambda text: None) -> DesignMap:
    """Evaluate ``make_vehicle(xv, yv)`` on the grid; ``progress(text)`` after each row."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    zeta = np.empty((y.size, x.size))
    real = np.empty_like(zeta)
    for j, yv in enumerate(y):
        for i, xv in enumerate(x):
            zeta[j, i], real[j, i] = worst_damping(make_vehicle(xv, yv), speeds, oscillatory_only)
        progress(f"row {j + 1} of {len(y)}")
    return DesignMap(x_field, y_field, x, y, np.asarray(speeds, float), zeta, real,
                     "oscillatory" if oscillatory_only else "all")
