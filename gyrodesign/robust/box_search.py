"""Counterexamples over speed x a box of uncertain parameters (issue 20, item 3).

Where a certificate over the box fails, the worst vehicle and speed are searched for: the
largest real part alpha(u, rho) of the frozen closed loop E(rho) z' = A(u, 0, rho) z is
maximised over the failing cells (over the whole region when none fails alone) from a grid of
starts, by L-BFGS-B with the exact eigenvalue sensitivity

    d lambda / dq = w^H (dA/dq - lambda dE/dq) v / (w^H E v)

(v, w the right and left eigenvectors; dA/dq from the polynomial form, exact: the form equals
the model to round-off, ``box.BoxForm.residual``).  The point found is then re-checked on the
model itself -- the vehicle at those parameter values, linearised at that speed -- and kept
only as ``counterexample.Counterexample`` does: a real part clearing -decay by its margin and
an eigenpair of round-off residual.  A constant speed and constant parameters are a history
every region with a_x = 0 admits, so the loop there provably does not decay: no certificate
over the box can exist.
"""

from __future__ import annotations

import itertools

import numpy as np
import scipy.linalg

from ..stabilisers.active import CONTROLLED_STATES
from .box import BoxForm, monomials
from .counterexample import Counterexample, _counts, _loop, _worst
from .region import Region

__all__ = ["abscissa", "find_box_counterexample", "monomial_derivative"]

_SPEED_GRID = 6


def monomial_derivative(terms: np.ndarray, axis: int) -> np.ndarray:
    """The monomial coefficients of d/dx_axis of a polynomial given by monomial coefficients."""
    d = terms.shape[axis]
    if d == 1:
        return np.zeros_like(terms)
    k = np.arange(1, d).reshape((1,) * axis + (d - 1,) + (1,) * (terms.ndim - axis - 1))
    return k * np.take(terms, np.arange(1, d), axis=axis)


def _gain_slope(schedule, u: float) -> np.ndarray:
    """dK/du of the schedule at ``u`` (linear between set-points; the right-hand slope at one,
    zero where it is clamped)."""
    speeds = np.asarray(schedule.speeds, dtype=float)
    if u < speeds[0] or u >= speeds[-1]:
        return np.zeros_like(schedule.at(u))
    i = int(np.searchsorted(speeds, u, side="right")) - 1
    lo, hi = speeds[i], speeds[i + 1]
    return (schedule.at(hi) - schedule.at(lo)) / (hi - lo)


def abscissa(form: BoxForm, schedule, u: float, rho, piece: str = "driving"):
    """(the largest real part of the frozen loop at (u, a_x = 0, rho), its gradient in (u, rho))
    by the eigenvalue sensitivity (module doc)."""
    point = np.concatenate([[u, 0.0], np.atleast_1d(rho)])[None, :]
    E, A = (M[0] for M in form.closed_loop(point, schedule, piece))
    values, left, right = scipy.linalg.eig(A, E, left=True, right=True)
    finite = np.isfinite(values)
    k = int(np.flatnonzero(finite)[np.argmax(values[finite].real)])
    lam, v, w = values[k], right[:, k], left[:, k]
    scale = w.conj() @ E @ v
    idx = [form.state_names.index(s) for s in CONTROLLED_STATES]
    j = form.input_names.index("swing_torque")
    E_terms, A_terms, T_terms, B_terms = form.pieces[piece]
    K = schedule.at(float(u))
    b, KT = _at(B_terms, point)[:, j], K @ _at(T_terms, point)[idx, :]
    grad = []
    for axis in [0] + list(range(2, form.dims)):
        dT = _at(monomial_derivative(T_terms, axis), point)[idx, :]
        db = _at(monomial_derivative(B_terms, axis), point)[:, j]
        dA = (_at(monomial_derivative(A_terms, axis), point) - np.outer(b, K @ dT)
              - np.outer(db, KT))
        if axis == 0:
            dA = dA - np.outer(b, _gain_slope(schedule, u) @ _at(T_terms, point)[idx, :])
        dE = _at(monomial_derivative(E_terms, axis), point)
        grad.append(((w.conj() @ (dA - lam * dE) @ v) / scale).real)
    return float(lam.real), np.array(grad)


def _at(terms, point):
    return monomials(terms, point)[0]


def find_box_counterexample(vehicle, schedule, region: Region, form: BoxForm, spans=(),
                            decay: float = 0.0) -> Counterexample | None:
    """A constant speed and a vehicle of the box where the loop does not decay at ``decay``,
    searched over ``spans`` ((u_a, u_b, rho box) of the cells that fail on their own) or the
    whole region; None when the region holds no constant speed or none was found (module
    doc)."""
    low, high = region.acceleration_range
    if not low <= 0.0 <= high:
        return None
    from scipy.optimize import minimize   # lazy on purpose: 0.5 s of every study's start

    k = len(form.uncertainty)
    spans = list(spans) or [(*region.speed_range, ((0.0, 1.0),) * k)]
    best = None
    for ua, ub, box in spans:
        bounds = [(ua, ub), *box]
        starts = sorted(
            ((abscissa(form, schedule, u, rho)[0], u, rho)
             for u in np.linspace(ua, ub, _SPEED_GRID)
             for rho in itertools.product(*[(lo, 0.5 * (lo + hi), hi) for lo, hi in box])),
            key=lambda s: -s[0])[:3]
        for _, u, rho in starts:
            def negative(q):
                value, grad = abscissa(form, schedule, q[0], q[1:])
                return -value, -grad
            found = minimize(negative, np.concatenate([[u], rho]), jac=True, bounds=bounds,
                             method="L-BFGS-B", options={"maxiter": 60})
            q = found.x if -found.fun >= starts[0][0] - 1e-12 else np.concatenate([[u], rho])
            if best is None or -found.fun > best[0]:
                best = (-found.fun, q)
    if best is None:
        return None
    q = best[1]
    values = form.uncertainty.values_at(q[1:])
    model = _loop(form.uncertainty.vehicle_at(vehicle, q[1:]))
    eigenvalue, residual = _worst(model, schedule, float(q[0]))
    if not _counts(eigenvalue, residual, decay):
        return None
    return Counterexample(float(q[0]), 0.0, eigenvalue, decay, residual,
                          tuple(values.items()))
