"""Active stabiliser: gain-scheduled LQR on the swing torque (paper section 5, eqs. 21-22, Table 2).

At each speed set-point u_i the full-state gain K_i of the reduced 10-state
model (rider lean removed, as the rider's lean is not measured) minimises

    J = int phi^2 + q_i sigma^2 + r_i T_sigma^2 dt,          T_sigma = -K x     (eqs. 21-22)

computed by python-control's ``lqr`` on the standard form (E^-1 A, E^-1 B) of
the reduced descriptor model.  Between set-points the gains are interpolated
linearly in speed and clamped outside them.  Closed-loop analysis is always on
the full model: the gains act on its first ten states and not on the lean.

A schedule may also be designed at several longitudinal accelerations a_j (the
same LQR at every (u_i, a_j)); it is then interpolated bilinearly in (u, a_x).
The paper schedules on speed only.  gyrodesign adds the acceleration axis
because on its reference motorcycle the optimal swing-angle gain changes sign
between constant speed and 4 m/s^2 braking (see ``analysis/steady_turn.py``):
no gain that ignores a_x can serve both.

A schedule is a value: it can be saved to and loaded from JSON and evaluated at
any speed (and acceleration); ``table2_schedule`` designs the paper's schedule.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from ..files import atomic_write_text, read_json
from ..model import linearise, vehicle_model
from ..model.linearise import LinearModel
from ..validate import number_array, shown, text
from ..vehicle.parameters import Vehicle

__all__ = ["GainSchedule", "interpolate_schedule", "TABLE2", "DENSE", "BRAKING_ACCELERATIONS", "NAMED_SETPOINTS", "design_schedule", "validated_setpoints",
           "table2_schedule", "named_schedule", "resolve_schedule", "closed_loop", "active_vehicle", "load_schedule"]

# Paper Table 2: set-point speed (m/s), swing-angle weight q, swing-torque weight r.
TABLE2 = ((80.0, 1e6, 1.0), (16.0, 1e6, 1.0), (4.0, 1.0, 1e-3), (0.5, 1.0, 1e-3))

# Ours (same cost structure, set-points chosen by us): Table 2's weights, with set-points every
# 1-2 m/s at walking pace where the gains change fastest, a blend of q between 10 and 16 m/s, and
# every 10 m/s above.  With Table 2's four set-points the interpolated gains leave the capsize
# unstable between about 4.5 and 7.5 m/s on our model.  At standstill r = 1e-2: with r = 1e-3
# the gains are so high that the rider's free lean, absent from the design model, destabilises.
DENSE = (((0.0, 1.0, 1e-2),) + tuple((u, 1.0, 1e-3) for u in (0.5, 1, 2, 3, 4, 5, 6, 7, 8, 10))
         + ((12.0, 1e3, 1.0), (14.0, 1e5, 1.0))
         + tuple((u, 1e6, 1.0) for u in (16, 20, 30, 40, 50, 60, 70, 80)))
# Design accelerations (m/s^2) of the "braking" schedule: DENSE's set-points at every 1 m/s^2
# from 6 m/s^2 braking to 3 m/s^2 acceleration.
BRAKING_ACCELERATIONS = (-6.0, -5.0, -4.0, -3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0)
NAMED_SETPOINTS = {"table2": (TABLE2, (0.0,)), "dense": (DENSE, (0.0,)),
                   "braking": (DENSE, BRAKING_ACCELERATIONS)}

# The largest |gain| a schedule file may hold (N m per unit state): the LQR designs of the
# named schedules reach 3e4 on the reference; 1e308 would make every mode 1e300 1/s.
GAIN_MAX = 1e8

CONTROLLED_STATES = ("lateral_velocity", "yaw_rate", "roll_rate", "steer_rate",
                     "rear_lateral_force", "front_lateral_force", "roll", "steer",
                     "swing_rate", "swing")


@dataclass(frozen=True)
class GainSchedule:
    """Swing-torque gains K (N m per unit state) at increasing set-point speeds u_i, and
    optionally at increasing design accelerations a_j.

    ``gains`` has shape (n_u, 10) for a speed-only schedule (``accelerations == (0.0,)``,
    the paper's kind) or (n_a, n_u, 10), in the order of ``CONTROLLED_STATES``;
    ``weights`` records (q_i, r_i) per speed where the gains came from an LQR design.
    """

    speeds: tuple[float, ...]
    gains: np.ndarray
    weights: tuple[tuple[float, float], ...] = ()
    source: str = ""
    accelerations: tuple[float, ...] = (0.0,)

    def __post_init__(self):
        _check_axis("schedule.speeds", self.speeds, "m/s")
        _check_axis("schedule.accelerations", self.accelerations, "m/s^2")
        n_u, n_a, n_x = len(self.speeds), len(self.accelerations), len(CONTROLLED_STATES)
        gains = np.asarray(self.gains, dtype=float)
        shape = (n_u, n_x) if n_a == 1 else (n_a, n_u, n_x)
        if gains.shape != shape or not np.all(np.isfinite(gains)):
            raise ParameterError(f"schedule.gains: shape {gains.shape}: must be {shape} finite "
                                 "numbers, one row per speed (per acceleration) in the order "
                                 + ", ".join(CONTROLLED_STATES))
        object.__setattr__(self, "gains", gains)
        object.__setattr__(self, "speeds", tuple(float(u) for u in self.speeds))
        object.__setattr__(self, "accelerations", tuple(float(a) for a in self.accelerations))

    @property
    def table(self) -> np.ndarray:
        """Gains as (n_a, n_u, 10) whatever the kind of schedule."""
        return self.gains.reshape(len(self.accelerations), len(self.speeds), -1)

    def at(self, speed, acceleration=0.0) -> np.ndarray:
        """Gains at ``speed`` (scalar or array) and ``acceleration``: linear in speed, then in
        acceleration, clamped outside the set-points."""
        return interpolate_schedule(self.speeds, self.accelerations, self.table, speed,
                                    acceleration)

    def to_dict(self) -> dict:
        return {"speeds": list(self.speeds), "accelerations": list(self.accelerations),
                "states": list(CONTROLLED_STATES), "gains": self.gains.tolist(),
                "weights": [list(w) for w in self.weights], "source": self.source}

    def save(self, path: str | Path) -> Path:
        """Write the schedule as JSON (atomically)."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=1) + "\n")


def interpolate_schedule(speeds, accelerations, table, speed, acceleration=0.0) -> np.ndarray:
    """Rows of ``table`` (n_a, n_u, ...) interpolated linearly in speed, then in acceleration,
    clamped outside the set-points; ``speed`` a scalar or an array (leading axis of the
    result), ``acceleration`` a scalar or an array of the same shape."""
    u = np.atleast_1d(np.asarray(speed, dtype=float))
    trailing = table.shape[2:]
    flat = table.reshape(len(accelerations), len(speeds), -1)
    rows = np.stack([np.stack([np.interp(u, speeds, row[:, j]) for j in range(row.shape[1])],
                              axis=-1) for row in flat])                     # (n_a, m, p)
    if len(accelerations) == 1:
        out = rows[0]
    else:
        axis = np.asarray(accelerations)
        a = np.broadcast_to(np.asarray(acceleration, dtype=float), u.shape)
        k = np.clip(np.searchsorted(axis, a) - 1, 0, axis.size - 2)
        t = np.clip((a - axis[k]) / (axis[k + 1] - axis[k]), 0.0, 1.0)[:, None]
        m = np.arange(u.size)
        out = (1 - t) * rows[k, m] + t * rows[k + 1, m]
    out = out.reshape((u.size,) + trailing)
    return out[0] if np.ndim(speed) == 0 else out


def _check_axis(field: str, values, unit: str) -> None:
    """A schedule axis: at least one finite value, strictly increasing."""
    try:
        axis = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        axis = np.array([np.nan])
    if axis.ndim != 1 or axis.size < 1 or not np.all(np.isfinite(axis)):
        raise ParameterError(f"{field} = {shown(list(values))} {unit}: must be a list of at "
                             "least one finite number")
    if axis.size > 1 and np.any(np.diff(axis) <= 0):
        raise ParameterError(f"{field} = {shown(list(values))} {unit}: must be strictly "
                             "increasing (sorted, no duplicates)")


def load_schedule(path: str | Path) -> GainSchedule:
    """Read a schedule written by :meth:`GainSchedule.save` (validated): anything else, a
    bare list or number, a bool or NaN among the gains, a ragged table, is one line."""
    path = Path(path)
    data = read_json(path, "schedule")
    where = f"schedule '{path}'"
    if not isinstance(data, dict):
        raise ParameterError(f"{where}: must be a JSON object with speeds and gains (as "
                             f"gyrodesign writes it), not {shown(data)}")
    unknown = sorted(set(data) - {"speeds", "accelerations", "states", "gains", "weights",
                                  "source"})
    if unknown:
        raise ParameterError(f"{where}: {unknown[0]}: unknown key")
    missing = [key for key in ("speeds", "gains") if key not in data]
    if missing:
        raise ParameterError(f"{where}: {missing[0]}: missing (needs speeds and gains)")
    if data.get("states", list(CONTROLLED_STATES)) != list(CONTROLLED_STATES):
        raise ParameterError(f"{where}: states must be {', '.join(CONTROLLED_STATES)}")
    try:
        gains = number_array(data["gains"], "schedule.gains", "N m per unit state", -GAIN_MAX,
                             GAIN_MAX)
        weights = number_array(data.get("weights", []), "schedule.weights", "")
        if weights.size and (weights.ndim != 2 or weights.shape[1] != 2):
            raise ParameterError(f"schedule.weights = {shown(data['weights'])}: must be a list "
                                 "of [q, r] pairs")
        return GainSchedule(
            tuple(number_array(data["speeds"], "schedule.speeds", "m/s", 0.0, 200.0).tolist()),
            gains,
            tuple(tuple(w) for w in weights.tolist()), text(data, "source", "schedule.", str(path)),
            tuple(number_array(data.get("accelerations", [0.0]), "schedule.accelerations",
                               "m/s^2", -20.0, 20.0).tolist()))
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def active_vehicle(vehicle: Vehicle) -> Vehicle:
    """The vehicle's gyroscope as an actuated gimbal: swinging, no spring or damper."""
    if vehicle.gyroscope is None:
        raise ParameterError(f"stabiliser = 'active': vehicle '{vehicle.name}' has no [gyroscope] "
                             "table")
    gyro = dataclasses.replace(vehicle.gyroscope, mounting="swinging", swing_stiffness=0.0,
                               swing_damping=0.0, swing_spring_scale=None)
    return dataclasses.replace(vehicle, gyroscope=gyro)


def validated_setpoints(setpoints, acceleration=0.0):
    """The (speed, q, r) set-points sorted by speed and the design accelerations, checked."""
    setpoints = sorted((float(u), float(q), float(r)) for u, q, r in setpoints)
    for u, q, r in setpoints:
        if not (q >= 0 and r > 0):   # NaN fails both
            raise ParameterError(f"set-point at {u:g} m/s: q = {q:g} must be >= 0 and r = {r:g} > 0")
    accelerations = tuple(float(a) for a in np.atleast_1d(acceleration))
    _check_axis("schedule.speeds", tuple(u for u, _, _ in setpoints), "m/s")
    _check_axis("schedule.accelerations", accelerations, "m/s^2")
    return setpoints, accelerations


def design_schedule(vehicle: Vehicle, setpoints, acceleration=0.0,
                    source: str = "") -> GainSchedule:
    """LQR gains at each (speed, q, r) set-point for the active vehicle (eq. 22), designed at
    the longitudinal ``acceleration`` (m/s^2), or at each of several accelerations.

    Examples
    --------
    >>> import gyrodesign as gd
    >>> setpoints = [(10.0, 1.0, 1.0), (30.0, 1.0, 1.0)]          # (u m/s, q, r)
    >>> schedule = gd.design_schedule(gd.load_vehicle("reference"), setpoints)
    >>> schedule.speeds
    (10.0, 30.0)
    """
    import control     # here, not at module level: importing it costs about 2 s

    setpoints, accelerations = validated_setpoints(setpoints, acceleration)
    speeds = tuple(u for u, _, _ in setpoints)
    model = vehicle_model(active_vehicle(vehicle))
    i_roll, i_swing = CONTROLLED_STATES.index("roll"), CONTROLLED_STATES.index("swing")
    table = []
    for a_x in accelerations:
        lin = linearise(model, speeds, a_x).reduced()
        if lin.state_names != CONTROLLED_STATES:
            raise ParameterError(f"active design needs the states {', '.join(CONTROLLED_STATES)}"
                                 f"; vehicle '{vehicle.name}' has {', '.join(lin.state_names)}")
        a, b = lin.standard_form()
        j_swing = lin.input_names.index("swing_torque")
        row = []
        for k, (u, q, r) in enumerate(setpoints):
            Q = np.zeros((10, 10))
            Q[i_roll, i_roll] = 1.0
            Q[i_swing, i_swing] = q
            K, _, _ = control.lqr(a[k], b[k][:, j_swing:j_swing + 1], Q, np.array([[r]]))
            row.append(np.asarray(K)[0])
        table.append(row)
    gains = np.array(table[0]) if len(accelerations) == 1 else np.array(table)
    return GainSchedule(speeds, gains, tuple((q, r) for _, q, r in setpoints), source,
                        accelerations)


def table2_schedule(vehicle: Vehicle) -> GainSchedule:
    """The paper's Table 2 schedule designed for ``vehicle`` (constant speed set-points).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> schedule = gd.table2_schedule(gd.load_vehicle("reference"))
    >>> schedule.source, schedule.gains.shape[-1]
    ('paper Table 2', 10)
    """
    return design_schedule(vehicle, TABLE2, source="paper Table 2")


_SOURCES = {"table2": "paper Table 2 set-points", "dense": "gyrodesign dense set-points",
            "braking": "gyrodesign dense set-points at a_x = -6..3 m/s^2 every 1 m/s^2"}


def named_schedule(vehicle: Vehicle, name: str) -> GainSchedule:
    """``"table2"`` (the paper's set-points), ``"dense"`` (ours) or ``"braking"`` (ours, also
    scheduled on acceleration), designed for ``vehicle``."""
    if name not in NAMED_SETPOINTS:
        raise ParameterError(f"schedule = {shown(name)}: must be one of "
                             f"{', '.join(NAMED_SETPOINTS)} or a JSON file")
    setpoints, accelerations = NAMED_SETPOINTS[name]
    return design_schedule(vehicle, setpoints, accelerations,
                           source=f"{_SOURCES[name]}, LQR on our model")


def resolve_schedule(vehicle: Vehicle, name_or_path: str, base_dir: Path | None = None
                     ) -> GainSchedule:
    """A named schedule (``"table2"``, ``"dense"``, ``"braking"``) designed for ``vehicle``, or a
    JSON file (relative to ``base_dir`` if given).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> gd.resolve_schedule(gd.load_vehicle("reference"), "table2").source
    'paper Table 2 set-points, LQR on our model'
    """
    if name_or_path in NAMED_SETPOINTS:
        return named_schedule(vehicle, name_or_path)
    path = Path(name_or_path) if base_dir is None else Path(base_dir) / name_or_path
    return load_schedule(path)


def closed_loop(lin: LinearModel, schedule: GainSchedule) -> LinearModel:
    """The full model with T_sigma = -K(u) x on the controlled states (A - b_sigma K).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> from gyrodesign.stabilisers.active import active_vehicle
    >>> bike = active_vehicle(gd.load_vehicle("reference"))
    >>> lin = gd.linearise(gd.vehicle_model(bike), [20.0])
    >>> loop = gd.closed_loop(lin, gd.table2_schedule(bike))
    >>> loop.A.shape[0]
    1
    """
    missing = [s for s in CONTROLLED_STATES if s not in lin.state_names]
    if missing:
        raise ParameterError(f"closed loop needs the states {', '.join(missing)} in the model")
    idx = [lin.state_names.index(s) for s in CONTROLLED_STATES]
    j = lin.input_names.index("swing_torque")
    K = np.zeros((lin.speeds.size, len(lin.state_names)))
    K[:, idx] = schedule.at(lin.speeds, lin.acceleration)
    A = lin.A - lin.B[:, :, j:j + 1] * K[:, None, :]
    return dataclasses.replace(lin, A=A)
