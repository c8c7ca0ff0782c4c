"""Floquet multipliers of a collocated periodic orbit, without forming the monodromy product.

1. *Condensation of parameters*: on each mesh interval the linearised collocation equations
   ``x' = T J(tau) x`` tie the ``ncol + 1`` node values together; eliminating the interior
   nodes gives the interval transfer matrix ``M_j`` with ``x(tau_{j+1}) = M_j x(tau_j)``. These
   are the very matrices of the Newton system, so the multipliers belong to the discretisation
   that was solved.
2. The monodromy matrix is ``M = M_{ntst-1} ... M_0``. Multiplying it out loses every
   multiplier smaller than ``eps * ||M||`` (the trivial multiplier 1 included) when the orbit
   is strongly unstable, e.g. near a homoclinic orbit where ``||M||`` reaches ``1e30``. Instead
   a *periodic QR (orthogonal) iteration* is run on the factors: ``M_j Q_j = Q_{j+1} R_j``
   with orthogonal ``Q`` and upper-triangular ``R``, repeated over the period until ``Q`` returns
   to itself. Then ``Q_0^T M Q_0 = W R_{ntst-1} ... R_0`` with ``W = Q_0^T Q_ntst`` block
   diagonal, and each multiplier is the product of the diagonal entries of the factors (or
   the eigenvalues of a small diagonal block for a cluster of multipliers of similar modulus,
   e.g. a complex pair). Every operation is an orthogonal transformation of one factor, so the
   multipliers are those of slightly perturbed factors ``M_j + E_j`` with
   ``||E_j|| ~ eps ||M_j||`` — the periodic Schur decomposition's backward stability, obtained
   here by unshifted iteration, which converges quickly because splits are only required
   where the moduli differ by more than 1e3 (clusters spanning less than 1e8 are solved as
   dense blocks, accurate relative to their largest member).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import scipy.linalg as sla

from ._colloc import Collocation

# A boundary between two groups of multipliers is accepted once the orthogonal factor W
# couples them by less than this (a perturbation of one factor of the product, see below).
_COUPLING_TOL = 1e-12
# Splits whose modulus ratio exceeds this must converge before the iteration stops; closer
# ones may stay inside a cluster (solved as a small dense block) of span at most _CLUSTER_SPAN.
_SEPARATION = np.log(1e3)
_CLUSTER_SPAN = np.log(1e8)
_MAX_SWEEPS = 25
# Plain product when prod ||M_j||_F <= 1e4 (errors ~ K eps 1e4 ~ 1e-10).
_LOG_PLAIN_PRODUCT = np.log(1e4)
# Multipliers below this modulus matter only as "deep inside the circle" (stability, tests).
_LOG_NEGLIGIBLE = np.log(1e-3)


def interval_maps(col: Collocation, T: float, Jx: np.ndarray) -> np.ndarray:
    """Transfer matrices ``M_j`` of the linearised collocation system, ``(ntst, n, n)``.

    Parameters
    ----------
    col : Collocation
        The discretisation (mesh, basis).
    T : float
        Period.
    Jx : ndarray
        ``∂f/∂x`` at the Gauss points, ``(ntst, ncol, n, n)``.
    """
    nt, nc, n = col.ntst, col.ncol, col.n
    eye = np.eye(n)
    Th = (T * col.h)[:, None, None, None, None]
    # h_j times the collocation block of interval j, D[k,l] I - T h_j L[k,l] J_jk, built as
    # its first-node columns and the others, each contiguous for the batched solve (which
    # copied the strided slices of one array before): the same numbers, bit for bit
    left = (
        col.Dg[None, :, None, :1, None] * eye[None, None, :, None, :]
        - Th * col.Lg[None, :, None, :1, None] * Jx[:, :, :, None, :]
    ).reshape(nt, nc * n, n)
    rest = (
        col.Dg[None, :, None, 1:, None] * eye[None, None, :, None, :]
        - Th * col.Lg[None, :, None, 1:, None] * Jx[:, :, :, None, :]
    ).reshape(nt, nc * n, nc * n)
    # interior nodes and the right end; solve(A, -b) = -solve(A, b) exactly (A's LU is shared)
    Y = np.linalg.solve(rest, left)
    return -Y[:, -n:, :]


def _scaled_block_product(Rs: np.ndarray, a: int, b: int) -> tuple[np.ndarray, float]:
    """``R_{K-1}[a:b,a:b] ... R_0[a:b,a:b]`` as ``(P, log_scale)`` without overflow.

    ``Rs`` holds the factors in LAPACK's ``geqrf`` layout: R on and above the diagonal, the
    Householder vectors (ignored here) below it.
    """
    P = np.eye(b - a)
    log_scale = 0.0
    for R in np.triu(Rs[:, a:b, a:b]):
        P = R @ P
        s = float(np.abs(P).max())
        if s == 0.0 or not math.isfinite(s):
            return P, log_scale
        P /= s
        log_scale += np.log(s)  # numpy log, not math.log: the same bits as before
    return P, log_scale


# LAPACK's Householder QR called directly: numpy's qr wraps the same two routines (geqrf, then
# orgqr for Q; the same Q and R bit for bit) in ~20 us of checks and copies per call, which
# was most of the cost of a sweep over 40 factors of size 12.
_GEQRF, _ORGQR = sla.get_lapack_funcs(("geqrf", "orgqr"), (np.zeros((1, 1)),))


def _qr_sweep(Ms: np.ndarray, Q: np.ndarray, out: np.ndarray) -> np.ndarray:
    """One sweep ``Ms[g] Q_g = Q_{g+1} R_g`` from ``Q_0 = Q``; returns ``Q_K``.

    ``out[g]`` receives ``R_g`` in geqrf layout (R on and above the diagonal). No sign
    convention is imposed on R's diagonal: Householder QR of ``A S`` (S = diag(±1)) gives
    exactly the Q of ``A`` and ``R S``, so the Q's, and with them the convergence test, are
    bit for bit those of an iteration normalised to a positive diagonal; the signs are
    accounted for where the multipliers are formed.
    """
    n = Q.shape[0]
    lwork = 64 * n
    for g in range(Ms.shape[0]):
        qr, tau, _, info = _GEQRF(Ms[g] @ Q, lwork=lwork, overwrite_a=True)
        if info != 0:
            raise np.linalg.LinAlgError(f"geqrf failed on Floquet factor {g} (info {info})")
        Q, _, info = _ORGQR(qr, tau, lwork=lwork)
        if info != 0:
            raise np.linalg.LinAlgError(f"orgqr failed on Floquet factor {g} (info {info})")
        out[g] = qr
    return Q


def multipliers_from_maps(
    Ms: np.ndarray, Q0: np.ndarray | None = None
) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Eigenvalues of ``M_{K-1} ... M_0`` by periodic orthogonal iteration.

    Parameters
    ----------
    Ms : ndarray
        Factors ``(K, n, n)``, applied in the order ``Ms[0]`` first.
    Q0 : ndarray, optional
        Orthogonal starting basis, e.g. the final one of a neighbouring orbit on the branch:
        the iteration then starts next to its fixed point and needs about two sweeps.

    Returns
    -------
    mu : ndarray
        The ``n`` multipliers, complex, sorted by decreasing modulus.
    sweeps : int
        Number of sweeps over the period used (0: the plain product was safe).
    Q : ndarray or None
        Final orthogonal basis (a warm start for the next call), None for the plain product.
    """
    K, n, _ = Ms.shape
    # When the factors cannot amplify rounding errors (the product of their norms is
    # moderate), the plain product is backward stable enough: its eigenvalues carry errors
    # of at most ~K eps prod ||M_j||, and it costs one pass. Otherwise iterate.
    log_norm_bound = float(np.sum(np.log(np.linalg.norm(Ms, axis=(1, 2)))))
    if log_norm_bound <= _LOG_PLAIN_PRODUCT:
        P = np.eye(n)
        for M in Ms:
            P = M @ P
        mu = np.linalg.eigvals(P).astype(complex)
        return mu[np.argsort(-np.abs(mu), kind="stable")], 0, Q0
    Q_start = np.eye(n) if Q0 is None else Q0
    # from the identity the ordering by modulus needs a sweep to settle
    min_sweeps = 2 if Q0 is None else 1
    Rs = np.empty((K, n, n))
    with np.errstate(divide="ignore"):
        for sweep in range(1, _MAX_SWEEPS + 1):
            Q = _qr_sweep(Ms, Q_start, Rs)
            W = Q_start.T @ Q
            diag = np.einsum("gii->gi", Rs)
            logd = np.sum(np.log(np.abs(diag)), axis=0)
            boundaries = _converged_boundaries(W, logd)
            Q_start = Q
            if sweep >= min_sweeps and _all_separated_converged(boundaries, logd):
                break
    # sign of each diagonal product (a multiplier's sign when its block is 1x1)
    sign = np.prod(np.where(diag < 0.0, -1.0, 1.0), axis=0)
    cuts = [0, *[b for b in range(1, n) if boundaries[b]], n]
    mu = []
    for a, b in itertools.pairwise(cuts):
        if b - a == 1:
            w = W[a, a]
            mu.append(sign[a] * np.copysign(1.0, w) * np.exp(logd[a]) if w != 0 else 0.0)
            continue
        P, log_scale = _scaled_block_product(Rs, a, b)
        ev = np.linalg.eigvals(W[a:b, a:b] @ P)
        mu.extend(ev * np.exp(log_scale))
    mu = np.asarray(mu, dtype=complex)
    order = np.argsort(-np.abs(mu), kind="stable")
    return mu[order], sweep, Q_start


def _converged_boundaries(W: np.ndarray, logd: np.ndarray) -> np.ndarray:
    """``ok[b]``: the split between multipliers ``[:b]`` and ``[b:]`` is converged.

    Dropping the off-diagonal blocks of ``W`` is a perturbation of one orthogonal factor of
    the product (not of the product itself), so its effect on each multiplier is bounded by
    the coupling times that multiplier's own condition number, whatever ``||M||`` is.
    """
    n = W.shape[0]
    # Frobenius norms of every corner block at once: LL[b, b-1] = ||W[b:, :b]||²,
    # UR[b-1, b] = ||W[:b, b:]||² (sums of squares accumulated towards the corners).
    S = W * W
    LL = np.cumsum(np.cumsum(S[::-1], axis=0)[::-1], axis=1)
    UR = np.cumsum(np.cumsum(S[:, ::-1], axis=1)[:, ::-1], axis=0)
    b = np.arange(1, n)
    coupling = np.sqrt(np.maximum(LL[b, b - 1], UR[b - 1, b]))
    # min(logd[:b]) >= max(logd[b:]): the ordering by modulus holds across the split
    head_min = np.minimum.accumulate(logd)[:-1]
    tail_max = np.maximum.accumulate(logd[::-1])[::-1][1:]
    ok = np.zeros(n + 1, dtype=bool)
    ok[1:n] = (head_min >= tail_max) & (coupling <= _COUPLING_TOL)
    return ok


def _all_separated_converged(ok: np.ndarray, logd: np.ndarray) -> bool:
    """Whether the converged splits leave only clusters that a dense eigensolver handles.

    Required: the ordering by modulus has settled; every split between multipliers of
    moduli ratio above 1e3 has converged (those converge at least 1e3 times per sweep); and
    each cluster between converged splits spans at most 1e8 in modulus, so its dense block
    gives each of its multipliers to ~1e-8 of the cluster's largest. Multipliers below
    ``_NEGLIGIBLE`` only need to come out negligible: splits and spans below it are ignored
    (stiff problems have many such modes, whose subspaces converge slowly in floating point).
    """
    n = logd.size
    rise = np.diff(logd) > _SEPARATION
    if np.any(rise & (logd[1:] >= _LOG_NEGLIGIBLE)):
        return False  # the ordering by modulus has not settled yet (above negligible)
    # splits b = 1..n-1 while min(logd[:b]) is not negligible (it only decreases with b)
    head_min = np.minimum.accumulate(logd)[:-1]
    tail_max = np.maximum.accumulate(logd[::-1])[::-1][1:]
    live = head_min >= _LOG_NEGLIGIBLE
    if np.any(live & (head_min - tail_max > _SEPARATION) & ~ok[1:n]):
        return False
    cuts = [0, *np.flatnonzero(ok[1:n]) + 1, n]
    for a, b in itertools.pairwise(cuts):
        block = logd[a:b]
        if block.max() - max(block.min(), _LOG_NEGLIGIBLE) > _CLUSTER_SPAN:
            return False
    return True


def floquet_multipliers(
    col: Collocation, T: float, Jx: np.ndarray, Q0: np.ndarray | None = None
) -> tuple[np.ndarray, int, np.ndarray | None]:
    """Floquet multipliers of the collocated orbit (see the module docstring)."""
    return multipliers_from_maps(interval_maps(col, T, Jx), Q0)


def trivial_index(mu: np.ndarray) -> int:
    """Index of the multiplier taken as the trivial one (nearest to 1)."""
    return int(np.argmin(np.abs(mu - 1.0)))


def count_unstable(mu: np.ndarray) -> tuple[int, int, int]:
    """Nontrivial multipliers outside the unit circle: (total, real negative, complex)."""
    keep = np.ones(mu.size, dtype=bool)
    keep[trivial_index(mu)] = False
    m = mu[keep]
    outside = np.abs(m) > 1.0
    real = np.abs(m.imag) <= 1e-8 * np.maximum(1.0, np.abs(m))
    return (
        int(np.sum(outside)),
        int(np.sum(outside & real & (m.real < 0))),
        int(np.sum(outside & ~real)),
    )
