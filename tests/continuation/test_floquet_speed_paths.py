"""The fast paths of the periodic QR iteration against plain-numpy second implementations.

``_qr_sweep`` calls LAPACK's geqrf/orgqr directly and leaves R's diagonal signs free; the
reference here is the textbook sweep with ``numpy.linalg.qr`` normalised to a positive
diagonal. Householder QR of a column-sign-flipped matrix gives exactly the same Q, so the
orthogonal factors must agree bit for bit up to column signs, and the R factors up to row
and column signs. The vectorised convergence tests are compared with direct loops over the
splits, the sign bookkeeping with products whose (negative) multipliers are known exactly,
and the interval maps with the block matrix built whole (the former construction).
"""

from __future__ import annotations

import itertools
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.linalg as sla

from continuation._colloc_floquet import (
    _CLUSTER_SPAN,
    _COUPLING_TOL,
    _LOG_NEGLIGIBLE,
    _SEPARATION,
    _all_separated_converged,
    _converged_boundaries,
    _qr_sweep,
    interval_maps,
    multipliers_from_maps,
)


def conjugated(diags: np.ndarray, seed: int) -> np.ndarray:
    """Factors ``S_{g+1} diag(d_g) S_g^{-1}`` (``S_K = S_0``), product ``S_0 diag(Π d) S_0^-1``."""
    rng = np.random.default_rng(seed)
    K, n = diags.shape
    S = [np.eye(n) + 0.3 * rng.standard_normal((n, n)) for _ in range(K)]
    S.append(S[0])
    return np.array([S[g + 1] @ np.diag(diags[g]) @ np.linalg.inv(S[g]) for g in range(K)])


def reference_sweep(Ms: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sweep with numpy's QR, normalised to a positive diagonal of R."""
    Rs = np.empty_like(Ms)
    for g, M in enumerate(Ms):
        Q, R = np.linalg.qr(M @ Q)
        s = np.where(np.diag(R) < 0.0, -1.0, 1.0)
        Q = Q * s[None, :]
        Rs[g] = s[:, None] * R
    return Q, Rs


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sweep_equals_numpy_qr_up_to_signs(seed: int) -> None:
    rng = np.random.default_rng(seed)
    K, n = 40, 12
    Ms = rng.standard_normal((K, n, n)) * np.exp(rng.uniform(-3.0, 3.0, (K, 1, n)))
    Q0, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Rs = np.empty((K, n, n))
    Q = Q0
    Qr = Q0
    for _ in range(3):  # chained sweeps: the sign freedom must not accumulate
        Q = _qr_sweep(Ms, Q, Rs)
        Qr, Rr = reference_sweep(Ms, Qr)
        col_sign = np.sign(Q[0] * Qr[0])
        assert np.array_equal(Q * col_sign[None, :], Qr)
        # R_ref = diag(±1) R diag(±1) (its own normalisation, and the flipped columns of the
        # input M Q): equal in modulus entry by entry
        assert np.array_equal(np.abs(np.triu(Rs)), np.abs(Rr))


def test_negative_and_separated_multipliers_keep_their_signs() -> None:
    """Real multipliers -e^14, -1 (odd counts of negative factors) and +e^28 (an even count).

    Every split above the negligible level is separated by more than 1e3, so each of these
    multipliers ends in its own 1x1 block, where its sign comes from the sign bookkeeping.
    """
    K = 40
    diags = np.tile(np.exp([0.7, 0.35, 0.0, -0.5, -0.8]), (K, 1))
    diags[[2, 9], 0] *= -1.0  # two negative factors: positive product
    diags[[0, 3, 11], 1] *= -1.0  # three: negative
    diags[[5], 2] *= -1.0  # one: negative (the unit multiplier becomes -1)
    Ms = conjugated(diags, seed=4)
    ref = np.prod(diags, axis=0)
    mu, sweeps, Q = multipliers_from_maps(Ms)
    assert sweeps >= 2 and Q is not None
    big = np.abs(ref) > np.exp(_LOG_NEGLIGIBLE)
    assert np.array_equal(np.sign(ref[big]), [1.0, -1.0, -1.0])
    np.testing.assert_allclose(mu[:3], ref[big], rtol=1e-9)
    assert np.all(np.abs(mu[3:]) < np.exp(_LOG_NEGLIGIBLE))
    # the warm start from the returned (sign-free) basis gives the same multipliers
    mu2, sweeps2, _ = multipliers_from_maps(Ms, Q)
    np.testing.assert_allclose(mu2[:3], ref[big], rtol=1e-9)
    assert sweeps2 <= sweeps


def reference_boundaries(W: np.ndarray, logd: np.ndarray) -> np.ndarray:
    n = W.shape[0]
    ok = np.zeros(n + 1, dtype=bool)
    for b in range(1, n):
        coupling = max(np.linalg.norm(W[b:, :b]), np.linalg.norm(W[:b, b:]))
        ok[b] = bool(np.min(logd[:b]) >= np.max(logd[b:]) and coupling <= _COUPLING_TOL)
    return ok


def reference_all_converged(ok: np.ndarray, logd: np.ndarray) -> bool:
    n = logd.size
    rise = np.diff(logd) > _SEPARATION
    if np.any(rise & (logd[1:] >= _LOG_NEGLIGIBLE)):
        return False
    for b in range(1, n):
        if np.min(logd[:b]) < _LOG_NEGLIGIBLE:
            break
        if np.min(logd[:b]) - np.max(logd[b:]) > _SEPARATION and not ok[b]:
            return False
    cuts = [0, *[b for b in range(1, n) if ok[b]], n]
    for a, b in itertools.pairwise(cuts):
        if np.max(logd[a:b]) - max(np.min(logd[a:b]), _LOG_NEGLIGIBLE) > _CLUSTER_SPAN:
            return False
    return True


def test_vectorised_convergence_tests_equal_the_loops() -> None:
    rng = np.random.default_rng(7)
    n = 12
    n_true = 0
    for _ in range(400):
        # nearly block-diagonal orthogonal-like W: couplings 1e-16..1e-8 between random blocks,
        # never within 1e-3 (relative) of the tolerance, so round-off cannot flip a decision
        cuts = np.sort(rng.choice(np.arange(1, n), rng.integers(0, 6), replace=False))
        W = np.zeros((n, n))
        for a, b in itertools.pairwise([0, *cuts, n]):
            W[a:b, a:b] = rng.standard_normal((b - a, b - a))
        scale = 10.0 ** rng.uniform(-16.0, -8.0, (n, n))
        W += np.where(W == 0.0, scale * rng.standard_normal((n, n)), 0.0)
        logd = np.sort(rng.uniform(-40.0, 3.0, n))[::-1]
        if rng.random() < 0.3:  # an unsettled ordering
            i = rng.integers(0, n - 1)
            logd[[i, i + 1]] = logd[[i + 1, i]]
        ref = reference_boundaries(W, logd)
        near = [
            abs(max(np.linalg.norm(W[b:, :b]), np.linalg.norm(W[:b, b:])) / _COUPLING_TOL - 1.0)
            < 1e-3
            for b in range(1, n)
        ]
        if any(near):
            continue
        ok = _converged_boundaries(W, logd)
        assert np.array_equal(ok, ref)
        got = _all_separated_converged(ok, logd)
        assert got == reference_all_converged(ok, logd)
        n_true += got
    assert n_true > 0  # both outcomes were exercised


def test_interval_maps_equal_the_one_array_construction() -> None:
    """The split construction of the interval blocks against the block matrix built whole and
    sliced (the former code): bit for bit; and against a dense solve of each interval."""
    rng = np.random.default_rng(11)
    nt, nc, n = 6, 4, 5
    col = SimpleNamespace(
        ntst=nt, ncol=nc, n=n, Dg=rng.standard_normal((nc, nc + 1)),
        Lg=rng.standard_normal((nc, nc + 1)), h=rng.uniform(0.05, 0.3, nt),
    )  # fmt: skip
    Jx = rng.standard_normal((nt, nc, n, n))
    T = 3.7
    eye = np.eye(n)
    B = (
        col.Dg[None, :, None, :, None] * eye[None, None, :, None, :]
        - (T * col.h)[:, None, None, None, None]
        * col.Lg[None, :, None, :, None]
        * Jx[:, :, :, None, :]
    ).reshape(nt, nc * n, (nc + 1) * n)
    ref = np.linalg.solve(B[:, :, n:], -B[:, :, :n])[:, -n:, :]
    got = interval_maps(col, T, Jx)
    assert np.array_equal(got, ref)
    for j in range(nt):  # one interval at a time with scipy's dense solver
        Y = sla.solve(B[j, :, n:], -B[j, :, :n])
        np.testing.assert_allclose(got[j], Y[-n:], rtol=1e-10, atol=1e-12 * np.abs(Y).max())
