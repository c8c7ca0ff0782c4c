"""Generic pseudo-arclength continuation of the zero set of ``G: R^(N+1) -> R^N``.

This module knows nothing about equilibria, cycles or codimension-2 curves: it follows a
one-dimensional solution curve of an under-determined system given a residual and its
Jacobian, with a tangent predictor, a Newton corrector on the bordered system

    [ G(y)                      ]   [0]
    [ (w*t)·(y - y_pred)        ] = [0]

and an adaptive step. Callers (equilibria, fold/Hopf curves, periodic orbits) build their
``G`` and post-process the returned :class:`CurveRun`.

Conventions
-----------
* The inner product of the arclength equation is ``<a, b>_w = sum(w * a * b)`` with the
  caller's ``weights`` (all ones by default); tangents have unit ``w``-norm.
* Without ``tangent0`` the initial tangent is oriented so that its *last* component (by
  convention the continuation parameter) increases when ``direction=+1``.
* ``Settings.ds`` gives the initial step length; its sign is ignored (``direction`` decides).
* Dense Jacobians are factorised with LAPACK LU, scipy.sparse Jacobians with SuperLU
  (``scipy.sparse.linalg.splu``) on the sparse bordered matrix: a sparse problem never
  becomes dense here.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ._settings import Settings
from ._status import ContinuationError, Status

logger = logging.getLogger(__name__)

ResidualFn = Callable[[np.ndarray], np.ndarray]
JacobianFn = Callable[[np.ndarray], Any]
StopResult = tuple[Status, str] | tuple[Status, str, tuple[int, float]] | None
StopFn = Callable[[np.ndarray], StopResult]
ProgressFn = Callable[[int, np.ndarray], None]

# A step is rejected when the tangent turns by more than ~26 degrees: beyond that the
# predictor is poor and the corrector may jump to a neighbouring branch.
_MIN_TANGENT_COS = 0.9
# A corrected point farther than this multiple of ds from its predictor is rejected
# (the corrector left the neighbourhood of the predicted point: likely branch jumping).
_MAX_CORRECTION = 0.5


_GETRF, _GETRS = sla.get_lapack_funcs(("getrf", "getrs"), (np.zeros(1),))


class SingularMatrixError(ArithmeticError):
    """The bordered matrix could not be factorised (exactly singular or non-finite)."""


def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float)
    arr.setflags(write=False)
    return arr


# -- linear algebra --------------------------------------------------------------------------
class Factorization:
    """LU factorisation of a square dense or sparse matrix with a uniform ``solve``.

    Parameters
    ----------
    M : ndarray or scipy.sparse matrix
        Square matrix. Sparse input is factorised with SuperLU and stays sparse.

    Raises
    ------
    SingularMatrixError
        If the matrix is exactly singular or contains non-finite entries.
    """

    def __init__(self, M: np.ndarray | sp.spmatrix) -> None:
        self.sparse = sp.issparse(M)
        if self.sparse:
            M = sp.csc_matrix(M, dtype=float)
            if not np.all(np.isfinite(M.data)):
                raise SingularMatrixError("matrix has non-finite entries")
            try:
                self._lu = spla.splu(M)
            except RuntimeError as exc:  # SuperLU reports exact singularity this way
                raise SingularMatrixError(str(exc)) from exc
        else:
            M = np.asarray(M, dtype=float)
            if not np.all(np.isfinite(M)):
                raise SingularMatrixError("matrix has non-finite entries")
            # LAPACK getrf directly: the same factorisation as scipy's lu_factor without its
            # per-call wrapper overhead, which dominates for the small systems of most
            # problems (a few states); an exactly zero pivot is reported by ``info > 0``.
            lu, piv, info = _GETRF(M)
            if info < 0:
                raise SingularMatrixError(f"LAPACK getrf failed (info = {info})")
            self._lu = (lu, piv)
            if info > 0 or np.any(np.diag(lu) == 0.0):
                raise SingularMatrixError("matrix is exactly singular")

    def solve(self, b: np.ndarray, trans: bool = False) -> np.ndarray:
        """Solve ``M z = b`` (or ``M^T z = b`` when ``trans``)."""
        if self.sparse:
            z = self._lu.solve(np.asarray(b, dtype=float), trans="T" if trans else "N")
        else:
            b = np.asarray(b)
            if np.iscomplexobj(b):
                z = sla.lu_solve(self._lu, b, trans=1 if trans else 0, check_finite=False)
            else:
                z, info = _GETRS(*self._lu, np.asarray(b, dtype=float), trans=1 if trans else 0)
                if info != 0:
                    raise SingularMatrixError(f"LAPACK getrs failed (info = {info})")
        if not np.all(np.isfinite(z)):
            raise SingularMatrixError("solution is not finite")
        return z

    def log_abs_det_sign(self) -> tuple[float, float]:
        """Sign of the determinant and ``log|det|`` of the factorised matrix."""
        if self.sparse:
            L, U = self._lu.L, self._lu.U
            d = U.diagonal() * L.diagonal()
            sign = np.prod(np.sign(d)) * _perm_sign(self._lu.perm_r) * _perm_sign(self._lu.perm_c)
            return float(sign), float(np.sum(np.log(np.abs(d))))
        lu, piv = self._lu
        d = np.diag(lu)
        swaps = np.count_nonzero(piv != np.arange(piv.size))
        sign = np.prod(np.sign(d)) * (-1.0) ** swaps
        return float(sign), float(np.sum(np.log(np.abs(d))))


def _perm_sign(perm: np.ndarray) -> float:
    """Sign of a permutation given as an index array (cycle decomposition)."""
    perm = np.asarray(perm)
    seen = np.zeros(perm.size, dtype=bool)
    sign = 1.0
    for i in range(perm.size):
        if seen[i]:
            continue
        j = i
        length = 0
        while not seen[j]:
            seen[j] = True
            j = perm[j]
            length += 1
        if length % 2 == 0:
            sign = -sign
    return sign


def bordered(J: np.ndarray | sp.spmatrix, row: np.ndarray) -> np.ndarray | sp.spmatrix:
    """The square matrix ``[J; row]`` (sparse when ``J`` is sparse)."""
    if sp.issparse(J):
        return sp.vstack([sp.csr_matrix(J), sp.csr_matrix(row[None, :])], format="csc")
    return np.vstack([np.asarray(J, dtype=float), row[None, :]])


def null_vector(J: np.ndarray | sp.spmatrix, guess: np.ndarray | None = None) -> np.ndarray:
    """A unit null vector of a full-rank ``(N, N+1)`` matrix, by bordered solves.

    Parameters
    ----------
    J : ndarray or sparse matrix, shape (N, N+1)
    guess : ndarray, optional
        Approximate null vector; the result is oriented to have a positive inner product
        with it. Without it, the bordering first tries the last unit vector, then a fixed
        pseudo-random vector.

    Raises
    ------
    SingularMatrixError
        If ``J`` is rank deficient (no unique null direction).
    """
    N1 = J.shape[1]
    candidates: list[np.ndarray] = []
    if guess is not None:
        candidates.append(np.asarray(guess, dtype=float))
    e_last = np.zeros(N1)
    e_last[-1] = 1.0
    candidates.append(e_last)
    candidates.append(np.random.default_rng(12345).standard_normal(N1))
    rhs = np.zeros(N1)
    rhs[-1] = 1.0
    last_error: Exception | None = None
    for c in candidates:
        try:
            v = Factorization(bordered(J, c)).solve(rhs)
            # A second solve bordered by the (now good) direction is well conditioned and
            # removes the error of an almost orthogonal first border.
            v = v / np.linalg.norm(v)
            v = Factorization(bordered(J, v)).solve(rhs)
        except SingularMatrixError as exc:
            last_error = exc
            continue
        v = v / np.linalg.norm(v)
        if guess is not None and np.dot(v, guess) < 0:
            v = -v
        return v
    raise SingularMatrixError(f"no unique null vector: {last_error}")


# -- results ---------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CurveRun:
    """One continuation run along a curve ``G(y) = 0``, ``y`` in ``R^(N+1)``.

    Attributes
    ----------
    ys : ndarray, shape (k, N+1)
        Accepted points, in the order computed (or joined, see :func:`join_runs`).
    tangents : ndarray, shape (k, N+1)
        Unit (``w``-norm) tangents, oriented along the direction of travel.
    s : ndarray, shape (k,)
        Arclength (``w``-norm of the chords) from the first point, non-decreasing.
    status : Status
        Why the run ended.
    message : str
        Specific human message.
    n_residual, n_jacobian, newton_iterations, rejected_steps : int
        Work counters: residual and Jacobian evaluations, corrector iterations, rejected steps.
    wall_time : float
        Seconds.
    start_index : int
        Index of the starting point in ``ys`` (non-zero after joining two runs).
    loop_index : int
        With ``Status.CLOSED_LOOP``: the index of the earlier point the curve returned to
        (the last point repeats it; ``start_index`` when the curve closed through its start,
        another index when it ran into a loop away from it); -1 otherwise.
    """

    ys: np.ndarray
    tangents: np.ndarray
    s: np.ndarray
    status: Status
    message: str
    n_residual: int = 0
    n_jacobian: int = 0
    newton_iterations: int = 0
    rejected_steps: int = 0
    wall_time: float = 0.0
    start_index: int = 0
    loop_index: int = -1

    def __post_init__(self) -> None:
        for name in ("ys", "tangents", "s"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def __len__(self) -> int:
        return self.ys.shape[0]

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation."""
        return {
            "ys": self.ys.tolist(),
            "tangents": self.tangents.tolist(),
            "s": self.s.tolist(),
            "status": self.status.name,
            "message": self.message,
            "n_residual": self.n_residual,
            "n_jacobian": self.n_jacobian,
            "newton_iterations": self.newton_iterations,
            "rejected_steps": self.rejected_steps,
            "wall_time": self.wall_time,
            "start_index": self.start_index,
            "loop_index": self.loop_index,
        }


def join_runs(backward: CurveRun, forward: CurveRun) -> CurveRun:
    """Join a backward and a forward run from the same start into one ordered curve.

    The result runs from the far end of ``backward`` through the common start point (kept
    once) to the far end of ``forward``; backward tangents are flipped so that all tangents
    point along the joined order; the arclength starts at 0 at the first point.

    The status is the more informative of the two ends: a failure first, then
    ``MAX_STEPS``, otherwise the forward status. The message names both ends.
    """
    if len(backward) == 0 or len(forward) == 0:
        raise ContinuationError("join_runs needs two non-empty runs")
    if not np.allclose(backward.ys[0], forward.ys[0], rtol=1e-12, atol=1e-12):
        raise ContinuationError("join_runs: the two runs do not share their first point")
    ys = np.vstack([backward.ys[::-1], forward.ys[1:]])
    tangents = np.vstack([-backward.tangents[::-1], forward.tangents[1:]])
    s_back = backward.s[-1] - backward.s[::-1]
    s = np.concatenate([s_back, s_back[-1] + forward.s[1:]])
    if not backward.status.success:
        status = backward.status
    elif not forward.status.success:
        status = forward.status
    elif Status.MAX_STEPS in (backward.status, forward.status):
        status = Status.MAX_STEPS
    elif Status.CLOSED_LOOP in (backward.status, forward.status):
        status = Status.CLOSED_LOOP  # one end ran into a loop away from the start
    else:
        status = forward.status
    nb = len(backward)
    loop_index = -1
    if forward.status is Status.CLOSED_LOOP and forward.loop_index >= 0:
        loop_index = nb - 1 + forward.loop_index
    elif backward.status is Status.CLOSED_LOOP and backward.loop_index >= 0:
        loop_index = nb - 1 - backward.loop_index
    message = f"backward end: {backward.message}; forward end: {forward.message}"
    return CurveRun(
        ys=ys,
        tangents=tangents,
        s=s,
        status=status,
        message=message,
        n_residual=backward.n_residual + forward.n_residual,
        n_jacobian=backward.n_jacobian + forward.n_jacobian,
        newton_iterations=backward.newton_iterations + forward.newton_iterations,
        rejected_steps=backward.rejected_steps + forward.rejected_steps,
        wall_time=backward.wall_time + forward.wall_time,
        start_index=len(backward) - 1,
        loop_index=loop_index,
    )


# -- the corrector -----------------------------------------------------------------------------
@dataclass
class _Counters:
    n_residual: int = 0
    n_jacobian: int = 0
    newton_iterations: int = 0


@dataclass
class NewtonResult:
    """Outcome of :func:`bordered_newton`."""

    y: np.ndarray
    converged: bool
    iterations: int
    residual_norm: float
    factorization: Factorization | None
    """Factorisation of the last bordered matrix (at the last-but-one iterate)."""
    last_step: float
    """Infinity norm of the last Newton update."""
    message: str = ""


def bordered_newton(
    residual: ResidualFn,
    jacobian: JacobianFn,
    y: np.ndarray,
    row: np.ndarray,
    row_value: Callable[[np.ndarray], float],
    tol: float,
    max_iter: int,
    counters: _Counters | None = None,
) -> NewtonResult:
    """Newton's method on ``[G(y); row_value(y)] = 0`` with the constant bordering ``row``.

    ``row_value`` must be affine in ``y`` with gradient ``row`` (a hyperplane condition).
    Converged when ``max(|G|_inf, |row_value|) <= tol`` after at least one update.
    """
    counters = counters if counters is not None else _Counters()
    y = np.array(y, dtype=float)
    G = np.asarray(residual(y), dtype=float)
    counters.n_residual += 1
    fac: Factorization | None = None
    last_step = np.inf
    if not np.all(np.isfinite(G)):
        return NewtonResult(y, False, 0, np.inf, None, last_step, "residual not finite")
    for it in range(1, max_iter + 1):
        J = jacobian(y)
        counters.n_jacobian += 1
        counters.newton_iterations += 1
        try:
            fac = Factorization(bordered(J, row))
            dy = fac.solve(-np.append(G, row_value(y)))
        except SingularMatrixError as exc:
            return NewtonResult(y, False, it, np.inf, None, last_step, f"singular: {exc}")
        y = y + dy
        last_step = float(np.max(np.abs(dy)))
        G = np.asarray(residual(y), dtype=float)
        counters.n_residual += 1
        if not np.all(np.isfinite(G)):
            return NewtonResult(y, False, it, np.inf, fac, last_step, "residual not finite")
        rnorm = max(float(np.max(np.abs(G))) if G.size else 0.0, abs(row_value(y)))
        if rnorm <= tol:
            return NewtonResult(y, True, it, rnorm, fac, last_step)
    return NewtonResult(y, False, max_iter, rnorm, fac, last_step, "iteration cap")


# -- the continuation loop ---------------------------------------------------------------------
def _wnorm(v: np.ndarray, w: np.ndarray) -> float:
    return float(np.sqrt(np.sum(w * v * v)))


def _tangent_at(
    res: NewtonResult,
    jacobian: JacobianFn,
    w: np.ndarray,
    t_prev: np.ndarray,
    counters: _Counters,
) -> np.ndarray:
    """Unit tangent at a corrected point, oriented like ``t_prev``.

    Reuses the corrector's last factorisation when the last update was tiny (the tangent
    error is then of the order of that update); otherwise one more Jacobian is evaluated.
    """
    N1 = res.y.size
    rhs = np.zeros(N1)
    rhs[-1] = 1.0
    row = w * t_prev
    fac = res.factorization
    if fac is None or res.last_step > 1e-8 * (1.0 + float(np.max(np.abs(res.y)))):
        J = jacobian(res.y)
        counters.n_jacobian += 1
        fac = Factorization(bordered(J, row))
    t = fac.solve(rhs)
    t = t / _wnorm(t, w)
    if np.sum(w * t * t_prev) < 0:
        t = -t
    return t


def continue_curve(
    residual: ResidualFn,
    jacobian: JacobianFn,
    y0: np.ndarray,
    settings: Settings,
    *,
    tangent0: np.ndarray | None = None,
    direction: int = +1,
    weights: np.ndarray | None = None,
    stop: StopFn | None = None,
    max_steps: int | None = None,
    progress: ProgressFn | None = None,
) -> CurveRun:
    """Follow the curve ``G(y) = 0`` from ``y0`` by pseudo-arclength continuation.

    Parameters
    ----------
    residual : callable
        ``residual(y) -> (N,)`` with ``y`` of shape ``(N+1,)``.
    jacobian : callable
        ``jacobian(y) -> (N, N+1)`` dense array or scipy.sparse matrix.
    y0 : ndarray, shape (N+1,)
        Starting point, close to the curve; it is corrected first (Newton on ``G = 0``
        with the step orthogonal to the initial tangent).
    settings : Settings
        Uses ``ds, ds_min, ds_max, max_steps, newton_tol, newton_max_iter, step_increase,
        step_decrease``.
    tangent0 : ndarray, optional
        Initial tangent guess (orientation reference). Without it the null vector of the
        Jacobian at ``y0`` is used, oriented so its last component is positive (or, if that
        is zero, its largest component).
    direction : {+1, -1}
        Multiplies the initial orientation.
    weights : ndarray, shape (N+1,), optional
        Positive weights of the arclength inner product.
    stop : callable, optional
        ``stop(y)`` is called on every accepted point after the start; it returns ``None``
        to continue, ``(status, message)`` to end the run at that point, or
        ``(status, message, (component, value))`` to end the run on the point of the curve
        with ``y[component] == value`` (found by secant interpolation between the last two
        points and Newton with that component fixed) which replaces the last point.
    max_steps : int, optional
        Overrides ``settings.max_steps``.
    progress : callable, optional
        ``progress(k, y)`` after each accepted point ``k``.

    Returns
    -------
    CurveRun
        The accepted points with tangents, arclength, status and counters. A start that
        cannot be corrected gives an empty run with ``Status.NEWTON_FAILED``.
    """
    t_start = time.perf_counter()
    y0 = np.array(y0, dtype=float)
    if y0.ndim != 1 or y0.size < 2:
        raise ContinuationError(f"y0 must be a 1-D array of size >= 2, got shape {y0.shape}")
    if direction not in (1, -1):
        raise ContinuationError(f"direction must be +1 or -1, got {direction!r}")
    N1 = y0.size
    w = np.ones(N1) if weights is None else np.array(weights, dtype=float)
    if w.shape != (N1,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ContinuationError(f"weights must be {N1} positive finite numbers, got {w}")
    steps_cap = settings.max_steps if max_steps is None else int(max_steps)
    if steps_cap < 1:
        raise ContinuationError(f"max_steps must be >= 1, got {max_steps!r}")
    counters = _Counters()
    rejected = 0
    tol, max_iter = settings.newton_tol, settings.newton_max_iter

    def finish(ys, ts, ss, status: Status, message: str, loop_index: int = -1) -> CurveRun:
        shape = (0, N1)
        return CurveRun(
            ys=np.array(ys) if ys else np.empty(shape),
            tangents=np.array(ts) if ts else np.empty(shape),
            s=np.array(ss, dtype=float),
            status=status,
            message=message,
            n_residual=counters.n_residual,
            n_jacobian=counters.n_jacobian,
            newton_iterations=counters.newton_iterations,
            rejected_steps=rejected,
            wall_time=time.perf_counter() - t_start,
            loop_index=loop_index,
        )

    # Initial tangent and correction of the start point.
    try:
        J0 = jacobian(y0)
        counters.n_jacobian += 1
        guess = None if tangent0 is None else np.asarray(tangent0, dtype=float)
        t = null_vector(J0, guess)
    except SingularMatrixError as exc:
        return finish([], [], [], Status.NEWTON_FAILED, f"no tangent at the start point: {exc}")
    if tangent0 is None:
        ref = t[-1] if t[-1] != 0.0 else t[np.argmax(np.abs(t))]
        if ref < 0:
            t = -t
    t = direction * t / _wnorm(t, w)
    y_ref = y0.copy()
    G0 = np.asarray(residual(y0), dtype=float)
    counters.n_residual += 1
    g0 = float(np.max(np.abs(G0))) if G0.size else 0.0
    if np.isfinite(g0) and g0 <= tol:
        # Already on the curve (e.g. corrected by the caller): keep the point bit for bit.
        start = NewtonResult(y0, True, 0, g0, None, 0.0)
    else:
        start = bordered_newton(
            residual, jacobian, y0, w * t, lambda y: float(np.sum(w * t * (y - y_ref))), tol,
            max_iter, counters,
        )  # fmt: skip
    if not start.converged:
        return finish(
            [], [], [], Status.NEWTON_FAILED,
            f"the start point did not converge ({start.message}, |G| = {start.residual_norm:.3e})",
        )  # fmt: skip
    try:
        t = _tangent_at(start, jacobian, w, t, counters)
    except SingularMatrixError as exc:
        return finish([], [], [], Status.NEWTON_FAILED, f"no tangent at the start point: {exc}")
    y = start.y
    ys, ts, ss = [y.copy()], [t.copy()], [0.0]
    history = _History(y, t)
    loop_index = -1
    y_first, t_first = y.copy(), t.copy()
    left_start = False
    ds = abs(settings.ds)
    status, message = Status.MAX_STEPS, f"stopped after the maximum of {steps_cap} steps"
    while len(ys) <= steps_cap:
        y_pred = y + ds * t
        row = w * t
        res = bordered_newton(
            residual, jacobian, y_pred, row, lambda z, yp=y_pred, r=row: float(r @ (z - yp)),
            tol, max_iter, counters,
        )  # fmt: skip
        accept = res.converged
        reason = res.message
        t_new = None
        if accept:
            if _wnorm(res.y - y_pred, w) > _MAX_CORRECTION * ds:
                accept, reason = False, "corrector moved too far from the predictor"
            else:
                try:
                    t_new = _tangent_at(res, jacobian, w, t, counters)
                except SingularMatrixError as exc:
                    accept, reason = False, f"no tangent: {exc}"
                if t_new is not None and np.sum(w * t_new * t) < _MIN_TANGENT_COS:
                    if ds > settings.ds_min * 1.0001:
                        accept, reason = False, "tangent turned too much"
        if not accept:
            rejected += 1
            ds *= settings.step_decrease
            logger.debug("step rejected (%s); ds -> %.3e", reason, ds)
            if ds < settings.ds_min:
                status = Status.NEWTON_FAILED
                message = (
                    f"the corrector failed ({reason}) with the step below ds_min = "
                    f"{settings.ds_min:g} after {len(ys) - 1} steps"
                )
                break
            continue
        assert t_new is not None
        y_new = res.y
        # Closed loop: the step passed by the start point with a parallel tangent.
        d = y_new - y
        dd = float(np.sum(w * d * d))
        if left_start and dd > 0:
            tau = float(np.sum(w * (y_first - y) * d)) / dd
            dist = _wnorm(y_first - (y + tau * d), w)
            if 0.0 <= tau <= 1.0 and dist <= 0.25 * np.sqrt(dd) and t_new @ (w * t_first) > 0.9:
                ss.append(ss[-1] + _wnorm(y_first - y, w))
                ys.append(y_first.copy())
                ts.append(t_first.copy())
                status, message = Status.CLOSED_LOOP, f"the curve closed after {len(ys) - 1} steps"
                loop_index = 0
                break
        # Loop away from the start: the step passed by an earlier point with a parallel
        # tangent (the curve ran into a closed loop it will now retrace).
        k = history.returned_to(y, d, dd, t_new, w) if dd > 0 else -1
        if k > 0:
            ss.append(ss[-1] + _wnorm(ys[k] - y, w))
            ys.append(ys[k].copy())
            ts.append(ts[k].copy())
            status, loop_index = Status.CLOSED_LOOP, k
            message = (
                f"the curve ran into a closed loop: after {len(ys) - 2} steps it returned to "
                f"its point {k} (arclength {ss[k]:.6g}), which it would retrace"
            )
            break
        if not left_start and _wnorm(y_new - y_first, w) > 2.0 * ds:
            left_start = True
        ended = stop(y_new) if stop is not None else None
        if ended is not None:
            status, message = ended[0], ended[1]
            if len(ended) == 3:
                comp, value = ended[2]
                landed = _land(residual, jacobian, y, y_new, t, comp, value, w, settings, counters)
                if landed is None:
                    message += " (landing on the bound failed; last point inside kept)"
                elif _wnorm(landed[0] - y, w) > 1e-12 * (1.0 + _wnorm(y, w)):
                    ss.append(ss[-1] + _wnorm(landed[0] - y, w))
                    ys.append(landed[0])
                    ts.append(landed[1])
            else:
                ss.append(ss[-1] + _wnorm(y_new - y, w))
                ys.append(y_new.copy())
                ts.append(t_new.copy())
            break
        ss.append(ss[-1] + np.sqrt(dd))
        ys.append(y_new.copy())
        ts.append(t_new.copy())
        history.append(y_new, t_new)
        if progress is not None:
            progress(len(ys) - 1, y_new)
        y, t = y_new, t_new
        if res.iterations <= max(2, max_iter // 3):
            ds = min(ds * settings.step_increase, settings.ds_max)
    return finish(ys, ts, ss, status, message, loop_index)


class _History:
    """The accepted points and tangents of a run in growing arrays, for the return test.

    The points are also grouped in consecutive blocks of ``_BLOCK`` with their bounding box
    (componentwise min and max), so that the return test only looks at the blocks that can
    hold a point near the current step: O(k / _BLOCK) work per step instead of O(k).
    """

    _BLOCK = 32

    def __init__(self, y: np.ndarray, t: np.ndarray) -> None:
        self.Y = np.empty((64, y.size))
        self.T = np.empty((64, y.size))
        self.lo = np.empty((2, y.size))  # bounding box of block b: lo[b] <= Y[rows] <= hi[b]
        self.hi = np.empty((2, y.size))
        self.k = 0
        self.append(y, t)

    def append(self, y: np.ndarray, t: np.ndarray) -> None:
        if self.k == self.Y.shape[0]:
            self.Y = np.vstack([self.Y, np.empty_like(self.Y)])
            self.T = np.vstack([self.T, np.empty_like(self.T)])
        self.Y[self.k] = y
        self.T[self.k] = t
        b, first = divmod(self.k, self._BLOCK)
        if b == self.lo.shape[0]:
            self.lo = np.vstack([self.lo, np.empty_like(self.lo)])
            self.hi = np.vstack([self.hi, np.empty_like(self.hi)])
        if first == 0:
            self.lo[b] = y
            self.hi[b] = y
        else:
            np.minimum(self.lo[b], y, out=self.lo[b])
            np.maximum(self.hi[b], y, out=self.hi[b])
        self.k += 1

    def _candidates(self, y: np.ndarray, w: np.ndarray, radius: float) -> np.ndarray:
        """Indices in ``[1, k - 2]`` of the points of every block whose bounding box comes
        within ``radius`` (weighted norm) of ``y``: a superset of the points that do."""
        nb = (self.k + self._BLOCK - 1) // self._BLOCK
        gap = np.maximum(self.lo[:nb] - y, 0.0) + np.maximum(y - self.hi[:nb], 0.0)
        lower = np.sum(w * gap * gap, axis=1)  # squared distance from y to each box
        blocks = np.flatnonzero(~(lower > radius * radius))  # NaN keeps a block (no pruning)
        if blocks.size == 0:
            return blocks
        idx = (blocks[:, None] * self._BLOCK + np.arange(self._BLOCK)[None, :]).ravel()
        return idx[(idx >= 1) & (idx <= self.k - 2)]

    def returned_to(
        self, y: np.ndarray, d: np.ndarray, dd: float, t_new: np.ndarray, w: np.ndarray
    ) -> int:
        """Index of an earlier point (not the start) the step ``y -> y + d`` passes by, or -1.

        Passing by means: the point lies within a quarter of the step length of the step's
        chord, between its ends, the new tangent is parallel to the point's (cos > 0.9: not
        the other side of a hairpin) and the curve went farther than two step lengths from
        the point after it (not the neighbours of the step itself).

        Such a point is within ``sqrt(17/16)`` step lengths of ``y`` (Pythagoras in the
        weighted norm: ``|rel|^2 = tau^2 dd + dist^2 <= dd + dd/16``), so only the blocks whose
        bounding box lies within ``1.25`` step lengths are scanned (the margin is far above
        rounding): the same decision as a scan of all earlier points.
        """
        if self.k < 4:
            return -1
        step = np.sqrt(dd)
        rows = self._candidates(y, w, 1.25 * step)
        if rows.size == 0:
            return -1
        Y, T = self.Y[rows], self.T[rows]
        rel = Y - y
        tau = (rel * w) @ d / dd
        foot = rel - tau[:, None] * d[None, :]
        dist = np.sqrt(np.sum(w * foot * foot, axis=1))
        near = (tau >= 0.0) & (tau <= 1.0) & (dist <= 0.25 * step) & ((T * w) @ t_new > 0.9)
        hits = np.flatnonzero(near)
        # nearest first; equal distances by index (a definite order, independent of the rows)
        for i in hits[np.lexsort((rows[hits], dist[hits]))]:
            j = int(rows[i])
            later = self.Y[j + 1 : self.k]
            gone = np.sqrt(np.max(np.sum(w * (later - self.Y[j]) ** 2, axis=1)))
            if gone > 2.0 * step:
                return j
        return -1


def _land(
    residual: ResidualFn,
    jacobian: JacobianFn,
    y_in: np.ndarray,
    y_out: np.ndarray,
    t_prev: np.ndarray,
    comp: int,
    value: float,
    w: np.ndarray,
    settings: Settings,
    counters: _Counters,
) -> tuple[np.ndarray, np.ndarray] | None:
    """The curve point with ``y[comp] == value`` between ``y_in`` and ``y_out``, and its tangent."""
    a, b = y_in[comp], y_out[comp]
    theta = 0.5 if a == b else min(max((value - a) / (b - a), 0.0), 1.0)
    guess = y_in + theta * (y_out - y_in)
    row = np.zeros(y_in.size)
    row[comp] = 1.0
    res = bordered_newton(
        residual, jacobian, guess, row, lambda z: float(z[comp] - value),
        settings.newton_tol, settings.newton_max_iter, counters,
    )  # fmt: skip
    if not res.converged:
        return None
    # The fixed component is exact up to rounding after Newton; make it bit-exact so that
    # "the run ended on the bound" is an equality (the residual changes by O(eps)).
    res.y[comp] = value
    try:
        J = jacobian(res.y)
        counters.n_jacobian += 1
        t = null_vector(J, t_prev)
    except SingularMatrixError:
        return None
    t = t / _wnorm(t, w)
    return res.y, t
