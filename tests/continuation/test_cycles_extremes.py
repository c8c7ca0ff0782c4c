"""Orbit extremes of a collocated orbit (``_extremes``) against independent evaluations."""

from __future__ import annotations

import numpy as np

from continuation._colloc import lagrange_values
from continuation._cycles import _diagonal_poly, _eval_poly, _extremes


def _nodes_of(fun, mesh: np.ndarray, ncol: int) -> np.ndarray:
    """Node values (AUTO layout) of ``fun(tau) -> (len(tau), n)`` on ``mesh``."""
    h = np.diff(mesh)
    local = np.arange(ncol) / ncol
    tau = np.concatenate([(mesh[:-1, None] + h[:, None] * local[None, :]).ravel(), [1.0]])
    return fun(tau)


def _orbit(tau: np.ndarray) -> np.ndarray:
    w = 2.0 * np.pi * tau
    return np.stack(
        [np.cos(w) + 0.3 * np.cos(2 * w), np.sin(w) ** 3, np.exp(np.sin(w)) - 1.0], axis=1
    )


def test_diagonal_poly_is_the_diagonal_of_the_full_evaluation() -> None:
    rng = np.random.default_rng(3)
    mesh = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, 9)), [1.0]])
    ncol = 4
    nodes = rng.normal(size=(10 * ncol + 1, 3))
    tau = rng.uniform(0, 1, 3)
    for d in (0, 1, 2):
        full = _eval_poly(mesh, nodes, ncol, tau, d)
        np.testing.assert_allclose(
            _diagonal_poly(mesh, nodes, ncol, tau, d), np.diag(full), rtol=1e-13, atol=1e-12
        )
    assert lagrange_values(ncol, np.array([0.5])).shape == (1, ncol + 1)


def test_extremes_match_a_dense_sampling_of_the_polynomial() -> None:
    # reference: the same piecewise polynomial sampled at 2e5 equidistant points; the Newton
    # refinement must find each extremum at least as well (the sampling's own error is
    # second order, ~(x''/2) (0.5/N)^2 ~ 1e-10 here)
    mesh = np.linspace(0.0, 1.0, 21) ** 1.3
    mesh[-1] = 1.0
    ncol = 4
    nodes = _nodes_of(_orbit, mesh, ncol)
    lo, hi = _extremes(mesh, nodes, ncol)
    tau = np.linspace(0.0, 1.0, 200_001)
    X = _eval_poly(mesh, nodes, ncol, tau)
    np.testing.assert_allclose(lo, X.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(hi, X.max(axis=0), atol=1e-9)
    # and the closed-form extremes of the exact orbit, to the collocation interpolation error
    exact = _orbit(np.linspace(0.0, 1.0, 200_001))
    np.testing.assert_allclose(hi, exact.max(axis=0), atol=2e-5)
    np.testing.assert_allclose(lo, exact.min(axis=0), atol=2e-5)
