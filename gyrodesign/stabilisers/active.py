"""Active stabiliser: gain-scheduled LQR on the swing torque (paper section 5, eqs. 21-22, Table 2).

At each speed set-point u_i the full-state gain K_i of the reduced 10-state
model (rider lean removed, as the rider's lean is not measured) minimises

    J = int phi^2 + q_i sigma^2 + r_i T_sigma^2 dt,          T_sigma = -K x     (eqs. 21-22)

computed by python-control's ``lqr`` on the standard form (E^-1 A, E^-1 B) of
the reduced descriptor model.  Between set-points the gains are interpolated
linearly in speed and clamped outside them.  Closed-loop analysis is always on
the full model: the gains act on its first ten states and not on the lean.

A schedule is a value: it can be saved to and loaded from JSON and evaluated at
any speed; ``table2_schedule`` designs the paper's schedule for a vehicle.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from ..errors import ParameterError
from ..files import atomic_write_text
from ..model import linearise, vehicle_model
from ..model.linearise import LinearModel
from ..vehicle.parameters import Vehicle

__all__ = ["GainSchedule", "TABLE2", "DENSE", "NAMED_SETPOINTS", "design_schedule",
           "table2_schedule", "named_schedule", "resolve_schedule", "closed_loop", "active_vehicle", "load_schedule"]

# Paper Table 2: set-point speed (m/s), swing-angle weight q, swing-torque weight r.
TABLE2 = ((80.0, 1e6, 1.0), (16.0, 1e6, 1.0), (4.0, 1.0, 1e-3), (0.5, 1.0, 1e-3))

# Ours (same cost structure, set-points chosen by us): Table 2's weights, with set-points every
# 1-2 m/s at walking pace where the gains change fastest, a blend of q between 10 and 16 m/s, and
# every 10 m/s above.  With Table 2's four set-points the interpolated gains leave the capsize
# unstable between about 4.5 and 7.5 m/s on our model (and under braking up to 57 m/s).
DENSE = (tuple((u, 1.0, 1e-3) for u in (0.5, 1, 2, 3, 4, 5, 6, 7, 8, 10))
         + ((12.0, 1e3, 1.0), (14.0, 1e5, 1.0))
         + tuple((u, 1e6, 1.0) for u in (16, 20, 30, 40, 50, 60, 70, 80)))
NAMED_SETPOINTS = {"table2": TABLE2, "dense": DENSE}

CONTROLLED_STATES = ("lateral_velocity", "yaw_rate", "roll_rate", "steer_rate",
                     "rear_lateral_force", "front_lateral_force", "roll", "steer",
                     "swing_rate", "swing")


@dataclass(frozen=True)
class GainSchedule:
    """Swing-torque gains K_i (N m per unit state) at increasing set-point speeds u_i.

    ``gains`` has shape (n, 10) in the order of ``CONTROLLED_STATES``;
    ``weights`` records (q_i, r_i) where the gains came from an LQR design.
    """

    speeds: tuple[float, ...]
    gains: np.ndarray
    weights: tuple[tuple[float, float], ...] = ()
    source: str = ""

    def __post_init__(self):
        speeds = np.asarray(self.speeds, dtype=float)
        gains = np.asarray(self.gains, dtype=float)
        if speeds.ndim != 1 or speeds.size < 1 or not np.all(np.isfinite(speeds)):
            raise ParameterError(f"schedule.speeds = {list(self.speeds)} m/s: must be a list of "
                                 "at least one finite speed")
        if speeds.size > 1 and np.any(np.diff(speeds) <= 0):
            raise ParameterError(f"schedule.speeds = {list(self.speeds)} m/s: must be strictly "
                                 "increasing (sorted, no duplicates)")
        if gains.shape != (speeds.size, len(CONTROLLED_STATES)) or not np.all(np.isfinite(gains)):
            raise ParameterError(f"schedule.gains: shape {gains.shape}: must be "
                                 f"({speeds.size}, {len(CONTROLLED_STATES)}) finite numbers, one "
                                 "row per speed in the order " + ", ".join(CONTROLLED_STATES))
        object.__setattr__(self, "gains", gains)

    def at(self, speed) -> np.ndarray:
        """Gains at ``speed`` (scalar or array): linear in speed, clamped outside the set-points."""
        u = np.atleast_1d(np.asarray(speed, dtype=float))
        s = np.asarray(self.speeds)
        out = np.stack([np.interp(u, s, self.gains[:, j]) for j in range(self.gains.shape[1])],
                       axis=-1)
        return out[0] if np.ndim(speed) == 0 else out

    def to_dict(self) -> dict:
        return {"speeds": list(self.speeds), "states": list(CONTROLLED_STATES),
                "gains": self.gains.tolist(), "weights": [list(w) for w in self.weights],
                "source": self.source}

    def save(self, path: str | Path) -> Path:
        """Write the schedule as JSON (atomically)."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")


def load_schedule(path: str | Path) -> GainSchedule:
    """Read a schedule written by :meth:`GainSchedule.save` (validated)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ParameterError(f"schedule '{path}': no such file") from None
    except json.JSONDecodeError as exc:
        raise ParameterError(f"schedule '{path}': not valid JSON: {exc}") from None
    unknown = sorted(set(data) - {"speeds", "states", "gains", "weights", "source"})
    if unknown:
        raise ParameterError(f"schedule '{path}': {unknown[0]}: unknown key")
    if data.get("states", list(CONTROLLED_STATES)) != list(CONTROLLED_STATES):
        raise ParameterError(f"schedule '{path}': states must be {', '.join(CONTROLLED_STATES)}")
    try:
        return GainSchedule(tuple(data["speeds"]), np.asarray(data["gains"], dtype=float),
                            tuple(tuple(w) for w in data.get("weights", ())),
                            data.get("source", str(path)))
    except (KeyError, TypeError, ValueError) as exc:
        if isinstance(exc, ParameterError):
            raise
        raise ParameterError(f"schedule '{path}': needs speeds and gains ({exc})") from None


def active_vehicle(vehicle: Vehicle) -> Vehicle:
    """The vehicle's gyroscope as an actuated gimbal: swinging, no spring or damper."""
    if vehicle.gyroscope is None:
        raise ParameterError(f"stabiliser = 'active': vehicle '{vehicle.name}' has no [gyroscope] "
                             "table")
    gyro = dataclasses.replace(vehicle.gyroscope, mounting="swinging", swing_stiffness=0.0,
                               swing_damping=0.0, swing_spring_scale=None)
    return dataclasses.replace(vehicle, gyroscope=gyro)


def design_schedule(vehicle: Vehicle, setpoints, acceleration: float = 0.0,
                    source: str = "") -> GainSchedule:
    """LQR gains at each (speed, q, r) set-point for the active vehicle (eq. 22)."""
    setpoints = sorted((float(u), float(q), float(r)) for u, q, r in setpoints)
    for u, q, r in setpoints:
        if q < 0 or r <= 0:
            raise ParameterError(f"set-point at {u:g} m/s: q = {q:g} must be >= 0 and r = {r:g} > 0")
    model = vehicle_model(active_vehicle(vehicle))
    lin = linearise(model, [u for u, _, _ in setpoints], acceleration).reduced()
    if lin.state_names != CONTROLLED_STATES:
        raise ParameterError(f"active design needs the states {', '.join(CONTROLLED_STATES)}; "
                             f"vehicle '{vehicle.name}' has {', '.join(lin.state_names)}")
    a, b = lin.standard_form()
    i_roll, i_swing = CONTROLLED_STATES.index("roll"), CONTROLLED_STATES.index("swing")
    j_swing = lin.input_names.index("swing_torque")
    gains = []
    for k, (u, q, r) in enumerate(setpoints):
        Q = np.zeros((10, 10))
        Q[i_roll, i_roll] = 1.0
        Q[i_swing, i_swing] = q
        K, _, _ = control.lqr(a[k], b[k][:, j_swing:j_swing + 1], Q, np.array([[r]]))
        gains.append(np.asarray(K)[0])
    return GainSchedule(tuple(u for u, _, _ in setpoints), np.array(gains),
                        tuple((q, r) for _, q, r in setpoints), source)


def table2_schedule(vehicle: Vehicle) -> GainSchedule:
    """The paper's Table 2 schedule designed for ``vehicle`` (constant speed set-points)."""
    return design_schedule(vehicle, TABLE2, source="paper Table 2")


def named_schedule(vehicle: Vehicle, name: str) -> GainSchedule:
    """``"table2"`` (the paper's set-points) or ``"dense"`` (ours), designed for ``vehicle``."""
    if name not in NAMED_SETPOINTS:
        raise ParameterError(f"schedule = {name!r}: must be one of {', '.join(NAMED_SETPOINTS)} "
                             "or a JSON file")
    source = "paper Table 2 set-points" if name == "table2" else "gyrodesign dense set-points"
    return design_schedule(vehicle, NAMED_SETPOINTS[name], source=f"{source}, LQR on our model")


def resolve_schedule(vehicle: Vehicle, name_or_path: str, base_dir: Path | None = None
                     ) -> GainSchedule:
    """A named schedule (``"table2"``, ``"dense"``) designed for ``vehicle``, or a JSON file
    (relative to ``base_dir`` if given)."""
    if name_or_path in NAMED_SETPOINTS:
        return named_schedule(vehicle, name_or_path)
    path = Path(name_or_path) if base_dir is None else Path(base_dir) / name_or_path
    return load_schedule(path)


def closed_loop(lin: LinearModel, schedule: GainSchedule) -> LinearModel:
    """The full model with T_sigma = -K(u) x on the controlled states (A - b_sigma K)."""
    missing = [s for s in CONTROLLED_STATES if s not in lin.state_names]
    if missing:
        raise ParameterError(f"closed loop needs the states {', '.join(missing)} in the model")
    idx = [lin.state_names.index(s) for s in CONTROLLED_STATES]
    j = lin.input_names.index("swing_torque")
    K = np.zeros((lin.speeds.size, len(lin.state_names)))
    K[:, idx] = schedule.at(lin.speeds)
    A = lin.A - lin.B[:, :, j:j + 1] * K[:, None, :]
    return dataclasses.replace(lin, A=A)
