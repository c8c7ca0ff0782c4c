"""The chord (modified) Newton corrector of the cycle continuation.

References: full Newton on the same collocation system, written here from the residual and
the assembled Jacobian (a second method), and the closed-form orbits of the Hopf normal form
``x' = mu x - w y + sigma x r^2, y' = w x + mu y + sigma y r^2`` (for sigma = -1: the circle
``r^2 = mu`` with period ``2 pi / w``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from benchmark_problems import hopf_normal_form

from continuation import Settings, SpecialPoint, Status, continue_cycles
from continuation._colloc import Collocation
from continuation._cycles import _dXref, _Solver

MU, OMEGA = 0.25, 1.0


def _counter() -> dict:
    return dict.fromkeys(
        ("nfev", "njev", "newton_iterations", "lu_factorizations", "floquet_sweeps"), 0
    )


def _exact_orbit(col: Collocation) -> np.ndarray:
    tau = col.tau_nodes
    r = math.sqrt(MU)
    X = np.column_stack([r * np.cos(2 * math.pi * tau), r * np.sin(2 * math.pi * tau)])
    return col.pack(X, 2 * math.pi / OMEGA, MU)


def _full_newton(col, u, dXref, row, target, tol):
    """Plain Newton: a fresh Jacobian at every iterate; returns (u, iterations)."""
    counter = _counter()
    for it in range(1, 30):
        keep: dict = {}
        G = col.residual(u, dXref, counter, keep)
        M, _ = col.bordered_jacobian(u, dXref, row, counter, keep["F"])
        du = spla.spsolve(M.tocsc(), -np.append(G, float(row @ u) - target))
        u = u + du
        if np.max(np.abs(du)) <= tol * (1.0 + np.max(np.abs(u))):
            return u, it
    raise AssertionError("full Newton did not converge")


def _field_jacobian(x: np.ndarray) -> np.ndarray:
    """Analytic df/dx of the normal form (sigma = -1) at the points x of shape (..., 2)."""
    a, b = x[..., 0], x[..., 1]
    r2 = a * a + b * b
    J = np.empty((*x.shape[:-1], 2, 2))
    J[..., 0, 0] = MU - r2 - 2 * a * a
    J[..., 0, 1] = -OMEGA - 2 * a * b
    J[..., 1, 0] = OMEGA - 2 * a * b
    J[..., 1, 1] = MU - r2 - 2 * b * b
    return J


@pytest.mark.parametrize("perturbation", [0.02, 0.1, 0.3])
def test_chord_corrector_agrees_with_full_newton(perturbation: float) -> None:
    prob = hopf_normal_form(MU, OMEGA, -1.0)
    col = Collocation(prob, 0, prob.p0, np.linspace(0.0, 1.0, 21), 4)
    u_exact = _exact_orbit(col)
    dX = _dXref(col, u_exact)
    # the parameter fixed by the border row: the corrector must find amplitude and period
    row = np.zeros(col.size)
    row[-1] = 1.0
    X, T, lam = col.split(u_exact)
    u0 = col.pack((1.0 + perturbation) * X, T * (1.0 + 0.5 * perturbation), lam)
    st = Settings()
    counter = _counter()
    res = _Solver(st, counter).correct(col, u0, dX, row, MU)
    assert res is not None
    u, iters, lu, Jx = res
    u_ref, it_ref = _full_newton(col, u0, dX, row, MU, st.newton_tol)
    scale = 1.0 + np.max(np.abs(u_ref))
    assert np.max(np.abs(u - u_ref)) <= 10 * st.newton_tol * scale
    # both solve the collocation system of the closed-form orbit (discretisation ~1e-9)
    Xs, Ts, _ = col.split(u)
    assert np.max(np.abs(np.hypot(Xs[:, 0], Xs[:, 1]) - math.sqrt(MU))) < 1e-7
    assert abs(Ts - 2 * math.pi / OMEGA) < 1e-8
    # fewer factorisations than full Newton's; the step control is told the assemblies made
    # to converge (the exact one at the solution, for tangent and multipliers, not counted)
    assert counter["lu_factorizations"] < it_ref
    assert counter["newton_iterations"] > counter["lu_factorizations"]
    assert iters == counter["lu_factorizations"] - 1
    # the Jacobians handed out (for the multipliers) are the exact ones at the solution ...
    Xc, _ = col.at_gauss(Xs)
    assert np.max(np.abs(Jx - _field_jacobian(Xc))) < 1e-7
    # ... and so is the factorisation (for the tangent): same tangent as a fresh assembly
    v_ref = np.zeros(col.size)
    v_ref[-1] = 1.0
    M_fresh, _ = col.bordered_jacobian(u, dX, col.weights * v_ref, _counter())
    z = spla.spsolve(M_fresh.tocsc(), np.append(np.zeros(col.size - 1), 1.0))
    # lu was assembled with the fixing row: compare null vectors of the common block
    w_chord = lu.solve(np.append(np.zeros(col.size - 1), 1.0))
    w_chord /= np.linalg.norm(w_chord)
    z /= np.linalg.norm(z)
    assert min(np.linalg.norm(w_chord - z), np.linalg.norm(w_chord + z)) < 1e-6


def test_branch_uses_two_factorisations_per_orbit_and_matches_closed_form() -> None:
    prob = hopf_normal_form(0.0, OMEGA, -1.0)
    q = np.array([1.0, -1j]) / math.sqrt(2.0)  # A q = i w q for A = [[0, -w], [w, 0]]
    hb = SpecialPoint("HB", 0, np.zeros(2), prob.p0, True, data={"omega": OMEGA, "q": q})
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=Settings(ds=0.01, ds_max=0.1))
    c = br.counters
    # full Newton assembled 71 matrices for these 22 orbits (measured); the chord corrector
    # one at the predictor and one at the solution (for the tangent and the multipliers),
    # plus up to three for landing on the bound
    assert c["lu_factorizations"] <= 2 * len(br) + 2 * c["rejected_steps"] + 3
    assert c["newton_iterations"] > c["lu_factorizations"]
    mu = br.p[:, 0]
    for i in range(len(br)):
        assert abs(br.min_max(i)[1][0] - math.sqrt(mu[i])) < 1e-6
        nontrivial = br.multipliers[i][1 - np.argmin(np.abs(br.multipliers[i] - 1.0))]
        assert abs(abs(nontrivial) - math.exp(-4 * math.pi * mu[i] / OMEGA)) < 1e-6
    assert np.allclose(br.period, 2 * math.pi / OMEGA, atol=1e-8)


def test_full_newton_setting_gives_the_same_orbits():
    """Settings(chord_newton=False): a fresh Jacobian per iteration (one LU per Newton
    iteration, plus the one for the tangent at the landing on the bound), the same family
    (closed form) and the same orbit on the bound, more factorisations per orbit. (The step
    sequences differ: the step control counts Jacobian assemblies, fewer with the chord.)"""
    prob = hopf_normal_form(0.0, OMEGA, -1.0)
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), prob.p0, True, data={"omega": OMEGA, "q": q})
    st = Settings(ds=0.01, ds_max=0.1)
    chord = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=st)
    full = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=st.replace(chord_newton=False))
    assert full.counters["lu_factorizations"] - full.counters["newton_iterations"] == 1
    lu_per_orbit = {b: b.counters["lu_factorizations"] / len(b) for b in (chord, full)}
    assert lu_per_orbit[chord] < lu_per_orbit[full]
    for br in (chord, full):
        assert br.status is Status.REACHED_BOUND and br.p[-1, 0] == 1.0
        for i in range(len(br)):
            assert abs(br.min_max(i)[1][0] - math.sqrt(br.p[i, 0])) < 1e-7
        assert np.allclose(br.period, 2 * math.pi / OMEGA, atol=1e-8)
    # the orbit on the bound, whatever the steps that led there
    assert abs(chord.period[-1] - full.period[-1]) < 1e-9
    assert np.max(np.abs(chord.min_max(-1)[1] - full.min_max(-1)[1])) < 1e-9


def test_chord_with_analytic_parameter_derivative():
    """With dfdp the chord matrices take the parameter column from a residual difference and
    the returned one from dfdp: orbits and multipliers as the closed form, the tangent as
    without dfdp (its parameter component decides LPC detection)."""
    base = hopf_normal_form(0.0, OMEGA, -1.0)

    def J(x, p):
        m, w, s = p
        a, b = x
        r2 = a * a + b * b
        return np.array(
            [
                [m + s * (r2 + 2 * a * a), -w + 2 * s * a * b],
                [w + 2 * s * a * b, m + s * (r2 + 2 * b * b)],
            ]
        )

    def dfdp(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([[x[0], -x[1], x[0] * r2], [x[1], x[0], x[1] * r2]])

    prob = type(base)(base.f, base.x0, base.p0, jac=J, dfdp=dfdp, names=base.names)
    q = np.array([1.0, -1j]) / math.sqrt(2.0)
    hb = SpecialPoint("HB", 0, np.zeros(2), prob.p0, True, data={"omega": OMEGA, "q": q})
    st = Settings(ds=0.01, ds_max=0.1)
    br = continue_cycles(prob, hb, 0, (-1.0, 1.0), settings=st)
    ref = continue_cycles(base, hb, 0, (-1.0, 1.0), settings=st)
    mu = br.p[:, 0]
    for i in range(len(br)):
        assert abs(br.min_max(i)[1][0] - math.sqrt(mu[i])) < 1e-6
        nontrivial = br.multipliers[i][1 - np.argmin(np.abs(br.multipliers[i] - 1.0))]
        assert abs(abs(nontrivial) - math.exp(-4 * math.pi * mu[i] / OMEGA)) < 1e-6
    assert len(br) == len(ref)
    assert np.max(np.abs(br.p[:, 0] - ref.p[:, 0])) < 1e-8
