"""Two-parameter continuation of fold and Hopf curves of equilibria, with codimension-2 points.

Both curves are followed by the pseudo-arclength core (:func:`continue_curve`) on
*minimally augmented* systems (Govaerts; Kuznetsov), so the unknowns are only the state, the two
free parameters and, for Hopf curves, ``kappa = omega^2``:

* fold curve, ``y = (x, p_i, p_j)``: ``f(x, p) = 0`` and ``g(x, p) = 0`` where ``g`` is the last
  component of the solution of the bordered system ``[[A, b], [c^T, 0]] [v; g] = [0; 1]``
  (``A = f_x``). ``g = 0`` exactly when ``A`` is singular; ``g_z = -w^T A_z v`` with ``w`` from
  the transposed system.
* Hopf curve, ``y = (x, p_i, p_j, kappa)``: ``f = 0`` and two entries of the ``2 x 2`` matrix
  ``G`` solving ``[[A^2 + kappa I, B], [C^T, 0]] [V; G] = [0; I_2]``. ``A^2 + kappa I`` has a
  two-dimensional kernel at a Hopf point (``kappa = omega^2``) and also at a neutral saddle
  (``kappa = -lambda^2 < 0``); the system stays regular through Bogdanov-Takens points, where
  ``kappa`` changes sign. The two entries are those giving the best-conditioned Jacobian; they
  and the borders are updated at every accepted point (borders: the current null vectors).

Second derivatives of ``f`` in the Jacobians of these systems come from central differences
of the Jacobian ``f_x`` (analytic when the problem has one). Linear algebra is dense: these
curves are for state dimensions up to a few hundred.

Accuracy: points satisfy ``|f|_inf <= newton_tol``; the augmented equation is scaled so that
its tolerance is not below its own noise floor, ``~eps_J |A|`` for folds and
``~2 omega eps_J |A| + 10 eps |A|^2`` for Hopf curves (``eps_J`` the relative error of
``f_x``: ``10 eps`` analytic, ``eps^(2/3)`` finite differences). Working with ``A^2`` thus
costs accuracy on stiff fields: with ``|A| ~ 1e4`` the Hopf parameters are good to ~1e-8
(measured on a 12-state embedding of the Brusselator), against ~1e-10 for ``|A| ~ 1``.

Codimension-2 points are detected by sign changes of test functions between consecutive points
and located by Newton's method on the defining system (the curve equations plus the test
function), starting from the secant estimate in the bracket:

* fold curve: ``CP`` (``w^T B(v, v)``), ``BT`` (``w^T v``: the null vectors become
  orthogonal), ``ZH`` (a pair of eigenvalues other than the zero one with zero sum, crossing
  as a complex pair ``±i omega``; real pairs with zero sum are neutral saddles, not points);
* Hopf curve: ``BT`` (``kappa = 0``), ``GH`` (``l1 = 0``), ``ZH`` (a real eigenvalue other
  than the Hopf pair crosses zero: the product of the remaining eigenvalues), ``HH``
  (a second complex pair crosses the imaginary axis: the bialternate-type product of pairwise
  sums of the remaining eigenvalues).

Normal-form data (see :mod:`continuation._normal_forms` for normalisations): ``CP``: ``c``;
``BT``: ``a``, ``b``; ``GH``: ``l2``, ``omega``; ``ZH``: ``omega``; ``HH``: ``omega1`` (the
followed pair), ``omega2``.
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ._normal_forms import (
    MultilinearForms,
    bogdanov_takens_coefficients,
    cusp_coefficient,
    first_lyapunov_coefficient,
    hopf_vectors,
    second_lyapunov_coefficient,
)
from ._palc import CurveRun, continue_curve, join_runs
from ._problem import Problem
from ._results import SpecialPoint
from ._settings import Settings
from ._status import ContinuationError, Status

logger = logging.getLogger(__name__)

_EPS = float(np.finfo(float).eps)

ProgressFn = Callable[[int, np.ndarray], None]


def _frozen(a: Any, dtype: Any) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


# -- the result --------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Curve:
    """A two-parameter fold (``kind="LP"``) or Hopf (``kind="HB"``) curve of equilibria.

    Attributes
    ----------
    kind : str
        ``"LP"`` for a fold curve, ``"HB"`` for a Hopf curve.
    x : ndarray, shape (k, n)
        States along the curve, ordered by arclength.
    p : ndarray, shape (k, m)
        Full parameter vectors (columns ``params`` vary).
    params : tuple of int
        Indices ``(i, j)`` of the two free parameters.
    arclength : ndarray, shape (k,)
        Pseudo-arclength (Euclidean in the unknowns ``(x, p_i, p_j[, kappa])``).
    eigenvalues : ndarray, shape (k, n), complex
        Eigenvalues of ``f_x``, sorted by descending real part.
    n_unstable : ndarray, shape (k,), int
        Eigenvalues with ``Re > stability_tol * max(1, max|lambda|)``.
    omega : ndarray, shape (k,) or None
        Hopf curves: angular frequency ``sqrt(kappa)`` (``nan`` on neutral-saddle parts,
        ``kappa < 0``). ``None`` for fold curves.
    kappa : ndarray, shape (k,) or None
        Hopf curves: ``kappa`` (``omega^2`` or ``-lambda^2`` at a neutral saddle).
    l1 : ndarray, shape (k,) or None
        Hopf curves: first Lyapunov coefficient (Kuznetsov normalisation; ``nan`` where
        ``kappa <= 0``), from one-level central differences of an analytic Jacobian
        (relative accuracy ~1e-8) or two-level ones of ``f`` (~1e-9): the GH test
        function; the reported points
        (``EP``, ``ZH``, ``HH`` data ``l1``) carry the Richardson-extrapolated value, and a
        sign change is confirmed and refined with it. ``None`` for fold curves.
    special_points : tuple of SpecialPoint
        Codimension-2 points (``CP``, ``BT``, ``ZH`` on fold curves; ``BT``, ``GH``, ``ZH``,
        ``HH`` on Hopf curves) and the two end points ``EP``, in arclength order.
    status : Status
        Why the curve ended (the more informative of its two ends).
    message : str
        Specific message naming both ends.
    counters : mapping
        ``nfev``, ``njev`` (evaluations of ``f`` and ``f_x`` by this module, finite
        differences included), ``n_residual``, ``n_jacobian``, ``newton_iterations``,
        ``rejected_steps`` (of the continuation), ``locate_iterations`` (Newton on defining
        systems) and ``wall_time`` (s).
    problem : Problem
    settings : Settings
    bounds : tuple of tuple of float
        The intervals of ``p_i`` and ``p_j``.
    start_index : int
        Index of the starting point.
    """

    kind: str
    x: np.ndarray
    p: np.ndarray
    params: tuple[int, int]
    arclength: np.ndarray
    eigenvalues: np.ndarray
    n_unstable: np.ndarray
    omega: np.ndarray | None
    kappa: np.ndarray | None
    l1: np.ndarray | None
    special_points: tuple[SpecialPoint, ...]
    status: Status
    message: str
    counters: Mapping[str, float]
    problem: Problem = field(repr=False)
    settings: Settings = field(repr=False)
    bounds: tuple[tuple[float, float], tuple[float, float]] = (
        (-np.inf, np.inf),
        (-np.inf, np.inf),
    )
    start_index: int = 0

    def __post_init__(self) -> None:
        for name in ("x", "p", "arclength"):
            object.__setattr__(self, name, _frozen(getattr(self, name), float))
        object.__setattr__(self, "eigenvalues", _frozen(self.eigenvalues, complex))
        object.__setattr__(self, "n_unstable", _frozen(self.n_unstable, int))
        for name in ("omega", "kappa", "l1"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, _frozen(getattr(self, name), float))
        object.__setattr__(self, "special_points", tuple(self.special_points))
        object.__setattr__(self, "counters", MappingProxyType(dict(self.counters)))

    def __len__(self) -> int:
        return self.x.shape[0]

    @property
    def success(self) -> bool:
        """Whether the curve ended normally (bound, step limit, closed loop)."""
        return self.status.success

    def points(self, kind: str) -> tuple[SpecialPoint, ...]:
        """The special points of one kind."""
        return tuple(sp_ for sp_ in self.special_points if sp_.kind == kind)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation for JSON export (complex values as ``[re, im]``)."""

        def opt(a: np.ndarray | None) -> list | None:
            return None if a is None else [None if np.isnan(v) else float(v) for v in a]

        return {
            "kind": self.kind,
            "x": self.x.tolist(),
            "p": self.p.tolist(),
            "params": list(self.params),
            "param_names": [self.problem.names[i] for i in self.params],
            "arclength": self.arclength.tolist(),
            "eigenvalues": [
                [[float(z.real), float(z.imag)] for z in row] for row in self.eigenvalues
            ],
            "n_unstable": self.n_unstable.tolist(),
            "omega": opt(self.omega),
            "kappa": opt(self.kappa),
            "l1": opt(self.l1),
            "special_points": [s.to_dict() for s in self.special_points],
            "status": self.status.name,
            "message": self.message,
            "counters": dict(self.counters),
            "bounds": [list(b) for b in self.bounds],
            "start_index": self.start_index,
        }


# -- evaluations with counters -----------------------------------------------------------------
class _Field:
    """``f``, dense ``f_x`` and their derivatives needed by the augmented systems."""

    def __init__(self, prob: Problem, i: int, j: int) -> None:
        self.prob = prob
        self.i, self.j = i, j
        self.n = prob.n
        self.nfev = 0
        self.njev = 0
        self.analytic = prob.jac is not None
        # Differences of an analytic Jacobian: h ~ eps^(1/3); of a finite-difference one
        # (noise ~ eps^(2/3)): h ~ eps^(2/9) balances noise / h against h^2.
        self.h = _EPS ** (1 / 3) if self.analytic else _EPS ** (2 / 9)
        # Relative error of f_x: rounding (analytic) or central differences (Problem._fd_x).
        self.jac_error = 10.0 * _EPS if self.analytic else _EPS ** (2 / 3)

    def params(self, p_base: np.ndarray, pi: float, pj: float) -> np.ndarray:
        p = p_base.copy()
        p[self.i] = pi
        p[self.j] = pj
        return p

    # A field that raises where it is undefined (a parameter leaving its physical range after a
    # predictor step, a failed inner solve) gives NaN, as in continue_equilibria: the corrector
    # rejects the step and the curve ends with a status instead of losing its points.
    _FAILURES = (ArithmeticError, ValueError, np.linalg.LinAlgError)

    def f(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.nfev += 1
        try:
            return self.prob.rhs(x, p)
        except ContinuationError:
            raise
        except self._FAILURES as exc:
            logger.warning("f raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full(self.n, np.nan)

    def A(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.njev += 1
        if not self.analytic:
            self.nfev += 2 * self.n
        try:
            J = self.prob.jac_x(x, p)
        except ContinuationError:
            raise
        except self._FAILURES as exc:
            logger.warning("jac raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full((self.n, self.n), np.nan)
        return J.toarray() if sp.issparse(J) else np.asarray(J, dtype=float)

    def fp(self, x: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
        if self.prob.dfdp is None:
            self.nfev += 2
        try:
            return self.prob.jac_p(x, p, k)
        except ContinuationError:
            raise
        except self._FAILURES as exc:
            logger.warning("dfdp raised %s at p = %s; treated as NaN", exc.__class__.__name__, p)
            return np.full(self.n, np.nan)

    def dA_dir(self, x: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``d/dt f_x(x + t u)`` at ``t = 0`` (central difference along the unit ``u``)."""
        nu = float(np.linalg.norm(u))
        if nu == 0.0:
            return np.zeros((self.n, self.n))
        e = u / nu
        h = self.h
        return (self.A(x + h * e, p) - self.A(x - h * e, p)) * (nu / (2 * h))

    def dA_dp(self, x: np.ndarray, p: np.ndarray, k: int) -> np.ndarray:
        h = self.h * max(1.0, abs(float(p[k])))
        pp, pm = p.copy(), p.copy()
        pp[k] += h
        pm[k] -= h
        return (self.A(x, pp) - self.A(x, pm)) / (2 * h)


def _solve_both(M: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``M^-1 rhs`` and ``M^-T rhs``; NaN when ``M`` is exactly singular (the corrector then
    treats the point as failed and shortens the step)."""
    if not np.all(np.isfinite(M)):
        nan = np.full(rhs.shape, np.nan)
        return nan, nan.copy()
    try:
        return np.linalg.solve(M, rhs), np.linalg.solve(M.T, rhs)
    except np.linalg.LinAlgError:
        nan = np.full(rhs.shape, np.nan)
        return nan, nan.copy()


def _unstable_count(ev: np.ndarray, settings: Settings) -> int:
    tol = getattr(settings, "stability_tol", 1e-10)
    scale = max(1.0, float(np.max(np.abs(ev)))) if ev.size else 1.0
    return int(np.sum(ev.real > tol * scale))


def _sorted_eigs(A: np.ndarray) -> np.ndarray:
    ev = np.linalg.eigvals(A)
    return ev[np.lexsort((-ev.imag, -ev.real))]


def _pair_sum_sign(ev: np.ndarray) -> float:
    """Sign of ``prod_{i<j} (lambda_i + lambda_j)`` (real for a real matrix), overflow-free."""
    if ev.size < 2:
        return 1.0
    ii, jj = np.triu_indices(ev.size, 1)
    s = ev[ii] + ev[jj]
    if np.any(s == 0):
        return 0.0
    phase = np.prod(s / np.abs(s))
    return float(np.sign(phase.real))


def _prod_sign(ev: np.ndarray) -> float:
    if ev.size == 0:
        return 1.0
    if np.any(ev == 0):
        return 0.0
    return float(np.sign(np.prod(ev / np.abs(ev)).real))


# -- the augmented systems ----------------------------------------------------------------------
class _System:
    """Common parts of the fold and Hopf systems (unknowns start with ``x, p_i, p_j``).

    Subclasses provide ``residual(y)``, ``jacobian(y)``, ``update(y)`` (new borders from an
    accepted point), ``state()`` / ``restore(state)`` (save and reset the borders).
    """

    kind = ""

    def __init__(self, F: _Field, p_base: np.ndarray, tol: float) -> None:
        self.F = F
        self.p_base = np.array(p_base, dtype=float)
        self.n = F.n
        self.tol = tol

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        return y[:n], self.F.params(self.p_base, y[n], y[n + 1])


class _FoldSystem(_System):
    kind = "LP"

    def __init__(
        self, F: _Field, p_base: np.ndarray, tol: float, b: np.ndarray, c: np.ndarray
    ) -> None:
        super().__init__(F, p_base, tol)
        self.b = b / np.linalg.norm(b)
        self.c = c / np.linalg.norm(c)
        self.gscale = 1.0

    def _bordered(self, A: np.ndarray):
        n = self.n
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n] = self.b
        M[n, :n] = self.c
        rhs = np.zeros(n + 1)
        rhs[n] = 1.0
        sol, solt = _solve_both(M, rhs)
        return sol[:n], solt[:n], sol[n]

    def null_vectors(self, y: np.ndarray, A: np.ndarray | None = None):
        x, p = self.split(y)
        A = self.F.A(x, p) if A is None else A
        v, w, g = self._bordered(A)
        return v, w, g, A

    def residual(self, y: np.ndarray) -> np.ndarray:
        x, p = self.split(y)
        _, _, g, _ = self.null_vectors(y)
        return np.append(self.F.f(x, p), g * self.gscale)

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        x, p = self.split(y)
        F = self.F
        n = self.n
        A = F.A(x, p)
        v, w, _, _ = self.null_vectors(y, A)
        J = np.zeros((n + 1, n + 2))
        J[:n, :n] = A
        J[:n, n] = F.fp(x, p, F.i)
        J[:n, n + 1] = F.fp(x, p, F.j)
        # g_x[k] = -w^T (d A / d x_k) v = -[(d/dt A(x + t v))^T w]_k.
        J[n, :n] = -(F.dA_dir(x, p, v).T @ w)
        J[n, n] = -float(w @ (F.dA_dp(x, p, F.i) @ v))
        J[n, n + 1] = -float(w @ (F.dA_dp(x, p, F.j) @ v))
        J[n] *= self.gscale
        return J

    def update(self, y: np.ndarray) -> None:
        v, w, _, A = self.null_vectors(y)
        self.b = w / np.linalg.norm(w)
        self.c = v / np.linalg.norm(v)
        self.set_scale(A)

    def set_scale(self, A: np.ndarray) -> None:
        # g carries the error of A (~ eps_J |A|): scale it so that the corrector tolerance
        # is not below that noise floor.
        self.gscale = 1.0 / max(1.0, self.F.jac_error * float(np.linalg.norm(A)) / self.tol)

    def state(self) -> tuple:
        return (self.b.copy(), self.c.copy(), self.gscale)

    def restore(self, state: tuple) -> None:
        self.b, self.c, self.gscale = state[0].copy(), state[1].copy(), state[2]


_ENTRY_PAIRS = tuple(itertools.combinations(((0, 0), (0, 1), (1, 0), (1, 1)), 2))


class _HopfSystem(_System):
    kind = "HB"

    def __init__(
        self, F: _Field, p_base: np.ndarray, tol: float, B: np.ndarray, C: np.ndarray
    ) -> None:
        super().__init__(F, p_base, tol)
        self.B = np.linalg.qr(B)[0]
        self.C = np.linalg.qr(C)[0]
        self.pair = _ENTRY_PAIRS[0]
        self.gscale = 1.0

    def set_scale(self, A: np.ndarray, kappa: float) -> None:
        # G carries the error of A^2 + kappa I restricted to its near-kernel: ~2 omega |dA|
        # from the Jacobian error plus ~eps |A|^2 from forming A^2 and the LU solve. Scale G
        # so that the corrector tolerance is not below that noise floor (stiff fields).
        nA = float(np.linalg.norm(A))
        noise = 2.0 * np.sqrt(abs(kappa)) * self.F.jac_error * nA + 10.0 * _EPS * nA**2
        self.gscale = 1.0 / max(1.0, noise / self.tol)

    def _solve(self, A: np.ndarray, kappa: float):
        n = self.n
        M = np.zeros((n + 2, n + 2))
        M[:n, :n] = A @ A + kappa * np.eye(n)
        M[:n, n:] = self.B
        M[n:, :n] = self.C.T
        rhs = np.zeros((n + 2, 2))
        rhs[n:, :] = np.eye(2)
        sol, solt = _solve_both(M, rhs)
        return sol[:n], solt[:n], sol[n:]

    def residual(self, y: np.ndarray) -> np.ndarray:
        x, p = self.split(y)
        A = self.F.A(x, p)
        _, _, G = self._solve(A, y[-1])
        g = [G[e] * self.gscale for e in self.pair]
        return np.concatenate([self.F.f(x, p), g])

    def _full_jacobian(self, y: np.ndarray) -> np.ndarray:
        """Jacobian with all four entries of ``G`` as the last rows, shape ``(n+4, n+3)``."""
        x, p = self.split(y)
        F = self.F
        n = self.n
        A = F.A(x, p)
        V, W, _ = self._solve(A, y[-1])
        J = np.zeros((n + 4, n + 3))
        J[:n, :n] = A
        J[:n, n] = F.fp(x, p, F.i)
        J[:n, n + 1] = F.fp(x, p, F.j)
        AV = A @ V
        AtW = A.T @ W
        dV = [F.dA_dir(x, p, V[:, c]) for c in range(2)]
        dAV = [F.dA_dir(x, p, AV[:, c]) for c in range(2)]
        dPi = F.dA_dp(x, p, F.i)
        dPj = F.dA_dp(x, p, F.j)
        for row, (r, c) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            w, v = W[:, r], V[:, c]
            # (A^2)_z v = A_z (A v) + A (A_z v)  ->  w^T A_z (A v) + (A^T w)^T A_z v.
            J[n + row, :n] = -(dAV[c].T @ w + dV[c].T @ AtW[:, r])
            for col, dP in ((n, dPi), (n + 1, dPj)):
                J[n + row, col] = -float(w @ (dP @ AV[:, c]) + AtW[:, r] @ (dP @ v))
            J[n + row, n + 2] = -float(w @ v)
        J[n:] *= self.gscale
        return J

    def jacobian(self, y: np.ndarray) -> np.ndarray:
        J = self._full_jacobian(y)
        n = self.n
        rows = list(range(n)) + [n + 2 * r + c for r, c in self.pair]
        return J[rows]

    def update(self, y: np.ndarray) -> None:
        x, p = self.split(y)
        A = self.F.A(x, p)
        V, W, _ = self._solve(A, y[-1])
        self.C = np.linalg.qr(V)[0]
        self.B = np.linalg.qr(W)[0]
        self.set_scale(A, float(y[-1]))
        self.choose_pair(y)

    def choose_pair(self, y: np.ndarray) -> None:
        """The two entries of ``G`` whose equations give the best-conditioned Jacobian."""
        J = self._full_jacobian(y)
        n = self.n
        best, best_s = self.pair, -1.0
        for pair in _ENTRY_PAIRS:
            rows = list(range(n)) + [n + 2 * r + c for r, c in pair]
            s = np.linalg.svd(J[rows], compute_uv=False)[-1]
            if s > best_s:
                best, best_s = pair, s
        self.pair = best

    def state(self) -> tuple:
        return (self.B.copy(), self.C.copy(), self.pair, self.gscale)

    def restore(self, state: tuple) -> None:
        self.B, self.C = state[0].copy(), state[1].copy()
        self.pair, self.gscale = state[2], state[3]


_AnySystem = _FoldSystem | _HopfSystem


# -- input checks ---------------------------------------------------------------------------------
def _check_inputs(prob, point, kind, params, bounds, direction):
    if not isinstance(prob, Problem):
        raise ContinuationError(f"prob must be a Problem, got {type(prob).__name__}")
    if not isinstance(point, SpecialPoint):
        raise ContinuationError(f"start must be a SpecialPoint, got {type(point).__name__}")
    if point.kind != kind:
        raise ContinuationError(f"start point must be of kind {kind!r}, got {point.kind!r}")
    if len(params) != 2:
        raise ContinuationError(f"params must name two parameters, got {params!r}")
    i, j = (prob.param_index(q) for q in params)
    if i == j:
        raise ContinuationError(f"params must be two different parameters, got {params!r}")
    if len(bounds) != 2:
        raise ContinuationError(f"bounds must be two (lo, hi) intervals, got {bounds!r}")
    bnds = []
    for k, b in zip((i, j), bounds, strict=True):
        if len(b) != 2:
            raise ContinuationError(f"bounds of {prob.names[k]!r} must be (lo, hi), got {b!r}")
        lo, hi = float(b[0]), float(b[1])
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ContinuationError(
                f"bounds of {prob.names[k]!r} must be finite with lo < hi, got {b!r}"
            )
        if not lo <= point.p[k] <= hi:
            raise ContinuationError(
                f"start value {prob.names[k]} = {point.p[k]!r} outside its bounds [{lo}, {hi}]"
            )
        bnds.append((lo, hi))
    if direction not in ("both", "forward", "backward"):
        raise ContinuationError(
            f"direction must be 'both', 'forward' or 'backward', got {direction!r}"
        )
    if point.x.shape != (prob.n,) or point.p.shape != (prob.m,):
        raise ContinuationError(
            f"start point has x of shape {point.x.shape} and p of shape {point.p.shape}, "
            f"expected ({prob.n},) and ({prob.m},)"
        )
    return i, j, (bnds[0], bnds[1])


# -- the driver ----------------------------------------------------------------------------------
@dataclass
class _PointInfo:
    """Per-point quantities of the post-processing (test functions and spectra)."""

    eig: np.ndarray
    tests: dict[str, float]
    extra: dict[str, Any]


def _run_both(
    system: _AnySystem,
    y0: np.ndarray,
    settings: Settings,
    bounds,
    direction: str,
    progress: ProgressFn | None,
) -> CurveRun:
    n = system.n
    comps = (n, n + 1)
    names = system.F.prob.names
    pnames = (names[system.F.i], names[system.F.j])

    last = [np.array(y0, dtype=float)]

    def stop(y: np.ndarray):
        # When several bounds are crossed in one step, land on the one crossed first.
        hits = []
        for comp, (lo, hi), name in zip(comps, bounds, pnames, strict=True):
            for value, side, out in ((hi, "upper", y[comp] > hi), (lo, "lower", y[comp] < lo)):
                if out:
                    d = y[comp] - last[0][comp]
                    theta = (value - last[0][comp]) / d if d != 0 else 0.0
                    msg = f"{name} reached its {side} bound {value:g}"
                    hits.append((theta, (Status.REACHED_BOUND, msg, (comp, value))))
        if hits:
            return min(hits, key=lambda h: h[0])[1]
        system.update(y)
        last[0] = np.array(y, dtype=float)
        return None

    initial = system.state()
    J0 = system.jacobian(y0)
    # Orientation of "forward": p_i increases (p_j when the curve is vertical in p_i).
    t0 = sla.null_space(J0)
    t0 = t0[:, 0] if t0.shape[1] >= 1 else np.linalg.svd(J0)[2][-1]
    ref = t0[n] if abs(t0[n]) > 1e-12 else t0[n + 1]
    if ref < 0:
        t0 = -t0
    runs = {}
    for sign, name in ((+1, "forward"), (-1, "backward")):
        if direction not in ("both", name):
            continue
        system.restore(initial)
        last[0] = np.array(y0, dtype=float)
        runs[name] = continue_curve(
            system.residual,
            system.jacobian,
            y0,
            settings,
            tangent0=t0,
            direction=sign,
            stop=stop,
            progress=progress,
        )
    system.restore(initial)
    if direction == "both":
        fwd, bwd = runs["forward"], runs["backward"]
        if len(fwd) == 0 or len(bwd) == 0:
            return fwd if len(fwd) == 0 else bwd
        if not np.allclose(bwd.ys[0], fwd.ys[0], rtol=1e-12, atol=1e-12):
            # Both runs corrected the same start; tiny round-off differences are harmless.
            bwd = CurveRun(
                ys=np.vstack([fwd.ys[:1], bwd.ys[1:]]),
                tangents=bwd.tangents,
                s=bwd.s,
                status=bwd.status,
                message=bwd.message,
                n_residual=bwd.n_residual,
                n_jacobian=bwd.n_jacobian,
                newton_iterations=bwd.newton_iterations,
                rejected_steps=bwd.rejected_steps,
                wall_time=bwd.wall_time,
            )
        return join_runs(bwd, fwd)
    run = runs[direction]
    if direction == "backward" and len(run):
        # Keep arclength order along increasing p_i at the start: reverse the backward run.
        s = run.s[-1] - run.s[::-1]
        run = CurveRun(
            ys=run.ys[::-1],
            tangents=-run.tangents[::-1],
            s=s,
            status=run.status,
            message=run.message,
            n_residual=run.n_residual,
            n_jacobian=run.n_jacobian,
            newton_iterations=run.newton_iterations,
            rejected_steps=run.rejected_steps,
            wall_time=run.wall_time,
            start_index=len(run) - 1,
        )
    return run


def _newton_defining(
    system: _AnySystem,
    psi: Callable[[np.ndarray], float],
    y: np.ndarray,
    settings: Settings,
    counter: list[int],
) -> tuple[np.ndarray, bool]:
    """Newton on ``[G(y); psi(y)] = 0`` with a finite-difference gradient of ``psi``.

    Converged when ``|G|_inf <= max(newton_tol, locate_tol)`` and the last update is below
    ``1e-8 (1 + |y|_inf)`` (test functions computed with finite differences are noisy at the
    ~1e-10 level, so the residual of ``psi`` alone is not a reliable stop).
    """
    y = np.array(y, dtype=float)
    tol = max(settings.newton_tol, settings.locate_tol)
    for _ in range(settings.locate_max_iter):
        counter[0] += 1
        G = system.residual(y)
        s0 = psi(y)
        if not (np.all(np.isfinite(G)) and np.isfinite(s0)):
            return y, False
        J = system.jacobian(y)
        grad = np.empty(y.size)
        for k in range(y.size):
            h = 1e-6 * max(1.0, abs(y[k]))
            yp, ym = y.copy(), y.copy()
            yp[k] += h
            ym[k] -= h
            grad[k] = (psi(yp) - psi(ym)) / (2 * h)
        M = np.vstack([J, grad])
        try:
            dy = np.linalg.solve(M, -np.append(G, s0))
        except np.linalg.LinAlgError:
            return y, False
        y = y + dy
        if not np.all(np.isfinite(y)):
            return y, False
        step = float(np.max(np.abs(dy)))
        if step <= 1e-8 * (1.0 + float(np.max(np.abs(y)))):
            G = system.residual(y)
            return y, bool(np.max(np.abs(G)) <= tol)
    return y, False


def _nearest(ev: np.ndarray, target: complex) -> complex:
    return complex(ev[int(np.argmin(np.abs(ev - target)))])


def _continue(
    system: _AnySystem,
    prob: Problem,
    y0: np.ndarray,
    bounds,
    settings: Settings,
    direction: str,
    progress: ProgressFn | None,
) -> Curve:
    t_start = time.perf_counter()
    F = system.F
    n = prob.n
    run = _run_both(system, y0, settings, bounds, direction, progress)
    counters = {
        "n_residual": run.n_residual,
        "n_jacobian": run.n_jacobian,
        "newton_iterations": run.newton_iterations,
        "rejected_steps": run.rejected_steps,
        "locate_iterations": 0,
    }
    if len(run) == 0:
        counters.update(nfev=F.nfev, njev=F.njev, wall_time=time.perf_counter() - t_start)
        return _empty_curve(system, prob, settings, bounds, run, counters)
    ys = run.ys
    k = ys.shape[0]
    is_hopf = system.kind == "HB"
    # Post-process sequentially from one end, carrying the borders along (consistent
    # orientation of the null vectors, hence meaningful signs of the test functions).
    system.update(ys[0])
    infos: list[_PointInfo] = []
    for idx in range(k):
        if idx and not is_hopf:  # the Hopf curve's test functions do not use the borders
            system.update(ys[idx])
        infos.append(_point_info(system, ys[idx], settings))
    eig = np.array([inf.eig for inf in infos])
    n_unst = np.array([_unstable_count(e, settings) for e in eig])
    x = ys[:, :n]
    p = np.array([system.split(y)[1] for y in ys])
    omega = kappa = l1 = None
    if is_hopf:
        kappa = ys[:, -1].copy()
        omega = np.where(kappa > 0, np.sqrt(np.abs(kappa)), np.nan)
        l1 = np.array([inf.extra.get("l1", np.nan) for inf in infos])
    specials: list[SpecialPoint] = []
    locate_counter = [0]
    if settings.detect_codim2:
        specials = _detect(system, ys, run.s, infos, settings, locate_counter)
    for idx, label in ((0, "EP1"), (k - 1, "EP2")):
        ep_data: dict[str, Any] = {"message": run.message}
        if is_hopf:
            ep_data["l1"] = _accurate_l1(system, ys[idx])
        specials.append(
            SpecialPoint(
                kind="EP",
                index=idx,
                x=x[idx],
                p=p[idx],
                converged=True,
                bracket=(float(run.s[idx]), float(run.s[idx])),
                unstable_change=(int(n_unst[idx]), int(n_unst[idx])),
                eigenvalues=eig[idx],
                data=ep_data,
                label=label,
            )
        )

    def order(s_: SpecialPoint) -> float:
        if s_.kind == "EP":
            return -np.inf if s_.label == "EP1" else np.inf
        return s_.bracket[0]

    specials.sort(key=order)
    counts: dict[str, int] = {}
    labelled = []
    for s_ in specials:
        if s_.kind == "EP":
            labelled.append(s_)
            continue
        counts[s_.kind] = counts.get(s_.kind, 0) + 1
        labelled.append(_relabel(s_, f"{s_.kind}{counts[s_.kind]}"))
    counters["locate_iterations"] = locate_counter[0]
    counters.update(nfev=F.nfev, njev=F.njev, wall_time=time.perf_counter() - t_start)
    return Curve(
        kind=system.kind,
        x=x,
        p=p,
        params=(F.i, F.j),
        arclength=run.s,
        eigenvalues=eig,
        n_unstable=n_unst,
        omega=omega,
        kappa=kappa,
        l1=l1,
        special_points=tuple(labelled),
        status=run.status,
        message=run.message,
        counters=counters,
        problem=prob,
        settings=settings,
        bounds=bounds,
        start_index=run.start_index,
    )


def _relabel(s_: SpecialPoint, label: str) -> SpecialPoint:
    return SpecialPoint(
        kind=s_.kind,
        index=s_.index,
        x=s_.x,
        p=s_.p,
        converged=s_.converged,
        bracket=s_.bracket,
        unstable_change=s_.unstable_change,
        eigenvalues=s_.eigenvalues,
        data=dict(s_.data),
        label=label,
    )


def _empty_curve(system, prob, settings, bounds, run, counters) -> Curve:
    n, m = prob.n, prob.m
    is_hopf = system.kind == "HB"
    empty = np.empty(0)
    return Curve(
        kind=system.kind,
        x=np.empty((0, n)),
        p=np.empty((0, m)),
        params=(system.F.i, system.F.j),
        arclength=empty,
        eigenvalues=np.empty((0, n), dtype=complex),
        n_unstable=np.empty(0, dtype=int),
        omega=empty if is_hopf else None,
        kappa=empty if is_hopf else None,
        l1=empty if is_hopf else None,
        special_points=(),
        status=run.status,
        message=run.message,
        counters=counters,
        problem=prob,
        settings=settings,
        bounds=bounds,
    )


# -- test functions ------------------------------------------------------------------------------
def _hopf_pair_indices(ev: np.ndarray, kappa: float) -> np.ndarray:
    """Indices of the two eigenvalues with ``lambda^2`` closest to ``-kappa``."""
    return np.argsort(np.abs(ev**2 + kappa))[:2]


def _point_info(system: _AnySystem, y: np.ndarray, settings: Settings) -> _PointInfo:
    x, p = system.split(y)
    F = system.F
    A = F.A(x, p)
    ev = _sorted_eigs(A)
    tests: dict[str, float] = {}
    extra: dict[str, Any] = {}
    if isinstance(system, _FoldSystem):
        v, w, _, _ = system.null_vectors(y, A)
        nv, nw = np.linalg.norm(v), np.linalg.norm(w)
        tests["BT"] = float(w @ v) / (nv * nw)
        forms = MultilinearForms(F.prob, x, p, jacobian=A)
        tests["CP"] = float(w @ forms.B(v, v)) / (nw * nv * nv)
        F.nfev += forms.nfev
        F.njev += forms.njev
        rest = np.delete(ev, int(np.argmin(np.abs(ev))))
        tests["ZH"] = _pair_sum_sign(rest)
        extra["rest"] = rest
    else:
        kappa = float(y[-1])
        tests["BT"] = kappa
        pair = _hopf_pair_indices(ev, kappa)
        rest = np.delete(ev, pair)
        extra["rest"] = rest
        if kappa > 0:
            omega = float(np.sqrt(kappa))
            # two difference levels instead of three: only the sign matters between points
            # (_detect confirms a sign change with the accurate value)
            forms = MultilinearForms(F.prob, x, p, jacobian=A, levels=2)
            try:
                l1 = first_lyapunov_coefficient(F.prob, x, p, omega, forms=forms)
            except np.linalg.LinAlgError:
                # singular (A - 2iωI) or A next to a BT/ZH point: no GH test value here
                l1 = np.nan
            F.nfev += forms.nfev
            F.njev += forms.njev
            extra["l1"] = l1
            tests["GH"] = l1
            tests["ZH"] = _prod_sign(rest)
            tests["HH"] = _pair_sum_sign(rest)
    return _PointInfo(eig=ev, tests=tests, extra=extra)


def _is_complex_pair(a: complex, b: complex, settings: Settings) -> bool:
    scale = max(1.0, abs(a), abs(b))
    return min(abs(a.imag), abs(b.imag)) > settings.neutral_saddle_tol * scale


def _crossing_pair(rest: np.ndarray) -> tuple[complex, complex]:
    """The pair of eigenvalues with the smallest ``|lambda_i + lambda_j|``."""
    ii, jj = np.triu_indices(rest.size, 1)
    s = np.abs(rest[ii] + rest[jj])
    k = int(np.argmin(s))
    return complex(rest[ii[k]]), complex(rest[jj[k]])


def _detect(
    system: _AnySystem,
    ys: np.ndarray,
    s: np.ndarray,
    infos: list[_PointInfo],
    settings: Settings,
    counter: list[int],
) -> list[SpecialPoint]:
    kinds = ("CP", "BT", "ZH") if system.kind == "LP" else ("BT", "GH", "ZH", "HH")
    found: list[SpecialPoint] = []
    for idx in range(len(ys) - 1):
        a, b = infos[idx], infos[idx + 1]
        for kind in kinds:
            if kind not in a.tests or kind not in b.tests:
                continue
            ta, tb = a.tests[kind], b.tests[kind]
            if not (np.isfinite(ta) and np.isfinite(tb)) or ta * tb > 0 or (ta == 0 and tb == 0):
                continue
            if ta == 0 and idx > 0:
                continue  # counted in the previous bracket
            if kind == "GH":
                # the sign change of the cheap l1: confirm it with the accurate values at the
                # bracket's ends (which also give the secant start of the refinement)
                ta, tb = _accurate_l1(system, ys[idx]), _accurate_l1(system, ys[idx + 1])
                if not (np.isfinite(ta) and np.isfinite(tb)) or ta * tb > 0:
                    logger.debug("cheap l1 sign change in [%d, %d] not confirmed", idx, idx + 1)
                    continue
                a = replace(a, tests={**a.tests, "GH": ta})
                b = replace(b, tests={**b.tests, "GH": tb})
            point = _locate(system, kind, idx, ys, s, a, b, settings, counter)
            if point is not None:
                found.append(point)
    return found


def _accurate_l1(system: _AnySystem, y: np.ndarray) -> float:
    """Richardson-extrapolated ``l1`` at a point of a Hopf curve (``nan`` where undefined)."""
    if y[-1] <= 0:
        return np.nan
    F = system.F
    x, p = system.split(y)
    forms = MultilinearForms(F.prob, x, p)
    try:
        val = first_lyapunov_coefficient(F.prob, x, p, float(np.sqrt(y[-1])), forms=forms)
    except np.linalg.LinAlgError:
        val = np.nan
    F.nfev += forms.nfev
    F.njev += forms.njev + 1
    return float(val)


def _locate(
    system: _AnySystem,
    kind: str,
    idx: int,
    ys: np.ndarray,
    s: np.ndarray,
    a: _PointInfo,
    b: _PointInfo,
    settings: Settings,
    counter: list[int],
) -> SpecialPoint | None:
    ya, yb = ys[idx], ys[idx + 1]
    F = system.F
    state = system.state()
    system.update(ya)
    psi, theta = _defining_function(system, kind, a, b, settings)
    if psi is None:
        system.restore(state)
        return None
    y_guess = ya + theta * (yb - ya)
    y_loc, converged = _newton_defining(system, psi, y_guess, settings, counter)
    chord = float(np.linalg.norm(yb - ya))
    if not converged or np.linalg.norm(y_loc - y_guess) > 2.0 * chord + 1e-8:
        logger.info(
            "%s in [%d, %d]: refinement did not converge; keeping the secant estimate",
            kind,
            idx,
            idx + 1,
        )
        y_loc, converged = y_guess, False
    x, p = system.split(y_loc)
    A = F.A(x, p)
    ev = _sorted_eigs(A)
    data = _point_data(system, kind, y_loc, ev, settings)
    system.restore(state)
    return SpecialPoint(
        kind=kind,
        index=idx,
        x=x,
        p=p,
        converged=converged,
        bracket=(float(s[idx]), float(s[idx + 1])),
        unstable_change=(_unstable_count(a.eig, settings), _unstable_count(b.eig, settings)),
        eigenvalues=ev,
        data=data,
    )


def _defining_function(system, kind, a, b, settings):
    """Smooth scalar test function for Newton, and the secant position in the bracket.

    Returns ``(None, 0)`` for a sign change that is not a bifurcation (a neutral saddle: two
    real eigenvalues with zero sum).
    """
    F = system.F

    def theta_of(ta: float, tb: float) -> float:
        if ta * tb < 0:
            return ta / (ta - tb)
        return 0.5

    if system.kind == "LP" and kind in ("BT", "CP"):

        def psi(y):
            x, p = system.split(y)
            v, w, _, _ = system.null_vectors(y)
            if kind == "BT":
                return float(w @ v) / (np.linalg.norm(v) * np.linalg.norm(w))
            forms = MultilinearForms(F.prob, x, p)
            val = float(w @ forms.B(v, v)) / (np.linalg.norm(w) * np.linalg.norm(v) ** 2)
            F.nfev += forms.nfev
            F.njev += forms.njev
            return val

        return psi, theta_of(a.tests[kind], b.tests[kind])
    if system.kind == "HB" and kind == "BT":
        return (lambda y: float(y[-1])), theta_of(a.tests["BT"], b.tests["BT"])
    if system.kind == "HB" and kind == "GH":

        def psi(y):
            return _accurate_l1(system, y)

        return psi, theta_of(a.tests["GH"], b.tests["GH"])
    if kind == "ZH" and system.kind == "HB":
        # A real eigenvalue (not of the Hopf pair) crosses zero: follow the one nearest 0.
        ra, rb = a.extra["rest"], b.extra["rest"]
        la, lb = _nearest(ra, 0.0), _nearest(rb, 0.0)
        target = 0.5 * (la + lb)
        return _tracked_real_part(system, target), theta_of(la.real, lb.real)
    # Pair crossings (ZH on fold curves, HH on Hopf curves): a complex pair with zero sum.
    ra, rb = a.extra["rest"], b.extra["rest"]
    pa, pb = _crossing_pair(ra), _crossing_pair(rb)
    if not (_is_complex_pair(*pa, settings) and _is_complex_pair(*pb, settings)):
        logger.debug("%s sign change is a neutral saddle (real pair), not a point", kind)
        return None, 0.0
    la = pa[0] if pa[0].imag > 0 else pa[1]
    lb = pb[0] if pb[0].imag > 0 else pb[1]
    return _tracked_real_part(system, 0.5 * (la + lb)), theta_of(la.real, lb.real)


def _tracked_real_part(system: _AnySystem, target: complex) -> Callable[[np.ndarray], float]:
    def psi(y):
        x, p = system.split(y)
        ev = np.linalg.eigvals(system.F.A(x, p))
        return _nearest(ev, target).real

    return psi


def _point_data(system: _AnySystem, kind: str, y: np.ndarray, ev: np.ndarray, settings) -> dict:
    x, p = system.split(y)
    prob = system.F.prob
    data: dict[str, Any] = {}
    try:
        if kind == "CP":
            data["c"] = cusp_coefficient(prob, x, p)
        elif kind == "BT":
            a, b = bogdanov_takens_coefficients(prob, x, p)
            data["a"], data["b"] = a, b
        elif kind == "GH":
            omega = float(np.sqrt(max(y[-1], 0.0)))
            data["omega"] = omega
            data["l2"] = second_lyapunov_coefficient(prob, x, p, omega) if omega > 0 else np.nan
        elif kind == "ZH":
            if system.kind == "LP":
                rest = np.delete(ev, int(np.argmin(np.abs(ev))))
                pair = _crossing_pair(rest)
                data["omega"] = abs(pair[0].imag)
            else:
                data["omega"] = float(np.sqrt(max(y[-1], 0.0)))
                data["l1"] = _accurate_l1(system, y)
        elif kind == "HH":
            pair = _hopf_pair_indices(ev, float(y[-1]))
            rest = np.delete(ev, pair)
            other = _crossing_pair(rest)
            data["omega1"] = float(np.sqrt(max(y[-1], 0.0)))
            data["omega2"] = abs(other[0].imag)
            data["l1"] = _accurate_l1(system, y)
    except (np.linalg.LinAlgError, ContinuationError) as exc:
        data["error"] = f"normal-form coefficients failed: {exc}"
    return data


# -- public entry points -------------------------------------------------------------------------
def continue_fold(
    prob: Problem,
    lp: SpecialPoint,
    params: Sequence[int | str] = (0, 1),
    bounds: Sequence[Sequence[float]] = ((-np.inf, np.inf), (-np.inf, np.inf)),
    settings: Settings | None = None,
    direction: str = "both",
    progress: ProgressFn | None = None,
) -> Curve:
    """Continue a fold (limit point) of equilibria in two parameters.

    Parameters
    ----------
    prob : Problem
        The field ``f(x, p)``.
    lp : SpecialPoint
        A fold point (``kind="LP"``) with its state ``x`` and full parameters ``p``; it need
        not be exact (it is corrected on the fold system first).
    params : pair of int or str
        The two free parameters ``(p_i, p_j)``, by index or name.
    bounds : pair of (lo, hi)
        Finite intervals of ``p_i`` and ``p_j``; the curve stops on whichever it reaches
        (landing exactly on the bound).
    settings : Settings, optional
        Step control, tolerances, ``detect_codim2``, ``locate_*``, ``neutral_saddle_tol``.
    direction : {"both", "forward", "backward"}
        ``"forward"`` starts with ``p_i`` increasing; ``"both"`` joins the two runs through
        the start, ordered by arclength.
    progress : callable, optional
        ``progress(k, y)`` after each accepted point (``y = (x, p_i, p_j)``).

    Returns
    -------
    Curve
        ``kind="LP"``, with ``CP``, ``BT``, ``ZH`` points (data ``c``; ``a``, ``b``;
        ``omega``) and the end points ``EP``. Failures (no convergence at the minimum step)
        are a status with a message.
    """
    settings = Settings() if settings is None else settings
    i, j, bnds = _check_inputs(prob, lp, "LP", params, bounds, direction)
    F = _Field(prob, i, j)
    x0, p0 = np.array(lp.x, dtype=float), np.array(lp.p, dtype=float)
    A = F.A(x0, p0)
    _, _, vh = np.linalg.svd(A)
    c = vh[-1]
    _, _, vht = np.linalg.svd(A.T)
    b = vht[-1]
    system = _FoldSystem(F, p0, settings.newton_tol, b, c)
    system.set_scale(A)
    y0 = np.concatenate([x0, [p0[i], p0[j]]])
    return _continue(system, prob, y0, bnds, settings, direction, progress)


def continue_hopf(
    prob: Problem,
    hb: SpecialPoint,
    params: Sequence[int | str] = (0, 1),
    bounds: Sequence[Sequence[float]] = ((-np.inf, np.inf), (-np.inf, np.inf)),
    settings: Settings | None = None,
    direction: str = "both",
    progress: ProgressFn | None = None,
) -> Curve:
    """Continue a Hopf point of equilibria in two parameters.

    Parameters
    ----------
    prob : Problem
        The field ``f(x, p)``.
    hb : SpecialPoint
        A Hopf point (``kind="HB"``); ``data["omega"]`` (rad per unit time) is used when
        present (else the eigenvalue pair nearest the imaginary axis), and ``data["q"]``
        (critical eigenvector) when present.
    params, bounds, settings, direction, progress
        As in :func:`continue_fold`; ``y = (x, p_i, p_j, kappa)`` with ``kappa = omega^2``.

    Returns
    -------
    Curve
        ``kind="HB"`` with ``omega``, ``kappa`` and ``l1`` along the curve; ``BT``, ``GH``,
        ``ZH``, ``HH`` points (data ``a``, ``b``; ``l2``, ``omega``; ``omega``; ``omega1``,
        ``omega2``) and the end points. Beyond a BT point the curve continues as a
        neutral-saddle curve (``kappa < 0``, ``omega = l1 = nan``), on which GH, ZH and HH
        are not tested.
    """
    settings = Settings() if settings is None else settings
    i, j, bnds = _check_inputs(prob, hb, "HB", params, bounds, direction)
    F = _Field(prob, i, j)
    x0, p0 = np.array(hb.x, dtype=float), np.array(hb.p, dtype=float)
    A = F.A(x0, p0)
    omega = hb.data.get("omega") if hasattr(hb.data, "get") else None
    if omega is None or not np.isfinite(omega) or omega <= 0:
        ev = np.linalg.eigvals(A)
        cand = ev[ev.imag > 0]
        if cand.size == 0:
            raise ContinuationError("the HB start point has no complex eigenvalue pair")
        omega = float(cand[np.argmin(np.abs(cand.real))].imag)
    omega = float(omega)
    q = hb.data.get("q") if hasattr(hb.data, "get") else None
    if q is None or np.shape(q) != (prob.n,):
        q, pv = hopf_vectors(A, omega)
    else:
        _, pv = hopf_vectors(A, omega)
        q = np.asarray(q, dtype=complex)
    C = np.column_stack([q.real, q.imag])
    B = np.column_stack([pv.real, pv.imag])
    system = _HopfSystem(F, p0, settings.newton_tol, B, C)
    system.set_scale(A, omega**2)
    y0 = np.concatenate([x0, [p0[i], p0[j], omega**2]])
    system.choose_pair(y0)
    return _continue(system, prob, y0, bnds, settings, direction, progress)
