"""Steady cornering: steer torque per unit roll angle against speed (paper Fig. 12).

It is the reciprocal of the static gain of the steer-torque -> roll-angle
response, 1 / G(0) with G(0) = e_roll^T (-A)^-1 b_steer: the torque a rider holds
in a steady turn of small roll angle.  The linear model has no yaw angle or
lateral position, so a steady turn (constant yaw rate) is one of its equilibria.
With a freely precessing gyroscope (k_s = 0) there is none, the swing drifts
in a steady turn, and the ratio is reported as NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..files import csv_text
from ..model.linearise import LinearModel

__all__ = ["CorneringRatio", "steer_torque_per_roll"]


@dataclass(frozen=True)
class CorneringRatio:
    """Steer torque per roll angle (N m/rad) at each speed; NaN where no steady turn exists."""

    vehicle_name: str
    speeds: np.ndarray
    torque_per_roll: np.ndarray

    def to_csv(self) -> str:
        return csv_text({"speed_m_per_s": self.speeds,
                         "steer_torque_per_roll_N_m_per_rad": self.torque_per_roll})


def steer_torque_per_roll(lin: LinearModel) -> CorneringRatio:
    """1 / G_{T_delta -> phi}(0) at every speed of ``lin``."""
    i_roll = lin.state_names.index("roll")
    j_steer = lin.input_names.index("steer_torque")
    out = np.full(lin.speeds.size, np.nan)
    for i in range(lin.speeds.size):
        a = lin.A[i]
        if np.linalg.cond(a) > 1e12:
            continue
        x = np.linalg.solve(-a, lin.B[i][:, j_steer])
        out[i] = 1.0 / x[i_roll]
    return CorneringRatio(lin.vehicle_name, lin.speeds, out)
