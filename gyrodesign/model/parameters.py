"""The numeric parameter vector p of the symbolic model, and its symbols.

The model is derived once per *configuration* (which bodies and states exist)
with every number symbolic; a vehicle's numbers enter at evaluation time as
the vector p.  So a sweep over angular momentum or swing stiffness never
re-derives anything.

Names are dotted paths into the :class:`Vehicle` (``rear_tyre.cornering_stiffness``,
``rear_frame.inertia.0.2``); two entries are converted on the way:
``front_frame.inertia`` is always in vehicle axes (rotated from steering axes if
the file says so), the optional non-linear spring scale sigma_0 becomes
``gyroscope.swing_spring_inverse_square`` = 1/sigma_0^2 (0 for a linear spring), and each
tyre's ``aligning_moment`` reading becomes ``TYRE.aligning_from_slip``, 1 for "slip_force"
and 0 for "total_force" (one derivation serves both readings).
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from ..vehicle.parameters import Vehicle

__all__ = ["flatten", "SymbolicParameters", "front_inertia_body_axes"]

# stated value, checked at load time only; the actuator's limits (the simulation's)
_SKIP = {"steering.normal_trail", "gyroscope.max_swing_torque",
         "gyroscope.max_swing_torque_rate", "gyroscope.actuator_time_constant",
         "gyroscope.end_stop", "gyroscope.end_stop_stiffness", "gyroscope.end_stop_damping"}


def front_inertia_body_axes(vehicle: Vehicle) -> np.ndarray:
    """The front frame's inertia tensor in vehicle axes."""
    inertia = np.array(vehicle.front_frame.inertia)
    if vehicle.front_frame.inertia_axes == "body":
        return inertia
    eps = vehicle.steering.caster
    # Columns: steering-aligned axes in vehicle axes (z along the steering axis, downwards).
    axes = np.array([[math.cos(eps), 0.0, math.sin(eps)],
                     [0.0, 1.0, 0.0],
                     [-math.sin(eps), 0.0, math.cos(eps)]])
    return axes @ inertia @ axes.T


def flatten(vehicle: Vehicle) -> dict[str, float]:
    """Ordered name -> value (SI) of every number the model uses."""
    out: dict[str, float] = {}
    _walk(vehicle, "", out)
    for i in range(3):
        for j in range(3):
            out[f"front_frame.inertia.{i}.{j}"] = float(front_inertia_body_axes(vehicle)[i, j])
    for end in ("rear", "front"):   # the reading of the aligning moment, as a 0/1 weight
        tyre = getattr(vehicle, f"{end}_tyre")
        out[f"{end}_tyre.aligning_from_slip"] = float(tyre.aligning_moment == "slip_force")
    if vehicle.gyroscope is not None:
        scale = vehicle.gyroscope.swing_spring_scale
        out["gyroscope.swing_spring_inverse_square"] = 0.0 if scale is None else scale ** -2
    return out


def _walk(obj, prefix: str, out: dict[str, float]) -> None:
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if name in _SKIP or value is None or isinstance(value, str):
            continue
        if dataclasses.is_dataclass(value):
            _walk(value, name + ".", out)
        elif isinstance(value, tuple):
            for i, item in enumerate(value):
                if isinstance(item, tuple):
                    for j, x in enumerate(item):
                        out[f"{name}.{i}.{j}"] = float(x)
                else:
                    out[f"{name}.{i}"] = float(item)
        elif f.name != "swing_spring_scale":
            out[name] = float(value)


class SymbolicParameters:
    """One SX symbol per parameter name; ``P["rear_frame.mass"]`` gives the symbol."""

    def __init__(self, names: list[str]):
        self.names = list(names)
        self.vector = ca.SX.sym("p", len(self.names))
        self._index = {n: i for i, n in enumerate(self.names)}

    def __getitem__(self, name: str) -> ca.SX:
        return self.vector[self._index[name]]

    def position(self, name: str) -> tuple[ca.SX, ca.SX]:
        """(b, h) of a position parameter."""
        return self[f"{name}.0"], self[f"{name}.1"]

    def tensor(self, name: str) -> ca.SX:
        """3x3 symbolic matrix of an inertia tensor parameter."""
        return ca.vertcat(*[ca.horzcat(*[self[f"{name}.{i}.{j}"] for j in range(3)])
                            for i in range(3)])
