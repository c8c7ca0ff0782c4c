"""Normal-form coefficients against closed forms (benchmarks.md) and invariance checks.

References: the planar Hopf and Bautin normal forms (closed form, l1 = 2 sigma / w, l2 = 4 s / w
in the MATCONT/Kuznetsov normalisation), the Brusselator (closed form), the Lorenz system
(published high-precision value), the cusp and Bogdanov-Takens normal forms (closed form), and
the same normal forms seen through a nonlinear near-identity change of coordinates (the
coefficients are invariant, but every term of the formulas then contributes).
"""

from __future__ import annotations

import numpy as np
import pytest

from continuation._normal_forms import (
    MultilinearForms,
    bogdanov_takens_coefficients,
    bt_vectors,
    cusp_coefficient,
    first_lyapunov_coefficient,
    fold_vectors,
    hopf_coefficients,
    hopf_vectors,
    second_lyapunov_coefficient,
)
from continuation._problem import Problem
from continuation._status import ContinuationError

LORENZ_L1 = 2.65518972583671e-4  # benchmarks.md (C)


# -- fixtures --------------------------------------------------------------------------------
def bautin(x, p):
    """r' = r (b1 + b2 r^2 + s r^4), theta' = w + g r^2 in Cartesian coordinates."""
    b1, b2, s, w, g = p
    r2 = x[0] ** 2 + x[1] ** 2
    re = b1 + b2 * r2 + s * r2**2
    im = w + g * r2
    return np.array([re * x[0] - im * x[1], im * x[0] + re * x[1]])


def bautin_jac(x, p):
    b1, b2, s, w, g = p
    r2 = x[0] ** 2 + x[1] ** 2
    re = b1 + b2 * r2 + s * r2**2
    im = w + g * r2
    dre = (b2 + 2 * s * r2) * 2 * x
    dim = g * 2 * x
    return np.array(
        [
            [re + dre[0] * x[0] - dim[0] * x[1], dre[1] * x[0] - im - dim[1] * x[1]],
            [im + dim[0] * x[0] + dre[0] * x[1], dim[1] * x[0] + re + dre[1] * x[1]],
        ]
    )


def warped(g, a=0.7, b=-0.4, c=0.5, e=0.3, k=0.8):
    """The field ``g`` of R^3 seen in coordinates x = T2(T1(y)), both near-identity.

    T1(y) = (y1, y2 + a y1^2 + c y1 y3, y3), T2(z) = (z1 + b z2^2 + e z2^3, z2, z3 + k z1 z2):
    explicit inverses, identity linear part, so normal-form coefficients are unchanged.
    """

    def f(x, p):
        z2 = x[1]
        z1 = x[0] - b * z2**2 - e * z2**3
        z3 = x[2] - k * z1 * z2
        y1, y3 = z1, z3
        y2 = z2 - a * y1**2 - c * y1 * y3
        y = np.array([y1, y2, y3])
        gy = g(y, p)
        DT1 = np.array([[1, 0, 0], [2 * a * y1 + c * y3, 1, c * y1], [0, 0, 1]])
        DT2 = np.array([[1, 2 * b * z2 + 3 * e * z2**2, 0], [0, 1, 0], [k * z2, k * z1, 1]])
        return DT2 @ (DT1 @ gy)

    return f


def bautin3(y, p):
    """Bautin normal form plus a stable direction driven by the oscillator."""
    return np.append(bautin(y[:2], p), -y[2] + y[0] ** 2 - 0.5 * y[0] * y[1])


def brusselator(x, p):
    A, B = p
    return np.array([A - (B + 1) * x[0] + x[0] ** 2 * x[1], B * x[0] - x[0] ** 2 * x[1]])


def brusselator_jac(x, p):
    B = p[1]
    return np.array([[-(B + 1) + 2 * x[0] * x[1], x[0] ** 2], [B - 2 * x[0] * x[1], -(x[0] ** 2)]])


def lorenz(x, p):
    r, b, s = p
    return np.array([s * (x[1] - x[0]), r * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - b * x[2]])


def lorenz_jac(x, p):
    r, b, s = p
    return np.array([[-s, s, 0.0], [r - x[2], -1.0, -x[0]], [x[1], x[0], -b]])


# -- multilinear forms -----------------------------------------------------------------------
@pytest.mark.parametrize("with_jac", [False, True])
def test_forms_match_polynomial_derivatives(with_jac):
    """B, C, D, E of a polynomial field against its exact derivatives, complex directions."""
    rng = np.random.default_rng(1)
    n = 3
    Q = rng.normal(size=(n, n, n))
    Q = (Q + Q.transpose(0, 2, 1)) / 2
    K = rng.normal(size=(n, n))  # f_i += K_i . x^4 along x_{i}: x_j^4 terms

    def f(x, p):
        return np.einsum("ijk,j,k->i", Q, x, x) + K @ x**3 + p[0] * x**5

    def jac(x, p):
        return 2 * np.einsum("ijk,k->ij", Q, x) + 3 * K * x**2 + np.diag(5 * p[0] * x**4)

    x0 = rng.normal(size=n) * 0.5
    prob = Problem(f, x0, [0.3], jac=jac if with_jac else None)
    F = MultilinearForms(prob, x0, np.array([0.3]))
    u, v, w, z, r = (rng.normal(size=n) + 1j * rng.normal(size=n) for _ in range(5))
    B_ref = 2 * np.einsum("ijk,j,k->i", Q, u, v) + 6 * K @ (x0 * u * v) + 20 * 0.3 * x0**3 * u * v
    C_ref = 6 * K @ (u * v * w) + 60 * 0.3 * x0**2 * u * v * w
    D_ref = 120 * 0.3 * x0 * u * v * w * z
    E_ref = 120 * 0.3 * u * v * w * z * r
    # Stated accuracies (module docstring), relative to the size of the reference.
    tol = (
        {2: 1e-9, 3: 1e-8, 4: 1e-6, 5: 1e-5}
        if not with_jac
        else {2: 1e-11, 3: 1e-9, 4: 1e-7, 5: 1e-6}
    )
    for got, ref, k in [
        (F.B(u, v), B_ref, 2),
        (F.C(u, v, w), C_ref, 3),
        (F.D(u, v, w, z), D_ref, 4),
        (F.E(u, v, w, z, r), E_ref, 5),
    ]:
        assert np.linalg.norm(got - ref) <= tol[k] * np.linalg.norm(ref), k


def test_eigenvector_normalisation():
    A = np.array([[0.1, -2.0, 0.3], [2.0, 0.1, 0.0], [0.0, 0.5, -3.0]])
    lam = np.linalg.eigvals(A)
    omega = float(np.max(lam.imag))
    shift = lam[np.argmax(lam.imag)].real
    A = A - shift * np.eye(3)  # put the pair on the imaginary axis
    q, pv = hopf_vectors(A, omega)
    assert np.linalg.norm(A @ q - 1j * omega * q) < 1e-12
    assert np.linalg.norm(A.T @ pv + 1j * omega * pv) < 1e-12
    assert abs(np.vdot(q, q) - 1) < 1e-14 and abs(np.vdot(pv, q) - 1) < 1e-13
    with pytest.raises(ContinuationError, match="omega"):
        hopf_vectors(A, -1.0)


# -- Hopf: l1 ----------------------------------------------------------------------------------
@pytest.mark.parametrize("with_jac", [False, True])
@pytest.mark.parametrize(("sigma", "omega"), [(-1.0, 1.0), (1.0, 2.0), (0.25, 0.5), (-3.0, 7.0)])
def test_l1_planar_hopf_normal_form(sigma, omega, with_jac):
    p = np.array([0.0, sigma, 0.4, omega, 0.6])  # quintic and frequency terms do not enter l1
    prob = Problem(bautin, [0.0, 0.0], p, jac=bautin_jac if with_jac else None)
    l1 = first_lyapunov_coefficient(prob, np.zeros(2), p, omega)
    assert abs(l1 - 2 * sigma / omega) <= 1e-8 * abs(2 * sigma / omega)


@pytest.mark.parametrize("with_jac", [False, True])
@pytest.mark.parametrize("A", [1.0, 0.3, 2.0, 4.5])
def test_l1_brusselator_closed_form(A, with_jac):
    B = 1 + A**2
    x = np.array([A, B / A])
    prob = Problem(brusselator, x, [A, B], jac=brusselator_jac if with_jac else None)
    l1 = first_lyapunov_coefficient(prob, x, np.array([A, B]), A)
    ref = -(A**2 + 2) / (2 * A * (2 * A**2 + 1))
    if A == 1.0:
        assert abs(l1 - (-0.5)) < 1e-4
    # Measured: <= 2e-7 relative with the finite-difference Jacobian (its error dominates),
    # ~1e-11 with the analytic one.
    assert abs(l1 - ref) <= (1e-6 if not with_jac else 1e-9) * abs(ref)


@pytest.mark.parametrize("with_jac", [False, True])
def test_l1_lorenz(with_jac):
    r, b = 470 / 19, 8 / 3
    xs = np.sqrt(b * (r - 1))
    x = np.array([xs, xs, r - 1])
    p = np.array([r, b, 10.0])
    prob = Problem(lorenz, x, p, jac=lorenz_jac if with_jac else None)
    omega = np.sqrt(1760 / 19)
    F = MultilinearForms(prob, x, p)
    l1 = first_lyapunov_coefficient(prob, x, p, omega, forms=F)
    # Measured: 3e-6 relative with the finite-difference Jacobian, 1e-9 with the analytic one.
    assert abs(l1 / LORENZ_L1 - 1) < (1e-5 if not with_jac else 1e-8)
    assert l1 > 0  # subcritical
    # Given eigenvectors (also the other branch C-, by symmetry the same l1) agree.
    q, pv = hopf_vectors(F.A, omega)
    assert first_lyapunov_coefficient(prob, x, p, omega, q * 1j, pv * 1j) == pytest.approx(l1)
    xm = np.array([-xs, -xs, r - 1])
    assert first_lyapunov_coefficient(prob, xm, p, omega) == pytest.approx(l1, rel=1e-5)


def test_l1_warped_bautin_is_invariant():
    """l1 = 2 b2 / w through a nonlinear change of coordinates with a coupled stable mode."""
    f = warped(bautin3)
    for b2, omega in [(-0.7, 1.3), (0.4, 0.8)]:
        p = np.array([0.0, b2, 0.3, omega, 0.9])
        prob = Problem(f, np.zeros(3), p)
        l1 = first_lyapunov_coefficient(prob, np.zeros(3), p, omega)
        assert abs(l1 - 2 * b2 / omega) < 1e-7 * abs(2 * b2 / omega)


# -- Hopf: l2 ----------------------------------------------------------------------------------
@pytest.mark.parametrize(("s", "omega", "g"), [(-1.0, 1.0, 0.0), (0.5, 2.0, 0.0), (2.0, 0.7, 1.5)])
def test_l2_bautin_normal_form(s, omega, g):
    p = np.array([0.0, 0.0, s, omega, g])
    prob = Problem(bautin, [0.0, 0.0], p, jac=bautin_jac)
    coef = hopf_coefficients(prob, np.zeros(2), p, omega)
    assert abs(coef.l1) < 1e-10
    assert abs(coef.c1.imag - 2 * g) < 1e-8  # theta' = w + g r^2 gives Im c1 = 2 g
    assert abs(coef.l2 - 4 * s / omega) < 1e-6 * abs(4 * s / omega)
    prob_fd = Problem(bautin, [0.0, 0.0], p)
    l2 = second_lyapunov_coefficient(prob_fd, np.zeros(2), p, omega)
    assert abs(l2 - 4 * s / omega) < 1e-5 * abs(4 * s / omega)


@pytest.mark.parametrize(("s", "g"), [(-1.0, 0.0), (0.6, -0.8)])
def test_l2_warped_bautin_is_invariant(s, g):
    """Every term of the l2 formula contributes here; l2 must still be 4 s / w."""
    omega = 1.1
    p = np.array([0.0, 0.0, s, omega, g])
    prob = Problem(warped(bautin3), np.zeros(3), p)
    coef = hopf_coefficients(prob, np.zeros(3), p, omega)
    assert abs(coef.l1) < 1e-7
    assert abs(coef.l2 - 4 * s / omega) < 1e-4 * abs(4 * s / omega)


# -- fold, cusp, Bogdanov-Takens ------------------------------------------------------------------
def cusp_nf(x, p):
    return np.array([p[0] + p[1] * x[0] + p[2] * x[0] ** 3])


@pytest.mark.parametrize("kappa", [-1.0, 2.5])
def test_cusp_coefficient(kappa):
    p = np.array([0.0, 0.0, kappa])
    prob = Problem(cusp_nf, [0.0], p)
    assert abs(cusp_coefficient(prob, np.zeros(1), p) - kappa) < 1e-8 * abs(kappa)


def test_cusp_coefficient_warped():
    """A cusp in R^3 (x1' = -x1^3, two stable modes) through the near-identity warp: c = -1."""

    def g(y, p):
        return np.array(
            [-(y[0] ** 3) + p[0] * y[0] * y[1], -y[1] + y[0] ** 2, -2 * y[2] + y[0] * y[1]]
        )

    p = np.array([0.4])
    prob = Problem(warped(g), np.zeros(3), p)
    # Reduced equation on the centre manifold y1 = y1, y2 = y1^2 + ...: y1' = (p0 - 1) y1^3.
    assert abs(cusp_coefficient(prob, np.zeros(3), p) - (p[0] - 1.0)) < 1e-6
    q, pv = fold_vectors(prob.jac_x_dense(np.zeros(3), p))
    assert abs(q @ q - 1) < 1e-14 and abs(pv @ q - 1) < 1e-12


def bt_nf(x, p):
    b1, b2, s = p
    return np.array([x[1], b1 + b2 * x[0] + x[0] ** 2 + s * x[0] * x[1]])


@pytest.mark.parametrize("s", [1.0, -1.0])
def test_bt_coefficients(s):
    p = np.array([0.0, 0.0, s])
    prob = Problem(bt_nf, [0.0, 0.0], p)
    a, b = bogdanov_takens_coefficients(prob, np.zeros(2), p)
    assert abs(abs(a) - 1) < 1e-9 and abs(abs(b) - 1) < 1e-9 and abs(a * b - s) < 1e-9
    q0, q1, p0, p1 = bt_vectors(prob.jac_x_dense(np.zeros(2), p))
    A = prob.jac_x_dense(np.zeros(2), p)
    assert np.linalg.norm(A @ q1 - q0) < 1e-12 and np.linalg.norm(A.T @ p0 - p1) < 1e-12
    assert abs(p0 @ q0 - 1) < 1e-12 and abs(p1 @ q1 - 1) < 1e-12 and abs(p0 @ q1) < 1e-12


def test_bt_coefficients_warped():
    """BT normal form in R^3 with a stable mode, warped: a b and |a|, |b| are invariant."""

    def g(y, p):
        return np.array([y[1], y[0] ** 2 + p[0] * y[0] * y[1], -y[2] + y[0] * y[1]])

    for s in (1.0, -1.0):
        p = np.array([s])
        prob = Problem(warped(g), np.zeros(3), p)
        a, b = bogdanov_takens_coefficients(prob, np.zeros(3), p)
        assert abs(abs(a) - 1) < 1e-7 and abs(a * b - s) < 1e-7


def test_bad_input():
    prob = Problem(cusp_nf, [0.0], [0.0, 0.0, -1.0])
    with pytest.raises(ContinuationError, match="x has shape"):
        cusp_coefficient(prob, np.zeros(2), np.zeros(3))
    with pytest.raises(ContinuationError, match="scale"):
        MultilinearForms(prob, np.zeros(1), np.zeros(3), scale=0.0)
    with pytest.raises(ContinuationError, match="jacobian has shape"):
        MultilinearForms(prob, np.zeros(1), np.zeros(3), jacobian=np.eye(2))
    hopf = Problem(bautin, [0.0, 0.0], [0.0, -1.0, 0.0, 1.0, 0.0])
    with pytest.raises(ContinuationError, match="omega"):
        first_lyapunov_coefficient(hopf, np.zeros(2), hopf.p0, 0.0)
    with pytest.raises(ContinuationError, match="q and pvec"):
        first_lyapunov_coefficient(hopf, np.zeros(2), hopf.p0, 1.0, np.ones(3), np.ones(3))
