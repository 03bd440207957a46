"""Exact linearisation in straight running: the paper's descriptor form E x' = A(u, a_x) x + B w (eq. 18).

The matrices are Jacobians of the non-linear implicit model r(x, x', w) = 0 at
the straight-running point of speed u and acceleration a_x (the longitudinal
force is the one that produces a_x; frozen time, as in the paper):

    E = dr/dx',   A = -dr/dx,   B = -dr/dw,

restricted to the lateral states, which decouple exactly from X, Y, yaw and u
at that point.  There is no second, hand-written linear model, so the two
cannot disagree.  Two exact changes of variables give the paper's coordinates:
the non-linear model carries the tyres' transient slip s, the paper the lateral
force Y = N C_lambda s (N at the operating point), so tyre columns are divided
and tyre rows multiplied by N C_lambda, which makes E(5,5) = sigma_r as in eq.
(20); and the non-linear model's v is the rear contact point's velocity, the
paper's the velocity of the frame point on the ground under the rear axle,
v_p = v - rho_r w_phi.  In these coordinates the derived matrices have the
paper's zero pattern (no tyre force in the roll row, no roll rate in the tyre
rows, E(1,3) = m h): ``tests/model/test_linearise.py`` checks it.

State order (paper): (v, w_psi, w_phi, w_delta, Y_r, Y_f, phi, delta, w_sigma,
sigma, w_theta, theta), states that the configuration lacks left out; inputs
(T_delta, T_sigma, T_theta).  Evaluation over many speeds is one call of a
CasADi ``map``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from .assembly import Derivation
from .evaluate import evaluate
from .vehicle_model import VehicleModel

__all__ = ["LATERAL_STATES", "LATERAL_INPUTS", "LinearModel", "descriptor_function", "linearise",
           "model_coordinates", "operating_point_function", "straight_running_point"]

# Paper name -> model state it comes from.
LATERAL_STATES = (
    ("lateral_velocity", "lateral_velocity"),
    ("yaw_rate", "yaw_rate"),
    ("roll_rate", "roll_rate"),
    ("steer_rate", "steer_rate"),
    ("rear_lateral_force", "rear_slip"),
    ("front_lateral_force", "front_slip"),
    ("roll", "roll"),
    ("steer", "steer"),
    ("swing_rate", "swing_rate"),
    ("swing", "swing"),
    ("lean_rate", "lean_rate"),
    ("lean", "lean"),
)
LATERAL_INPUTS = ("steer_torque", "swing_torque", "lean_torque")
_RIDER_STATES = ("lean_rate", "lean")


@dataclass(frozen=True)
class LinearModel:
    """Descriptor matrices at a batch of speeds: ``E[i] x' = A[i] x + B[i] w``.

    Arrays have a leading speed axis: ``E``, ``A`` of shape (n, k, k) and ``B``
    of shape (n, k, 3), states ``state_names``, inputs ``input_names`` (SI units:
    m/s, rad/s, N, rad; N m).
    """

    speeds: np.ndarray
    acceleration: float
    E: np.ndarray
    A: np.ndarray
    B: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    vehicle_name: str

    def standard_form(self) -> tuple[np.ndarray, np.ndarray]:
        """(E^-1 A, E^-1 B) for every speed.

        E does not depend on speed (it is the mass matrix of the upright vehicle), so when
        every E of the batch is the same it is factorised once; otherwise one batched solve.
        """
        if np.array_equal(self.E, np.broadcast_to(self.E[0], self.E.shape)):
            inverse = np.linalg.inv(self.E[0])
            return inverse @ self.A, inverse @ self.B
        return np.linalg.solve(self.E, self.A), np.linalg.solve(self.E, self.B)

    def without(self, states: tuple[str, ...]) -> "LinearModel":
        """The model with the given states' rows and columns removed."""
        keep = [i for i, n in enumerate(self.state_names) if n not in states]
        ix = np.ix_(keep, keep)
        return LinearModel(self.speeds, self.acceleration, self.E[:, ix[0], ix[1]],
                           self.A[:, ix[0], ix[1]], self.B[:, keep, :],
                           tuple(self.state_names[i] for i in keep), self.input_names,
                           self.vehicle_name)

    def reduced(self) -> "LinearModel":
        """The control-design model without rider lean (paper section 5: top-left 10x10)."""
        return self.without(_RIDER_STATES)

    def state_space(self, index: int = 0) -> "control.StateSpace":  # noqa: F821
        """``control.StateSpace`` (full state output) at ``speeds[index]``."""
        import control     # here: importing python-control costs about 2 s

        a, b = self.standard_form()
        k = len(self.state_names)
        return control.ss(a[index], b[index], np.eye(k), np.zeros((k, b.shape[2])),
                          states=list(self.state_names), inputs=list(self.input_names),
                          outputs=list(self.state_names))


def straight_running_point(derivation: Derivation, speed, acceleration, p):
    """Symbolic (x0, x0', w0) of straight running at ``speed`` and ``acceleration``.

    The longitudinal force is solved from the speed row of M nu' = h; that row is
    affine in the force (both contacts move at u), so one Newton step from zero
    is exact.  Arguments are SX scalars/vectors.
    """
    names = derivation.state_names
    i_u = names.index("speed")
    x0 = ca.SX.zeros(len(names))
    x0[i_u] = speed
    xdot0 = ca.SX.zeros(len(names))
    xdot0[names.index("X")] = speed
    xdot0[i_u] = acceleration
    force = ca.SX.sym("force")
    r_u = derivation.residual(x0, xdot0, ca.vertcat(0, 0, 0, force), p)[i_u]
    r0 = ca.substitute(r_u, force, 0)
    slope = ca.substitute(ca.jacobian(r_u, force), force, 0)
    w0 = ca.vertcat(0, 0, 0, -r0 / slope)
    return x0, xdot0, w0


@functools.lru_cache(maxsize=None)
def operating_point_function(derivation: Derivation) -> ca.Function:
    """Numeric (x0, x0', w0) as a Function of (speed, acceleration, p)."""
    speed, accel = ca.SX.sym("speed"), ca.SX.sym("acceleration")
    p = ca.SX.sym("p", derivation.residual.size1_in(3))
    return ca.Function("operating_point", [speed, accel, p],
                       list(straight_running_point(derivation, speed, accel, p)),
                       ["speed", "acceleration", "p"], ["x", "xdot", "w"])


@functools.lru_cache(maxsize=None)
def model_coordinates(derivation: Derivation) -> tuple[ca.Function, tuple[str, ...]]:
    """(speed, acceleration, p) -> (E, A, B, T, S) of the lateral states in the model's own
    coordinates (tyre slip s, the contact point's v), T with x_paper = T x_model and S its
    tyre-force scaling (T = V S, V the change to the paper's v).

    The robust analysis (``robust/lpv.py``) works here: the paper's tyre force Y = N C s
    rescales with the normal load N(u, a_x), so the paper's coordinates change along a
    time-varying trajectory while these do not.
    """
    names = derivation.state_names
    present = [(paper, model) for paper, model in LATERAL_STATES if model in names]
    idx = [names.index(model) for _, model in present]
    n, m = len(names), len(derivation.input_names)
    p = ca.SX.sym("p", derivation.residual.size1_in(3))
    x, xdot, w = ca.SX.sym("x", n), ca.SX.sym("xdot", n), ca.SX.sym("w", m)
    r = derivation.residual(x, xdot, w, p)
    jac = ca.Function("descriptor_jacobians", [x, xdot, w, p],
                      [ca.jacobian(r, xdot), -ca.jacobian(r, x), -ca.jacobian(r, w)])
    speed, accel = ca.SX.sym("speed"), ca.SX.sym("acceleration")
    x0, xdot0, w0 = straight_running_point(derivation, speed, accel, p)
    E, A, B = jac(x0, xdot0, w0, p)
    E, A, B = E[idx, idx], A[idx, idx], B[idx, :3]
    # Tyre state: slip s -> lateral force Y = N C_lambda s.
    N = derivation.normal_loads(x0, w0, p)
    pnames = derivation.parameter_names
    scale = ca.SX.ones(len(idx))
    for k, (paper, _) in enumerate(present):
        if paper.endswith("_lateral_force"):
            end = paper.split("_")[0]
            c_l = p[pnames.index(f"{end}_tyre.cornering_stiffness")]
            scale[k] = N[0 if end == "rear" else 1] * c_l
    # The paper's v: the lateral velocity of the rear frame's point on the ground under the
    # rear axle, v_p = v - rho_r w_phi (the model's v is the contact point's, which moves
    # across the crown as the vehicle rolls).
    i_v, i_roll = present.index(("lateral_velocity", "lateral_velocity")), \
        present.index(("roll_rate", "roll_rate"))
    V = ca.SX.eye(len(idx))
    V[i_v, i_roll] = -p[pnames.index("rear_tyre.crown_radius")]
    S = ca.diag(scale)
    fn = ca.Function("model_coordinates", [speed, accel, p],
                     [ca.densify(M) for M in (E, A, B, V @ S, S)],
                     ["speed", "acceleration", "p"], ["E", "A", "B", "T", "S"], {"cse": True})
    return fn, tuple(paper for paper, _ in present)


@functools.lru_cache(maxsize=None)
def descriptor_function(derivation: Derivation) -> tuple[ca.Function, tuple[str, ...]]:
    """(speed, acceleration, p) -> (E, A, B) in the paper's coordinates, and the state names:
    the symbolic graph ``linearise`` maps over speeds, and that sensitivities differentiate."""
    coords, names = model_coordinates(derivation)
    speed, accel = ca.SX.sym("speed"), ca.SX.sym("acceleration")
    p = ca.SX.sym("p", coords.size1_in(2))
    E, A, B, T, S = coords(speed, accel, p)
    # x_paper = T x_model, T = V S: columns by T^-1 = S^-1 V^-1; rows by V^-T S, which makes
    # E(5,5) = sigma_r as in eq. (20) and keeps E symmetric (the v change is a congruence).
    V_inv = ca.solve(T @ ca.inv(S), ca.SX.eye(T.size1()))
    rows, cols = V_inv.T @ S, ca.inv(S) @ V_inv
    E, A, B = rows @ E @ cols, rows @ A @ cols, rows @ B
    fn = ca.Function("lateral", [speed, accel, p], [ca.densify(M) for M in (E, A, B)],
                     ["speed", "acceleration", "p"], ["E", "A", "B"], {"cse": True})
    return fn, names


@functools.lru_cache(maxsize=64)
def _mapped(derivation: Derivation, count: int) -> ca.Function:
    # Speeds are mapped; acceleration and parameters are shared by every evaluation.
    return descriptor_function(derivation)[0].map("lateral_map", "serial", count, [1, 2], [])


def linearise(model: VehicleModel, speeds, acceleration: float = 0.0) -> LinearModel:
    """Descriptor matrices at each speed (m/s) and one longitudinal acceleration (m/s^2).

    Examples
    --------
    >>> import gyrodesign as gd
    >>> model = gd.vehicle_model(gd.load_vehicle("reference"))
    >>> lin = gd.linearise(model, [5.0, 20.0])
    >>> lin.A.shape, lin.state_names[:3]
    ((2, 12, 12), ('lateral_velocity', 'yaw_rate', 'roll_rate'))
    """
    speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
    count = speeds.size
    names = descriptor_function(model.derivation)[1]
    k = len(names)
    E, A, B = evaluate(_mapped(model.derivation, count), speeds, [acceleration], model.p)

    def stack(flat, cols):  # column-major k x (cols count) -> (count, k, cols)
        return flat.reshape(count, cols, k).transpose(0, 2, 1)

    return LinearModel(speeds, float(acceleration), stack(E, k), stack(A, k), stack(B, 3),
                       names, LATERAL_INPUTS, model.vehicle.name)
