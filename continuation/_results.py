"""Immutable results: special points (and, in other modules, branches and curves)."""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np


def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=complex if np.iscomplexobj(a) else float)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class SpecialPoint:
    """A located special point on a branch or curve, with honest quality flags.

    Attributes
    ----------
    kind : str
        ``"LP"``, ``"HB"``, ``"BP"``, ``"EP"`` on equilibrium branches; ``"CP"``, ``"BT"``,
        ``"GH"``, ``"ZH"``, ``"HH"`` on two-parameter curves; ``"LPC"``, ``"PD"``, ``"NS"`` on
        cycle branches; user event names for :class:`Event` hits.
    index : int
        Index of the branch point just before the special point (the bracket is
        ``[index, index + 1]``).
    x, p : ndarray
        Located state and full parameter vector.
    converged : bool
        Whether the refinement met its tolerance; an unconverged point is kept and marked.
    bracket : tuple of float
        Arclength interval that contained the sign change of the test function.
    unstable_change : tuple of int
        Number of unstable eigenvalues (or multipliers) before and after the point.
    eigenvalues : ndarray
        Eigenvalues (or Floquet multipliers) at the located point.
    data : mapping
        Kind-specific data: for HB ``omega``, ``l1``, ``q`` (critical eigenvector), ``pvec``
        (adjoint); for BT ``a``, ``b``; for CP ``c``; for GH ``l2``; etc.
    label : str
        A running label such as ``"LP1"``, ``"HB2"``.
    """

    kind: str
    index: int
    x: np.ndarray
    p: np.ndarray
    converged: bool
    bracket: tuple[float, float] = (float("nan"), float("nan"))
    unstable_change: tuple[int, int] = (-1, -1)
    eigenvalues: np.ndarray = field(default_factory=lambda: np.empty(0))
    data: Any = field(default_factory=dict)
    label: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _frozen(self.x))
        object.__setattr__(self, "p", _frozen(self.p))
        object.__setattr__(self, "eigenvalues", _frozen(self.eigenvalues))
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python representation for JSON export (complex values as [re, im])."""

        def plain(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                if np.iscomplexobj(v):
                    return [[float(z.real), float(z.imag)] for z in v.ravel()]
                return v.tolist()
            if isinstance(v, complex | np.complexfloating):
                return [float(v.real), float(v.imag)]
            if isinstance(v, np.generic):
                return v.item()
            return v

        return {
            "kind": self.kind,
            "label": self.label,
            "index": self.index,
            "x": self.x.tolist(),
            "p": self.p.tolist(),
            "converged": self.converged,
            "bracket": list(self.bracket),
            "unstable_change": list(self.unstable_change),
            "eigenvalues": plain(self.eigenvalues),
            "data": {k: plain(v) for k, v in self.data.items()},
        }
