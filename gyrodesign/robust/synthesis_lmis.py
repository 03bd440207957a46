"""The inequalities of the LMI synthesis (``synthesis.py``) on one region, as data: the design
model in balanced coordinates, its Bernstein cells, the unknowns Q(u), Y(u) at the speed
nodes, the decrease condition's blocks, the limits' constraints, and their re-check with
numpy (the derivation is in ``synthesis.py``'s module text).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..stabilisers.active import CONTROLLED_STATES, GainSchedule, active_vehicle
from ..vehicle.overrides import with_rider_lean
from .bernstein import elevate
from .lpv import closed_loop_cells, closed_loop_matrix, lpv_form
from .lyapunov import Cell, lmi_blocks
from .region import Region
from .unknowns import Unknowns

__all__ = ["Limits", "SynthesisLMIs", "balanced_start", "bordered", "passive_gain"]


@dataclass(frozen=True)
class Limits:
    """What the synthesised loop must respect for every initial roll up to ``initial_roll``."""

    swing_angle: float | None = None        # sigma_max, rad
    swing_torque: float | None = None       # T_max, N m
    initial_roll: float = 0.0               # phi_0, rad
    disturbance: str | None = None          # an input of the model, e.g. "steer_torque"
    disturbance_to_swing: float | None = None   # gamma: |sigma| <= gamma ||w||_2, rad/(N m s^0.5)

    def __post_init__(self):
        for name, value, unit in (("swing_angle", self.swing_angle, "rad"),
                                  ("swing_torque", self.swing_torque, "N m")):
            if value is not None and not value > 0:
                raise ParameterError(f"limits.{name} = {value!r} {unit}: must be > 0")
        if not 0 <= self.initial_roll < 1.5:
            raise ParameterError(f"limits.initial_roll = {self.initial_roll!r} rad: must be "
                                 "from 0 to 1.5 rad")
        if (self.swing_angle or self.swing_torque) and self.initial_roll == 0:
            raise ParameterError("limits: a swing-angle or torque limit needs initial_roll > 0 "
                                 "(the initial set it holds for)")
        if (self.disturbance is None) != (self.disturbance_to_swing is None):
            raise ParameterError("limits: disturbance and disturbance_to_swing go together "
                                 "(the input and the bound on its gain to the swing angle)")
        if self.disturbance_to_swing is not None and not self.disturbance_to_swing > 0:
            raise ParameterError(f"limits.disturbance_to_swing = {self.disturbance_to_swing!r} "
                                 "rad/(N m s^0.5): must be > 0")


@dataclass(frozen=True)
class SynthesisLMIs:
    """The data of the synthesis inequalities on one region (module text), in balanced
    coordinates z = D^-1 x: the design model, its cells, the unknowns Q(u), Y(u) at the
    speed nodes, and the vectors the limits are written with."""

    lpv: object
    edges: np.ndarray
    cells: tuple
    scale: np.ndarray            # D
    b: np.ndarray                # the swing-torque column, balanced
    b_w: np.ndarray | None       # the disturbance's column, balanced
    unknowns: Unknowns
    k_balanced: np.ndarray | None   # a passive unit's fixed gain K D
    x0: np.ndarray               # the initial roll
    c_sigma: np.ndarray          # sigma = c_sigma^T z
    decay: float
    margin: float

    @property
    def n(self) -> int:
        return len(self.lpv.state_names)

    @classmethod
    def of(cls, vehicle, region: Region, limits, *, nodes, decay, margin, passive):
        if not 2 <= nodes <= 65:
            raise ParameterError(f"nodes = {nodes}: must be from 2 to 65 speeds")
        lpv = lpv_form(active_vehicle(with_rider_lean(vehicle, "locked")), region)
        if lpv.state_names != CONTROLLED_STATES:
            raise ParameterError(f"synthesis needs the states {', '.join(CONTROLLED_STATES)}")
        edges = np.linspace(*region.speed_range, nodes)
        j = lpv.input_names.index("swing_torque")
        scale = _balancing(lpv, region, j)   # one for the region: Q(u) and Y(u)
        cells = closed_loop_cells(lpv, None, region, edges=edges, scale=scale)
        unknowns, x0, c_sigma = cls.unknowns_and_vectors(lpv.state_names, edges, scale, limits,
                                                         passive is None)
        # T = -K x, K = (k_s, c_s) on (sigma, sigma'); balanced: K D
        k_balanced = None if passive is None else \
            passive_gain(lpv, passive, edges, region.acceleration_range) * scale
        return cls(lpv, edges, tuple(cells), scale, (lpv.B[:, j] / scale)[:, None],
                   _disturbance_column(lpv, limits, scale), unknowns, k_balanced, x0, c_sigma,
                   decay, margin)

    @staticmethod
    def unknowns_and_vectors(state_names, edges, scale, limits, gains: bool):
        """Q(u) and (with ``gains``) Y(u) at the nodes as one vector of unknowns
        (``unknowns.py``), the initial roll x0 and c_sigma (sigma = c_sigma^T z), balanced."""
        n = len(state_names)
        unknowns = Unknowns([(n, n, True)] * len(edges)
                            + ([(1, n, False)] * len(edges) if gains else []))
        index = {s: k for k, s in enumerate(state_names)}
        x0, c_sigma = np.zeros(n), np.zeros(n)
        x0[index["roll"]] = limits.initial_roll / scale[index["roll"]]
        c_sigma[index["swing"]] = scale[index["swing"]]
        return unknowns, x0, c_sigma

    def split(self, *M):
        """(Q's, Y's) of the unknowns (numpy, batched, or cvxpy)."""
        Qs = list(M[:len(self.edges)])
        return Qs, (list(M[len(self.edges):]) if self.k_balanced is None
                    else [self.k_balanced[None, :] @ q for q in Qs])

    def stability_blocks(self, Qs, Ys):
        """Every Bernstein block of the decrease condition (numpy, batched over leading
        axes), with the disturbance's column beside it when there is one (module text)."""
        out = []
        for cell in self.cells:
            ia = int(np.searchsorted(self.edges, cell.speed_range[0]))
            ib = int(np.searchsorted(self.edges, cell.speed_range[1]))
            # A Q + Q A^T - a Q' + 2 alpha Q: the analysis blocks with A^T and -a_x ...
            a_lo, a_hi = cell.acceleration_range
            dual = Cell(cell.speed_range, (-a_lo, -a_hi), np.swapaxes(cell.coefficients, -1, -2),
                        cell.piece)
            blocks = lmi_blocks(dual, Qs[ia], Qs[ib], self.decay, quadratic=False)
            du, da = cell.coefficients.shape[0], max(cell.coefficients.shape[1] - 1, 1)
            Rt = elevate(1, du)
            for m in range(du + 1):
                # ... minus b Y + Y^T b^T, affine in speed, constant in a_x.
                BY = sum(Rt[m, i] * (self.b @ (Ys[ia], Ys[ib])[i]) for i in range(2))
                out += [blocks[m * (da + 1) + k] - BY - np.swapaxes(BY, -1, -2)
                        for k in range(da + 1)]
        if self.b_w is None:
            return out
        return [bordered(blk, self.b_w) for blk in out]

    def limit_constraints(self, Q, Y, limits: Limits, square: dict) -> list:
        """At each node: the initial set inside E(u) (or Q's scale fixed), and the
        swing-angle, disturbance-to-swing and torque bounds (``square``: their squares)."""
        import cvxpy as cp

        eye, x0, c_sigma, constraints = np.eye(self.n), self.x0, self.c_sigma, []
        for q, y in zip(Q, Y):
            if limits.initial_roll > 0:
                constraints.append(cp.bmat([[np.ones((1, 1)), x0[None, :]],
                                            [x0[:, None], q]]) >> 0)
            elif limits.disturbance is not None:  # Q's scale is the disturbance's: as is
                constraints.append(q >> self.margin * eye)
            else:  # the conditions are homogeneous in (Q, Y): Q >= I only fixes the scale
                constraints.append(q >> eye)
            for name in ("swing_angle", "disturbance_to_swing"):
                if name in square:
                    constraints.append(c_sigma @ q @ c_sigma <= square[name])
            if "swing_torque" in square:
                corner = cp.reshape(square["swing_torque"], (1, 1), order="C")
                constraints.append(cp.bmat([[corner, y], [y.T, q]]) >> 0)
        return constraints

    def check(self, Qs, Ys, limits: Limits) -> list[str]:
        """The synthesis inequalities re-checked with numpy (stated tolerances)."""
        notes, x0, c_sigma = [], self.x0, self.c_sigma
        worst = max(np.linalg.eigvalsh(0.5 * (m + m.T)).max()
                    for m in self.stability_blocks(Qs, Ys))
        if worst > -0.5 * self.margin:
            notes.append(f"decrease condition: a block has eigenvalue {worst:+.3g}")
        for u, q, y in zip(self.edges, Qs, Ys):
            q = 0.5 * (q + q.T)
            low = np.linalg.eigvalsh(q).min()
            if limits.initial_roll > 0:
                inside = x0 @ np.linalg.solve(q, x0)
                if low <= 0 or inside > 1 + 1e-6:
                    notes.append(f"{u:g} m/s: the initial roll is outside the ellipsoid "
                                 f"({inside:.6g} > 1)")
            elif low < (self.margin if limits.disturbance is not None else 1) * (1 - 1e-6):
                notes.append(f"{u:g} m/s: Q is not positive definite enough ({low:.6g})")
            swing = c_sigma @ q @ c_sigma
            if limits.swing_angle is not None and swing > limits.swing_angle ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the swing-angle bound fails")
            if limits.disturbance_to_swing is not None and \
                    swing > limits.disturbance_to_swing ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the disturbance-to-swing bound fails")
            if limits.swing_torque is not None and \
                    (y @ np.linalg.solve(q, y.T)).item() > limits.swing_torque ** 2 * (1 + 1e-6):
                notes.append(f"{u:g} m/s: the torque bound fails")
        return notes

    def schedule(self, Qv, Yv, region: Region) -> GainSchedule:
        """K = Y Q^-1 in balanced model coordinates -> model -> the paper's coordinates at
        each node and acceleration end (T depends on the normal loads, so on a_x)."""
        (u0, u1), accelerations = region.speed_range, region.acceleration_range
        accels = sorted(set(accelerations))
        table = []
        for a_x in accels:
            row = []
            for u, q, y in zip(self.edges, Qv, Yv):
                k_model = (y @ np.linalg.inv(q)).ravel() / self.scale
                row.append(k_model @ np.linalg.inv(self.lpv.coordinates(u, a_x)))
            table.append(row)
        gains = np.array(table[0]) if len(accels) == 1 else np.array(table)
        return GainSchedule(tuple(float(u) for u in self.edges), gains, (),
                            f"LMI synthesis over {u0:g}-{u1:g} m/s, a_x "
                            f"{accelerations[0]:g}..{accelerations[1]:g} m/s^2", tuple(accels))


def passive_gain(lpv, passive, edges, accelerations) -> np.ndarray:
    """K in the model's coordinates for T_sigma = -k_s sigma - c_s sigma' (the paper's gains
    mapped by its coordinate change, which must leave the swing states alone: checked)."""
    k_s, c_s = passive
    if not (k_s >= 0 and c_s >= 0):
        raise ParameterError(f"passive = ({k_s!r}, {c_s!r}): swing stiffness (N m/rad) and "
                             "damping (N m s/rad) must be >= 0")
    k_paper = np.zeros(len(lpv.state_names))
    k_paper[lpv.state_names.index("swing")] = k_s
    k_paper[lpv.state_names.index("swing_rate")] = c_s
    gains = []
    for u in edges:
        for a_x in sorted(set(accelerations)):
            gains.append(k_paper @ lpv.coordinates(u, a_x))
    if np.ptp(gains, axis=0).max() > 1e-9 * max(1.0, k_s, c_s):
        raise ParameterError("passive gains: the model's coordinates mix the swing states "
                             "with speed-dependent ones")
    return gains[0]


def _balancing(lpv, region: Region, j) -> np.ndarray:
    """The diagonal balancing of the design model closed by an LQR (Q = I, R = 1) at the
    region's middle.  Not the open loop's: there the swing angle is an integrator the
    dynamics hardly feel (its column is zero or nearly), and the open-loop balancing gave it
    any scale from 1 to 1e6 as the rotor changed, and the solver's verdicts jumped with it
    (measured: verified 26 and 50 N m s, "infeasible" 45 N m s)."""
    (u0, u1), (a0, a1) = region.speed_range, region.acceleration_range
    u, a = 0.5 * (u0 + u1), 0.5 * (a0 + a1)
    return balanced_start(closed_loop_matrix(lpv, None, u, a, lpv.piece_at(u, a))[0],
                          lpv.B[:, [j]])


def balanced_start(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The diagonal balancing of A - b K_lqr, K_lqr the LQR gain with Q = I, R = 1
    (``_balancing``)."""
    import scipy.linalg

    P = scipy.linalg.solve_continuous_are(A, b, np.eye(len(A)), np.eye(1))
    _, (scale, _) = scipy.linalg.matrix_balance(A - b @ (b.T @ P), permute=False, separate=True)
    return np.asarray(scale, dtype=float)


def _disturbance_column(lpv, limits: Limits, scale) -> np.ndarray | None:
    """b_w of ``limits.disturbance`` in balanced coordinates (None without one)."""
    if limits.disturbance is None:
        return None
    if limits.disturbance not in lpv.input_names or limits.disturbance == "swing_torque":
        raise ParameterError(f"limits.disturbance = {limits.disturbance!r}: must be one of "
                             + ", ".join(k for k in lpv.input_names if k != "swing_torque"))
    b_w = (lpv.B[:, lpv.input_names.index(limits.disturbance)] / scale)[:, None]
    if not np.any(b_w):
        raise ParameterError(f"limits.disturbance = {limits.disturbance!r}: it does not act "
                             "on the design model (the rider's lean is locked there)")
    return b_w


def bordered(block, b_w):
    """[[block, b_w], [b_w^T, -1]] for each block of a stack (numpy, leading axes batched)."""
    lead = block.shape[:-2]
    column = np.broadcast_to(b_w, lead + b_w.shape)
    corner = np.broadcast_to(-np.ones((1, 1)), lead + (1, 1))
    return np.concatenate([np.concatenate([block, column], axis=-1),
                           np.concatenate([np.swapaxes(column, -1, -2), corner], axis=-1)],
                          axis=-2)
