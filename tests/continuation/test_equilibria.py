"""Equilibrium branches on the problems of design/benchmarks.md (closed-form references)."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
from benchmark_problems import (
    CUSP_FOLD_BETA1,
    CUSP_FOLD_X,
    LORENZ_L1,
    LORENZ_OMEGA,
    LORENZ_R_HOPF,
    LORENZ_THIRD_EIG,
    LORENZ_X_HOPF,
    bogdanov_takens,
    brusselator,
    cusp,
    hopf_normal_form,
    lorenz,
    neutral_saddle,
)

from continuation import (
    Branch,
    ContinuationError,
    Event,
    Problem,
    Settings,
    Status,
    assert_branch_consistent,
    continue_equilibria,
    switch_branch,
)

LORENZ_B = 8.0 / 3.0


def kinds(branch: Branch) -> list[str]:
    return [sp.kind for sp in branch.special_points]


# -- Lorenz: BP of the origin, branch switching, Hopf of C± ----------------------------------
@pytest.fixture(scope="module", params=[True, False], ids=["analytic-jac", "fd-jac"])
def lorenz_branches(request) -> tuple[Branch, Branch]:
    prob = lorenz(x0=(1e-3, -2e-3, 1e-3), r=0.5, jac=request.param)  # perturbed start
    s = Settings(ds_max=0.5)
    trivial = continue_equilibria(prob, "r", (0.0, 30.0), s)
    return trivial, switch_branch(trivial, "BP1")


def test_lorenz_trivial_branch_has_bp_at_r1(lorenz_branches) -> None:
    trivial, _ = lorenz_branches
    assert_branch_consistent(trivial)
    assert trivial.status is Status.REACHED_BOUND
    assert trivial.param_values[0] == 0.0 and trivial.param_values[-1] == 30.0
    assert kinds(trivial) == ["EP", "BP", "EP"]
    bp = trivial.points("BP")[0]
    assert bp.converged and bp.label == "BP1"
    assert abs(bp.p[0] - 1.0) < 1e-7
    np.testing.assert_allclose(bp.x, 0.0, atol=1e-7)
    assert bp.unstable_change == (0, 1)
    # The start was corrected onto the origin; the whole branch is x = 0.
    np.testing.assert_allclose(trivial.x, 0.0, atol=1e-10)
    assert trivial.nfev > 0 and 0 < trivial.njev <= 10 * len(trivial)


def test_lorenz_switch_to_c_pm_and_hopf(lorenz_branches) -> None:
    _, cbranch = lorenz_branches
    assert_branch_consistent(cbranch)
    assert cbranch.status is Status.REACHED_BOUND
    r = cbranch.param_values
    x, y, z = cbranch.x.T
    # C± = (±sqrt(b (r - 1)), ±sqrt(b (r - 1)), r - 1) at every computed point.
    np.testing.assert_allclose(z, r - 1.0, atol=1e-8)
    np.testing.assert_allclose(x, y, atol=1e-8)
    np.testing.assert_allclose(x**2, LORENZ_B * (r - 1.0), atol=1e-7)
    assert x.min() < -8.0 and x.max() > 8.0  # both C- and C+ up to r = 30
    hbs = cbranch.points("HB")
    assert len(hbs) == 2 and {np.sign(h.x[0]) for h in hbs} == {-1.0, 1.0}
    for hb in hbs:
        assert hb.converged
        assert abs(hb.p[0] - LORENZ_R_HOPF) < 1e-7
        np.testing.assert_allclose(np.abs(hb.x[:2]), LORENZ_X_HOPF, atol=1e-7)
        assert abs(hb.x[2] - (LORENZ_R_HOPF - 1.0)) < 1e-7
        assert abs(hb.data["omega"] - LORENZ_OMEGA) < 1e-8 * LORENZ_OMEGA
        real = hb.eigenvalues[np.abs(hb.eigenvalues.imag) < 1e-6]
        assert real.size == 1 and abs(real[0].real - LORENZ_THIRD_EIG) < 1e-7
        assert hb.data["l1"] > 0  # subcritical
        # l1 (~2.7e-4) is a small difference of O(1) terms: the finite-difference multilinear
        # forms give ~1e-6 relative accuracy from the Jacobian, ~1e-5 from f alone.
        rel = 1e-6 if cbranch.problem.jac is not None else 1e-5
        assert hb.data["l1"] == pytest.approx(LORENZ_L1, rel=rel)
        # MATCONT normalisation of the eigenvectors at the located point
        q, pv, w = hb.data["q"], hb.data["pvec"], hb.data["omega"]
        A = cbranch.problem.jac_x_dense(hb.x, hb.p) if cbranch.problem.jac else None
        if A is not None:
            np.testing.assert_allclose(A @ q, 1j * w * q, atol=1e-8)
            np.testing.assert_allclose(A.T @ pv, -1j * w * pv, atol=1e-8)
        assert np.vdot(q, q).real == pytest.approx(1.0, abs=1e-12)
        assert np.vdot(pv, q) == pytest.approx(1.0, abs=1e-10)
    # The branch passes through the branch point again (a pitchfork: counts 0 -> 0).
    bps = cbranch.points("BP")
    assert len(bps) == 1 and abs(bps[0].p[0] - 1.0) < 1e-7
    assert not cbranch.points("LP")  # the turn at the pitchfork is not a fold
    # Stable between the pitchfork and the Hopf points, 2 unstable beyond.
    assert np.all(cbranch.stable[(r > 1.01) & (r < LORENZ_R_HOPF - 0.01)])
    assert np.all(cbranch.n_unstable[r > LORENZ_R_HOPF + 0.01] == 2)


@pytest.mark.parametrize("direction", ["forward", "backward"])
def test_lorenz_single_direction(direction: str) -> None:
    br = continue_equilibria(lorenz(r=0.5), 0, (0.0, 2.0), Settings(ds_max=0.2), direction)
    assert_branch_consistent(br)
    assert br.start_index == 0
    assert br.param_values[0] == 0.5
    assert br.param_values[-1] == (2.0 if direction == "forward" else 0.0)
    assert len(br.points("BP")) == (1 if direction == "forward" else 0)


# -- Brusselator: supercritical Hopf ---------------------------------------------------------
@pytest.mark.parametrize("jac", [True, False], ids=["analytic-jac", "fd-jac"])
@pytest.mark.parametrize("direction", ["both", "forward", "backward"])
def test_brusselator_hopf(jac: bool, direction: str) -> None:
    B0 = 1.0 if direction != "backward" else 3.0
    prob = brusselator(1.0, B0, x0=(1.05, B0 + 0.1), jac=jac)  # perturbed start
    br = continue_equilibria(prob, "B", (0.5, 3.0), Settings(ds_max=0.2), direction)
    assert_branch_consistent(br)
    np.testing.assert_allclose(br.x[:, 0], 1.0, atol=1e-10)
    np.testing.assert_allclose(br.x[:, 1], br.param_values, atol=1e-10)
    (hb,) = br.points("HB")
    assert hb.converged
    assert abs(hb.p[1] - 2.0) < 1e-8  # B = 1 + A^2
    assert abs(hb.data["omega"] - 1.0) < 1e-8  # omega = A
    assert abs(hb.data["l1"] - (-0.5)) < 1e-4  # -(A^2 + 2) / (2A(2A^2 + 1))
    assert hb.unstable_change == ((0, 2) if br.param_values[-1] > 2 else (2, 0))
    assert set(kinds(br)) == {"EP", "HB"}


# -- normal forms ------------------------------------------------------------------------------
def test_cusp_two_folds() -> None:
    prob = cusp(x0=-1.25, beta1=-1.0)  # perturbed: the equilibrium is near -1.3247
    br = continue_equilibria(prob, "beta1", (-1.0, 1.0), Settings(ds_max=0.1))
    assert_branch_consistent(br)
    lps = br.points("LP")
    assert [lp.label for lp in lps] == ["LP1", "LP2"]
    for lp in lps:
        assert lp.converged
        assert abs(abs(lp.p[0]) - CUSP_FOLD_BETA1) < 1e-10
        assert abs(lp.x[0] + np.sign(lp.p[0]) * CUSP_FOLD_X) < 1e-8
        assert abs(np.abs(lp.eigenvalues[0])) < 1e-8  # one real eigenvalue crosses zero
        # fold coefficient a = <p, B(q, q)> / 2 = -3 x for q = p = 1
        assert lp.data["a"] == pytest.approx(-3.0 * lp.x[0], rel=1e-6)
    assert sorted(lp.unstable_change for lp in lps) == [(0, 1), (1, 0)]
    # S-shaped branch: the parameter goes up, back down between the folds, then up again
    assert br.param_values[-1] == 1.0 and br.param_values[0] == -1.0


@pytest.mark.parametrize("s", [1.0, -1.0])
@pytest.mark.parametrize("beta2", [-1.0, -0.36])
def test_bogdanov_takens_fold_and_hopf(s: float, beta2: float) -> None:
    # Equilibria of x' = y, y' = beta1 + beta2 x + x^2 + s x y along beta1.
    prob = bogdanov_takens(s, x0=(-1.1 * beta2 + 0.05, 0.01), beta1=-0.1, beta2=beta2)
    br = continue_equilibria(prob, "beta1", (-1.0, 1.0), Settings(ds_max=0.1))
    assert_branch_consistent(br)
    (lp,) = br.points("LP")
    assert abs(lp.p[0] - beta2**2 / 4.0) < 1e-10
    assert abs(lp.x[0] + beta2 / 2.0) < 1e-8
    (hb,) = br.points("HB")
    assert abs(hb.p[0]) < 1e-10 and np.max(np.abs(hb.x)) < 1e-8
    assert abs(hb.data["omega"] - np.sqrt(-beta2)) < 1e-8
    assert np.sign(hb.data["l1"]) == s


@pytest.mark.parametrize(("omega", "sigma"), [(1.0, -1.0), (2.0, -1.0), (1.0, 1.0), (2.0, 1.0)])
def test_hopf_normal_form_l1_convention(omega: float, sigma: float) -> None:
    prob = hopf_normal_form(mu=-0.5, omega=omega, sigma=sigma)
    br = continue_equilibria(prob, "mu", (-0.5, 0.5), Settings(ds_max=0.1))
    assert_branch_consistent(br)
    (hb,) = br.points("HB")
    assert abs(hb.p[0]) < 1e-10
    assert abs(hb.data["omega"] - omega) < 1e-10
    assert hb.data["l1"] == pytest.approx(2.0 * sigma / omega, rel=1e-6)


def test_neutral_saddle_is_not_hopf(caplog) -> None:
    with caplog.at_level(logging.INFO, logger="continuation._equilibria"):
        br = continue_equilibria(neutral_saddle(), "mu", (-1.0, 1.0), Settings(ds_max=0.1))
    assert_branch_consistent(br)
    assert kinds(br) == ["EP", "EP"]
    assert np.all(br.n_unstable == 1)  # a saddle throughout
    # The sum-zero test did fire (and was rejected) between the points around mu = 0.
    assert any("neutral saddle" in r.getMessage() for r in caplog.records)


# -- events, failures, results ----------------------------------------------------------------
def test_events_located_on_the_branch() -> None:
    prob = brusselator(1.0, 1.0)
    ev_y = Event(lambda x, p: x[1] - 2.5, "YHIGH")
    ev_b = Event(lambda x, p: np.sin(3.0 * p[1]), "SIN")  # zeros at B = pi/3, 2pi/3
    s = Settings(ds_max=0.2)
    br = continue_equilibria(prob, "B", (0.5, 3.0), s, events=(ev_y, ev_b))
    assert_branch_consistent(br)
    (y25,) = br.points("YHIGH")
    assert abs(y25.x[1] - 2.5) <= s.locate_tol and y25.converged
    assert abs(y25.p[1] - 2.5) < 1e-9
    sins = br.points("SIN")
    assert [p.label for p in sins] == ["SIN1", "SIN2"]
    np.testing.assert_allclose([p.p[1] for p in sins], [np.pi / 3, 2 * np.pi / 3], atol=1e-9)
    for p in sins:
        assert abs(np.sin(3 * p.p[1])) <= s.locate_tol
        assert abs(np.sin(3 * p.p[1])) == pytest.approx(abs(p.data["value"]), abs=1e-15)
    # arclength order of all special points
    order = [p.label for p in br.special_points]
    assert order == ["EP1", "SIN1", "HB1", "SIN2", "YHIGH1", "EP2"]


@pytest.mark.parametrize("failure", ["nan", "raise"])
def test_newton_failure_mid_branch_keeps_points(failure: str, caplog) -> None:
    # f becomes NaN (or raises) beyond B = 2.5: the corrector fails there, the points so far
    # are kept.
    base = brusselator(1.0, 1.0)

    def f(x, p):
        if p[1] <= 2.5:
            return base.f(x, p)
        if failure == "raise":
            raise ValueError("math domain error")
        return np.full(2, np.nan)

    prob = Problem(f, base.x0, base.p0, jac=base.jac, names=base.names)
    br = continue_equilibria(prob, "B", (0.5, 3.0), Settings(ds_max=0.2), direction="forward")
    assert_branch_consistent(br)
    assert br.status is Status.NEWTON_FAILED and not br.success
    assert "ds_min" in br.message
    assert np.all(br.param_values <= 2.5)
    assert br.param_values[-1] > 2.5 - 1e-3  # it got as close as the minimum step allows
    assert len(br.points("HB")) == 1  # the Hopf point before the failure is still found
    assert br.rejected_steps > 0
    if failure == "raise":
        assert any("f raised ValueError" in r.getMessage() for r in caplog.records)


def test_branch_is_immutable_and_exports() -> None:
    br = continue_equilibria(brusselator(1.0, 1.5), "B", (1.0, 2.5), Settings(ds_max=0.2))
    assert_branch_consistent(br)
    for name in ("x", "p", "arclength", "eigenvalues", "stable", "n_unstable", "tangents"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(br, name)[0] = 0
    with pytest.raises(AttributeError):
        br.status = Status.FAILED  # type: ignore[misc]
    assert repr(br).startswith(f"Branch({len(br)} points, B in [1, 2.5], status=REACHED_BOUND")
    assert "HB1" in repr(br)
    d = br.to_dict()
    text = json.dumps(d)  # plain Python only
    assert json.loads(text)["special_points"][1]["kind"] == "HB"
    assert d["param_name"] == "B" and len(d["x"]) == len(br)
    assert br.eigenvalues.shape == (len(br), 2) and br.eigenvalues.dtype == complex
    assert br.p.shape == (len(br), 2)
    np.testing.assert_allclose(br.p[:, 0], 1.0)
    # eigenvalues sorted by descending real part
    assert np.all(np.diff(br.eigenvalues.real, axis=1) <= 0)
    # the start point is inside and the arclength runs through it
    assert 0 < br.start_index < len(br) - 1
    assert br.param_values[br.start_index] == pytest.approx(1.5, abs=1e-12)


def test_isola_closes_with_two_folds() -> None:
    # x' = 1 - x^2 - p^2: the equilibria form the unit circle in (x, p), an isola with folds at
    # p = ±1 (x = 0); the upper half (x > 0) is stable, the lower half unstable.
    prob = Problem(lambda x, p: np.array([1.0 - x[0] ** 2 - p[0] ** 2]), [0.8], [0.6])
    steps: list[tuple[int, float]] = []
    br = continue_equilibria(
        prob, 0, (-2.0, 2.0), Settings(ds_max=0.1), progress=lambda k, pv: steps.append((k, pv))
    )
    assert_branch_consistent(br)
    assert br.status is Status.CLOSED_LOOP
    np.testing.assert_allclose(br.x[-1], br.x[0], atol=1e-14)
    np.testing.assert_allclose(br.x[:, 0] ** 2 + br.param_values**2, 1.0, atol=1e-10)
    lps = br.points("LP")
    assert len(lps) == 2
    np.testing.assert_allclose(sorted(lp.p[0] for lp in lps), [-1.0, 1.0], atol=1e-10)
    np.testing.assert_allclose([lp.x[0] for lp in lps], 0.0, atol=1e-10)
    np.testing.assert_array_equal(br.stable, br.x[:, 0] > 0)
    # the progress callback saw every accepted step, with the parameter value
    assert [k for k, _ in steps] == list(range(1, len(steps) + 1))
    assert len(steps) == len(br) - 2  # all but the start and the closing point


def test_detection_switches() -> None:
    prob = lorenz(r=0.5)
    quiet = Settings(ds_max=0.5, detect_branch_points=False, compute_eigenvalues=False)
    br = continue_equilibria(prob, "r", (0.0, 2.0), quiet)
    assert_branch_consistent(br)
    assert kinds(br) == ["EP", "EP"]
    assert np.all(np.isnan(br.eigenvalues)) and np.all(br.n_unstable == -1)
    assert not np.any(br.stable)  # unknown stability is never reported as stable
    cusp_prob = cusp(x0=-1.25, beta1=-1.0)
    no_folds = continue_equilibria(cusp_prob, 0, (-1.0, 1.0), Settings(detect_folds=False))
    assert_branch_consistent(no_folds)
    assert kinds(no_folds) == ["EP", "EP"]
    bruss = brusselator(1.0, 1.0)
    no_hopf = continue_equilibria(bruss, "B", (0.5, 3.0), Settings(ds_max=0.2, detect_hopf=False))
    assert_branch_consistent(no_hopf, check_special_changes=True)
    assert kinds(no_hopf) == ["EP", "EP"]
    assert no_hopf.n_unstable[0] == 0 and no_hopf.n_unstable[-1] == 2  # still counted


def test_weights_balance_state_and_parameter() -> None:
    # Weight 100 on the parameter: the same steps cover 10x less parameter range per unit
    # arclength; the arclength is measured in the weighted norm and the Hopf point is the same.
    prob = brusselator(1.0, 1.0)
    w = np.array([1.0, 1.0, 100.0])
    s = Settings(ds_max=0.2, max_steps=400)
    plain = continue_equilibria(prob, "B", (0.5, 3.0), s)
    weighted = continue_equilibria(prob, "B", (0.5, 3.0), s, weights=w)
    assert_branch_consistent(weighted)
    chords = np.diff(np.column_stack([weighted.x, weighted.param_values]), axis=0)
    np.testing.assert_allclose(np.diff(weighted.arclength), np.sqrt(chords**2 @ w), rtol=1e-12)
    assert len(weighted) > 3 * len(plain)
    (hb_w,), (hb_p,) = weighted.points("HB"), plain.points("HB")
    assert abs(hb_w.p[1] - 2.0) < 1e-8 and abs(hb_p.p[1] - 2.0) < 1e-8
    # Small state weights (as for a state in m/s against an angle parameter): several
    # special points, still labelled and ordered along the branch.
    folds = continue_equilibria(
        cusp(x0=-1.25, beta1=-1.0), 0, (-1.0, 1.0), Settings(ds_max=0.01), weights=[1e-2, 1.0]
    )
    assert_branch_consistent(folds)
    assert [sp.label for sp in folds.special_points] == ["EP1", "LP1", "LP2", "EP2"]
    assert folds.points("LP")[0].p[0] > 0 > folds.points("LP")[1].p[0]
    with pytest.raises(ContinuationError, match=r"weights must be 3 positive finite numbers"):
        continue_equilibria(prob, "B", (0.5, 3.0), s, weights=[1.0, 1.0])


def test_transcritical_branch_switching() -> None:
    # x' = p x - x^2: the branches x = 0 and x = p exchange stability at the BP (0, 0); the
    # algebraic branching equation gives the direction (1, 1)/sqrt(2) of the second branch.
    prob = Problem(lambda x, p: np.array([p[0] * x[0] - x[0] ** 2]), [0.01], [-1.0])
    s = Settings(ds_max=0.1)
    trivial = continue_equilibria(prob, 0, (-1.0, 1.0), s)
    assert_branch_consistent(trivial)
    (bp,) = trivial.points("BP")
    assert bp.converged and abs(bp.p[0]) < 1e-10 and abs(bp.x[0]) < 1e-10
    assert bp.unstable_change == (0, 1)
    assert abs(bp.data["beta"]) < 1e-10
    other = switch_branch(trivial, bp)
    assert_branch_consistent(other)
    np.testing.assert_allclose(other.x[:, 0], other.param_values, atol=1e-10)
    assert other.param_values.min() == -1.0 and other.param_values.max() == 1.0
    (bp2,) = other.points("BP")
    assert abs(bp2.p[0]) < 1e-10 and sorted(bp2.unstable_change) == [0, 1]
    np.testing.assert_array_equal(other.stable, other.param_values > 0)
    assert other.status is Status.REACHED_BOUND
    # the same with arclength weights: they are kept and reused by switch_branch
    w = np.array([0.5, 2.0])
    weighted = switch_branch(continue_equilibria(prob, 0, (-1.0, 1.0), s, weights=w), "BP1")
    assert_branch_consistent(weighted)
    np.testing.assert_array_equal(weighted.weights, w)
    np.testing.assert_allclose(weighted.x[:, 0], weighted.param_values, atol=1e-10)
    chords = np.diff(np.column_stack([weighted.x, weighted.param_values]), axis=0)
    np.testing.assert_allclose(np.diff(weighted.arclength), np.sqrt(chords**2 @ w), rtol=1e-12)


def test_pitchfork_branch_switching_and_counts() -> None:
    # x' = p x - x^3: the bifurcating branch p = x^2 turns at the BP; stable on both sides.
    prob = Problem(lambda x, p: np.array([p[0] * x[0] - x[0] ** 3]), [0.0], [-0.5])
    trivial = continue_equilibria(prob, 0, (-0.5, 1.0), Settings(ds_max=0.1))
    assert_branch_consistent(trivial)
    (bp,) = trivial.points("BP")
    assert abs(bp.p[0]) < 1e-10 and bp.unstable_change == (0, 1)
    pitch = switch_branch(trivial, "BP1")
    assert_branch_consistent(pitch)
    # p = x^2, to the corrector tolerance on |f| = |x| |p - x^2| (loose near x = 0)
    xs = pitch.x[:, 0]
    assert np.all(np.abs(xs) * np.abs(pitch.param_values - xs**2) <= 1e-10)
    assert np.all(np.abs(pitch.param_values - xs**2)[np.abs(xs) > 0.1] <= 1e-9)
    np.testing.assert_allclose(sorted(pitch.x[[0, -1], 0]), [-1.0, 1.0], atol=1e-12)
    assert np.all(pitch.stable[np.abs(pitch.x[:, 0]) > 1e-3])
    assert [sp.kind for sp in pitch.special_points] == ["EP", "BP", "EP"]
    # cost regression bounds (work per computed point)
    for br in (trivial, pitch):
        assert br.njev <= 8 * len(br) + 200 and br.newton_iterations <= 3 * len(br)


def test_special_point_order_with_small_state_weights() -> None:
    # Regression: with small state weights a bracket's unweighted chord is much longer than
    # its weighted arclength; two events in consecutive brackets must keep their order.
    prob = cusp(x0=-1.25, beta1=-1.0)
    kw = dict(settings=Settings(ds_max=0.01), weights=[1e-2, 1.0])
    base = continue_equilibria(prob, 0, (-1.0, 1.0), **kw)
    xs = base.x[:, 0]  # increases monotonically along the S-shaped branch
    j = base.points("LP")[0].index + 1  # near the fold: the parameter hardly moves
    c1 = xs[j] + 0.75 * (xs[j + 1] - xs[j])
    c2 = xs[j + 1] + 0.25 * (xs[j + 2] - xs[j + 1])
    events = (Event(lambda x, p: x[0] - c1, "FIRST"), Event(lambda x, p: x[0] - c2, "SECOND"))
    br = continue_equilibria(prob, 0, (-1.0, 1.0), events=events, **kw)
    assert_branch_consistent(br)
    labels = [sp.label for sp in br.special_points]
    assert labels.index("FIRST1") + 1 == labels.index("SECOND1")
    np.testing.assert_allclose([br.points("FIRST")[0].x[0], br.points("SECOND")[0].x[0]], [c1, c2])


def test_refinement_cap_keeps_unconverged_points() -> None:
    # One refinement iteration cannot reach 1e-14: the points are kept, marked, and near.
    capped = Settings(ds_max=0.1, locate_max_iter=1, locate_tol=1e-14)
    br = continue_equilibria(cusp(x0=-1.25, beta1=-1.0), 0, (-1.0, 1.0), capped)
    assert_branch_consistent(br)
    lps = br.points("LP")
    assert len(lps) == 2 and not any(lp.converged for lp in lps)
    for lp in lps:
        assert abs(abs(lp.p[0]) - CUSP_FOLD_BETA1) < 1e-2  # still an estimate of the fold
    bt = bogdanov_takens(1.0, x0=(1.15, 0.01), beta1=-0.1, beta2=-1.0)
    bt_branch = continue_equilibria(bt, "beta1", (-1.0, 1.0), capped)
    assert_branch_consistent(bt_branch)
    (hb,) = bt_branch.points("HB")
    assert not hb.converged and abs(hb.p[0]) < 1e-2 and abs(hb.data["omega"] - 1.0) < 1e-2


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_start_exactly_at_a_hopf_point(s: float) -> None:
    # The start (beta1 = 0, x = 0) has its eigenvalues exactly at ±i: it counts as stable and
    # the Hopf point is reported in the bracket where the unstable count changes by 2.
    prob = bogdanov_takens(s, x0=(0.0, 0.0), beta1=0.0, beta2=-1.0)
    br = continue_equilibria(prob, "beta1", (-0.5, 0.5), Settings(ds_max=0.1))
    assert_branch_consistent(br)
    (hb,) = br.points("HB")
    assert abs(hb.p[0]) < 1e-12 and abs(hb.data["omega"] - 1.0) < 1e-10
    assert br.n_unstable[br.start_index] == 0
