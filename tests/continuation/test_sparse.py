"""Bratu-Gelfand: the fold of a sparse (tridiagonal) system, through the sparse path."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from benchmark_problems import BRATU, LORENZ_L1, LORENZ_OMEGA, LORENZ_R_HOPF, bratu

import continuation._palc as palc
from continuation import (
    Problem,
    Settings,
    Status,
    assert_branch_consistent,
    continue_equilibria,
    switch_branch,
)
from continuation._palc import Factorization


def bratu_branch(N: int, **kw):
    prob = bratu(N, **kw)
    # Up the lower branch from u = 0, lam = 0, round the fold, stop when max u reaches 3.
    return continue_equilibria(
        prob, "lam", (0.0, 4.0), Settings(ds_max=0.3), state_bounds=[(-1.0, 3.0)] * N
    )


def check_fold(br, N: int) -> None:
    lam_ref, umax_ref = BRATU[N]
    assert_branch_consistent(br)
    assert br.status is Status.REACHED_STATE_BOUND
    # landed on the state bound (the symmetric twin node agrees up to rounding)
    assert 3.0 in br.x[-1] and abs(br.x[-1].max() - 3.0) < 1e-12
    (lp,) = br.points("LP")
    assert lp.converged
    assert abs(lp.p[0] - lam_ref) < 1e-8
    assert abs(lp.x.max() - umax_ref) < 1e-8
    assert lp.unstable_change == (0, 1)  # one real eigenvalue crosses zero there
    crit = lp.eigenvalues[np.argmin(np.abs(lp.eigenvalues))]
    assert abs(crit) < 1e-6 * N**2 and crit.imag == 0.0
    # The branch turns back after the fold: the last parameter value is below lam*.
    assert br.param_values[-1] < lam_ref - 0.1
    assert br.param_values.max() <= lam_ref + 1e-12
    assert set(sp.kind for sp in br.special_points) == {"EP", "LP"}


@pytest.mark.parametrize("sparse", [False, True], ids=["dense", "sparse"])
@pytest.mark.parametrize("N", [10, 15])
def test_bratu_small(N: int, sparse: bool) -> None:
    check_fold(bratu_branch(N, sparse=sparse), N)


@pytest.mark.parametrize("direction", ["both", "forward", "backward"])
def test_bratu_perturbed_start_mid_branch(direction: str) -> None:
    # Start on the lower branch at lam = 2 from a perturbed guess u = 0.05.
    N = 15
    br = continue_equilibria(
        bratu(N, lam=2.0, u0=0.05), "lam", (0.0, 4.0), Settings(ds_max=0.3), direction,
        state_bounds=[(-1.0, 3.0)] * N,
    )  # fmt: skip
    assert_branch_consistent(br)
    assert br.param_values[br.start_index] == 2.0
    if direction == "backward":
        assert br.status is Status.REACHED_BOUND and br.param_values[-1] == 0.0
        assert not br.points("LP")
        return
    check_fold(br, N)
    if direction == "both":
        assert br.param_values[0] == 0.0  # the backward end landed on lam = 0
        np.testing.assert_allclose(br.x[0], 0.0, atol=1e-12)


@pytest.mark.parametrize("N", [10, 15, 50])
def test_bratu_finite_difference_jacobian(N: int) -> None:
    check_fold(bratu_branch(N, jac=False), N)


def test_bratu_50_sparse_path_matches_dense(monkeypatch) -> None:
    # Count SuperLU factorisations and forbid dense LU during the sparse run.
    calls = {"splu": 0}
    real_splu = palc.spla.splu

    def counting_splu(M, *a, **k):
        calls["splu"] += 1
        return real_splu(M, *a, **k)

    def no_dense(*a, **k):
        raise AssertionError("dense LU used on the sparse path")

    monkeypatch.setattr(palc.spla, "splu", counting_splu)
    monkeypatch.setattr(palc.sla, "lu_factor", no_dense)
    sparse = bratu_branch(50, sparse=True)
    monkeypatch.undo()
    assert calls["splu"] > 2 * len(sparse)
    check_fold(sparse, 50)
    dense = bratu_branch(50, sparse=False)
    check_fold(dense, 50)
    # Same steps, same points (up to rounding of the two LU codes).
    assert len(dense) == len(sparse)
    np.testing.assert_allclose(sparse.x, dense.x, atol=1e-9)
    np.testing.assert_allclose(sparse.param_values, dense.param_values, atol=1e-10)
    np.testing.assert_array_equal(sparse.n_unstable, dense.n_unstable)
    (lp_s,), (lp_d,) = sparse.points("LP"), dense.points("LP")
    assert abs(lp_s.p[0] - lp_d.p[0]) < 1e-10
    assert lp_s.data["a"] == pytest.approx(lp_d.data["a"], rel=1e-6)


def test_bratu_arpack_eigenvalues_match_dense() -> None:
    # Force the large-system rule (ARPACK, 6 rightmost eigenvalues) on N = 50.
    prob = bratu(50)
    kw = dict(state_bounds=[(-1.0, 3.0)] * 50)
    dense = continue_equilibria(prob, "lam", (0.0, 4.0), Settings(ds_max=0.3), **kw)
    arpack = continue_equilibria(
        prob, "lam", (0.0, 4.0), Settings(ds_max=0.3, dense_eig_max_n=10, n_sparse_eigs=6), **kw
    )
    assert_branch_consistent(arpack)
    np.testing.assert_array_equal(arpack.n_unstable, dense.n_unstable)
    assert np.all(np.isnan(arpack.eigenvalues[:, 6:]))
    np.testing.assert_allclose(arpack.eigenvalues[:, :6], dense.eigenvalues[:, :6], rtol=1e-8)
    (lp,) = arpack.points("LP")
    assert abs(lp.p[0] - BRATU[50][0]) < 1e-8


def test_factorization_determinant_sign_sparse_vs_dense() -> None:
    rng = np.random.default_rng(3)
    for _ in range(5):
        M = rng.standard_normal((7, 7))
        sign_d, log_d = Factorization(M).log_abs_det_sign()
        sign_s, log_s = Factorization(sp.csc_matrix(M)).log_abs_det_sign()
        ref_sign, ref_log = np.linalg.slogdet(M)
        assert sign_d == ref_sign == sign_s
        assert log_d == pytest.approx(ref_log) and log_s == pytest.approx(ref_log)


def lorenz_plus_modes(n_extra: int) -> Problem:
    """Lorenz with ``n_extra`` decoupled stable modes x_k' = -k x_k, sparse Jacobian."""
    rates = np.arange(1.0, n_extra + 1.0)

    def f(x, p):
        r, b, s = p
        head = [s * (x[1] - x[0]), r * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - b * x[2]]
        return np.concatenate([head, -rates * x[3:]])

    def J(x, p):
        r, b, s = p
        L = sp.csc_matrix([[-s, s, 0.0], [r - x[2], -1.0, -x[0]], [x[1], x[0], -b]])
        return sp.block_diag([L, sp.diags(-rates)], format="csc")

    return Problem(f, np.zeros(3 + n_extra), [0.5, 8.0 / 3.0, 10.0], jac=J)


@pytest.mark.parametrize("arpack", [False, True], ids=["dense-eig", "arpack-eig"])
def test_sparse_lorenz_bp_switch_and_hopf(arpack: bool) -> None:
    # The BP and HB location, the adjoint and branch switching through the sparse path.
    n_extra = 27
    s = Settings(ds_max=0.5, dense_eig_max_n=10 if arpack else 200)
    trivial = continue_equilibria(lorenz_plus_modes(n_extra), 0, (0.0, 30.0), s)
    assert_branch_consistent(trivial)
    (bp,) = trivial.points("BP")
    assert bp.converged and abs(bp.p[0] - 1.0) < 1e-7
    cpm = switch_branch(trivial, bp)
    assert_branch_consistent(cpm)
    np.testing.assert_allclose(cpm.x[:, 3:], 0.0, atol=1e-12)
    hbs = cpm.points("HB")
    assert len(hbs) == 2
    for hb in hbs:
        assert hb.converged
        assert abs(hb.p[0] - LORENZ_R_HOPF) < 1e-7
        assert abs(hb.data["omega"] - LORENZ_OMEGA) < 1e-8 * LORENZ_OMEGA
        assert hb.data["l1"] == pytest.approx(LORENZ_L1, rel=1e-6)
    if arpack:
        assert np.all(np.isnan(cpm.eigenvalues[:, 8:]))
