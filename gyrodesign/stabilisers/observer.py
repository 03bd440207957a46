"""Output feedback: a steady-state Kalman filter per set-point, scheduled like the gains.

The paper feeds back the full state (sec. 5) and names output feedback as future work.
Here the swing torque acts on an estimate x_hat of the ten controlled states from a
realistic sensor set: an IMU's roll and yaw rates, a steer-angle encoder, the gimbal's
angle encoder and rate.  At each set-point (u_i, a_j) of a gain schedule the observer
gain L_ij is the steady-state Kalman gain (python-control ``lqe``) of the reduced
10-state model in standard form,

    x_hat' = A x_hat + b_sigma T_sigma + L (y - C x_hat),     T_sigma = -K x_hat,

for process noise entering as an unknown rider steer torque and actuator torque error,
plus a small white noise on every state so that the filter never trusts the model
exactly, and white sensor noise of the stated standard deviations.  Between set-points
L is interpolated like K.  The closed loop on the full 12-state model (rider lean free
and unmodelled, as for the gains) is the 22-state system

    [E 0] [x    ]'   [A            -b_sigma K          ] [x    ]
    [0 I] [x_hat]  = [L C_full      A_r - b_r K - L C_r] [x_hat]

whose eigenvalues, by the separation principle, are those of the full-state loop and of
the estimation error when the plant is the design model.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..model import linearise, vehicle_model
from ..model.linearise import LinearModel
from .active import CONTROLLED_STATES, GainSchedule, active_vehicle, interpolate_schedule

__all__ = ["SENSORS", "ObserverSchedule", "design_observer", "observer_closed_loop",
           "process_covariance", "output_matrix"]

# Measured states and their noise standard deviations (SI units): a MEMS IMU's rates, optical
# encoders on the steering and the gimbal, the gimbal rate from its motor drive.
SENSORS = {"yaw_rate": 0.005, "roll_rate": 0.005, "steer": 0.001, "swing_rate": 0.01,
           "swing": 0.001}
# Process noise: unknown rider steer torque (N m), swing actuator torque error (N m), and a white
# noise on every state per unit of its typical magnitude (1 m/s, 1 rad/s, 1 rad, 1 kN).  These are
# the filter's tuning: with 100 times more (10 N m of rider torque) the observer is fast, and so
# sensitive to the rider's lean, which it does not model, that the loop is unstable at standstill
# and above 50 m/s; this slower filter keeps it stable (studies/observer_feedback.toml).
PROCESS = {"steer_torque": 0.1, "swing_torque": 0.02}
STATE_NOISE = 1e-5
_TYPICAL = {"rear_lateral_force": 1e3, "front_lateral_force": 1e3}


@dataclass(frozen=True)
class ObserverSchedule:
    """Kalman gains L (10 states x sensors) at the set-points of a gain schedule."""

    speeds: tuple[float, ...]
    accelerations: tuple[float, ...]
    gains: np.ndarray                      # (n_a, n_u, 10, n_sensors)
    sensors: tuple[str, ...] = tuple(SENSORS)

    def at(self, speed, acceleration=0.0) -> np.ndarray:
        return interpolate_schedule(self.speeds, self.accelerations, self.gains, speed,
                                    acceleration)


def output_matrix(state_names, sensors) -> np.ndarray:
    missing = [s for s in sensors if s not in state_names]
    if missing:
        raise ParameterError(f"observer: sensors {', '.join(missing)} are not states of the model")
    C = np.zeros((len(sensors), len(state_names)))
    for i, s in enumerate(sensors):
        C[i, state_names.index(s)] = 1.0
    return C


def process_covariance(b: np.ndarray, input_names, state_names) -> np.ndarray:
    """W = G Q G^T + noise: the PROCESS inputs through the columns of ``b`` (standard form)
    plus the white state noise; built symmetric (python-control refuses a covariance that is
    asymmetric by round-off)."""
    G = b[:, [input_names.index(name) for name in PROCESS]]
    W = G @ np.diag([PROCESS[name] ** 2 for name in PROCESS]) @ G.T
    W += np.diag([STATE_NOISE * _TYPICAL.get(s, 1.0) for s in state_names]) ** 2
    return 0.5 * (W + W.T)


def design_observer(vehicle, schedule: GainSchedule, speeds=None) -> ObserverSchedule:
    """Steady-state Kalman gains for ``vehicle`` (active) at every set-point of ``schedule``,
    or at ``speeds`` (m/s, increasing) and the schedule's accelerations."""
    import control     # here, not at module level: importing it costs about 2 s

    model = vehicle_model(active_vehicle(vehicle))
    sensors = tuple(SENSORS)
    speeds = tuple(schedule.speeds if speeds is None else (float(u) for u in speeds))
    table = []
    for a_x in schedule.accelerations:
        lin = linearise(model, list(speeds), a_x).reduced()
        a, b = lin.standard_form()
        C = output_matrix(lin.state_names, sensors)
        RN = np.diag([SENSORS[s] ** 2 for s in sensors])
        row = []
        for k in range(lin.speeds.size):
            W = process_covariance(b[k], lin.input_names, lin.state_names)
            L, _, _ = control.lqe(a[k], np.eye(W.shape[0]), C, W, RN)
            row.append(np.asarray(L))
        table.append(row)
    return ObserverSchedule(speeds, schedule.accelerations, np.array(table), sensors)


def observer_closed_loop(lin: LinearModel, schedule: GainSchedule,
                         observer: ObserverSchedule) -> LinearModel:
    """The 22-state loop: the full plant ``lin`` with T_sigma = -K x_hat and the observer."""
    reduced = lin.reduced()
    if reduced.state_names != CONTROLLED_STATES:
        raise ParameterError(f"observer: the model's controlled states are {reduced.state_names}")
    a_r, b_r = reduced.standard_form()
    n, m = len(lin.state_names), len(CONTROLLED_STATES)
    j = lin.input_names.index("swing_torque")
    K = schedule.at(lin.speeds, lin.acceleration)                           # (s, 10)
    L = observer.at(lin.speeds, lin.acceleration)                           # (s, 10, p)
    C_full = output_matrix(lin.state_names, observer.sensors)
    C_r = output_matrix(reduced.state_names, observer.sensors)
    count = lin.speeds.size
    E = np.zeros((count, n + m, n + m))
    A = np.zeros_like(E)
    E[:, :n, :n] = lin.E
    E[:, n:, n:] = np.eye(m)
    A[:, :n, :n] = lin.A
    A[:, :n, n:] = -lin.B[:, :, j:j + 1] * K[:, None, :]
    A[:, n:, :n] = L @ C_full
    A[:, n:, n:] = a_r - b_r[:, :, j:j + 1] * K[:, None, :] - L @ C_r
    B = np.concatenate([lin.B, np.zeros((count, m, lin.B.shape[2]))], axis=1)
    names = lin.state_names + tuple(f"estimated_{s}" for s in CONTROLLED_STATES)
    return dataclasses.replace(lin, E=E, A=A, B=B, state_names=names)
