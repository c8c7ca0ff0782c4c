"""The result of an equilibrium continuation: an immutable :class:`Branch`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._problem import Problem
from ._results import SpecialPoint
from ._settings import Settings
from ._status import Status


def _frozen(a: Any, dtype: Any = None) -> np.ndarray:
    if dtype is None:
        dtype = complex if np.iscomplexobj(a) else float
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def _plain_complex(a: np.ndarray) -> list:
    return [[[float(z.real), float(z.imag)] for z in row] for row in a]


@dataclass(frozen=True, eq=False)
class Branch:
    """A branch of equilibria ``f(x, p) = 0`` continued in one parameter.

    Attributes
    ----------
    x : ndarray, shape (k, n)
        States along the branch, ordered by arclength: a two-way run goes from the far end of
        its backward part through the start (``start_index``) to the far end of its forward
        part; a one-way run starts at its start point (``start_index == 0``).
    p : ndarray, shape (k, m)
        Full parameter vectors (only column ``param`` varies).
    param : int
        Index of the continuation parameter in ``p``.
    arclength : ndarray, shape (k,)
        Pseudo-arclength from the first point: chord lengths in ``(x, p[param])`` in the
        Euclidean norm, or the weighted one when the run was given ``weights``.
    tangents : ndarray, shape (k, n + 1)
        Unit tangents in ``(x, p[param])`` along the order of the branch.
    eigenvalues : ndarray, shape (k, n), complex
        Eigenvalues of ``f_x``, sorted by descending real part. In the large sparse case (see
        ``Settings.dense_eig_max_n``) only the rightmost ``Settings.n_sparse_eigs`` are
        computed and the rest are ``nan``.
    stable : ndarray, shape (k,), bool
        ``n_unstable == 0``.
    n_unstable : ndarray, shape (k,), int
        Number of eigenvalues with ``Re λ > Settings.stability_tol * max(1, max|λ|)``.
    special_points : tuple of SpecialPoint
        Located LP, HB, BP, user events and the two end points EP, in arclength order.
    status : Status
        Why the branch ended (the more informative of its two ends).
    message : str
        Specific message naming both ends.
    nfev, njev, newton_iterations, rejected_steps : int
        Work counters: evaluations of ``f`` (calls, finite differences included), Jacobian
        evaluations, corrector iterations, rejected steps.
    wall_time : float
        Seconds.
    problem : Problem
        The problem that produced the branch (a new run can start from it).
    settings : Settings
        The settings used.
    bounds : tuple of float
        The parameter interval requested.
    start_index : int
        Index of the point the continuation started from.
    weights : ndarray, shape (n + 1,), optional
        Arclength weights of the run (``None``: all ones); reused by :func:`switch_branch`.
    """

    x: np.ndarray
    p: np.ndarray
    param: int
    arclength: np.ndarray
    tangents: np.ndarray
    eigenvalues: np.ndarray
    stable: np.ndarray
    n_unstable: np.ndarray
    special_points: tuple[SpecialPoint, ...]
    status: Status
    message: str
    nfev: int
    njev: int
    newton_iterations: int
    rejected_steps: int
    wall_time: float
    problem: Problem = field(repr=False)
    settings: Settings = field(repr=False)
    bounds: tuple[float, float] = (-np.inf, np.inf)
    start_index: int = 0
    weights: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.weights is not None:
            object.__setattr__(self, "weights", _frozen(self.weights, float))
        object.__setattr__(self, "x", _frozen(self.x, float))
        object.__setattr__(self, "p", _frozen(self.p, float))
        object.__setattr__(self, "arclength", _frozen(self.arclength, float))
        object.__setattr__(self, "tangents", _frozen(self.tangents, float))
        object.__setattr__(self, "eigenvalues", _frozen(self.eigenvalues, complex))
        object.__setattr__(self, "stable", _frozen(self.stable, bool))
        object.__setattr__(self, "n_unstable", _frozen(self.n_unstable, int))
        object.__setattr__(self, "special_points", tuple(self.special_points))

    def __len__(self) -> int:
        return self.x.shape[0]

    def __repr__(self) -> str:
        pv = self.param_values
        labels = " ".join(sp.label for sp in self.special_points)
        return (
            f"Branch({len(self)} points, {self.param_name} in [{pv.min():.6g}, {pv.max():.6g}], "
            f"status={self.status.name}, special points: {labels})"
        )

    @property
    def param_values(self) -> np.ndarray:
        """The continuation parameter along the branch, shape ``(k,)``."""
        return self.p[:, self.param]

    @property
    def param_name(self) -> str:
        """Name of the continuation parameter."""
        return self.problem.names[self.param]

    @property
    def success(self) -> bool:
        """Whether the branch ended normally (bound, step cap, closed loop...)."""
        return self.status.success

    def points(self, kind: str) -> tuple[SpecialPoint, ...]:
        """The special points of one kind (``"LP"``, ``"HB"``, ``"BP"``, ``"EP"``, event names)."""
        return tuple(sp for sp in self.special_points if sp.kind == kind)

    def problem_at(self, i: int) -> Problem:
        """The branch's problem restarted at point ``i`` (state and full parameter vector)."""
        k = len(self)
        if not -k <= int(i) < k:
            raise IndexError(f"point index {i} outside a branch of {k} points")
        return self.problem.with_start(self.x[i], self.p[i])

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation (complex numbers as ``[re, im]``)."""
        return {
            "param": self.param,
            "param_name": self.param_name,
            "names": list(self.problem.names),
            "x": self.x.tolist(),
            "p": self.p.tolist(),
            "arclength": self.arclength.tolist(),
            "eigenvalues": _plain_complex(self.eigenvalues),
            "stable": self.stable.tolist(),
            "n_unstable": self.n_unstable.tolist(),
            "special_points": [sp.to_dict() for sp in self.special_points],
            "status": self.status.name,
            "message": self.message,
            "nfev": self.nfev,
            "njev": self.njev,
            "newton_iterations": self.newton_iterations,
            "rejected_steps": self.rejected_steps,
            "wall_time": self.wall_time,
            "bounds": [float(b) for b in self.bounds],
            "start_index": self.start_index,
            "weights": None if self.weights is None else self.weights.tolist(),
        }
