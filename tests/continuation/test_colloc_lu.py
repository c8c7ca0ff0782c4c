"""Collocation.factorize: the column order of the first matrix of a pattern is reused.

References: a fresh SuperLU with the same ordering option (the factors, hence the solutions,
must be identical) and the residual of the solved system.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from test_batched import collocation_pair

from continuation._colloc import _COLUMN_ORDERS, Collocation, ReorderedLU


def matrices(col: Collocation, u, dXref, border, count: int, seed: int):
    """``count`` bordered matrices of one pattern at perturbed orbits."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        v = u + 1e-2 * rng.standard_normal(u.size)
        M, _ = col.bordered_jacobian(v, dXref, border, {"nfev": 0, "njev": 0})
        out.append(M)
    return out


def test_reused_column_order_gives_the_fresh_factorisation() -> None:
    cols, u, dXref, border = collocation_pair(ntst=14, ncol=3)
    col = cols[0]
    _COLUMN_ORDERS.pop((col.ntst, col.ncol, col.n), None)
    rng = np.random.default_rng(7)
    for i, M in enumerate(matrices(col, u, dXref, border, 4, 8)):
        lu = col.factorize(M)
        assert isinstance(lu, ReorderedLU) == (i > 0)  # the first one computes the order
        fresh = spla.splu(M, permc_spec="MMD_AT_PLUS_A")
        b = rng.standard_normal(M.shape[0])
        B = rng.standard_normal((M.shape[0], 3))
        np.testing.assert_array_equal(lu.solve(b), fresh.solve(b))
        np.testing.assert_array_equal(lu.solve(B), fresh.solve(B))
        x = lu.solve(b)
        assert np.linalg.norm(M @ x - b) <= 1e-10 * np.linalg.norm(b) * (1 + np.abs(x).max())


def test_each_pattern_has_its_own_order() -> None:
    for ntst, ncol in ((10, 2), (12, 4)):
        cols, u, dXref, border = collocation_pair(ntst=ntst, ncol=ncol)
        col = cols[0]
        Ms = matrices(col, u, dXref, border, 2, ntst)
        col.factorize(Ms[0])
        q = _COLUMN_ORDERS[(ntst, ncol, col.n)][0]
        assert q.size == col.size and np.array_equal(np.sort(q), np.arange(col.size))
        b = np.arange(col.size, dtype=float)
        np.testing.assert_array_equal(
            col.factorize(Ms[1]).solve(b), spla.splu(Ms[1], permc_spec="MMD_AT_PLUS_A").solve(b)
        )
