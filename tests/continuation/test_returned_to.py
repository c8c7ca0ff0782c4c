"""The closed-loop return test of the curve continuation, against a scan of all earlier points.

``_History.returned_to`` only scans the blocks of points whose bounding box lies near the
current step. The reference here is the plain scan over every earlier point (the definition:
a point within a quarter step of the step's chord, between its ends, with a parallel tangent,
which the curve left by more than two steps); both must decide identically at every step.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuation._palc import _History


def scan_all(Ys: np.ndarray, Ts: np.ndarray, y, d, dd, t_new, w) -> int:
    """Reference: the test over all earlier points (not the start, not ``y`` itself)."""
    k = Ys.shape[0]
    if k < 4:
        return -1
    step = np.sqrt(dd)
    best = []
    for j in range(1, k - 1):
        rel = Ys[j] - y
        tau = float(np.sum(rel * w * d)) / dd
        foot = rel - tau * d
        dist = float(np.sqrt(np.sum(w * foot * foot)))
        if 0.0 <= tau <= 1.0 and dist <= 0.25 * step and float(np.sum(Ts[j] * w * t_new)) > 0.9:
            best.append((dist, j))
    for _dist, j in sorted(best):
        gone = np.sqrt(np.max(np.sum(w * (Ys[j + 1 :] - Ys[j]) ** 2, axis=1)))
        if gone > 2.0 * step:
            return j
    return -1


def looping_curve(seed: int, n: int, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points and w-unit tangents of a noisy closed curve (a rotated ellipse with a wobble,
    run about 2.5 times with uneven steps) in ``n`` dimensions, and positive weights."""
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.5, 2.0, n)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    s = np.cumsum(rng.uniform(0.02, 0.12, steps))
    s *= 2.5 * 2.0 * np.pi / s[-1]
    base = np.zeros((steps, n))
    base[:, 0] = 3.0 * np.cos(s)
    base[:, 1] = 1.5 * np.sin(s)
    base[:, 2 % n] += 0.3 * np.sin(3.0 * s)
    Y = base @ Q.T + 0.002 * rng.standard_normal((steps, n))
    dY = np.gradient(Y, axis=0)
    T = dY / np.sqrt(np.sum(w * dY * dY, axis=1))[:, None]
    return Y, T, w


@pytest.mark.parametrize(("seed", "n", "steps"), [(0, 3, 400), (1, 13, 700), (2, 40, 300)])
def test_same_decisions_as_the_scan_of_all_points(seed: int, n: int, steps: int) -> None:
    Y, T, w = looping_curve(seed, n, steps)
    hist = _History(Y[0], T[0])
    hits = 0
    for i in range(1, steps):
        y, y_new = Y[i - 1], Y[i]
        d = y_new - y
        dd = float(np.sum(w * d * d))
        got = hist.returned_to(y, d, dd, T[i], w)
        want = scan_all(Y[:i], T[:i], y, d, dd, T[i], w)
        assert got == want, (i, got, want)
        hits += want > 0
        hist.append(y_new, T[i])
    # the curve runs over its first loop again: the test is not vacuous
    assert hits > 10, hits


def test_no_return_on_a_curve_that_never_comes_back() -> None:
    rng = np.random.default_rng(5)
    n = 6
    w = np.ones(n)
    Y = np.cumsum(np.abs(rng.normal(0.1, 0.02, (300, n))), axis=0)  # monotone in every component
    T = np.gradient(Y, axis=0)
    T /= np.linalg.norm(T, axis=1)[:, None]
    hist = _History(Y[0], T[0])
    for i in range(1, 300):
        d = Y[i] - Y[i - 1]
        assert hist.returned_to(Y[i - 1], d, float(d @ d), T[i], w) == -1
        hist.append(Y[i], T[i])
    # every block but the last is pruned by its bounding box when the step is at the end
    y = Y[-1]
    rows = hist._candidates(y, w, 1.25 * float(np.linalg.norm(Y[-1] - Y[-2])))
    assert rows.size <= 2 * _History._BLOCK
