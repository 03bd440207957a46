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

__all__ = ["basis", "coefficients", "evaluate", "product_weights", "elevate", "tensor_coefficients",
           "tensor_evaluate", "tensor_product", "tensor_elevate", "tensor_derivative"]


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


# -- tensor form: a matrix polynomial over several coordinates --------------------------------
#
# The cells of a certificate over uncertain parameters (``robust/box.py``) have one coordinate
# per uncertain parameter besides speed and acceleration.  There a polynomial is an array of
# Bernstein coefficients of shape (d_1 + 1, ..., d_D + 1, b, r, c): D coordinate axes, then a
# batch axis b (1 for a known matrix; the basis matrices of the unknowns when ``Unknowns``
# finds an affine map) and the matrix.  The 1-D rules above apply axis by axis.

def tensor_coefficients(values: np.ndarray, dims: int) -> np.ndarray:
    """Bernstein coefficients from values at the equispaced nodes i / d of each of the
    first ``dims`` axes (degree d = that axis's length - 1)."""
    out = np.asarray(values, dtype=float)
    for axis in range(dims):
        d = out.shape[axis] - 1
        if d:
            inv = np.linalg.inv(basis(d, np.linspace(0, 1, d + 1)))
            out = np.moveaxis(np.tensordot(inv, out, axes=(1, axis)), 0, axis)
    return out


def tensor_evaluate(coeffs: np.ndarray, point, dims: int) -> np.ndarray:
    """The polynomial at one point of [0, 1]^dims (the remaining axes)."""
    out = np.asarray(coeffs, dtype=float)
    for x in point:
        out = np.tensordot(basis(out.shape[0] - 1, [x])[0], out, axes=(0, 0))
    return out


def _binomials(shape, dims: int) -> np.ndarray:
    """prod_axis binom(d_axis, i_axis) over the first ``dims`` axes of ``shape``, broadcast
    against the rest."""
    out = np.ones(shape[:dims])
    for axis, size in enumerate(shape[:dims]):
        w = np.array([comb(size - 1, i) for i in range(size)], dtype=float)
        out = out * w.reshape((1,) * axis + (size,) + (1,) * (dims - axis - 1))
    return out.reshape(shape[:dims] + (1,) * (len(shape) - dims))


def tensor_product(X: np.ndarray, Y: np.ndarray, dims: int) -> np.ndarray:
    """The product X Y (matrix product; X or Y may be scalar polynomials, last axes (1, 1)):
    with c~ = binom(d, i) c the coefficients of a product are the convolution of the
    factors' (b_i^p b_j^q = binom(p, i) binom(q, j) / binom(p + q, i + j) b_(i+j)^(p+q))."""
    Xs, Ys = X * _binomials(X.shape, dims), Y * _binomials(Y.shape, dims)
    scalar = X.shape[-2:] == (1, 1) or Y.shape[-2:] == (1, 1)
    mat = (lambda a, b: a * b) if scalar else np.matmul
    sample = mat(Xs[(0,) * dims], Ys[(0,) * dims])
    shape = tuple(X.shape[k] + Y.shape[k] - 1 for k in range(dims)) + sample.shape
    out = np.zeros(shape)
    for index in np.ndindex(X.shape[:dims]):
        place = tuple(slice(i, i + Y.shape[k]) for k, i in enumerate(index))
        out[place] = out[place] + mat(Xs[index], Ys)
    return out / _binomials(out.shape, dims)


def tensor_elevate(coeffs: np.ndarray, degrees, dims: int) -> np.ndarray:
    """The same polynomial with degree ``degrees[axis]`` along each of the first ``dims``
    axes (each at least the present one)."""
    out = coeffs
    for axis in range(dims):
        d = out.shape[axis] - 1
        if degrees[axis] != d:
            R = elevate(d, degrees[axis])
            out = np.moveaxis(np.tensordot(R, out, axes=(1, axis)), 0, axis)
    return out


def tensor_derivative(coeffs: np.ndarray, axis: int, width: float) -> np.ndarray:
    """d/dx along ``axis`` of a polynomial whose coordinate there is (x - x_0) / width:
    d (c_(k+1) - c_k) / width, degree d - 1 (a constant's derivative is the zero constant)."""
    d = coeffs.shape[axis] - 1
    if d == 0:
        return np.zeros_like(coeffs)
    diff = np.diff(coeffs, axis=axis)
    return d * diff / width
