"""User events on a branch, and the root finder that locates sign changes along a curve."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._palc import JacobianFn, ResidualFn, bordered_newton
from ._settings import Settings
from ._status import ContinuationError

_RESERVED = frozenset({"LP", "HB", "BP", "EP", "CP", "BT", "GH", "ZH", "HH", "LPC", "PD", "NS"})


@dataclass(frozen=True)
class Event:
    """A user test function whose sign changes along a branch are recorded.

    Parameters
    ----------
    fn : callable
        ``fn(x, p) -> float`` with the state ``x`` (shape ``(n,)``) and the full parameter
        vector ``p`` (shape ``(m,)``).
    name : str
        Kind of the recorded special points (labels ``name1``, ``name2``...). Must not be a
        built-in kind (LP, HB, BP, EP, ...).
    """

    fn: Callable[[np.ndarray, np.ndarray], float]
    name: str

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ContinuationError(f"Event.fn must be callable, got {type(self.fn).__name__}")
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ContinuationError(f"Event.name must be an identifier, got {self.name!r}")
        if self.name in _RESERVED:
            raise ContinuationError(
                f"Event.name {self.name!r} is a built-in kind; choose another name"
            )


@dataclass
class CurveRoot:
    """A located zero of a scalar test function on the curve."""

    y: np.ndarray
    value: float
    converged: bool
    iterations: int


def point_on_chord(
    residual: ResidualFn,
    jacobian: JacobianFn,
    ya: np.ndarray,
    yb: np.ndarray,
    theta: float,
    settings: Settings,
) -> np.ndarray | None:
    """The curve point on the hyperplane normal to the chord through ``ya + theta (yb - ya)``.

    Returns ``None`` when the corrector fails.
    """
    d = yb - ya
    d = d / np.linalg.norm(d)
    guess = ya + theta * (yb - ya)
    res = bordered_newton(
        residual, jacobian, guess, d, lambda z: float(d @ (z - guess)),
        settings.newton_tol, settings.newton_max_iter,
    )  # fmt: skip
    return res.y if res.converged else None


def locate_on_curve(
    residual: ResidualFn,
    jacobian: JacobianFn,
    ya: np.ndarray,
    yb: np.ndarray,
    fa: float,
    fb: float,
    test: Callable[[np.ndarray], float],
    settings: Settings,
) -> CurveRoot:
    """Zero of ``test`` on the curve between two points where it changes sign.

    The curve between ``ya`` and ``yb`` is parametrised by the chord coordinate ``theta`` in
    ``[0, 1]`` (each trial point corrected onto the curve); the Illinois variant of regula
    falsi keeps the bracket and converges superlinearly. Stops when ``|test| <=
    settings.locate_tol`` or the bracket is shorter than ``settings.bisection_tol`` (in chord
    length); ``converged`` is false when ``settings.locate_max_iter`` is reached first.
    """
    chord = float(np.linalg.norm(yb - ya))
    a, b = 0.0, 1.0
    best = CurveRoot(ya if abs(fa) <= abs(fb) else yb, min(fa, fb, key=abs), False, 0)
    side = 0
    for it in range(1, settings.locate_max_iter + 1):
        theta = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not a < theta < b:
            theta = 0.5 * (a + b)
        y = point_on_chord(residual, jacobian, ya, yb, theta, settings)
        if y is None:  # fall back to bisection of the bracket
            theta = 0.5 * (a + b)
            y = point_on_chord(residual, jacobian, ya, yb, theta, settings)
            if y is None:
                return CurveRoot(best.y, best.value, False, it)
        ft = float(test(y))
        if not np.isfinite(ft):
            return CurveRoot(best.y, best.value, False, it)
        if abs(ft) <= abs(best.value):
            best = CurveRoot(y, ft, False, it)
        if abs(ft) <= settings.locate_tol or (b - a) * chord <= settings.bisection_tol:
            return CurveRoot(y, ft, True, it)
        if np.sign(ft) == np.sign(fb):
            b, fb = theta, ft
            if side == -1:
                fa *= 0.5  # Illinois: halve the retained end's value to avoid stagnation
            side = -1
        else:
            a, fa = theta, ft
            if side == +1:
                fb *= 0.5
            side = +1
    return CurveRoot(best.y, best.value, False, settings.locate_max_iter)
