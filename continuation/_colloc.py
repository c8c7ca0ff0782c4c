"""Orthogonal collocation of periodic orbits: basis, mesh, residual, sparse Jacobian, adaptation.

A periodic orbit of ``dx/dt = f(x, p)`` with period ``T`` is written in rescaled time
``tau = t / T`` in ``[0, 1]``, so that ``dx/dtau = T f(x, p)`` and ``x(0) = x(1)``. The interval
``[0, 1]`` is divided by a mesh ``0 = tau_0 < ... < tau_ntst = 1`` into ``ntst`` intervals; on
each, ``x`` is a polynomial of degree ``ncol`` given by its values at ``ncol + 1`` equidistant
nodes (the end nodes are shared between neighbouring intervals, so the orbit is stored as
``ntst * ncol + 1`` node values, AUTO's layout). The ODE is imposed at the ``ncol``
Gauss–Legendre points of each interval (superconvergent: errors ``O(h^(2 ncol))`` at the mesh
points).

Unknown vector ``u = (X.ravel(), T, lam)`` with ``X`` of shape ``(ntst * ncol + 1, n)``; the
equations are, in this order: collocation ``(ntst, ncol, n)``, periodicity ``X[0] - X[-1]``
``(n,)``, and the integral phase condition ``∫ x · x'_ref dtau = 0`` against a reference orbit.
A pseudo-arclength (or a fixing) row is appended by the caller.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._problem import Problem

logger = logging.getLogger(__name__)

# Default of Collocation.factor: "condensed" (CondensedLU) or "superlu" (sparse LU of the
# assembled matrix, Collocation.factorize).
LU_METHOD = "condensed"


def _gauss_points(ncol: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre points and weights on ``[0, 1]``."""
    z, w = np.polynomial.legendre.leggauss(ncol)
    return 0.5 * (z + 1.0), 0.5 * w


@lru_cache(maxsize=8)
def _basis(ncol: int) -> np.ndarray:
    """Monomial coefficients ``C[a, l]`` of the Lagrange polynomials on equidistant nodes.

    ``L_l(z) = sum_a C[a, l] z**a`` with nodes ``z_l = l / ncol``; a Vandermonde inverse is
    well conditioned for the degrees allowed here (``ncol <= 7``).
    """
    nodes = np.arange(ncol + 1) / ncol
    V = np.vander(nodes, ncol + 1, increasing=True)  # V[l, a] = z_l**a
    C = np.linalg.inv(V)  # V @ C = I  ->  sum_a z_l^a C[a, m] = delta_lm
    C.setflags(write=False)  # cached: shared by every caller
    return C


def lagrange_values(ncol: int, z: np.ndarray, derivative: int = 0) -> np.ndarray:
    """Values (or derivatives) of the ``ncol + 1`` Lagrange polynomials at local points ``z``.

    Returns an array of shape ``(len(z), ncol + 1)``.
    """
    C = _basis(ncol)
    z = np.asarray(z, dtype=float)
    powers = np.arange(ncol + 1)
    coef = C.copy()
    for _ in range(derivative):
        # d/dz of sum_a c_a z^a = sum_a a c_a z^(a-1): shift the rows up.
        coef = np.vstack([coef[1:] * powers[1 : coef.shape[0], None], np.zeros((1, ncol + 1))])
    Z = z[:, None] ** powers[None, :]
    return Z @ coef


@dataclass(frozen=True, eq=False)
class Collocation:
    """The discretisation of one problem on one mesh (immutable; a new mesh is a new object).

    Parameters
    ----------
    prob : Problem
        The vector field.
    param : int
        Index of the free parameter in ``p``.
    p : ndarray
        Full parameter vector (the free slot is overwritten by the unknown).
    mesh : ndarray
        Mesh points ``0 = tau_0 < ... < tau_ntst = 1``.
    ncol : int
        Collocation points per interval.
    """

    prob: Problem
    param: int
    p: np.ndarray
    mesh: np.ndarray
    ncol: int

    # -- sizes ---------------------------------------------------------------------------------
    @property
    def ntst(self) -> int:
        return self.mesh.size - 1

    @property
    def n(self) -> int:
        return self.prob.n

    @property
    def n_nodes(self) -> int:
        return self.ntst * self.ncol + 1

    @property
    def n_x(self) -> int:
        """Number of orbit unknowns."""
        return self.n_nodes * self.n

    @property
    def size(self) -> int:
        """Number of unknowns (orbit, period, parameter)."""
        return self.n_x + 2

    @cached_property
    def h(self) -> np.ndarray:
        return np.diff(self.mesh)

    @cached_property
    def _gauss(self) -> tuple[np.ndarray, np.ndarray]:
        return _gauss_points(self.ncol)

    @cached_property
    def Lg(self) -> np.ndarray:
        """Lagrange values at the Gauss points, ``(ncol, ncol + 1)``."""
        return lagrange_values(self.ncol, self._gauss[0])

    @cached_property
    def Dg(self) -> np.ndarray:
        """Lagrange derivatives (w.r.t. the local coordinate) at the Gauss points."""
        return lagrange_values(self.ncol, self._gauss[0], derivative=1)

    @cached_property
    def node_index(self) -> np.ndarray:
        """``(ntst, ncol + 1)`` indices of the nodes of each interval."""
        return np.arange(self.ntst)[:, None] * self.ncol + np.arange(self.ncol + 1)[None, :]

    @cached_property
    def tau_nodes(self) -> np.ndarray:
        """Rescaled times of the nodes, ``(n_nodes,)``."""
        local = np.arange(self.ncol) / self.ncol
        t = (self.mesh[:-1, None] + self.h[:, None] * local[None, :]).ravel()
        return np.append(t, 1.0)

    @cached_property
    def node_weights(self) -> np.ndarray:
        """Quadrature weights at the nodes (exact for the piecewise polynomials, sum 1).

        Closed Newton–Cotes weights, positive for ``ncol <= 7``.
        """
        C = _basis(self.ncol)
        w_local = (C / np.arange(1, self.ncol + 2)[:, None]).sum(axis=0)  # ∫_0^1 L_l
        w = np.zeros(self.n_nodes)
        np.add.at(w, self.node_index, self.h[:, None] * w_local[None, :])
        return w

    @cached_property
    def weights(self) -> np.ndarray:
        """Weights of the arclength inner product on ``u``: L2 on the orbit, 1 on T and lam."""
        return np.concatenate([np.repeat(self.node_weights, self.n), [1.0, 1.0]])

    @property
    def _sparsity(self) -> tuple[np.ndarray, np.ndarray]:
        return _block_sparsity(self.ntst, self.ncol, self.n)

    # -- unknown vector ------------------------------------------------------------------------
    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(X (n_nodes, n), T, lam)`` from the unknown vector."""
        return u[: self.n_x].reshape(self.n_nodes, self.n), float(u[-2]), float(u[-1])

    def pack(self, X: np.ndarray, T: float, lam: float) -> np.ndarray:
        return np.concatenate([np.asarray(X, dtype=float).ravel(), [T, lam]])

    def full_p(self, lam: float) -> np.ndarray:
        p = np.array(self.p, dtype=float)
        p[self.param] = lam
        return p

    def at_gauss(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Values and ``d/dtau`` at the Gauss points, both ``(ntst, ncol, n)``."""
        Xi = X[self.node_index]  # (ntst, ncol+1, n)
        Xc = np.einsum("kl,jln->jkn", self.Lg, Xi)
        dXc = np.einsum("kl,jln->jkn", self.Dg, Xi) / self.h[:, None, None]
        return Xc, dXc

    # -- field evaluations (counted) -----------------------------------------------------------
    # One call per sweep over all collocation points when the problem is vectorised (see
    # Problem.rhs_many / jac_x_many / jac_p_many); all points share the parameter vector.
    def _points(self, Xc: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray]:
        pts = np.ascontiguousarray(Xc.reshape(-1, self.n))
        return pts, np.tile(self.full_p(lam), (pts.shape[0], 1))

    def eval_f(self, Xc: np.ndarray, lam: float, counter: dict) -> np.ndarray:
        """``f`` at every collocation point, shape of ``Xc``."""
        pts, P = self._points(Xc, lam)
        counter["nfev"] += pts.shape[0]
        return self.prob.rhs_many(pts, P).reshape(Xc.shape)

    def eval_jac(self, Xc: np.ndarray, lam: float, counter: dict) -> np.ndarray:
        """``∂f/∂x`` at every collocation point, ``(ntst, ncol, n, n)``."""
        pts, P = self._points(Xc, lam)
        counter["njev"] += pts.shape[0]
        if self.prob.jac is None:
            counter["nfev"] += 2 * self.n * pts.shape[0]  # central differences
        return self.prob.jac_x_many(pts, P).reshape(*Xc.shape, self.n)

    def eval_fp(
        self,
        Xc: np.ndarray,
        lam: float,
        counter: dict,
        F: np.ndarray | None = None,
        exact: bool = True,
    ) -> np.ndarray:
        """``∂f/∂lam`` at every collocation point, shape of ``Xc``.

        Without the problem's ``dfdp``: a forward difference reusing ``F = f(Xc, lam)`` when
        given (one sweep over the points; relative error ~1e-8, which only enters the Newton
        matrix and the tangent: the corrector still converges to full accuracy, and a fold
        located where the tangent's parameter component vanishes moves by the square of
        it), otherwise a central difference (two sweeps).
        """
        if self.prob.dfdp is not None and (exact or F is None):
            pts, P = self._points(Xc, lam)
            counter["njev"] += pts.shape[0]
            return self.prob.jac_p_many(pts, P, self.param).reshape(Xc.shape)
        if F is not None:
            h = math.sqrt(np.finfo(float).eps) * max(1.0, abs(lam))
            return (self.eval_f(Xc, lam + h, counter) - F) / h
        h = np.cbrt(np.finfo(float).eps) * max(1.0, abs(lam))
        Fp = self.eval_f(Xc, lam + h, counter)
        Fm = self.eval_f(Xc, lam - h, counter)
        return (Fp - Fm) / (2.0 * h)

    # -- the system ----------------------------------------------------------------------------
    def residual(
        self, u: np.ndarray, dXref: np.ndarray, counter: dict, keep: dict | None = None
    ) -> np.ndarray:
        """Collocation, periodicity and phase residuals, ``(size - 1,)``.

        ``dXref`` is ``d/dtau`` of the reference orbit at the Gauss points. When ``keep`` is
        given, ``keep["F"]`` receives ``f`` at the Gauss points (for :meth:`bordered_jacobian`
        at the same ``u``).
        """
        X, T, lam = self.split(u)
        Xc, dXc = self.at_gauss(X)
        F = self.eval_f(Xc, lam, counter)
        if keep is not None:
            keep["F"] = F
        coll = (dXc - T * F).ravel()
        per = X[0] - X[-1]
        phase = self.phase(Xc, dXref)
        return np.concatenate([coll, per, [phase]])

    def phase(self, Xc: np.ndarray, dXref: np.ndarray) -> float:
        """``∫_0^1 x · x'_ref dtau`` by Gauss quadrature on each interval."""
        wg = self._gauss[1]
        return float(np.einsum("j,k,jkn,jkn->", self.h, wg, Xc, dXref))

    def phase_row(self, dXref: np.ndarray) -> np.ndarray:
        """Gradient of :meth:`phase` with respect to the node values, ``(n_x,)``."""
        wg = self._gauss[1]
        # d/dX[node(j,l), n] of sum_jk h_j w_k L[k,l] X[...] dXref[j,k,n]
        contrib = np.einsum("j,k,kl,jkn->jln", self.h, wg, self.Lg, dXref)
        # Sum over the intervals sharing a node (the end node of interval j is the first of
        # j + 1): the same sums as np.add.at over node_index, without its slow loop.
        m = self.ncol
        g = np.zeros((self.n_nodes, self.n))
        g[:-1].reshape(self.ntst, m, self.n)[...] = contrib[:, :m]
        g[m::m] += contrib[:, m]
        return g.ravel()

    @cached_property
    def _derivative_blocks(self) -> np.ndarray:
        """``D[k, l] / h_j delta(i, i2)`` as ``(ntst, ncol, n, ncol + 1, n)``: the part of the
        collocation blocks that depends only on the mesh (read-only)."""
        eye = np.eye(self.n)
        D = (self.Dg[None, :, None, :, None] / self.h[:, None, None, None, None]) * eye[
            None, None, :, None, :
        ]
        D.setflags(write=False)
        return D

    @property
    def _pattern(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _bordered_pattern(self.ntst, self.ncol, self.n)

    def _jacobian_parts(
        self,
        u: np.ndarray,
        counter: dict,
        F: np.ndarray | None,
        exact_fp: bool,
        out: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """Field evaluations and collocation blocks of the Jacobian at ``u``.

        Returns ``(blocks, Jx, F, Fp, T)``: ``blocks[j,k,i,l,i2] = D[k,l]/h_j delta(i,i2) -
        T L[k,l] J[j,k,i,i2]`` (``(ntst, ncol, n, ncol + 1, n)``, written into ``out`` when
        given), the field Jacobians, ``f`` and ``∂f/∂lam`` at the Gauss points and the period.
        """
        X, T, lam = self.split(u)
        Xc, _ = self.at_gauss(X)
        Jx = self.eval_jac(Xc, lam, counter)
        if F is None:
            F = self.eval_f(Xc, lam, counter)
        Fp = self.eval_fp(Xc, lam, counter, F, exact=exact_fp)
        # the first term depends only on the mesh (cached), -T L J is one broadcast product
        const = self._derivative_blocks
        blocks = np.empty(const.shape) if out is None else out.reshape(const.shape)
        np.multiply((-T) * self.Lg[None, :, None, :, None], Jx[:, :, :, None, :], out=blocks)
        blocks += const
        return blocks, Jx, F, Fp, T

    def bordered_jacobian(
        self,
        u: np.ndarray,
        dXref: np.ndarray,
        border: np.ndarray,
        counter: dict,
        F: np.ndarray | None = None,
        exact_fp: bool = True,
    ) -> tuple[sp.csc_matrix, np.ndarray]:
        """Square CSC matrix: the Jacobian of :meth:`residual` with ``border`` as last row.

        Also returns the blocks ``∂f/∂x`` at the Gauss points (``(ntst, ncol, n, n)``), from
        which the Floquet multipliers are computed. ``F`` (``f`` at the Gauss points of ``u``,
        from :meth:`residual`) saves one sweep of evaluations. ``exact_fp=False`` takes the
        parameter column from a forward difference of ``F`` even when the problem has
        ``dfdp`` (one sweep of ``f`` instead of one of ``dfdp``; relative error ~1e-8): for a
        chord matrix, which only sets the convergence rate of the corrector.
        """
        data = self._csc_buffer()
        nb = self._derivative_blocks.size
        _, Jx, F, Fp, T = self._jacobian_parts(u, counter, F, exact_fp, out=data[:nb])
        return self._csc(data, F, Fp, T, dXref, border), Jx

    def _csc_buffer(self) -> np.ndarray:
        """An empty buffer for :meth:`_csc`: the collocation blocks first, then the rest."""
        ncoll = self.ntst * self.ncol * self.n
        return np.empty(self._derivative_blocks.size + 2 * (ncoll + self.n) + self.n_x + self.size)

    def _csc(self, data, F, Fp, T, dXref, border) -> sp.csc_matrix:
        """The bordered matrix from a buffer whose first entries hold the collocation blocks.

        The entries are written in the natural order of :func:`_bordered_pattern` into the
        rest of ``data``; the CSC values are one permutation of it (no COO sorting).
        """
        n = self.n
        nb = self._derivative_blocks.size
        ncoll = F.size
        sizes = np.cumsum([nb, ncoll, ncoll, n, n, self.n_x, self.size])
        np.negative(F.ravel(), out=data[sizes[0] : sizes[1]])
        np.multiply(-T, Fp.ravel(), out=data[sizes[1] : sizes[2]])
        data[sizes[2] : sizes[3]] = 1.0
        data[sizes[3] : sizes[4]] = -1.0
        data[sizes[4] : sizes[5]] = self.phase_row(dXref)
        data[sizes[5] :] = border
        order, indices, indptr = self._pattern
        return sp.csc_matrix((data[order], indices, indptr), shape=(self.size, self.size))

    def factor(
        self,
        u: np.ndarray,
        dXref: np.ndarray,
        border: np.ndarray,
        counter: dict,
        F: np.ndarray | None = None,
        exact_fp: bool = True,
        method: str | None = None,
    ) -> tuple[CondensedLU | SuperLU | ReorderedLU, np.ndarray]:
        """Factorisation of the matrix of :meth:`bordered_jacobian`, and the field Jacobians.

        Same arguments as :meth:`bordered_jacobian`; returns ``(lu, Jx)`` where ``lu.solve(b)``
        solves with that matrix (``b`` of shape ``(size,)`` or ``(size, k)``).

        ``method`` (default :data:`LU_METHOD`): ``"condensed"`` eliminates the interval
        interiors block by block without forming the sparse matrix and factorises the reduced
        system (:class:`CondensedLU`); ``"superlu"`` assembles the sparse matrix and calls
        :meth:`factorize` (the same factors as ``bordered_jacobian`` + ``factorize``). Both
        give the same solutions to rounding (relative differences ~1e-13 on the UAV's
        matrices). The condensed path falls back to SuperLU when one of its local
        eliminations meets a (numerically) singular block, and counts it in
        ``counter["lu_fallbacks"]`` (the key is created at the first fallback).
        """
        method = LU_METHOD if method is None else method
        if method not in ("condensed", "superlu"):
            raise ValueError(f"method must be 'condensed' or 'superlu', got {method!r}")
        if method == "condensed":
            blocks, Jx, F, Fp, T = self._jacobian_parts(u, counter, F, exact_fp)
            E = np.stack([-F.reshape(self.ntst, -1), (-T) * Fp.reshape(self.ntst, -1)], axis=2)
            dense = np.empty((2, self.size))
            dense[0, : self.n_x] = self.phase_row(dXref)
            dense[0, self.n_x :] = 0.0
            dense[1] = border
            shape = (self.ntst, self.ncol * self.n, (self.ncol + 1) * self.n)
            lu = CondensedLU.build(blocks.reshape(shape), E, dense, self.ncol, self.n)
            if lu is not None:
                return lu, Jx
            counter["lu_fallbacks"] = counter.get("lu_fallbacks", 0) + 1
            logger.debug("condensed factorisation met a singular block; using SuperLU")
            data = self._csc_buffer()
            data[: blocks.size] = blocks.ravel()
            return self.factorize(self._csc(data, F, Fp, T, dXref, border)), Jx
        M, Jx = self.bordered_jacobian(u, dXref, border, counter, F, exact_fp)
        return self.factorize(M), Jx

    def factorize(self, M: sp.csc_matrix) -> SuperLU | ReorderedLU:
        """Sparse LU of a matrix from :meth:`bordered_jacobian` (``.solve(b)`` like SuperLU's).

        The fill-reducing column order (SuperLU's minimum degree on the structure of
        ``M^T + M``, with its elimination-tree postorder) depends only on the sparsity
        pattern, which is fixed by ``(ntst, ncol, n)``. It is computed with the first matrix
        of a pattern and reused: later matrices are factorised with their columns in that
        order and no ordering step (about a third of SuperLU's time for the 2894 unknowns of
        60 x 4 points in 12 states). Partial pivoting is SuperLU's default in both cases, so
        the factors, and the solutions, are the same as those of a fresh
        ``splu(M, permc_spec="MMD_AT_PLUS_A")``.
        """
        return _splu_reordered((self.ntst, self.ncol, self.n), M)

    # -- interpolation -------------------------------------------------------------------------
    def evaluate(self, X: np.ndarray, tau: np.ndarray, derivative: int = 0) -> np.ndarray:
        """The piecewise polynomial (or its ``tau``-derivative) at ``tau`` in ``[0, 1]``."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
        j = np.clip(np.searchsorted(self.mesh, tau, side="right") - 1, 0, self.ntst - 1)
        z = (tau - self.mesh[j]) / self.h[j]
        B = lagrange_values(self.ncol, z, derivative) / self.h[j][:, None] ** derivative
        return np.einsum("pl,pln->pn", B, X[self.node_index[j]])

    def on_mesh(self, mesh: np.ndarray) -> Collocation:
        """The same discretisation on another mesh."""
        return Collocation(self.prob, self.param, self.p, np.asarray(mesh, float), self.ncol)

    def transfer(self, X: np.ndarray, other: Collocation) -> np.ndarray:
        """Node values on ``other``'s mesh of the orbit ``X`` given on this mesh."""
        return self.evaluate(X, other.tau_nodes)

    # -- mesh adaptation -----------------------------------------------------------------------
    def adapted_mesh(self, X: np.ndarray) -> np.ndarray:
        """A new mesh (same ``ntst``) equidistributing the ``(ncol+1)``-th derivative measure.

        As in AUTO (de Boor's criterion): the ``ncol``-th derivative of the local polynomial
        is constant on each interval; its jumps between neighbouring intervals estimate the
        ``(ncol+1)``-th derivative, whose ``1/(ncol+1)`` power is the error-equidistributing
        density. The orbit is periodic, so the first and last intervals are neighbours.
        """
        m = self.ncol
        Xi = X[self.node_index]  # (ntst, m+1, n)
        # m-th forward difference of the equidistant node values / spacing^m = m-th derivative
        diff = Xi
        for _ in range(m):
            diff = diff[:, 1:, :] - diff[:, :-1, :]
        dm = diff[:, 0, :] / (self.h[:, None] / m) ** m  # (ntst, n)
        h = self.h
        nxt = np.roll(dm, -1, axis=0)
        h_next = np.roll(h, -1)
        # (m+1)-th derivative at the right end of interval j (mesh point j+1)
        d1 = np.linalg.norm(nxt - dm, axis=1) * 2.0 / (h + h_next)
        d1_left = np.roll(d1, 1)  # at the left end of interval j
        density = (0.5 * (d1 + d1_left)) ** (1.0 / (m + 1))
        # Keep a floor so that flat parts keep some intervals (and the density never vanishes).
        mean = np.sum(density * h)
        if not np.isfinite(mean) or mean <= 0.0:
            return self.mesh.copy()
        density = np.maximum(density, 0.05 * mean)
        cum = np.concatenate([[0.0], np.cumsum(density * h)])
        targets = np.linspace(0.0, cum[-1], self.ntst + 1)
        # invert the piecewise-linear cumulative measure
        new = np.interp(targets, cum, self.mesh)
        new[0], new[-1] = 0.0, 1.0
        if np.any(np.diff(new) <= 0.0):
            return self.mesh.copy()
        return new


SuperLU = spla.SuperLU


class ReorderedLU:
    """SuperLU factors of ``M[:, q]``; :meth:`solve` returns the solution of ``M x = b``."""

    def __init__(self, lu: SuperLU, q: np.ndarray) -> None:
        self._lu = lu
        self._q = q

    @property
    def shape(self) -> tuple[int, int]:
        return self._lu.shape

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``x`` with ``M x = b`` (``b`` of shape ``(size,)`` or ``(size, k)``)."""
        y = self._lu.solve(b)
        x = np.empty_like(y)
        x[self._q] = y  # M[:, q] y = b  ->  x[q] = y
        return x


# The interval elimination of CondensedLU gives up (for SuperLU's global pivoting on the
# whole matrix) when the triangular factor of an interval's interior columns has a diagonal
# ratio below this: its inverse would amplify rounding errors beyond ~1e-6 of the block.
_CONDENSED_PIVOT_TOL = 1e-10


def _invert_upper(U: np.ndarray) -> None:
    """Invert a stack of nonsingular upper-triangular matrices ``(K, s, s)`` in place.

    Recursive 2 x 2 blocking, ``[[A, B], [0, C]]^-1 = [[A^-1, -A^-1 B C^-1], [0, C^-1]]``
    (LAPACK's ``trtri`` recursion; the two halves of an even size stacked into one call),
    down to row-by-row back substitution over the whole stack for ``s <= 9`` (bottom row
    first: row ``i`` of the inverse needs row ``i`` of ``U`` and the rows of the inverse
    below it, so it can overwrite ``U``). The entries below the diagonal must be zero (they
    stay zero). Batched products and elementwise work, where numpy's batched ``inv`` (an LU
    per matrix) costs about 5x more for the 36 x 36 factors of 4 points in 12 states.
    """
    K, s, _ = U.shape
    if s <= 9:
        diag = np.arange(s)
        d = 1.0 / U[:, diag, diag]  # a copy: the diagonal is overwritten below
        U[:, s - 1, s - 1] = d[:, s - 1]
        for i in range(s - 2, -1, -1):
            # row i of U X = I: X[i, j] = -sum_{m > i} U[i, m] X[m, j] / U[i, i] for j > i
            rest = np.einsum("km,kmj->kj", U[:, i, i + 1 :], U[:, i + 1 :, i + 1 :])
            rest *= -d[:, i, None]
            U[:, i, i + 1 :] = rest
            U[:, i, i] = d[:, i]
        return
    a = s // 2
    if 2 * a == s:
        both = np.concatenate([U[:, :a, :a], U[:, a:, a:]])
        _invert_upper(both)
        U[:, :a, :a] = both[:K]
        U[:, a:, a:] = both[K:]
    else:
        _invert_upper(U[:, :a, :a])
        _invert_upper(U[:, a:, a:])
    U[:, :a, a:] = -(U[:, :a, :a] @ U[:, :a, a:]) @ U[:, a:, a:]


def _householder(local: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """QR of a stack of tall matrices ``(K, p, q)`` as ``(V^T, T^T, R^-1)``; None if singular.

    ``Q^T local = [R; 0]`` with ``Q^T x = x - V (T^T (V^T x))`` (compact WY form
    ``Q = I - V T V^T``): one batched LAPACK ``geqrf`` (numpy's ``mode="raw"``), then ``T`` from
    Puglisi's identity ``T^-1 = triu(V^T V, 1) + diag(1 / tau)`` (``tau = 2 / |v|^2``), so that
    applying ``Q^T`` is three thin matrix products and ``Q`` is never formed (``orgqr``,
    numpy's ``mode="complete"``, costs 3x the factorisation here). ``T^T`` and ``R^-1`` are
    returned with zeros outside their triangles. ``None`` when ``R`` is numerically singular
    (:data:`_CONDENSED_PIVOT_TOL`) or not finite.
    """
    K, _, q = local.shape
    h, tau = np.linalg.qr(local, mode="raw")  # h[k, i] = column i of geqrf's output
    diag = np.arange(q)
    d = np.abs(h[:, diag, diag])  # |diag(R)|
    if not np.all(np.isfinite(d)) or np.any(
        np.min(d, axis=1) <= _CONDENSED_PIVOT_TOL * np.max(d, axis=1)
    ):
        return None
    # U = [T^-1; R], inverted in one pass
    U = np.empty((2 * K, q, q))
    U[K:] = h[:, :, :q].transpose(0, 2, 1)  # R on and above the diagonal
    VT = h
    VT *= _upper_mask(q, VT.shape[2], 1)  # row i: reflector i (unit entry i, zero before)
    VT[:, diag, diag] = 1.0
    np.matmul(VT, VT.transpose(0, 2, 1), out=U[:K])
    U *= _upper_mask(q, q, 0)  # R's reflectors and V^T V's lower half out
    # tau = 0 (a column already zero below the diagonal): LAPACK's reflector is the identity,
    # for which the identity for T^-1 fails; the reflection v = e_i, tau = 2 (a sign flip of
    # row i, which later reflectors do not touch) serves instead, with row i of R negated
    skip = tau == 0.0
    if np.any(skip):
        tau = np.where(skip, 2.0, tau)
        U[K:][skip] = -U[K:][skip]
    U[:K, diag, diag] = 1.0 / tau
    _invert_upper(U)
    return VT, U[:K].transpose(0, 2, 1), U[K:]


@lru_cache(maxsize=16)
def _upper_mask(q: int, p: int, k: int) -> np.ndarray:
    """``1.0`` on and above diagonal ``k`` of a ``q x p`` matrix, ``0.0`` below (read-only)."""
    mask = np.triu(np.ones((q, p)), k)
    mask.setflags(write=False)
    return mask


class CondensedLU:
    """Condensation of the bordered collocation matrix, then a sparse LU of what is left.

    The matrix of :meth:`Collocation.bordered_jacobian` is factorised without forming it:

    1. On each mesh interval the ``ncol n`` collocation equations are rotated by the QR
       factorisation of their columns on the ``(ncol - 1) n`` interior node values (all
       intervals in one batched call). The first ``(ncol - 1) n`` rotated equations express
       the interiors through the interval's end nodes, ``T`` and ``lam``; the last ``n``
       relate only those (AUTO's condensation of parameters, with orthogonal local
       pivoting instead of Gaussian). The phase and border rows are reduced with the
       first ones.
    2. What is left has the structure of a bordered collocation matrix with one point per
       interval: ``ntst`` blocks of ``n`` rows between consecutive mesh nodes, with their
       ``T`` and ``lam`` columns, the periodicity rows and the two dense rows, ``(ntst + 1) n
       + 2`` unknowns (494 instead of 1934 for 40 x 4 points in 12 states). It is factorised
       by SuperLU (partial pivoting over the whole reduced system, fill-reducing column order
       computed once per size and reused, as in :meth:`Collocation.factorize`). Near a fold
       or a period doubling the near-singularity of the unbordered system is in this part,
       which the border removes; the interval blocks of step 1 are well conditioned.

    Every operation of step 1 is orthogonal except the inverse of the triangular factor,
    whose conditioning is checked: :meth:`build` returns ``None`` when an interval block is
    numerically singular, and the caller falls back to SuperLU on the whole matrix.

    Cost (``benchmarks/bench_colloc_lu.py``, the UAV's cycle family, 40 x 4 points, 12
    states, one thread, shared machine): the factorisation without the field Jacobians is
    about 10 % cheaper than assembling the sparse matrix and factorising it with SuperLU
    (in the family: 3.6 vs 4.0 ms each; the 494-unknown reduced SuperLU is 0.7 ms of it,
    the batched ``geqrf`` 0.8 ms), a solve about 10 % dearer (0.12 vs 0.11 ms); the
    family 4 % faster. Memory traffic, not arithmetic, bounds it: a hot loop over one
    matrix runs it in 2.8 ms.
    """

    def __init__(self, factors: tuple | None, reduced: SuperLU | ReorderedLU, ntst, ncol, n):
        self._factors = factors  # (V^T, T^T, P R^-1, R^-1, H) of step 1, None for ncol = 1
        self._reduced = reduced
        self._ntst, self._ncol, self._n = ntst, ncol, n
        self._size = (ntst * ncol + 1) * n + 2

    @property
    def shape(self) -> tuple[int, int]:
        return self._size, self._size

    @classmethod
    def build(
        cls, G: np.ndarray, E: np.ndarray, dense: np.ndarray, ncol: int, n: int
    ) -> CondensedLU | None:
        """Factorise from the blocks; ``None`` when an interval block is numerically singular.

        Parameters
        ----------
        G : ndarray
            Collocation blocks ``(ntst, ncol n, (ncol + 1) n)``: rows of interval ``j``, columns
            of its nodes ``j ncol ... (j + 1) ncol``.
        E : ndarray
            Their ``T`` and ``lam`` columns, ``(ntst, ncol n, 2)``.
        dense : ndarray
            The phase row and the border row over all unknowns, ``(2, size)``.
        ncol, n : int
            Collocation points per interval, states.
        """
        nt = G.shape[0]
        p = ncol * n
        q = p - n
        n_x = (nt * ncol + 1) * n
        Dx = dense[:, :n_x]
        Pn = Dx.reshape(2, nt * ncol + 1, n)[:, ::ncol].copy()  # dense rows on the mesh nodes
        Pe = np.array(dense[:, n_x:], dtype=float)
        outer = np.concatenate([G[:, :, :n], G[:, :, p:], E], axis=2)  # (nt, p, 2n + 2)
        factors = None
        if ncol > 1:
            qr = _householder(G[:, :, n:p])
            if qr is None:
                return None
            VT, TT, Rinv = qr
            V = VT.transpose(0, 2, 1)
            rotated = outer
            rotated -= V @ (TT @ (VT @ outer))  # Q^T outer, in place
            H = Rinv @ rotated[:, :q]  # interiors z = R^-1 (Q1^T b) - H y
            # the dense rows' coefficients on the interiors, P (nt, 2, q): P z = P R^-1 Q1^T b
            # - P H y, so they gain -P H on the outer unknowns y = (left, right, T, lam)
            P = Dx[:, : n_x - n].reshape(2, nt, ncol, n)[:, :, 1:, :].reshape(2, nt, q)
            PR = P.transpose(1, 0, 2) @ Rinv
            PH = PR @ rotated[:, :q]
            Pn[:, :-1] -= PH[:, :, :n].transpose(1, 0, 2)
            Pn[:, 1:] -= PH[:, :, n : 2 * n].transpose(1, 0, 2)
            Pe -= PH[:, :, 2 * n :].sum(axis=0)
            factors = (VT, TT, PR, Rinv, H)
            B = rotated[:, q:]  # (nt, n, 2n + 2): the condensed blocks
        else:
            B = outer
        data = np.concatenate(
            [
                B[:, :, : 2 * n].ravel(),
                B[:, :, 2 * n].ravel(),
                B[:, :, 2 * n + 1].ravel(),
                np.ones(n),
                -np.ones(n),
                np.concatenate([Pn.reshape(2, -1), Pe], axis=1),
            ],
            axis=None,
        )
        if not np.all(np.isfinite(data)):
            return None
        order, indices, indptr = _reduced_pattern(nt, n)
        size = (nt + 1) * n + 2
        M = sp.csc_matrix((data[order], indices, indptr), shape=(size, size))
        return cls(factors, _splu_reordered(("reduced", nt, n), M), nt, ncol, n)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """``x`` with ``M x = b`` (``b`` of shape ``(size,)`` or ``(size, k)``)."""
        b = np.asarray(b, dtype=float)
        nt, nc, n = self._ntst, self._ncol, self._n
        b2 = b.reshape(self._size, -1)
        k = b2.shape[1]
        ncoll = nt * nc * n
        r = b2[:ncoll].reshape(nt, nc * n, k)
        dense_rhs = b2[ncoll + n :]
        if self._factors is not None:
            VT, TT, PR, Rinv, H = self._factors
            t = r - VT.transpose(0, 2, 1) @ (TT @ (VT @ r))  # Q^T b per interval
            q = nc * n - n
            tq = t[:, :q]
            dense_rhs = dense_rhs - (PR @ tq).sum(axis=0)
            r = t[:, q:]
        y = self._reduced.solve(np.concatenate([r.reshape(nt * n, k), b2[ncoll:-2], dense_rhs]))
        nodes = y[: (nt + 1) * n].reshape(nt + 1, n, k)
        e = y[(nt + 1) * n :]
        if self._factors is None:
            return y.reshape(b.shape)
        Y = np.concatenate([nodes[:-1], nodes[1:], np.broadcast_to(e, (nt, 2, k))], axis=1)
        X = np.empty((nt, nc, n, k))
        X[:, 0] = nodes[:-1]
        X[:, 1:] = (Rinv @ tq - H @ Y).reshape(nt, nc - 1, n, k)
        x = np.concatenate([X.reshape(ncoll, k), nodes[-1], e])
        return x.reshape(b.shape)


@lru_cache(maxsize=8)
def _reduced_pattern(nt: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed CSC pattern of :class:`CondensedLU`'s reduced matrix: ``(order, indices, indptr)``.

    Unknowns: the ``nt + 1`` mesh nodes, ``T``, ``lam``. Rows, in the natural order of the
    entries: the condensed blocks ``(nt, n, 2 n)`` on the nodes ``j, j + 1``, their ``T`` and
    ``lam`` columns, periodicity (+1 on node 0, -1 on node ``nt``), the two dense rows over
    all unknowns. ``order`` permutes that order into CSC order (no position repeats).
    """
    size = (nt + 1) * n + 2
    nb = nt * n
    j = np.arange(nt)[:, None, None, None]
    i = np.arange(n)[None, :, None, None]
    l = np.arange(2)[None, None, :, None]
    i2 = np.arange(n)[None, None, None, :]
    shape = (nt, n, 2, n)
    r_blk = np.broadcast_to(j * n + i, shape).ravel()
    c_blk = np.broadcast_to((j + l) * n + i2, shape).ravel()
    r_b = np.arange(nb)
    r_per = nb + np.arange(n)
    rows = np.concatenate([r_blk, r_b, r_b, r_per, r_per, np.repeat(size - 2 + np.arange(2), size)])
    cols = np.concatenate(
        [
            c_blk,
            np.full(nb, size - 2),
            np.full(nb, size - 1),
            np.arange(n),
            nt * n + np.arange(n),
            np.tile(np.arange(size), 2),
        ]
    )
    order = np.lexsort((rows, cols))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=size))])
    return order, rows[order].astype(np.int32), indptr.astype(np.int32)


def _splu_reordered(key: tuple, M: sp.csc_matrix) -> SuperLU | ReorderedLU:
    """SuperLU of ``M`` with the column order remembered for its pattern ``key``.

    The first matrix of a pattern is ordered by SuperLU (minimum degree on ``M^T + M``); later
    ones reuse that order with no ordering step (see :meth:`Collocation.factorize`).
    """
    reorder = _COLUMN_ORDERS.get(key)
    if reorder is None:
        lu = spla.splu(M, permc_spec="MMD_AT_PLUS_A")
        _remember_order(key, np.asarray(lu.perm_c), M)
        return lu
    q, gather, indices, indptr = reorder
    Mq = sp.csc_matrix((M.data[gather], indices, indptr), shape=M.shape)
    return ReorderedLU(spla.splu(Mq, permc_spec="NATURAL"), q)


# Column orders of the bordered matrices by pattern, (ntst, ncol, n), and of CondensedLU's
# reduced ones, ("reduced", ntst, n): the inverse of SuperLU's perm_c, and the gather index,
# row indices and column pointers of M[:, q] in CSC.
_COLUMN_ORDERS: dict[tuple, tuple[np.ndarray, ...]] = {}


def _remember_order(key: tuple, perm_c: np.ndarray, M: sp.csc_matrix) -> None:
    q = np.empty_like(perm_c)
    q[perm_c] = np.arange(perm_c.size)  # column j of SuperLU's permuted matrix is M[:, q[j]]
    starts, ends = M.indptr[q], M.indptr[q + 1]
    lengths = ends - starts
    indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(M.indptr.dtype)
    gather = np.repeat(starts - indptr[:-1], lengths) + np.arange(indptr[-1])
    entry = (q, gather, M.indices[gather].copy(), indptr)
    for a in entry:
        a.setflags(write=False)
    if len(_COLUMN_ORDERS) >= 16:
        _COLUMN_ORDERS.pop(next(iter(_COLUMN_ORDERS)))
    _COLUMN_ORDERS[key] = entry


@lru_cache(maxsize=8)
def _block_sparsity(nt: int, nc: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the collocation blocks ``(nt, nc, n, nc + 1, n)``.

    They depend only on the sizes (not on the mesh), so they are shared between meshes.
    """
    j = np.arange(nt)[:, None, None, None, None]
    k = np.arange(nc)[None, :, None, None, None]
    i = np.arange(n)[None, None, :, None, None]
    l = np.arange(nc + 1)[None, None, None, :, None]
    i2 = np.arange(n)[None, None, None, None, :]
    shape = (nt, nc, n, nc + 1, n)
    rows = np.broadcast_to((j * nc + k) * n + i, shape).ravel()
    cols = np.broadcast_to((j * nc + l) * n + i2, shape).ravel()
    return rows, cols


@lru_cache(maxsize=8)
def _bordered_pattern(nt: int, nc: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fixed CSC pattern of the bordered matrix: ``(order, indices, indptr)``.

    Entries are generated in a natural order (collocation blocks, their period and parameter
    columns, periodicity, the phase row over the orbit unknowns, the border row over all
    unknowns); ``order`` permutes them into CSC order. No position repeats, so each new
    matrix is only a permutation of its values (no COO sorting, no stacking).
    """
    rows_b, cols_b = _block_sparsity(nt, nc, n)
    n_nodes = nt * nc + 1
    n_x = n_nodes * n
    size = n_x + 2
    ncoll = nt * nc * n
    r_coll = np.arange(ncoll)
    ri = ncoll + np.arange(n)
    rows = np.concatenate(
        [rows_b, r_coll, r_coll, ri, ri, np.full(n_x, ncoll + n), np.full(size, size - 1)]
    )
    cols = np.concatenate(
        [
            cols_b,
            np.full(ncoll, n_x),
            np.full(ncoll, n_x + 1),
            np.arange(n),
            (n_nodes - 1) * n + np.arange(n),
            np.arange(n_x),
            np.arange(size),
        ]
    )
    order = np.lexsort((rows, cols))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=size))])
    return order, rows[order].astype(np.int32), indptr.astype(np.int32)
