"""Step-size control of the periodic-orbit continuation (``continuation._cycles._next_step``).

References: the rule's own bounds (``Settings.step_increase``, ``step_decrease``, ``ds_min``,
``ds_max``), and a family with closed-form orbits on which Newton's method converges only
slowly (a stiff radial law): the field

    x' = eps tanh((mu - r^2) / eps) x - w (1 + a x) y,
    y' = eps tanh((mu - r^2) / eps) y + w (1 + a x) x

has the circle ``r^2 = mu`` as its cycle for ``0 < mu < 1 / a^2`` (the radial law vanishes
there and the angular one is tangential), angular speed ``w (1 + a sqrt(mu) cos phi)``, so the
period is ``T = 2 pi / (w sqrt(1 - a^2 mu))`` (a saddle-node on the circle at ``mu = 1 / a^2``)
and the nontrivial multiplier is ``exp(-2 mu T)`` (the divergence on the orbit is
``-2 mu - w a y``, whose integral over a period vanishes). The radial law saturates ``eps``
away from the orbit, which limits Newton's region of quadratic convergence as stiff,
regularised fields do (the UAV's family: first updates contracting by only 0.2-0.3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from benchmark_problems import hopf_normal_form

from continuation import Problem, Settings, SpecialPoint, Status, continue_cycles
from continuation._colloc import Collocation
from continuation._cycles import _MIN_TANGENT_COS, _next_step

W, A, EPS = 1.0, 1.0, 2e-3
MU_END = 0.95


def _stiff_circle() -> tuple[Problem, SpecialPoint]:
    def f(x, p):
        mu = p[0]
        r2 = x[0] ** 2 + x[1] ** 2
        h = EPS * np.tanh((mu - r2) / EPS)
        g = W * (1.0 + A * x[0])
        return np.array([h * x[0] - g * x[1], h * x[1] + g * x[0]])

    def jac(x, p):
        mu = p[0]
        a, b = x
        t = np.tanh((mu - a * a - b * b) / EPS)
        h, s2 = EPS * t, 1.0 - t * t
        g = W * (1.0 + A * a)
        return np.array(
            [
                [h - 2 * a * a * s2 - W * A * b, -2 * a * b * s2 - g],
                [-2 * a * b * s2 + g + W * A * a, h - 2 * b * b * s2],
            ]
        )

    prob = Problem(f, np.zeros(2), [0.0], jac=jac, names=("mu",))
    # at the origin the Jacobian is [[eps tanh(mu/eps), -w], [w, eps tanh(mu/eps)]]: Hopf at 0
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), np.array([0.0]), True, data={"omega": W, "q": q})
    return prob, hb


def test_next_step_respects_its_bounds() -> None:
    st = Settings(ds=0.1, ds_min=1e-3, ds_max=1.0, newton_max_iter=8)
    for ds in (1e-3, 0.01, 0.3, 1.0):
        for n in range(1, 21):
            for cos in (1.0, 0.999, 0.99, 0.95, _MIN_TANGENT_COS):
                for after_reject in (False, True):
                    new = _next_step(ds, n, cos, st, after_reject)
                    assert st.ds_min <= new <= st.ds_max
                    ratio = new / ds
                    # either the factor is inside [step_decrease, step_increase] or a limit
                    # of the step itself was hit
                    assert ratio <= st.step_increase * (1 + 1e-12) or new == st.ds_min
                    assert ratio >= st.step_decrease * (1 - 1e-12) or new == st.ds_max
                    if after_reject:
                        assert new <= ds or new == st.ds_min


def test_next_step_holds_the_nominal_work_and_angle() -> None:
    st = Settings(ds=0.1, ds_max=10.0, newton_max_iter=8)
    ds = 0.1
    # nominal: half of newton_max_iter = 4 assemblies, and a straight branch
    assert _next_step(ds, 4, 1.0, st, False) == pytest.approx(ds)
    # cheaper corrections grow the step (at most step_increase), dearer ones shrink it
    assert _next_step(ds, 1, 1.0, st, False) == pytest.approx(ds * st.step_increase)
    assert _next_step(ds, 5, 1.0, st, False) == pytest.approx(ds * 4 / 5)
    assert _next_step(ds, 8, 1.0, st, False) == pytest.approx(ds * st.step_decrease)
    steps = [_next_step(ds, n, 1.0, st, False) for n in range(1, 12)]
    assert np.all(np.diff(steps) <= 0.0)
    # a tangent turn of twice the nominal angle (half the rejection angle) halves the step
    alpha = math.acos(_MIN_TANGENT_COS)
    assert _next_step(ds, 1, math.cos(alpha), st, False) == pytest.approx(ds * 0.5)
    assert _next_step(ds, 1, math.cos(0.8 * alpha), st, False) == pytest.approx(ds / 1.6)
    # no growth on the step that follows a rejection
    assert _next_step(ds, 1, 1.0, st, True) == pytest.approx(ds)
    # with a small iteration cap a single-matrix correction still lets the step grow
    st2 = st.replace(newton_max_iter=2)
    assert _next_step(ds, 1, 1.0, st2, False) == pytest.approx(ds * st.step_increase)
    assert _next_step(ds, 2, 1.0, st2, False) == pytest.approx(ds)


def test_stiff_family_closed_form_and_step_sequence() -> None:
    prob, hb = _stiff_circle()
    st = Settings(ds=0.01, ds_max=2.0)
    br = continue_cycles(prob, hb, 0, (-1.0, MU_END), ntst=40, settings=st)
    assert br.status is Status.REACHED_BOUND and br.p[-1, 0] == MU_END, br.message
    mu = br.p[:, 0]
    assert np.all(mu > 0.0)
    # every orbit is the closed-form one: radius at the mesh points (where collocation is
    # superconvergent), period, multiplier (measured: 1e-8 at mu = 0.94, where the orbit has
    # its slow passage; 6e-11 relative; 7e-10)
    period = 2 * math.pi / (W * np.sqrt(1.0 - A * A * mu))
    assert np.max(np.abs(br.period - period) / period) < 1e-8
    for i in range(len(br)):
        X = br.nodes[i][:: br.ncol]
        assert np.max(np.abs(np.hypot(X[:, 0], X[:, 1]) - math.sqrt(mu[i]))) < 1e-7
        m = br.multipliers[i]
        nontrivial = m[1 - np.argmin(np.abs(m - 1.0))]
        assert abs(abs(nontrivial) - math.exp(-2 * mu[i] * br.period[i])) < 1e-7
    ds = np.diff(br.arclength)
    # the step never grows by more than step_increase from one orbit to the next
    assert np.all(ds[1:] <= ds[:-1] * st.step_increase * (1 + 1e-9))
    # it shrank on the way (the radial law limits the corrector) and grew back: no ratchet
    # (measured: down to 0.041 after 0.048, then up to ds_max)
    shrinks = np.flatnonzero(ds[1:-1] < ds[:-2]) + 1
    assert shrinks.size > 0
    k = int(shrinks[0])
    assert np.max(ds[k:-1]) >= 10.0 * ds[k]
    # fewer orbits than the growth-only rule on an estimate of full-Newton iterations
    # (90 orbits to mu = 0.95 at commit 809621e; 56 with the work-based control)
    assert len(br) <= 70


@pytest.mark.parametrize("ds_max", [0.03, 0.1, 0.2])
def test_family_end_at_a_hopf_point_whatever_the_steps(ds_max: float) -> None:
    """r' = r (mu (1 - mu) - r^2), theta' = 1: the family from mu = 0 ends at the Hopf point
    mu = 1; the last orbit lies within 1e-4 of it whatever the step sequence (measured:
    ~1e-5; without closing in, within a step: 1e-3 with ds_max = 0.1)."""

    def f(x, p):
        a = p[0] * (1.0 - p[0])
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([a * x[0] - x[1] - x[0] * r2, x[0] + a * x[1] - x[1] * r2])

    prob = Problem(f, [0.0, 0.0], [0.0], names=("mu",))
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), np.array([0.0]), True, data={"omega": 1.0, "q": q})
    br = continue_cycles(prob, hb, 0, (-1.0, 2.0), settings=Settings(ds=0.01, ds_max=ds_max))
    assert br.status is Status.CONVERGED and "Hopf point" in br.message, br.message
    mu = br.p[:, 0]
    assert np.all((mu > 0) & (mu < 1))
    assert abs(mu[-1] - 1.0) < 1e-4
    # the closed form on every orbit, the last (closest to the Hopf point) included
    for i in range(len(br)):
        X = br.nodes[i][:: br.ncol]
        assert np.max(np.abs(np.hypot(X[:, 0], X[:, 1]) - math.sqrt(mu[i] * (1 - mu[i])))) < 1e-8


def test_hopf_normal_form_steps_grow_to_ds_max() -> None:
    """On an easy family (one assembly per correction) the step grows by step_increase per
    orbit up to ds_max, as with the earlier rule."""
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), prob.p0, True, data={"omega": 1.0, "q": q})
    st = Settings(ds=0.01, ds_max=0.1)
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=st)
    ds = np.diff(br.arclength)[:-1]  # the last step lands on the bound
    k = int(np.flatnonzero(ds >= st.ds_max * (1 - 1e-12))[0])
    assert np.allclose(ds[1 : k + 1] / ds[:k], np.minimum(st.step_increase, st.ds_max / ds[:k]))
    assert np.allclose(ds[k:], st.ds_max)
    for i in range(len(br)):
        assert abs(br.min_max(i)[1][0] - math.sqrt(br.p[i, 0])) < 1e-6


def _family_with_corrupted_transfers(monkeypatch):
    """The Hopf normal form's family with every orbit moved to an adapted mesh set to NaN
    (standing for an interpolant outside Newton's region, as on the stiff UAV orbits)."""
    calls = {"n": 0}
    transfer = Collocation.transfer

    def corrupt_orbit(self, X, other):
        calls["n"] += 1
        out = transfer(self, X, other)
        # the orbit is transferred first, then the tangent (see continue_cycles)
        return np.full_like(out, np.nan) if calls["n"] % 2 == 1 else out

    monkeypatch.setattr(Collocation, "transfer", corrupt_orbit)
    prob = hopf_normal_form(0.0, 1.0, -1.0)
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), prob.p0, True, data={"omega": 1.0, "q": q})
    st = Settings(ds=0.01, ds_max=0.05)
    return continue_cycles(prob, hb, 0, (-1.0, 1.0), ntst=20, settings=st)


def test_failed_correction_after_mesh_adaptation_retries_on_the_old_mesh(monkeypatch) -> None:
    """An orbit moved to an adapted mesh from which the corrector fails (here: its transfer
    corrupted to NaN) is put back on its old mesh and the step retried there: the family is
    the closed form all the way, every adaptation is undone, and the next one comes the
    usual 3 accepted steps later."""
    br = _family_with_corrupted_transfers(monkeypatch)
    c = br.counters
    assert br.status is Status.REACHED_BOUND, br.message
    assert c["mesh_adaptations"] >= 3
    assert c["mesh_reverts"] == c["mesh_adaptations"] == c["rejected_steps"]
    # an adaptation after every 3 accepted steps (orbit 0 is the start, the last orbit the
    # landing on the bound)
    assert c["mesh_adaptations"] == (len(br) - 2) // 3
    assert np.all(np.isfinite(br.nodes))
    for i in range(len(br)):
        assert abs(br.min_max(i)[1][0] - math.sqrt(br.p[i, 0])) < 1e-6
    assert np.allclose(br.period, 2 * math.pi, atol=1e-8)


def test_failed_step_from_a_moved_orbit_is_not_retried_with_full_newton(monkeypatch) -> None:
    """A chord failure from an orbit just moved to an adapted mesh undoes the adaptation at
    once: no full-Newton retry from the moved orbit (it never converged on the UAV's stiff
    family and cost one assembly each), while ordinary steps keep it. The family is still the
    closed form, every adaptation undone."""
    from continuation._cycles import _Solver

    full_newton_from_nan = {"n": 0}
    iterate = _Solver._iterate

    def spy(self, col, u0, dXref, row, target, chord, **kw):
        if not chord and not np.all(np.isfinite(u0)):
            full_newton_from_nan["n"] += 1
        return iterate(self, col, u0, dXref, row, target, chord, **kw)

    monkeypatch.setattr(_Solver, "_iterate", spy)
    br = _family_with_corrupted_transfers(monkeypatch)
    c = br.counters
    assert br.status is Status.REACHED_BOUND, br.message
    assert c["mesh_adaptations"] >= 3
    assert c["mesh_reverts"] == c["mesh_adaptations"]
    assert full_newton_from_nan["n"] == 0
    for i in range(len(br)):
        assert abs(br.min_max(i)[1][0] - math.sqrt(br.p[i, 0])) < 1e-6
