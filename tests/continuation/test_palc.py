"""The generic pseudo-arclength core on curves with closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from continuation import ContinuationError, Settings, Status
from continuation._palc import CurveRun, continue_curve, join_runs, null_vector


def circle_res(y: np.ndarray) -> np.ndarray:
    return np.array([y[0] ** 2 + y[1] ** 2 - 1.0])


def circle_jac(y: np.ndarray) -> np.ndarray:
    return np.array([[2.0 * y[0], 2.0 * y[1]]])


def parabola_res(y: np.ndarray) -> np.ndarray:
    # y = (x, lam): lam = x^2, a fold at x = 0 with respect to the last component.
    return np.array([y[1] - y[0] ** 2])


def parabola_jac(y: np.ndarray) -> np.ndarray:
    return np.array([[-2.0 * y[0], 1.0]])


def bound_stop(hi: float):
    def stop(y: np.ndarray):
        if y[-1] > hi:
            return (Status.REACHED_BOUND, f"lam > {hi}", (y.size - 1, hi))
        return None

    return stop


def check_run(run: CurveRun, res, tol: float = 1e-10) -> None:
    assert run.ys.shape == run.tangents.shape
    assert run.s.shape == (len(run),)
    assert np.all(np.diff(run.s) > 0)
    for y, t in zip(run.ys, run.tangents, strict=True):
        assert np.max(np.abs(res(y))) <= tol
        assert np.linalg.norm(t) == pytest.approx(1.0, abs=1e-12)
    assert not run.ys.flags.writeable


@pytest.mark.parametrize("direction", [1, -1])
def test_circle_closes(direction: int) -> None:
    run = continue_curve(
        circle_res, circle_jac, np.array([1.02, 0.03]), Settings(ds=0.05, ds_max=0.2),
        direction=direction,
    )  # fmt: skip
    assert run.status is Status.CLOSED_LOOP
    check_run(run, circle_res)
    # The perturbed start was corrected onto the circle; the run ends on it again.
    np.testing.assert_allclose(run.ys[-1], run.ys[0], atol=1e-14)
    # Chord length of a fine polygon of the unit circle: below and close to 2*pi.
    assert 2 * np.pi * 0.999 < run.s[-1] < 2 * np.pi
    # Tangent orthogonal to the radius (exact tangent of the circle).
    np.testing.assert_allclose(np.sum(run.ys * run.tangents, axis=1), 0.0, atol=1e-8)
    # Direction +1 increases the last component at the start.
    assert direction * run.tangents[0, 1] > 0
    assert run.n_jacobian <= 4 * len(run)


def test_parabola_fold_both_directions_and_join() -> None:
    s = Settings(ds=0.05)
    y0 = np.array([0.5, 0.3])  # off the curve: corrected first
    fw = continue_curve(parabola_res, parabola_jac, y0, s, stop=bound_stop(1.0), direction=1)
    bw = continue_curve(parabola_res, parabola_jac, y0, s, stop=bound_stop(1.0), direction=-1)
    for run in (fw, bw):
        assert run.status is Status.REACHED_BOUND
        check_run(run, parabola_res)
    # Both ends land exactly on lam = 1: x = +1 forward, x = -1 through the fold backward.
    np.testing.assert_allclose(fw.ys[-1], [1.0, 1.0], atol=1e-10)
    np.testing.assert_allclose(bw.ys[-1], [-1.0, 1.0], atol=1e-10)
    # The fold: the lam-component of the tangent changes sign exactly once backwards.
    assert np.count_nonzero(np.diff(np.sign(bw.tangents[:, 1]))) == 1
    joined = join_runs(bw, fw)
    check_run(joined, parabola_res)
    assert len(joined) == len(fw) + len(bw) - 1
    assert joined.start_index == len(bw) - 1
    np.testing.assert_allclose(joined.ys[0], [-1.0, 1.0], atol=1e-10)
    np.testing.assert_allclose(joined.ys[-1], [1.0, 1.0], atol=1e-10)
    # Along the joined order x increases monotonically (the curve is a graph over x).
    assert np.all(np.diff(joined.ys[:, 0]) > 0)
    assert np.all(joined.tangents[:, 0] > 0)
    assert joined.n_residual == fw.n_residual + bw.n_residual
    assert "backward end" in joined.message


def test_sparse_jacobian_matches_dense() -> None:
    s = Settings(ds=0.05, ds_max=0.2)
    dense = continue_curve(circle_res, circle_jac, np.array([0.0, 1.0]), s, max_steps=30)
    sparse = continue_curve(
        circle_res, lambda y: sp.csr_matrix(circle_jac(y)), np.array([0.0, 1.0]), s, max_steps=30
    )
    assert dense.status is sparse.status is Status.MAX_STEPS
    assert len(dense) == len(sparse) == 31
    np.testing.assert_allclose(sparse.ys, dense.ys, atol=1e-12)


def test_weights_change_the_arclength_norm() -> None:
    # With weight 4 on lam the step in (x, lam) space is measured as sqrt(x^2 + 4 lam^2).
    w = np.array([1.0, 4.0])
    run = continue_curve(
        parabola_res, parabola_jac, np.array([0.0, 0.0]), Settings(ds=0.01), weights=w,
        max_steps=20,
    )  # fmt: skip
    chords = np.diff(run.ys, axis=0)
    np.testing.assert_allclose(np.diff(run.s), np.sqrt(np.sum(w * chords**2, axis=1)))
    np.testing.assert_allclose(np.sum(w * run.tangents**2, axis=1), 1.0)


def test_newton_failure_keeps_points() -> None:
    # The residual becomes NaN for lam > 0.5: the run stops there with the points so far.
    def res(y: np.ndarray) -> np.ndarray:
        return parabola_res(y) if y[1] <= 0.5 else np.array([np.nan])

    run = continue_curve(res, parabola_jac, np.array([0.1, 0.01]), Settings(ds=0.05))
    assert run.status is Status.NEWTON_FAILED
    assert not run.status.success
    assert "ds_min" in run.message
    assert len(run) > 3
    assert run.ys[-1, 1] <= 0.5
    assert run.rejected_steps > 0


def test_unconvergeable_start_is_an_empty_failed_run() -> None:
    run = continue_curve(
        lambda y: np.array([y[0] ** 2 + 1.0]), lambda y: np.array([[2 * y[0], 0.0]]),
        np.array([0.3, 0.0]), Settings(),
    )  # fmt: skip
    assert run.status is Status.NEWTON_FAILED
    assert len(run) == 0


def test_null_vector_and_bad_input() -> None:
    J = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 1.0]])
    v = null_vector(J)
    np.testing.assert_allclose(J @ v, 0.0, atol=1e-14)
    assert np.linalg.norm(v) == pytest.approx(1.0)
    with pytest.raises(ContinuationError, match="direction"):
        continue_curve(circle_res, circle_jac, np.array([1.0, 0.0]), Settings(), direction=2)
    with pytest.raises(ContinuationError, match="weights"):
        continue_curve(
            circle_res, circle_jac, np.array([1.0, 0.0]), Settings(), weights=np.array([1, -1])
        )
    with pytest.raises(ContinuationError, match="y0"):
        continue_curve(circle_res, circle_jac, np.array([1.0]), Settings())


@settings(max_examples=15, deadline=None)
@given(a=st.floats(0.5, 3.0), b=st.floats(0.5, 3.0), direction=st.sampled_from([1, -1]))
def test_ellipses_close_with_their_perimeter(a: float, b: float, direction: int) -> None:
    def res(y):
        return np.array([(y[0] / a) ** 2 + (y[1] / b) ** 2 - 1.0])

    def jac(y):
        return np.array([[2.0 * y[0] / a**2, 2.0 * y[1] / b**2]])

    run = continue_curve(
        res, jac, np.array([a, 0.0]), Settings(ds=0.02, ds_max=0.05), direction=direction
    )
    assert run.status is Status.CLOSED_LOOP
    check_run(run, res)
    perimeter = quad(lambda t: np.hypot(a * np.sin(t), b * np.cos(t)), 0.0, 2.0 * np.pi)[0]
    # an inscribed polygon with chords <= 0.05 on curvature <= 12: within 1e-3 below
    assert perimeter * (1.0 - 1e-3) < run.s[-1] <= perimeter
