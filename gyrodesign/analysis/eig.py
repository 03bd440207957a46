"""Eigen-decomposition of a stack of matrices on every core.

``numpy.linalg.eig`` loops over a stack in one thread; LAPACK releases the GIL,
so splitting the stack across a thread pool uses the other cores (measured on
2 cores: 1000 12x12 matrices, 19 ms -> 10 ms for eigenvalues).  The threads are the free
cores (``processes.free_threads``): one in a sweep engine's worker, whose neighbours have
the other cores (two threads in each of two workers ran the 40 x 40 design map 1.1-1.3x
faster than one worker, not 2x).  Each matrix is decomposed alone, so the split changes
no number.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache

import numpy as np

from ..processes import free_threads

__all__ = ["stacked_eig", "stacked_eigvals"]

_MIN_PER_THREAD = 64


@lru_cache(maxsize=1)
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=os.cpu_count() or 1, thread_name_prefix="eig")


def _split(stack: np.ndarray) -> list[np.ndarray]:
    workers = min(free_threads(os.cpu_count() or 1), max(1, stack.shape[0] // _MIN_PER_THREAD))
    return np.array_split(stack, workers)


def stacked_eigvals(stack: np.ndarray) -> np.ndarray:
    """Eigenvalues of each matrix of an (n, k, k) stack."""
    parts = _split(stack)
    if len(parts) == 1:
        return np.linalg.eigvals(stack)
    return np.concatenate(list(_pool().map(np.linalg.eigvals, parts)))


def stacked_eig(stack: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and right eigenvectors of each matrix of an (n, k, k) stack."""
    parts = _split(stack)
    if len(parts) == 1:
        return np.linalg.eig(stack)
    results = list(_pool().map(np.linalg.eig, parts))
    return (np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results]))
