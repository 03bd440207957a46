"""Rider model: a proportional-derivative steer torque tracking a roll-angle target (paper sec. 4).

    T_delta = k_p (phi_ref - phi) - k_d phi'

The paper gives no gains.  ``tune_rider`` chooses them from the linear model at the
manoeuvre's speed: over a grid of (k_p, k_d) it keeps the pair whose closed loop has
the fastest slowest root (the largest decay rate of the least damped eigenvalue), so the
choice is a stated rule, not a fit to the paper's curves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis.eig import stacked_eigvals
from ..model import linearise, vehicle_model
from ..model.linearise import LinearModel
from ..stabilisers.active import closed_loop

__all__ = ["RiderGains", "tune_rider", "close_rider_loop"]


@dataclass(frozen=True)
class RiderGains:
    """Roll-tracking PD gains (N m/rad, N m s/rad) and the closed loop's slowest decay rate."""

    proportional: float
    derivative: float
    decay_rate: float


def close_rider_loop(lin: LinearModel, gains: RiderGains) -> LinearModel:
    """The linear model with T_delta = -k_p phi - k_d phi' (target zero)."""
    import dataclasses

    i_roll, i_rate = lin.state_names.index("roll"), lin.state_names.index("roll_rate")
    K = np.zeros(len(lin.state_names))
    K[i_roll], K[i_rate] = gains.proportional, gains.derivative
    A = lin.A - lin.B[:, :, 0:1] * K[None, None, :]
    return dataclasses.replace(lin, A=A)


def tune_rider(vehicle, speed: float, schedule=None) -> RiderGains:
    """PD gains that make the linear closed loop at ``speed`` decay fastest (grid search)."""
    lin = linearise(vehicle_model(vehicle), [speed])
    if schedule is not None:
        lin = closed_loop(lin, schedule)
    a, b = lin.standard_form()
    a, b_steer = a[0], b[0][:, 0]
    i_roll, i_rate = lin.state_names.index("roll"), lin.state_names.index("roll_rate")
    pairs = [(kp, kd) for kp in np.concatenate([-np.logspace(0, 3.5, 36), np.logspace(0, 3.5, 36)])
             for kd in np.concatenate([[0.0], np.logspace(-1, 2.5, 29)]) * np.sign(kp)]
    gains = np.zeros((len(pairs), a.shape[0]))
    gains[:, i_roll] = [kp for kp, _ in pairs]
    gains[:, i_rate] = [kd for _, kd in pairs]
    # Every candidate closed loop a - b k^T in one stack, one threaded eigenvalue call.
    stack = a[None] - b_steer[None, :, None] * gains[:, None, :]
    rates = -stacked_eigvals(stack).real.max(axis=1)
    best = int(np.argmax(rates))  # the first of equal rates, as a sequential search keeps
    return RiderGains(float(pairs[best][0]), float(pairs[best][1]), float(rates[best]))
