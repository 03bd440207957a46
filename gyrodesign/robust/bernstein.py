"""Bernstein form of matrix polynomials on a cell [u_a, u_b] x [a_lo, a_hi].

A matrix polynomial of degree (d_u, d_a) in the local coordinates t = (u - u_a)/(u_b - u_a),
s = (a - a_lo)/(a_hi - a_lo) in [0, 1] is

    M(t, s) = sum_{k <= d_u, l <= d_a} b_k^{d_u}(t) b_l^{d_a}(s) C_kl,
    b_k^d(t) = binom(d, k) t^k (1 - t)^(d - k),

and since the b's are non-negative and sum to one, M(t, s) is a convex combination of its
coefficients C_kl: if every C_kl is negative definite, so is M on the whole cell.  That is
the vertex argument that turns finitely many LMIs into a proof for every point of a cell
(Garloff, "Convergent bounds for the range of multivariate polynomials", 1985, for the
scalar case; the matrix case follows because a convex combination of negative definite
matrices is negative definite).  Raising the degree or splitting the cell tightens it.

Coefficients are found by interpolation at equispaced nodes, exact for a polynomial of the
stated degrees; ``coefficients`` checks that at interior points, so a wrong degree fails
loudly instead of giving a false proof.
"""

from __future__ import annotations

from math import comb

import numpy as np

from ..errors import ParameterError

__all__ = ["basis", "coefficients", "evaluate", "product_weights", "elevate"]


def basis(degree: int, t) -> np.ndarray:
    """b_k^degree(t) for k = 0..degree, shape (len(t), degree + 1)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
    k = np.arange(degree + 1)[None, :]
    binom = np.array([comb(degree, j) for j in range(degree + 1)])[None, :]
    return binom * t ** k * (1 - t) ** (degree - k)


def coefficients(values: np.ndarray, degree_u: int, degree_a: int) -> np.ndarray:
    """Bernstein coefficients (d_u + 1, d_a + 1, n, n) from values at the equispaced nodes
    t_i = i / d_u, s_j = j / d_a (``values`` of shape (d_u + 1, d_a + 1, n, n))."""
    Bu = basis(degree_u, np.linspace(0, 1, degree_u + 1)) if degree_u else np.ones((1, 1))
    Ba = basis(degree_a, np.linspace(0, 1, degree_a + 1)) if degree_a else np.ones((1, 1))
    return np.einsum("ki,lj,ij...->kl...", np.linalg.inv(Bu), np.linalg.inv(Ba), values)


def evaluate(coeffs: np.ndarray, t, s) -> np.ndarray:
    """M(t, s) at matching arrays t, s (shape (m, n, n))."""
    du, da = coeffs.shape[0] - 1, coeffs.shape[1] - 1
    return np.einsum("mk,ml,kl...->m...", basis(du, t), basis(da, s), coeffs)


def check_degree(coeffs: np.ndarray, function, t, s, what: str, rtol: float = 1e-9) -> float:
    """Largest relative error of the Bernstein form against ``function(t, s)`` at sample
    points; raises when it is not round-off (the stated degree is wrong)."""
    direct = np.array([function(ti, si) for ti, si in zip(t, s)])
    error = np.abs(evaluate(coeffs, t, s) - direct).max() / max(np.abs(direct).max(), 1e-300)
    if error > rtol:
        raise ParameterError(f"{what}: not a polynomial of the stated degree (relative "
                             f"residual {error:.1e} at interior points)")
    return float(error)


def product_weights(d1: int, d2: int) -> np.ndarray:
    """w[k, i] with b_k^d1 b_i^d2 = w[k, i] b_{k+i}^(d1+d2)."""
    return np.array([[comb(d1, k) * comb(d2, i) / comb(d1 + d2, k + i) for i in range(d2 + 1)]
                     for k in range(d1 + 1)])


def elevate(degree: int, target: int) -> np.ndarray:
    """Matrix R (target + 1, degree + 1): coefficients of degree ``target`` = R @ those of
    ``degree`` (the same polynomial)."""
    R = np.eye(degree + 1)
    for d in range(degree, target):
        step = np.zeros((d + 2, d + 1))
        for k in range(d + 2):
            if k > 0:
                step[k, k - 1] = k / (d + 1)
            if k < d + 1:
                step[k, k] = 1 - k / (d + 1)
        R = step @ R
    return R
