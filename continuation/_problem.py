"""The problem: a vector field ``f(x, p)`` with optional derivatives.

The model always receives its whole parameter vector ``p``; the engine moves one or two
named slots of it. Missing derivatives are computed by central finite differences (batched
when the field is vectorised over a leading axis). Fields whose derivatives are vectorised too
(``vectorized_derivatives``) are evaluated at many points with one call per sweep
(:meth:`Problem.rhs_many`, :meth:`Problem.jac_x_many`, :meth:`Problem.jac_p_many`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ._status import ContinuationError

ArrayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _fd_step(x: np.ndarray) -> np.ndarray:
    # Central differences: truncation O(h^2), rounding O(eps/h) -> h ~ eps^(1/3) * scale.
    return np.cbrt(np.finfo(float).eps) * np.maximum(1.0, np.abs(x))


@dataclass(frozen=True, eq=False)
class Problem:
    """An ODE vector field ``dx/dt = f(x, p)`` with a starting point.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)`` with ``x`` of shape ``(n,)`` and ``p`` of shape ``(m,)``. When
        ``vectorized`` is true, ``f`` must also accept ``x`` of shape ``(k, n)`` (and ``p`` of
        shape ``(k, m)``) and return ``(k, n)``; finite differences then use one batched call.
    x0, p0 : array_like
        Starting state and full parameter vector.
    jac : callable, optional
        ``jac(x, p) -> (n, n)`` dense array or scipy sparse matrix, ``∂f/∂x``.
    dfdp : callable, optional
        ``dfdp(x, p) -> (n, m)``, ``∂f/∂p``.
    names : sequence of str, optional
        Names of the parameters, used in results and messages.
    vectorized : bool
        Whether ``f`` accepts a leading batch axis.
    vectorized_derivatives : bool
        Whether the given ``jac`` and ``dfdp`` accept a leading batch axis too (requires
        ``vectorized=True`` and at least one of them): besides the single-point calls above,
        ``jac(X, P) -> (k, n, n)`` (dense) and ``dfdp(X, P) -> (k, n, m)`` for ``X`` of shape
        ``(k, n)`` and ``P`` of shape ``(k, m)`` (row ``i`` of ``P`` belongs to row ``i`` of
        ``X``). Sweeps over many points (the collocation of periodic orbits) then make one
        call instead of one per point. Results must equal the stacked single-point values.
        The batched shapes are checked once at construction (with ``k = 2``).
    """

    f: ArrayFn
    x0: np.ndarray
    p0: np.ndarray
    jac: Callable[[np.ndarray, np.ndarray], np.ndarray | sp.spmatrix] | None = None
    dfdp: ArrayFn | None = None
    names: tuple[str, ...] = field(default=())
    vectorized: bool = False
    vectorized_derivatives: bool = False

    def __post_init__(self) -> None:
        if not callable(self.f):
            raise ContinuationError(f"f must be callable, got {type(self.f).__name__}")
        x0 = np.array(self.x0, dtype=float)
        p0 = np.array(self.p0, dtype=float)
        if x0.ndim != 1 or x0.size == 0:
            raise ContinuationError(f"x0 must be a non-empty 1-D array, got shape {x0.shape}")
        if p0.ndim != 1 or p0.size == 0:
            raise ContinuationError(f"p0 must be a non-empty 1-D array, got shape {p0.shape}")
        if not np.all(np.isfinite(x0)):
            raise ContinuationError(f"x0 must be finite, got {x0}")
        if not np.all(np.isfinite(p0)):
            raise ContinuationError(f"p0 must be finite, got {p0}")
        names = tuple(self.names) if self.names else tuple(f"p{i}" for i in range(p0.size))
        if len(names) != p0.size:
            raise ContinuationError(f"names has {len(names)} entries but p0 has {p0.size}: {names}")
        object.__setattr__(self, "x0", x0)
        object.__setattr__(self, "p0", p0)
        object.__setattr__(self, "names", names)
        x0.setflags(write=False)
        p0.setflags(write=False)
        value = np.asarray(self.f(x0.copy(), p0.copy()), dtype=float)
        if value.shape != x0.shape:
            raise ContinuationError(
                f"f(x0, p0) returned shape {value.shape}, expected {x0.shape} (the state shape)"
            )
        if not np.all(np.isfinite(value)):
            raise ContinuationError(f"f(x0, p0) is not finite: {value}")
        for flag in ("vectorized", "vectorized_derivatives"):
            if not isinstance(getattr(self, flag), bool | np.bool_):
                raise ContinuationError(
                    f"{flag} must be True or False, got {getattr(self, flag)!r}"
                )
        if self.vectorized_derivatives and not self.vectorized:
            raise ContinuationError(
                "vectorized_derivatives=True requires vectorized=True (f batched as well)"
            )
        if self.vectorized:
            self._check_batched()

    def _check_batched(self) -> None:
        """One batched call of each vectorised callable (k = 2) to check the shapes."""
        n, m, k = self.n, self.m, 2
        X = np.tile(self.x0, (k, 1))
        P = np.tile(self.p0, (k, 1))
        shape = np.shape(self.f(X.copy(), P.copy()))
        if shape != (k, n):
            raise ContinuationError(
                f"f(X, P) with X of shape {X.shape} returned shape {shape}, expected {(k, n)} "
                "(vectorized=True: f must accept a leading batch axis)"
            )
        if not self.vectorized_derivatives:
            return
        if self.jac is None and self.dfdp is None:
            raise ContinuationError(
                "vectorized_derivatives=True needs jac or dfdp (got neither: finite "
                "differences are batched through f already)"
            )
        for name, fn, expected in (
            ("jac", self.jac, (k, n, n)),
            ("dfdp", self.dfdp, (k, n, m)),
        ):
            if fn is None:
                continue
            value = fn(X.copy(), P.copy())
            if sp.issparse(value):
                raise ContinuationError(
                    f"{name}(X, P) returned a sparse matrix; with vectorized_derivatives=True "
                    f"it must return a dense array of shape {expected}"
                )
            if np.shape(value) != expected:
                raise ContinuationError(
                    f"{name}(X, P) with X of shape {X.shape} returned shape "
                    f"{np.shape(value)}, expected {expected} (vectorized_derivatives=True)"
                )

    @property
    def n(self) -> int:
        """State dimension."""
        return self.x0.size

    @property
    def m(self) -> int:
        """Number of parameters."""
        return self.p0.size

    def param_index(self, param: int | str) -> int:
        """Index of a parameter given by position or by name."""
        if isinstance(param, str):
            if param not in self.names:
                raise ContinuationError(f"unknown parameter {param!r}; known: {self.names}")
            return self.names.index(param)
        index = int(param)
        if not 0 <= index < self.m:
            raise ContinuationError(f"parameter index {param} outside [0, {self.m - 1}]")
        return index

    # -- evaluations -------------------------------------------------------------------------
    def rhs(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``f(x, p)`` as a float array of shape ``(n,)``."""
        return np.asarray(self.f(x, p), dtype=float)

    def jac_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray | sp.spmatrix:
        """``∂f/∂x`` (dense, or sparse when the user's ``jac`` returns sparse)."""
        if self.jac is not None:
            J = self.jac(x, p)
            if sp.issparse(J):
                return sp.csc_matrix(J, dtype=float)
            return np.asarray(J, dtype=float)
        return self._fd_x(x, p)

    def jac_x_dense(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``∂f/∂x`` as a dense array."""
        J = self.jac_x(x, p)
        return J.toarray() if sp.issparse(J) else J

    def jac_p(self, x: np.ndarray, p: np.ndarray, index: int | None = None) -> np.ndarray:
        """``∂f/∂p`` of shape ``(n, m)``, or only column ``index`` of shape ``(n,)``."""
        if self.dfdp is not None:
            D = np.asarray(self.dfdp(x, p), dtype=float)
            return D if index is None else D[:, index]
        cols = range(self.m) if index is None else [index]
        h = _fd_step(p)
        if self.vectorized:
            k = len(cols)
            P = np.tile(p, (2 * k, 1))
            for j, c in enumerate(cols):
                P[j, c] += h[c]
                P[k + j, c] -= h[c]
            F = np.asarray(self.f(np.tile(x, (2 * k, 1)), P), dtype=float)
            D = ((F[:k] - F[k:]) / (2.0 * h[list(cols)])[:, None]).T
        else:
            D = np.empty((self.n, len(cols)))
            for j, c in enumerate(cols):
                pp = p.copy()
                pm = p.copy()
                pp[c] += h[c]
                pm[c] -= h[c]
                D[:, j] = (self.rhs(x, pp) - self.rhs(x, pm)) / (2.0 * h[c])
        return D if index is None else D[:, 0]

    # -- evaluations at many points (one call per sweep when the problem allows it) -----------
    def rhs_many(self, X: np.ndarray, P: np.ndarray) -> np.ndarray:
        """``f`` at the rows of ``X`` ``(k, n)`` with parameters ``P`` ``(k, m)``: ``(k, n)``."""
        if self.vectorized:
            return np.asarray(self.f(X, P), dtype=float).reshape(X.shape)
        return np.array([self.rhs(x, p) for x, p in zip(X, P, strict=True)]).reshape(X.shape)

    def jac_x_many(self, X: np.ndarray, P: np.ndarray) -> np.ndarray:
        """Dense ``∂f/∂x`` at the rows of ``X`` ``(k, n)`` with ``P`` ``(k, m)``: ``(k, n, n)``.

        One call of ``jac`` when it is vectorised, one batched call of ``f`` for central
        differences when only ``f`` is (steps as in :meth:`jac_x`), else one call per row.
        """
        k, n = X.shape
        if self.jac is not None and self.vectorized_derivatives:
            return np.asarray(self.jac(X, P), dtype=float).reshape(k, n, n)
        if self.jac is None and self.vectorized:
            h = _fd_step(X)  # (k, n): the same steps as _fd_x per row
            E = np.eye(n)
            Xp = X[:, None, :] + h[:, :, None] * E[None, :, :]  # (k, direction, n)
            Xm = X[:, None, :] - h[:, :, None] * E[None, :, :]
            batch = np.concatenate([Xp.reshape(-1, n), Xm.reshape(-1, n)])
            Pb = np.repeat(np.concatenate([P, P]), n, axis=0)
            Fb = np.asarray(self.f(batch, Pb), dtype=float)
            Fp = Fb[: k * n].reshape(k, n, n)
            Fm = Fb[k * n :].reshape(k, n, n)
            # (k, direction, component) -> J[k, component, direction]
            return np.transpose((Fp - Fm) / (2.0 * h[:, :, None]), (0, 2, 1))
        return np.array([self.jac_x_dense(x, p) for x, p in zip(X, P, strict=True)]).reshape(
            k, n, n
        )

    def jac_p_many(self, X: np.ndarray, P: np.ndarray, index: int | None = None) -> np.ndarray:
        """``∂f/∂p`` at the rows of ``X`` ``(k, n)`` with ``P`` ``(k, m)``: ``(k, n, m)``, or
        only column ``index``: ``(k, n)``. One call of ``dfdp`` when it is vectorised."""
        k, n = X.shape
        if self.dfdp is not None and self.vectorized_derivatives:
            D = np.asarray(self.dfdp(X, P), dtype=float).reshape(k, n, self.m)
            return D if index is None else D[:, :, index]
        D = np.array([self.jac_p(x, p, index) for x, p in zip(X, P, strict=True)])
        return D.reshape((k, n, self.m) if index is None else (k, n))

    def _fd_x(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        if self.vectorized and self.jac is None:
            # the one-point case of the batched central differences (same steps, same call)
            return self.jac_x_many(x[None, :], p[None, :])[0]
        n = self.n
        h = _fd_step(x)
        J = np.empty((n, n))
        for j in range(n):
            xp = x.copy()
            xm = x.copy()
            xp[j] += h[j]
            xm[j] -= h[j]
            J[:, j] = (self.rhs(xp, p) - self.rhs(xm, p)) / (2.0 * h[j])
        return J

    def with_start(self, x0: Sequence[float] | np.ndarray, p0: Sequence[float] | np.ndarray):
        """A copy of the problem with another starting point."""
        return Problem(
            self.f,
            x0,
            p0,
            jac=self.jac,
            dfdp=self.dfdp,
            names=self.names,
            vectorized=self.vectorized,
            vectorized_derivatives=self.vectorized_derivatives,
        )
