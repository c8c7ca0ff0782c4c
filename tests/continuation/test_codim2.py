"""Two-parameter fold and Hopf curves and their codimension-2 points, against closed forms.

References (benchmarks.md and closed forms derived in the docstrings of the fixtures): the cusp
and Bogdanov-Takens normal forms, the Brusselator Hopf curve, a Bautin normal form seen through
a nonlinear change of coordinates, and decoupled products that put a zero-Hopf and a double-Hopf
point at known places. Every curve goes through :func:`assert_curve_consistent`.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from test_normal_forms import bautin, bautin3, bautin_jac, brusselator, brusselator_jac, warped

from continuation import assert_branch_consistent, continue_equilibria
from continuation._codim2 import Curve, continue_fold, continue_hopf
from continuation._problem import Problem
from continuation._results import SpecialPoint
from continuation._settings import Settings
from continuation._status import ContinuationError, Status

SETTINGS = Settings(ds=0.01, ds_max=0.1)
CODIM2 = {"CP", "BT", "ZH", "GH", "HH"}


def assert_curve_consistent(curve: Curve, *, atol: float = 1e-8, eig_tol: float = 1e-6) -> None:
    """Invariants every computed curve must satisfy (C1's checker plus curve-specific ones)."""
    assert_branch_consistent(curve, tol=atol)
    k = len(curve)
    assert k >= 2, curve.message
    n = curve.problem.n
    assert curve.x.shape == (k, n) and curve.p.shape == (k, curve.problem.m)
    assert curve.eigenvalues.shape == (k, n)
    assert np.all(np.diff(curve.arclength) > 0)
    for arr in (curve.x, curve.p, curve.arclength, curve.eigenvalues):
        assert not arr.flags.writeable
    i, j = curve.params
    lo_i, hi_i = curve.bounds[0]
    lo_j, hi_j = curve.bounds[1]
    scale = 1e-12 * (1 + np.abs(curve.p))
    assert np.all(curve.p[:, i] >= lo_i - scale[:, i]) and np.all(
        curve.p[:, i] <= hi_i + scale[:, i]
    )
    assert np.all(curve.p[:, j] >= lo_j - scale[:, j]) and np.all(
        curve.p[:, j] <= hi_j + scale[:, j]
    )
    others = [c for c in range(curve.problem.m) if c not in curve.params]
    assert np.all(curve.p[:, others] == curve.p[0, others])
    for x, p, ev in zip(curve.x, curve.p, curve.eigenvalues, strict=True):
        assert np.max(np.abs(curve.problem.rhs(x, p))) < atol
        scale_ev = max(1.0, float(np.max(np.abs(ev))))
        if curve.kind == "LP":
            assert np.min(np.abs(ev)) < eig_tol * scale_ev  # a zero eigenvalue
    if curve.kind == "HB":
        hopf = curve.kappa > 0
        for ev, kappa in zip(curve.eigenvalues, curve.kappa, strict=True):
            # a pair with lambda^2 = -kappa: ±i omega, or ±sqrt(-kappa) at a neutral saddle
            assert np.sort(np.abs(ev**2 + kappa))[1] < eig_tol * max(1.0, abs(kappa))
        assert np.allclose(curve.omega[hopf] ** 2, curve.kappa[hopf], rtol=1e-12)
        assert np.all(np.isfinite(curve.l1[hopf])) and np.all(np.isnan(curve.l1[~hopf]))
    kinds = [s.kind for s in curve.special_points]
    assert kinds[0] == "EP" and kinds[-1] == "EP" and kinds.count("EP") == 2
    for s in curve.special_points[1:-1]:
        assert s.kind in CODIM2
        assert s.converged, s
        lo, hi = s.bracket
        assert curve.arclength[s.index] == lo and curve.arclength[s.index + 1] == hi
        assert np.max(np.abs(curve.problem.rhs(s.x, s.p))) < atol
    labels = [s.label for s in curve.special_points]
    assert len(set(labels)) == len(labels)
    json.dumps(curve.to_dict())


def interior(curve: Curve) -> list[SpecialPoint]:
    return list(curve.special_points[1:-1])


# -- cusp ---------------------------------------------------------------------------------------
def cusp(x, p):
    return np.array([p[0] + p[1] * x[0] - x[0] ** 3])


def cusp_jac(x, p):
    return np.array([[p[1] - 3 * x[0] ** 2]])


@pytest.mark.parametrize("direction", ["both", "forward", "backward"])
@pytest.mark.parametrize("perturb", [0.0, 2e-3])
def test_cusp_fold_curve(direction, perturb):
    """Fold curve b1 = ∓(2/(3√3)) b2^(3/2) through the cusp (0, 0) with c = -1."""
    x0 = -1 / np.sqrt(3) + perturb
    p0 = [2 / (3 * np.sqrt(3)) + perturb, 1.0 - perturb]
    prob = Problem(cusp, [x0], p0, jac=cusp_jac)
    lp = SpecialPoint("LP", 0, [x0], p0, converged=False)
    curve = continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 1.5)], SETTINGS, direction=direction)
    assert_curve_consistent(curve, atol=1e-10)
    b1, b2, x = curve.p[:, 0], curve.p[:, 1], curve.x[:, 0]
    # Exact fold curve, parametrised by the state: b2 = 3 x^2, b1 = -2 x^3 (|b1| = 2/(3√3) b2^1.5).
    assert np.max(np.abs(b2 - 3 * x**2)) < 1e-8
    assert np.max(np.abs(b1 + 2 * x**3)) < 1e-8
    assert np.max(np.abs(b1**2 - 4 / 27 * b2**3)) < 1e-8
    pts = interior(curve)
    if direction == "forward":  # from x < 0 with b2 increasing: away from the cusp
        assert curve.p[-1, 1] == pytest.approx(1.5) and pts == []
        return
    assert [s.kind for s in pts] == ["CP"]  # no spurious extra fold or BT at the cusp
    cp = pts[0]
    assert np.max(np.abs(cp.p[:2])) < 1e-6 and abs(cp.x[0]) < 1e-6
    assert cp.data["c"] == pytest.approx(-1.0, abs=1e-6)
    assert curve.status is Status.REACHED_BOUND


# -- Bogdanov-Takens ------------------------------------------------------------------------------
def bt(x, p):
    b1, b2, s = p
    return np.array([x[1], b1 + b2 * x[0] + x[0] ** 2 + s * x[0] * x[1]])


def bt_jac(x, p):
    _, b2, s = p
    return np.array([[0.0, 1.0], [b2 + 2 * x[0] + s * x[1], s * x[0]]])


def check_bt(point: SpecialPoint, s: float) -> None:
    assert point.kind == "BT" and point.converged
    assert np.max(np.abs(point.p[:2])) < 1e-6 and np.max(np.abs(point.x)) < 1e-6
    a, b = point.data["a"], point.data["b"]
    assert abs(abs(a) - 1) < 1e-6 and abs(abs(b) - 1) < 1e-6 and abs(a * b - s) < 1e-6


@pytest.mark.parametrize("with_jac", [True, False])
@pytest.mark.parametrize("s", [1.0, -1.0])
def test_bt_fold_curve(s, with_jac):
    b2 = -0.6
    x0, p0 = [-b2 / 2 + 1e-3, 1e-3], [b2**2 / 4 - 1e-3, b2, s]  # perturbed start
    prob = Problem(bt, x0, p0, jac=bt_jac if with_jac else None)
    curve = continue_fold(
        prob, SpecialPoint("LP", 0, x0, p0, False), (0, 1), [(-1, 1), (-1, 1)], SETTINGS
    )
    assert_curve_consistent(curve)
    b1, b2s = curve.p[:, 0], curve.p[:, 1]
    assert np.max(np.abs(b1 - b2s**2 / 4)) < 1e-8
    assert np.max(np.abs(curve.x[:, 0] + b2s / 2)) < 1e-8 and np.max(np.abs(curve.x[:, 1])) < 1e-8
    assert b2s.min() == pytest.approx(-1.0) and b2s.max() == pytest.approx(1.0)
    pts = interior(curve)
    assert [p.kind for p in pts] == ["BT"]  # detected on the fold curve too
    check_bt(pts[0], s)


@pytest.mark.parametrize("with_jac", [True, False])
@pytest.mark.parametrize("s", [1.0, -1.0])
def test_bt_hopf_curve(s, with_jac):
    b2 = -0.5
    x0, p0 = [1e-3, -1e-3], [2e-3, b2, s]
    prob = Problem(bt, x0, p0, jac=bt_jac if with_jac else None)
    hb = SpecialPoint("HB", 0, x0, p0, False, data={"omega": np.sqrt(-b2) * 1.01})
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-1, 0.5)], SETTINGS)
    assert_curve_consistent(curve)
    assert np.max(np.abs(curve.p[:, 0])) < 1e-8 and np.max(np.abs(curve.x)) < 1e-8
    hopf = curve.kappa > 0
    assert np.all(hopf == (curve.p[:, 1] < 0))
    assert np.max(np.abs(curve.omega[hopf] - np.sqrt(-curve.p[hopf, 1]))) < 1e-8
    assert np.all(np.sign(curve.l1[hopf]) == s)
    # Beyond BT the curve is a neutral saddle: kappa = -b2.
    assert np.max(np.abs(curve.kappa + curve.p[:, 1])) < 1e-8
    pts = interior(curve)
    assert [p.kind for p in pts] == ["BT"]  # and no spurious LP or GH along the curve
    check_bt(pts[0], s)


# -- Brusselator --------------------------------------------------------------------------------
@pytest.mark.parametrize("with_jac", [True, False])
def test_brusselator_hopf_curve_has_no_codim2_point(with_jac):
    A = 1.3
    x0, p0 = [A, (1 + A * A) / A], [A, 1 + A * A]
    prob = Problem(brusselator, x0, p0, jac=brusselator_jac if with_jac else None)
    hb = SpecialPoint("HB", 0, x0, p0, True, data={"omega": A})
    curve = continue_hopf(
        prob, hb, (0, 1), [(0.1, 5.0), (0.0, 30.0)], Settings(ds=0.01, ds_max=0.5)
    )
    assert_curve_consistent(curve)
    A_, B_ = curve.p[:, 0], curve.p[:, 1]
    assert np.max(np.abs(B_ - 1 - A_**2)) < 1e-7
    assert np.max(np.abs(curve.omega - A_)) < 1e-7
    l1_ref = -(A_**2 + 2) / (2 * A_ * (2 * A_**2 + 1))
    assert np.max(np.abs(curve.l1 - l1_ref) / np.abs(l1_ref)) < 1e-6
    assert A_.min() == pytest.approx(0.1, abs=1e-12) and A_.max() == pytest.approx(5.0, abs=1e-12)
    assert interior(curve) == []  # negative test: no codimension-2 point for A in (0.1, 5)
    assert curve.status is Status.REACHED_BOUND


# -- Bautin (generalised Hopf) --------------------------------------------------------------------
@pytest.mark.parametrize("s", [-1.0, 1.0])
def test_bautin_gh_point_warped(s):
    """r' = r (b1 + b2 r^2 + s r^4), theta' = w + g r^2, warped into R^3 (no analytic Jacobian).

    Hopf curve b1 = 0; l1 = 2 b2 / w along it; GH at b2 = 0 with l2 = 4 s / w.
    """
    omega = 1.2
    p0 = [0.0, 0.3, s, omega, 0.5]
    prob = Problem(warped(bautin3), np.zeros(3), p0)
    hb = SpecialPoint("HB", 0, np.zeros(3), p0, True)
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-0.5, 0.5)], Settings(ds=0.01, ds_max=0.5))
    assert_curve_consistent(curve)
    assert np.max(np.abs(curve.p[:, 0])) < 1e-8
    assert np.max(np.abs(curve.omega - omega)) < 1e-8
    assert np.max(np.abs(curve.l1 - 2 * curve.p[:, 1] / omega)) < 1e-6
    pts = interior(curve)
    assert [p.kind for p in pts] == ["GH"]
    gh = pts[0]
    assert abs(gh.p[1]) < 1e-6 and abs(gh.p[0]) < 1e-8
    assert gh.data["omega"] == pytest.approx(omega, rel=1e-8)
    # Measured 2e-5 relative here (fifth derivatives of a strongly warped field, see
    # _normal_forms); 1e-4 is the stated accuracy for this field.
    assert gh.data["l2"] == pytest.approx(4 * s / omega, rel=1e-4)


def test_bautin_gh_point_analytic_jacobian():
    omega, s = 0.8, -2.0
    p0 = [0.0, -0.2, s, omega, -0.3]
    prob = Problem(bautin, np.zeros(2), p0, jac=bautin_jac)
    curve = continue_hopf(
        prob, SpecialPoint("HB", 0, np.zeros(2), p0, True), (0, 1), [(-1, 1), (-0.4, 0.4)], SETTINGS
    )
    assert_curve_consistent(curve)
    (gh,) = interior(curve)
    assert gh.kind == "GH" and abs(gh.p[1]) < 1e-8
    assert gh.data["l2"] == pytest.approx(4 * s / omega, rel=1e-6)


# -- zero-Hopf and double-Hopf --------------------------------------------------------------------
def zero_hopf(z, p):
    """x' = b1 - x^2 and a Hopf oscillator (w = 1.5) with mu = b2 + x.

    Fold curve: b1 = 0, x = 0, ZH at b2 = 0. Hopf curve: mu = 0 on x = ±sqrt(b1), i.e.
    (b1, b2) = (x^2, -x), ZH at (0, 0) where it touches the fold curve.
    """
    x, u, v = z
    b1, b2 = p
    mu, r2 = b2 + x, u * u + v * v
    return np.array([b1 - x * x, mu * u - 1.5 * v - u * r2, 1.5 * u + mu * v - v * r2])


def double_hopf(z, p):
    """Two Hopf oscillators, w1 = 1 (mu = b1) and w2 = sqrt(2) (mu = b2): HH at (0, 0)."""
    u1, v1, u2, v2 = z
    b1, b2 = p
    r1, r2, w2 = u1 * u1 + v1 * v1, u2 * u2 + v2 * v2, np.sqrt(2.0)
    return np.array(
        [
            b1 * u1 - v1 - u1 * r1,
            u1 + b1 * v1 - v1 * r1,
            b2 * u2 - w2 * v2 - u2 * r2,
            w2 * u2 + b2 * v2 - v2 * r2,
        ]
    )


def test_zero_hopf_on_fold_curve():
    prob = Problem(zero_hopf, [0.0, 0.0, 0.0], [0.0, -0.3])
    lp = SpecialPoint("LP", 0, [1e-3, 0.0, 0.0], [1e-3, -0.3], False)
    curve = continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 1)], SETTINGS)
    assert_curve_consistent(curve)
    assert np.max(np.abs(curve.p[:, 0])) < 1e-8 and np.max(np.abs(curve.x)) < 1e-8
    pts = interior(curve)
    assert [p.kind for p in pts] == ["ZH"]  # not BT, not HH
    assert abs(pts[0].p[1]) < 1e-6 and pts[0].data["omega"] == pytest.approx(1.5, rel=1e-8)
    assert pts[0].unstable_change in ((0, 2), (2, 0))


def test_zero_hopf_on_hopf_curve():
    prob = Problem(zero_hopf, [0.3, 0.0, 0.0], [0.09, -0.3])
    hb = SpecialPoint("HB", 0, [0.3, 0.0, 0.0], [0.09, -0.3], True, data={"omega": 1.5})
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-1.5, 1.5)], SETTINGS)
    assert_curve_consistent(curve)
    x = curve.x[:, 0]
    assert np.max(np.abs(curve.p[:, 0] - x**2)) < 1e-8 and np.max(np.abs(curve.p[:, 1] + x)) < 1e-8
    pts = interior(curve)
    assert [p.kind for p in pts] == ["ZH"]  # distinguished from HH and from BT
    assert np.max(np.abs(pts[0].p)) < 1e-6 and pts[0].data["omega"] == pytest.approx(1.5)


def test_double_hopf():
    prob = Problem(double_hopf, np.zeros(4), [0.0, -0.4])
    hb = SpecialPoint("HB", 0, np.zeros(4), [0.0, -0.4], True, data={"omega": 1.0})
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-1, 1)], SETTINGS)
    assert_curve_consistent(curve)
    assert np.max(np.abs(curve.p[:, 0])) < 1e-8 and np.max(np.abs(curve.omega - 1)) < 1e-8
    pts = interior(curve)
    assert [p.kind for p in pts] == ["HH"]  # AUTO reports this as ZH
    hh = pts[0]
    assert abs(hh.p[1]) < 1e-6
    assert hh.data["omega1"] == pytest.approx(1.0) and hh.data["omega2"] == pytest.approx(
        np.sqrt(2)
    )


# -- statuses, limits and input checks ------------------------------------------------------------
def test_max_steps_and_newton_failure_are_statuses():
    prob = Problem(cusp, [-1 / np.sqrt(3)], [2 / (3 * np.sqrt(3)), 1.0])
    lp = SpecialPoint("LP", 0, prob.x0, prob.p0, True)
    curve = continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 2)], SETTINGS.replace(max_steps=4))
    assert curve.status is Status.MAX_STEPS and len(curve) == 9
    assert "maximum" in curve.message

    def no_fold(x, p):  # f_x = exp(x) never vanishes: the fold system has no solution
        return np.array([p[0] + np.exp(x[0]) + p[1]])

    prob = Problem(no_fold, [0.0], [-1.0, 0.0])
    curve = continue_fold(
        prob, SpecialPoint("LP", 0, [0.0], [-1.0, 0.0], False), (0, 1), [(-5, 5), (-5, 5)]
    )
    assert curve.status is Status.NEWTON_FAILED and not curve.success and len(curve) == 0
    assert "did not converge" in curve.message


def test_field_raising_mid_curve_ends_with_status_and_keeps_points():
    # A field that raises where it is undefined (here beyond b2 = 1.3, as a physical model
    # refuses a parameter out of range) must not lose the curve: the points up to there stay
    # on the exact fold curve and the run ends with a failed status.
    def guarded(x, p):
        if p[1] > 1.3:
            raise ValueError(f"b2 = {p[1]} outside the model's range")
        return cusp(x, p)

    prob = Problem(guarded, [-1 / np.sqrt(3)], [2 / (3 * np.sqrt(3)), 1.0], jac=cusp_jac)
    lp = SpecialPoint("LP", 0, prob.x0, prob.p0, True)
    curve = continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 2)], SETTINGS, direction="forward")
    assert curve.status is Status.NEWTON_FAILED and not curve.success
    assert len(curve) > 3 and np.all(curve.p[:, 1] <= 1.3)
    assert curve.p[-1, 1] > 1.3 - 0.1  # it got close to the edge before stopping
    x = curve.x[:, 0]
    assert np.max(np.abs(curve.p[:, 1] - 3 * x**2)) < 1e-8


def test_bad_input():
    prob = Problem(cusp, [0.0], [0.0, 0.0])
    lp = SpecialPoint("LP", 0, [0.0], [0.0, 0.0], True)
    hb = SpecialPoint("HB", 0, [0.0], [0.0, 0.0], True)
    with pytest.raises(ContinuationError, match="kind 'LP'"):
        continue_fold(prob, hb, (0, 1), [(-1, 1), (-1, 1)])
    with pytest.raises(ContinuationError, match="kind 'HB'"):
        continue_hopf(prob, lp, (0, 1), [(-1, 1), (-1, 1)])
    with pytest.raises(ContinuationError, match="lo < hi"):
        continue_fold(prob, lp, (0, 1), [(1, -1), (-1, 1)])
    with pytest.raises(ContinuationError, match="outside its bounds"):
        continue_fold(prob, lp, (0, 1), [(0.5, 1), (-1, 1)])
    with pytest.raises(ContinuationError, match="two different"):
        continue_fold(prob, lp, (0, 0), [(-1, 1), (-1, 1)])
    with pytest.raises(ContinuationError, match="direction"):
        continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 1)], direction="up")
    with pytest.raises(ContinuationError, match="unknown parameter"):
        continue_fold(prob, lp, ("p0", "nope"), [(-1, 1), (-1, 1)])


# -- from a one-parameter branch ------------------------------------------------------------------
def test_curves_from_equilibrium_branch_special_points():
    """LP and HB points found by continue_equilibria start the two-parameter curves."""
    prob = Problem(bt, [0.4, 0.0], [-0.3, -0.5, -1.0], jac=bt_jac)
    branch = continue_equilibria(prob, 0, (-0.3, 0.5), SETTINGS)
    (lp,) = branch.points("LP")
    (hb,) = branch.points("HB")
    fold = continue_fold(prob, lp, (0, 1), [(-1, 1), (-1, 1)], SETTINGS)
    hopf = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-1, 0.5)], SETTINGS)
    for curve in (fold, hopf):
        assert_curve_consistent(curve)
        (point,) = interior(curve)
        check_bt(point, -1.0)
    assert np.max(np.abs(fold.p[:, 0] - fold.p[:, 1] ** 2 / 4)) < 1e-8
    assert np.max(np.abs(hopf.p[:, 0])) < 1e-8
    # The curve passes through the starting point of the branch run.
    k = hopf.start_index
    assert hopf.p[k, 1] == pytest.approx(-0.5, abs=1e-8) and hopf.omega[k] == pytest.approx(
        np.sqrt(0.5), rel=1e-8
    )


# -- stiff 12-state embeddings -----------------------------------------------------------------
def stiff_embedding(core, core_jac, n_core: int, seed: int = 7):
    """A core field plus ``12 - n_core`` fast stable modes (rates 1e2..1e4) driven by the core,
    all mixed by a random rotation: ``x = Q (y_core, z)``.

    The fast modes do not feed back into the core, so the fold/Hopf curves and the normal-form
    coefficients are those of the core (the adjoint vectors have no fast component), while the
    Jacobian has norm ~1e4 and every state component is coupled.
    """
    rng = np.random.default_rng(seed)
    n = 12
    Q = np.linalg.qr(rng.normal(size=(n, n)))[0]
    lam = np.geomspace(1e2, 1e4, n - n_core)
    c = rng.normal(size=n - n_core)
    d = rng.normal(size=n - n_core)

    def g(y, p):
        yc, z = y[:n_core], y[n_core:]
        return np.concatenate([core(yc, p), -lam * z + c * (yc[0] - p[0]) ** 2 + d * z * z])

    def gj(y, p):
        yc, z = y[:n_core], y[n_core:]
        J = np.zeros((n, n))
        J[:n_core, :n_core] = core_jac(yc, p)
        J[n_core:, 0] = 2 * c * (yc[0] - p[0])
        J[n_core:, n_core:] = np.diag(-lam + 2 * d * z)
        return J

    def f(x, p):
        return Q @ g(Q.T @ x, p)

    def jac(x, p):
        return Q @ gj(Q.T @ x, p) @ Q.T

    return f, jac, Q


@pytest.mark.parametrize("with_jac", [True, False])
def test_stiff_12_state_hopf_curve(with_jac):
    f, jac, Q = stiff_embedding(brusselator, brusselator_jac, 2)
    y0 = np.zeros(12)
    y0[:2] = [1.0, 2.0]
    prob = Problem(f, Q @ y0, [1.0, 2.0], jac=jac if with_jac else None)
    curve = continue_hopf(
        prob,
        SpecialPoint("HB", 0, Q @ y0, [1.0, 2.0], True),
        (0, 1),
        [(0.5, 2.0), (0.0, 30.0)],
        Settings(ds=0.01, ds_max=0.5),
    )
    # Eigenvalues of a finite-difference Jacobian of norm 1e4 carry errors ~1e-6.
    assert_curve_consistent(curve, eig_tol=1e-6 if with_jac else 2e-5)
    A_, B_ = curve.p[:, 0], curve.p[:, 1]
    # The minimally augmented Hopf system uses A^2: its accuracy is ~eps |A|^2 / omega, here
    # |A| ~ 1e4 (measured 1.6e-8 on B, 6e-9 on l1).
    assert np.max(np.abs(B_ - 1 - A_**2)) < 1e-7
    l1_ref = -(A_**2 + 2) / (2 * A_ * (2 * A_**2 + 1))
    assert np.max(np.abs(curve.l1 - l1_ref)) < 1e-7
    assert interior(curve) == []


def test_stiff_12_state_fold_curve_with_cusp():
    f, jac, Q = stiff_embedding(cusp, cusp_jac, 1)
    x0 = np.zeros(12)
    x0[0] = -1 / np.sqrt(3)
    p0 = [2 / (3 * np.sqrt(3)), 1.0]
    # The fast modes are driven by (x - p0)^2: their equilibrium is not zero; start near it.
    prob = Problem(f, Q @ x0, p0, jac=jac)
    curve = continue_fold(
        prob, SpecialPoint("LP", 0, Q @ x0, p0, False), (0, 1), [(-1, 1), (-1, 1.5)], SETTINGS
    )
    assert_curve_consistent(curve)
    core = curve.x @ Q[:, 0]
    assert np.max(np.abs(curve.p[:, 1] - 3 * core**2)) < 1e-8
    assert np.max(np.abs(curve.p[:, 0] + 2 * core**3)) < 1e-8
    (cp,) = interior(curve)
    assert cp.kind == "CP" and np.max(np.abs(cp.p)) < 1e-6
    assert cp.data["c"] == pytest.approx(-1.0, abs=1e-6)


def test_lorenz_hopf_curve_in_r_sigma():
    """Hopf curve of C± in (sigma, r): r = sigma (sigma + b + 3) / (sigma - b - 1),
    omega^2 = b (r + sigma), third eigenvalue -(sigma + b + 1) (closed forms from the
    characteristic polynomial); l1 at sigma = 10 is the published value (benchmarks.md)."""
    from test_normal_forms import LORENZ_L1, lorenz, lorenz_jac

    b, r = 8 / 3, 470 / 19
    xs = np.sqrt(b * (r - 1))
    x0, p0 = [xs, xs, r - 1], [r, b, 10.0]
    prob = Problem(lorenz, x0, p0, jac=lorenz_jac, names=("r", "b", "sigma"))
    hb = SpecialPoint("HB", 0, x0, p0, True, data={"omega": np.sqrt(1760 / 19)})
    curve = continue_hopf(
        prob, hb, ("sigma", "r"), [(6.0, 20.0), (1.0, 400.0)], Settings(ds=0.05, ds_max=2.0)
    )
    assert_curve_consistent(curve)
    s, rr = curve.p[:, 2], curve.p[:, 0]
    assert np.max(np.abs(rr - s * (s + b + 3) / (s - b - 1)) / rr) < 1e-10
    assert np.max(np.abs(curve.omega**2 - b * (rr + s)) / curve.omega**2) < 1e-10
    third = curve.eigenvalues[np.arange(len(curve)), np.argmin(np.abs(curve.eigenvalues.imag), 1)]
    assert np.max(np.abs(third - (-(s + b + 1)))) < 1e-8
    assert curve.l1[curve.start_index] == pytest.approx(LORENZ_L1, rel=1e-6)
    assert np.all(curve.l1 > 0)  # subcritical all along: no GH
    assert interior(curve) == []
    assert s.min() == pytest.approx(6.0) and s.max() == pytest.approx(20.0)


def saddle_block(u, v, b2):
    """Linear block with real eigenvalues b2 ± 1: their sum crosses zero at b2 = 0 as a
    neutral saddle (±1), which is not a bifurcation (b2 = ±1, a second zero eigenvalue, is
    kept outside the bounds)."""
    return np.array([b2 * u + v, u + b2 * v])


def test_neutral_saddles_are_not_zero_hopf_or_double_hopf():
    def fold_and_saddle(z, p):
        return np.concatenate([[p[0] - z[0] ** 2], saddle_block(z[1], z[2], p[1])])

    prob = Problem(fold_and_saddle, np.zeros(3), [0.0, -0.5])
    curve = continue_fold(
        prob, SpecialPoint("LP", 0, np.zeros(3), [0.0, -0.5], True), (0, 1), [(-1, 1), (-0.8, 0.8)]
    )
    assert_curve_consistent(curve)
    assert curve.p[:, 1].min() == pytest.approx(-0.8) and curve.p[:, 1].max() == pytest.approx(0.8)
    assert interior(curve) == []  # the pair sum of the rest changes sign at b2 = 0: no ZH

    def hopf_and_saddle(z, p):
        r2 = z[0] ** 2 + z[1] ** 2
        osc = [p[0] * z[0] - z[1] - z[0] * r2, z[0] + p[0] * z[1] - z[1] * r2]
        return np.concatenate([osc, saddle_block(z[2], z[3], p[1])])

    prob = Problem(hopf_and_saddle, np.zeros(4), [0.0, -0.5])
    hb = SpecialPoint("HB", 0, np.zeros(4), [0.0, -0.5], True, data={"omega": 1.0})
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-0.8, 0.8)], SETTINGS)
    assert_curve_consistent(curve)
    assert curve.p[:, 1].min() == pytest.approx(-0.8) and curve.p[:, 1].max() == pytest.approx(0.8)
    assert interior(curve) == []  # no HH (real pair) and no ZH (det of the rest is b2^2 - 1)
