"""The unknowns' vector and the affine maps built by probing: the cvxpy expressions equal
the numpy function they were built from, at random values of the unknowns, whether built from
one function of every unknown or in parts that each read a few."""

import numpy as np
import pytest

from gyrodesign.robust.unknowns import Unknowns


def _symmetric(rng, n):
    m = rng.standard_normal((n, n))
    return m + m.T


def _set(unknowns, values):
    """z such that the unknowns take ``values`` (a symmetric one by its upper triangle)."""
    z = []
    for (rows, cols, symmetric), v in zip(unknowns.shapes, values):
        z.append(v[np.triu_indices(rows)] if symmetric else v.ravel())
    unknowns.z.value = np.concatenate(z)


@pytest.mark.parametrize("stacked", [False, True])
def test_affine_maps_equal_the_function_they_probe(stacked):
    rng = np.random.default_rng(3)
    n = 4
    C, b, w = rng.standard_normal((n, n)), rng.standard_normal((n, 1)), rng.standard_normal(n)
    unknowns = Unknowns([(n, n, True), (n, n, True), (1, n, False)])

    def blocks(P, Q, Y):   # affine, with a constant part, batched over a leading axis
        M = P @ C + 0.5 * Q
        return [M + np.swapaxes(M, -1, -2) + b @ Y + np.swapaxes(b @ Y, -1, -2) - np.eye(n),
                2.0 * Q - P + np.diag(w)]

    values = [_symmetric(rng, n), _symmetric(rng, n), rng.standard_normal((1, n))]
    _set(unknowns, values)
    expected = blocks(*values)
    got = unknowns.affine(blocks, stacked=stacked)
    got = got.value if stacked else [e.value for e in got]
    np.testing.assert_allclose(np.asarray(got), np.asarray(expected), atol=1e-12)
    for matrix, value in zip(unknowns.matrices, values):
        np.testing.assert_allclose(matrix.value, value, atol=1e-12)
    for solved, value in zip(unknowns.values(), values):
        np.testing.assert_allclose(solved, value, atol=1e-12)
    assert unknowns.size == 2 * n * (n + 1) // 2 + n


def test_a_map_made_in_parts_equals_the_function_of_every_unknown():
    """Parts that each read some unknowns (as a cell reads its corners' P), in an order other
    than the unknowns': the same matrices, in the parts' order, as one function of all."""
    rng = np.random.default_rng(4)
    n = 3
    C = rng.standard_normal((3, n, n))
    unknowns = Unknowns([(n, n, True)] * 3)
    parts = [(lambda P2, P0: [P2 @ C[0] + np.swapaxes(P2 @ C[0], -1, -2) - P0], [2, 0]),
             (lambda P1: [P1 * 2.0 + np.eye(n), np.swapaxes(P1 @ C[1], -1, -2) + P1 @ C[1]], [1]),
             (lambda P0, P1, P2: [P0 + P1 - 3.0 * P2], [0, 1, 2])]
    values = [_symmetric(rng, n) for _ in range(3)]
    _set(unknowns, values)
    expected = [m for fn, used in parts for m in fn(*(values[u] for u in used))]
    got = unknowns.affine_parts(parts, stacked=True).value
    np.testing.assert_allclose(got, np.asarray(expected), atol=1e-12)


def test_a_symmetric_unknown_must_be_square():
    with pytest.raises(ValueError, match="square"):
        Unknowns([(2, 3, True)])
