"""Invariant checks for continuation results, for tests of this package and its users.

:func:`assert_branch_consistent` is meant to be called on every branch (or curve) a test
computes. It accepts :class:`~continuation.Branch` and, by duck typing, any result with the
same core attributes (``x``, ``p``, ``arclength``, ``special_points``; optionally
``eigenvalues``, ``n_unstable``, ``stable``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._problem import Problem
from ._settings import Settings

# Change of the unstable count expected at each kind of special point (absolute value).
_EXPECTED_CHANGE = {"LP": (1,), "BP": (1,), "HB": (2,)}


def assert_branch_consistent(
    branch: Any,
    prob: Problem | None = None,
    tol: float | None = None,
    *,
    check_special_changes: bool = True,
) -> None:
    """Assert the invariants of a continuation result.

    Checks
    ------
    * array shapes agree and arrays are read-only;
    * ``|f(x, p)|_inf <= tol`` at every point (``tol`` defaults to ``10 * newton_tol`` of the
      branch's settings, ``1e-8`` if it has none);
    * the arclength is strictly increasing;
    * when eigenvalues are present: they are sorted by descending real part, ``n_unstable``
      equals the number of eigenvalues with ``Re λ > stability_tol * max(1, max|λ|)`` and
      ``stable == (n_unstable == 0)``;
    * every special point's bracket lies within the arclength range, its ``index`` brackets
      it (``arclength[index] == bracket[0]``), its located point lies near the chord of the
      bracket, ``unstable_change`` equals the counts at the bracket ends, and the count changes
      by 1 at LP and BP and by 2 at HB (a BP where the parameter turns, the bifurcating branch
      of a pitchfork, may change it by 0 instead); converged LP/BP/HB satisfy ``f = 0`` and
      have their critical eigenvalue (0, or ``±i omega`` at HB) within ``1e-6 max(1, max|λ|)``;
    * the first and last special points are EP at the ends; special points are in arclength
      order (non-decreasing ``index``); labels are unique.

    Parameters
    ----------
    branch : Branch or duck-typed result
    prob : Problem, optional
        The problem to evaluate residuals with; defaults to ``branch.problem``.
    tol : float, optional
        Residual tolerance.
    check_special_changes : bool
        Whether to check the unstable-count change at LP/BP/HB.

    Raises
    ------
    AssertionError
        Naming the first violated invariant.
    """
    prob = getattr(branch, "problem", None) if prob is None else prob
    settings = getattr(branch, "settings", None)
    if tol is None:
        tol = 10.0 * settings.newton_tol if settings is not None else 1e-8
    x = np.asarray(branch.x)
    p = np.asarray(branch.p)
    s = np.asarray(branch.arclength)
    k = x.shape[0]
    assert x.ndim == 2 and p.ndim == 2, f"x and p must be 2-D, got {x.shape}, {p.shape}"
    assert p.shape[0] == k and s.shape == (k,), f"shapes disagree: {x.shape} {p.shape} {s.shape}"
    for name in ("x", "p", "arclength", "eigenvalues", "n_unstable", "stable"):
        arr = getattr(branch, name, None)
        if isinstance(arr, np.ndarray):
            assert not arr.flags.writeable, f"branch.{name} must be read-only"
    assert k >= 1, "empty branch"
    if k > 1:
        assert np.all(np.diff(s) > 0), "arclength is not strictly increasing"
    if prob is not None:
        for i in range(k):
            r = float(np.max(np.abs(prob.rhs(x[i], p[i]))))
            assert r <= tol, f"|f| = {r:.3e} > {tol:.1e} at point {i} (p = {p[i]})"
    lam = getattr(branch, "eigenvalues", None)
    nu = getattr(branch, "n_unstable", None)
    stab_tol = settings.stability_tol if settings is not None else Settings().stability_tol
    if lam is not None and nu is not None and np.all(np.asarray(nu) >= 0):
        lam = np.asarray(lam)
        nu = np.asarray(nu)
        for i in range(k):
            li = lam[i][np.isfinite(lam[i])]
            re = li.real
            assert np.all(np.diff(re) <= 1e-12 * max(1.0, np.max(np.abs(li), initial=0.0))), (
                f"eigenvalues not sorted by descending real part at point {i}"
            )
            scale = max(1.0, float(np.max(np.abs(li), initial=0.0)))
            count = int(np.count_nonzero(re > stab_tol * scale))
            assert count == nu[i], f"n_unstable[{i}] = {nu[i]} but {count} eigenvalues unstable"
        stable = getattr(branch, "stable", None)
        if stable is not None:
            assert np.array_equal(np.asarray(stable), nu == 0), "stable != (n_unstable == 0)"
    sps = tuple(branch.special_points)
    labels = [sp.label for sp in sps]
    assert len(set(labels)) == len(labels), f"duplicate labels: {labels}"
    if sps:
        assert sps[0].kind == "EP" and sps[0].index == 0, "first special point must be EP at 0"
        if k > 1:
            assert sps[-1].kind == "EP" and sps[-1].index == k - 1, "last must be EP at the end"
    param = getattr(branch, "param", None)
    indices = [sp.index for sp in sps]
    assert indices == sorted(indices), f"special points not in arclength order: {labels}"
    for sp in sps:
        if sp.kind == "EP":
            continue
        i = sp.index
        assert 0 <= i < k - 1, f"{sp.label}: index {i} outside [0, {k - 2}]"
        lo, hi = sp.bracket
        assert lo == s[i] and hi == s[i + 1], f"{sp.label}: bracket {sp.bracket} != arclength"
        ya = np.append(x[i], p[i])
        yb = np.append(x[i + 1], p[i + 1])
        y = np.append(sp.x, sp.p)
        d = yb - ya
        tau = min(max(float((y - ya) @ d) / float(d @ d), 0.0), 1.0)
        dist = float(np.linalg.norm(y - ya - tau * d))
        assert dist <= 0.5 * np.linalg.norm(d) + 1e-9, f"{sp.label} lies outside its bracket"
        if nu is not None and np.all(np.asarray(nu) >= 0):
            expected_pair = (int(nu[i]), int(nu[i + 1]))
            assert tuple(sp.unstable_change) == expected_pair, (
                f"{sp.label}: unstable_change {sp.unstable_change} != counts {expected_pair}"
            )
            if check_special_changes and sp.kind in _EXPECTED_CHANGE:
                change = abs(expected_pair[1] - expected_pair[0])
                allowed = _EXPECTED_CHANGE[sp.kind]
                tangents = getattr(branch, "tangents", None)
                if sp.kind == "BP" and tangents is not None and param is not None:
                    t = np.asarray(tangents)[:, -1]
                    if t[i] * t[i + 1] < 0:
                        allowed = (0, 1)
                assert change in allowed, (
                    f"{sp.label}: unstable count changes by {change}, expected {allowed}"
                )
        if prob is not None and sp.converged and sp.kind in ("LP", "BP", "HB"):
            r = float(np.max(np.abs(prob.rhs(sp.x, sp.p))))
            assert r <= tol, f"{sp.label}: |f| = {r:.3e} at the located point"
        lam_sp = np.asarray(sp.eigenvalues)
        lam_sp = lam_sp[np.isfinite(lam_sp)]
        if sp.converged and lam_sp.size and sp.kind in ("LP", "BP", "HB"):
            scale = max(1.0, float(np.max(np.abs(lam_sp))))
            # the critical eigenvalue(s) at the located point: 0 at LP/BP, ±iω at HB
            target = 1j * float(sp.data["omega"]) if sp.kind == "HB" else 0.0
            gap = float(np.min(np.abs(lam_sp - target)))
            assert gap <= 1e-6 * scale, f"{sp.label}: no eigenvalue near {target} (gap {gap:.2e})"
