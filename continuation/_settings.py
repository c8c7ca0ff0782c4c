"""Immutable, validated settings of a continuation run."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from ._status import ContinuationError


@dataclass(frozen=True)
class Settings:
    """Step-size control, corrector tolerances, limits and detection switches.

    Step sizes are pseudo-arclength lengths in the (state, parameter) space, with the norm
    weighted as described by the algorithm that uses them. Every value is checked when built;
    a bad value raises :class:`ContinuationError` echoing it.
    """

    ds: float = 1e-2
    """Initial step size."""
    ds_min: float = 1e-8
    """Smallest step before the run stops with ``Status.NEWTON_FAILED``."""
    ds_max: float = 0.1
    """Largest step size."""
    max_steps: int = 2000
    """Maximum number of accepted steps in one direction."""
    newton_tol: float = 1e-10
    """Corrector tolerance on the residual norm (and on the Newton update)."""
    newton_max_iter: int = 8
    """Maximum corrector iterations per step."""
    step_increase: float = 1.3
    """Growth factor of the step after a quick convergence."""
    step_decrease: float = 0.5
    """Shrink factor after a rejected step."""
    detect_folds: bool = True
    detect_hopf: bool = True
    detect_branch_points: bool = True
    detect_codim2: bool = True
    compute_eigenvalues: bool = True
    chord_newton: bool = True
    """Periodic orbits: the corrector reuses the factorised collocation Jacobian over its
    iterations (chord Newton, refreshed when the updates contract poorly) instead of
    re-assembling it at every iteration; the tangent and the Floquet multipliers use the
    exact Jacobian either way. False gives full Newton (for comparison)."""
    locate_tol: float = 1e-10
    """Tolerance of the Newton refinement of special points."""
    locate_max_iter: int = 30
    """Iteration cap of point refinement (a point hitting it is kept and marked unconverged)."""
    bisection_tol: float = 1e-12
    """Bracket width (in arclength) at which bisection on a test function stops."""
    neutral_saddle_tol: float = 1e-8
    """|Im λ| below this (relative) counts a pair as real: a neutral saddle, not a Hopf point."""
    stability_tol: float = 1e-10
    """An eigenvalue counts as unstable when ``Re λ > stability_tol * max(1, max|λ|)``.

    The threshold is relative to the spectral radius because the computed eigenvalues carry
    an absolute error of about ``eps * max|λ|``; it must stay far above that error and far
    below the smallest growth rate that matters. With the default, a stiff field with
    ``max|λ| ~ 3e3`` (the UAV model) counts every real part above 3e-7 as unstable, so a
    real eigenvalue of +5e-5 next to a fold is counted (tested), while the LAPACK error
    (~7e-13 there) cannot be. Raise it only for fields known to less than that accuracy."""
    dense_eig_max_n: int = 200
    """Up to this state dimension all eigenvalues are computed densely (even for a sparse
    Jacobian); above it only the ``n_sparse_eigs`` rightmost ones, with ARPACK."""
    n_sparse_eigs: int = 8
    """Number of rightmost eigenvalues computed in the large sparse case."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool):
                continue
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ContinuationError(f"Settings.{f.name} must be a finite number, got {value!r}")
        positive = (
            "ds",
            "ds_min",
            "ds_max",
            "newton_tol",
            "locate_tol",
            "bisection_tol",
            "neutral_saddle_tol",
            "stability_tol",
        )
        for name in positive:
            if getattr(self, name) <= 0:
                raise ContinuationError(f"Settings.{name} must be > 0, got {getattr(self, name)!r}")
        for name in (
            "max_steps",
            "newton_max_iter",
            "locate_max_iter",
            "dense_eig_max_n",
            "n_sparse_eigs",
        ):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ContinuationError(f"Settings.{name} must be an integer >= 1, got {value!r}")
        if not self.ds_min <= abs(self.ds) <= self.ds_max:
            raise ContinuationError(
                f"Settings needs ds_min <= |ds| <= ds_max, got ds_min={self.ds_min!r}, "
                f"ds={self.ds!r}, ds_max={self.ds_max!r}"
            )
        if not self.step_increase >= 1.0:
            raise ContinuationError(
                f"Settings.step_increase must be >= 1, got {self.step_increase!r}"
            )
        if not 0.0 < self.step_decrease < 1.0:
            raise ContinuationError(
                f"Settings.step_decrease must be in (0, 1), got {self.step_decrease!r}"
            )

    def replace(self, **changes: object) -> Settings:
        """A validated copy with some fields changed."""
        return replace(self, **changes)
