"""Batched derivative evaluations (``Problem.vectorized_derivatives``).

The reference is always the unbatched path: the same field with per-point ``jac``/``dfdp``
calls. A batched problem must give the same collocation residuals, bordered Jacobians and
cycle families to round-off, make one call per sweep, and reject wrong batched shapes at
construction with an error naming the field.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from test_cycles import hopf_point

from continuation import ContinuationError, Problem, Settings, continue_cycles
from continuation._colloc import Collocation

A = 1.0  # Brusselator parameter; the Hopf point is B = 1 + A^2 (a closed form)


# A Brusselator with a slaved third state z' = -2 z + x y (lower block-triangular Jacobian,
# so the Hopf point stays at B = 1 + A^2). Written on the last axis: one state (3,) or a batch
# (k, 3), with p of shape (2,) or (k, 2).
def f3(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    x = np.asarray(x, float)
    p = np.asarray(p, float)
    a, b = p[..., 0], p[..., 1]
    u, v, z = x[..., 0], x[..., 1], x[..., 2]
    return np.stack([a - (b + 1.0) * u + u * u * v, b * u - u * u * v, -2.0 * z + u * v], -1)


def jac3(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    x = np.asarray(x, float)
    b = np.asarray(p, float)[..., 1]
    u, v = x[..., 0], x[..., 1]
    J = np.zeros((*x.shape[:-1], 3, 3))
    J[..., 0, 0] = -(b + 1.0) + 2.0 * u * v
    J[..., 0, 1] = u * u
    J[..., 1, 0] = b - 2.0 * u * v
    J[..., 1, 1] = -u * u
    J[..., 2, 0] = v
    J[..., 2, 1] = u
    J[..., 2, 2] = -2.0
    return J


def dfdp3(x: np.ndarray, p: np.ndarray) -> np.ndarray:
    x = np.asarray(x, float)
    u = x[..., 0]
    D = np.zeros((*x.shape[:-1], 3, 2))
    D[..., 0, 0] = 1.0
    D[..., 0, 1] = -u
    D[..., 1, 1] = u
    return D


def equilibrium(b: float) -> np.ndarray:
    return np.array([A, b / A, 0.5 * b])


class Counted:
    """A callable that counts its calls (to check one call per sweep)."""

    def __init__(self, fn) -> None:
        self.fn = fn
        self.calls = 0

    def __call__(self, x, p):
        self.calls += 1
        return self.fn(x, p)


def problems(b: float = 2.0) -> tuple[Problem, Problem]:
    """(unbatched reference, batched) problems at the equilibrium for B = b."""
    x0, p0 = equilibrium(b), [A, b]
    ref = Problem(f3, x0, p0, jac=jac3, dfdp=dfdp3, names=("A", "B"))
    bat = Problem(f3, x0, p0, jac=jac3, dfdp=dfdp3, names=("A", "B"), vectorized=True,
                  vectorized_derivatives=True)  # fmt: skip
    return ref, bat


def test_analytic_derivatives_match_finite_differences() -> None:
    # the test field's own derivatives, against central differences (relative error ~1e-10)
    fd = Problem(f3, equilibrium(2.0), [A, 2.0])
    rng = np.random.default_rng(3)
    for _ in range(4):
        x, p = rng.uniform(0.2, 3.0, 3), np.array([A, rng.uniform(1.5, 3.0)])
        np.testing.assert_allclose(jac3(x, p), fd.jac_x(x, p), rtol=0, atol=1e-8)
        np.testing.assert_allclose(dfdp3(x, p), fd.jac_p(x, p), rtol=0, atol=1e-8)


def test_many_point_evaluations_equal_stacked_single_points() -> None:
    ref, bat = problems()
    rng = np.random.default_rng(0)
    X = rng.uniform(0.2, 3.0, (9, 3))
    P = np.column_stack([np.full(9, A), rng.uniform(1.5, 3.0, 9)])
    F = np.array([ref.rhs(x, p) for x, p in zip(X, P, strict=True)])
    J = np.array([ref.jac_x_dense(x, p) for x, p in zip(X, P, strict=True)])
    D = np.array([ref.jac_p(x, p) for x, p in zip(X, P, strict=True)])
    for prob in (ref, bat):
        np.testing.assert_allclose(prob.rhs_many(X, P), F, rtol=1e-15, atol=0)
        np.testing.assert_allclose(prob.jac_x_many(X, P), J, rtol=1e-15, atol=0)
        np.testing.assert_allclose(prob.jac_p_many(X, P), D, rtol=1e-15, atol=0)
        np.testing.assert_allclose(prob.jac_p_many(X, P, 1), D[:, :, 1], rtol=1e-15, atol=0)


def test_batched_finite_differences_equal_per_point_finite_differences() -> None:
    # no jac/dfdp: the vectorised f gives the same central differences as the per-point path
    per_point = Problem(f3, equilibrium(2.0), [A, 2.0])
    vec = Problem(f3, equilibrium(2.0), [A, 2.0], vectorized=True)
    rng = np.random.default_rng(1)
    X = rng.uniform(-3.0, 3.0, (6, 3))
    P = np.column_stack([np.full(6, A), rng.uniform(1.5, 3.0, 6)])
    J = np.array([per_point.jac_x(x, p) for x, p in zip(X, P, strict=True)])
    np.testing.assert_allclose(vec.jac_x_many(X, P), J, rtol=0, atol=1e-12)
    np.testing.assert_allclose(per_point.jac_x_many(X, P), J, rtol=0, atol=0)


def collocation_pair(ntst: int = 12, ncol: int = 4):
    ref, bat = problems()
    rng = np.random.default_rng(2)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.0, 1.0, ntst - 1)]))
    cols = [Collocation(prob, 1, np.array(prob.p0), mesh, ncol) for prob in (ref, bat)]
    n_nodes = ntst * ncol + 1
    tau = cols[0].tau_nodes
    X = equilibrium(2.0) + 0.3 * np.column_stack(
        [np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau), np.cos(4 * np.pi * tau)]
    )
    X += 1e-3 * rng.standard_normal((n_nodes, 3))
    u = cols[0].pack(X, 6.3, 2.05)
    dXref = cols[0].at_gauss(X)[1]
    border = rng.standard_normal(cols[0].size)
    return cols, u, dXref, border


@pytest.mark.parametrize("exact_fp", [True, False])
def test_collocation_system_batched_equals_unbatched(exact_fp: bool) -> None:
    cols, u, dXref, border = collocation_pair()
    results = []
    for col in cols:
        counter = {"nfev": 0, "njev": 0}
        keep: dict = {}
        r = col.residual(u, dXref, counter, keep)
        M, Jx = col.bordered_jacobian(u, dXref, border, counter, keep["F"], exact_fp=exact_fp)
        results.append((r, M.toarray(), Jx, dict(counter)))
    (r0, M0, J0, c0), (r1, M1, J1, c1) = results
    np.testing.assert_allclose(r1, r0, rtol=0, atol=1e-14 * np.abs(r0).max())
    np.testing.assert_allclose(M1, M0, rtol=0, atol=1e-14 * np.abs(M0).max())
    np.testing.assert_allclose(J1, J0, rtol=0, atol=1e-14 * np.abs(J0).max())
    assert c1 == c0  # the work counters count points, not calls


def test_one_call_per_sweep() -> None:
    x0, p0 = equilibrium(2.0), [A, 2.0]
    f, jac, dfdp = Counted(f3), Counted(jac3), Counted(dfdp3)
    prob = Problem(f, x0, p0, jac=jac, dfdp=dfdp, vectorized=True, vectorized_derivatives=True)
    col = Collocation(prob, 1, np.array(p0), np.linspace(0.0, 1.0, 11), 3)
    Xc = np.tile(x0, (10, 3, 1))
    f.calls = jac.calls = dfdp.calls = 0
    counter = {"nfev": 0, "njev": 0}
    col.eval_f(Xc, 2.0, counter)
    col.eval_jac(Xc, 2.0, counter)
    col.eval_fp(Xc, 2.0, counter)
    assert (f.calls, jac.calls, dfdp.calls) == (1, 1, 1)
    assert counter == {"nfev": 30, "njev": 60}


def test_cycle_family_batched_equals_unbatched() -> None:
    ref, bat = problems()
    b_h = 1.0 + A * A
    branches = []
    for prob in (ref, bat):
        hb = hopf_point(prob, equilibrium(b_h), [A, b_h])
        settings = Settings(ds=0.01, ds_max=0.05, max_steps=25)
        branches.append(continue_cycles(prob, hb, "B", (1.0, 3.0), ntst=20, settings=settings))
    br0, br1 = branches
    assert len(br0) == len(br1) >= 10, (br0.message, br1.message)
    assert br1.status is br0.status
    np.testing.assert_allclose(br1.p, br0.p, rtol=0, atol=1e-11)
    np.testing.assert_allclose(br1.period, br0.period, rtol=1e-11, atol=0)
    np.testing.assert_allclose(br1.nodes, br0.nodes, rtol=0, atol=1e-10)
    np.testing.assert_allclose(br1.multipliers, br0.multipliers, rtol=0, atol=1e-9)
    # an independent check of the reference itself: the family starts at the Hopf period
    omega = A  # Brusselator: eigenvalues +-i A at B = 1 + A^2
    assert abs(br0.period[0] - 2.0 * np.pi / omega) < 0.05 * 2.0 * np.pi / omega


def first(a) -> np.ndarray:
    """The first row of a batch (a wrong batched implementation)."""
    a = np.asarray(a, float)
    return a[0] if a.ndim == 2 else a


def _bad(kind: str):
    x0, p0 = equilibrium(2.0), [A, 2.0]
    kw = {"jac": jac3, "dfdp": dfdp3, "vectorized": True, "vectorized_derivatives": True}
    if kind == "needs_vectorized":
        kw["vectorized"] = False
    elif kind == "needs_derivatives":
        kw.pop("jac")
        kw.pop("dfdp")
    elif kind == "jac_shape":
        kw["jac"] = lambda x, p: jac3(first(x), first(p))  # ignores the batch
    elif kind == "dfdp_shape":
        kw["dfdp"] = lambda x, p: dfdp3(x, p)[..., :1]  # one column instead of two
    elif kind == "jac_sparse":
        kw["jac"] = lambda x, p: sp.csc_matrix(np.eye(3))
    elif kind == "f_shape":
        kw["f"] = lambda x, p: f3(first(x), first(p))
    elif kind == "flag_type":
        kw["vectorized_derivatives"] = "yes"
    f = kw.pop("f", f3)
    return Problem(f, x0, p0, **kw)


@pytest.mark.parametrize(
    ("kind", "match"),
    [
        ("needs_vectorized", r"vectorized_derivatives=True requires vectorized=True"),
        ("needs_derivatives", r"vectorized_derivatives=True needs jac or dfdp"),
        ("jac_shape", r"jac\(X, P\) with X of shape \(2, 3\) returned shape \(3, 3\), "
                      r"expected \(2, 3, 3\)"),
        ("dfdp_shape", r"dfdp\(X, P\) .* returned shape \(2, 3, 1\), expected \(2, 3, 2\)"),
        ("jac_sparse", r"jac\(X, P\) returned a sparse matrix"),
        ("f_shape", r"f\(X, P\) with X of shape \(2, 3\) returned shape \(3,\), expected "
                    r"\(2, 3\) \(vectorized=True"),
        ("flag_type", r"vectorized_derivatives must be True or False, got 'yes'"),
    ],
)  # fmt: skip
def test_bad_batched_problem(kind: str, match: str) -> None:
    with pytest.raises(ContinuationError, match=match):
        _bad(kind)


def test_with_start_keeps_the_batch_flags() -> None:
    _, bat = problems()
    moved = bat.with_start(equilibrium(2.5), [A, 2.5])
    assert moved.vectorized and moved.vectorized_derivatives
