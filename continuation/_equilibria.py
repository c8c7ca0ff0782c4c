"""Equilibrium branches: continuation, stability, and location of LP, HB, BP and events.

The continuation variable is ``y = (x, p[param])`` in ``R^(n+1)``; the generic
pseudo-arclength core (:mod:`._palc`) follows ``f(x, p) = 0``. Each accepted point is then
analysed: eigenvalues of ``f_x`` (stability), and three test functions evaluated between
consecutive points,

* LP: the parameter component of the tangent, ``t[n]``;
* BP: ``det [[f_x, f_p], [t^T]]`` (nonzero on a regular branch, changes sign at a simple
  branch point);
* HB: the sign of ``det(2 f_x ⊙ I) = prod_{i<j} (λ_i + λ_j)``, computed from the eigenvalues;
  it also vanishes at neutral saddles (a real pair ``±λ``), which are filtered out.

A sign change is refined by Newton on an augmented system (see ``_locate_fold``,
``_locate_hopf``, ``_locate_bp``) to ``Settings.locate_tol``; a refinement that does not meet
it is kept with ``converged=False``.

Sparse Jacobians
----------------
When ``prob.jac`` returns a scipy.sparse matrix, every linear solve (corrector, tangents,
test functions, location of LP/HB/BP) uses SuperLU on sparse bordered matrices. Eigenvalues
are computed densely up to ``Settings.dense_eig_max_n`` states (a documented choice: for a
few hundred states LAPACK is faster and more reliable than ARPACK) and above that only the
``Settings.n_sparse_eigs`` rightmost ones with ARPACK. Two post-processing steps at located
points use the dense Jacobian when ``n <= Settings.dense_eig_max_n``: the fold coefficient
``a`` (Richardson-extrapolated second derivative) and the first Lyapunov coefficient
(:func:`._normal_forms.first_lyapunov_coefficient`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import linear_sum_assignment

from ._branch import Branch
from ._events import Event, locate_on_curve, point_on_chord
from ._normal_forms import MultilinearForms, first_lyapunov_coefficient
from ._palc import (
    CurveRun,
    Factorization,
    SingularMatrixError,
    bordered,
    bordered_newton,
    continue_curve,
    join_runs,
)
from ._problem import Problem
from ._results import SpecialPoint
from ._settings import Settings
from ._status import ContinuationError, Status

logger = logging.getLogger(__name__)

_EPS = float(np.finfo(float).eps)
_CBRT_EPS = float(np.cbrt(_EPS))

ProgressFn = Callable[[int, float], None]


# -- counted evaluations ---------------------------------------------------------------------
class _Evaluator:
    """Counted, shape-checked evaluations of a problem in the variables ``y = (x, p[param])``."""

    def __init__(self, prob: Problem, param: int, p_base: np.ndarray) -> None:
        self.n = prob.n
        self.param = param
        self.p_base = np.array(p_base, dtype=float)
        self.nfev = 0
        self.njev = 0
        user_f = prob.f

        def counted_f(x: np.ndarray, p: np.ndarray) -> np.ndarray:
            self.nfev += 1
            return user_f(x, p)

        # A copy whose f counts every call, finite-difference Jacobians included.
        self.prob = Problem(
            counted_f, prob.x0, prob.p0, jac=prob.jac, dfdp=prob.dfdp, names=prob.names,
            vectorized=prob.vectorized,
        )  # fmt: skip
        self.nfev = 0
        self.original = prob

    # split / join
    def x_of(self, y: np.ndarray) -> np.ndarray:
        return y[: self.n]

    def p_of(self, y: np.ndarray) -> np.ndarray:
        p = self.p_base.copy()
        p[self.param] = y[self.n]
        return p

    def y_of(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return np.append(x, p[self.param])

    # evaluations
    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        try:
            F = self.prob.rhs(x, p)
        except ContinuationError:
            raise
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            # A field undefined there (log of a negative number, a failed inner solve...) is
            # a failed evaluation, handled like NaN by the corrector: the branch ends with a
            # status instead of losing the points computed so far.
            logger.warning("f raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full(self.n, np.nan)
        if F.shape != (self.n,):
            raise ContinuationError(
                f"f(x, p) returned shape {F.shape}, expected ({self.n},) (the state shape)"
            )
        return F

    def A(self, x: np.ndarray, p: np.ndarray) -> np.ndarray | sp.csc_matrix:
        self.njev += 1
        try:
            J = self.prob.jac_x(x, p)
        except ContinuationError:
            raise
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            logger.warning("jac raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full((self.n, self.n), np.nan)
        if J.shape != (self.n, self.n):
            raise ContinuationError(f"jac(x, p) returned shape {J.shape}, expected {(self.n,) * 2}")
        return J

    def fp(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        try:
            col = np.asarray(self.prob.jac_p(x, p, self.param), dtype=float).reshape(-1)
        except ContinuationError:
            raise
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            logger.warning("dfdp raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full(self.n, np.nan)
        if col.shape != (self.n,):
            raise ContinuationError(f"dfdp column has shape {col.shape}, expected ({self.n},)")
        return col

    def residual(self, y: np.ndarray) -> np.ndarray:
        return self.f(self.x_of(y), self.p_of(y))

    def jacobian(self, y: np.ndarray) -> np.ndarray | sp.csc_matrix:
        x, p = self.x_of(y), self.p_of(y)
        A = self.A(x, p)
        fp = self.fp(x, p)
        if sp.issparse(A):
            return sp.hstack([A, sp.csc_matrix(fp[:, None])], format="csc")
        return np.column_stack([A, fp])

    def dA_dir(self, x: np.ndarray, p: np.ndarray, v: np.ndarray) -> Any:
        """``d/de A(x + e v, p)`` at ``e = 0`` for real ``v`` (central difference).

        This is the matrix ``B(v, .)`` of the symmetric second derivative, so ``w^T`` of it is
        the gradient of ``w^T A(x) v`` with respect to ``x``.
        """
        nv = float(np.linalg.norm(v))
        h = _CBRT_EPS * max(1.0, float(np.max(np.abs(x))))
        u = v / nv if nv > 0 else v
        return (self.A(x + h * u, p) - self.A(x - h * u, p)) * (nv / (2.0 * h))

    def dA_dp(self, x: np.ndarray, p: np.ndarray) -> Any:
        """``d/dp[param] A(x, p)`` (central difference)."""
        h = _CBRT_EPS * max(1.0, abs(float(p[self.param])))
        pp, pm = p.copy(), p.copy()
        pp[self.param] += h
        pm[self.param] -= h
        return (self.A(x, pp) - self.A(x, pm)) / (2.0 * h)


# -- eigenvalues and test functions ------------------------------------------------------------
def _eigenvalues(A: Any, settings: Settings) -> np.ndarray:
    """Eigenvalues sorted by descending real part (``nan``-padded in the large sparse case)."""
    n = A.shape[0]
    if n <= settings.dense_eig_max_n:
        M = A.toarray() if sp.issparse(A) else A
        lam = np.linalg.eigvals(M)
    else:
        k = min(settings.n_sparse_eigs, n - 2)
        try:
            lam = spla.eigs(sp.csc_matrix(A), k=k, which="LR", return_eigenvectors=False)
        except spla.ArpackNoConvergence as exc:
            lam = exc.eigenvalues
        lam = _complete_pairs(np.asarray(lam, dtype=complex), n)
        lam = np.concatenate([lam, np.full(n - lam.size, np.nan + 0j)])
    lam = np.asarray(lam, dtype=complex)
    order = np.argsort(-np.where(np.isfinite(lam.real), lam.real, -np.inf), kind="stable")
    return lam[order]


def _complete_pairs(lam: np.ndarray, n: int) -> np.ndarray:
    """Add the missing conjugates of a partial spectrum of a real matrix (at most ``n``).

    ARPACK may return one member of a conjugate pair at the edge of the requested set; the
    pair structure matters for the Hopf test, and the conjugate is an eigenvalue as well.
    """
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    tiny = 1e-13 * scale
    lam = np.where(np.abs(lam.imag) <= tiny, lam.real + 0j, lam)
    out = list(lam)
    for z in lam:
        if z.imag != 0.0 and not np.any(np.abs(lam - np.conj(z)) <= 1e-8 * scale):
            out.append(np.conj(z))
    return np.asarray(out[:n], dtype=complex)


def _unstable_count(lam: np.ndarray, settings: Settings) -> int:
    finite = lam[np.isfinite(lam)]
    if finite.size == 0:
        return 0
    scale = max(1.0, float(np.max(np.abs(finite))))
    return int(np.count_nonzero(finite.real > settings.stability_tol * scale))


def _split_spectrum(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Real eigenvalues and one representative (``Im > 0``) of each complex pair."""
    lam = lam[np.isfinite(lam)]
    scale = max(1.0, float(np.max(np.abs(lam)))) if lam.size else 1.0
    tiny = 1e-13 * scale  # ARPACK returns real eigenvalues with rounding-level imaginary parts
    real = lam[np.abs(lam.imag) <= tiny].real
    pairs = lam[lam.imag > tiny]
    return real, pairs


@lru_cache(maxsize=32)
def _upper(k: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu_indices(k, 1)``, cached (called for every branch point)."""
    return np.triu_indices(k, 1)


def _hopf_test(lam: np.ndarray, settings: Settings) -> float:
    """Sign of ``prod_{i<j} (λ_i + λ_j)`` (= sign of det of the bialternate product 2A⊙I).

    Mixed real/complex and pair/pair factors come in conjugate products of positive modulus,
    so only sums of two real eigenvalues and the real parts of complex pairs decide the sign.
    The real part of a pair is shifted by the stability threshold, so that a point with a
    pair on the axis (e.g. a start exactly at a Hopf point) is classified like the unstable
    count does (as stable), and the sign change falls in the bracket where that count changes.
    """
    real, pairs = _split_spectrum(lam)
    finite = lam[np.isfinite(lam)]
    scale = max(1.0, float(np.max(np.abs(finite)))) if finite.size else 1.0
    sums = (real[:, None] + real[None, :])[_upper(real.size)]
    factors = np.concatenate([sums, pairs.real - settings.stability_tol * scale])
    if np.any(factors == 0.0):
        return 0.0
    return -1.0 if np.count_nonzero(factors < 0) % 2 else 1.0


def _matched_pairs(lam_a: np.ndarray, lam_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The complex pairs (``Im > 0`` members) of two spectra, matched by least distance."""
    _, pa = _split_spectrum(lam_a)
    _, pb = _split_spectrum(lam_b)
    if pa.size == 0 or pb.size == 0:
        return pa[:0], pb[:0]
    rows, cols = linear_sum_assignment(np.abs(pa[:, None] - pb[None, :]))
    return pa[rows], pb[cols]


def _matched_crossing(lam_a: np.ndarray, lam_b: np.ndarray) -> tuple[complex, complex] | None:
    """The one matched pair whose real part changes sign (``None`` unless exactly one)."""
    ma, mb = _matched_pairs(lam_a, lam_b)
    k = np.flatnonzero(ma.real * mb.real < 0)
    return (complex(ma[k[0]]), complex(mb[k[0]])) if k.size == 1 else None


def _pair_crossings(lam_a: np.ndarray, lam_b: np.ndarray, settings: Settings) -> int:
    """Complex pairs whose real part changes sign between two spectra (pairs matched).

    The pairs (``Im > 0`` members) of the two ends are matched by least total distance in
    the complex plane; the real parts are shifted by the stability threshold as in
    :func:`_hopf_test`. Pairs without a partner (turned real in between) are not counted.
    """
    ma, mb = _matched_pairs(lam_a, lam_b)
    if ma.size == 0:
        return 0
    finite = np.concatenate([lam_a[np.isfinite(lam_a)], lam_b[np.isfinite(lam_b)]])
    thr = settings.stability_tol * max(1.0, float(np.max(np.abs(finite))))
    return int(np.count_nonzero((ma.real - thr) * (mb.real - thr) < 0))


def _nearest_pair_distance(lam: np.ndarray, scale: float) -> tuple[float, float]:
    """Smallest ``|Re μ|`` over complex pairs, and smallest ``|λi + λj|`` over real pairs."""
    real, pairs = _split_spectrum(lam)
    mc = float(np.min(np.abs(pairs.real))) / scale if pairs.size else np.inf
    if real.size >= 2:
        sums = np.abs(real[:, None] + real[None, :])[np.triu_indices(real.size, 1)]
        mr = float(np.min(sums)) / scale
    else:
        mr = np.inf
    return mc, mr


# -- Newton on augmented systems ----------------------------------------------------------------
def _newton(
    F: Callable[[np.ndarray], np.ndarray],
    DF: Callable[[np.ndarray], Any],
    z: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, bool, int, float]:
    """Plain Newton's method; converged when ``max|F| <= tol``."""
    z = np.array(z, dtype=float)
    r = F(z)
    rnorm = float(np.max(np.abs(r)))
    for it in range(1, max_iter + 1):
        if not np.isfinite(rnorm):
            return z, False, it, rnorm
        try:
            dz = Factorization(DF(z)).solve(-r)
        except SingularMatrixError:
            return z, False, it, rnorm
        z = z + dz
        r = F(z)
        rnorm = float(np.max(np.abs(r)))
        if rnorm <= tol:
            return z, True, it, rnorm
    return z, False, max_iter, rnorm


def _block(blocks: list[list[Any]], sparse: bool) -> Any:
    if sparse:
        return sp.bmat(
            [[None if b is None else sp.csc_matrix(b) for b in row] for row in blocks],
            format="csc",
        )
    shapes_r = [next(b.shape[0] for b in row if b is not None) for row in blocks]
    shapes_c = [
        next(blocks[i][j].shape[1] for i in range(len(blocks)) if blocks[i][j] is not None)
        for j in range(len(blocks[0]))
    ]
    out = []
    for i, row in enumerate(blocks):
        out.append(
            [
                np.zeros((shapes_r[i], shapes_c[j])) if b is None else np.asarray(b)
                for j, b in enumerate(row)
            ]
        )
    return np.block(out)


def _dense(M: Any) -> np.ndarray:
    return M.toarray() if sp.issparse(M) else np.asarray(M)


def _locate_fold(ev: _Evaluator, y0: np.ndarray, t0: np.ndarray, settings: Settings):
    """Minimally augmented fold system ``f = 0``, ``g = 0`` (Govaerts).

    ``g`` is the last component of the solution of ``[[A, b], [c^T, 0]] [v; g] = [0; 1]``;
    ``g = 0`` exactly where ``A`` is singular, and ``g_z = -w^T A_z v`` with ``w`` from the
    transposed system. The borders are refreshed with ``v`` and ``w`` at every iteration.
    Returns ``(y, converged, data)``.
    """
    n = ev.n
    x, p = ev.x_of(y0), ev.p_of(y0)
    b = ev.fp(x, p)  # f_p is not in range(A) at a (transversal) fold
    b = b / np.linalg.norm(b) if np.linalg.norm(b) > 0 else np.ones(n) / np.sqrt(n)
    c = t0[:n] / np.linalg.norm(t0[:n]) if np.linalg.norm(t0[:n]) > 0 else b.copy()
    rhs = np.zeros(n + 1)
    rhs[-1] = 1.0
    y = np.array(y0, dtype=float)
    converged = False
    v = w = None
    for _ in range(settings.locate_max_iter):
        x, p = ev.x_of(y), ev.p_of(y)
        f = ev.f(x, p)
        A = ev.A(x, p)
        sparse = sp.issparse(A)
        try:
            M = _block([[A, b[:, None]], [c[None, :], None]], sparse)
            fac = Factorization(M)
            vg = fac.solve(rhs)
            wg = fac.solve(rhs, trans=True)
        except SingularMatrixError:
            break
        v, g, w = vg[:n], vg[n], wg[:n]
        if max(float(np.max(np.abs(f))), abs(g)) <= settings.locate_tol:
            converged = True
            break
        g_x = -(ev.dA_dir(x, p, v).T @ w)
        g_p = -float(w @ (ev.dA_dp(x, p) @ v))
        fp = ev.fp(x, p)
        DF = _block([[A, fp[:, None]], [np.asarray(g_x)[None, :], np.array([[g_p]])]], sparse)
        try:
            dz = Factorization(DF).solve(-np.append(f, g))
        except SingularMatrixError:
            break
        y = y + dz
        b = w / np.linalg.norm(w)
        c = v / np.linalg.norm(v)
    data: dict[str, Any] = {}
    if v is not None and w is not None:
        x, p = ev.x_of(y), ev.p_of(y)
        q = v / np.linalg.norm(v)
        k = int(np.argmax(np.abs(q)))
        q = q * np.sign(q[k])  # reproducible sign: largest component positive
        pq = float(w @ q)
        if pq != 0.0:
            pl = w / pq
            if ev.n <= settings.dense_eig_max_n:
                # Richardson-extrapolated second derivative (dense, more accurate)
                Bqq = np.real(MultilinearForms(ev.prob, x, p).B(q, q))
            else:
                Bqq = ev.dA_dir(x, p, q) @ q
            data = {"q": q, "p": pl, "a": 0.5 * float(pl @ Bqq)}
    return y, converged, data


def _locate_hopf(
    ev: _Evaluator,
    y0: np.ndarray,
    omega0: float,
    q0: np.ndarray,
    settings: Settings,
):
    """Standard Hopf system in ``(x, p, Re q, Im q, ω)``: ``f = 0``, ``A q = iωq``, phase/scale.

    The eigenvector is fixed by ``<r, q> = 1`` with ``r`` the initial eigenvector.
    Returns ``(y, omega, q, converged)``.
    """
    n = ev.n
    r = q0 / np.linalg.norm(q0)
    rr, ri = r.real, r.imag
    z0 = np.concatenate([y0, r.real, r.imag, [omega0]])

    def split(z):
        return z[: n + 1], z[n + 1 : 2 * n + 1], z[2 * n + 1 : 3 * n + 1], z[-1]

    def F(z):
        y, qr, qi, om = split(z)
        x, p = ev.x_of(y), ev.p_of(y)
        A = ev.A(x, p)
        return np.concatenate(
            [
                ev.f(x, p),
                A @ qr + om * qi,
                A @ qi - om * qr,
                [rr @ qr + ri @ qi - 1.0, rr @ qi - ri @ qr],
            ]
        )

    def DF(z):
        y, qr, qi, om = split(z)
        x, p = ev.x_of(y), ev.p_of(y)
        A = ev.A(x, p)
        sparse = sp.issparse(A)
        fp = ev.fp(x, p)[:, None]
        dAp = ev.dA_dp(x, p)
        eye = sp.identity(n, format="csc") if sparse else np.eye(n)
        return _block(
            [
                [A, fp, None, None, None],
                [ev.dA_dir(x, p, qr), (dAp @ qr)[:, None], A, om * eye, qi[:, None]],
                [ev.dA_dir(x, p, qi), (dAp @ qi)[:, None], -om * eye, A, -qr[:, None]],
                [None, None, rr[None, :], ri[None, :], None],
                [None, None, -ri[None, :], rr[None, :], None],
            ],
            sparse,
        )

    z, converged, _, _ = _newton(F, DF, z0, settings.locate_tol, settings.locate_max_iter)
    y, qr, qi, om = split(z)
    q = qr + 1j * qi
    if om < 0:
        om, q = -om, np.conj(q)
    return y, float(om), q / np.linalg.norm(q), converged


def _hopf_adjoint(A: Any, omega: float, q: np.ndarray) -> np.ndarray:
    """``p`` with ``A^T p = -iωp`` and ``<p, q> = conj(p)^T q = 1``, by one bordered solve.

    The border ``q`` is not in ``range(A^T + iωI)`` (its bilinear product with the null
    vector ``conj q`` of ``A + iωI`` is ``|q|^2``), and ``conj(q)^T p = <q, p> != 0``.
    """
    n = q.size
    if sp.issparse(A):
        M = sp.bmat(
            [
                [sp.csc_matrix(A.T) + 1j * omega * sp.identity(n), sp.csc_matrix(q[:, None])],
                [sp.csc_matrix(np.conj(q)[None, :]), None],
            ],
            format="csc",
        )
        z = spla.splu(M).solve(np.append(np.zeros(n, complex), 1.0))
    else:
        M = np.zeros((n + 1, n + 1), dtype=complex)
        M[:n, :n] = np.asarray(A).T + 1j * omega * np.eye(n)
        M[:n, n] = q
        M[n, :n] = np.conj(q)
        z = np.linalg.solve(M, np.append(np.zeros(n, complex), 1.0))
    pv = z[:n]
    return pv / np.conj(np.vdot(pv, q))


def _locate_bp(ev: _Evaluator, y0: np.ndarray, t0: np.ndarray, settings: Settings):
    """Standard branch-point system in ``(y, β, ψ)``.

    ``G(y) + βψ = 0``, ``G_y(y)^T ψ = 0``, ``ψ^Tψ = 1``, with ``G_y = [f_x, f_p]``; regular at
    a simple branch point, with ``β = 0`` there. The Hessian ``ψ^T G_yy`` is built column by
    column from central differences of the Jacobian (``2(n+1)`` Jacobian evaluations per
    iteration). Returns ``(y, converged, data)``.
    """
    n = ev.n
    J0 = ev.jacobian(y0)
    sparse = sp.issparse(J0)
    # Left near-null vector of the bordered matrix [G_y; t^T] by inverse iteration.
    try:
        fac = Factorization(bordered(J0, t0))
        psi_full = np.random.default_rng(7).standard_normal(n + 1)
        for _ in range(3):
            psi_full = fac.solve(psi_full, trans=True)
            psi_full /= np.linalg.norm(psi_full)
    except SingularMatrixError:
        psi_full = np.append(np.ones(n) / np.sqrt(n), 0.0)
    psi = psi_full[:n] / np.linalg.norm(psi_full[:n])
    z0 = np.concatenate([y0, [0.0], psi])

    def split(z):
        return z[: n + 1], z[n + 1], z[n + 2 :]

    def F(z):
        y, beta, ps = split(z)
        J = ev.jacobian(y)
        return np.concatenate([ev.residual(y) + beta * ps, J.T @ ps, [ps @ ps - 1.0]])

    def DF(z):
        y, beta, ps = split(z)
        J = ev.jacobian(y)
        H = np.empty((n + 1, n + 1))
        for k in range(n + 1):
            h = _CBRT_EPS * max(1.0, abs(float(y[k])))
            yp, ym = y.copy(), y.copy()
            yp[k] += h
            ym[k] -= h
            H[:, k] = (ev.jacobian(yp) - ev.jacobian(ym)).T @ ps / (2.0 * h)
        H = 0.5 * (H + H.T)  # the exact Hessian contraction is symmetric
        eye = sp.identity(n, format="csc") if sparse else np.eye(n)
        return _block(
            [
                [J, ps[:, None], beta * eye],
                [H, None, J.T],
                [None, None, 2.0 * ps[None, :]],
            ],
            sparse,
        )

    z, converged, _, _ = _newton(F, DF, z0, settings.locate_tol, settings.locate_max_iter)
    y, beta, psi = split(z)
    data: dict[str, Any] = {"psi": psi, "beta": float(beta)}
    # Two orthonormal null vectors of G_y: the branch tangent (projected) and phi.
    try:
        J = ev.jacobian(y)
        rnd = np.random.default_rng(11).standard_normal(n + 1)
        blocks = [[J, psi[:, None]], [t0[None, :], None], [rnd[None, :], None]]
        fac = Factorization(_block(blocks, sparse))
        e1 = np.zeros(n + 2)
        e1[n] = 1.0
        e2 = np.zeros(n + 2)
        e2[n + 1] = 1.0
        N = np.column_stack([fac.solve(e1)[: n + 1], fac.solve(e2)[: n + 1]])
        Q, _ = np.linalg.qr(N)
        t1 = Q @ (Q.T @ t0)
        t1 /= np.linalg.norm(t1)
        phi = Q[:, 0] - (Q[:, 0] @ t1) * t1
        if np.linalg.norm(phi) < 0.5:
            phi = Q[:, 1] - (Q[:, 1] @ t1) * t1
        phi /= np.linalg.norm(phi)
        data.update({"tangent": t1, "phi": phi})
    except SingularMatrixError:
        logger.debug("branch point null space could not be computed")
    # beta must vanish at a genuine branch point of the branch.
    converged = converged and abs(beta) <= max(1e3 * settings.locate_tol, 1e-8)
    return y, converged, data


# -- the branch analysis ------------------------------------------------------------------------
# Bisections of one step when several Hopf crossings fall into it (2^-6 of the step).
_MAX_HOPF_BISECTIONS = 6


@dataclass(frozen=True)
class _SubBracket:
    """A part of a continuation step: end points, spectra, arclengths and unstable counts."""

    ya: np.ndarray
    yb: np.ndarray
    lam_a: np.ndarray
    lam_b: np.ndarray
    bracket: tuple[float, float]
    unstable_change: tuple[int, int]


def _segment_distance(y: np.ndarray, ya: np.ndarray, yb: np.ndarray) -> float:
    d = yb - ya
    dd = float(d @ d)
    tau = 0.0 if dd == 0 else min(max(float((y - ya) @ d) / dd, 0.0), 1.0)
    return float(np.linalg.norm(y - (ya + tau * d)))


def _in_bracket(y: np.ndarray, ya: np.ndarray, yb: np.ndarray) -> bool:
    chord = float(np.linalg.norm(yb - ya))
    return _segment_distance(y, ya, yb) <= 0.5 * chord + 1e-9 * (1.0 + float(np.linalg.norm(y)))


def _interp_theta(fa: float, fb: float) -> float:
    return 0.5 if fa == fb else min(max(fa / (fa - fb), 0.0), 1.0)


class _Analysis:
    """Eigenvalues, test functions and located special points of one joined run."""

    def __init__(self, ev: _Evaluator, run: CurveRun, settings: Settings, events: Sequence[Event]):
        self.ev, self.run, self.settings, self.events = ev, run, settings, tuple(events)
        k, n = len(run), ev.n
        self.lam = np.full((k, n), np.nan + 0j)
        self.nu = np.full(k, -1, dtype=int)
        self.bp_test = np.zeros(k)
        self.bp_logdet = np.zeros(k)
        self.hb_test = np.zeros(k)
        self.ev_values = np.zeros((k, len(self.events)))
        for i, (y, t) in enumerate(zip(run.ys, run.tangents, strict=True)):
            x, p = ev.x_of(y), ev.p_of(y)
            J = ev.jacobian(y)
            A = J[:, :n]
            if settings.compute_eigenvalues:
                self.lam[i] = _eigenvalues(A, settings)
                self.nu[i] = _unstable_count(self.lam[i], settings)
                self.hb_test[i] = _hopf_test(self.lam[i], settings)
            if settings.detect_branch_points:
                try:
                    sign, logdet = Factorization(bordered(J, t)).log_abs_det_sign()
                except SingularMatrixError:
                    sign, logdet = 0.0, -np.inf
                self.bp_test[i], self.bp_logdet[i] = sign, logdet
            for j, e in enumerate(self.events):
                self.ev_values[i, j] = float(e.fn(x.copy(), p.copy()))

    # -- helpers
    def _point(self, kind, i, y, converged, data=None, sub=None) -> SpecialPoint:
        ev, run = self.ev, self.run
        x, p = ev.x_of(y), ev.p_of(y)
        lam = _eigenvalues(ev.A(x, p), self.settings) if self.settings.compute_eigenvalues else []
        bracket = (float(run.s[i]), float(run.s[i + 1]))
        change = (int(self.nu[i]), int(self.nu[i + 1]))
        if sub is not None:  # a part of the step bracket (several Hopf crossings in one step)
            bracket, change = sub.bracket, sub.unstable_change
        return SpecialPoint(
            kind=kind,
            index=i,
            x=x,
            p=p,
            converged=bool(converged),
            bracket=bracket,
            unstable_change=change,
            eigenvalues=lam,
            data=data or {},
        )

    def _chord_point(self, i: int, theta: float, sub: _SubBracket | None = None) -> np.ndarray:
        ya, yb = (self.run.ys[i], self.run.ys[i + 1]) if sub is None else (sub.ya, sub.yb)
        y = point_on_chord(self.ev.residual, self.ev.jacobian, ya, yb, theta, self.settings)
        return ya + theta * (yb - ya) if y is None else y

    def _hopf_brackets(self, i: int) -> list[_SubBracket]:
        """The parts of step ``i`` that each hold one Hopf crossing.

        Normally the step itself (the sign of the bialternate test changes once). When the
        complex pairs, matched between the two ends, show more crossings of the imaginary
        axis than that sign change accounts for (two pairs crossing in one step change the
        unstable count by 4 or by 0 and leave the sign unchanged), the step is bisected on
        curve points along its chord until each part holds at most one crossing.
        """
        s, run, ev = self.settings, self.run, self.ev
        ya, yb = run.ys[i], run.ys[i + 1]
        a = _SubBracket(ya, yb, self.lam[i], self.lam[i + 1], (run.s[i], run.s[i + 1]),
                        (int(self.nu[i]), int(self.nu[i + 1])))  # fmt: skip
        out: list[_SubBracket] = []
        stack = [(a, 0)]
        while stack:
            br, depth = stack.pop()
            crossings = _pair_crossings(br.lam_a, br.lam_b, s)
            changes = _hopf_test(br.lam_a, s) * _hopf_test(br.lam_b, s) < 0
            if crossings <= 1 or depth >= _MAX_HOPF_BISECTIONS:
                if changes or crossings == 1:
                    out.append(br)
                continue
            y_mid = point_on_chord(ev.residual, ev.jacobian, br.ya, br.yb, 0.5, s)
            if y_mid is None:
                out.append(br)
                continue
            lam_mid = _eigenvalues(ev.A(ev.x_of(y_mid), ev.p_of(y_mid)), s)
            nu_mid = _unstable_count(lam_mid, s)
            s_mid = 0.5 * (br.bracket[0] + br.bracket[1])
            left = _SubBracket(br.ya, y_mid, br.lam_a, lam_mid, (br.bracket[0], s_mid),
                               (br.unstable_change[0], nu_mid))  # fmt: skip
            right = _SubBracket(y_mid, br.yb, lam_mid, br.lam_b, (s_mid, br.bracket[1]),
                                (nu_mid, br.unstable_change[1]))  # fmt: skip
            stack.extend([(right, depth + 1), (left, depth + 1)])
        if len(out) > 1 or (out and out[0].ya is not ya):
            logger.info("step %d holds %d Hopf crossings: located on sub-brackets", i, len(out))
        return out

    def special_points(self) -> list[SpecialPoint]:
        s, run, ev = self.settings, self.run, self.ev
        n = ev.n
        found: list[SpecialPoint] = []
        k = len(run)
        tp = run.tangents[:, n]
        for i in range(k - 1):
            ya, yb = run.ys[i], run.ys[i + 1]
            if s.detect_branch_points and self.bp_test[i] * self.bp_test[i + 1] < 0:
                found.append(self._bp(i))
            if s.detect_folds and tp[i] * tp[i + 1] < 0:
                found.append(self._fold(i))
            if s.detect_hopf and s.compute_eigenvalues:
                if self.hb_test[i] * self.hb_test[i + 1] < 0 and (
                    _pair_crossings(self.lam[i], self.lam[i + 1], s) <= 1
                ):
                    hb = self._hopf(i)  # the ordinary case: one crossing in the step
                    if hb is not None:
                        found.append(hb)
                elif _pair_crossings(self.lam[i], self.lam[i + 1], s) >= 1:
                    for sub in self._hopf_brackets(i):
                        if _hopf_test(sub.lam_a, s) * _hopf_test(sub.lam_b, s) < 0:
                            hb = self._hopf(i, sub)
                            if hb is not None:
                                found.append(hb)
            for j, e in enumerate(self.events):
                fa, fb = self.ev_values[i, j], self.ev_values[i + 1, j]
                if fa * fb < 0 or (fb == 0.0 and fa != 0.0):

                    def test(y, fn=e.fn):
                        return float(fn(ev.x_of(y).copy(), ev.p_of(y).copy()))

                    root = locate_on_curve(ev.residual, ev.jacobian, ya, yb, fa, fb, test, s)
                    found.append(
                        self._point(e.name, i, root.y, root.converged, {"value": root.value})
                    )
        # At a pitchfork on its bifurcating branch the parameter turns exactly at the branch
        # point; the fold refinement then converges to the BP itself: keep the BP only.
        bps = [p for p in found if p.kind == "BP"]

        def coincides(lp: SpecialPoint) -> bool:
            # The fold system is degenerate there, so its refinement stops at a distance of
            # order sqrt(locate_tol): compare with the bracket's chord length instead.
            ylp = ev.y_of(lp.x, lp.p)
            chord = float(np.linalg.norm(run.ys[lp.index + 1] - run.ys[lp.index]))
            return any(np.linalg.norm(ylp - ev.y_of(b.x, b.p)) <= max(chord, 1e-6) for b in bps)

        found = [p for p in found if not (p.kind == "LP" and coincides(p))]
        return _drop_repeated_hopf(found)

    def _fold(self, i: int) -> SpecialPoint:
        run, n = self.run, self.ev.n
        ta, tb = run.tangents[i, n], run.tangents[i + 1, n]
        theta = _interp_theta(ta, tb)
        y0 = self._chord_point(i, theta)
        t0 = (1 - theta) * run.tangents[i] + theta * run.tangents[i + 1]
        y, conv, data = _locate_fold(self.ev, y0, t0, self.settings)
        if not _in_bracket(y, run.ys[i], run.ys[i + 1]):
            logger.info("fold refinement left its bracket; keeping the unrefined estimate")
            y, conv = y0, False
        return self._point("LP", i, y, conv, data)

    def _bp(self, i: int) -> SpecialPoint:
        run = self.run
        la, lb = self.bp_logdet[i], self.bp_logdet[i + 1]
        ref = max(la, lb)
        da = self.bp_test[i] * np.exp(la - ref)
        db = self.bp_test[i + 1] * np.exp(lb - ref)
        theta = _interp_theta(da, db)
        y0 = self._chord_point(i, theta)
        t0 = (1 - theta) * run.tangents[i] + theta * run.tangents[i + 1]
        t0 /= np.linalg.norm(t0)
        y, conv, data = _locate_bp(self.ev, y0, t0, self.settings)
        if not _in_bracket(y, run.ys[i], run.ys[i + 1]):
            logger.info("branch point refinement left its bracket; keeping the estimate")
            y, conv = y0, False
        return self._point("BP", i, y, conv, data)

    def _hopf(self, i: int, sub: _SubBracket | None = None) -> SpecialPoint | None:
        ev, run, s = self.ev, self.run, self.settings
        lam_a, lam_b = (self.lam[i], self.lam[i + 1]) if sub is None else (sub.lam_a, sub.lam_b)
        ya_, yb_ = (run.ys[i], run.ys[i + 1]) if sub is None else (sub.ya, sub.yb)
        scale = max(1.0, float(np.nanmax(np.abs(np.concatenate([lam_a, lam_b])))))
        mca, mra = _nearest_pair_distance(lam_a, scale)
        mcb, mrb = _nearest_pair_distance(lam_b, scale)
        if not (np.isfinite(mca) or np.isfinite(mcb)):
            logger.info(
                "neutral saddle between points %d and %d (no complex pair): not HB", i, i + 1
            )
            return None
        # Seed: interpolate the real part of the matched pair that crosses the axis, or
        # of the complex pair closest to it.
        crossing = _matched_crossing(lam_a, lam_b)
        first = mca <= mcb
        _, pairs = _split_spectrum(lam_a if first else lam_b)
        mu = pairs[np.argmin(np.abs(pairs.real))]
        _, pairs_other = _split_spectrum(lam_b if first else lam_a)
        theta = 0.0 if first else 1.0
        if pairs_other.size:
            mu_o = pairs_other[np.argmin(np.abs(pairs_other - mu))]
            ra, rb = (mu.real, mu_o.real) if first else (mu_o.real, mu.real)
            if ra * rb < 0:
                theta = _interp_theta(ra, rb)
        if crossing is not None:
            mu = crossing[0] if first else crossing[1]
            theta = _interp_theta(crossing[0].real, crossing[1].real)
        y0 = self._chord_point(i, theta, sub)
        x0, p0 = ev.x_of(y0), ev.p_of(y0)
        A0 = ev.A(x0, p0)
        if ev.n <= s.dense_eig_max_n:
            w, V = np.linalg.eig(_dense(A0))
        else:
            w, V = _sparse_eig_near(A0, mu)
        j = int(np.argmin(np.abs(w - 1j * abs(mu.imag)) + np.abs(w.real)))
        omega0, q0 = abs(float(w[j].imag)), V[:, j] if w[j].imag >= 0 else np.conj(V[:, j])
        if omega0 <= 0.0:
            omega0 = abs(mu.imag)
        y, omega, q, conv = _locate_hopf(ev, y0, omega0, q0, s)
        ok = conv and _in_bracket(y, ya_, yb_)
        if ok and omega <= s.neutral_saddle_tol * scale:
            logger.info("Hopf refinement converged to ω = %g ≈ 0: a neutral saddle, not HB", omega)
            return None
        if not ok:
            if min(mra, mrb) < min(mca, mcb):
                logger.info("sum-zero test between %d and %d is a neutral saddle: not HB", i, i + 1)
                return None
            logger.info("Hopf refinement failed between %d and %d; kept unconverged", i, i + 1)
            y, omega, q, conv = y0, omega0, q0 / np.linalg.norm(q0), False
        x, p = ev.x_of(y), ev.p_of(y)
        A = ev.A(x, p)
        data: dict[str, Any] = {"omega": omega, "q": q}
        try:
            pvec = _hopf_adjoint(A, omega, q)
            data["pvec"] = pvec
            data["l1"] = float(first_lyapunov_coefficient(ev.prob, x, p, omega, q, pvec))
        except (RuntimeError, np.linalg.LinAlgError, ContinuationError) as exc:
            logger.info("Hopf normal form failed: %s", exc)
        return self._point("HB", i, y, conv, data, sub)


def _drop_repeated_hopf(points: list[SpecialPoint]) -> list[SpecialPoint]:
    """Drop an HB point that repeats one found in another bracket (same point and frequency).

    Two neighbouring sign changes of the Hopf test (e.g. a pair crossing and, one step later,
    a real pair's sum changing sign) can both refine to the same Hopf point; it is one point.
    Distinct Hopf points at one state (a double Hopf point on the branch) differ in omega.
    """
    kept: list[SpecialPoint] = []
    for pt in points:
        if pt.kind == "HB" and pt.converged and "omega" in pt.data:
            y = np.append(pt.x, pt.p)
            tol = 1e-8 * (1.0 + float(np.max(np.abs(y))))
            om = float(pt.data["omega"])
            if any(
                q.kind == "HB"
                and q.converged
                and "omega" in q.data
                and float(np.max(np.abs(np.append(q.x, q.p) - y))) <= tol
                and abs(float(q.data["omega"]) - om) <= 1e-6 * max(1.0, abs(om))
                for q in kept
            ):
                logger.info("HB at p = %s found twice (brackets %s): kept once", pt.p, pt.index)
                continue
        kept.append(pt)
    return kept


def _sparse_eig_near(A: Any, mu: complex) -> tuple[np.ndarray, np.ndarray]:
    """The eigenpair of a large sparse ``A`` nearest ``i Im(mu)`` (complex shift-invert)."""
    M = sp.csc_matrix(A).astype(complex)
    return spla.eigs(M, k=1, sigma=complex(0.0, abs(mu.imag)))


# -- public API -------------------------------------------------------------------------------
def _check_bounds(bounds: Any, name: str = "bounds") -> tuple[float, float]:
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError) as exc:
        raise ContinuationError(
            f"{name} must be a pair (lo, hi) of numbers, got {bounds!r}"
        ) from exc
    if np.isnan(lo) or np.isnan(hi) or not lo < hi:
        raise ContinuationError(f"{name} must satisfy lo < hi, got {bounds!r}")
    return lo, hi


def _make_stop(ev: _Evaluator, lo: float, hi: float, state_bounds: np.ndarray | None):
    """A factory of stop functions for the PALC core, one per run (it tracks the last point).

    When a step leaves the box (parameter interval and state bounds), the run ends on the
    bound crossed first along the step (smallest secant fraction), not merely the first
    violated component in index order.
    """
    n = ev.n
    name = ev.prob.names[ev.param]
    lower = np.full(n + 1, -np.inf)
    upper = np.full(n + 1, np.inf)
    lower[n], upper[n] = lo, hi
    if state_bounds is not None:
        lower[:n], upper[:n] = state_bounds[:, 0], state_bounds[:, 1]

    def factory(y_start: np.ndarray):
        last = {"y": np.array(y_start, dtype=float)}

        def stop(y: np.ndarray):
            prev = last["y"]
            last["y"] = np.array(y, dtype=float)
            out = np.flatnonzero((y > upper) | (y < lower))
            if out.size == 0:
                return None
            bounds = np.where(y[out] > upper[out], upper[out], lower[out])
            with np.errstate(divide="ignore", invalid="ignore"):
                theta = (bounds - prev[out]) / (y[out] - prev[out])
            j = int(np.argmin(np.where(np.isfinite(theta), theta, np.inf)))
            c, bound = int(out[j]), float(bounds[j])
            side = "upper" if bound == upper[c] else "lower"
            if c == n:
                return (
                    Status.REACHED_BOUND,
                    f"{name} reached its {side} bound {bound:g}",
                    (c, bound),
                )
            return (
                Status.REACHED_STATE_BOUND,
                f"x[{c}] reached its {side} bound {bound:g}",
                (c, bound),
            )

        return stop

    return factory


def _build_branch(
    ev: _Evaluator,
    run: CurveRun,
    settings: Settings,
    events: Sequence[Event],
    bounds: tuple[float, float],
    wall_start: float,
    weights: np.ndarray | None = None,
) -> Branch:
    n = ev.n
    analysis = _Analysis(ev, run, settings, events)
    found = analysis.special_points()
    k = len(run)

    def ep(i: int) -> SpecialPoint:
        y = run.ys[i]
        return SpecialPoint(
            kind="EP",
            index=i,
            x=ev.x_of(y),
            p=ev.p_of(y),
            converged=True,
            bracket=(float(run.s[i]), float(run.s[i])),
            unstable_change=(int(analysis.nu[i]), int(analysis.nu[i])),
            eigenvalues=analysis.lam[i],
            data={},
        )

    def position(sp_: SpecialPoint) -> float:
        # Fraction of the bracket's chord (a ratio, so independent of the arclength weights).
        y = ev.y_of(sp_.x, sp_.p)
        ya, yb = run.ys[sp_.index], run.ys[sp_.index + 1]
        chord = float(np.linalg.norm(yb - ya))
        frac = min(float(np.linalg.norm(y - ya)) / chord, 1.0) if chord > 0 else 0.0
        return sp_.bracket[0] + frac * (sp_.bracket[1] - sp_.bracket[0])

    found.sort(key=position)
    points = [ep(0), *found] + ([ep(k - 1)] if k > 1 else [])
    counts: dict[str, int] = {}
    labelled = []
    for pt in points:
        counts[pt.kind] = counts.get(pt.kind, 0) + 1
        object.__setattr__(pt, "label", f"{pt.kind}{counts[pt.kind]}")
        labelled.append(pt)
    P = np.tile(ev.p_base, (k, 1))
    P[:, ev.param] = run.ys[:, n]
    return Branch(
        x=run.ys[:, :n],
        p=P,
        param=ev.param,
        arclength=run.s,
        tangents=run.tangents,
        eigenvalues=analysis.lam,
        stable=analysis.nu == 0,
        n_unstable=analysis.nu,
        special_points=tuple(labelled),
        status=run.status,
        message=run.message,
        nfev=ev.nfev,
        njev=ev.njev,
        newton_iterations=run.newton_iterations,
        rejected_steps=run.rejected_steps,
        wall_time=time.perf_counter() - wall_start,
        problem=ev.original,
        settings=settings,
        bounds=bounds,
        start_index=run.start_index,
        weights=weights,
    )


def _run(
    ev: _Evaluator,
    y0: np.ndarray,
    settings: Settings,
    directions: Sequence[int],
    make_stop,
    tangent0: np.ndarray | None,
    progress: ProgressFn | None,
    weights: np.ndarray | None = None,
) -> CurveRun:
    n = ev.n
    cb = None if progress is None else (lambda k, y: progress(k, float(y[n])))
    first = continue_curve(
        ev.residual, ev.jacobian, y0, settings, tangent0=tangent0, direction=directions[0],
        stop=make_stop(y0), progress=cb, weights=weights,
    )  # fmt: skip
    closed_through_start = first.status is Status.CLOSED_LOOP and first.loop_index == 0
    if len(directions) == 2 and not closed_through_start and len(first) > 0:
        second = continue_curve(
            ev.residual, ev.jacobian, y0, settings, tangent0=tangent0, direction=directions[1],
            stop=make_stop(y0), progress=cb, weights=weights,
        )  # fmt: skip
        if len(second) > 0:
            return join_runs(second, first) if directions[0] == 1 else join_runs(first, second)
    return first


def continue_equilibria(
    prob: Problem,
    param: int | str,
    bounds: tuple[float, float],
    settings: Settings | None = None,
    direction: str = "both",
    state_bounds: Sequence[tuple[float, float]] | np.ndarray | None = None,
    events: Sequence[Event] = (),
    progress: ProgressFn | None = None,
    *,
    weights: Sequence[float] | np.ndarray | None = None,
) -> Branch:
    """Continue a branch of equilibria ``f(x, p) = 0`` in one parameter.

    Parameters
    ----------
    prob : Problem
        The field and its starting point ``(x0, p0)`` (``x0`` need only be close: it is
        Newton-corrected at fixed ``p0`` first).
    param : int or str
        The continuation parameter (index into ``p`` or name).
    bounds : (float, float)
        Interval of the parameter; the run ends on a bound (landing exactly on it).
    settings : Settings, optional
        Step control, tolerances and detection switches (defaults: ``Settings()``).
    direction : {"both", "forward", "backward"}
        ``"forward"`` starts with the parameter increasing, ``"backward"`` decreasing,
        ``"both"`` runs both ways and joins them into one branch ordered by arclength (a start
        on a bound goes inward only).
    state_bounds : sequence of (lo, hi) per state, optional
        The run ends (``Status.REACHED_STATE_BOUND``) when a state leaves its interval.
    events : sequence of Event
        User test functions; their sign changes become special points.
    progress : callable, optional
        ``progress(step, parameter_value)`` after each accepted step.
    weights : sequence of n + 1 positive floats, optional
        Weights of the arclength inner product on ``(x, p[param])`` (default all ones), e.g.
        to balance states and parameter of very different scales; step sizes and the
        branch's arclength are measured in this norm.

    Returns
    -------
    Branch
        A failed corrector mid-branch yields the points computed so far with
        ``Status.NEWTON_FAILED``.

    Raises
    ------
    ContinuationError
        Bad input, or a start point that does not converge at fixed ``p0``.
    """
    t0 = time.perf_counter()
    settings = Settings() if settings is None else settings
    if not isinstance(settings, Settings):
        raise ContinuationError(f"settings must be a Settings, got {type(settings).__name__}")
    if direction not in ("both", "forward", "backward"):
        raise ContinuationError(
            f"direction must be 'both', 'forward' or 'backward', got {direction!r}"
        )
    for e in events:
        if not isinstance(e, Event):
            raise ContinuationError(f"events must be Event objects, got {type(e).__name__}")
    index = prob.param_index(param)
    lo, hi = _check_bounds(bounds)
    pv = float(prob.p0[index])
    if not lo <= pv <= hi:
        raise ContinuationError(
            f"the start value {prob.names[index]} = {pv!r} is outside the bounds [{lo}, {hi}]"
        )
    n = prob.n
    sb = None
    if state_bounds is not None:
        sb = np.array(state_bounds, dtype=float)
        if sb.shape != (n, 2) or np.any(np.isnan(sb)) or np.any(sb[:, 0] >= sb[:, 1]):
            raise ContinuationError(
                f"state_bounds must be {n} pairs (lo, hi) with lo < hi, got {state_bounds!r}"
            )
    w = None
    if weights is not None:
        w = np.array(weights, dtype=float)
        if w.shape != (n + 1,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
            raise ContinuationError(
                f"weights must be {n + 1} positive finite numbers (states, then the "
                f"parameter), got {weights!r}"
            )
    ev = _Evaluator(prob, index, prob.p0)
    y_guess = ev.y_of(prob.x0, prob.p0)
    e_last = np.zeros(n + 1)
    e_last[n] = 1.0
    start = bordered_newton(
        ev.residual, ev.jacobian, y_guess, e_last, lambda y: float(y[n] - pv),
        settings.newton_tol, max(settings.newton_max_iter, 20),
    )  # fmt: skip
    if not start.converged:
        raise ContinuationError(
            f"the start point did not converge at fixed {prob.names[index]} = {pv:g} "
            f"({start.message}; |f| = {start.residual_norm:.3e} after {start.iterations} "
            "iterations)"
        )
    y0 = start.y
    if sb is not None and (np.any(y0[:n] < sb[:, 0]) or np.any(y0[:n] > sb[:, 1])):
        raise ContinuationError("the corrected start point lies outside state_bounds")
    if direction == "forward":
        dirs = [1]
    elif direction == "backward":
        dirs = [-1]
    elif pv == lo:
        dirs = [1]
    elif pv == hi:
        dirs = [-1]
    else:
        dirs = [1, -1]
    stop = _make_stop(ev, lo, hi, sb)
    run = _run(ev, y0, settings, dirs, stop, None, progress, w)
    if len(run) == 0:
        run = CurveRun(
            ys=y0[None, :], tangents=e_last[None, :], s=[0.0], status=run.status,
            message=run.message,
        )  # fmt: skip
    return _build_branch(ev, run, settings, events, (lo, hi), t0, w)


def branch_switch_direction(branch: Branch, bp: SpecialPoint) -> np.ndarray:
    """Tangent of the second branch through a simple branch point (algebraic branching equation).

    With ``ψ`` the left null vector of ``G_y = [f_x, f_p]`` and ``{t1, φ}`` an orthonormal basis
    of its null space (``t1`` the tangent of ``branch``), the tangents ``v = α t1 + β φ`` of the
    branches through the point solve ``ψ^T G_yy[v, v] = 0``: a quadratic form ``c`` in
    ``(α, β)``. Returns the unit root farther from ``t1``.
    """
    if bp.kind != "BP" or "psi" not in bp.data or "phi" not in bp.data:
        raise ContinuationError(
            f"switch_branch needs a located BP with its null vectors, got {bp.kind} {bp.label}"
        )
    ev = _Evaluator(branch.problem, branch.param, bp.p)
    y = ev.y_of(bp.x, bp.p)
    psi, t1, phi = (np.asarray(bp.data[k], dtype=float) for k in ("psi", "tangent", "phi"))
    h = _CBRT_EPS * max(1.0, float(np.max(np.abs(y))))

    def d2(u: np.ndarray, v: np.ndarray) -> float:
        # psi^T G_yy[u, v] from a central difference of the Jacobian along u
        D = (ev.jacobian(y + h * u) - ev.jacobian(y - h * u)) / (2.0 * h)
        return float(psi @ (D @ v))

    c11, c22 = d2(t1, t1), d2(phi, phi)
    c12 = 0.5 * (d2(t1, phi) + d2(phi, t1))
    C = np.array([[c11, c12], [c12, c22]])
    mu, E = np.linalg.eigh(C)
    if mu[0] * mu[1] > 0:
        raise ContinuationError(
            f"the branching equation at {bp.label} has no real second root (c = {C.tolist()})"
        )
    a, b = np.sqrt(abs(mu[1])), np.sqrt(abs(mu[0]))
    roots = [a * E[:, 0] + b * E[:, 1], a * E[:, 0] - b * E[:, 1]]
    roots = [r / np.linalg.norm(r) for r in roots]
    # Coefficient vectors in the basis (t1, phi): keep the one least aligned with (1, 0).
    alpha_beta = min(roots, key=lambda r: abs(r[0]))
    v = alpha_beta[0] * t1 + alpha_beta[1] * phi
    return v / np.linalg.norm(v)


def switch_branch(
    branch: Branch,
    bp: SpecialPoint | str,
    settings: Settings | None = None,
    bounds: tuple[float, float] | None = None,
    *,
    events: Sequence[Event] = (),
    progress: ProgressFn | None = None,
) -> Branch:
    """Follow the other branch through a branch point of ``branch``.

    Parameters
    ----------
    branch : Branch
        A branch containing ``bp``.
    bp : SpecialPoint or str
        The branch point (or its label, e.g. ``"BP1"``).
    settings : Settings, optional
        Defaults to ``branch.settings``. The first point is taken ``|ds|`` along the new
        tangent from the branch point.
    bounds : (float, float), optional
        Parameter interval; defaults to ``branch.bounds``.

    Returns
    -------
    Branch
        The new branch in both directions from the branch point, joined (it passes through
        the branch point, which it reports as BP again).
    """
    t0 = time.perf_counter()
    if isinstance(bp, str):
        matches = [p for p in branch.special_points if p.label == bp]
        if not matches:
            labels = [p.label for p in branch.special_points]
            raise ContinuationError(f"no special point labelled {bp!r}; labels: {labels}")
        bp = matches[0]
    settings = branch.settings if settings is None else settings
    lo, hi = _check_bounds(branch.bounds if bounds is None else bounds)
    v = branch_switch_direction(branch, bp)
    ev = _Evaluator(branch.problem, branch.param, bp.p)
    y_bp = ev.y_of(bp.x, bp.p)
    if not lo <= y_bp[ev.n] <= hi:
        raise ContinuationError(f"{bp.label} lies outside the bounds [{lo}, {hi}]")
    # Half a step off the branch point, so that no computed point lands on it (the first
    # step backwards is one full ds and passes it).
    wv = 1.0 if branch.weights is None else float(np.sqrt(np.sum(branch.weights * v * v)))
    y0 = y_bp + 0.5 * abs(settings.ds) / wv * v  # half a step in the run's (weighted) norm
    stop = _make_stop(ev, lo, hi, None)
    run = _run(ev, y0, settings, [1, -1], stop, v, progress, branch.weights)
    if len(run) == 0:
        raise ContinuationError(
            f"the corrector failed at the first point of the new branch: {run.message}"
        )
    return _build_branch(ev, run, settings, events, (lo, hi), t0, branch.weights)
