"""Where no swing-torque feedback can stabilise: speeds of a torque-free steady turn.

A gyroscope on a swing axis exerts torque on the chassis only while it swings: in the
linear model the chassis rows see the swing through omega_sigma alone (a(2,9), a(3,9)
of eq. 20) and the swing angle sigma enters nowhere when there is no swing spring
(active gimbal, k_s = 0).  Consider an operating point (u, a_x) where the vehicle with
its gyroscope clamped has a zero eigenvalue, i.e. det A_fixed(u, a_x) = 0: a steady
turn x_t (constant roll, steer, yaw rate and tyre forces) that needs no steer torque.
Then for ANY swing-torque state feedback T_sigma = -K x with K_sigma != 0 the state

    x = x_t  with  omega_sigma = 0,  sigma = -(K_rest . x_t) / K_sigma

is an equilibrium of the closed loop (the swing equation holds because T_sigma = 0 and
the chassis rates that drive it vanish; the chassis rows hold because omega_sigma = 0),
so the closed loop has an eigenvalue at zero; with K_sigma = 0 the swing angle itself is
an uncontrolled integrator.  Either way asymptotic stability is impossible at that
point, and near it the slowest closed-loop root is close to zero whatever the gains.

The paper's motorcycle never meets such a point at constant speed (its capsize is stable
over 0.5-80 m/s, Fig. 5a); gyrodesign's reference has its capsize unstable up to about
75 m/s, so it does, and braking moves the points across the speed range.
``tests/analysis/test_steady_turn.py`` checks the statement with random gains.
"""

from __future__ import annotations

import numpy as np

from ..model import linearise, vehicle_model
from ..stabilisers.passive import with_stabiliser

__all__ = ["steady_turn_speeds"]


def steady_turn_speeds(vehicle, speeds, acceleration: float = 0.0, xtol: float = 1e-10
                       ) -> list[float]:
    """Speeds in the range of ``speeds`` (m/s) where the clamped-gyroscope vehicle has a
    torque-free steady turn at ``acceleration`` (m/s^2): sign changes of det A_fixed,
    refined by Brent's method to ``xtol``."""
    model = vehicle_model(with_stabiliser(vehicle, "fixed"))
    grid = np.asarray(speeds, dtype=float)

    def stiffness(u):
        # det A scaled to a continuous, sign-preserving number (det E > 0: the signs agree).
        A = linearise(model, np.atleast_1d(u), acceleration).A
        sign, logdet = np.linalg.slogdet(A)
        return sign * np.exp(logdet / A.shape[-1])

    import scipy.optimize   # lazy on purpose: 0.5 s of every study's start, for this root

    values = stiffness(grid)
    crossings = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) < 0)[0]
    return [float(scipy.optimize.brentq(lambda u: stiffness(u)[0], grid[k], grid[k + 1],
                                        xtol=xtol)) for k in crossings]
