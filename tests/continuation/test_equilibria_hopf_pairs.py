"""Several Hopf crossings in one continuation step, and the stability threshold on stiff fields.

References (closed form): two decoupled Hopf normal forms on the trivial branch ``x = 0``,

    z1' = (mu + i w1) z1 + s1 z1 |z1|^2,     z2' = (e (mu - c) + i w2) z2 + s2 z2 |z2|^2,

with Hopf points at ``mu = 0`` (``omega = w1``, ``l1 = 2 s1 / w1``) and ``mu = c``
(``omega = w2``, ``l1 = 2 s2 / w2``; ``e = +-1`` is the direction in which the second pair
crosses); and a fold ``x' = lam + x^2`` beside fast stable states (rates up to 3e3), whose
branch ``x = +-sqrt(-lam)`` has the eigenvalue ``2x``.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuation import Problem, Settings, continue_equilibria

W1, W2, C = 1.0, 2.0, 0.02


def two_pairs(e: float, s1: float = -1.0, s2: float = 1.0) -> Problem:
    def f(x, p):
        mu = p[0]
        r1 = x[0] ** 2 + x[1] ** 2
        r2 = x[2] ** 2 + x[3] ** 2
        a2 = e * (mu - C)
        return np.array(
            [
                mu * x[0] - W1 * x[1] + s1 * r1 * x[0],
                W1 * x[0] + mu * x[1] + s1 * r1 * x[1],
                a2 * x[2] - W2 * x[3] + s2 * r2 * x[2],
                W2 * x[2] + a2 * x[3] + s2 * r2 * x[3],
            ]
        )

    def J(x, p):
        mu = p[0]
        a2 = e * (mu - C)
        M = np.zeros((4, 4))
        M[:2, :2] = [[mu, -W1], [W1, mu]]
        M[2:, 2:] = [[a2, -W2], [W2, a2]]
        r1 = x[0] ** 2 + x[1] ** 2
        r2 = x[2] ** 2 + x[3] ** 2
        for s, r, o in ((s1, r1, 0), (s2, r2, 2)):
            a, b = x[o], x[o + 1]
            M[o : o + 2, o : o + 2] += s * np.array(
                [[r + 2 * a * a, 2 * a * b], [2 * a * b, r + 2 * b * b]]
            )
        return M

    return Problem(f, np.zeros(4), [-0.04], jac=J, names=("mu",))


@pytest.mark.parametrize("e", [1.0, -1.0])
@pytest.mark.parametrize("ds", [0.1, 0.004])
def test_two_hopf_crossings_in_one_step(e, ds):
    """ds = 0.1 puts both crossings (mu = 0 and 0.02) into the first step: the unstable
    count goes 0 -> 4 (e = +1) or 2 -> 2 (e = -1) and the bialternate sign does not change.
    ds = 0.004: the ordinary case, one crossing per step, for comparison."""
    prob = two_pairs(e)
    br = continue_equilibria(
        prob, 0, (-0.04, 0.5), Settings(ds=ds, ds_max=max(ds, 0.1)), direction="forward"
    )
    hbs = [sp for sp in br.special_points if sp.kind == "HB"]
    assert len(hbs) == 2, [(sp.label, sp.p[0]) for sp in br.special_points]
    h0, h1 = sorted(hbs, key=lambda sp: sp.p[0])
    assert h0.converged and h1.converged
    assert abs(h0.p[0]) < 1e-10 and abs(h1.p[0] - C) < 1e-10
    assert h0.data["omega"] == pytest.approx(W1, rel=1e-10)
    assert h1.data["omega"] == pytest.approx(W2, rel=1e-10)
    # l1 = 2 sigma / omega, sigma the cubic coefficient; the second pair's sigma is s2 = +1
    # whatever the direction e of its crossing
    assert h0.data["l1"] == pytest.approx(-2.0 / W1, rel=1e-8)
    assert h1.data["l1"] == pytest.approx(2.0 / W2, rel=1e-8)
    # each point changes the unstable count by 2, in the direction of its pair
    before = 0 if e > 0 else 2
    assert h0.unstable_change == (before, before + 2)
    assert h1.unstable_change == ((before + 2, 4) if e > 0 else (4, 2))
    # bracket order along the branch follows the parameter
    assert h0.bracket[1] <= h1.bracket[0] + 1e-12


def test_no_spurious_hopf_when_pairs_do_not_cross():
    """Two pairs moving without crossing the axis (both stable throughout): no HB."""
    prob = two_pairs(1.0)
    br = continue_equilibria(
        prob.with_start(np.zeros(4), [-0.5]), 0, (-0.5, -0.1), Settings(ds=0.1, ds_max=0.4)
    )
    assert [sp.kind for sp in br.special_points if sp.kind != "EP"] == []
    assert np.all(br.n_unstable == 0)


RATES = np.logspace(0.0, np.log10(3e3), 8)


def stiff_fold() -> Problem:
    """x' = lam + x^2 with fast states z_i' = -k_i (z_i - x), k up to 3e3."""

    def f(y, p):
        x, z = y[0], y[1:]
        return np.concatenate([[p[0] + x * x], -RATES * (z - x)])

    def J(y, p):
        M = np.diag(np.concatenate([[2 * y[0]], -RATES]))
        M[1:, 0] = RATES
        return M

    return Problem(f, np.zeros(9), [0.0], jac=J, names=("lam",))


@pytest.mark.parametrize("x", [5e-5 / 2, -5e-5 / 2])
def test_small_real_eigenvalue_next_to_a_fold_counts_on_a_stiff_field(x):
    """Re(lambda) = 2x = +-5e-5 beside eigenvalues down to -3e3.

    The unstable threshold is relative: stability_tol * max(1, max|lambda|) = 1e-10 * 3e3
    = 3e-7, far below 5e-5, so the eigenvalue counts on the unstable side of the fold.
    """
    prob = stiff_fold()
    lam = -(x * x)
    y0 = np.concatenate([[x], np.full(8, x)])
    br = continue_equilibria(
        prob.with_start(y0, [lam]), 0, (-1.0, 1.0), Settings(ds=1e-6, ds_max=1e-6, max_steps=3)
    )
    ev = br.eigenvalues[br.start_index]
    assert np.max(np.abs(ev)) == pytest.approx(3e3, rel=1e-3)
    assert np.max(ev.real) == pytest.approx(max(2 * x, -1.0), rel=1e-6)
    assert br.n_unstable[br.start_index] == (1 if x > 0 else 0)


def test_fold_on_stiff_field_changes_the_count_by_one():
    prob = stiff_fold()
    x0 = -0.3
    y0 = np.full(9, x0)
    br = continue_equilibria(
        prob.with_start(y0, [-(x0**2)]), 0, (-1.0, 0.5), Settings(ds=1e-2, ds_max=0.05)
    )
    (lp,) = [sp for sp in br.special_points if sp.kind == "LP"]
    assert abs(lp.p[0]) < 1e-10 and abs(lp.x[0]) < 1e-5
    assert sorted(lp.unstable_change) == [0, 1]
    # one unstable eigenvalue exactly on the upper half x > 0 (away from the threshold 3e-7)
    away = np.abs(br.x[:, 0]) > 1e-6
    assert np.array_equal(br.n_unstable[away], (br.x[away, 0] > 0).astype(int))


def test_a_hopf_point_refined_from_two_brackets_is_reported_once():
    """The UAV branch at mu = 0.005 (spec set) had HB10 and HB11 at the same point (refined
    from brackets 316 and 317, the second with unstable counts (1, 1)); a double Hopf point,
    two pairs at one state, keeps both (different omega)."""
    from continuation import SpecialPoint
    from continuation._equilibria import _drop_repeated_hopf

    x, p = np.array([0.3, -1.2]), np.array([1.44299869612])

    def hb(index, omega, dx=0.0):
        return SpecialPoint("HB", index, x + dx, p, True, data={"omega": omega})

    pts = [hb(316, 7.7755597546516), hb(317, 7.7755597546520, 1e-12), hb(317, 2.0)]
    kept = _drop_repeated_hopf(pts)
    assert [(q.index, q.data["omega"]) for q in kept] == [(316, 7.7755597546516), (317, 2.0)]
    # a distinct point nearby (1e-6 away) is not a repeat
    assert len(_drop_repeated_hopf([hb(1, 1.0), hb(2, 1.0, 1e-6)])) == 2
