"""The shared vehicle model: symbolic derivation, numeric evaluation, exact linearisation."""

from .assembly import INPUT_NAMES, Derivation, derive
from .linearise import (LATERAL_INPUTS, LATERAL_STATES, LinearModel, linearise,
                        straight_running_point)
from .vehicle_model import FALLEN_ROLL, SPEED_GAIN, VehicleModel, vehicle_model

__all__ = [
    "FALLEN_ROLL",
    "SPEED_GAIN",
    "INPUT_NAMES",
    "LATERAL_INPUTS",
    "LATERAL_STATES",
    "Derivation",
    "LinearModel",
    "VehicleModel",
    "derive",
    "linearise",
    "straight_running_point",
    "vehicle_model",
]
