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

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._problem import Problem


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
        X, T, lam = self.split(u)
        n = self.n
        Xc, _ = self.at_gauss(X)
        Jx = self.eval_jac(Xc, lam, counter)
        if F is None:
            F = self.eval_f(Xc, lam, counter)
        Fp = self.eval_fp(Xc, lam, counter, F, exact=exact_fp)
        # The entries in the natural order of _bordered_pattern, written into one buffer:
        # block[j,k,i,l,i2] = D[k,l]/h_j delta(i,i2) - T L[k,l] J[j,k,i,i2], where the first
        # term depends only on the mesh (cached) and -T L J is one broadcast product.
        const = self._derivative_blocks
        nb, ncoll = const.size, F.size
        sizes = np.cumsum([nb, ncoll, ncoll, n, n, self.n_x, self.size])
        data = np.empty(sizes[-1])
        blocks = data[:nb].reshape(const.shape)
        np.multiply((-T) * self.Lg[None, :, None, :, None], Jx[:, :, :, None, :], out=blocks)
        blocks += const
        np.negative(F.ravel(), out=data[sizes[0] : sizes[1]])
        np.multiply(-T, Fp.ravel(), out=data[sizes[1] : sizes[2]])
        data[sizes[2] : sizes[3]] = 1.0
        data[sizes[3] : sizes[4]] = -1.0
        data[sizes[4] : sizes[5]] = self.phase_row(dXref)
        data[sizes[5] :] = border
        order, indices, indptr = self._pattern
        M = sp.csc_matrix((data[order], indices, indptr), shape=(self.size, self.size))
        return M, Jx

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
        key = (self.ntst, self.ncol, self.n)
        reorder = _COLUMN_ORDERS.get(key)
        if reorder is None:
            lu = spla.splu(M, permc_spec="MMD_AT_PLUS_A")
            _remember_order(key, np.asarray(lu.perm_c), M)
            return lu
        q, gather, indices, indptr = reorder
        Mq = sp.csc_matrix((M.data[gather], indices, indptr), shape=M.shape)
        return ReorderedLU(spla.splu(Mq, permc_spec="NATURAL"), q)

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


# Column orders of the bordered matrices by pattern (ntst, ncol, n): the inverse of SuperLU's
# perm_c, and the gather index, row indices and column pointers of M[:, q] in CSC.
_COLUMN_ORDERS: dict[tuple[int, int, int], tuple[np.ndarray, ...]] = {}


def _remember_order(key: tuple[int, int, int], perm_c: np.ndarray, M: sp.csc_matrix) -> None:
    q = np.empty_like(perm_c)
    q[perm_c] = np.arange(perm_c.size)  # column j of SuperLU's permuted matrix is M[:, q[j]]
    starts, ends = M.indptr[q], M.indptr[q + 1]
    lengths = ends - starts
    indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(M.indptr.dtype)
    gather = np.repeat(starts - indptr[:-1], lengths) + np.arange(indptr[-1])
    entry = (q, gather, M.indices[gather].copy(), indptr)
    for a in entry:
        a.setflags(write=False)
    if len(_COLUMN_ORDERS) >= 8:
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
