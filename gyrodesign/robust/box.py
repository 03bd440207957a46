"""The LPV form over uncertain parameters, and its cells (issue 20, items 1-2).

With uncertain fields (``uncertainty.py``, normalised coordinates rho in [0, 1]^k) the lateral
model in its own coordinates is the descriptor system

    E(rho) x' = A(u, a_x, rho) x + B w,     x_paper = T(u, a_x, rho) x,

polynomial in every coordinate for the fields a stabiliser maker is unsure of (masses and
inertias enter E and A linearly, cornering stiffness A through Y = N C s, a relaxation length
E): the standard form E^-1 A is rational in a mass, so the form stays a descriptor one.  The
degrees are read off the symbolic model (the first derivative that vanishes at probe points,
``lpv._degree``), the monomial coefficients interpolated on a tensor grid of nodes, and the
whole checked against direct evaluation at random points of the box (``BoxForm.residual``).
Everything is left-multiplied by E(box centre)^-1, which changes no solution: with no
uncertain parameter E is then I and A the standard form of ``lpv.py``.

As there, the longitudinal force X(u, a_x, rho) selects the "driving" or "braking" piece; a
cell takes each piece that X's Bernstein bounds on the cell allow.

A cell is a speed interval x an acceleration interval x a sub-box of rho: E on it is a
polynomial in rho, the closed loop A - b_sigma K(u, a_x) T(u, a_x, rho) one in all of them
(K affine in u between set-points), each given by its Bernstein coefficients
(``bernstein.tensor_*``) in the cell's own coordinates and balanced by D (z = D^-1 x).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.linalg

from ..errors import ParameterError
from ..model import vehicle_model
from ..model.linearise import model_coordinates, operating_point_function
from ..stabilisers.active import CONTROLLED_STATES
from . import bernstein
from .lpv import (_PROBE_SPEEDS, _SIDES, _SPEEDS, _braking_accelerations, _degree,
                  acceleration_edges, speed_edges)
from .region import Region
from .uncertainty import Uncertainty

__all__ = ["BoxCell", "BoxForm", "box_cells", "box_form", "monomials", "nonsingular",
           "region_form"]

RESIDUAL_LIMIT = 1e-9       # relative: the form against the model at random points of the box
DET_MARGIN = 1e-6           # relative: det E's least Bernstein coefficient over its largest
_CHECK_POINTS = 24


def monomials(terms: np.ndarray, points: np.ndarray) -> np.ndarray:
    """sum_i prod_d x_d^(i_d) terms[i] at the rows of ``points`` (m, D): shape (m, ...)."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    out = None
    for d in range(points.shape[1]):
        size = terms.shape[d] if out is None else out.shape[1]
        powers = points[:, d:d + 1] ** np.arange(size)[None, :]
        out = (np.einsum("mi,i...->m...", powers, terms) if out is None
               else np.einsum("mi,mi...->m...", powers, out))
    return out


def _vandermonde_fit(values: np.ndarray, nodes) -> np.ndarray:
    """Monomial coefficients from values on the tensor grid ``nodes`` (one array per axis)."""
    out = values
    for axis, x in enumerate(nodes):
        V = np.vander(x, len(x), increasing=True)
        out = np.moveaxis(np.tensordot(np.linalg.inv(V), out, axes=(1, axis)), 0, axis)
    return out


@dataclass(frozen=True)
class BoxForm:
    """Per piece: E(rho), A(u, a, rho), T(u, a, rho), B(rho) as monomial coefficients over
    (u, a, rho_1..rho_k) (E and B with degree 0 in u and a), left-multiplied by
    E(centre)^-1 (all but T); X(u, a, rho) the longitudinal force that selects the piece."""

    state_names: tuple[str, ...]
    uncertainty: Uncertainty
    pieces: dict                 # name -> (E terms, A terms, T terms, B terms)
    force: np.ndarray
    input_names: tuple[str, ...]
    degrees: dict                # matrix name -> degree per coordinate (u, a, rho...)
    residual: float

    @property
    def dims(self) -> int:
        return 2 + len(self.uncertainty)

    def piece_at(self, u: float, a: float, rho) -> str:
        point = np.concatenate([[u, a], np.atleast_1d(rho)])[None, :]
        return "driving" if float(monomials(self.force, point)[0]) >= 0 else "braking"

    def matrices(self, points, piece: str) -> tuple[np.ndarray, ...]:
        """(E, A, T, B) at the rows (u, a, rho...) of ``points``."""
        return tuple(monomials(M, points) for M in self.pieces[piece])

    def closed_loop(self, points, schedule, piece: str) -> tuple[np.ndarray, np.ndarray]:
        """(E, A - b_sigma K(u, a) T) at the rows of ``points``; the open loop without a
        schedule."""
        points = np.atleast_2d(points)
        E, A, T, B = self.matrices(points, piece)
        if schedule is None:
            return E, A
        idx = [self.state_names.index(s) for s in CONTROLLED_STATES]
        j = self.input_names.index("swing_torque")
        K = schedule.at(points[:, 0], points[:, 1])
        return E, A - B[:, :, j:j + 1] * np.einsum("mc,mcn->mn", K, T[:, idx, :])[:, None, :]


def _symbolic(vehicle, uncertainty: Uncertainty):
    """(state names, symbols (u, a, rho), symbolic (E, A, B, T, X) in them, the rows scaled
    (``_row_scaling``))."""
    model = vehicle_model(vehicle)
    fn, names = model_coordinates(model.derivation)
    low, D = uncertainty.affine_parameters(vehicle)
    u, a = ca.SX.sym("u"), ca.SX.sym("a")
    rho = ca.SX.sym("rho", len(uncertainty))
    p = ca.DM(low) + (ca.mtimes(ca.DM(D).T, rho) if len(uncertainty) else 0)
    E, A, B, T, _ = fn(u, a, p)
    X = operating_point_function(model.derivation)(u, a, p)[2][3]
    E, A, B = _row_scaling(E, A, B, (u, a, rho), p, D, names)
    return names, (u, a, rho), (E, A, B, T, X)


def _polynomial(M, var, symbols, probes) -> bool:
    try:
        _degree(M, var, list(symbols), probes, "")
        return True
    except ParameterError:
        return False


def _row_scaling(E, A, B, symbols, p, D, names):
    """(E, A, B) with each row that is rational in an uncertain field multiplied by that
    field's value, when this makes it polynomial (a left multiplication by a diagonal that
    keeps its sign on the box: the same system).  The tyre's relaxation row holds the camber
    slip C_gamma / C_lambda gamma: times C_lambda it is polynomial in the cornering
    stiffness."""
    u, a, rho = symbols
    rng = np.random.default_rng(1)
    probes = [(uu, aa, rng.uniform(0, 1, rho.numel())) for uu in _PROBE_SPEEDS
              for aa in (-1.0, 1.0)]
    for j in range(rho.numel()):
        if _polynomial(ca.vec(ca.horzcat(E, A)), rho[j], symbols, probes):
            continue
        entries = np.flatnonzero(D[j])
        if entries.size != 1:
            continue               # no one number to scale by: the degree check refuses
        factor = p[int(entries[0])]
        for i in range(E.size1()):
            row = ca.horzcat(E[i, :], A[i, :])
            if not _polynomial(row.T, rho[j], symbols, probes):
                E[i, :], A[i, :], B[i, :] = factor * E[i, :], factor * A[i, :], factor * B[i, :]
    return E, A, B


def box_form(vehicle, uncertainty: Uncertainty, acceleration: float | None = None) -> BoxForm:
    """The exact piecewise-polynomial descriptor form of ``vehicle``'s lateral model over the
    box of ``uncertainty`` (module doc); refused with the reason where it is not exact.

    With ``acceleration`` (m/s^2) the form is for that one a_x (a constant-speed region: 0):
    there the masses enter polynomially, while over an acceleration interval the normal
    loads make the model rational in them, and the degree check refuses it."""
    names, (u, a, rho), exprs = _symbolic(vehicle, uncertainty)
    if acceleration is not None:
        exprs = tuple(ca.substitute(M, a, float(acceleration)) for M in exprs)
    k = len(uncertainty)
    numeric = ca.Function("box", [u, a, rho], list(exprs))
    centre = np.full(k, 0.5)
    left = np.linalg.inv(np.array(numeric(10.0, 0.0, centre)[0]))
    force = lambda uu, aa: [float(numeric(uu, aa, r)[4]) for r in (np.zeros(k), np.ones(k))]
    if acceleration is None:
        sides = dict(_SIDES, braking=_braking_accelerations(lambda uu, aa: max(force(uu, aa))))
    else:
        signs = {np.sign(x) for uu in _PROBE_SPEEDS for x in force(uu, 0.0)}
        if len(signs) != 1 or 0 in signs:
            raise ParameterError(f"LPV form over the box at a_x = {acceleration:g} m/s^2: the "
                                 "longitudinal force changes sign over the speeds and the box "
                                 "(drive and brake both); not supported with uncertain "
                                 "parameters")
        sides = {"driving" if signs == {1} else "braking": (0.0, 0.0)}
    rng = np.random.default_rng(0)
    pieces, degrees, errors = {}, {}, []
    for side, accels in sides.items():
        terms, found, error = _piece(numeric, (u, a, rho), exprs, side, accels, left, rng,
                                     uncertainty.names)
        pieces[side] = terms
        errors.append(error)
        for label, d in found.items():
            degrees[label] = tuple(np.maximum(degrees.get(label, d), d))
    where = "" if acceleration is None else f" at a_x = {acceleration:g} m/s^2"
    for j, field in enumerate(uncertainty.names):   # a box with no effect proves nothing more
        if not any(d[2 + j] for d in degrees.values()):
            raise ParameterError(f"uncertain {field}: the linear model{where} does not depend "
                                 "on it (nothing to be uncertain about)")
    force_terms = _force_terms(numeric, (u, a, rho), exprs[4], rng)
    residual = float(max(errors))
    if residual > RESIDUAL_LIMIT:
        raise ParameterError(f"LPV form over the box: relative residual {residual:.1e} at "
                             f"random points (above {RESIDUAL_LIMIT:g}); not exact")
    return BoxForm(names, uncertainty, pieces, force_terms,
                   ("steer_torque", "swing_torque", "lean_torque"),
                   {k_: tuple(int(x) for x in d) for k_, d in degrees.items()}, residual)


def region_form(vehicle, uncertainty: Uncertainty, region: Region, remedy: str) -> BoxForm:
    """``box_form`` for ``region``: at its one acceleration, or over its interval (refused
    with the reason, and ``remedy``, where the model is not polynomial there)."""
    a_lo, a_hi = region.acceleration_range
    try:
        return box_form(vehicle, uncertainty, a_lo if a_lo == a_hi else None)
    except ParameterError as exc:
        if a_lo == a_hi:
            raise
        raise ParameterError(f"{exc}; over an acceleration interval the normal loads make the "
                             f"model rational in the masses: {remedy} at one acceleration "
                             "or without uncertain masses") from None


def _grid(nodes) -> np.ndarray:
    return np.stack(np.meshgrid(*nodes, indexing="ij"), axis=-1).reshape(-1, len(nodes))


def _piece(numeric, symbols, exprs, side: str, accels, left, rng, fields):
    """One polynomial piece: (E, A, T terms), the degrees read off (in u, a_x and each of the
    uncertain ``fields``), and the largest relative residual against direct evaluation at
    random points of its side and the box."""
    u, a, rho = symbols
    k = rho.numel()
    E, A, B, T, X = exprs
    probes = [(uu, aa, rng.uniform(0, 1, k)) for uu in _PROBE_SPEEDS for aa in accels]
    signs = {np.sign(float(numeric(*q)[4])) for q in probes}
    if signs != {1 if side == "driving" else -1}:
        raise ParameterError(f"LPV form over the box: the longitudinal force does not keep "
                             f"its sign at a_x in {accels} m/s^2 ({side})")
    variables = [(u, "u"), (a, "a_x")] + [(rho[j], f"the uncertain {field}")
                                          for j, field in enumerate(fields)]
    degrees = {label: tuple(_degree(ca.vec(M), var, [u, a, rho], probes,
                                    f"{label}(u, a_x, rho)", name=name)
                            for var, name in variables)
               for label, M in (("E", E), ("A", A), ("B", B), ("T", T))}
    if degrees["E"][:2] != (0, 0) or degrees["B"][:2] != (0, 0):
        raise ParameterError("LPV form over the box: E and B must not depend on speed or "
                             "acceleration")
    terms, error = [], 0.0
    points = np.column_stack([rng.uniform(0.5, 80.0, _CHECK_POINTS),
                              rng.uniform(*accels, _CHECK_POINTS),
                              rng.uniform(0, 1, (_CHECK_POINTS, k))])
    for label, out in (("E", 0), ("A", 1), ("T", 3), ("B", 2)):
        d = degrees[label]
        nodes = [np.linspace(*_SPEEDS, d[0] + 1),
                 np.linspace(*accels, d[1] + 1) if d[1] else np.array([accels[0]])] \
            + [np.linspace(0, 1, x + 1) for x in d[2:]]
        values = np.array([np.array(numeric(q[0], q[1], q[2:])[out]) for q in _grid(nodes)])
        direct = np.array([np.array(numeric(q[0], q[1], q[2:])[out]) for q in points])
        if label != "T":
            values, direct = left @ values, left @ direct
        shape = tuple(len(x) for x in nodes) + values.shape[-2:]
        terms.append(_vandermonde_fit(values.reshape(shape), nodes))
        error = max(error, np.abs(monomials(terms[-1], points) - direct).max()
                    / np.abs(direct).max())
    return tuple(terms), degrees, float(error)


def _force_terms(numeric, symbols, X, rng) -> np.ndarray:
    """X(u, a, rho) as monomial coefficients (one polynomial: X = m a_x + drag(u))."""
    u, a, rho = symbols
    k = rho.numel()
    probes = [(uu, aa, rng.uniform(0, 1, k)) for uu in _PROBE_SPEEDS for aa in (-1.0, 1.0)]
    d = tuple(_degree(X, var, [u, a, rho], probes, "X(u, a_x, rho)")
              for var in [u, a, *[rho[j] for j in range(k)]])
    nodes = [np.linspace(*_SPEEDS, d[0] + 1), np.linspace(-1.0, 1.0, d[1] + 1)] \
        + [np.linspace(0, 1, x + 1) for x in d[2:]]
    values = np.array([float(numeric(q[0], q[1], q[2:])[4]) for q in _grid(nodes)])
    return _vandermonde_fit(values.reshape(tuple(x + 1 for x in d)), nodes)


@dataclass(frozen=True)
class BoxCell:
    """A cell of speed x acceleration x a sub-box of rho, with the Bernstein coefficients of
    E (degree 0 in u, a) and of the closed loop over its coordinates, both balanced."""

    speed_range: tuple[float, float]
    acceleration_range: tuple[float, float]
    box: tuple[tuple[float, float], ...]       # rho intervals
    E: np.ndarray                              # (1, 1, e_1+1, ..., 1, n, n)
    A: np.ndarray                              # (d_u+1, d_a+1, d_1+1, ..., 1, n, n)
    piece: str
    scale: np.ndarray

    def physical(self, local) -> np.ndarray:
        """(u, a, rho...) at local coordinates in [0, 1]^D."""
        spans = [self.speed_range, self.acceleration_range, *self.box]
        return np.array([lo + x * (hi - lo) for x, (lo, hi) in zip(local, spans)])


def _sub_boxes(k: int, pieces: int):
    edges = np.linspace(0, 1, pieces + 1)
    parts = list(zip(edges[:-1], edges[1:]))
    return [tuple(parts[i] for i in index) for index in np.ndindex((pieces,) * k)]


def box_cells(form: BoxForm, schedule, region: Region, *, pieces: int = 1, edges=None,
              accel_pieces: int = 1, box_pieces: int = 1, scales=None) -> list[BoxCell]:
    """The cells of ``region`` x the box: speed edges as ``lpv.speed_edges`` (set-points kept),
    ``accel_pieces`` across the accelerations, ``box_pieces`` along each rho; one cell per
    polynomial piece that governs part of it.  ``scales``: an iterator of the cells'
    balancings (a certificate file's), else each balanced at its middle."""
    k = len(form.uncertainty)
    if edges is None:
        edges = speed_edges(schedule, region.speed_range, pieces)
    a_lo, a_hi = region.acceleration_range
    scheduled_a = schedule is not None and len(schedule.accelerations) > 1
    a_edges = acceleration_edges(schedule, region.acceleration_range, accel_pieces)
    dA, dT = form.degrees["A"], form.degrees["T"]
    gain = 0 if schedule is None else 1
    du = max(dA[0], dT[0] + gain)
    da = 0 if a_lo == a_hi else max(dA[1], dT[1] + (gain if scheduled_a else 0))
    dB = form.degrees["B"]
    drho = [max(x, y + (z if schedule is not None else 0))
            for x, y, z in zip(dA[2:], dT[2:], dB[2:])]
    rng = np.random.default_rng(0)
    cells = []
    for ua, ub in zip(edges[:-1], edges[1:]):
        for aa, ab in zip(a_edges[:-1], a_edges[1:]):
            for box in _sub_boxes(k, box_pieces):
                spans = [(ua, ub), (aa, ab), *box]
                bounds = _force_bounds(form, spans)
                for piece in [p for p, on in (("driving", bounds[1] >= 0),
                                              ("braking", bounds[0] <= 0)) if on]:
                    scale = None if scales is None else next(scales, None)
                    cells.append(_cell(form, schedule, spans, piece, (du, da, *drho), rng,
                                       scale))
    return cells


def _force_bounds(form: BoxForm, spans) -> tuple[float, float]:
    """Bounds of X on the cell: its smallest and largest Bernstein coefficients."""
    degrees = form.force.shape
    _, phys = _nodes(spans, [d - 1 for d in degrees])
    coeffs = bernstein.tensor_coefficients(monomials(form.force, phys).reshape(degrees),
                                           len(degrees))
    return float(coeffs.min()), float(coeffs.max())


def _nodes(spans, degrees):
    local = [np.linspace(0, 1, d + 1) if d else np.array([0.0]) for d in degrees]
    grid = np.stack(np.meshgrid(*local, indexing="ij"), axis=-1).reshape(-1, len(degrees))
    phys = np.array([[lo + x * (hi - lo) for x, (lo, hi) in zip(q, spans)] for q in grid])
    return grid, phys


def _cell(form: BoxForm, schedule, spans, piece: str, degrees, rng, scale=None) -> BoxCell:
    """One cell's balanced Bernstein coefficients (balanced at its middle unless ``scale`` is
    given), their degrees checked at interior points."""
    k = len(spans) - 2
    if scale is None:
        middle = np.array([0.5 * (lo + hi) for lo, hi in spans])
        E0, A0 = (M[0] for M in form.closed_loop(middle, schedule, piece))
        _, (scale, _) = scipy.linalg.matrix_balance(np.linalg.solve(E0, A0), permute=False,
                                                    separate=True)
    D, D_inv = np.diag(scale), np.diag(1 / scale)
    n = len(form.state_names)
    _, phys = _nodes(spans, degrees)
    E, A = form.closed_loop(phys, schedule, piece)
    A = bernstein.tensor_coefficients((D_inv @ A @ D).reshape(tuple(d + 1 for d in degrees)
                                                              + (1, n, n)), len(degrees))
    e_degrees = (0, 0, *form.degrees["E"][2:])
    _, phys_e = _nodes(spans, e_degrees)
    E = form.matrices(phys_e, piece)[0]
    E = bernstein.tensor_coefficients((D_inv @ E @ D).reshape(tuple(d + 1 for d in e_degrees)
                                                              + (1, n, n)), len(degrees))
    cell = BoxCell((float(spans[0][0]), float(spans[0][1])),
                   (float(spans[1][0]), float(spans[1][1])),
                   tuple((float(lo), float(hi)) for lo, hi in spans[2:]), E, A, piece,
                   scale.copy())
    # the stated degrees, checked: the Bernstein form equals the closed loop inside the cell
    local = rng.uniform(0.05, 0.95, (4, 2 + k))
    for x in local:
        Ed, Ad = form.closed_loop(cell.physical(x), schedule, piece)
        for coeffs, direct in ((A, D_inv @ Ad[0] @ D), (E, D_inv @ Ed[0] @ D)):
            got = bernstein.tensor_evaluate(coeffs, x, 2 + k)[0]
            err = np.abs(got - direct).max() / max(np.abs(direct).max(), 1e-300)
            if err > 1e-7:
                raise ParameterError(f"closed loop ({piece}) on {spans[0][0]:g}-{spans[0][1]:g}"
                                     f" m/s: not a polynomial of the stated degree (relative "
                                     f"residual {err:.1e} inside the cell)")
    return cell


def nonsingular(E: np.ndarray, dims: int) -> bool:
    """E (Bernstein coefficients over a cell's ``dims`` coordinates, then a batch axis of 1
    and n x n) is nonsingular on the whole cell: det E is a polynomial whose degree in a
    coordinate is at most the sum over the rows of their degree in it, and its Bernstein
    coefficients there, from its values on that grid, are all positive.  det E does not
    change with the balancing, and is 1 at the box's centre (E(centre) = I).  (E + E^T > 0
    would show it too, but fails on the calibrated reading's 50-120 kg rider box, where
    det E ranges over 0.28-2.1 at the corners.)"""
    M = E.reshape(E.shape[:dims] + E.shape[-2:])
    n, size = M.shape[-1], np.abs(M).max()
    degrees = []
    for axis in range(dims):
        varies = np.ptp(M, axis=axis).reshape(-1, n, n)
        rows = int((np.abs(varies).max(axis=(0, 2)) > 1e-12 * size).sum())
        degrees.append((M.shape[axis] - 1) * rows)
    local = [np.linspace(0, 1, d + 1) if d else np.array([0.0]) for d in degrees]
    values = np.array([np.linalg.det(bernstein.tensor_evaluate(M, x, dims))
                       for x in _grid(local)]).reshape(tuple(d + 1 for d in degrees))
    coeffs = bernstein.tensor_coefficients(values, dims)
    return bool(coeffs.min() > DET_MARGIN * np.abs(coeffs).max())

