"""Branches of periodic orbits born at a Hopf point: collocation, Floquet multipliers, LPC/PD/NS.

The orbit, its period ``T`` and the free parameter ``lam`` are continued together by
pseudo-arclength on the collocation system of :mod:`._colloc` (sparse Jacobian, SuperLU). The
loop is written here rather than on the generic core because the mesh is adapted between
steps (the previous orbit, the tangent and the inner product all move to the new mesh), and
because the Floquet multipliers and the tangent reuse the last Newton factorisation.

Conventions
-----------
* Time is rescaled to ``tau = t / T`` in ``[0, 1]``; ``orbit(i)`` returns physical time.
* The arclength inner product is the L2 product of orbits over ``tau`` plus the plain
  products of ``T`` and ``lam``.
* The first orbit is found from the Hopf point by a step of length ``Settings.ds`` along the
  tangent of the cycle family there, ``(Re(q exp(2πi tau)), 0, 0)``, with ``T`` and ``lam``
  free: the corrector finds the parameter offset, which is ``O(ds^2)`` (amplitude
  ``∝ sqrt|lam - lam_H|``), on whichever side the cycles exist, so neither ``l1`` nor a guess
  of the side is needed.
* Floquet multipliers: all ``n`` of them, including the trivial one (nearest to 1), sorted by
  decreasing modulus (see :mod:`._colloc_floquet`). ``n_unstable_multipliers`` counts the
  nontrivial ones outside the unit circle, -1 when unknown (not computed, or untrusted: the
  trivial one off 1 by more than 1e-3 while another multiplier lies within ten times that
  error of the unit circle, or by more than 5e-2, see :func:`multipliers_trusted`); ``stable`` is
  ``n_unstable_multipliers == 0``.
* Special points (``SpecialPoint`` with ``bracket`` in arclength, ``converged``,
  ``unstable_change``): LPC where the parameter component of the tangent changes sign, the
  parameter really turns and a real multiplier crosses +1; PD where a real multiplier crosses
  -1; NS where a complex pair crosses the unit circle; each located by regula falsi (Illinois)
  on its test function along the arclength, every probe a corrected orbit.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from ._colloc import Collocation, lagrange_values
from ._colloc_floquet import count_unstable, floquet_multipliers, trivial_index
from ._problem import Problem
from ._results import SpecialPoint
from ._settings import Settings
from ._status import ContinuationError, Status

logger = logging.getLogger(__name__)

ProgressFn = Callable[[int, float], None]

# Mesh adaptation every this many accepted steps (AUTO's IAD default).
_ADAPT_EVERY = 3
# A step is rejected when the tangent turns more than ~26 degrees (poor predictor, risk of
# jumping to another branch), unless the step is already minimal.
_MIN_TANGENT_COS = 0.9
# Step control (see _next_step): the step is sized so that a correction needs about this
# fraction of Settings.newton_max_iter Jacobian assemblies (at least _MIN_NOMINAL_ASSEMBLIES),
# and so that the tangent turns by about half the angle at which a step is rejected.
_NOMINAL_ASSEMBLY_FRACTION = 0.5
_MIN_NOMINAL_ASSEMBLIES = 2.0
_NOMINAL_ANGLE = 0.5 * math.acos(_MIN_TANGENT_COS)
# Chord corrector: a fresh Jacobian when an update is larger than this fraction of the
# previous one, and a cap on the updates of one correction (cheap: a residual and a solve).
_CHORD_CONTRACTION = 0.3
_CHORD_MAX_ITER = 40
# Unbounded-period detection (only without an explicit period_bound): see _unbounded_period.
_UNBOUNDED_MIN_STEPS = 5
_UNBOUNDED_FRACTION = 1e-6
# Closing in on the Hopf point that ends a family (see _approach_hopf_end): the fraction of the
# estimated distance from the smallest orbit to it covered by the last step.
_HOPF_END_FRACTION = 0.9
# Trust of the multipliers (see _counts). The trivial multiplier's distance from 1 is the
# accuracy estimate of the whole computed set (same monodromy, same rounding): up to
# _TRIVIAL_TRUST the counts are trusted as they are; up to _TRIVIAL_TRUST_MAX only when no
# nontrivial multiplier lies within _TRUST_MARGIN times that error of the unit circle; beyond
# it never. Untrusted counts are reported as unknown (-1) and take no part in PD/NS detection.
_TRIVIAL_TRUST = 1e-3
_TRIVIAL_TRUST_MAX = 5e-2
_TRUST_MARGIN = 10.0


def _frozen(a: Any, dtype: Any = None) -> np.ndarray:
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class CycleBranch:
    """A branch of periodic orbits (immutable; arrays are read-only).

    Attributes
    ----------
    p : ndarray, (k, m)
        Full parameter vector of each orbit.
    param : int
        Index of the continuation parameter; ``param_name`` its name.
    period : ndarray, (k,)
        Period ``T`` (time units of the vector field).
    multipliers : ndarray, (k, n), complex
        Floquet multipliers, trivial one included, by decreasing modulus (NaN when
        ``Settings.compute_eigenvalues`` is false).
    stable : ndarray, (k,), bool
        All nontrivial multipliers inside the unit circle (False when unknown).
    n_unstable_multipliers : ndarray, (k,), int
        Number of nontrivial multipliers outside the unit circle; -1 when unknown: not
        computed, or not trustworthy (:func:`multipliers_trusted`: the trivial multiplier off
        1 by more than 1e-3 with another multiplier within ten times that of the unit
        circle, or by more than 5e-2; see :attr:`trivial_multiplier_error`; happens on
        near-homoclinic orbits).
    amplitude : ndarray, (k,)
        L2 amplitude ``sqrt(∫_0^1 |x - x̄|^2 dtau)`` of the orbit about its mean ``x̄``.
    peak_to_peak : ndarray, (k, n)
        ``max - min`` of each state over the orbit.
    mesh : ndarray, (k, ntst + 1)
        Collocation mesh in rescaled time of each orbit.
    nodes : ndarray, (k, ntst * ncol + 1, n)
        Node values of the collocation polynomials of each orbit.
    ncol : int
        Collocation points per mesh interval.
    arclength : ndarray, (k,)
        Cumulative pseudo-arclength (L2 orbit norm, period and parameter).
    special_points : tuple of SpecialPoint
        ``"LPC"``, ``"PD"``, ``"NS"`` points; ``data`` holds ``period``, ``mesh``, ``nodes`` and
        the critical ``multiplier`` (PD, NS).
    hopf : SpecialPoint
        The Hopf point the branch started from.
    status, message : Status, str
        Why the run ended.
    counters : mapping
        ``nfev`` and ``njev`` (point evaluations of ``f`` and of ``∂f/∂x``), ``newton_iterations``,
        ``lu_factorizations``, ``rejected_steps``, ``mesh_adaptations``, ``mesh_reverts``
        (adaptations undone because the corrector failed from the orbit moved to the new
        mesh), ``floquet_sweeps``, ``lu_fallbacks`` (factorisations that left the condensed
        elimination for SuperLU on a singular interval block, see
        :meth:`~continuation._colloc.Collocation.factor`), ``wall_time`` (s).
    """

    p: np.ndarray
    param: int
    param_name: str
    period: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    n_unstable_multipliers: np.ndarray
    amplitude: np.ndarray
    peak_to_peak: np.ndarray
    mesh: np.ndarray
    nodes: np.ndarray
    ncol: int
    arclength: np.ndarray
    special_points: tuple[SpecialPoint, ...]
    hopf: SpecialPoint
    status: Status
    message: str
    counters: Mapping[str, float] = field(default_factory=dict)
    problem: Problem | None = field(default=None, repr=False)
    settings: Settings | None = field(default=None, repr=False)
    bounds: tuple[float, float] = (-math.inf, math.inf)
    period_bound: float | None = None

    def __post_init__(self) -> None:
        for name in ("p", "period", "amplitude", "peak_to_peak", "mesh", "nodes", "arclength"):
            object.__setattr__(self, name, _frozen(getattr(self, name), float))
        object.__setattr__(self, "multipliers", _frozen(self.multipliers, complex))
        object.__setattr__(self, "stable", _frozen(self.stable, bool))
        object.__setattr__(
            self, "n_unstable_multipliers", _frozen(self.n_unstable_multipliers, int)
        )
        object.__setattr__(self, "special_points", tuple(self.special_points))
        object.__setattr__(self, "counters", MappingProxyType(dict(self.counters)))

    def __len__(self) -> int:
        return self.period.size

    @property
    def success(self) -> bool:
        """Whether the run ended normally (see :attr:`Status.success`)."""
        return self.status.success

    @property
    def trivial_multiplier_error(self) -> np.ndarray:
        """``|mu - 1|`` of the multiplier taken as trivial, per orbit: an accuracy indicator.

        It grows when the mesh does not resolve the linearised flow (raise ``ntst``), and on
        near-homoclinic orbits, where the trivial multiplier is intrinsically ill-conditioned
        (flow direction and unstable Floquet direction almost parallel as the orbit leaves
        the saddle; on Lorenz: 1e-5 at period 5, 1e-3 at period 8, independent of ``ntst``).
        The other multipliers are then only qualitatively right (counts, not values).
        """
        return np.min(np.abs(self.multipliers - 1.0), axis=1)

    @property
    def nfev(self) -> int:
        """Point evaluations of ``f`` (finite-difference ones included)."""
        return int(self.counters.get("nfev", 0))

    @property
    def njev(self) -> int:
        """Point evaluations of ``∂f/∂x``."""
        return int(self.counters.get("njev", 0))

    @property
    def newton_iterations(self) -> int:
        return int(self.counters.get("newton_iterations", 0))

    @property
    def rejected_steps(self) -> int:
        return int(self.counters.get("rejected_steps", 0))

    @property
    def wall_time(self) -> float:
        return float(self.counters.get("wall_time", 0.0))

    @property
    def param_values(self) -> np.ndarray:
        """The continuation parameter along the branch, ``(k,)``."""
        return self.p[:, self.param]

    def _check_index(self, i: int) -> int:
        k = len(self)
        if not -k <= i < k:
            raise IndexError(f"orbit index {i} outside the branch of {k} orbits")
        return i % k

    def _evaluate(self, i: int, tau: np.ndarray, derivative: int = 0) -> np.ndarray:
        i = self._check_index(i)
        return _eval_poly(self.mesh[i], self.nodes[i], self.ncol, tau, derivative)

    def orbit(self, i: int, n_points: int = 401) -> tuple[np.ndarray, np.ndarray]:
        """States around orbit ``i`` on a uniform time mesh, from its collocation polynomials.

        Parameters
        ----------
        i : int
            Orbit index (negative counts from the end).
        n_points : int
            Number of time points, both ends included (``X[0] == X[-1]`` up to the solve).

        Returns
        -------
        t : ndarray, (n_points,)
            Physical time in ``[0, T]``.
        X : ndarray, (n_points, n)
            States.
        """
        if int(n_points) != n_points or n_points < 2:
            raise ContinuationError(f"n_points must be an integer >= 2, got {n_points!r}")
        i = self._check_index(i)
        tau = np.linspace(0.0, 1.0, int(n_points))
        return tau * self.period[i], self._evaluate(i, tau)

    def min_max(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Minimum and maximum of each state over orbit ``i``, ``((n,), (n,))``.

        The extremes of the collocation polynomials: located on 8 samples per node interval,
        then refined by Newton's method on the derivative of the polynomial.
        """
        i = self._check_index(i)
        return _extremes(self.mesh[i], self.nodes[i], self.ncol)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation (complex values as ``[re, im]`` pairs)."""
        return {
            "param": self.param,
            "param_name": self.param_name,
            "p": self.p.tolist(),
            "period": self.period.tolist(),
            "multipliers": [
                [[float(z.real), float(z.imag)] for z in row] for row in self.multipliers
            ],
            "stable": self.stable.tolist(),
            "n_unstable_multipliers": self.n_unstable_multipliers.tolist(),
            "amplitude": self.amplitude.tolist(),
            "peak_to_peak": self.peak_to_peak.tolist(),
            "mesh": self.mesh.tolist(),
            "nodes": self.nodes.tolist(),
            "ncol": self.ncol,
            "arclength": self.arclength.tolist(),
            "bounds": list(self.bounds),
            "period_bound": self.period_bound,
            "special_points": [sp_.to_dict() for sp_ in self.special_points],
            "hopf": self.hopf.to_dict(),
            "status": self.status.name.lower(),
            "message": self.message,
            "counters": dict(self.counters),
        }


def _eval_poly(
    mesh: np.ndarray, nodes: np.ndarray, ncol: int, tau: np.ndarray, derivative: int = 0
) -> np.ndarray:
    """Piecewise collocation polynomial (or a ``tau``-derivative) at ``tau`` in ``[0, 1]``."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    ntst = mesh.size - 1
    h = np.diff(mesh)
    j = np.clip(np.searchsorted(mesh, tau, side="right") - 1, 0, ntst - 1)
    z = (tau - mesh[j]) / h[j]
    B = lagrange_values(ncol, z, derivative) / h[j][:, None] ** derivative
    idx = j[:, None] * ncol + np.arange(ncol + 1)[None, :]
    return np.einsum("pl,pln->pn", B, nodes[idx])


def _diagonal_poly(
    mesh: np.ndarray, nodes: np.ndarray, ncol: int, tau: np.ndarray, derivative: int = 0
) -> np.ndarray:
    """State ``i`` of the piecewise polynomial (or a derivative) at its own ``tau[i]``, ``(n,)``.

    The diagonal of ``_eval_poly(mesh, nodes, ncol, tau, derivative)`` without the other
    ``n * (n - 1)`` values (the extremum search needs each state only at its own time).
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    ntst = mesh.size - 1
    h = np.diff(mesh)
    j = np.clip(np.searchsorted(mesh, tau, side="right") - 1, 0, ntst - 1)
    z = (tau - mesh[j]) / h[j]
    B = lagrange_values(ncol, z, derivative) / h[j][:, None] ** derivative  # (n, ncol+1)
    idx = j[:, None] * ncol + np.arange(ncol + 1)[None, :]
    return np.sum(B * nodes[idx, np.arange(tau.size)[:, None]], axis=1)


def _extremes(mesh: np.ndarray, nodes: np.ndarray, ncol: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-state minima and maxima of a collocated orbit (samples, then Newton on x' = 0)."""
    m = 8 * (mesh.size - 1) * ncol
    tau = np.linspace(0.0, 1.0, m + 1)[:-1]
    X = _eval_poly(mesh, nodes, ncol, tau)
    n = X.shape[1]
    out = []
    for sign in (-1.0, 1.0):
        k = np.argmax(sign * X, axis=0)
        best = sign * X[k, np.arange(n)]
        t = tau[k].copy()
        lo_t, hi_t = t - 1.0 / m, t + 1.0 / m
        # Newton on the derivative of every state at once, kept inside the sample bracket
        # (the bracket may straddle tau = 0 = 1: evaluate modulo 1). It converges
        # quadratically to a round-off floor of ~1e-13 in tau (x' is a difference of node
        # values over h), where a smaller tolerance would only spin; an error d in tau
        # changes the extremum by x'' d^2 / 2, far below round-off at d = 1e-11.
        for _ in range(20):
            tm = np.mod(t, 1.0)
            d1 = _diagonal_poly(mesh, nodes, ncol, tm, 1)
            d2 = _diagonal_poly(mesh, nodes, ncol, tm, 2)
            step = np.where(d2 != 0.0, d1 / np.where(d2 != 0.0, d2, 1.0), 0.0)
            t_new = np.clip(t - step, lo_t, hi_t)
            done = np.max(np.abs(t_new - t)) <= 1e-11
            t = t_new
            if done:
                break
        vals = sign * _diagonal_poly(mesh, nodes, ncol, np.mod(t, 1.0))
        out.append(sign * np.maximum(best, vals))
    return out[0], out[1]


# -- input checks -----------------------------------------------------------------------------
def _hopf_data(prob: Problem, hb: SpecialPoint) -> tuple[float, np.ndarray]:
    """``(omega, q)`` with ``A q = i omega q``, ``|q| = 1``, from the point or its Jacobian."""
    data = hb.data
    A = prob.jac_x_dense(np.array(hb.x), np.array(hb.p))
    if "omega" in data and "q" in data:
        omega = float(data["omega"])
        q = np.asarray(data["q"], dtype=complex)
    else:
        ev, V = np.linalg.eig(A)
        candidates = np.flatnonzero(ev.imag > 0)
        if candidates.size == 0:
            raise ContinuationError(
                f"the HB point at p={np.array(hb.p).tolist()} has no complex eigenvalue pair"
            )
        c = candidates[np.argmin(np.abs(ev.real[candidates]))]
        omega = float(ev[c].imag)
        q = V[:, c]
    if not (math.isfinite(omega) and omega > 0.0):
        raise ContinuationError(f"the HB point has a bad frequency omega={omega!r} (must be > 0)")
    if q.shape != (prob.n,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) == 0.0:
        raise ContinuationError(f"the HB eigenvector q has a bad value or shape {q.shape}")
    q = q / np.linalg.norm(q)
    return omega, q


def _check_inputs(
    prob: Problem,
    hb: SpecialPoint,
    lam_index: int,
    bounds: tuple[float, float],
    ntst: int,
    ncol: int,
    settings: Settings,
    direction: int,
    period_bound: float | None,
) -> tuple[float, float]:
    if not isinstance(prob, Problem):
        raise ContinuationError(f"prob must be a Problem, got {type(prob).__name__}")
    if not isinstance(hb, SpecialPoint):
        raise ContinuationError(f"hb must be a SpecialPoint, got {type(hb).__name__}")
    if hb.kind != "HB":
        raise ContinuationError(
            f"continue_cycles starts from a Hopf point (kind 'HB'), got kind {hb.kind!r}"
        )
    if hb.x.shape != (prob.n,) or hb.p.shape != (prob.m,):
        raise ContinuationError(
            f"the HB point has x shape {hb.x.shape} and p shape {hb.p.shape}, "
            f"expected ({prob.n},) and ({prob.m},)"
        )
    if not isinstance(ntst, int | np.integer) or ntst < 2:
        raise ContinuationError(f"ntst must be an integer >= 2, got {ntst!r}")
    if not isinstance(ncol, int | np.integer) or not 1 <= ncol <= 7:
        raise ContinuationError(f"ncol must be an integer in [1, 7], got {ncol!r}")
    if not isinstance(settings, Settings):
        raise ContinuationError(f"settings must be a Settings, got {type(settings).__name__}")
    if direction not in (1, -1):
        raise ContinuationError(f"direction must be +1 or -1, got {direction!r}")
    try:
        lo, hi = (float(b) for b in bounds)
    except (TypeError, ValueError):
        raise ContinuationError(f"bounds must be a pair (lo, hi), got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ContinuationError(f"bounds must be finite with lo < hi, got {bounds!r}")
    lam_h = float(hb.p[lam_index])
    if not lo < lam_h < hi:
        raise ContinuationError(
            f"bounds {(lo, hi)} exclude the Hopf value {prob.names[lam_index]}={lam_h!r}"
        )
    if period_bound is not None and not (math.isfinite(period_bound) and period_bound > 0):
        raise ContinuationError(f"period_bound must be a finite number > 0, got {period_bound!r}")
    return lo, hi


# -- the numerical kernel -------------------------------------------------------------------
@dataclass
class _Point:
    """A converged orbit on its mesh with its tangent and multipliers."""

    col: Collocation
    u: np.ndarray
    v: np.ndarray
    mu: np.ndarray
    counts: tuple[int, int, int]
    s: float
    orig: tuple[Collocation, np.ndarray, np.ndarray] | None = None
    """The orbit and its tangent on the mesh they were solved on, when ``col``/``u``/``v`` were
    moved to a new mesh."""


class _Solver:
    """Chord Newton on the collocation system bordered by one extra row, with work counters.

    Assembling the collocation Jacobian (the field Jacobian and the parameter derivative at
    every collocation point) and its sparse LU are most of the cost of a step (58 % of the
    UAV's cycle family, measured), while a residual and a solve with an existing LU are cheap
    (one field evaluation per collocation point and two triangular solves). So the corrector
    is a *chord* (modified) Newton method: the Jacobian is assembled and factorised at the
    predictor and reused over the iterations; when an update is not at least
    ``_CHORD_CONTRACTION`` times smaller than the previous one it is discarded and the
    matrix refreshed (re-assembled at the last iterate: a full Newton step from there).

    The caller still gets the exact linearisation at the solution: the factorisation and the
    field Jacobians ``Jx`` returned are assembled at the last-but-one iterate (within one
    update, i.e. the corrector tolerance, of the returned orbit), so that the tangent and the
    Floquet multipliers are computed as with full Newton. When the last updates used an
    older matrix, one exact assembly is made at the converged orbit for them, and its Newton
    update is applied as a final correction (quadratic from there).

    The step control needs to know how hard the correction was; it is given the number of
    Jacobian assemblies the correction took (the final exact one at the orbit not counted;
    those of a failed chord attempt included): the dominant cost of a step, and the quantity
    ``Settings.newton_max_iter`` caps, so that it also measures the distance to a failure.
    (An earlier version estimated the iterations *full* Newton would need from the first two
    updates, ``e(k+1) = K e(k)^2``; on stiff fields the updates contract only linearly over
    the first iterations, ``|du2| / |du1| ~ 0.2-0.7`` whatever the step, so the estimate
    never fell to the growth threshold again once past such a stretch: the UAV's family kept
    a step of 0.04 for 450 orbits while the corrector converged from steps 3x longer.)
    A correction the chord iteration fails without any refresh is retried with full Newton.
    """

    def __init__(self, settings: Settings, counter: dict) -> None:
        self.settings = settings
        self.counter = counter

    def _assemble(self, col: Collocation, u, dXref, row, F, exact=True) -> tuple[Any, Any]:
        lu, Jx = col.factor(u, dXref, row, self.counter, F, exact_fp=exact)
        self.counter["lu_factorizations"] += 1
        return lu, Jx

    def correct(
        self,
        col: Collocation,
        u0: np.ndarray,
        dXref: np.ndarray,
        row: np.ndarray,
        target: float,
        moved: bool = False,
    ) -> tuple[np.ndarray, int, Any, np.ndarray] | None:
        """Solve ``G(u) = 0``, ``row · u = target``; ``None`` when the corrector fails.

        Returns ``(u, assemblies, lu, Jx)``: ``assemblies`` is the number of Jacobian
        assemblies the correction took (see the class docstring), ``lu`` and ``Jx`` are exact
        within one corrector tolerance of ``u``. ``Settings.newton_max_iter`` caps the
        assemblies of one attempt, ``_CHORD_MAX_ITER`` the updates.

        ``moved=True``: the step starts from an orbit just moved to an adapted mesh, whose
        failure the caller handles cheaply by undoing the adaptation (see
        :func:`continue_cycles`). The correction then gives up early: no full-Newton retry
        after a failed chord attempt, and a stop as soon as two Newton updates in a row (on
        fresh matrices) grow, the sign that the start is outside Newton's region.
        """
        if not self.settings.chord_newton:
            return self._iterate(col, u0, dXref, row, target, chord=False)
        lu0 = self.counter["lu_factorizations"]
        res = self._iterate(col, u0, dXref, row, target, chord=True, moved=moved)
        if res is None and not moved and self.counter["lu_factorizations"] - lu0 <= 1:
            # failed on the predictor's matrix alone (no Newton step taken): full Newton from
            # the same predictor, so that the chord iteration does not lose a step that full
            # Newton would take (after a refresh it has taken Newton steps already)
            logger.debug("chord corrector failed; retrying with full Newton")
            res = self._iterate(col, u0, dXref, row, target, chord=False)
            if res is not None:  # the failed chord attempt's matrix is part of the work
                res = (res[0], res[1] + 1, res[2], res[3])
        return res

    def _iterate(self, col, u0, dXref, row, target, chord: bool, moved: bool = False):
        st = self.settings
        u = u0.copy()
        lu: Any = None
        Jx = None
        fresh = False  # whether lu was assembled at the iterate just updated
        assemblies = 0
        last_norm = math.inf  # the last update kept
        exact_norm = math.inf  # update norm of the last iteration on a fresh matrix
        growths = 0  # consecutive Newton updates (fresh matrices) larger than the one before
        try:
            for _ in range(_CHORD_MAX_ITER):
                keep: dict = {}
                G = col.residual(u, dXref, self.counter, keep)
                if not np.all(np.isfinite(G)):
                    return None
                fresh = lu is None
                if fresh:
                    if assemblies >= st.newton_max_iter:
                        return None
                    # an iteration matrix of the chord corrector needs no exact parameter
                    # column (it only sets the contraction), the one returned does
                    lu, Jx = self._assemble(col, u, dXref, row, keep["F"], exact=not chord)
                    assemblies += 1
                du = lu.solve(-np.append(G, float(row @ u) - target))
                self.counter["newton_iterations"] += 1
                if not np.all(np.isfinite(du)):
                    return None
                u_before = u
                u = u + du
                norm = float(np.max(np.abs(du)))
                tol = st.newton_tol * (1.0 + float(np.max(np.abs(u))))
                if norm <= tol:
                    if chord:
                        # converged on a chord matrix: one exact assembly at the orbit (for
                        # the tangent and the multipliers) and a last, quadratic, correction
                        keep = {}
                        G = col.residual(u, dXref, self.counter, keep)
                        if not np.all(np.isfinite(G)):
                            return None
                        lu, Jx = self._assemble(col, u, dXref, row, keep["F"])
                        du = lu.solve(-np.append(G, float(row @ u) - target))
                        self.counter["newton_iterations"] += 1
                        if not np.all(np.isfinite(du)):
                            return None
                        u = u + du
                    if u[-2] <= 0.0:
                        return None
                    return u, assemblies, lu, Jx
                if fresh:
                    if assemblies > 2 and norm > 2.0 * exact_norm:
                        return None  # diverging with the exact Jacobian
                    growths = growths + 1 if norm > exact_norm else 0
                    if moved and growths >= 2:
                        return None  # not contracting: undo the adaptation (see correct)
                    exact_norm = norm
                if chord and not fresh and norm > _CHORD_CONTRACTION * last_norm:
                    # poor contraction: drop this update and take a Newton step from the
                    # last iterate instead (a chord update that grew would lead astray)
                    u, lu = u_before, None
                    continue
                if not chord:
                    lu = None  # full Newton: a fresh matrix at every iterate
                last_norm = norm
        except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError) as exc:
            # The field failed outside its domain (or SuperLU found the matrix exactly
            # singular): a failed correction, handled by a smaller step, not a lost run.
            logger.debug("corrector evaluation failed: %s", exc)
        return None


def _next_step(ds: float, assemblies: int, cos: float, st: Settings, after_reject: bool) -> float:
    """The step after an accepted orbit, from the work of its correction and its tangent turn.

    Parameters
    ----------
    ds : float
        The step just taken (> 0, arclength units).
    assemblies : int
        Jacobian assemblies its correction took (:meth:`_Solver.correct`).
    cos : float
        Cosine of the angle between the new and the previous tangent (weighted product).
    st : Settings
        ``newton_max_iter``, ``step_increase``, ``step_decrease``, ``ds_min``, ``ds_max``.
    after_reject : bool
        Whether this step was reached by shrinking a rejected one.

    Returns
    -------
    float
        ``ds * f`` within ``[ds_min, ds_max]``, with
        ``f = min(N_nom / N, alpha_nom / alpha)`` clipped to ``[step_decrease, step_increase]``
        (and to at most 1 right after a rejection, so that the step does not grow straight
        back into the failure): ``N`` the assemblies, ``N_nom`` the nominal
        ``max(_MIN_NOMINAL_ASSEMBLIES, _NOMINAL_ASSEMBLY_FRACTION * newton_max_iter)``,
        ``alpha`` the tangent turn and ``alpha_nom`` half the rejection angle.

    Notes
    -----
    A work-based control in the sense of Allgower & Georg's step adaptation (hold a nominal
    corrector effort and a nominal tangent angle; the angle grows linearly with the step on a
    smooth branch). The effort is counted in Jacobian assemblies, not in estimated Newton
    iterations: on stiff fields the first updates contract only linearly whatever the step
    (measured on the UAV's family: ``|du2| / |du1| ≈ 0.2-0.3`` from steps 0.02 to 0.28), so
    neither a contraction target nor a quadratic-convergence estimate tracks the step, while
    the number of assemblies does (2, 3, 4, 5, 6 for steps 0.02 to 0.28 at θ = 0.53) and
    reaches ``newton_max_iter`` just where the corrector starts to fail. Holding it at half
    the cap keeps a margin of about a factor 2 in the step to that failure; a correction
    with fewer assemblies lets the step grow by up to ``step_increase`` per orbit, one with
    more shrinks it smoothly, without waiting for a rejection.
    """
    n_nom = max(_MIN_NOMINAL_ASSEMBLIES, _NOMINAL_ASSEMBLY_FRACTION * st.newton_max_iter)
    factor = n_nom / max(assemblies, 1)
    angle = math.acos(min(1.0, max(-1.0, cos)))
    if angle > 0.0:
        factor = min(factor, _NOMINAL_ANGLE / angle)
    if after_reject:
        factor = min(factor, 1.0)
    factor = min(max(factor, st.step_decrease), st.step_increase)
    return min(max(ds * factor, st.ds_min), st.ds_max)


def _tangent(lu: Any, col: Collocation, v_ref: np.ndarray) -> np.ndarray:
    """Unit tangent from the bordered LU whose last row is ``W v_ref`` (oriented along it)."""
    rhs = np.zeros(col.size)
    rhs[-1] = 1.0
    z = lu.solve(rhs)
    return z / math.sqrt(float(np.sum(col.weights * z * z)))


def _dXref(col: Collocation, u: np.ndarray) -> np.ndarray:
    X, _, _ = col.split(u)
    return col.at_gauss(X)[1]


def _measures(col: Collocation, u: np.ndarray) -> tuple[float, np.ndarray]:
    """L2 amplitude about the mean and per-state peak-to-peak of an orbit."""
    X, _, _ = col.split(u)
    w = col.node_weights
    mean = w @ X
    amp = math.sqrt(float(w @ np.sum((X - mean) ** 2, axis=1)))
    mins, maxs = _extremes(col.mesh, X, col.ncol)
    return amp, maxs - mins


def multipliers_trusted(mu: np.ndarray) -> bool:
    """Whether the stability counts of computed multipliers ``mu`` can be trusted.

    The trivial multiplier (nearest 1) is exactly 1 in exact arithmetic, so its error ``e``
    estimates the error of the computed set. On stiff relaxation orbits it stays near 1e-3
    whatever the mesh (F4's UAV family: 3e-4..4e-3 with 60 and with 120 intervals, so it is
    rounding in the monodromy, not discretisation), while the nontrivial multipliers lie at
    1e-2..1e-4, far inside the unit circle. Rule: trusted when ``e <= 1e-3``; when
    ``1e-3 < e <= 5e-2`` only if every nontrivial multiplier is at least ``10 e`` from the unit
    circle (a perturbation of size ``e`` cannot move it across); never beyond.
    """
    if not np.all(np.isfinite(mu)):
        return False
    i = trivial_index(mu)
    e = float(abs(mu[i] - 1.0))
    if e <= _TRIVIAL_TRUST:
        return True
    if e > _TRIVIAL_TRUST_MAX:
        return False
    others = np.delete(mu, i)
    return bool(np.all(np.abs(np.abs(others) - 1.0) >= _TRUST_MARGIN * e))


def _counts(mu: np.ndarray) -> tuple[int, int, int]:
    """Unstable counts (total, real negative, complex), or -1s when the multipliers are unknown
    or untrustworthy (see :func:`multipliers_trusted`)."""
    if not multipliers_trusted(mu):
        return (-1, -1, -1)
    return count_unstable(mu)


def _critical(mu: np.ndarray, kind: str) -> complex | None:
    """The multiplier a PD or NS test follows (nearest the unit circle of its type)."""
    if not np.all(np.isfinite(mu)):
        return None
    keep = np.ones(mu.size, dtype=bool)
    keep[trivial_index(mu)] = False
    m = mu[keep]
    real = np.abs(m.imag) <= 1e-8 * np.maximum(1.0, np.abs(m))
    sel = m[real & (m.real < 0)] if kind == "PD" else m[~real & (m.imag > 0)]
    if sel.size == 0:
        return None
    # nearest in |log|mu|| (the Floquet exponent), not in ||mu| - 1|: the strongly contracting
    # multipliers (|mu| ~ 1e-5) must not be taken for the one crossing from |mu| = 2
    with np.errstate(divide="ignore"):
        return complex(sel[np.argmin(np.abs(np.log(np.abs(sel))))])


def continue_cycles(
    prob: Problem,
    hb: SpecialPoint,
    param: int | str,
    bounds: tuple[float, float],
    ntst: int = 40,
    ncol: int = 4,
    settings: Settings | None = None,
    direction: int = 1,
    period_bound: float | None = None,
    adapt_mesh: bool = True,
    progress: ProgressFn | None = None,
) -> CycleBranch:
    """Continue the periodic orbits born at a Hopf point in one parameter.

    Parameters
    ----------
    prob : Problem
        The vector field ``f(x, p)``.
    hb : SpecialPoint
        A Hopf point (kind ``"HB"``); ``data["omega"]`` and ``data["q"]`` (``A q = i omega q``)
        are used when present, otherwise computed from ``∂f/∂x`` at the point.
    param : int or str
        The free parameter (index or name).
    bounds : (float, float)
        Interval of the free parameter; the run stops on its boundary (the last orbit is
        placed exactly on it). It must contain the Hopf value.
    ntst : int
        Number of mesh intervals (>= 2).
    ncol : int
        Gauss collocation points per interval (1..7); the orbit is a piecewise polynomial of
        degree ``ncol``.
    settings : Settings, optional
        Step control (``ds`` is the first step, also the L2 amplitude of the first orbit
        about the equilibrium), Newton and location tolerances. ``detect_folds`` switches
        LPC detection, ``compute_eigenvalues`` the multipliers (and PD/NS detection). After
        each orbit the step is multiplied by ``min(N_nom / N, alpha_nom / alpha)``, clipped to
        ``[step_decrease, step_increase]`` and to ``[ds_min, ds_max]``: ``N`` the Jacobian
        assemblies its correction took, ``N_nom = max(2, newton_max_iter / 2)``, ``alpha``
        the turn of the tangent and ``alpha_nom`` half the angle at which a step is rejected
        (no growth on the step after a rejection; a rejected step is multiplied by
        ``step_decrease``). See :func:`_next_step`.
    direction : {+1, -1}
        Sign of the initial displacement along ``Re q``. Both follow the same (unique) family
        away from the Hopf point; they differ by half a period in phase.
    period_bound : float, optional
        Stop with ``Status.PERIOD_BOUND`` when the period reaches this value (the last orbit
        has exactly this period). Without it, a period that keeps growing while the parameter
        stops moving is detected and stops the run with the same status.
    adapt_mesh : bool
        Redistribute the mesh every 3 steps (equidistributing the error estimate). When the
        corrector fails from the orbit moved to the new mesh, the adaptation is undone and
        the step retried on the old mesh (counted in ``counters["mesh_reverts"]``).
    progress : callable, optional
        ``progress(k, value)`` after each orbit ``k`` with the parameter value (the
        equilibrium continuation's convention).

    Returns
    -------
    CycleBranch
        The orbits computed (also on failure), special points, status and counters.
    """
    settings = Settings() if settings is None else settings
    t_start = time.perf_counter()
    lam_index = prob.param_index(param) if isinstance(prob, Problem) else 0
    lo, hi = _check_inputs(
        prob, hb, lam_index, bounds, ntst, ncol, settings, direction, period_bound
    )
    omega, q = _hopf_data(prob, hb)
    counter: dict[str, float] = {
        "nfev": 0,
        "njev": 0,
        "newton_iterations": 0,
        "lu_factorizations": 0,
        "rejected_steps": 0,
        "mesh_adaptations": 0,
        "mesh_reverts": 0,
        "floquet_sweeps": 0,
        "lu_fallbacks": 0,
    }
    st = settings
    solver = _Solver(st, counter)
    col = Collocation(prob, lam_index, np.array(hb.p), np.linspace(0.0, 1.0, ntst + 1), ncol)
    x_h = np.array(hb.x)
    lam_h = float(hb.p[lam_index])
    T_h = 2.0 * math.pi / omega

    points: list[_Point] = []
    specials: list[SpecialPoint] = []
    status, message = Status.MAX_STEPS, ""

    def finish(status: Status, message: str) -> CycleBranch:
        counter["wall_time"] = time.perf_counter() - t_start
        return _make_branch(
            prob,
            hb,
            lam_index,
            ncol,
            points,
            specials,
            status,
            message,
            counter,
            settings=st,
            bounds=(lo, hi),
            period_bound=period_bound,
        )

    # the periodic QR iteration starts from the basis of the previous orbit
    warm: list[np.ndarray | None] = [None]

    def multipliers(c: Collocation, u: np.ndarray, Jx: np.ndarray) -> np.ndarray:
        if not st.compute_eigenvalues:
            return np.full(prob.n, np.nan + 0j)
        _, T, _ = c.split(u)
        if not np.all(np.isfinite(Jx)):
            return np.full(prob.n, np.nan + 0j)
        try:
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                mu, sweeps, warm[0] = floquet_multipliers(c, T, Jx, warm[0])
        except np.linalg.LinAlgError as exc:  # a singular interval block: no multipliers
            logger.debug("Floquet multipliers failed: %s", exc)
            warm[0] = None
            return np.full(prob.n, np.nan + 0j)
        counter["floquet_sweeps"] += sweeps
        return mu

    def counts_of(mu: np.ndarray) -> tuple[int, int, int]:
        return _counts(mu) if st.compute_eigenvalues else (-1, -1, -1)

    # ---- first orbit from the Hopf point ----------------------------------------------------
    tau = col.tau_nodes
    psi = np.real(q[None, :] * np.exp(2j * math.pi * tau)[:, None])
    u_h = col.pack(np.tile(x_h, (col.n_nodes, 1)), T_h, lam_h)
    v0 = col.pack(direction * psi, 0.0, 0.0)
    v0 /= math.sqrt(float(np.sum(col.weights * v0 * v0)))
    ds = abs(st.ds)
    first = None
    while first is None:
        u_pred = u_h + ds * v0
        dX = _dXref(col, u_pred)
        row = col.weights * v0
        first = solver.correct(col, u_pred, dX, row, float(row @ u_h) + ds)
        if first is None:
            counter["rejected_steps"] += 1
            ds *= st.step_decrease
            if ds < st.ds_min:
                return finish(
                    Status.NEWTON_FAILED,
                    "no periodic orbit found near the Hopf point: the corrector failed down "
                    f"to the minimum step {st.ds_min:g} (degenerate Hopf point, l1 = 0?)",
                )
    u1, _, lu, Jx = first
    v1 = _tangent(lu, col, v0)
    mu1 = multipliers(col, u1, Jx)
    points.append(_Point(col, u1, v1, mu1, counts_of(mu1), 0.0))
    if progress is not None:
        progress(0, float(u1[-1]))
    if not lo <= u1[-1] <= hi:
        return finish(
            Status.REACHED_BOUND,
            f"the first orbit already lies outside the bounds ({u1[-1]:.12g} not in [{lo}, {hi}])",
        )

    # ---- the continuation loop --------------------------------------------------------------
    steps_since_adapt = 0
    after_reject = False
    while True:
        if len(points) >= st.max_steps:
            status, message = Status.MAX_STEPS, f"stopped after {st.max_steps} orbits (max_steps)"
            break
        prev = points[-1]
        col = prev.col
        dX = _dXref(col, prev.u)
        row = col.weights * prev.v
        base = float(row @ prev.u)
        # From an orbit just moved to an adapted mesh the corrector gives up early (no
        # full-Newton retry, a stop at two growing Newton updates in a row): the adaptation is
        # undone instead (below). On the UAV's stiff family the retry never converged from a
        # moved orbit (0 of 46, 38 and 37 failed adaptations with 40 x 4, 60 x 4 and 40 x 3
        # points) and cost one assembly each, and no successful correction from a moved orbit
        # had two growing updates in a row, while failed ones went on for up to 8 assemblies.
        # The moved orbit is off in its stiff components, whose collocation polynomials depend
        # on the mesh (derivative jumps at the mesh points as large as the derivative itself),
        # not in a way Newton steps from the predictor repair.
        res = solver.correct(
            col, prev.u + ds * prev.v, dX, row, base + ds, moved=prev.orig is not None
        )
        accepted = False
        if res is not None:
            u_new, assemblies, lu, Jx = res
            v_new = _tangent(lu, col, prev.v)
            cos = float(np.sum(col.weights * v_new * prev.v))
            if cos >= _MIN_TANGENT_COS or ds <= st.ds_min * 1.0001:
                accepted = True
        if not accepted:
            counter["rejected_steps"] += 1
            after_reject = True
            if res is None and prev.orig is not None:
                # The corrector failed from an orbit just moved to an adapted mesh: go back to
                # the mesh it was solved on and retry the same step there. On stiff orbits the
                # interpolated orbit can be far from the collocation solution on the new mesh
                # (F4 UAV family, theta 0.473: residual 15 against 4e-12 on the old mesh), so
                # far that no step, however short, converges from it (not even with the
                # parameter fixed), while from the old mesh the same step does.
                oc, ou, ov = prev.orig
                points[-1] = _Point(oc, ou, ov, prev.mu, prev.counts, prev.s)
                counter["mesh_reverts"] += 1
                # the next adaptation comes _ADAPT_EVERY steps later as usual: waiting longer
                # after failed ones (doubling the wait) saved 10 % of the work on the UAV's
                # family with 60 intervals, but left the mesh behind the orbits where they
                # need it most (theta < 0.345: spurious folds with 80 and 120 intervals,
                # which pass there with regular adaptations)
                steps_since_adapt = 0
                continue
            ds *= st.step_decrease
            if ds < st.ds_min:
                status = Status.NEWTON_FAILED
                message = (
                    f"the corrector failed at the minimum step {st.ds_min:g} after orbit "
                    f"{len(points) - 1} ({prob.names[lam_index]}={prev.u[-1]:.12g}, "
                    f"T={prev.u[-2]:.12g})"
                )
                break
            continue

        mu_new = multipliers(col, u_new, Jx)
        new = _Point(col, u_new, v_new, mu_new, counts_of(mu_new), prev.s + ds)

        # -- leaving the parameter interval or passing the period bound: land exactly on it
        end = None
        if not lo <= u_new[-1] <= hi:
            bound = hi if u_new[-1] > hi else lo
            end = ("lam", bound)
        elif period_bound is not None and u_new[-2] >= period_bound:
            end = ("T", period_bound)
        if end is not None:
            landed = _land(solver, prev, new, end, multipliers, counts_of)
            if landed is not None:
                _detect(solver, prev, landed, specials, len(points) - 1, multipliers, st)
                points.append(landed)
                if progress is not None:
                    progress(len(points) - 1, float(landed.u[-1]))
            name = prob.names[lam_index]
            if end[0] == "lam":
                status = Status.REACHED_BOUND
                message = f"{name} reached the bound {end[1]!r}" + (
                    "" if landed is not None else " (landing on it failed; last orbit inside)"
                )
            else:
                status = Status.PERIOD_BOUND
                message = (
                    f"the period reached period_bound={end[1]!r} at {name}="
                    f"{points[-1].u[-1]:.12g}: approach to a homoclinic orbit or period bound"
                )
            break

        _detect(solver, prev, new, specials, len(points) - 1, multipliers, st)
        points.append(new)
        if progress is not None:
            progress(len(points) - 1, float(u_new[-1]))

        if period_bound is None:
            verdict = _unbounded_period(points)
            if verdict is not None:
                status, message = Status.PERIOD_BOUND, verdict.format(name=prob.names[lam_index])
                break
        verdict = _back_at_equilibrium(points)
        if verdict is not None:
            # the last orbit is the first of the same family again (half a period out of
            # phase), past the Hopf point where the family ends: drop it, and close in on
            # the end from the smallest orbit (so that where the family ends does not
            # depend on where the step sequence happened to put that orbit)
            points.pop()
            last = _approach_hopf_end(solver, points, multipliers, counts_of)
            if last is not None:
                _detect(solver, points[-1], last, specials, len(points) - 1, multipliers, st)
                points.append(last)
                if progress is not None:
                    progress(len(points) - 1, float(last.u[-1]))
                verdict = _back_at_equilibrium_message(points[-1])
            status, message = Status.CONVERGED, verdict.format(name=prob.names[lam_index])
            break

        # -- step size
        ds = _next_step(ds, assemblies, cos, st, after_reject)
        after_reject = False

        # -- mesh adaptation for the next step
        steps_since_adapt += 1
        if adapt_mesh and steps_since_adapt >= _ADAPT_EVERY:
            steps_since_adapt = 0
            X, T, lam = col.split(u_new)
            new_col = col.on_mesh(col.adapted_mesh(X))
            Xv, vT, vl = col.split(v_new)
            u_t = new_col.pack(col.transfer(X, new_col), T, lam)
            v_t = new_col.pack(col.transfer(Xv, new_col), vT, vl)
            v_t /= math.sqrt(float(np.sum(new_col.weights * v_t * v_t)))
            points[-1] = _Point(new_col, u_t, v_t, new.mu, new.counts, new.s, (col, u_new, v_new))
            counter["mesh_adaptations"] += 1
    return finish(status, message)


def _unbounded_period(points: list[_Point]) -> str | None:
    """A message when the period keeps growing while the parameter has stopped moving.

    Test: over the stretch of the branch in which the period doubled (monotonically, in at
    least a few steps), the parameter moved by less than ``_UNBOUNDED_FRACTION`` of its whole
    range along the branch. Near a homoclinic orbit ``lam - lam_hom ~ exp(-c T)``, so this
    holds soon after the approach starts, whatever the saddle's eigenvalues and the steps.
    """
    T = np.array([pt.u[-2] for pt in points])
    if T.size < 2 or T[-1] < 2.0 * T[0]:
        return None
    j = int(np.flatnonzero(T <= 0.5 * T[-1])[-1])
    if T.size - 1 - j < _UNBOUNDED_MIN_STEPS or not np.all(np.diff(T[j:]) > 0.0):
        return None
    lam = np.array([pt.u[-1] for pt in points])
    span = float(np.ptp(lam))
    change = float(np.ptp(lam[j:]))
    if span == 0.0 or change > _UNBOUNDED_FRACTION * span:
        return None
    return (
        f"the period grows without bound (it doubled from {T[j]:.6g} to {T[-1]:.6g} while "
        f"{{name}} moved by only {change:.2e}, to {lam[-1]:.12g}): approach to a homoclinic "
        "orbit"
    )


def _l2_amplitude(pt: _Point) -> float:
    X, _, _ = pt.col.split(pt.u)
    w = pt.col.node_weights
    return math.sqrt(float(w @ np.sum((X - w @ X) ** 2, axis=1)))


def _back_at_equilibrium(points: list[_Point]) -> str | None:
    """A message when the family has shrunk back to an equilibrium (it ends at a Hopf point).

    Passing through zero amplitude the continuation would carry on into the same family with
    the phase shifted by half a period (and loop between the two Hopf points for ever). The
    signature: a local minimum of the L2 amplitude, within a step length of zero and small
    compared with the largest amplitude on the branch.
    """
    if len(points) < 4:
        return None
    a0, a1, a2 = (_l2_amplitude(pt) for pt in points[-3:])
    step = max(points[-1].s - points[-2].s, points[-2].s - points[-3].s)
    big = max(_l2_amplitude(pt) for pt in points[:: max(1, len(points) // 50)])
    if not (a0 > a1 < a2 and a1 <= 1.5 * step and a1 <= 0.25 * big):
        return None
    return _back_at_equilibrium_message(points[-2])


def _back_at_equilibrium_message(pt: _Point) -> str:
    return (
        f"the family shrinks back to an equilibrium (L2 amplitude {_l2_amplitude(pt):.2e} at "
        f"{{name}}={pt.u[-1]:.12g}): it ends at a Hopf point near there"
    )


def _approach_hopf_end(solver, points: list[_Point], multipliers, counts_of) -> _Point | None:
    """An orbit between the smallest computed one and the Hopf point where the family ends.

    Near that end the L2 amplitude is linear in the arclength (it passes through zero there),
    so the end lies ``a1 (s1 - s0) / (a0 - a1)`` beyond the smallest orbit ``(s1, a1)``; one
    step of ``_HOPF_END_FRACTION`` of that distance along the tangent gives an orbit with
    about ``1 - _HOPF_END_FRACTION`` of its amplitude (so ``lam`` about 100 times closer to the
    Hopf value than a step's length allows). ``None`` when the correction fails or does not
    shrink the orbit (the last computed orbit then ends the branch).
    """
    if len(points) < 2:
        return None
    p0, p1 = points[-2], points[-1]
    a0, a1 = _l2_amplitude(p0), _l2_amplitude(p1)
    if not a0 > a1 > 0.0:
        return None
    h = _HOPF_END_FRACTION * a1 * (p1.s - p0.s) / (a0 - a1)
    col = p1.col
    row = col.weights * p1.v
    res = solver.correct(col, p1.u + h * p1.v, _dXref(col, p1.u), row, float(row @ p1.u) + h)
    if res is None:
        return None
    u, _, lu, Jx = res
    v = _tangent(lu, col, p1.v)
    mu = multipliers(col, u, Jx)
    pt = _Point(col, u, v, mu, counts_of(mu), p1.s + h)
    return pt if _l2_amplitude(pt) < a1 else None


def _land(solver, prev: _Point, new: _Point, end, multipliers, counts_of) -> _Point | None:
    """The orbit with the parameter (or the period) exactly on a bound, between two orbits."""
    col = prev.col
    which, value = end
    k = col.size - 1 if which == "lam" else col.size - 2
    theta = (value - prev.u[k]) / (new.u[k] - prev.u[k])
    u_pred = prev.u + theta * (new.u - prev.u)
    row = np.zeros(col.size)
    row[k] = 1.0
    res = solver.correct(col, u_pred, _dXref(col, prev.u), row, value)
    if res is None:
        return None
    u = res[0]
    # tangent oriented like the previous one: solve with the arclength row instead
    lu, Jx = col.factor(u, _dXref(col, prev.u), col.weights * prev.v, solver.counter)
    v = _tangent(lu, col, prev.v)
    solver.counter["lu_factorizations"] += 1
    mu = multipliers(col, u, Jx)
    s = prev.s + float(np.sum(col.weights * prev.v * (u - prev.u)))
    return _Point(col, u, v, mu, counts_of(mu), s)


# -- special points -------------------------------------------------------------------------
def _detect(
    solver: _Solver,
    prev: _Point,
    new: _Point,
    specials: list[SpecialPoint],
    index: int,
    multipliers,
    st: Settings,
) -> None:
    """Detect and locate LPC, PD, NS between two consecutive orbits (same mesh)."""
    col = new.col
    lam_prev, lam_new = prev.u[-1], new.u[-1]
    c0, c1 = prev.counts, new.counts
    have_mu = st.compute_eigenvalues and c0[0] >= 0 and c1[0] >= 0
    # LPC: the parameter component of the tangent changes sign *and* the branch really turns
    # (the located extreme lies beyond both neighbours by more than the corrector noise) *and*
    # a real multiplier crosses +1. Near-homoclinic branches are almost vertical: the tangent
    # component flickers around zero there, but the parameter does not turn and no multiplier
    # comes near 1, so no label is produced.
    if st.detect_folds and prev.v[-1] * new.v[-1] < 0.0:
        loc = _locate(solver, prev, new, lambda pt: pt.v[-1], multipliers, st)
        if loc.converged:
            lam_x = loc.u[-1]
        else:
            # Refinement failed: estimate the extreme from the end slopes (dlam/ds linear in
            # between), so that the point is kept (marked unconverged) rather than dropped.
            d0, d1, h = prev.v[-1], new.v[-1], new.s - prev.s
            s_star = h * d0 / (d0 - d1)
            lam_x = lam_prev + 0.5 * d0 * s_star
        noise = 100.0 * st.newton_tol * (1.0 + abs(lam_x))
        turn = (lam_x - lam_prev) * (lam_x - lam_new) > 0.0 and (
            max(abs(lam_x - lam_prev), abs(lam_x - lam_new)) > noise
        )
        real_pos0 = c0[0] - c0[1] - c0[2]
        real_pos1 = c1[0] - c1[1] - c1[2]
        crossing = (not have_mu) or abs(real_pos1 - real_pos0) == 1
        if turn and crossing:
            specials.append(_special("LPC", index, prev, new, loc, None))
        else:
            logger.debug(
                "tangent sign change without a fold of cycles at %s=%.12g (turn=%s, crossing=%s)",
                col.prob.names[col.param],
                lam_x,
                turn,
                crossing,
            )
    if not have_mu:
        return
    # A real multiplier through -1 changes the total count by one, a complex pair through
    # the unit circle by two; a change of type without that (multipliers trading places
    # outside the circle) is not a bifurcation.
    if c1[1] != c0[1] and abs(c1[1] - c0[1]) == 1 == abs(c1[0] - c0[0]):
        loc = _locate(solver, prev, new, _pd_test, multipliers, st)
        specials.append(_special("PD", index, prev, new, loc, _critical(loc.mu, "PD")))
    if c1[2] != c0[2] and abs(c1[2] - c0[2]) == 2 == abs(c1[0] - c0[0]):
        loc = _locate(solver, prev, new, _ns_test, multipliers, st)
        specials.append(_special("NS", index, prev, new, loc, _critical(loc.mu, "NS")))


def _pd_test(pt: _Point) -> float:
    m = _critical(pt.mu, "PD")
    return math.nan if m is None else abs(m) - 1.0


def _ns_test(pt: _Point) -> float:
    m = _critical(pt.mu, "NS")
    return math.nan if m is None else abs(m) - 1.0


@dataclass
class _Located:
    pt: _Point
    converged: bool
    bracket: tuple[float, float]

    @property
    def u(self) -> np.ndarray:
        return self.pt.u

    @property
    def mu(self) -> np.ndarray:
        return self.pt.mu


def _locate(solver, prev: _Point, new: _Point, test, multipliers, st: Settings) -> _Located:
    """Regula falsi (Illinois) on a test function along the arclength from ``prev``.

    Each probe is a corrected orbit at arclength ``s`` from ``prev`` (same predictor
    direction and mesh); its tangent and multipliers are recomputed. The bracket is in the
    branch's cumulative arclength.
    """
    col = prev.col
    dX = _dXref(col, prev.u)
    row = col.weights * prev.v
    base = float(row @ prev.u)
    a, fa = 0.0, test(prev)
    b, fb = new.s - prev.s, test(new)
    best = new if abs(fb) < abs(fa) else prev
    if not (math.isfinite(fa) and math.isfinite(fb)) or fa * fb > 0.0:
        return _Located(best, False, (prev.s, new.s))
    scale = max(abs(fa), abs(fb))
    converged = False
    # (a, fa) and (b, fb) bracket the root, b being the newest probe; not ordered.
    for _ in range(st.locate_max_iter):
        if abs(b - a) <= st.bisection_tol:
            converged = True
            break
        s = b - fb * (b - a) / (fb - fa)
        lo_s, hi_s = min(a, b), max(a, b)
        if not lo_s < s < hi_s:
            s = 0.5 * (a + b)
        res = solver.correct(col, prev.u + s * prev.v, dX, row, base + s)
        if res is None:
            break
        u, _, lu, Jx = res
        v = _tangent(lu, col, prev.v)
        mu = multipliers(col, u, Jx)
        counts = _counts(mu)
        pt = _Point(col, u, v, mu, counts, prev.s + s)
        fs = test(pt)
        best = pt
        if not math.isfinite(fs):
            break
        if abs(fs) <= st.locate_tol * max(1.0, scale):
            converged = True
            break
        if fs * fb < 0.0:
            a, fa = b, fb
        else:
            fa *= 0.5  # Illinois: the retained end is kept again, halve its weight
        b, fb = s, fs
    return _Located(best, converged, (prev.s + min(a, b), prev.s + max(a, b)))


def _special(kind: str, index: int, prev: _Point, new: _Point, loc: _Located, crit) -> SpecialPoint:
    col = loc.pt.col
    X, T, lam = col.split(loc.u)
    data: dict[str, Any] = {"period": T, "mesh": col.mesh.copy(), "nodes": X.copy()}
    if crit is not None:
        data["multiplier"] = crit
        if kind == "NS":
            data["theta"] = abs(math.atan2(crit.imag, crit.real))
    return SpecialPoint(
        kind=kind,
        index=index,
        x=X[0],
        p=col.full_p(lam),
        converged=loc.converged,
        bracket=loc.bracket,
        unstable_change=(prev.counts[0], new.counts[0]),
        eigenvalues=loc.mu,
        data=data,
    )


def _make_branch(prob, hb, lam_index, ncol, points, specials, status, message, counter, **extra):
    k = len(points)
    n, m = prob.n, prob.m
    ps = np.empty((k, m))
    period = np.empty(k)
    mult = np.empty((k, n), dtype=complex)
    nun = np.empty(k, dtype=int)
    amp = np.empty(k)
    ptp = np.empty((k, n))
    ntst = points[0].col.ntst if points else 1
    meshes = np.empty((k, ntst + 1))
    nodes = np.empty((k, ntst * ncol + 1, n))
    s = np.empty(k)
    for i, pt in enumerate(points):
        # the orbit on the mesh it was solved on (before any adaptation that followed it)
        c, u = (pt.orig[0], pt.orig[1]) if pt.orig is not None else (pt.col, pt.u)
        X, T, lam = c.split(u)
        ps[i] = c.full_p(lam)
        period[i] = T
        mult[i] = pt.mu
        nun[i] = pt.counts[0]
        amp[i], ptp[i] = _measures(c, u)
        meshes[i] = c.mesh
        nodes[i] = X
        s[i] = pt.s
    labels: dict[str, int] = {}
    labelled = []
    for sp_ in sorted(specials, key=lambda q: q.bracket[0]):
        labels[sp_.kind] = labels.get(sp_.kind, 0) + 1
        labelled.append(
            SpecialPoint(
                kind=sp_.kind,
                index=sp_.index,
                x=sp_.x,
                p=sp_.p,
                converged=sp_.converged,
                bracket=sp_.bracket,
                unstable_change=sp_.unstable_change,
                eigenvalues=sp_.eigenvalues,
                data=dict(sp_.data),
                label=f"{sp_.kind}{labels[sp_.kind]}",
            )
        )
    return CycleBranch(
        p=ps,
        param=lam_index,
        param_name=prob.names[lam_index],
        period=period,
        multipliers=mult,
        stable=nun == 0,
        n_unstable_multipliers=nun,
        amplitude=amp,
        peak_to_peak=ptp,
        mesh=meshes,
        nodes=nodes,
        ncol=ncol,
        arclength=s,
        special_points=tuple(labelled),
        hopf=hb,
        status=status,
        message=message,
        counters=counter,
        problem=prob,
        **extra,
    )
