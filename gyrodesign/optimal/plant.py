"""The vehicle as an optimal-control plant: the shared model in implicit form with its inputs split.

An OCP does not integrate ``x' = f(x, w)``: it imposes the model's implicit residual
``r(x, x', w, p) = 0`` (``model/assembly.py``: kinematics, ``M(q) nu' = h``, tyre
relaxation) at its collocation points, so no symbolic mass-matrix inverse enters the NLP
(the residual's Lagrangian Hessian has 2.3x fewer operations than the explicit f's).

Of the four inputs w = (T_delta, T_sigma, T_theta, F_x) some are decided by the optimiser
or given as known profiles (``controls``) and the rest follow stated laws:

- steer: decided, or held by the rider's arms, T_delta = -k_delta delta - c_delta delta';
- longitudinal force: holds the initial speed (drag plus m k (u_0 - u)), as in ``simulate``;
- rider lean torque: zero (lock the lean in the vehicle file for a rigid rider).

The position X, Y and the yaw angle are cyclic: no other equation depends on them, so
they are left out of the OCP (``reduced_states``) and checked to be so symbolically.

Design variables enter through the parameter vector: ``angular_momentum`` (I_g Omega,
N m s) rescales the rotor by the rotor-scaling law of ``vehicle/rotor.py``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..errors import ParameterError
from ..model import SPEED_GAIN, vehicle_model
from ..model.vehicle_model import VehicleModel
from ..vehicle.rotor import rotor_parameters
from . import sizing

__all__ = ["Plant", "SteerLaw", "plant", "total_mass", "CYCLIC_STATES", "CONTROLS"]

CYCLIC_STATES = ("X", "Y", "yaw")
# inputs an OCP may decide (or fix to a known profile, ``OptimalControlProblem.known``);
# the others follow the laws of the module doc
CONTROLS = ("swing_torque", "steer_torque", "longitudinal_force", "lean_torque")


@dataclass(frozen=True)
class SteerLaw:
    """The rider's arms on the bars: T_delta = -stiffness delta - damping delta'."""

    stiffness: float  # N m/rad
    damping: float    # N m s/rad


@dataclass(frozen=True)
class Plant:
    """Implicit dynamics r(x, x', c, d) = 0 of the reduced state, controls c, design d."""

    model: VehicleModel
    state_names: tuple[str, ...]
    control_names: tuple[str, ...]
    design_names: tuple[str, ...]
    residual: ca.Function       # (x, xdot, c, d) -> r, SX, rows in state order
    derivative: ca.Function     # (x, c, d) -> x', the explicit form (guess, replay)
    jacobians: ca.Function      # (x, xdot, c, d) -> (dr/dx', dr/dx, dr/dc), built once
    parameters: ca.Function     # d -> p, the model's parameter vector
    reference_state: np.ndarray = field(repr=False)  # upright at the initial speed
    steer: SteerLaw | None = None
    speed: float = 0.0

    def index(self, name: str) -> int:
        return self.state_names.index(name)


def plant(vehicle, *, controls=("swing_torque",), steer: SteerLaw | None = None,
          speed: float = 0.0, design=()) -> Plant:
    """The OCP plant of ``vehicle`` at initial ``speed`` (m/s), held by the laws above."""
    for name in controls:
        if name not in CONTROLS:
            raise ParameterError(f"controls: '{name}' is not a control; allowed: "
                                 f"{', '.join(CONTROLS)}")
    if "steer_torque" in controls and steer is not None:
        raise ParameterError("steer: the steer torque is a control, so no steer law applies")
    if "swing_torque" in controls and vehicle.gyroscope is None:
        raise ParameterError(f"controls: vehicle '{vehicle.name}' has no gyroscope to swing")
    for name in design:
        if name not in sizing.DESIGN_VARIABLES:
            raise ParameterError(f"design: '{name}' is not a design variable; allowed: "
                                 f"{', '.join(sizing.DESIGN_VARIABLES)}")
    model = vehicle_model(vehicle)
    return _build(model, tuple(controls), steer, float(speed), tuple(design))


def _build(model: VehicleModel, controls, steer, speed, design) -> Plant:
    derivation = model.derivation
    names = derivation.state_names
    keep = [i for i, n in enumerate(names) if n not in CYCLIC_STATES]
    reduced = tuple(names[i] for i in keep)
    x, xdot = ca.SX.sym("x", len(keep)), ca.SX.sym("xdot", len(keep))
    c, d = ca.SX.sym("c", len(controls)), ca.SX.sym("d", len(design))
    full, full_dot = _embed(x, keep, len(names)), _embed(xdot, keep, len(names))
    p = _parameters(model, design, d)
    idx = {n: i for i, n in enumerate(reduced)}
    out = derivation.outputs(x=full, w=ca.SX.zeros(4), p=p)
    mass = _total_mass(model, p)
    law = {
        "steer_torque": (0 if steer is None else
                         -steer.stiffness * x[idx["steer"]] - steer.damping * x[idx["steer_rate"]]),
        "swing_torque": 0,
        "lean_torque": 0,
        "longitudinal_force": out["drag"] + mass * SPEED_GAIN * (speed - x[idx["speed"]]),
    }
    for k, name in enumerate(controls):
        law[name] = c[k]
    w = ca.vertcat(*[law[n] for n in derivation.input_names])
    r = derivation.residual(full, full_dot, w, p)
    _check_cyclic(derivation, tuple(model.p), tuple(keep))
    residual = ca.Function("plant_residual", [x, xdot, c, d], [r[keep]],
                           ["x", "xdot", "c", "d"], ["r"])
    rows = r[keep]
    jacobians = ca.Function("plant_jacobians", [x, xdot, c, d],
                            [ca.jacobian(rows, xdot), ca.jacobian(rows, x), ca.jacobian(rows, c)])
    xdot_explicit = derivation.state_derivative(full, w, p)[keep]
    derivative = ca.Function("plant_derivative", [x, c, d], [xdot_explicit],
                             ["x", "c", "d"], ["xdot"])
    parameters = ca.Function("plant_parameters", [d], [p], ["d"], ["p"])
    reference = model.zero_state(speed)[keep]
    return Plant(model, reduced, controls, design, residual, derivative, jacobians, parameters,
                 reference, steer, speed)


def _embed(x, keep, n):
    full = ca.SX.zeros(n)
    for j, i in enumerate(keep):
        full[i] = x[j]
    return full


@functools.lru_cache(maxsize=None)
def _check_cyclic(derivation, p: tuple, keep: tuple) -> None:
    """The kept rows must not change with the dropped coordinates (flat, uniform ground).

    Kane's equations carry X, Y and yaw syntactically (positions and the yaw frame), so
    the invariance is checked numerically at random states, inputs and coordinates.
    """
    rng = np.random.default_rng(0)
    n = len(derivation.state_names)
    dropped = [i for i in range(n) if i not in keep]
    for _ in range(3):
        x, xdot, w = rng.normal(size=n) * 0.3, rng.normal(size=n), rng.normal(size=4) * 10
        x[derivation.state_names.index("speed")] += 10.0
        moved = x.copy()
        moved[dropped] = rng.normal(size=len(dropped)) * 5
        r0, r1 = (np.asarray(derivation.residual(v, xdot, w, p)).ravel()[list(keep)]
                  for v in (x, moved))
        if np.abs(r1 - r0).max() > 1e-9 * max(1.0, np.abs(r0).max()):
            raise AssertionError("the dynamics change with X, Y or yaw: they are not cyclic")


def _parameters(model: VehicleModel, design, d) -> ca.SX:
    p = ca.SX(ca.DM(model.p))
    if "angular_momentum" in design:
        names = model.derivation.parameter_names
        momentum = d[design.index("angular_momentum")]
        for key, value in rotor_parameters(model.vehicle.gyroscope, momentum).items():
            p[names.index(f"gyroscope.{key}")] = value
    return p


def total_mass(p: Plant, design=()) -> float:
    """The vehicle's whole mass (kg) with the design values ``design``."""
    return float(_total_mass(p.model, p.parameters(list(design))))


def _total_mass(model: VehicleModel, p) -> ca.SX:
    names = model.derivation.parameter_names
    keys = [k for k in names if k.endswith(".mass")]
    return sum(p[names.index(k)] for k in keys)
