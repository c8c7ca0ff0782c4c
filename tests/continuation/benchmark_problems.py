"""The problems of design/benchmarks.md as :class:`continuation.Problem` factories.

Shared by the continuation tests (import with ``from benchmark_problems import ...``) and the
benchmark script. Each factory can leave out the analytic Jacobian (``jac=False``) to exercise
the finite-difference path.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from continuation import Problem

# Reference values (design/benchmarks.md; A = closed form, C = high-precision computation).
LORENZ_R_HOPF = 470.0 / 19.0  # A
LORENZ_X_HOPF = 7.95601945787182497130  # A: sqrt(b (r_H - 1))
LORENZ_OMEGA = 9.62453006371575635345  # A: sqrt(1760 / 19)
LORENZ_THIRD_EIG = -41.0 / 3.0  # A
LORENZ_L1 = 2.65518972583671e-4  # C
BRATU = {  # N: (lambda*, max u at the fold), A
    10: (3.498683936586789357, 1.172191052237690936),
    15: (3.506681116784880430, 1.185536815797502066),
    50: (3.513127792615774098, 1.186160672455458302),
}
CUSP_FOLD_BETA1 = 0.384900179459750509  # A: 2 / (3 sqrt 3)
CUSP_FOLD_X = 0.577350269189625765  # A: 1 / sqrt 3


def lorenz(x0=(0.0, 0.0, 0.0), r: float = 0.5, *, jac: bool = True) -> Problem:
    """Lorenz system, p = (r, b, sigma) = (r, 8/3, 10)."""

    def f(x, p):
        r_, b, s = p
        return np.array([s * (x[1] - x[0]), r_ * x[0] - x[1] - x[0] * x[2], x[0] * x[1] - b * x[2]])

    def J(x, p):
        r_, b, s = p
        return np.array([[-s, s, 0.0], [r_ - x[2], -1.0, -x[0]], [x[1], x[0], -b]])

    return Problem(f, x0, [r, 8.0 / 3.0, 10.0], jac=J if jac else None, names=("r", "b", "sigma"))


def brusselator(A: float = 1.0, B: float = 1.0, x0=None, *, jac: bool = True) -> Problem:
    """Brusselator, p = (A, B); equilibrium (A, B / A)."""

    def f(x, p):
        a, b = p
        return np.array([a - (b + 1.0) * x[0] + x[0] ** 2 * x[1], b * x[0] - x[0] ** 2 * x[1]])

    def J(x, p):
        b = p[1]
        return np.array(
            [[-(b + 1.0) + 2 * x[0] * x[1], x[0] ** 2], [b - 2 * x[0] * x[1], -(x[0] ** 2)]]
        )

    x0 = (A, B / A) if x0 is None else x0
    return Problem(f, x0, [A, B], jac=J if jac else None, names=("A", "B"))


def cusp(x0: float, beta1: float, beta2: float = 1.0) -> Problem:
    """Cusp normal form x' = beta1 + beta2 x - x^3, p = (beta1, beta2)."""

    def f(x, p):
        return np.array([p[0] + p[1] * x[0] - x[0] ** 3])

    return Problem(f, [x0], [beta1, beta2], names=("beta1", "beta2"))


def bogdanov_takens(s: float, x0, beta1: float, beta2: float, *, jac: bool = True) -> Problem:
    """BT normal form x' = y, y' = beta1 + beta2 x + x^2 + s x y, p = (beta1, beta2)."""

    def f(x, p):
        return np.array([x[1], p[0] + p[1] * x[0] + x[0] ** 2 + s * x[0] * x[1]])

    def J(x, p):
        return np.array([[0.0, 1.0], [p[1] + 2 * x[0] + s * x[1], s * x[0]]])

    return Problem(f, x0, [beta1, beta2], jac=J if jac else None, names=("beta1", "beta2"))


def hopf_normal_form(mu: float, omega: float, sigma: float) -> Problem:
    """Planar Hopf normal form, p = (mu, omega, sigma).

    x' = mu x - omega y + sigma x r^2, y' = omega x + mu y + sigma y r^2.
    """

    def f(x, p):
        m, w, s = p
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([m * x[0] - w * x[1] + s * x[0] * r2, w * x[0] + m * x[1] + s * x[1] * r2])

    return Problem(f, [0.0, 0.0], [mu, omega, sigma], names=("mu", "omega", "sigma"))


def bratu(
    N: int, *, sparse: bool = True, jac: bool = True, lam: float = 0.0, u0: float = 0.0
) -> Problem:
    """Bratu-Gelfand u'' + lam e^u = 0, u(0) = u(1) = 0, N interior nodes, p = (lam,)."""
    h = 1.0 / (N + 1)
    off = np.full(N - 1, 1.0 / h**2)

    def f(u, p):
        up = np.concatenate([[0.0], u, [0.0]])
        return (up[2:] - 2.0 * up[1:-1] + up[:-2]) / h**2 + p[0] * np.exp(u)

    def J(u, p):
        M = sp.diags([off, -2.0 / h**2 + p[0] * np.exp(u), off], [-1, 0, 1], format="csc")
        return M if sparse else M.toarray()

    def dfdp(u, p):
        return np.exp(u)[:, None]

    return Problem(
        f, np.full(N, u0), [lam], jac=J if jac else None, dfdp=dfdp if jac else None, names=("lam",)
    )


def neutral_saddle() -> Problem:
    """A branch x = 0 along which a real pair ±λ has λ1 + λ2 = mu crossing zero at mu = 0.

    x1' = mu x1 + x2, x2' = x1 + x1^2 (eigenvalues (mu ± sqrt(mu^2 + 4)) / 2: a saddle for all
    mu), and an uncoupled stable focus x3' = -x3 - 5 x4, x4' = 5 x3 - x4 (eigenvalues -1 ± 5i),
    so a complex pair is present but never crosses. The sum-zero (bialternate) test changes
    sign at mu = 0: a neutral saddle, not a Hopf point.
    """

    def f(x, p):
        return np.array(
            [p[0] * x[0] + x[1], x[0] + x[0] ** 2, -x[2] - 5.0 * x[3], 5.0 * x[2] - x[3]]
        )

    return Problem(f, np.zeros(4), [-1.0], names=("mu",))


STIFF12_RATES = np.logspace(0.0, 3.0, 10)
"""Relaxation rates 1 .. 1000 of :func:`stiff12`'s ten driven states [1/s]."""


def stiff12(*, jac: bool = True) -> Problem:
    """Brusselator (A = 1) driving ten relaxation states z_i' = -k_i (z_i - u), fed back.

    Equilibrium (1, B, 1, ..., 1) for every B; eigenvalues down to about -1000: a stiff cycle
    problem of the size of the target application (parameters (A, B), start B = 2).
    """
    rates = STIFF12_RATES

    def f(x, p):
        u, v, z = x[0], x[1], x[2:]
        du = p[0] - (p[1] + 1) * u + u * u * v + 0.005 * np.sum(z - u)
        return np.concatenate([[du, p[1] * u - u * u * v], -rates * (z - u)])

    def J(x, p):
        u, v = x[0], x[1]
        M = np.zeros((12, 12))
        M[0, 0] = -(p[1] + 1) + 2 * u * v - 0.05
        M[0, 1] = u * u
        M[0, 2:] = 0.005
        M[1, 0] = p[1] - 2 * u * v
        M[1, 1] = -u * u
        M[2:, 0] = rates
        M[np.arange(2, 12), np.arange(2, 12)] = -rates
        return M

    return Problem(f, np.concatenate([[1.0, 2.0], np.ones(10)]), [1.0, 2.0], jac=J if jac else None)


def stiff12_hopf(prob: Problem) -> tuple[np.ndarray, float]:
    """Hopf point of :func:`stiff12` along its equilibria (1, B, 1, ..., 1): ``(x, B)``.

    Bisection (60 halvings of [1.5, 2.5]) on the sign of the leading real part of the dense
    Jacobian; B is the upper end of the final bracket (on the unstable side).
    """
    lo, hi = 1.5, 2.5
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        x_mid = np.concatenate([[1.0, mid], np.ones(10)])
        growth = np.max(np.linalg.eigvals(prob.jac_x_dense(x_mid, np.array([1.0, mid]))).real)
        lo, hi = (lo, mid) if growth > 0 else (mid, hi)
    return np.concatenate([[1.0, hi], np.ones(10)]), hi
