"""The unknown matrices of an LMI problem as one cvxpy vector, and its constraints as affine
maps of that vector.

cvxpy builds a problem from an expression tree, and the Bernstein blocks of the certificates
(``lyapunov.py``) and the synthesis (``synthesis.py``) are sums of many products P C with
constant C: on the jerk-bounded certificate of Table 2 over 20-60 m/s (390 blocks of 12 x 12)
its compilation took 6.9 s of a 27 s run, the interior-point solve the rest; built here,
0.3 s (and 0.6 s to build the maps: one sparse pattern per unknown).  Here the
unknowns (the upper triangle of each symmetric matrix, every entry of the others) are one
vector z, and each block is found as the affine map it is: the block function, written for
numpy and batched over a leading axis, is evaluated at zero and at every basis matrix of each
unknown in turn; the differences are the columns of a sparse matrix L with
vec(block) = L z + c.  cvxpy then sees one sparse product per block, or one for a whole
stack of blocks (one batched PSD constraint; cvxpy constrains its symmetric part, and the
blocks are symmetric by construction).

The same block functions evaluated at the solution are the independent re-check (``verify``
in ``lyapunov.py``, ``check`` in ``synthesis.py``): that is how a map built here wrongly
would show.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["Unknowns"]


class Unknowns:
    """Matrices of unknowns, ``shapes`` = [(rows, cols, symmetric), ...], stacked in one
    cvxpy variable."""

    def __init__(self, shapes):
        import cvxpy as cp

        self.shapes = [(int(r), int(c), bool(sym)) for r, c, sym in shapes]
        self.bases, self.offsets, size = [], [], 0
        for rows, cols, symmetric in self.shapes:
            if symmetric:
                if rows != cols:
                    raise ValueError("a symmetric unknown must be square")
                i, j = np.triu_indices(rows)
                basis = np.zeros((i.size, rows, cols))
                basis[np.arange(i.size), i, j] = 1.0
                basis[np.arange(i.size), j, i] = 1.0
            else:
                basis = np.eye(rows * cols).reshape(rows * cols, rows, cols)
            self.bases.append(basis)
            self.offsets.append(size)
            size += basis.shape[0]
        self.size = size
        self.z = cp.Variable(size)
        self.matrices = self.affine(lambda *M: list(M))   # each unknown as an expression

    def affine(self, fn, stacked: bool = False) -> list:
        """cvxpy expressions equal to ``fn(*matrices)`` for the list of matrices ``fn``
        returns (``stacked``: one expression, the matrices along a leading axis, for a list
        of equal shapes); ``fn`` must be affine in its arguments and accept arrays batched
        over a leading axis (numpy broadcasting)."""
        return self.affine_parts([(fn, range(len(self.shapes)))], stacked)

    def affine_parts(self, parts, stacked: bool = False) -> list:
        """``affine`` of a list of matrices made in parts: ``parts`` = [(fn, used), ...],
        ``fn`` called with the unknowns of the indices ``used`` only, its matrices next in
        the list.  Where each part reads a few unknowns (a cell's blocks its corners' P), the
        map is found from those alone: on the jerk-bounded braking envelope (26 cells, 28
        unknowns) a tenth of the evaluations of one function of every unknown."""
        import cvxpy as cp

        rows, cols, values, c0, constants, start = [], [], [], [], [], 0
        for fn, used in parts:
            used = list(used)
            zeros = [np.zeros((1,) + self.shapes[u][:2]) for u in used]
            constant = [np.asarray(b, dtype=float) for b in fn(*zeros)]
            here = np.concatenate([c.reshape(-1) for c in constant])   # every block's entries
            for position, v in enumerate(used):
                args = list(zeros)
                args[position] = basis = self.bases[v]
                k = basis.shape[0]
                # the entries of every block at each basis matrix of unknown v, less the
                # constant: column offset + j of the map (one sparse pattern per unknown)
                D = np.concatenate([np.broadcast_to(np.asarray(out, dtype=float) - c,
                                                    (k,) + c.shape[-2:]).reshape(k, -1)
                                    for out, c in zip(fn(*args), constant)], axis=1)
                j, i = np.nonzero(D)
                rows.append(i + start)
                cols.append(j + self.offsets[v])
                values.append(D[j, i])
            c0.append(here)
            constants += constant
            start += here.size
        c0 = np.concatenate(c0)
        L = sp.csr_matrix((np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(c0.size, self.size))
        if stacked:
            shape = (len(constants),) + constants[0].shape[-2:]
            return cp.reshape(L @ self.z + c0, shape, order="C")
        ends = np.cumsum([0] + [c.size for c in constants])
        return [cp.reshape(L[a:b] @ self.z + c0[a:b], c.shape[-2:], order="C")
                for a, b, c in zip(ends[:-1], ends[1:], constants)]

    def values(self) -> list[np.ndarray]:
        """The unknown matrices at the solution (symmetric ones exactly symmetric)."""
        z = np.asarray(self.z.value, dtype=float)
        return [np.tensordot(z[o:o + basis.shape[0]], basis, axes=1)
                for o, basis in zip(self.offsets, self.bases)]
