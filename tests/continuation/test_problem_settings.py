"""Bad input raises ContinuationError naming the field and echoing the value."""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_problems import brusselator, lorenz
from hypothesis import given, settings
from hypothesis import strategies as st

from continuation import (
    ContinuationError,
    Event,
    Problem,
    Settings,
    Status,
    continue_equilibria,
)


def linear(x, p):
    return np.array([p[0] - x[0], -x[1]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"ds": 0.0}, r"ds"),
        ({"ds": float("nan")}, r"Settings.ds must be a finite number, got nan"),
        ({"ds_min": -1.0}, r"Settings.ds_min must be > 0, got -1.0"),
        ({"ds": 1.0, "ds_max": 0.5}, r"ds=1.0, ds_max=0.5"),
        ({"max_steps": 0}, r"Settings.max_steps must be an integer >= 1, got 0"),
        ({"max_steps": 2.5}, r"got 2.5"),
        ({"newton_tol": -1e-10}, r"Settings.newton_tol must be > 0, got -1e-10"),
        ({"newton_max_iter": 0}, r"newton_max_iter .* got 0"),
        ({"step_increase": 0.9}, r"step_increase must be >= 1, got 0.9"),
        ({"step_decrease": 1.5}, r"step_decrease must be in \(0, 1\), got 1.5"),
        ({"locate_tol": 0.0}, r"locate_tol must be > 0, got 0.0"),
        ({"stability_tol": -1.0}, r"stability_tol must be > 0, got -1.0"),
        ({"dense_eig_max_n": 0}, r"dense_eig_max_n must be an integer >= 1, got 0"),
        ({"n_sparse_eigs": -3}, r"n_sparse_eigs must be an integer >= 1, got -3"),
        ({"ds_max": "big"}, r"Settings.ds_max must be a finite number, got 'big'"),
        ({"neutral_saddle_tol": float("inf")}, r"neutral_saddle_tol .* got inf"),
    ],
)
def test_bad_settings(kwargs, match) -> None:
    with pytest.raises(ContinuationError, match=match):
        Settings(**kwargs)


def test_settings_replace_validates() -> None:
    s = Settings()
    assert s.replace(ds=0.05).ds == 0.05
    with pytest.raises(ContinuationError, match="got -2"):
        s.replace(newton_max_iter=-2)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: Problem(linear, [[0.0, 0.0]], [1.0]), r"x0 must be a non-empty 1-D array"),
        (lambda: Problem(linear, [], [1.0]), r"x0 must be a non-empty 1-D array"),
        (lambda: Problem(linear, [0.0, 0.0], [np.nan]), r"p0 must be finite, got \[nan\]"),
        (lambda: Problem(linear, [0.0, np.inf], [1.0]), r"x0 must be finite"),
        (lambda: Problem(lambda x, p: x[:1], [0.0, 0.0], [1.0]), r"returned shape \(1,\)"),
        (lambda: Problem(lambda x, p: x * np.nan, [0.0, 0.0], [1.0]), r"not finite"),
        (lambda: Problem(linear, [0.0, 0.0], [1.0], names=("a", "b")), r"names has 2 entries"),
        (lambda: Problem(42, [0.0], [1.0]), r"f must be callable, got int"),
    ],
)
def test_bad_problem(make, match) -> None:
    with pytest.raises(ContinuationError, match=match):
        make()


def test_bad_continuation_input() -> None:
    prob = brusselator(1.0, 1.5)
    with pytest.raises(ContinuationError, match=r"B = 1.5 is outside the bounds \[2.0, 3.0\]"):
        continue_equilibria(prob, "B", (2.0, 3.0))
    with pytest.raises(ContinuationError, match=r"lo < hi, got \(3.0, 1.0\)"):
        continue_equilibria(prob, "B", (3.0, 1.0))
    with pytest.raises(ContinuationError, match=r"bounds must be a pair"):
        continue_equilibria(prob, "B", 2.0)
    with pytest.raises(ContinuationError, match=r"unknown parameter 'C'"):
        continue_equilibria(prob, "C", (0.0, 3.0))
    with pytest.raises(ContinuationError, match=r"parameter index 5 outside \[0, 1\]"):
        continue_equilibria(prob, 5, (0.0, 3.0))
    with pytest.raises(ContinuationError, match=r"direction must be .* got 'up'"):
        continue_equilibria(prob, "B", (0.0, 3.0), direction="up")
    with pytest.raises(ContinuationError, match=r"state_bounds must be 2 pairs"):
        continue_equilibria(prob, "B", (0.0, 3.0), state_bounds=[(0.0, 1.0)])
    with pytest.raises(ContinuationError, match=r"settings must be a Settings, got dict"):
        continue_equilibria(prob, "B", (0.0, 3.0), settings={"ds": 0.1})
    with pytest.raises(ContinuationError, match=r"events must be Event objects"):
        continue_equilibria(prob, "B", (0.0, 3.0), events=[lambda x, p: 0.0])
    with pytest.raises(ContinuationError, match=r"built-in kind"):
        Event(lambda x, p: 0.0, "HB")
    with pytest.raises(ContinuationError, match=r"identifier, got 'a b'"):
        Event(lambda x, p: 0.0, "a b")


def test_start_point_that_does_not_converge() -> None:
    prob = Problem(lambda x, p: np.array([x[0] ** 2 + p[0]]), [0.5], [1.0])
    with pytest.raises(ContinuationError, match=r"start point did not converge at fixed p0 = 1"):
        continue_equilibria(prob, 0, (0.0, 2.0))


def test_wrong_jacobian_shape_and_wrong_length_mid_run() -> None:
    bad_jac = Problem(linear, [1.0, 0.0], [1.0], jac=lambda x, p: np.eye(3))
    with pytest.raises(ContinuationError, match=r"jac\(x, p\) returned shape \(3, 3\)"):
        continue_equilibria(bad_jac, 0, (0.0, 2.0))

    def changing(x, p):  # the right length at the start, the wrong one beyond p = 1.2
        return linear(x, p) if p[0] <= 1.2 else np.zeros(3)

    prob = Problem(changing, [1.0, 0.0], [1.0])
    with pytest.raises(ContinuationError, match=r"returned shape \(3,\), expected \(2,\)"):
        continue_equilibria(prob, 0, (0.0, 2.0))


def test_start_on_a_bound_goes_inward() -> None:
    prob = lorenz(r=0.0)
    br = continue_equilibria(prob, "r", (0.0, 2.0), Settings(ds_max=0.2))
    assert br.start_index == 0 and br.param_values[0] == 0.0 and br.param_values[-1] == 2.0
    assert br.status is Status.REACHED_BOUND
    up = continue_equilibria(lorenz(r=2.0), "r", (0.0, 2.0), Settings(ds_max=0.2))
    # one direction only: the branch is ordered from its start
    assert up.param_values[0] == 2.0 and up.param_values[-1] == 0.0
    assert up.start_index == 0 and np.all(np.diff(up.param_values) < 0)
    # Forward from the upper bound: nothing to do, one point, on the bound.
    one = continue_equilibria(lorenz(r=2.0), "r", (0.0, 2.0), direction="forward")
    assert len(one) == 1 and one.status is Status.REACHED_BOUND
    assert [sp.kind for sp in one.special_points] == ["EP"]


def test_finite_difference_derivatives_match_analytic() -> None:
    # Central differences (h ~ eps^(1/3)) against the analytic Jacobians, in random states.
    rng = np.random.default_rng(0)
    exact = lorenz(jac=True)
    fd = lorenz(jac=False)

    def f_vec(x, p):  # the same field, vectorised over a leading axis
        x = np.atleast_2d(x)
        p = np.atleast_2d(p)
        r, b, s = p.T
        out = np.stack(
            [s * (x[:, 1] - x[:, 0]), r * x[:, 0] - x[:, 1] - x[:, 0] * x[:, 2],
             x[:, 0] * x[:, 1] - b * x[:, 2]], axis=-1,
        )  # fmt: skip
        return out[0] if out.shape[0] == 1 else out

    vec = Problem(f_vec, fd.x0, fd.p0, vectorized=True)
    for _ in range(5):
        x = rng.uniform(-10.0, 10.0, 3)
        p = np.array([rng.uniform(0.0, 30.0), 8.0 / 3.0, 10.0])
        J = exact.jac_x(x, p)
        np.testing.assert_allclose(fd.jac_x(x, p), J, atol=1e-8 * (1 + np.abs(J).max()))
        np.testing.assert_allclose(vec.jac_x(x, p), fd.jac_x(x, p), atol=1e-12)
        # d f / d r = (0, x, 0); d f / d b = (0, 0, -z); d f / d sigma = (y - x, 0, 0)
        Dp = np.array([[0.0, 0.0, x[1] - x[0]], [x[0], 0.0, 0.0], [0.0, -x[2], 0.0]])
        np.testing.assert_allclose(fd.jac_p(x, p), Dp, atol=1e-8 * (1 + np.abs(Dp).max()))
        np.testing.assert_allclose(vec.jac_p(x, p), fd.jac_p(x, p), atol=1e-12)
        np.testing.assert_allclose(fd.jac_p(x, p, 0), Dp[:, 0], atol=1e-8)


def test_status_and_restart_from_a_branch() -> None:
    assert Status.REACHED_BOUND.success and not Status.NEWTON_FAILED.success
    assert "bound" in Status.REACHED_BOUND.message
    br = continue_equilibria(brusselator(1.0, 1.5), "B", (1.0, 2.5), Settings(ds_max=0.2))
    restart = br.problem_at(-1)
    np.testing.assert_array_equal(restart.x0, br.x[-1])
    np.testing.assert_array_equal(restart.p0, br.p[-1])
    back = continue_equilibria(restart, "B", (1.0, 2.5), Settings(ds_max=0.2), "backward")
    assert back.param_values[-1] == 1.0 and len(back.points("HB")) == 1
    with pytest.raises(IndexError, match="outside a branch"):
        br.problem_at(len(br))


@settings(max_examples=25, deadline=None)
@given(
    x=st.lists(st.floats(0.1, 5.0), min_size=2, max_size=2),
    A=st.floats(0.2, 3.0),
    B=st.floats(0.2, 5.0),
    seed=st.integers(0, 2**16),
)
def test_fd_jacobian_on_random_directions(x, A, B, seed) -> None:
    # pacopy-style: J v against a central difference of f along random unit directions v.
    prob = brusselator(1.0, 1.0, jac=False)
    exact = brusselator(1.0, 1.0, jac=True)
    x = np.array(x)
    p = np.array([A, B])
    v = np.random.default_rng(seed).standard_normal(2)
    v /= np.linalg.norm(v)
    h = 1e-6
    fd_dir = (prob.rhs(x + h * v, p) - prob.rhs(x - h * v, p)) / (2 * h)
    scale = 1.0 + np.abs(exact.jac_x(x, p)).max()
    np.testing.assert_allclose(exact.jac_x(x, p) @ v, fd_dir, atol=1e-7 * scale)
    np.testing.assert_allclose(prob.jac_x(x, p) @ v, fd_dir, atol=1e-7 * scale)
