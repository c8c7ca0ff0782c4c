"""Floquet multipliers: the periodic QR iteration on products of factors, and a stiff system.

The factor tests use products whose eigenvalues are known exactly by construction
(``M_g = S_{g+1} D_g S_g^{-1}`` with ``S_K = S_0``, so ``M_{K-1} ... M_0 = S_0 D S_0^{-1}``);
the stiff 12-state cycle is compared with the monodromy matrix of its variational equations
integrated by ``solve_ivp`` (Radau, rtol 1e-9) from a point of the collocated orbit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from benchmark_problems import stiff12, stiff12_hopf
from scipy.integrate import solve_ivp

from continuation import Settings, SpecialPoint, Status, continue_cycles
from continuation._colloc_floquet import count_unstable, multipliers_from_maps


def conjugated_factors(blocks: list[np.ndarray], seed: int) -> np.ndarray:
    """Factors ``S_{g+1} B_g S_g^{-1}`` with random well-conditioned ``S`` (``S_K = S_0``)."""
    rng = np.random.default_rng(seed)
    n = blocks[0].shape[0]
    S = [np.eye(n) + 0.5 * rng.standard_normal((n, n)) for _ in blocks]
    S.append(S[0])
    return np.array([S[g + 1] @ B @ np.linalg.inv(S[g]) for g, B in enumerate(blocks)])


def test_huge_dynamic_range_keeps_the_unit_multiplier() -> None:
    """Multipliers e^140, 1, e^-360 (a near-homoclinic spread): the plain product loses 1."""
    lam = np.array([7.0, 0.0, -18.0])
    T, K = 20.0, 40
    Ms = conjugated_factors([np.diag(np.exp(lam * T / K))] * K, seed=1)
    mu, sweeps, _ = multipliers_from_maps(Ms)
    ref = np.exp(lam * T)
    assert abs(mu[0] / ref[0] - 1.0) < 1e-10
    assert abs(mu[1] - 1.0) < 1e-10
    assert abs(mu[2] / ref[2] - 1.0) < 1e-6 and sweeps <= 4
    P = np.eye(3)
    for M in Ms:
        P = M @ P
    plain = np.linalg.eigvals(P)
    assert np.min(np.abs(plain - 1.0)) > 1.0  # what the plain product would have reported


@pytest.mark.parametrize(
    "A",
    [
        np.array([[-0.1, -2.0, 0.0], [2.0, -0.1, 0.0], [0.0, 0.0, -1.0]]),  # complex pair
        np.array([[0.0, -math.pi / 5, 0.0], [math.pi / 5, 0.0, 0.0], [0.0, 0.0, 0.0]]),  # -1,-1,1
        np.array([[3.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -4.0]]),  # e^15, 1, e^-20
    ],
)
def test_clusters_and_signs(A: np.ndarray) -> None:
    T, K = 5.0, 40
    Ms = conjugated_factors([sla.expm(A * T / K)] * K, seed=2)
    mu, _, _ = multipliers_from_maps(Ms)
    ref = np.linalg.eigvals(sla.expm(A * T))
    for z in ref:
        assert np.min(np.abs(mu - z)) < 1e-9 * max(1.0, abs(z))
    # warm start from the converged basis: the same multipliers in one sweep
    mu2, sweeps, _ = multipliers_from_maps(Ms, multipliers_from_maps(Ms)[2])
    assert np.allclose(np.sort_complex(mu2), np.sort_complex(mu), rtol=1e-10, atol=1e-12)
    assert sweeps <= 1


def test_count_unstable_excludes_the_trivial_multiplier() -> None:
    mu = np.array([-1.5, 1.0 + 1e-9, 0.3 + 1.2j, 0.3 - 1.2j, 0.5])
    assert count_unstable(mu) == (3, 1, 2)


# -- a stiff 12-state cycle (the size of the target application) -------------------------------
def test_stiff_cycle_multipliers_against_variational_integration() -> None:
    prob = stiff12()
    x_h, hi = stiff12_hopf(prob)  # bisection on the leading real part along the equilibria
    ev, V = np.linalg.eig(prob.jac_x_dense(x_h, np.array([1.0, hi])))
    upper = np.flatnonzero(ev.imag > 0)
    k = int(upper[np.argmin(np.abs(ev.real[upper]))])
    hb = SpecialPoint("HB", 0, x_h, [1.0, hi], True, data={"omega": ev[k].imag, "q": V[:, k]})
    br = continue_cycles(prob, hb, 1, (1.0, hi + 0.8), settings=Settings(ds=0.01, ds_max=0.2))
    assert br.status is Status.REACHED_BOUND, br.message
    assert np.all(br.stable) and br.special_points == ()
    assert np.max(br.trivial_multiplier_error) < 1e-6
    i = len(br) - 1
    T, p = br.period[i], br.p[i]
    x0 = br.orbit(i, 2)[1][0]

    def variational(t, y):
        M = y[12:].reshape(12, 12)
        J = prob.jac_x_dense(y[:12], p)
        return np.concatenate([prob.rhs(y[:12], p), (J @ M).ravel()])

    def variational_jac(t, y):
        # d vec(J M) / d vec(M) = J ⊗ I for row-major vec; the dependence of J on x in the
        # M-equations is left out of the implicit solver's Newton matrix (it only slows it)
        J = prob.jac_x_dense(y[:12], p)
        return sla.block_diag(J, np.kron(J, np.eye(12)))

    sol = solve_ivp(
        variational,
        (0.0, T),
        np.concatenate([x0, np.eye(12).ravel()]),
        method="Radau",
        rtol=1e-9,
        atol=1e-12,
        jac=variational_jac,
    )
    assert sol.success
    assert np.max(np.abs(sol.y[:12, -1] - x0)) < 1e-7  # the collocated orbit closes
    M = sol.y[12:, -1].reshape(12, 12)
    ref = np.linalg.eigvals(M)
    got = br.multipliers[i]
    ref_sorted = ref[np.argsort(-np.abs(ref))]
    # Measured: 1 agrees to 1.1e-9 (the integration's rtol), the pair 1.4e-3 ± 4.3e-4i and
    # 3.5e-7 to < 1e-12; the strongly damped
    # modes come out as ~6e-8 instead of ~1e-14 and below: Gauss collocation is A- but not
    # L-stable (its amplification tends to ±1 for h λ -> -inf), so stiff multipliers are
    # overestimated, though always inside the unit circle.
    assert np.max(np.abs(got - ref_sorted)) < 1e-6
    assert np.max(np.abs(got[:4] - ref_sorted[:4])) < 1e-8
