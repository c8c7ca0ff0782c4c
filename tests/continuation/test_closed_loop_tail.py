"""A branch with a tail that runs into a closed loop away from its start.

Reference (closed form): the solution set of

    f1 = lam - (1 + x2) cos(ln x2),   f2 = x1 + (1 + x2) sin(ln x2),   x2 > 0,

is the curve ``(lam, x1, x2) = (r cos th, r sin th, e^-th)`` with ``r = 1 + e^-th``: coming in
from large radii (th -> -inf, the tail) it winds onto the unit circle ``lam^2 + x1^2 = 1``,
``x2 = 0`` (th -> +inf), one turn bringing it ``e^(-2 pi) ~ 1/535`` closer. After a few turns the
continuation would retrace the circle for ever; it must stop there with ``CLOSED_LOOP``, while
the other direction follows the tail out to the parameter bound.
"""

from __future__ import annotations

import math

import numpy as np

from continuation import Problem, Settings, Status, continue_equilibria
from continuation._palc import CurveRun, join_runs


def f(x, p):
    with np.errstate(invalid="ignore", divide="ignore"):
        L = np.log(x[1])
    r = 1.0 + x[1]
    return np.array([p[0] - r * np.cos(L), x[0] + r * np.sin(L)])


def jac(x, p):
    with np.errstate(invalid="ignore", divide="ignore"):
        L = np.log(x[1])
    c, s, r = np.cos(L), np.sin(L), 1.0 + x[1]
    return np.array([[0.0, -c + r * s / x[1]], [1.0, s + r * c / x[1]]])


def test_tail_into_a_loop_stops_with_closed_loop():
    th0 = 0.0  # start at x2 = 1, radius 2
    r0 = 1.0 + math.exp(-th0)
    prob = Problem(f, [r0 * math.sin(th0), math.exp(-th0)], [r0 * math.cos(th0)], jac=jac)
    br = continue_equilibria(prob, 0, (-6.0, 6.0), Settings(ds=0.02, ds_max=0.1, max_steps=3000))
    assert br.status is Status.CLOSED_LOOP, br.message
    assert "closed loop" in br.message and "bound" in br.message  # one end each
    lam, x1, x2 = br.p[:, 0], br.x[:, 0], br.x[:, 1]
    # every point on the closed-form curve: th = -ln x2, (lam, x1) = r (cos th, sin th)
    th = -np.log(x2)
    r = 1.0 + x2
    assert np.max(np.abs(lam - r * np.cos(th))) < 1e-9
    assert np.max(np.abs(x1 - r * np.sin(th))) < 1e-9
    # the tail end reached a parameter bound at a large radius (th < 0)
    tail, k_loop = (0, len(br) - 1) if abs(abs(lam[0]) - 6.0) < 1e-9 else (len(br) - 1, 0)
    assert abs(abs(lam[tail]) - 6.0) < 1e-9 and th[tail] < 0
    # the loop end repeats an earlier point of the branch (not the start) that the last step
    # passed by one turn later, after winding onto the unit circle (x2 -> 0): at
    # th ~ 10.3 the turns are a quarter step apart (1.4 e^-(th - 2 pi) = 0.025)
    pts = np.column_stack([lam, x1, x2])
    gaps = np.linalg.norm(pts - pts[k_loop], axis=1)
    gaps[k_loop] = np.inf
    k_rep = int(np.argmin(gaps))
    assert gaps[k_rep] == 0.0 and k_rep != br.start_index
    last_step = k_loop - 1 if k_loop > 0 else 1
    assert abs(th[last_step] - th[k_rep] - 2 * math.pi) < 0.2
    assert 9.0 < th[last_step] < 12.0 and x2[last_step] < 1e-3


def test_a_loop_through_the_start_still_closes_there():
    """A circle lam^2 + x^2 = 1 from its start: closed through the start (loop_index 0),
    one direction only."""
    prob = Problem(lambda x, p: np.array([x[0] ** 2 + p[0] ** 2 - 1.0]), [1.0], [0.0])
    br = continue_equilibria(prob, 0, (-2.0, 2.0), Settings(ds=0.05, ds_max=0.1))
    assert br.status is Status.CLOSED_LOOP
    assert abs(br.arclength[-1] - 2 * math.pi) < 1e-2  # the chords of one turn
    np.testing.assert_array_equal(br.x[-1], br.x[0])


def test_join_keeps_the_loop_status_and_maps_its_index():
    ys_f = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    ys_b = np.array([[0.0, 0.0], [-1.0, 0.0]])
    t = np.tile([1.0, 0.0], (4, 1))
    fwd = CurveRun(ys_f, t, [0, 1, 2, 3], Status.CLOSED_LOOP, "loop", loop_index=1)
    bwd = CurveRun(ys_b, -t[:2], [0, 1], Status.REACHED_BOUND, "bound")
    joined = join_runs(bwd, fwd)
    assert joined.status is Status.CLOSED_LOOP
    np.testing.assert_array_equal(joined.ys[joined.loop_index], ys_f[1])
    # a loop on the backward side
    bwd2 = CurveRun(ys_f, -t, [0, 1, 2, 3], Status.CLOSED_LOOP, "loop", loop_index=1)
    fwd2 = CurveRun(ys_b, t[:2], [0, 1], Status.REACHED_BOUND, "bound")
    joined2 = join_runs(bwd2, fwd2)
    assert joined2.status is Status.CLOSED_LOOP
    np.testing.assert_array_equal(joined2.ys[joined2.loop_index], ys_f[1])
