"""Collocation.factor: the condensed (block-eliminated) factorisation of the bordered matrix.

References: a dense ``numpy.linalg.solve`` of the assembled matrix (an independent method)
for the solves; SuperLU (``method="superlu"``, the other path) and the closed-form cycles of
a quintic Hopf normal form for a continued family through a fold of cycles.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from benchmark_problems import hopf_normal_form, lorenz, stiff12
from test_cycles import hopf_point, quintic_hopf

import continuation._colloc as colloc
from continuation import Settings, Status, continue_cycles
from continuation._colloc import Collocation, CondensedLU, _householder, _invert_upper

PROBLEMS = {
    "hopf2": lambda: hopf_normal_form(0.1, 1.0, -1.0),
    "lorenz3": lorenz,
    "stiff12": stiff12,
}


def random_system(prob, ntst: int, ncol: int, seed: int):
    """A collocation of ``prob`` on a random non-uniform mesh, a random point, border, rhs."""
    rng = np.random.default_rng(seed)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.02, 0.98, ntst - 1)]))
    col = Collocation(prob, 0, np.array(prob.p0, dtype=float), mesh, ncol)
    u = 0.5 * rng.standard_normal(col.size)
    u[-2], u[-1] = 1.0 + rng.uniform(), float(prob.p0[0])
    dXref = col.at_gauss(rng.standard_normal((col.n_nodes, col.n)))[1]
    border = rng.standard_normal(col.size)
    return col, u, dXref, border, rng


@pytest.mark.parametrize("name", sorted(PROBLEMS))
@pytest.mark.parametrize("ntst, ncol", [(1, 1), (1, 3), (2, 2), (5, 1), (7, 3), (12, 4), (9, 5)])
def test_condensed_solve_equals_dense_solve(name: str, ntst: int, ncol: int) -> None:
    prob = PROBLEMS[name]()
    col, u, dXref, border, rng = random_system(prob, ntst, ncol, seed=ntst * 10 + ncol)
    counter = {"nfev": 0, "njev": 0}
    lu, Jx = col.factor(u, dXref, border, counter, method="condensed")
    assert isinstance(lu, CondensedLU) and "lu_fallbacks" not in counter
    assert lu.shape == (col.size, col.size)
    M, Jx_ref = col.bordered_jacobian(u, dXref, border, {"nfev": 0, "njev": 0})
    np.testing.assert_array_equal(Jx, Jx_ref)
    A = M.toarray()
    cond = np.linalg.cond(A)
    assert cond < 1e7  # so that the tolerance below is a round-off bound: ~cond * eps
    b = rng.standard_normal(col.size)
    B = rng.standard_normal((col.size, 3))
    for rhs in (b, B):
        x_ref = np.linalg.solve(A, rhs)
        x = lu.solve(rhs)
        assert x.shape == rhs.shape
        assert np.max(np.abs(x - x_ref)) <= 1e-10 * np.max(np.abs(x_ref))


def test_the_same_counts_and_jacobians_as_the_assembled_path() -> None:
    col, u, dXref, border, _ = random_system(lorenz(), 6, 4, seed=3)
    keep: dict = {}
    c_res = {"nfev": 0, "njev": 0}
    col.residual(u, dXref, c_res, keep)
    counts = []
    for method in ("condensed", "superlu"):
        for exact_fp in (True, False):
            counter = {"nfev": 0, "njev": 0}
            lu, _ = col.factor(u, dXref, border, counter, keep["F"], exact_fp, method=method)
            counts.append(dict(counter))
            M, _ = col.bordered_jacobian(u, dXref, border, counter, keep["F"], exact_fp)
            b = np.arange(col.size, dtype=float)
            x_ref = np.linalg.solve(M.toarray(), b)
            assert np.max(np.abs(lu.solve(b) - x_ref)) <= 1e-10 * np.max(np.abs(x_ref))
    assert counts[0] == counts[2] and counts[1] == counts[3]


def test_unknown_method_is_rejected() -> None:
    col, u, dXref, border, _ = random_system(lorenz(), 3, 2, seed=1)
    with pytest.raises(ValueError, match="method"):
        col.factor(u, dXref, border, {"nfev": 0, "njev": 0}, method="dense")


def test_singular_interval_block_falls_back_to_superlu(monkeypatch) -> None:
    """An interval whose interior columns are rank deficient (one interior unknown absent
    from its collocation equations, present only in the dense rows): the local elimination
    cannot pivot on it, the whole matrix is still regular, SuperLU solves it."""
    col, u, dXref, border, rng = random_system(lorenz(), 8, 3, seed=5)
    original = Collocation._jacobian_parts

    def with_dead_column(self, *args, **kwargs):
        blocks, *rest = original(self, *args, **kwargs)
        blocks[4, :, :, 1, 2] = 0.0  # interval 4, interior node 1, state 2
        return (blocks, *rest)

    monkeypatch.setattr(Collocation, "_jacobian_parts", with_dead_column)
    counter = {"nfev": 0, "njev": 0}
    lu, _ = col.factor(u, dXref, border, counter, method="condensed")
    assert not isinstance(lu, CondensedLU) and counter["lu_fallbacks"] == 1
    M, _ = col.bordered_jacobian(u, dXref, border, {"nfev": 0, "njev": 0})
    A = M.toarray()
    assert np.all(A[: col.ntst * col.ncol * col.n, (4 * 3 + 1) * 3 + 2] == 0.0)
    assert np.linalg.cond(A) < 1e8  # the border and the phase row make it regular
    b = rng.standard_normal(col.size)
    x_ref = np.linalg.solve(A, b)
    assert np.max(np.abs(lu.solve(b) - x_ref)) <= 1e-10 * np.max(np.abs(x_ref))
    # a second fallback is counted on top
    col.factor(u, dXref, border, counter, method="condensed")
    assert counter["lu_fallbacks"] == 2


def test_householder_factors_and_triangular_inverse() -> None:
    rng = np.random.default_rng(11)
    local = rng.standard_normal((5, 30, 22))
    local[2, 1:, 0] = 0.0  # a column already reduced: LAPACK's tau = 0 (identity reflector)
    local[3] = np.triu(local[3]) + 5.0 * np.eye(30, 22)  # every column reduced (and cond ~ 10)
    VT, TT, Rinv = _householder(local.copy())
    eye = np.eye(30)
    QT = eye - VT.transpose(0, 2, 1) @ TT @ VT
    np.testing.assert_allclose(
        QT @ QT.transpose(0, 2, 1), np.broadcast_to(eye, QT.shape), atol=1e-14
    )
    rotated = QT @ local
    np.testing.assert_allclose(rotated[:, 22:], 0.0, atol=1e-13)
    R = rotated[:, :22]
    np.testing.assert_allclose(np.tril(R, -1), 0.0, atol=1e-13)
    np.testing.assert_allclose(Rinv @ R, np.broadcast_to(np.eye(22), R.shape), atol=1e-12)
    for s in (1, 2, 7, 18, 19, 36, 37):
        U = np.triu(rng.standard_normal((4, s, s))) + 4.0 * np.eye(s)
        inverse = np.linalg.inv(U)
        _invert_upper(U)
        np.testing.assert_allclose(U, inverse, rtol=0, atol=1e-13)
    singular = local.copy()
    singular[1, :, 5] = singular[1, :, 3]  # dependent columns: a zero diagonal entry of R
    assert _householder(singular) is None
    np.testing.assert_array_equal(np.triu(TT, 1), 0.0)  # T^T: lower triangular
    np.testing.assert_array_equal(np.tril(Rinv, -1), 0.0)


def _family(monkeypatch, method: str):
    """The quintic Hopf family through its fold of cycles, factorised by ``method``."""
    # the engine's corrector factorises through Collocation.factor, which reads LU_METHOD
    monkeypatch.setattr(colloc, "LU_METHOD", method)
    prob = quintic_hopf()
    hb = hopf_point(prob, [0.0, 0.0], [0.0])
    return continue_cycles(prob, hb, 0, (-1.0, 0.5), settings=Settings(ds=0.01, ds_max=0.05))


def test_family_through_a_fold_is_unchanged(monkeypatch) -> None:
    """Near the fold of cycles the unbordered system is singular; the family, its fold and
    its closed form are the same with either factorisation."""
    br = {m: _family(monkeypatch, m) for m in ("superlu", "condensed")}
    old, new = br["superlu"], br["condensed"]
    assert new.status is Status.REACHED_BOUND and len(new) == len(old)
    assert new.counters["lu_fallbacks"] == 0 and old.counters["lu_fallbacks"] == 0
    np.testing.assert_allclose(new.p, old.p, rtol=0, atol=1e-9)
    np.testing.assert_allclose(new.period, old.period, rtol=1e-10)
    assert [s.kind for s in new.special_points] == ["LPC"]
    lpc = new.special_points[0]
    assert abs(lpc.p[0] + 0.25) < 1e-9 and abs(lpc.p[0] - old.special_points[0].p[0]) < 1e-11
    for i in range(len(new)):
        r2 = new.amplitude[i] ** 2  # closed form: mu = r^4 - r^2 on a circle of radius r
        assert abs(new.p[i, 0] - (r2**2 - r2)) < 1e-8
    assert np.allclose(new.period, 2 * math.pi, atol=1e-8)
