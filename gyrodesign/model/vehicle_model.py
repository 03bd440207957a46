"""A vehicle bound to its (cached) symbolic derivation: the non-linear model to evaluate."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..vehicle.parameters import Vehicle
from .assembly import Derivation, derive
from .parameters import flatten

__all__ = ["FALLEN_ROLL", "SPEED_GAIN", "VehicleModel", "vehicle_model"]

# |roll| beyond which the vehicle lies on the ground: the end of the model's range, one rule
# for the simulator's "fell" event and the OCPs' roll bound
FALLEN_ROLL = math.radians(60.0)
# 1/s: the bandwidth with which the longitudinal force F_x holds the speed, one rule for the
# simulator's speed law and the OCP plant's
SPEED_GAIN = 1.0


@dataclass(frozen=True)
class VehicleModel:
    """The non-linear model x' = f(x, w) of one vehicle.

    ``x`` is ordered as ``state_names`` (coordinates, speeds, tyre slips) and
    ``w`` as ``input_names``.  The CasADi Functions of ``derivation`` take the
    parameter vector ``p`` as their last argument; the methods here supply it.
    """

    vehicle: Vehicle
    derivation: Derivation
    p: np.ndarray = field(repr=False)

    @property
    def state_names(self) -> tuple[str, ...]:
        return self.derivation.state_names

    @property
    def input_names(self) -> tuple[str, ...]:
        return self.derivation.input_names

    def index(self, state: str) -> int:
        """Position of a named state in x."""
        return self.state_names.index(state)

    def state_derivative(self, x, w) -> np.ndarray:
        """x' = f(x, w) at one point."""
        return np.asarray(self.derivation.state_derivative(x, w, self.p)).ravel()

    def outputs(self, x, w) -> dict[str, np.ndarray]:
        """Named outputs (tyre forces, normal loads, gyroscopic torque, energies, powers)."""
        res = self.derivation.outputs(x=ca.DM(x), w=ca.DM(w), p=self.p)
        return {k: np.asarray(v).squeeze() for k, v in res.items()}

    def zero_state(self, speed: float = 0.0) -> np.ndarray:
        """Upright straight running at ``speed`` (m/s) with every other state zero."""
        x = np.zeros(len(self.state_names))
        x[self.index("speed")] = speed
        return x


def vehicle_model(vehicle: Vehicle) -> VehicleModel:
    """Bind a vehicle to the derivation of its configuration (derived once, then cached).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> model = gd.vehicle_model(gd.load_vehicle("reference"))
    >>> len(model.state_names) > 12
    True
    """
    values = flatten(vehicle)
    derivation = derive(vehicle.configuration, tuple(values))
    return VehicleModel(vehicle, derivation, np.fromiter(values.values(), dtype=float))
