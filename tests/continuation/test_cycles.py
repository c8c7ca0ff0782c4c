"""Periodic orbits from Hopf points: collocation, Floquet multipliers, LPC / PD / NS detection.

References are closed forms (Hopf normal form; constructed systems whose cycle and
multipliers are known exactly, with a fold, a period doubling and a Neimark–Sacker point at
known parameter values), published values (Lorenz homoclinic explosion, design/benchmarks.md)
and independent computations with ``scipy.integrate.solve_ivp`` (long-time integration to the
attracting cycle; the variational equations for the monodromy matrix).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from benchmark_problems import LORENZ_R_HOPF, LORENZ_X_HOPF, brusselator, hopf_normal_form, lorenz
from scipy.integrate import solve_ivp

from continuation import (
    ContinuationError,
    CycleBranch,
    Problem,
    Settings,
    SpecialPoint,
    Status,
    continue_cycles,
    multipliers_trusted,
)

LORENZ_R_HOMOCLINIC = 13.9265574  # design/benchmarks.md (C)
TRIVIAL_TOL = 1e-6  # benchmarks.md: trivial multiplier within 1e-6 of 1
CHANGE = {"LPC": 1, "PD": 1, "NS": 2}


# -- helpers ----------------------------------------------------------------------------------
def hopf_point(prob: Problem, x, p) -> SpecialPoint:
    """An HB special point built by hand: q from numpy.linalg.eig, <q, q> = 1."""
    x = np.asarray(x, float)
    p = np.asarray(p, float)
    ev, V = np.linalg.eig(prob.jac_x_dense(x, p))
    upper = np.flatnonzero(ev.imag > 0)
    k = int(upper[np.argmin(np.abs(ev.real[upper]))])  # the critical pair
    q = V[:, k] / np.linalg.norm(V[:, k])
    return SpecialPoint("HB", 0, x, p, True, data={"omega": float(ev[k].imag), "q": q})


def assert_cycle_branch_consistent(
    br: CycleBranch, prob: Problem, *, trivial_tol: float | None = TRIVIAL_TOL
) -> None:
    """Invariants of every cycle branch a test computes."""
    k = len(br)
    assert k >= 2, br.message
    for name in ("p", "period", "multipliers", "stable", "mesh", "nodes", "arclength"):
        assert not getattr(br, name).flags.writeable, name
    assert br.multipliers.shape == (k, prob.n)
    assert np.all(np.diff(br.arclength) > 0)
    assert np.all(br.period > 0)
    assert np.all(br.stable == (br.n_unstable_multipliers == 0))
    # each orbit closes, and its polynomial derivative equals T f at a few interior times
    for i in (0, k // 2, k - 1):
        _t, X = br.orbit(i, 9)
        assert np.allclose(X[0], X[-1], atol=1e-9)
        tau = np.array([0.13, 0.61])
        dX = br._evaluate(i, tau, derivative=1)
        F = np.array([prob.rhs(x, br.p[i]) for x in br._evaluate(i, tau)])
        scale = 1.0 + np.max(np.abs(br.period[i] * F))
        assert np.max(np.abs(dX - br.period[i] * F)) < 1e-3 * scale
    if trivial_tol is not None:
        assert np.max(br.trivial_multiplier_error) < trivial_tol, br.trivial_multiplier_error
    # counts are unknown (-1) exactly where the multipliers are not computed or not trusted
    nun = br.n_unstable_multipliers
    untrusted = np.array([not multipliers_trusted(mu) for mu in br.multipliers], dtype=bool)
    assert np.array_equal(nun == -1, untrusted)
    # the unstable count changes only at labelled points, by the amount of their kind
    known = (nun[:-1] >= 0) & (nun[1:] >= 0)
    changes = np.flatnonzero(known & (np.diff(nun) != 0))
    for sp in br.special_points:
        before, after = sp.unstable_change
        if before >= 0 and after >= 0:
            assert abs(after - before) == CHANGE[sp.kind], (sp.label, sp.unstable_change)
        assert before == br.n_unstable_multipliers[sp.index]
        assert after == br.n_unstable_multipliers[sp.index + 1]
        assert br.arclength[sp.index] <= sp.bracket[0] <= sp.bracket[1]
        assert sp.bracket[1] <= br.arclength[sp.index + 1] + 1e-12
    labelled = {sp.index for sp in br.special_points}
    for i in changes:
        assert i in labelled, f"unstable count changes between orbits {i} and {i + 1} unlabelled"
    json.dumps(br.to_dict())


def hopf_nf_branch(omega: float, sigma: float, bounds, **kw) -> tuple[Problem, CycleBranch]:
    prob = hopf_normal_form(0.0, omega, sigma)
    hb = hopf_point(prob, [0.0, 0.0], [0.0, omega, sigma])
    st = Settings(ds=0.01, ds_max=0.1)
    return prob, continue_cycles(prob, hb, "mu", bounds, settings=st, **kw)


# -- Hopf normal form ---------------------------------------------------------------------------
@pytest.mark.parametrize("omega", [1.0, 2.0])
@pytest.mark.parametrize("mu", [0.01, 0.25, 1.0])
def test_hopf_normal_form_supercritical(omega: float, mu: float) -> None:
    prob, br = hopf_nf_branch(omega, -1.0, (-1.0, mu))
    assert br.status is Status.REACHED_BOUND, br.message
    assert br.p[-1, 0] == mu  # landed exactly on the bound
    assert np.all(np.diff(br.p[:, 0]) > 0)  # supercritical: cycles for mu > 0
    _, xmax = br.min_max(-1)
    assert abs(xmax[0] - math.sqrt(mu)) < 1e-6
    assert abs(br.period[-1] - 2 * math.pi / omega) < 1e-8
    mults = np.sort(np.abs(br.multipliers[-1]))
    assert abs(mults[0] - math.exp(-4 * math.pi * mu / omega)) < 1e-6
    assert abs(br.multipliers[-1][np.argmax(np.abs(br.multipliers[-1]))] - 1.0) < 1e-6
    assert np.all(br.stable)
    assert br.special_points == ()
    assert_cycle_branch_consistent(br, prob)


def test_hopf_normal_form_subcritical_unstable_cycles() -> None:
    omega = 1.0
    prob, br = hopf_nf_branch(omega, 1.0, (-0.5, 1.0))
    assert br.status is Status.REACHED_BOUND and br.p[-1, 0] == -0.5, br.message
    mu = br.p[:, 0]
    assert np.all(mu < 0) and np.all(np.diff(mu) < 0)  # the branch goes to mu < 0
    for i in range(len(br)):
        _, xmax = br.min_max(i)
        assert abs(xmax[0] - math.sqrt(-mu[i])) < 1e-6
        big = br.multipliers[i][np.argmax(np.abs(br.multipliers[i]))]
        assert abs(big - math.exp(-4 * math.pi * mu[i] / omega)) < 1e-6 * abs(big)
    assert np.all(br.n_unstable_multipliers == 1) and not np.any(br.stable)
    assert_cycle_branch_consistent(br, prob)


# -- fold, period doubling and Neimark–Sacker of cycles, in closed form ------------------------
def quintic_hopf() -> Problem:
    """r' = r (mu + r^2 - r^4), theta' = 1: cycles mu = r^4 - r^2, fold at mu = -1/4.

    Nontrivial multiplier exp(2π (2 r^2 - 4 r^4)): unstable for r^2 < 1/2, stable beyond.
    """

    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        g = p[0] + r2 - r2**2
        return np.array([g * x[0] - x[1], x[0] + g * x[1]])

    def jac(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        g = p[0] + r2 - r2**2
        dg = (1.0 - 2.0 * r2) * 2.0 * x  # ∂g/∂x
        return np.array(
            [[g + x[0] * dg[0], -1.0 + x[0] * dg[1]], [1.0 + x[1] * dg[0], g + x[1] * dg[1]]]
        )

    return Problem(f, [0.0, 0.0], [0.0], jac=jac, names=("mu",))


def test_fold_of_cycles_closed_form() -> None:
    prob = quintic_hopf()
    hb = hopf_point(prob, [0.0, 0.0], [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 0.5), settings=Settings(ds=0.01, ds_max=0.05))
    assert br.status is Status.REACHED_BOUND and br.p[-1, 0] == 0.5, br.message
    kinds = [sp.kind for sp in br.special_points]
    assert kinds == ["LPC"], kinds
    lpc = br.special_points[0]
    assert lpc.converged
    assert abs(lpc.p[0] + 0.25) < 1e-9
    assert abs(np.hypot(*lpc.x) - math.sqrt(0.5)) < 1e-6  # r at the fold (x[0] is on the orbit)
    assert lpc.unstable_change == (1, 0)
    # closed-form multiplier along the branch
    for i in range(len(br)):
        r2 = br.amplitude[i] ** 2  # L2 amplitude of a circle of radius r is r
        assert abs(br.p[i, 0] - (r2**2 - r2)) < 1e-8
        m = np.sort(np.abs(br.multipliers[i]))
        nontrivial = math.exp(2 * math.pi * (2 * r2 - 4 * r2**2))
        assert abs(m[0] * m[1] - nontrivial) < 1e-6 * max(1.0, nontrivial)
    assert_cycle_branch_consistent(br, prob)


PD_GAMMA, PD_BETA = 2.0, 1.0
PD_MU = 3.0 - math.sqrt(31.0) / 2.0  # root of mu^2 - 6 mu + 1.25 = 0 (see pd_system)


def pd_system() -> Problem:
    """z' = (mu + i) z - |z|^2 z,  w' = (|z|^2 - beta) w + gamma z conj(w) - |w|^2 w.

    On the cycle z = sqrt(mu) e^{it}, w = 0 (T = 2π), in the frame rotating at half the
    frequency (xi = e^{-it/2} w) the w-linearisation has constant coefficients with eigenvalues
    a ± s, a = mu - beta, s = sqrt(gamma^2 mu - 1/4); after one period the half turn gives the
    multipliers -exp(2π (a ± s)): real negative for gamma^2 mu > 1/4, one crossing -1 where
    a + s = 0, i.e. mu^2 - 6 mu + 5/4 = 0 for gamma = 2, beta = 1: mu_PD = 3 - sqrt(31)/2.
    """

    def f(x, p):
        zr, zi, wr, wi = x
        mu = p[0]
        r2 = zr * zr + zi * zi
        q2 = wr * wr + wi * wi
        # z conj(w) = (zr wr + zi wi) + i (zi wr - zr wi)
        return np.array(
            [
                mu * zr - zi - r2 * zr,
                zr + mu * zi - r2 * zi,
                (r2 - PD_BETA) * wr + PD_GAMMA * (zr * wr + zi * wi) - q2 * wr,
                (r2 - PD_BETA) * wi + PD_GAMMA * (zi * wr - zr * wi) - q2 * wi,
            ]
        )

    return Problem(f, np.zeros(4), [0.0], names=("mu",))


def pd_multipliers(mu: float) -> np.ndarray:
    T = 2 * math.pi
    a = mu - PD_BETA
    disc = complex(PD_GAMMA**2 * mu - 0.25)
    s = np.sqrt(disc)
    return np.array([1.0, math.exp(-2 * mu * T), -np.exp(T * (a + s)), -np.exp(T * (a - s))])


def test_period_doubling_closed_form() -> None:
    prob = pd_system()
    hb = hopf_point(prob, np.zeros(4), [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 0.4), settings=Settings(ds=0.02, ds_max=0.1))
    assert br.status is Status.REACHED_BOUND, br.message
    kinds = [sp.kind for sp in br.special_points]
    assert kinds == ["PD"], kinds
    pd = br.special_points[0]
    assert pd.converged and pd.unstable_change == (0, 1)
    assert abs(pd.p[0] - PD_MU) < 1e-8
    assert abs(pd.data["multiplier"] + 1.0) < 1e-8
    assert abs(pd.data["period"] - 2 * math.pi) < 1e-8
    for i in range(0, len(br), 3):
        ref = pd_multipliers(br.p[i, 0])
        got = br.multipliers[i]
        # match each reference multiplier to the nearest computed one
        for z in ref:
            assert np.min(np.abs(got - z)) < 1e-6, (br.p[i, 0], got, ref)
    assert_cycle_branch_consistent(br, prob)


NS_BETA, NS_OMEGA2 = 0.3, math.sqrt(2.0)


def ns_system() -> Problem:
    """z' = (mu + i) z - |z|^2 z,  w' = (|z|^2 - beta + i omega2) w - |w|^2 w (vectorised).

    Cycle z = sqrt(mu) e^{it}, w = 0, T = 2π; the w-multipliers are
    exp(2π (mu - beta)) exp(±2πi omega2): a complex pair leaving the unit circle at mu = beta.
    """

    def f(x, p):
        x = np.asarray(x)
        p = np.asarray(p)
        zr, zi, wr, wi = np.moveaxis(x, -1, 0)
        mu = p[..., 0]
        r2 = zr * zr + zi * zi
        q2 = wr * wr + wi * wi
        g = r2 - NS_BETA - q2
        return np.stack(
            [
                mu * zr - zi - r2 * zr,
                zr + mu * zi - r2 * zi,
                g * wr - NS_OMEGA2 * wi,
                NS_OMEGA2 * wr + g * wi,
            ],
            axis=-1,
        )

    return Problem(f, np.zeros(4), [0.0], names=("mu",), vectorized=True)


def test_neimark_sacker_closed_form_fd_jacobian_vectorised() -> None:
    prob = ns_system()
    hb = hopf_point(prob, np.zeros(4), [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 0.6), settings=Settings(ds=0.02, ds_max=0.1))
    assert br.status is Status.REACHED_BOUND, br.message
    kinds = [sp.kind for sp in br.special_points]
    assert kinds == ["NS"], kinds
    ns = br.special_points[0]
    assert ns.converged and ns.unstable_change == (0, 2)
    # finite-difference Jacobians (relative error ~1e-10) limit the location accuracy
    assert abs(ns.p[0] - NS_BETA) < 1e-7
    theta = (2 * math.pi * NS_OMEGA2) % (2 * math.pi)
    assert abs(ns.data["theta"] - min(theta, 2 * math.pi - theta)) < 1e-7
    for i in range(0, len(br), 3):
        mu = br.p[i, 0]
        pair = math.exp(2 * math.pi * (mu - NS_BETA)) * np.exp(2j * math.pi * NS_OMEGA2)
        ref = [1.0, math.exp(-4 * math.pi * mu), pair, np.conj(pair)]
        for z in ref:
            assert np.min(np.abs(br.multipliers[i] - z)) < 1e-6
    assert_cycle_branch_consistent(br, prob)


# -- Brusselator --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def brusselator_branch() -> tuple[Problem, CycleBranch]:
    prob = brusselator(1.0, 2.0)
    hb = hopf_point(prob, [1.0, 2.0], [1.0, 2.0])
    st = Settings(ds=0.005, ds_max=0.1)
    return prob, continue_cycles(prob, hb, "B", (1.0, 3.0), settings=st)


def test_brusselator_onset(brusselator_branch) -> None:
    prob, br = brusselator_branch
    assert br.status is Status.REACHED_BOUND and br.p[-1, 1] == 3.0, br.message
    B = br.p[:, 1]
    assert np.all(B > 2.0) and np.all(br.stable)  # supercritical: stable cycles for B > 2
    # Near onset x - x_H ≈ 2 Re(z q) with |z|^2 = -Re λ'(B) (B - 2) / (l1 ω): with
    # Re λ = (B - 2) / 2, l1 = -1/2, ω = 1 and |q_x| = 1/sqrt(3) (q ∝ (1, -1 + i)), the peak to
    # peak of x is 4 / sqrt(3) * sqrt(B - 2) to leading order. Fit ratio = c0 + c1 (B - 2) on
    # the orbits closest to onset and compare the limit c0.
    ratio = br.peak_to_peak[:, 0] / np.sqrt(B - 2.0)
    near = B - 2.0 < 0.02
    assert near.sum() >= 4
    _c1, c0 = np.polyfit(B[near] - 2.0, ratio[near], 1)
    assert abs(c0 - 4.0 / math.sqrt(3.0)) < 1e-4
    # period at onset: 2π / ω = 2π (linear extrapolation of the first orbits)
    _d1, d0 = np.polyfit(B[near] - 2.0, br.period[near], 1)
    assert abs(d0 - 2 * math.pi) < 1e-5
    assert_cycle_branch_consistent(br, prob)


def test_brusselator_amplitude_against_integration(brusselator_branch) -> None:
    """Peak-to-peak of x at B = 3 against a long solve_ivp run onto the attracting cycle.

    The nontrivial multiplier at B = 3 is ~3e-4: after 40 periods the transient is below
    1e-100, so the extremes found by events (x' = 0) at rtol 1e-11 are those of the cycle to
    ~1e-10. Between mesh points collocation is only O(h^(ncol+1)) accurate (superconvergence
    O(h^(2 ncol)) holds at the mesh points: the period agrees to 1e-9): measured 1.1e-7 at the
    maximum of x with 40 x 4 points (and 1.4e-9 with 80, the h^5 rate), whence 1e-6.
    """
    prob, br = brusselator_branch
    p = br.p[-1]
    sol = solve_ivp(
        lambda t, x: prob.rhs(x, p),
        (0.0, 40 * br.period[-1]),
        [1.5, 2.5],
        rtol=1e-11,
        atol=1e-12,
        method="DOP853",
        events=lambda t, x: prob.rhs(x, p)[0],
    )
    last = sol.t_events[0] > 30 * br.period[-1]
    xs = sol.y_events[0][last, 0]
    ptp_ref = xs.max() - xs.min()
    assert abs(br.peak_to_peak[-1, 0] - ptp_ref) < 1e-6
    mins, maxs = br.min_max(len(br) - 1)
    assert abs(maxs[0] - xs.max()) < 1e-6 and abs(mins[0] - xs.min()) < 1e-6


def test_brusselator_multipliers_against_shooting_monodromy(brusselator_branch) -> None:
    prob, br = brusselator_branch
    i = len(br) // 2
    T, p = br.period[i], br.p[i]
    x0 = br.orbit(i, 2)[1][0]

    def variational(t, y):
        M = y[2:].reshape(2, 2)
        return np.concatenate([prob.rhs(y[:2], p), (prob.jac_x_dense(y[:2], p) @ M).ravel()])

    sol = solve_ivp(
        variational,
        (0, T),
        np.concatenate([x0, np.eye(2).ravel()]),
        rtol=1e-12,
        atol=1e-13,
        method="DOP853",
    )
    assert np.max(np.abs(sol.y[:2, -1] - x0)) < 1e-8  # the collocation orbit closes
    ref = np.sort_complex(np.linalg.eigvals(sol.y[2:, -1].reshape(2, 2)))
    got = np.sort_complex(br.multipliers[i])
    assert np.max(np.abs(got - ref)) < 1e-6


def test_jacobian_paths_agree() -> None:
    """Analytic, finite-difference and vectorised finite-difference Jacobians: same orbits."""

    def f_vec(x, p):
        x = np.asarray(x)
        p = np.asarray(p)
        a, b = p[..., 0], p[..., 1]
        u, v = x[..., 0], x[..., 1]
        return np.stack([a - (b + 1.0) * u + u * u * v, b * u - u * u * v], axis=-1)

    probs = [
        brusselator(1.0, 2.0),
        brusselator(1.0, 2.0, jac=False),
        Problem(f_vec, [1.0, 2.0], [1.0, 2.0], names=("A", "B"), vectorized=True),
    ]
    periods = []
    for prob in probs:
        hb = hopf_point(prob, [1.0, 2.0], [1.0, 2.0])
        br = continue_cycles(
            prob, hb, "B", (1.0, 2.5), ntst=20, settings=Settings(ds=0.02, ds_max=0.1)
        )
        assert br.status is Status.REACHED_BOUND, br.message
        periods.append(br.period[-1])
        assert_cycle_branch_consistent(br, prob)
    assert np.ptp(periods) < 1e-8


def test_mesh_adaptation_improves_accuracy() -> None:
    """Brusselator at B = 5 (a relaxation-like orbit): period against an integration reference.

    The reference period comes from the times between successive upward crossings of
    x = A (solve_ivp at rtol 1e-12 after the transient has died out).
    """
    prob = brusselator(1.0, 2.0)
    hb = hopf_point(prob, [1.0, 2.0], [1.0, 2.0])
    p = np.array([1.0, 5.0])
    event = lambda t, x: x[0] - 1.0  # noqa: E731
    event.direction = 1.0
    sol = solve_ivp(
        lambda t, x: prob.rhs(x, p),
        (0, 400),
        [1.0, 5.0 + 1e-3],
        rtol=1e-12,
        atol=1e-12,
        method="DOP853",
        events=event,
    )
    T_ref = float(np.diff(sol.t_events[0][-4:]).mean())
    errors = {}
    for adapt in (False, True):
        br = continue_cycles(
            prob,
            hb,
            "B",
            (1.0, 5.0),
            ntst=40,
            adapt_mesh=adapt,
            settings=Settings(ds=0.02, ds_max=0.2),
        )
        assert br.status is Status.REACHED_BOUND, br.message
        errors[adapt] = abs(br.period[-1] - T_ref)
        if adapt:  # (the uniform mesh is too coarse for meaningful multipliers: not checked)
            assert_cycle_branch_consistent(br, prob)
    # measured: 4.4e-8 adapted, 5.4e-3 on the uniform mesh
    assert errors[True] < 1e-6
    assert errors[True] < 1e-3 * errors[False], errors


# -- Lorenz --------------------------------------------------------------------------------------
def lorenz_hopf() -> tuple[Problem, SpecialPoint]:
    prob = lorenz()
    x = [LORENZ_X_HOPF, LORENZ_X_HOPF, LORENZ_R_HOPF - 1.0]
    return prob, hopf_point(prob, x, [LORENZ_R_HOPF, 8.0 / 3.0, 10.0])


def test_lorenz_subcritical_cycles_short() -> None:
    prob, hb = lorenz_hopf()
    st = Settings(ds=0.01, ds_max=0.5)
    br = continue_cycles(prob, hb, "r", (5.0, 30.0), settings=st, period_bound=3.0)
    assert br.status is Status.PERIOD_BOUND, br.message
    assert br.period[-1] == 3.0
    r = br.p[:, 0]
    assert np.all(r < LORENZ_R_HOPF) and np.all(np.diff(r) < 0)
    assert np.all(np.diff(br.period) > 0)  # monotone period growth
    assert np.all(br.n_unstable_multipliers == 1)  # unstable (one multiplier outside)
    assert br.special_points == ()
    assert_cycle_branch_consistent(br, prob)


def test_lorenz_homoclinic_explosion() -> None:
    prob, hb = lorenz_hopf()
    st = Settings(ds=0.01, ds_max=0.5)
    br = continue_cycles(prob, hb, "r", (5.0, 30.0), settings=st, period_bound=20.0)
    assert br.status is Status.PERIOD_BOUND, br.message
    assert br.period[-1] == 20.0
    assert abs(br.p[-1, 0] - LORENZ_R_HOMOCLINIC) < 1e-6
    # no spurious fold-of-cycles labels along the near-vertical part
    assert br.special_points == ()
    nun = br.n_unstable_multipliers
    assert np.all((nun == 1) | (nun == -1)) and np.all(nun[br.period <= 5.0] == 1)
    # Near the homoclinic orbit the flow direction and the unstable Floquet direction become
    # almost parallel where the orbit leaves the saddle: the trivial multiplier is then
    # intrinsically ill-conditioned (measured deviation 1e-5 at T = 5, 1e-3 at T = 8, the same
    # with 40, 80 and 160 intervals, so not a discretisation error). It is accurate up to
    # T ~ 4; beyond, the indicator reports the loss instead of hiding it.
    early = br.period <= 3.0
    assert np.max(br.trivial_multiplier_error[early]) < TRIVIAL_TOL
    assert_cycle_branch_consistent(br, prob, trivial_tol=None)


def test_lorenz_unbounded_period_detected() -> None:
    prob, hb = lorenz_hopf()
    br = continue_cycles(prob, hb, "r", (5.0, 30.0), settings=Settings(ds=0.01, ds_max=0.5))
    assert br.status is Status.PERIOD_BOUND
    assert "grows without bound" in br.message
    assert abs(br.p[-1, 0] - LORENZ_R_HOMOCLINIC) < 1e-6


# -- ends of runs and bad input ------------------------------------------------------------------
def test_max_steps_keeps_orbits() -> None:
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    hb = hopf_point(prob, [0.0, 0.0], [0.0, 1.0, -1.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=Settings(ds=0.01, max_steps=5))
    assert br.status is Status.MAX_STEPS and len(br) == 5
    assert "max_steps" in br.message


def test_newton_failure_keeps_orbits() -> None:
    """The field is undefined (NaN) beyond radius 0.5: the run must stop there, not crash."""

    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        if r2 > 0.25:
            return np.full(2, np.nan)
        return np.array([p[0] * x[0] - x[1] - x[0] * r2, x[0] + p[0] * x[1] - x[1] * r2])

    prob = Problem(f, [0.0, 0.0], [0.0], names=("mu",))
    hb = hopf_point(prob, [0.0, 0.0], [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=Settings(ds=0.05, ds_min=1e-4))
    assert br.status is Status.NEWTON_FAILED and not br.success
    assert len(br) >= 3 and "minimum step" in br.message
    assert np.all(br.amplitude < 0.5)  # L2 amplitude of a circle = its radius


def test_orbit_and_min_max() -> None:
    _prob, br = hopf_nf_branch(2.0, -1.0, (-1.0, 0.25))
    t, X = br.orbit(-1, n_points=101)
    assert t.shape == (101,) and X.shape == (101, 2)
    assert t[0] == 0.0 and abs(t[-1] - math.pi) < 1e-8
    assert np.allclose(np.hypot(X[:, 0], X[:, 1]), 0.5, atol=1e-7)
    mins, maxs = br.min_max(-1)
    assert np.allclose(mins, -0.5, atol=1e-7) and np.allclose(maxs, 0.5, atol=1e-7)
    with pytest.raises(IndexError):
        br.orbit(len(br))
    with pytest.raises(ContinuationError, match="n_points"):
        br.orbit(0, n_points=1)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ntst": 1}, "ntst"),
        ({"ncol": 0}, "ncol"),
        ({"ncol": 8}, "ncol"),
        ({"bounds": (0.5, 1.0)}, "exclude the Hopf value"),
        ({"bounds": (1.0, -1.0)}, "bounds"),
        ({"period_bound": -1.0}, "period_bound"),
        ({"direction": 0}, "direction"),
        ({"param": "nope"}, "unknown parameter"),
    ],
)
def test_bad_input(kwargs, match) -> None:
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    hb = hopf_point(prob, [0.0, 0.0], [0.0, 1.0, -1.0])
    args = {"param": "mu", "bounds": (-1.0, 1.0), **kwargs}
    with pytest.raises(ContinuationError, match=match):
        continue_cycles(prob, hb, **args)


def test_not_a_hopf_point() -> None:
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    lp = SpecialPoint("LP", 0, np.zeros(2), np.array([0.0, 1.0, -1.0]), True)
    with pytest.raises(ContinuationError, match="kind 'HB'"):
        continue_cycles(prob, lp, "mu", (-1.0, 1.0))


# -- Rössler: period doubling against an independent shooting computation -------------------
ROSSLER_B, ROSSLER_C = 0.2, 5.7


def rossler() -> tuple[Problem, SpecialPoint]:
    """Rössler x' = -y - z, y' = x + a y, z' = b + z (x - c), p = (a,), b = 0.2, c = 5.7.

    The equilibrium near the origin, (-a y, y, -y) with y = (-c + sqrt(c^2 - 4ab)) / (2a),
    has its Hopf point at the a where its complex pair crosses (found by brentq).
    """
    from scipy.optimize import brentq

    def f(x, p):
        return np.array([-x[1] - x[2], x[0] + p[0] * x[1], ROSSLER_B + x[2] * (x[0] - ROSSLER_C)])

    def jac(x, p):
        return np.array([[0.0, -1.0, -1.0], [1.0, p[0], 0.0], [x[2], 0.0, x[0] - ROSSLER_C]])

    def equilibrium(a):
        y = (-ROSSLER_C + math.sqrt(ROSSLER_C**2 - 4 * a * ROSSLER_B)) / (2 * a)
        return np.array([-a * y, y, -y])

    def growth(a):
        return np.max(np.linalg.eigvals(jac(equilibrium(a), [a])).real)

    a_h = brentq(growth, 1e-3, 0.1, xtol=1e-15)
    prob = Problem(f, equilibrium(a_h), [a_h], jac=jac, names=("a",))
    return prob, hopf_point(prob, equilibrium(a_h), [a_h])


def shooting_orbit(prob: Problem, a: float, x0: np.ndarray, T: float):
    """Periodic orbit by Newton shooting on the section y = x0[1] (solve_ivp, rtol 1e-11).

    Unknowns (x, z, T); the Jacobian comes from the variational equations, whose final value
    is the monodromy matrix. Returns (x0, T, multipliers).
    """
    p = np.array([a])
    y0 = x0[1]
    w = np.array([x0[0], x0[2], T])
    for _ in range(20):
        x = np.array([w[0], y0, w[1]])

        def var(t, y):
            M = y[3:].reshape(3, 3)
            return np.concatenate([prob.rhs(y[:3], p), (prob.jac_x_dense(y[:3], p) @ M).ravel()])

        sol = solve_ivp(
            var,
            (0, w[2]),
            np.concatenate([x, np.eye(3).ravel()]),
            rtol=1e-11,
            atol=1e-12,
            method="DOP853",
        )
        xe, M = sol.y[:3, -1], sol.y[3:, -1].reshape(3, 3)
        J = np.column_stack([M[:, 0] - [1, 0, 0], M[:, 2] - [0, 0, 1], prob.rhs(xe, p)])
        dw = np.linalg.solve(J, x - xe)
        w = w + dw
        if np.max(np.abs(dw)) < 1e-11:
            break
    return np.array([w[0], y0, w[1]]), w[2], np.linalg.eigvals(M)


def test_rossler_period_doubling_against_shooting() -> None:
    prob, hb = rossler()
    br = continue_cycles(prob, hb, "a", (0.0, 0.2), settings=Settings(ds=0.02, ds_max=0.2))
    assert br.status is Status.REACHED_BOUND, br.message
    assert [sp.kind for sp in br.special_points] == ["PD"]
    pd = br.special_points[0]
    assert pd.converged and pd.unstable_change == (0, 1)
    # independent reference: secant on (multiplier nearest -1) + 1 of shooting orbits
    state = {"x": np.array(pd.x), "T": pd.data["period"]}

    def g(a):
        state["x"], state["T"], mu = shooting_orbit(prob, a, state["x"], state["T"])
        return float(mu[np.argmin(np.abs(mu + 1.0))].real + 1.0)

    a0, a1 = pd.p[0] - 2e-3, pd.p[0] + 2e-3
    g0, g1 = g(a0), g(a1)
    for _ in range(12):
        a0, g0, a1 = a1, g1, a1 - g1 * (a1 - a0) / (g1 - g0)
        g1 = g(a1)
        if abs(a1 - a0) < 1e-12:
            break
    assert abs(pd.p[0] - a1) < 1e-8  # measured 6e-11
    assert abs(pd.data["period"] - state["T"]) < 1e-8
    assert_cycle_branch_consistent(br, prob)


# -- from a Hopf point of continue_equilibria, and the direction argument ------------------------
def test_from_equilibrium_branch_hopf_point() -> None:
    from continuation import continue_equilibria

    prob = brusselator(1.0, 1.0)
    eq = continue_equilibria(prob, "B", (0.5, 3.0))
    hb = next(sp for sp in eq.special_points if sp.kind == "HB")
    runs = [
        continue_cycles(
            prob, hb, "B", (0.5, 2.5), direction=d, settings=Settings(ds=0.01, ds_max=0.1)
        )
        for d in (1, -1)
    ]
    for br in runs:
        assert br.status is Status.REACHED_BOUND and br.p[-1, 1] == 2.5
        assert abs(br.period[0] - 2 * math.pi) < 1e-3
        assert_cycle_branch_consistent(br, prob)
    # both directions follow the same family (they differ by half a period in phase)
    assert abs(runs[0].period[-1] - runs[1].period[-1]) < 1e-9
    assert np.allclose(runs[0].peak_to_peak[-1], runs[1].peak_to_peak[-1], atol=1e-9)


# -- the collocation system's Jacobian against central differences ------------------------------
@pytest.mark.parametrize("ncol", [1, 3, 4, 7])
def test_collocation_jacobian_against_central_differences(ncol: int) -> None:
    from continuation._colloc import Collocation

    prob = lorenz()
    rng = np.random.default_rng(ncol)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.05, 0.95, 5)]))
    col = Collocation(prob, 0, np.array(prob.p0), mesh, ncol)
    u = rng.normal(size=col.size)
    u[-2], u[-1] = 1.3, 20.0
    dXref = col.at_gauss(rng.normal(size=(col.n_nodes, 3)))[1]
    border = rng.normal(size=col.size)
    counter = {"nfev": 0, "njev": 0}
    M, _ = col.bordered_jacobian(u, dXref, border, counter)
    M = M.toarray()
    assert np.allclose(M[-1], border)
    # the corrector's variant reuses f from the residual (forward difference in the parameter)
    keep: dict = {}
    col.residual(u, dXref, counter, keep)
    M2 = col.bordered_jacobian(u, dXref, border, counter, keep["F"])[0].toarray()
    assert np.allclose(M2, M, rtol=1e-6, atol=1e-6 * np.max(np.abs(M)))
    for _ in range(3):
        d = rng.normal(size=col.size)
        h = 1e-6
        fd = (col.residual(u + h * d, dXref, counter) - col.residual(u - h * d, dXref, counter)) / (
            2 * h
        )
        assert np.allclose(M[:-1] @ d, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


def test_progress_callback_and_no_multipliers() -> None:
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    hb = hopf_point(prob, [0.0, 0.0], [0.0, 1.0, -1.0])
    seen: list[tuple[int, float]] = []
    st = Settings(ds=0.02, ds_max=0.1, compute_eigenvalues=False)
    br = continue_cycles(
        prob, hb, "mu", (-1.0, 0.2), settings=st, progress=lambda k, v: seen.append((k, v))
    )
    assert br.status is Status.REACHED_BOUND
    assert [k for k, _ in seen] == list(range(len(br)))
    assert np.allclose([v for _, v in seen], br.p[:, 0])
    # without multipliers: NaN multipliers, counts unknown (-1), nothing claimed stable
    assert np.all(np.isnan(br.multipliers)) and np.all(br.n_unstable_multipliers == -1)
    assert not np.any(br.stable) and br.special_points == ()
    assert br.counters["floquet_sweeps"] == 0
    assert abs(br.period[-1] - 2 * math.pi) < 1e-8


def test_field_raising_outside_its_domain_is_a_failed_step() -> None:
    """A field that raises (like a trim that fails) beyond radius 0.5 ends the run cleanly."""

    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        if r2 > 0.25:
            raise ValueError("outside the model's domain")
        return np.array([p[0] * x[0] - x[1] - x[0] * r2, x[0] + p[0] * x[1] - x[1] * r2])

    prob = Problem(f, [0.0, 0.0], [0.0], names=("mu",))
    hb = hopf_point(prob, [0.0, 0.0], [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=Settings(ds=0.05, ds_min=1e-4))
    assert br.status is Status.NEWTON_FAILED and len(br) >= 3
    assert np.all(br.amplitude < 0.5)


def test_start_from_a_perturbed_hopf_point() -> None:
    """An inaccurate HB point (state and free parameter off by 1e-3) gives the same branch."""
    prob = brusselator(1.0, 2.0)
    exact = hopf_point(prob, [1.0, 2.0], [1.0, 2.0])
    rough = SpecialPoint(
        "HB", 0, [1.001, 1.999], [1.0, 2.001], True, data={"omega": 1.001, "q": exact.data["q"]}
    )
    st = Settings(ds=0.01, ds_max=0.1)
    runs = [continue_cycles(prob, hb, "B", (1.0, 2.5), settings=st) for hb in (exact, rough)]
    for br in runs:
        assert br.status is Status.REACHED_BOUND and br.p[-1, 1] == 2.5
        assert_cycle_branch_consistent(br, prob)
    assert abs(runs[0].period[-1] - runs[1].period[-1]) < 1e-9
    assert np.allclose(runs[0].peak_to_peak[-1], runs[1].peak_to_peak[-1], atol=1e-9)


# -- near a Bogdanov–Takens point: cycles from the Hopf point end at a saddle homoclinic -------
def bt_cycles(beta2: float) -> tuple[Problem, CycleBranch]:
    """BT normal form with s = -1 at fixed beta2 < 0, free beta1 (Hopf at beta1 = 0)."""
    from benchmark_problems import bogdanov_takens

    prob = bogdanov_takens(-1.0, [0.0, 0.0], 0.0, beta2)
    hb = hopf_point(prob, [0.0, 0.0], [0.0, beta2])
    period_h = 2 * math.pi / math.sqrt(-beta2)
    st = Settings(ds=0.01, ds_max=0.5)
    return prob, continue_cycles(
        prob, hb, "beta1", (-1.0, 1.0), settings=st, period_bound=5 * period_h
    )


def bt_homoclinic_deviation(br: CycleBranch, beta2: float) -> float:
    """Relative deviation of the end of the branch from the asymptotic homoclinic curve
    beta1 = -(6/25) beta2^2 (design/benchmarks.md)."""
    return br.p[-1, 0] / (-6.0 / 25.0 * beta2**2) - 1.0


def test_bt_cycles_end_at_the_homoclinic_curve() -> None:
    prob, br = bt_cycles(-0.1)
    assert br.status is Status.PERIOD_BOUND, br.message
    assert np.all(br.p[:, 0] < 0) and br.special_points == ()  # no spurious LPC/PD
    nun = br.n_unstable_multipliers
    assert np.all((nun == 0) | (nun == -1)) and nun[0] == 0  # stable (s = -1: supercritical)
    # measured -1.19e-2: the asymptotic formula's next term is O(beta2^3), i.e. ~|beta2|
    assert abs(bt_homoclinic_deviation(br, -0.1)) < 0.02
    assert_cycle_branch_consistent(br, prob, trivial_tol=None)


@pytest.mark.slow
def test_bt_homoclinic_deviation_shrinks_like_beta2() -> None:
    devs = {b2: bt_homoclinic_deviation(bt_cycles(b2)[1], b2) for b2 in (-0.1, -0.02)}
    # measured -1.19e-2 and -2.40e-3: ratio 4.96 for a 5x smaller beta2
    assert 4.0 < devs[-0.1] / devs[-0.02] < 6.0


def test_family_between_two_hopf_points_stops_at_the_second() -> None:
    """r' = r (mu (1 - mu) - r^2), theta' = 1: cycles r^2 = mu (1 - mu) for 0 < mu < 1.

    The family born at the Hopf point mu = 0 dies at the Hopf point mu = 1; continuing
    through zero amplitude would re-enter it half a period out of phase and loop for ever.
    Nontrivial multiplier exp(-4π mu (1 - mu)).
    """

    def f(x, p):
        a = p[0] * (1.0 - p[0])
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([a * x[0] - x[1] - x[0] * r2, x[0] + a * x[1] - x[1] * r2])

    prob = Problem(f, [0.0, 0.0], [0.0], names=("mu",))
    hb = hopf_point(prob, [0.0, 0.0], [0.0])
    br = continue_cycles(prob, hb, 0, (-1.0, 2.0), settings=Settings(ds=0.01, ds_max=0.1))
    assert br.status is Status.CONVERGED and "Hopf point" in br.message, br.message
    mu = br.p[:, 0]
    assert np.all((mu > 0) & (mu < 1)) and abs(mu[-1] - 1.0) < 1e-3  # measured 5e-7
    for i in range(len(br)):
        a = mu[i] * (1 - mu[i])
        assert abs(br.min_max(i)[1][0] - math.sqrt(a)) < 1e-6
        assert abs(np.min(np.abs(br.multipliers[i] - math.exp(-4 * math.pi * a)))) < 1e-6
    assert np.allclose(br.period, 2 * math.pi, atol=1e-8)
    assert_cycle_branch_consistent(br, prob)


def test_multiplier_trust_rule() -> None:
    """The trivial multiplier's error e sets how close to the unit circle a count is trusted."""
    # well computed (e <= 1e-3): trusted however close another multiplier is
    assert multipliers_trusted(np.array([1.0 + 1e-4, 0.9999, 0.01]))
    # e = 4e-3 (stiff relaxation orbits): trusted when the others are >= 10 e from |mu| = 1
    assert multipliers_trusted(np.array([1.004, 0.01, 1e-4, 1e-9 + 0j]))
    assert multipliers_trusted(np.array([1.004, 1.5, 0.01]))  # clearly unstable: trusted too
    assert not multipliers_trusted(np.array([1.004, 0.97, 0.01]))  # 0.03 < 10 e: unknown
    assert not multipliers_trusted(np.array([1.004, 0.5 + 0.85j, 0.5 - 0.85j]))  # |mu| 0.986
    # beyond 5e-2 never, and non-finite never
    assert not multipliers_trusted(np.array([1.06, 0.01, 0.001]))
    assert not multipliers_trusted(np.array([1.0, np.nan, 0.1]))
