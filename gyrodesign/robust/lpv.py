"""The LPV form of the shared model: A(u, a_x) = sum_ij u^i a_x^j A_ij, exact, in two pieces.

In the model's own coordinates (tyre slip states; ``model.linearise.model_coordinates``)
the straight-running Jacobians are polynomials in speed and acceleration: speed enters
through wheel spin, the tyres' rolling speed and the drag and aerodynamic loads (u^2),
acceleration through the longitudinal force and the load transfer.  One thing is not
polynomial: the longitudinal force X = m a_x + drag(u) drives the rear wheel when positive
and is split front/rear (``braking.front_fraction``) when negative, so A has a kink on the
curve X(u, a_x) = 0.  There are therefore two polynomial pieces, "driving" (X >= 0) and
"braking" (X <= 0), each exact on its side and continuous across the curve.  A cell that
the curve crosses must satisfy the Lyapunov inequality for both pieces, which is
sufficient (each point of the cell is governed by one of them).

The degrees are read off the symbolic model on each side (the first derivative with
respect to u and to a_x that vanishes at probe points), the coefficient matrices are
interpolated on a tensor grid of nodes (exact for a polynomial of those degrees), and the
representation is checked against direct evaluation on a dense grid on its own side:
``LPVModel.residual``.  For the reference motorcycle each piece has the basis
(1, u, u^2, a_x), E and B are constant, and the paper's change of coordinates T(u, a_x)
(the tyre force Y = N C s with N(u, a_x)) has the same form.

With a gain schedule T_sigma = -K(u, a_x) T(u, a_x) x, K piecewise linear between its
set-points, the closed loop is a polynomial on every cell between set-points, of degree
deg A in u plus one (and in a_x plus one when K has an acceleration axis): ``cells``
gives its Bernstein coefficients, balanced by one diagonal scaling (part of the
certificate).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ParameterError
from ..model import vehicle_model
from ..model.linearise import model_coordinates, operating_point_function
from ..stabilisers.active import CONTROLLED_STATES
from . import bernstein
from .lyapunov import Cell
from .region import Region

__all__ = ["LPVModel", "RegionCheck", "balancing", "checked_on_region", "closed_loop_cells", "lpv_form"]

# Nodes and probes on each side of the kink: X > 0 for a_x >= 0 at any speed > 0, and X < 0
# for a_x <= -8 m/s^2 up to 80 m/s on a vehicle whose drag deceleration there is below
# 8 m/s^2; a draggier one (a light scooter with C_D A 0.45 m^2) has its braking nodes moved
# down by BRAKING_STEP until X < 0 at every probe (``_braking_accelerations``).  Each piece
# is one polynomial on its whole side, so where on the side its nodes lie does not matter.
_SIDES = {"driving": (0.5, 3.0), "braking": (-12.0, -8.0)}
_SPEEDS = (1.0, 80.0)
_PROBE_SPEEDS = (3.7, 33.0, 77.0)
BRAKING_STEP = 8.0   # m/s^2


@dataclass(frozen=True)
class LPVModel:
    """Per piece ("driving", "braking"): standard-form A(u, a) = sum u^i a^j A[i, j] and
    T(u, a) likewise (x_paper = T x); B constant; the longitudinal force X(u, a) that
    selects the piece."""

    state_names: tuple[str, ...]
    pieces: dict            # name -> (A terms (du+1, da+1, n, n), T terms)
    B: np.ndarray           # (n, inputs)
    force: np.ndarray       # X(u, a) terms (du+1, da+1)
    input_names: tuple[str, ...]
    residual: float         # largest relative error of the form on the check grid
    # where the form was also checked against the model for a requested region (not part of
    # a certificate file: it is checked again wherever the form is rebuilt)
    checked_on: "RegionCheck | None" = None

    @staticmethod
    def matrix(terms: np.ndarray, u, a) -> np.ndarray:
        """sum_ij u^i a^j terms[i, j] at arrays u, a (leading axis m)."""
        u, a = np.atleast_1d(u).astype(float), np.atleast_1d(a).astype(float)
        pu = u[:, None] ** np.arange(terms.shape[0])[None, :]
        pa = a[:, None] ** np.arange(terms.shape[1])[None, :]
        return np.einsum("mi,mj,ij...->m...", pu, pa, terms)

    def piece_at(self, u: float, a: float) -> str:
        """The piece that governs the point (u, a): "driving" where X >= 0."""
        return "driving" if float(self.matrix(self.force, u, a)[0]) >= 0 else "braking"

    def coordinates(self, u: float, a: float) -> np.ndarray:
        """T(u, a) of the governing piece (x_paper = T x)."""
        return self.matrix(self.pieces[self.piece_at(u, a)][1], u, a)[0]

    def basis(self, piece: str = "driving") -> list[str]:
        """Monomials with a non-zero coefficient in A of ``piece``."""
        A = self.pieces[piece][0]
        scale = np.abs(A).max()
        names = []
        for i in range(A.shape[0]):
            for j in range(A.shape[1]):
                if np.abs(A[i, j]).max() > 1e-12 * scale:
                    names.append("*".join(filter(None, [f"u^{i}" if i > 1 else "u" * i,
                                                        f"a^{j}" if j > 1 else "a" * j])) or "1")
        return names

    def to_dict(self) -> dict:
        return {"state_names": list(self.state_names), "input_names": list(self.input_names),
                "B": self.B.tolist(), "force": self.force.tolist(), "residual": self.residual,
                "pieces": {k: {"A": A.tolist(), "T": T.tolist()}
                           for k, (A, T) in self.pieces.items()}}

    @classmethod
    def from_dict(cls, d: dict) -> "LPVModel":
        return cls(tuple(d["state_names"]),
                   {k: (np.array(v["A"]), np.array(v["T"])) for k, v in d["pieces"].items()},
                   np.array(d["B"]), np.array(d["force"]), tuple(d["input_names"]),
                   float(d["residual"]))


def _degree(expr: ca.SX, var: ca.SX, others, probes, what: str, limit: int = 8,
            name: str | None = None) -> int:
    """Polynomial degree of ``expr`` in ``var`` (``name`` in a refusal: default the symbol's):
    the first derivative that vanishes at the probe points (relative to the expression's
    size)."""
    f0 = ca.Function("f0", others, [expr])
    size = max(np.abs(np.array(f0(*q))).max() for q in probes) or 1.0
    d = expr
    for k in range(limit + 1):
        fk = ca.Function("fk", others, [d])
        if max(np.abs(np.array(fk(*q))).max() for q in probes) <= 1e-11 * size:
            return max(k - 1, 0)
        d = ca.jacobian(d, var)
    raise ParameterError(f"{what}: not a polynomial of degree <= {limit} in "
                         f"{name or var.name()} (the LPV form needs a polynomial model)")


def _fit(function, du: int, da: int, accels) -> np.ndarray:
    """Monomial coefficients (du+1, da+1, ...) of a polynomial function by interpolation."""
    us = np.linspace(*_SPEEDS, du + 1)
    as_ = np.linspace(*accels, da + 1) if da else np.array([accels[0]])
    values = np.array([[function(u, a) for a in as_] for u in us])
    Vu = np.vander(us, du + 1, increasing=True)
    Va = np.vander(as_, da + 1, increasing=True)
    return np.einsum("ik,jl,kl...->ij...", np.linalg.inv(Vu), np.linalg.inv(Va), values)


def _braking_accelerations(force, steps: int = 6) -> tuple[float, float]:
    """The braking piece's node accelerations (m/s^2): ``_SIDES``'s, moved down by
    ``BRAKING_STEP`` while the longitudinal force ``force(u, a)`` (N) is not negative at
    every probe speed (drag outweighing the braking there); at most ``steps`` times."""
    low, high = _SIDES["braking"]
    for _ in range(steps):
        if all(force(u, a) < 0 for u in _PROBE_SPEEDS for a in (low, high)):
            break
        low, high = low - BRAKING_STEP, high - BRAKING_STEP
    return low, high


@dataclass(frozen=True)
class RegionCheck:
    """The box the form was checked on (the requested region widened by ``REGION_MARGIN``)
    and its largest relative residual there."""

    speed_range: tuple[float, float]
    acceleration_range: tuple[float, float]
    residual: float

    def text(self) -> str:
        (u0, u1), (a0, a1) = self.speed_range, self.acceleration_range
        return (f"the LPV form equals the model's linearisation to {self.residual:.1e} "
                f"(relative) on {u0:.4g}-{u1:.4g} m/s x [{a0:g}, {a1:g}] m/s^2, the requested "
                "region with a margin")


# the margin of the region check: 5 % of each speed end, 0.5 m/s^2 of each acceleration end
REGION_MARGIN = (0.05, 0.5)


def lpv_form(vehicle, region: Region | None = None) -> LPVModel:
    """The exact piecewise-polynomial form of ``vehicle``'s lateral model (standard form);
    with ``region``, also checked against the model's own linearisation on that region with
    a margin (``RegionCheck``, ``checked_on``): where it is not exact there, the error names
    the requested region and the points that fail."""
    names, (u, a), (E, A, B, T), numeric = _coordinates(vehicle)
    E0, _, B0, _, _ = (np.array(x) for x in numeric(10.0, 0.0))
    E_inv = np.linalg.inv(E0)
    pieces, errors = {}, []
    sides = dict(_SIDES, braking=_braking_accelerations(lambda uu, aa: float(numeric(uu, aa)[4])))
    for side, accels in sides.items():
        probes = [(uu, aa) for uu in _PROBE_SPEEDS for aa in accels]
        sign = np.sign([float(numeric(*q)[4]) for q in probes])
        if np.any(sign != (1 if side == "driving" else -1)):
            raise ParameterError(f"LPV form: the longitudinal force does not keep its sign at "
                                 f"a_x in {accels} m/s^2 ({side}); drag too high for this form")
        degrees = {}
        for label, M in (("E", E), ("A", A), ("B", B), ("T", T)):
            degrees[label] = (_degree(ca.vec(M), u, [u, a], probes, f"{label}(u, a_x)"),
                              _degree(ca.vec(M), a, [u, a], probes, f"{label}(u, a_x)"))
        if degrees["E"] != (0, 0) or degrees["B"] != (0, 0):
            raise ParameterError("LPV form: E and B must not depend on speed or acceleration")
        A_terms = _fit(lambda uu, aa: E_inv @ np.array(numeric(uu, aa)[1]), *degrees["A"], accels)
        T_terms = _fit(lambda uu, aa: np.array(numeric(uu, aa)[3]), *degrees["T"], accels)
        pieces[side] = (A_terms, T_terms)
        # The representation against direct evaluation on a dense grid of its side.
        uu, aa = np.meshgrid(np.linspace(0.5, 80.0, 40), np.linspace(*accels, 3), indexing="ij")
        uu, aa = uu.ravel(), aa.ravel()
        for k, terms in ((1, A_terms), (3, T_terms)):
            direct = np.array([(E_inv if k == 1 else np.eye(len(names)))
                               @ np.array(numeric(x, y)[k]) for x, y in zip(uu, aa)])
            errors.append(np.abs(LPVModel.matrix(terms, uu, aa) - direct).max()
                          / np.abs(direct).max())
    force_terms = _fit(lambda uu, aa: float(numeric(uu, aa)[4]), 2, 1, (-1.0, 1.0))
    err = max(errors)
    if err > 1e-9:
        raise ParameterError(f"LPV form: relative residual {err:.1e} on the check grid")
    lpv = LPVModel(names, pieces, E_inv @ B0, force_terms,
                   ("steer_torque", "swing_torque", "lean_torque"), float(err))
    if region is None:
        return lpv
    return dataclasses.replace(lpv, checked_on=_region_check(lpv, numeric, E_inv, region))


def checked_on_region(vehicle, lpv: LPVModel, region: Region) -> LPVModel:
    """``lpv`` (``vehicle``'s form, built already) with its check on ``region``
    (``lpv_form``'s, without building the form again)."""
    numeric = _coordinates(vehicle)[3]
    E_inv = np.linalg.inv(np.array(numeric(10.0, 0.0)[0]))
    return dataclasses.replace(lpv, checked_on=_region_check(lpv, numeric, E_inv, region))


def _coordinates(vehicle):
    """(state names, the symbols (u, a), the symbolic (E, A, B, T) of the model's own
    coordinates, and the numeric Function (u, a) -> (E, A, B, T, X))."""
    model = vehicle_model(vehicle)
    fn, names = model_coordinates(model.derivation)
    u, a = ca.SX.sym("u"), ca.SX.sym("a")
    E, A, B, T, _ = fn(u, a, model.p)
    force = operating_point_function(model.derivation)(u, a, model.p)[2][3]
    return names, (u, a), (E, A, B, T), ca.Function("coords", [u, a], [E, A, B, T, force])


def _region_check(lpv: LPVModel, numeric, E_inv, region: Region) -> RegionCheck:
    """The form against the model's linearisation on ``region`` widened by REGION_MARGIN, each
    point with the piece its longitudinal force selects."""
    (u0, u1), (a0, a1) = region.speed_range, region.acceleration_range
    du, da = REGION_MARGIN
    speeds = np.linspace(u0 * (1 - du), u1 * (1 + du), 12)
    accels = np.linspace(a0 - da, a1 + da, 3)
    worst, failing = 0.0, []
    for u in speeds:
        for a in accels:
            piece = lpv.piece_at(u, a)
            direct = E_inv @ np.array(numeric(u, a)[1])
            form = lpv.matrix(lpv.pieces[piece][0], u, a)[0]
            err = float(np.abs(form - direct).max() / max(np.abs(direct).max(), 1e-300))
            worst = max(worst, err)
            if err > 1e-9:
                failing.append(f"{u:.3g} m/s, {a:g} m/s^2 ({piece}: {err:.1e})")
    if failing:
        raise ParameterError(f"LPV form: not exact on the requested region {region.text()} "
                             f"(with its margin): relative residual above 1e-9 at "
                             + "; ".join(failing[:4]) + (" ..." if len(failing) > 4 else ""))
    return RegionCheck((float(speeds[0]), float(speeds[-1])),
                       (float(accels[0]), float(accels[-1])), worst)


def closed_loop_matrix(lpv: LPVModel, schedule, u, a, piece: str) -> np.ndarray:
    """A - b_sigma K(u, a) T(u, a) of ``piece`` (rows of T for the controlled states) at
    arrays u, a; the open-loop A when ``schedule`` is None."""
    u = np.atleast_1d(u).astype(float)
    a = np.broadcast_to(np.atleast_1d(a).astype(float), u.shape)
    A_terms, T_terms = lpv.pieces[piece]
    A = lpv.matrix(A_terms, u, a)
    if schedule is None:
        return A
    idx = [lpv.state_names.index(s) for s in CONTROLLED_STATES]
    j = lpv.input_names.index("swing_torque")
    T = lpv.matrix(T_terms, u, a)[:, idx, :]                                 # (m, 10, n)
    K = schedule.at(u, a)                                                    # (m, 10)
    return A - lpv.B[None, :, j:j + 1] * np.einsum("mc,mcn->mn", K, T)[:, None, :]


def speed_edges(schedule, speed_range: tuple[float, float], pieces: int = 1) -> np.ndarray:
    """Cell edges in speed: the interval's ends and the schedule's set-points inside it (the
    gains are linear between set-points), each interval then cut into ``pieces``."""
    u_lo, u_hi = speed_range
    inside = [] if schedule is None else [u for u in schedule.speeds if u_lo < u < u_hi]
    edges = np.array([u_lo, *inside, u_hi])
    return np.unique(np.concatenate([np.linspace(x, y, pieces + 1)
                                     for x, y in zip(edges[:-1], edges[1:])]))


def acceleration_edges(schedule, acceleration_range, pieces: int = 1) -> np.ndarray:
    """Cell edges in acceleration: the interval's ends and the schedule's acceleration
    set-points inside it, each interval cut into ``pieces``; [a, a] for one acceleration."""
    a_lo, a_hi = acceleration_range
    if a_lo == a_hi:
        return np.array([a_lo, a_hi])
    scheduled_a = schedule is not None and len(schedule.accelerations) > 1
    knots = [x for x in schedule.accelerations if a_lo < x < a_hi] if scheduled_a else []
    edges = np.array([a_lo, *knots, a_hi])
    return np.unique(np.concatenate([np.linspace(lo, hi, pieces + 1)
                                     for lo, hi in zip(edges[:-1], edges[1:])]))


def closed_loop_cells(lpv: LPVModel, schedule, region: Region, pieces: int = 1, edges=None,
                      scale=None, accel_pieces: int = 1) -> list[Cell]:
    """Cells of ``region`` (at ``edges`` in speed, by default ``speed_edges``) with the
    Bernstein coefficients of the balanced closed loop, one cell per polynomial piece that
    governs part of it, each with its balancing D = diag(scale) (coordinates z = D^-1 x).
    ``scale``: one vector for every cell, one per speed interval (rows), or None: each speed
    interval balanced at its own middle (a closed loop whose fast and slow states trade
    places over 0.5-80 m/s is poorly balanced anywhere by one D; the Lyapunov function is
    carried from cell to cell by ``lyapunov.in_cell``)."""
    u_lo, u_hi = region.speed_range
    a_lo, a_hi = region.acceleration_range
    if edges is None:
        edges = speed_edges(schedule, region.speed_range, pieces)
    knots = set(schedule.speeds) if schedule is not None else set()
    if any(lo < k < hi for k in knots for lo, hi in zip(edges[:-1], edges[1:])):
        raise ParameterError("cell edges must include every set-point inside the region")
    scheduled_a = schedule is not None and len(schedule.accelerations) > 1
    a_edges = acceleration_edges(schedule, region.acceleration_range, accel_pieces)
    A_terms, T_terms = lpv.pieces["driving"]
    # K(u) affine times T(u) (nothing without a schedule).
    du = A_terms.shape[0] - 1 if schedule is None else max(A_terms.shape[0] - 1, T_terms.shape[0])
    da = 0 if a_lo == a_hi else max(A_terms.shape[1] - 1, T_terms.shape[1] - 1 + scheduled_a)
    intervals = list(zip(edges[:-1], edges[1:]))
    if scale is None:
        scales = np.array([balancing(lpv, schedule, 0.5 * (ua + ub), 0.5 * (a_lo + a_hi))
                           for ua, ub in intervals])
    else:
        scales = np.broadcast_to(np.asarray(scale, dtype=float),
                                 (len(intervals), len(lpv.state_names)))
    rng = np.random.default_rng(0)
    cells = []
    for (ua, ub), row in zip(intervals, scales):
        D, D_inv = np.diag(row), np.diag(1 / row)
        for aa, ab in zip(a_edges[:-1], a_edges[1:]):
            # X grows with u (drag) and a_x: its extremes are at opposite corners.
            x_min = float(lpv.matrix(lpv.force, ua, aa)[0])
            x_max = float(lpv.matrix(lpv.force, ub, ab)[0])
            for piece in [p for p, on in (("driving", x_max >= 0), ("braking", x_min <= 0)) if on]:
                def closed(x, y):
                    return D_inv @ closed_loop_matrix(lpv, schedule, ua + x * (ub - ua),
                                                      aa + y * (ab - aa), piece)[0] @ D
                t = np.linspace(0, 1, du + 1)
                s = np.linspace(0, 1, da + 1) if da else np.array([0.0])
                values = np.array([[closed(x, y) for y in s] for x in t])
                coeffs = bernstein.coefficients(values, du, da)
                bernstein.check_degree(coeffs, closed, rng.uniform(0.05, 0.95, 4),
                                       rng.uniform(0.05, 0.95, 4) if da else np.zeros(4),
                                       f"closed loop ({piece}) on {ua:g}-{ub:g} m/s", rtol=1e-7)
                cells.append(Cell((float(ua), float(ub)), (float(aa), float(ab)), coeffs, piece,
                                  row.copy()))
    return cells


def balancing(lpv: LPVModel, schedule, u: float, a: float) -> np.ndarray:
    """The diagonal balancing of the closed loop at (u, a) (scipy's matrix_balance)."""
    A = closed_loop_matrix(lpv, schedule, u, a, "driving")[0]
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    return scale
