"""A vehicle's headline numbers: masses, centre of mass, trail, static loads (for ``vehicle check``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model import vehicle_model
from ..vehicle import geometry
from ..vehicle.parameters import Vehicle

__all__ = ["VehicleSummary", "summarise"]


@dataclass(frozen=True)
class VehicleSummary:
    """Derived quantities of a vehicle in SI units (static loads from the model itself)."""

    name: str
    configuration: tuple[str, ...]
    masses: dict[str, float]
    total_mass: float
    centre_of_mass: tuple[float, float]
    normal_trail: float
    ground_trail: float
    front_mass_offset: float
    static_normal_loads: tuple[float, float]
    angular_momentum: float | None
    states: tuple[str, ...]

    def rows(self) -> list[tuple[str, str]]:
        """(quantity, value with unit) rows for printing."""
        rows = [(f"mass: {k}", f"{m:.3f} kg") for k, m in self.masses.items()]
        rows += [
            ("total mass", f"{self.total_mass:.3f} kg"),
            ("centre of mass [b, h]", f"[{self.centre_of_mass[0]:.4f}, {self.centre_of_mass[1]:.4f}] m"),
            ("mechanical (normal) trail a_n", f"{self.normal_trail * 1e3:.2f} mm"),
            ("ground trail", f"{self.ground_trail * 1e3:.2f} mm"),
            ("front frame CoM ahead of steering axis e_x", f"{self.front_mass_offset * 1e3:.2f} mm"),
            ("static normal load rear / front",
             f"{self.static_normal_loads[0]:.1f} / {self.static_normal_loads[1]:.1f} N"),
            ("configuration", ", ".join(self.configuration)),
            ("states", ", ".join(self.states)),
        ]
        if self.angular_momentum is not None:
            rows.append(("gyroscope angular momentum I_g Omega", f"{self.angular_momentum:.2f} N m s"))
        return rows


def summarise(vehicle: Vehicle) -> VehicleSummary:
    """Masses and geometry from the parameters; static loads from the model at standstill."""
    parts = {"rear frame": (vehicle.rear_frame.mass, vehicle.rear_frame.position),
             "front frame": (vehicle.front_frame.mass, vehicle.front_frame.position),
             "rear wheel": (vehicle.rear_wheel.mass, (0.0, vehicle.rear_wheel.radius)),
             "front wheel": (vehicle.front_wheel.mass,
                             (vehicle.steering.wheelbase, vehicle.front_wheel.radius))}
    if vehicle.rider is not None:
        parts["rider upper body"] = (vehicle.rider.mass, vehicle.rider.position)
    if vehicle.gyroscope is not None:
        parts["gyroscope unit"] = (vehicle.gyroscope.mass, vehicle.gyroscope.position)
    total = vehicle.total_mass
    com = tuple(sum(m * pos[k] for m, pos in parts.values()) / total for k in range(2))
    s, R_f = vehicle.steering, vehicle.front_wheel.radius
    model = vehicle_model(vehicle)
    loads = model.outputs(model.zero_state(0.0), np.zeros(4))["normal_load"]
    return VehicleSummary(
        name=vehicle.name,
        configuration=vehicle.configuration,
        masses={k: m for k, (m, _) in parts.items()},
        total_mass=total,
        centre_of_mass=com,
        normal_trail=geometry.normal_trail(R_f, s.caster, s.fork_offset),
        ground_trail=geometry.ground_trail(R_f, s.caster, s.fork_offset),
        front_mass_offset=geometry.distance_ahead_of_steering_axis(
            *vehicle.front_frame.position, s.wheelbase, R_f, s.caster, s.fork_offset),
        static_normal_loads=(float(loads[0]), float(loads[1])),
        angular_momentum=None if vehicle.gyroscope is None else vehicle.gyroscope.angular_momentum,
        states=model.state_names,
    )
