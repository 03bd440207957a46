"""Vehicle parameters: dataclasses, validation, TOML files, shipped sets."""

from .io import dump_vehicle, load_vehicle, parse_vehicle, save_vehicle, shipped_vehicles
from .parameters import (Aerodynamics, Braking, FrontFrame, Gyroscope, RigidBody, Rider,
                         Steering, Tyre, Vehicle, Wheel)

__all__ = [
    "Aerodynamics", "Braking", "FrontFrame", "Gyroscope", "RigidBody", "Rider", "Steering",
    "Tyre", "Vehicle", "Wheel",
    "dump_vehicle", "load_vehicle", "parse_vehicle", "save_vehicle", "shipped_vehicles",
]
