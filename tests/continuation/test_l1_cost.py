"""Cost and accuracy of the first Lyapunov coefficient: difference levels, shared stencils,
and the cheap value along Hopf curves with the accurate one at reported points.

References: the Brusselator's closed form ``l1 = -(A^2 + 2) / (2 A (2 A^2 + 1))`` on its Hopf
curve ``B = 1 + A^2`` (benchmarks.md), and the Bautin normal form's GH point at ``b2 = 0``.
"""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_problems import brusselator

from continuation import Problem, Settings, SpecialPoint, continue_hopf
from continuation._normal_forms import MultilinearForms, first_lyapunov_coefficient


def brusselator_l1(A):
    return -(A**2 + 2) / (2 * A * (2 * A**2 + 1))


# measured relative errors at A = 1.3 / 3.0 (analytic Jacobian): 9e-10 / 9e-9 (one level),
# 9e-12 / 1e-10 (two), 4e-13 / 3e-11 (three); from f alone: 1.2e-8 / 1.3e-6, 2e-9 / 1.4e-8,
# 2e-10 / 3e-9
TOL = {(True, 1): 1e-7, (True, 2): 1e-9, (True, 3): 1e-10,
       (False, 1): 1e-5, (False, 2): 1e-7, (False, 3): 1e-8}  # fmt: skip


@pytest.mark.parametrize("with_jac", [True, False])
@pytest.mark.parametrize("levels", [1, 2, 3])
@pytest.mark.parametrize("A", [0.4, 1.3, 3.0])
def test_levels_accuracy_against_closed_form(A, levels, with_jac):
    B = 1 + A * A
    prob = brusselator(A, B, x0=[A, B / A], jac=with_jac)
    forms = MultilinearForms(prob, np.array([A, B / A]), np.array([A, B]), levels=levels)
    l1 = first_lyapunov_coefficient(prob, forms.x, forms.p, A, forms=forms)
    ref = brusselator_l1(A)
    assert abs(l1 - ref) <= TOL[with_jac, levels] * abs(ref)


def test_stencils_are_shared_between_forms():
    """All B(q, .), B(conj q, .) use the points x +- h Re q, x +- h Im q: evaluated once.

    Per Richardson level: 2 directions x 2 points for the B terms, 3 direction pairs (Re Re,
    Re Im, Im Im: the mixed pair is symmetric) x 4 points for C(q, q, conj q), minus the
    centre x, which the C stencils along one direction hit twice; plus A itself. Without
    sharing the same l1 took 97 Jacobians (measured at three levels).
    """
    A = 1.3
    B = 1 + A * A
    prob = brusselator(A, B, x0=[A, B / A])
    for levels in (1, 2, 3):
        forms = MultilinearForms(prob, np.array([A, B / A]), np.array([A, B]), levels=levels)
        first_lyapunov_coefficient(prob, forms.x, forms.p, A, forms=forms)
        assert forms.njev == 12 * levels + 1


def test_bad_levels_are_refused():
    prob = brusselator(1.0, 2.0, x0=[1.0, 2.0])
    with pytest.raises(ValueError, match="levels"):
        MultilinearForms(prob, np.array([1.0, 2.0]), np.array([1.0, 2.0]), levels=4)


def test_hopf_curve_cheap_l1_and_accurate_reported_values():
    A = 1.3
    x0, p0 = [A, (1 + A * A) / A], [A, 1 + A * A]
    prob = brusselator(A, p0[1], x0=x0)
    hb = SpecialPoint("HB", 0, x0, p0, True, data={"omega": A})
    curve = continue_hopf(prob, hb, (0, 1), [(0.1, 5.0), (0.0, 30.0)], Settings(ds=0.01))
    A_ = curve.p[:, 0]
    # along the curve: the two-level value (relative 1e-10 measured for this field)
    assert np.max(np.abs(curve.l1 - brusselator_l1(A_)) / np.abs(brusselator_l1(A_))) < 1e-8
    # at the reported end points: the three-level value
    for ep in (sp for sp in curve.special_points if sp.kind == "EP"):
        ref = brusselator_l1(ep.p[0])
        assert abs(ep.data["l1"] - ref) <= 1e-10 * abs(ref)


def bautin(x, p):
    """x' = b1 x - w y + (b2 + s r^2) r^2 x,  y' = w x + b1 y + (b2 + s r^2) r^2 y."""
    b1, b2, s, w = p
    r2 = x[0] ** 2 + x[1] ** 2
    g = b2 * r2 + s * r2 * r2
    return np.array([b1 * x[0] - w * x[1] + g * x[0], w * x[0] + b1 * x[1] + g * x[1]])


def bautin_jac(x, p):
    b1, b2, s, w = p
    a, b = x
    r2 = a * a + b * b
    g = b2 * r2 + s * r2 * r2
    dg = 2 * b2 + 4 * s * r2  # dg/d(r2) * 2
    return np.array(
        [
            [b1 + g + dg * a * a, -w + dg * a * b],
            [w + dg * a * b, b1 + g + dg * b * b],
        ]
    )


@pytest.mark.parametrize("b2_start", [-0.3, 0.25])
def test_gh_sign_change_of_the_cheap_value_is_refined_accurately(b2_start):
    """Hopf curve b1 = 0 with l1 = 2 b2 / w: one GH at b2 = 0 (l2 = 4 s / w), from either side."""
    w, s = 0.9, -1.5
    p0 = [0.0, b2_start, s, w]
    prob = Problem(bautin, np.zeros(2), p0, jac=bautin_jac)
    hb = SpecialPoint("HB", 0, np.zeros(2), p0, True)
    curve = continue_hopf(prob, hb, (0, 1), [(-1, 1), (-0.5, 0.5)], Settings(ds=0.02, ds_max=0.3))
    assert np.max(np.abs(curve.l1 - 2 * curve.p[:, 1] / w)) < 1e-8
    gh = [sp for sp in curve.special_points if sp.kind == "GH"]
    assert len(gh) == 1 and gh[0].converged
    assert abs(gh[0].p[1]) < 1e-8 and abs(gh[0].p[0]) < 1e-10
    assert gh[0].data["l2"] == pytest.approx(4 * s / w, rel=1e-6)
