"""Follow eigenvalues across a parameter sweep by eigenvector similarity and optimal assignment.

Sorting eigenvalues by frequency, or pairing each with its nearest neighbour at
the next speed, swaps modes wherever two of them cross in frequency.  Here the
eigenvalues at step i+1 are matched to the tracks at step i by solving the
assignment problem (Hungarian algorithm, ``scipy.optimize.linear_sum_assignment``)
on the cost

    c_jl = 1 - MAC(v_j, v_l) + beta |lambda_j - lambda_l| / (|lambda_j| + |lambda_l| + 1),

where MAC(a, b) = |a^H b|^2 / (|a|^2 |b|^2) is the modal assurance criterion of
the (weighted) eigenvectors.  The eigenvector term keeps the identity of modes
whose eigenvalues cross; the small eigenvalue term separates a complex pair
from its conjugate (whose eigenvectors are conjugate and may be alike) and
decides where eigenvectors are nearly degenerate, as where two real
eigenvalues meet and become a complex pair.  The previous step's eigenvalue is
extrapolated linearly, which keeps fast-moving modes on course.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["track_modes", "modal_assurance"]

_BETA = 0.5


def modal_assurance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """MAC matrix between the columns of ``a`` and of ``b``."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, axis=0), np.sum(np.abs(b) ** 2, axis=0))
    return num / np.maximum(den, 1e-300)


def track_modes(eigenvalues: np.ndarray, eigenvectors: np.ndarray,
                weights: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reorder eigenvalues (n, k) and eigenvectors (n, m, k) so that column j is one mode.

    The vectors may be any m-dimensional description of each mode (state
    eigenvectors, or coordinates derived from them).  ``weights`` (m,) scale their
    components before comparison, so that quantities in different units count
    alike.  Returns the reordered arrays.
    """
    n = eigenvalues.shape[0]
    m = eigenvectors.shape[1]
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    vals = np.empty_like(eigenvalues)
    vecs = np.empty_like(eigenvectors)
    vals[0], vecs[0] = eigenvalues[0], eigenvectors[0]
    for i in range(1, n):
        predicted = vals[i - 1] if i == 1 else 2 * vals[i - 1] - vals[i - 2]
        mac = modal_assurance(w[:, None] * vecs[i - 1], w[:, None] * eigenvectors[i])
        lam = eigenvalues[i]
        dist = np.abs(predicted[:, None] - lam[None, :])
        size = np.abs(predicted[:, None]) + np.abs(lam[None, :]) + 1.0
        cost = (1.0 - mac) + _BETA * dist / size
        rows, cols = linear_sum_assignment(cost)
        order = cols[np.argsort(rows)]
        vals[i] = lam[order]
        vecs[i] = eigenvectors[i][:, order]
    return vals, vecs
