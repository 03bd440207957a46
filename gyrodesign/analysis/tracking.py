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
eigenvalues meet and become a complex pair.
"""

from __future__ import annotations

import numpy as np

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

    The cost between consecutive steps does not depend on the order of either, so
    all cost matrices are built in one batched computation; each step's matching is
    the row-wise minimum when that is already a permutation (then it is optimal:
    it attains the lower bound, the sum of the row minima) and the Hungarian
    algorithm otherwise.  The matchings are then chained.
    """
    n, k = eigenvalues.shape
    m = eigenvectors.shape[1]
    w = np.ones(m) if weights is None else np.asarray(weights, dtype=float)
    vec = w[None, :, None] * eigenvectors
    prev, curr = vec[:-1], vec[1:]
    num = np.abs(np.einsum("nmk,nml->nkl", prev.conj(), curr)) ** 2
    norms = np.sum(np.abs(vec) ** 2, axis=1)
    mac = num / np.maximum(norms[:-1, :, None] * norms[1:, None, :], 1e-300)
    lam_prev, lam_curr = eigenvalues[:-1, :, None], eigenvalues[1:, None, :]
    cost = (1.0 - mac) + _BETA * np.abs(lam_prev - lam_curr) / (
        np.abs(lam_prev) + np.abs(lam_curr) + 1.0)
    greedy = np.argmin(cost, axis=2)
    index = np.empty((n, k), dtype=int)
    index[0] = np.arange(k)
    for i in range(1, n):
        match = greedy[i - 1]
        if np.unique(match).size != k:
            # lazy on purpose: scipy.optimize is half a second of a sweep worker's start
            from scipy.optimize import linear_sum_assignment

            rows, cols = linear_sum_assignment(cost[i - 1])
            match = cols[np.argsort(rows)]
        index[i] = match[index[i - 1]]
    rows = np.arange(n)[:, None]
    return eigenvalues[rows, index], np.take_along_axis(eigenvectors, index[:, None, :], axis=2)
