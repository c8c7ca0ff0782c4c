"""Our continuation engine side by side with AUTO-07p (through the PyPI package bifpy).

Run: ``.venv/bin/python benchmarks/vs_auto.py [--params FILE] [--only NAME ...] [--no-transpile]``

Optional peer (``pip install .[peers]``: bifpy 0.3.0, which compiles AUTO-07p and needs
``gfortran``). The script installs nothing: when bifpy or gfortran is missing it prints one
``skipped: ...`` line and exits 0.

For every problem the same start point, the same analytic Jacobian and parameter derivatives
and the same parameter interval are given to both codes, in the same process run:

* ours: :func:`continuation.continue_equilibria` (and ``continue_fold``/``continue_hopf`` for
  the two-parameter curve);
* AUTO-07p through bifpy's Python-callback path (``auto.run``/``auto.restart`` with ``jac=1``
  callbacks), and, where it traces, ``transpile=True`` (a compiled native executable; the
  native upper bound, not like-for-like with a Python model).

Only the free parameters are mapped into AUTO's PAR(1..k) (PAR(10..14) are reserved); the
others are baked into the callbacks. AUTO bounds only PAR(1) (RL0/RL1); the second parameter
of a curve is bounded with UZSTOP. AUTO runs one direction per call: a "both ways" problem is
two calls (DS > 0 and DS < 0). Special points are compared, not step sequences: LP/HB/BP on
branches, CP/BT/ZH/GH on curves (AUTO labels a double Hopf as ZH); AUTO's duplicate labels
are merged by parameter value. The location difference of a matched pair is the largest
absolute difference over the free parameters and the state components (AUTO's text output
carries about 11 significant digits); both are printed per point.

Tolerances are the same on both sides (``_TOL``, ``_MAX_IT``): corrector 1e-10 (EPSL = EPSU),
location 1e-10 (EPSS) in at most 30 iterations (ITMX); same ds and DSMAX; ILP = 0 on AUTO's
curves (folds of a curve are compared by neither code). The steps each code took are printed.

A cusp point CP is checked against its defining system independently of both codes
(:func:`cusp_residuals`), and AUTO's CP is refined by Newton on that system
(:func:`refine_cusp`): AUTO locates a CP on a second-difference test function whose rounding
error, over the weak cusp of the UAV fold curve, leaves AUTO's state about 1e-4 off whatever
its constants (docs/performance.md, section 2). The table shows the maximum difference as AUTO
reports its points and after that refinement.

Problems: the UAV's 77 m/s steering branch in θ_l (both parameter sets, spec and shipped
default) with its LP and HB points and the fold curve from LP1 in (θ_l, V0); and the small
problems of shared/design/benchmarks.md: Bratu N = 50, Lorenz (BP of the origin, HB of C+),
Brusselator (HB), the cusp (two LPs, fold curve with CP), Bogdanov-Takens (LP and HB, fold and
Hopf curves with BT).

Last line: ``time ratio ours/AUTO: X, special points: n ours / m AUTO, max location
difference: d`` for the UAV problems (spec + default parameters; X over the callback path; d
with AUTO's CP refined, the raw d on the line above; inf when a point is unmatched).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from continuation import (
    Problem,
    Settings,
    SpecialPoint,
    continue_equilibria,
    continue_fold,
    continue_hopf,
)

Field = Callable[[np.ndarray, np.ndarray], np.ndarray]

_TOL = 1e-10
"""Both codes: corrector (ours ``newton_tol``, AUTO EPSL = EPSU) and special-point location
(ours ``locate_tol``, AUTO EPSS)."""


_MAX_IT = 30
"""Both codes: iteration cap of the special-point location (ours ``locate_max_iter``, AUTO
ITMX; the 12 used before lost the UAV spec set's CP at EPSS = 1e-10: the secant iteration on
AUTO's noisy cusp test function needed more)."""


def _settings(**kw: Any) -> Settings:
    return Settings(newton_tol=_TOL, locate_tol=_TOL, locate_max_iter=_MAX_IT, **kw)


_AUTO_KIND = {
    "FOLD": "LP",
    "HOPF_BIFURCATION": "HB",
    "BRANCH_POINT": "BP",
    "CUSP": "CP",
    "BOGDANOV_TAKENS": "BT",
    "ZERO_HOPF": "ZH",
    "GENERALIZED_HOPF": "GH",
}
_OURS_KIND = {"HH": "ZH"}  # AUTO has no double-Hopf test: it labels HH as ZH


def missing_peer() -> str | None:
    """What is missing for the AUTO-07p side (None when bifpy and gfortran are available)."""
    try:
        import bifpy.auto  # noqa: F401
    except ImportError:
        return "bifpy is not installed (pip install '.[peers]', needs gfortran)"
    if shutil.which("gfortran") is None:
        return "gfortran is not on PATH (apt-get install gfortran)"
    return None


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Case:
    """One problem: the field, its start and what to continue.

    ``free`` lists the indices of ``p`` mapped into AUTO's PAR(1..k) (the first is the branch
    parameter, the second the curve's second parameter); ``curve`` is ``(kind, label,
    bounds2)``: continue the fold (``"LP"``) or Hopf (``"HB"``) curve from our point
    ``label`` with the second free parameter in ``bounds2``.
    """

    name: str
    f: Field
    jac: Field
    dfdp: Field
    x0: np.ndarray
    p0: np.ndarray
    free: tuple[int, ...]
    bounds: tuple[float, float]
    settings: Settings
    direction: str = "both"
    curve: tuple[str, str, tuple[float, float]] | None = None
    auto_ds: float = 0.01
    auto_dsmax: float = 0.1
    auto_nmx: int = 2000
    uav: bool = False
    state_max: float = math.inf  # ours: upper bound on every state; AUTO: on the L2 norm (A1)
    auto_a1: float = 1e30


@dataclass
class Point:
    """A special point reduced to what both codes report."""

    kind: str
    params: np.ndarray  # the free parameters
    x: np.ndarray
    where: str  # "branch" or "curve"


@dataclass
class Side:
    """Result of one code on one case."""

    wall_time: float = 0.0
    points: list[Point] = field(default_factory=list)
    note: str = ""
    failed: bool = False
    steps: int = 0  # continuation points computed (branch and curve; AUTO: all calls)


# -- ours --------------------------------------------------------------------------------------
def run_ours(case: Case) -> tuple[Side, list[SpecialPoint]]:
    """Branch (and curve) by our engine; returns the side and the branch's special points."""
    prob = Problem(case.f, case.x0, case.p0, jac=case.jac, dfdp=case.dfdp)
    t0 = time.perf_counter()
    sb = None if math.isinf(case.state_max) else [(-math.inf, case.state_max)] * case.x0.size
    br = continue_equilibria(prob, case.free[0], case.bounds, case.settings, case.direction,
                             state_bounds=sb)  # fmt: skip
    side = Side()
    sps = [sp for sp in br.special_points if sp.kind in ("LP", "HB", "BP")]
    side.points += [Point(sp.kind, sp.p[list(case.free)], sp.x, "branch") for sp in sps]
    notes = [f"branch {len(br)} pts {br.status.name}"]
    side.steps = len(br)
    if case.curve is not None:
        kind, label, b2 = case.curve
        start = next(sp for sp in sps if sp.label == label)
        fn = continue_fold if kind == "LP" else continue_hopf
        cv = fn(prob, start, case.free[:2], [case.bounds, b2], case.settings)
        side.points += [
            Point(_OURS_KIND.get(sp.kind, sp.kind), sp.p[list(case.free)], sp.x, "curve")
            for sp in cv.special_points
            if sp.kind != "EP"
        ]
        notes.append(f"{kind} curve {len(cv)} pts {cv.status.name}")
        side.steps += len(cv)
    side.wall_time = time.perf_counter() - t0
    side.note = "; ".join(notes)
    return side, sps


# -- AUTO-07p ----------------------------------------------------------------------------------
def _callbacks(case: Case):
    free = list(case.free)
    k = len(free)
    base = np.array(case.p0, dtype=float)

    def full(par: np.ndarray) -> np.ndarray:
        p = base.copy()
        p[free] = par[:k]
        return p

    def func(u: np.ndarray, par: np.ndarray) -> np.ndarray:
        return case.f(np.asarray(u, dtype=float), full(par))

    def make_jac(icu: Sequence[int]):
        cols = [free[i - 1] for i in icu]

        def jac(u: np.ndarray, par: np.ndarray):
            x = np.asarray(u, dtype=float)
            p = full(par)
            return case.jac(x, p), np.asarray(case.dfdp(x, p))[:, cols]

        return jac

    def stpnt(u: np.ndarray, par: np.ndarray, _t: float) -> None:
        u[:] = case.x0
        par[:k] = base[free]

    return func, make_jac, stpnt


def _symbolic_callbacks(case: Case):
    """Callbacks for ``transpile=True``: no float conversion of the traced values (sympy
    symbols pass through ``case.f``), and AUTO_JACOBIAN (bifpy's exact symbolic Jacobian)."""
    from bifpy import auto

    free = list(case.free)
    base = [float(v) for v in case.p0]

    def func(u: Any, par: Any) -> Any:
        p = np.array([par[free.index(i)] if i in free else base[i] for i in range(len(base))],
                     dtype=object)  # fmt: skip
        return list(case.f(np.array(list(u), dtype=object), p))

    return func, lambda _icu: auto.AUTO_JACOBIAN


def _auto_settings(case: Case, ds: float, curve: bool = False) -> dict[str, Any]:
    """AUTO-07p constants. On a curve ILP = 0: folds of the curve with respect to PAR(1) are
    not special points of either code's comparison (ours does not look for them), and on the
    Hopf curve of the BT normal form (β1 = 0 all along it) AUTO labels dozens of spurious ones
    and, with EPSS = 1e-10, stepped past its UZSTOP on one of them (2000 steps instead of 18).
    CP, BT, ZH and GH are tested under ISP = 1, independently of ILP."""
    from bifpy import auto

    lo, hi = case.bounds
    return dict(
        ips=auto.IPS_EQUILIBRIUM, ndim=case.x0.size, npar=len(case.free), nmx=case.auto_nmx,
        ilp=0 if curve else 1, isp=1, jac=1, ds=ds, dsmin=1e-8, dsmax=case.auto_dsmax, rl0=lo,
        rl1=hi, a0=-1e30, a1=case.auto_a1, epsl=_TOL, epsu=_TOL, epss=_TOL, itnw=8, nwtn=4,
        itmx=_MAX_IT, npr=100000, iads=1,
    )  # fmt: skip


def _labelled(res: Any, where: str, k: int, n: int) -> list[tuple[Point, Any]]:
    """AUTO's labelled special points (the first ``n`` state entries: on a curve AUTO's
    extended state also holds the null or eigenvectors)."""
    out = []
    for b in res.branches:
        for pt in b.points:
            kind = _AUTO_KIND.get(pt.point_type.name)
            if kind is None or not pt.is_labeled:
                continue
            par = np.array(pt.all_parameters[:k], dtype=float)
            state = pt.extended_state if pt.extended_state is not None else pt.state
            out.append((Point(kind, par, np.array(state[:n], dtype=float), where), pt))
    return out


def _dedupe(points: list[tuple[Point, Any]]) -> list[tuple[Point, Any]]:
    """Merge AUTO's duplicate labels (same kind, parameters equal to 1e-7 relative)."""
    out: list[tuple[Point, Any]] = []
    for P, pt in points:
        dup = any(
            Q.kind == P.kind
            and Q.where == P.where
            and np.all(np.abs(Q.params - P.params) <= 1e-7 * (1 + np.abs(P.params)))
            for Q, _ in out
        )
        if not dup:
            out.append((P, pt))
    return out


def run_auto(case: Case, ours_lp_hb: list[SpecialPoint], transpile: bool) -> Side:
    """The same case through bifpy/AUTO-07p (one call per direction)."""
    from bifpy import auto

    func, make_jac, stpnt = _callbacks(case)
    k = len(case.free)
    if transpile:
        func, make_jac = _symbolic_callbacks(case)
    side = Side()
    signs = (1.0,) if case.direction == "forward" else (1.0, -1.0)
    found: list[tuple[Point, Any]] = []
    t0 = time.perf_counter()
    kw: dict[str, Any] = {"transpile": True} if transpile else {}
    try:
        for s in signs:
            res = auto.run(func, stpnt, _auto_settings(case, s * case.auto_ds), icu=[1],
                           jac=make_jac([1]), **kw)  # fmt: skip
            found += _labelled(res, "branch", k, case.x0.size)
            side.steps += sum(len(b.points) for b in res.branches)
        found = _dedupe(found)
        if case.curve is not None:
            kind, label, b2 = case.curve
            # AUTO's start: its own labelled point nearest to our start point
            ref = next(sp for sp in ours_lp_hb if sp.label == label)
            ref_par = ref.p[case.free[0]]
            cands = [(abs(P.params[0] - ref_par), pt) for P, pt in found if P.kind == kind]
            if not cands:
                raise RuntimeError(f"AUTO found no {kind} to start the curve from")
            start = min(cands, key=lambda c: c[0])[1]
            stop = {2: [float(b2[0]), float(b2[1])]}
            for s in (1.0, -1.0):
                res = auto.restart(
                    func, _auto_settings(case, s * case.auto_ds, curve=True), start, icu=[1, 2],
                    jac=make_jac([1, 2]), uzstop=stop, **kw,
                )  # fmt: skip
                side.steps += sum(len(b.points) for b in res.branches)
                found += [(P, pt) for P, pt in _labelled(res, "curve", k, case.x0.size)
                          if P.kind not in ("LP", "HB", "BP")]  # fmt: skip
            found = _dedupe(found)
    except Exception as exc:  # bifpy's AutoError, TranspileError, a failed trace, ...
        side.failed = True
        side.note = f"{type(exc).__name__}: {str(exc).splitlines()[0][:160]}"
    side.wall_time = time.perf_counter() - t0
    side.points = [P for P, _ in found]
    return side


# -- comparison ----------------------------------------------------------------------------------
def match(ours: list[Point], theirs: list[Point]):
    """Pairs (ours, theirs, location difference) by kind and nearest parameters; then the
    unmatched points of each side."""
    pairs, left = [], list(theirs)
    only_ours = []
    for P in ours:
        cands = [Q for Q in left if Q.kind == P.kind and Q.where == P.where]
        if not cands:
            only_ours.append(P)
            continue
        Q = min(cands, key=lambda Q: float(np.max(np.abs(Q.params - P.params))))
        d = max(float(np.max(np.abs(Q.params - P.params))), float(np.max(np.abs(Q.x - P.x))))
        if d > 1e-3 * (1.0 + float(np.max(np.abs(P.params)))):
            only_ours.append(P)
            continue
        left.remove(Q)
        pairs.append((P, Q, d))
    return pairs, only_ours, left


def cusp_residuals(case: Case, P: Point) -> tuple[float, float, float]:
    """How well a reported cusp satisfies the cusp's defining system, computed independently of
    both codes: ``|f|``, the smallest singular value of ``f_x`` (0 on the fold) and
    ``|w^T B(v, v)|`` (0 at the cusp), with ``v``, ``w`` the right and left singular vectors of
    ``f_x`` for that value (unit length) and ``B(v, v)`` by a central difference of ``f_x``
    along ``v`` (step 1e-5 times the state scale)."""
    p = np.array(case.p0, dtype=float)
    p[list(case.free)] = P.params
    x = P.x
    A = np.asarray(case.jac(x, p))
    U, S, Vt = np.linalg.svd(A)
    v, w = Vt[-1], U[:, -1]
    h = 1e-5 * max(1.0, float(np.max(np.abs(x))))
    Bvv = (np.asarray(case.jac(x + h * v, p)) - np.asarray(case.jac(x - h * v, p))) @ v / (2 * h)
    return float(np.linalg.norm(case.f(x, p))), float(S[-1]), float(abs(w @ Bvv))


def _cusp_system(case: Case, b: np.ndarray, c: np.ndarray):
    """The cusp's defining system ``G(z) = (f(x, p), g(x, p), wᵀB(v, v)/(|w||v|²))`` in
    ``z = (x, free parameters)``, written here independently of both codes: ``g`` and the null
    vectors from the bordered matrix ``[[f_x, b], [cᵀ, 0]]`` (``g = 0`` exactly where ``f_x`` is
    singular; ``b``, ``c`` fixed), ``B(v, v)`` by a Richardson-extrapolated central difference of
    the (analytic) Jacobian along ``v`` (error O(h⁴))."""
    n = case.x0.size
    free = list(case.free)

    def split(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.array(case.p0, dtype=float)
        p[free] = z[n:]
        return z[:n], p

    def G(z: np.ndarray) -> np.ndarray:
        x, p = split(z)
        A = np.asarray(case.jac(x, p), dtype=float)
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n], M[n, :n] = A, b, c
        e = np.zeros(n + 1)
        e[n] = 1.0
        vg = np.linalg.solve(M, e)
        w = np.linalg.solve(M.T, e)[:n]
        v = vg[:n]
        h = 1e-3 * (1.0 + float(np.max(np.abs(x)))) / float(np.linalg.norm(v))

        def dj(k: float) -> np.ndarray:
            return (np.asarray(case.jac(x + k * v, p)) - np.asarray(case.jac(x - k * v, p))) @ v

        Bvv = (8.0 * dj(h / 2) - dj(h)) / (6.0 * h)  # (4 D(h/2) - D(h)) / 3, D(k) = dj(k)/(2k)
        cusp = float(w @ Bvv) / (float(np.linalg.norm(w)) * float(np.linalg.norm(v)) ** 2)
        return np.concatenate([np.asarray(case.f(x, p), dtype=float), [vg[n], cusp]])

    return G, split


def refine_cusp(case: Case, P: Point, max_iter: int = 30) -> tuple[Point, int, float]:
    """Newton on :func:`_cusp_system` from the point ``P`` (either code's CP); returns the
    refined point, the number of iterations and the last relative correction. The Newton
    matrix is a central difference of ``G`` (step 1e-6 of each unknown's scale); it stops when
    the correction is below 1e-12 of the unknowns' scale (the rounding level of the difference
    quotient for B in ``G``)."""
    n = case.x0.size
    p = np.array(case.p0, dtype=float)
    p[list(case.free)] = P.params
    U, _, Vt = np.linalg.svd(np.asarray(case.jac(P.x, p), dtype=float))
    G, _ = _cusp_system(case, U[:, -1], Vt[-1])
    z = np.concatenate([P.x, P.params]).astype(float)
    step = math.inf
    its = 0
    for its in range(1, max_iter + 1):  # noqa: B007 (its is the count returned)
        g0 = G(z)
        J = np.empty((z.size, z.size))
        for i in range(z.size):
            hi = 1e-6 * (1.0 + abs(z[i]))
            e = np.zeros(z.size)
            e[i] = hi
            J[:, i] = (G(z + e) - G(z - e)) / (2.0 * hi)
        dz = np.linalg.solve(J, -g0)
        z = z + dz
        step = float(np.max(np.abs(dz))) / (1.0 + float(np.max(np.abs(z))))
        if step < 1e-12:
            break
    return Point(P.kind, z[n:].copy(), z[:n].copy(), P.where), its, step


def _fmt(P: Point) -> str:
    return f"{P.kind}@(" + ", ".join(f"{v:.10g}" for v in P.params) + ")"


# -- the problems --------------------------------------------------------------------------------
def small_cases() -> list[Case]:
    """The problems of shared/design/benchmarks.md."""
    cases = []
    # Bratu N = 50 (dense Jacobian for both codes: bifpy's callbacks take dense arrays)
    N = 50
    h = 1.0 / (N + 1)

    def bratu(u, p):
        up = np.concatenate([[0.0], u, [0.0]])
        return (up[2:] - 2.0 * up[1:-1] + up[:-2]) / h**2 + p[0] * np.exp(u)

    def bratu_j(u, p):
        J = np.diag(-2.0 / h**2 + p[0] * np.exp(u))
        i = np.arange(N - 1)
        J[i, i + 1] = J[i + 1, i] = 1.0 / h**2
        return J

    cases.append(Case("Bratu N=50", bratu, bratu_j, lambda u, p: np.exp(u)[:, None],
                      np.zeros(N), np.array([0.0]), (0,), (0.0, 4.0), _settings(ds_max=0.3),
                      direction="forward", auto_dsmax=0.3, state_max=3.0,
                      auto_a1=15.0))  # fmt: skip

    # Lorenz: trivial branch (BP at r = 1) and C+ (HB at r = 470/19)
    def lorenz(x, p):
        r, b, s = p
        return np.array([s * (x[1] - x[0]), r * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - b * x[2]])

    def lorenz_j(x, p):
        r, b, s = p
        return np.array([[-s, s, 0.0], [r - x[2], -1.0, -x[0]], [x[1], x[0], -b]])

    def lorenz_p(x, p):
        return np.array([[0.0, 0.0, x[1] - x[0]], [x[0], 0.0, 0.0], [0.0, -x[2], 0.0]])

    b = 8.0 / 3.0
    cases.append(Case("Lorenz origin", lorenz, lorenz_j, lorenz_p, np.zeros(3),
                      np.array([0.5, b, 10.0]), (0,), (0.0, 2.0), _settings(ds_max=0.5),
                      direction="forward", auto_dsmax=0.5))  # fmt: skip
    c = math.sqrt(b * (2.0 - 1.0))
    cases.append(Case("Lorenz C+", lorenz, lorenz_j, lorenz_p, np.array([c, c, 1.0]),
                      np.array([2.0, b, 10.0]), (0,), (1.5, 30.0), _settings(ds_max=0.5),
                      direction="forward", auto_dsmax=0.5))  # fmt: skip

    # Brusselator, A = 1: HB at B = 2, Hopf curve B = 1 + A^2 (no codim-2 point)
    def bru(x, p):
        A, B = p
        return np.array([A - (B + 1) * x[0] + x[0] ** 2 * x[1], B * x[0] - x[0] ** 2 * x[1]])

    def bru_j(x, p):
        B = p[1]
        return np.array(
            [[-(B + 1) + 2 * x[0] * x[1], x[0] ** 2], [B - 2 * x[0] * x[1], -(x[0] ** 2)]]
        )

    def bru_p(x, p):
        return np.array([[1.0, -x[0]], [0.0, x[0]]])

    cases.append(Case("Brusselator", bru, bru_j, bru_p, np.array([1.0, 1.5]),
                      np.array([1.0, 1.5]), (1, 0), (1.0, 3.0), _settings(ds_max=0.1),
                      curve=("HB", "HB1", (0.1, 5.0)), auto_dsmax=0.1))  # fmt: skip

    # cusp: two LPs at beta2 = 1, fold curve with CP at (0, 0)
    def cusp(x, p):
        return np.array([p[0] + p[1] * x[0] - x[0] ** 3])

    def cusp_j(x, p):
        return np.array([[p[1] - 3.0 * x[0] ** 2]])

    def cusp_p(x, p):
        return np.array([[1.0, x[0]]])

    cases.append(Case("cusp", cusp, cusp_j, cusp_p, np.array([-1.0]), np.array([0.0, 1.0]),
                      (0, 1), (-1.0, 1.0), _settings(ds_max=0.05),
                      curve=("LP", "LP1", (-1.0, 2.0)), auto_dsmax=0.05))  # fmt: skip

    # Bogdanov-Takens normal form, s = -1: fold and Hopf curves through BT at (0, 0)
    def bt(x, p):
        return np.array([x[1], p[0] + p[1] * x[0] + x[0] ** 2 - x[0] * x[1]])

    def bt_j(x, p):
        return np.array([[0.0, 1.0], [p[1] + 2 * x[0] - x[1], -x[0]]])

    def bt_p(x, p):
        return np.array([[0.0, 0.0], [1.0, x[0]]])

    # start on the x < 0 branch at b1 = -0.1, b2 = -0.5: it passes HB (b1 = 0) then LP
    x_s = (0.5 - math.sqrt(0.25 + 0.4)) / 2.0
    for kind, label in (("LP", "LP1"), ("HB", "HB1")):
        cases.append(Case(f"BT {kind} curve", bt, bt_j, bt_p, np.array([x_s, 0.0]),
                          np.array([-0.1, -0.5]), (0, 1), (-0.2, 0.2), _settings(ds=0.01,
                          ds_max=0.05), curve=(kind, label, (-1.0, 1.0)),
                          auto_dsmax=0.05))  # fmt: skip
    return cases


def uav_case(name: str, params: Any, V0: float = 77.0) -> Case:
    """The steering branch at V0 in θ_l ∈ [0, 0.5] rad and the fold curve from LP1 in
    (θ_l, V0 ∈ [40, 90] m/s); p = (steer_angle, V0), the thrust re-trimmed with V0."""
    from reduced_model import GroundModel

    model = GroundModel(params.replace(V0=V0))
    trim = model.trim_straight()
    vf = model.vector_field(free=("steer_angle", "V0"))
    return Case(name, vf.f, vf.jac, vf.dfdp, np.array(trim.x), np.array([0.0, V0]), (0, 1),
                (0.0, 0.5), _settings(ds=1e-3, ds_max=0.05, max_steps=4000), direction="forward",
                curve=("LP", "LP1", (40.0, 90.0)), auto_ds=1e-3, auto_dsmax=0.05,
                auto_nmx=5000, uav=True)  # fmt: skip


# -- main ----------------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=None, help="parameter TOML file (replaces both UAV sets)")
    ap.add_argument("--only", nargs="*", default=None, help="case names to run (substrings)")
    ap.add_argument("--no-transpile", action="store_true", help="skip the transpile=True runs")
    args = ap.parse_args(argv)
    missing = missing_peer()
    if missing is not None:
        print(f"skipped: AUTO-07p comparison not run: {missing}")
        return 0

    from reduced_model import default_parameters, load_parameters, spec_parameters

    if args.params is None:
        uav = [uav_case("UAV spec params", spec_parameters()),
               uav_case("UAV default params", default_parameters())]  # fmt: skip
    else:
        uav = [uav_case(f"UAV {args.params}", load_parameters(args.params))]
    cases = uav + small_cases()
    if args.only:
        cases = [c for c in cases if any(s.lower() in c.name.lower() for s in args.only)]

    header = (f"{'problem':<20} {'ours [s]':>9} {'AUTO cb [s]':>11} {'ratio':>6} "
              f"{'AUTO tr [s]':>11} {'steps ours/AUTO':>15} {'pts ours/AUTO':>13} "
              f"{'max diff':>9} {'refined':>9}")  # fmt: skip
    rows, details = [], []
    tot = {"ours": 0.0, "auto": 0.0, "n_ours": 0, "n_auto": 0, "d": 0.0, "d_ref": 0.0,
           "dp": 0.0, "dx": 0.0}  # fmt: skip
    for case in cases:
        # warm the compiled kernels (f, f_x, f_p) outside the timings
        case.f(case.x0, case.p0), case.jac(case.x0, case.p0), case.dfdp(case.x0, case.p0)
        ours, sps = run_ours(case)
        cb = run_auto(case, sps, transpile=False)
        tr = Side(note="not run", failed=True)
        if not args.no_transpile:
            tr = run_auto(case, sps, transpile=True)
        pairs, only_o, only_a = match(ours.points, cb.points)
        details.append(f"{case.name}: ours {ours.note}; AUTO {cb.steps} pts")
        if cb.failed:
            details.append(f"  AUTO callback path failed: {cb.note}")
        if tr.failed and tr.note != "not run":
            details.append(f"  AUTO transpile=True: {tr.note}")
        dmax = dref = -math.inf
        for P, Q, d in pairs:
            dp = float(np.max(np.abs(Q.params - P.params)))
            dx = float(np.max(np.abs(Q.x - P.x)))
            details.append(f"  {_fmt(P)}  AUTO {_fmt(Q)}  parameters {dp:.2g}, state {dx:.2g}")
            d_after = d
            if P.kind == "CP":
                # AUTO places a CP at the zero of its own cusp test function, a second
                # difference of f along the null vector with a fixed step (AUTO-07p's FNCPAE);
                # both points are checked against the cusp's defining system, and AUTO's is
                # refined by Newton on that system and compared again.
                R, its, last = refine_cusp(case, Q)
                for who, X in (("ours", P), ("AUTO", Q), ("AUTO refined", R)):
                    r = cusp_residuals(case, X)
                    details.append(f"    cusp defining system at {who}: |f| {r[0]:.2g}, "
                                   f"sigma_min(f_x) {r[1]:.2g}, |w.B(v,v)| {r[2]:.2g}")  # fmt: skip
                rp = float(np.max(np.abs(R.params - P.params)))
                rx = float(np.max(np.abs(R.x - P.x)))
                d_after = max(rp, rx)
                details.append(f"    AUTO's CP refined ({its} Newton it., last correction "
                               f"{last:.1g}): to ours parameters {rp:.2g}, "
                               f"state {rx:.2g}")  # fmt: skip
            dmax, dref = max(dmax, d), max(dref, d_after)
            if case.uav:
                tot["dp"], tot["dx"] = max(tot["dp"], dp), max(tot["dx"], dx)
        for P in only_o:
            details.append(f"  only ours: {_fmt(P)} ({P.where})")
        for Q in only_a:
            details.append(f"  only AUTO: {_fmt(Q)} ({Q.where})")
        if not pairs:
            dmax = dref = math.nan
        ratio = ours.wall_time / cb.wall_time if cb.wall_time > 0 and not cb.failed else math.nan
        tr_s = (
            tr.note if tr.note == "not run" else "failed" if tr.failed else f"{tr.wall_time:11.3f}"
        )
        rows.append(f"{case.name:<20} {ours.wall_time:9.3f} {cb.wall_time:11.3f} {ratio:6.2f} "
                    f"{tr_s:>11} {ours.steps:>7}/{cb.steps:<7} "
                    f"{len(ours.points):>6}/{len(cb.points):<6} {dmax:9.2g} "
                    f"{dref:9.2g}")  # fmt: skip
        if case.uav:
            tot["ours"] += ours.wall_time
            tot["auto"] += cb.wall_time
            tot["n_ours"] += len(ours.points)
            tot["n_auto"] += len(cb.points)
            if only_o or only_a or cb.failed or not pairs:
                tot["d"] = tot["d_ref"] = math.inf  # an unmatched point: no common location
            else:
                tot["d"], tot["d_ref"] = max(tot["d"], dmax), max(tot["d_ref"], dref)
    print(header)
    print("-" * len(header))
    print("\n".join(rows))
    print("\nspecial points (free parameters; ours then AUTO's nearest of the same kind):")
    print("\n".join(details))
    ratio = tot["ours"] / tot["auto"] if tot["auto"] > 0 else math.nan
    if not any(c.uav for c in cases):  # --only without a UAV case: no UAV figures
        tot.update(d=math.nan, d_ref=math.nan, dp=math.nan, dx=math.nan)
    print(
        f"tolerances, both codes: corrector {_TOL:g}, special-point location {_TOL:g} in at "
        f"most {_MAX_IT} iterations; AUTO's points read back from its text output (about 11 "
        "digits)"
    )
    print(f"UAV: largest difference in the free parameters {tot['dp']:.2g}, in the state "
          f"{tot['dx']:.2g}; as AUTO reports them: {tot['d']:.2g}")  # fmt: skip
    print(
        f"UAV: after Newton refinement of AUTO's CP on the cusp's defining system: "
        f"{tot['d_ref']:.2g}"
    )
    print(f"time ratio ours/AUTO: {ratio:.2f}, special points: {tot['n_ours']} ours / "
          f"{tot['n_auto']} AUTO, max location difference: {tot['d_ref']:.2g}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
