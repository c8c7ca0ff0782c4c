"""Two-parameter study of the UAV's steady turns (issue 5 item 2, [Y21] Figs. 7–11, spec §7.3–7.5).

Starting from every fold (LP) and every *steering* Hopf point (HB, a speed–sideslip–yaw mode,
see :func:`validation.study.steering_share`) of the one-parameter branch at ``V0`` (77 m/s by
default), the fold and Hopf curves are continued in the planes (θ_l, V0), (θ_l, S_r) and
(θ_l, μ), both directions, with the codimension-2 points (CP, BT, GH, ...) the engine locates
on them. Curves reached from two starting points (LP1 and LP2 on one fold curve through a
cusp) are kept once, with both starting labels.

The **stability atlas** of each plane re-continues the one-parameter branch in θ_l at a grid of
values of the second parameter (with :func:`validation.study.steering_study`, the same branch
function as the one-parameter study) and records, for each value, which θ_l intervals of
[0, π/2] carry one stable steady turn, several, none, or a stable limit cycle. Re-continuing
(rather than sectioning the curves) is chosen because (i) it costs only ~0.1–1 s per value with
coarse steps (the special points are located by Newton, not by the step size), (ii) the number
of coexisting stable turns needs the whole branch, which the curves do not give, and (iii) it
makes the comparison with the two-parameter curves (:func:`compare_atlas`) an independent
check: two different computations must put the folds and Hopf points at the same θ_l.

Folds and Hopf points that are not on the curves from the base branch (born inside the plane,
e.g. the LP3/LP4 pair at V0 > 119 m/s of the spec set) show up as atlas points that no curve
passes through; up to ``seed_from_atlas`` further curves are started from them (their starting
label is ``"LP3@122.308"``: point and value).

Limit cycles in the atlas come from the sign of the first Lyapunov coefficient: an interval
with no stable steady turn next to a supercritical steering Hopf point, on its unstable side,
is marked "cycle" (the stable cycle born there). Its extent in θ_l is *not* computed: one
family costs ~20 s (the canard-like family of the spec set at 77 m/s, 75 orbits), so a family
per atlas value would exceed the 5-minute budget; the one-parameter study computes it at V0.

Conventions: θ_l (``steer_angle``) in rad, V0 and V in m/s, S_r (``rudder_area``) in m², μ
dimensionless. The branch is followed through θ_l < 0 when it turns back there (asymmetric
"spin" solutions, spec §5.4); by the mirror symmetry θ_l → -θ_l a steady turn at -θ_l is one at
+θ_l, so the atlas counts the branch at |θ_l|. Curves may pass slightly below θ_l = 0 (down to
``-theta_margin``); reports use their θ_l ∈ [0, π/2] part.

Failure is a value: a curve that stops part-way keeps its points with its status and message;
an atlas value whose trim or branch fails is a row with that status; the other curves and the
atlas are still produced. Library code: no printing, plotting or files.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from continuation import (
    ContinuationError,
    Curve,
    Problem,
    Settings,
    SpecialPoint,
    continue_fold,
    continue_hopf,
)
from reduced_model import AircraftParameters, GroundModel, TrimError
from validation._arrays import frozen_array
from validation.study import HopfMode, StagePoint, SteeringStudy, steering_study

__all__ = [
    "ATLAS_BRANCH_SETTINGS",
    "CURVE_SETTINGS",
    "FREE_PARAMETERS",
    "PLANE_BOUNDS",
    "REGION_KINDS",
    "SECTION_VALUES",
    "Atlas",
    "AtlasCheck",
    "AtlasInterval",
    "AtlasRow",
    "Codim2Point",
    "Plane",
    "PlaneCurve",
    "PlaneStudy",
    "compare_atlas",
    "plane_problem",
    "plane_structure",
    "row_from_study",
    "stability_atlas",
    "two_parameter_study",
]

log = logging.getLogger(__name__)

FREE_PARAMETERS: tuple[str, ...] = ("steer_angle", "V0", "rudder_area", "mu")
"""The parameter vector ``p`` of the two-parameter problem, in this order (θ_l is slot 0)."""

PLANE_BOUNDS: Mapping[str, tuple[float, float]] = {
    "V0": (20.0, 125.0),
    "rudder_area": (0.0, 3.5),
    "mu": (0.002, 0.07),
}
"""The second-parameter ranges of [Y21] (m/s, m², -)."""

SECTION_VALUES: Mapping[str, tuple[float, ...]] = {
    "V0": (50.0, 57.0, 70.0, 90.0),
    "rudder_area": (0.5, 3.4),
    "mu": (0.005, 0.06),
}
"""Default one-parameter sections (Figs. 8 and 11: the paper's ranges [45, 55], [55, 58],
[60, 82], > 82 m/s; μ < 0.008 and > 0.055)."""

CURVE_SETTINGS: Mapping[str, Settings] = {
    "V0": Settings(ds=1e-2, ds_max=1.0, max_steps=1500, locate_max_iter=12),
    "rudder_area": Settings(ds=1e-2, ds_max=0.3, max_steps=1500, locate_max_iter=12),
    "mu": Settings(ds=1e-3, ds_max=0.3, max_steps=1500, locate_max_iter=12),
}
"""Step control of the fold/Hopf curves per plane. Arclength is Euclidean in SI units of
(x, θ_l, p2), dominated by the speed states: ds_max = 1 allows ~1 m/s of speed change per step
in the V0 plane; the narrower S_r and μ ranges get 0.3 so that the curves keep 30–50 points.
``locate_max_iter = 12`` (engine default 30): Newton on a defining system converges in fewer
than 8 iterations when it converges at all; on the calibrated set's low-speed Hopf curve a
dozen GH/HH candidates that never converge (l1 flat near zero) cost 30 iterations of a
finite-difference gradient of l1 each (the V0 plane took 229 s, 82 s with the cap). Points that
hit the cap are kept and marked unconverged."""

ATLAS_BRANCH_SETTINGS = Settings(ds=1e-3, ds_max=0.3, max_steps=1500)
"""Step control of the atlas branches and sections: coarse steps (~0.3–1 s per branch; a
typical branch has ~300 points). The LP/HB points are located by Newton on their test
functions, so their θ_l does not depend on the step, but with ds_max = 1 the Hopf location at
V0 = 114 m/s converged onto a different Hopf point 0.13 rad away (spec set), hence 0.3."""

REGION_KINDS: Mapping[str, str] = {
    "one": "one stable steady turn",
    "several": "several stable steady turns",
    "cycle": "no stable steady turn; a stable limit cycle is born at the bordering supercritical "
    "steering Hopf point (its extent in θ_l is not computed)",
    "none": "no stable steady turn on the branch",
    "stop": "the branch speed is below V_floor (the UAV comes to rest; not resolved)",
}
"""Atlas region kinds and their meaning."""

ProgressFn = Callable[[str, int, int], None]
"""``progress(stage, done, total)``: e.g. ``("V0 curves", 2, 3)``, ``("V0 atlas", 17, 40)``."""

_THETA_MAX = math.pi / 2


def _num(v: Any) -> Any:
    """Plain JSON-able number (NaN and inf kept as floats; the writer maps them to null)."""
    if isinstance(v, np.generic):
        return v.item()
    return v


# -- the problem ---------------------------------------------------------------------------------
class _Guarded:
    """``f``/``jac``/``dfdp`` whose model errors become NaN: a failed evaluation for the engine.

    The model raises ``ParameterError``/``TrimError`` (``ValueError``) when a predictor step
    leaves a parameter's range (μ < 0) or when no straight-run trim exists at a probed V0 (the
    nose lifts off); numpy may warn on overflow while a trim Newton diverges. The engine
    treats a non-finite value as a failed evaluation and shortens the step, so a curve ends on
    the bound or with a status instead of an exception.
    """

    def __init__(self, fn: Callable[[np.ndarray, np.ndarray], np.ndarray], shape: tuple) -> None:
        self.fn = fn
        self.shape = shape
        self.failures = 0

    def __call__(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        try:
            with np.errstate(all="ignore"):
                return self.fn(x, p)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError, RuntimeWarning) as exc:
            self.failures += 1
            log.debug("model evaluation failed at p = %s: %s", p, exc)
            return np.full(self.shape, np.nan)


def plane_problem(params: AircraftParameters, V0: float) -> tuple[Problem, Any]:
    """The UAV as a problem in ``p = (steer_angle, V0, rudder_area, mu)`` at the trim at ``V0``.

    With ``V0`` or ``mu`` moving, the thrust is re-trimmed for a straight run at the current
    values inside ``f`` (spec §5.2); ``rudder_area`` does not change the trim.

    Returns
    -------
    problem : Problem
        Reduced 12-state field; ``p0 = (0, V0, params.rudder_area, params.mu)``.
    trim : TrimResult

    Raises
    ------
    TrimError
        No straight-run trim at ``V0``.
    """
    params = params.replace(V0=float(V0)) if params.V0 != V0 else params
    model = GroundModel(params)
    trim = model.trim_straight()
    vf = model.vector_field(free=FREE_PARAMETERS)
    n, m = len(trim.x), len(FREE_PARAMETERS)
    prob = Problem(
        _Guarded(vf.f, (n,)),
        trim.x,
        vf.p0,
        jac=_Guarded(vf.jac, (n, n)),
        dfdp=_Guarded(vf.dfdp, (n, m)),
        names=vf.names,
    )
    return prob, trim


def _full_point(sp: SpecialPoint, p_full: np.ndarray) -> SpecialPoint:
    """An engine point of the θ_l-only branch, lifted to the 4-parameter vector."""
    p = np.array(p_full, dtype=float)
    p[0] = float(sp.p[0])
    return SpecialPoint(
        kind=sp.kind,
        index=sp.index,
        x=sp.x,
        p=p,
        converged=sp.converged,
        bracket=sp.bracket,
        unstable_change=sp.unstable_change,
        eigenvalues=sp.eigenvalues,
        data=dict(sp.data),
        label=sp.label,
    )


# -- results -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlaneCurve:
    """One fold (``kind="LP"``) or Hopf (``kind="HB"``) curve of a plane.

    Attributes
    ----------
    label : str
        ``F1``, ``F2``... for fold curves, ``H1``... for Hopf curves.
    kind : str
        ``"LP"`` or ``"HB"``.
    starts : tuple of str
        Labels of the branch points it was reached from (e.g. ``("LP1", "LP2")``); an atlas
        seed is labelled ``"<label>@<value>"``.
    theta, value, V : ndarray (k,)
        θ_l [rad], the second parameter, speed sqrt(u² + v²) [m/s] along the curve.
    hopf : ndarray (k,) of bool
        Hopf curves: ``kappa > 0`` (a true Hopf point; ``False`` on the neutral-saddle
        continuation past a BT point). All true for fold curves.
    l1 : ndarray (k,)
        Hopf curves: first Lyapunov coefficient (NaN elsewhere and on fold curves).
    status : str
        ``"ok"`` (ended on a bound, a closed loop or the step limit), ``"partial"`` (stopped by a
        numerical failure; points up to there kept) or ``"failed"`` (no point).
    message : str
        The engine's message (both ends), or the error that prevented the start.
    curve : Curve or None
        The engine's curve (``None`` when it could not start).
    """

    label: str
    kind: str
    starts: tuple[str, ...]
    theta: np.ndarray
    value: np.ndarray
    V: np.ndarray
    hopf: np.ndarray
    l1: np.ndarray
    status: str
    message: str
    curve: Curve | None = field(repr=False, default=None)

    def __post_init__(self) -> None:
        for name in ("theta", "value", "V", "l1"):
            object.__setattr__(self, name, frozen_array(getattr(self, name)))
        object.__setattr__(self, "hopf", frozen_array(self.hopf, bool))
        object.__setattr__(self, "starts", tuple(self.starts))

    def __len__(self) -> int:
        return self.theta.size

    @property
    def in_range(self) -> np.ndarray:
        """Points with θ_l ∈ [0, π/2] (the part the reports use)."""
        return (self.theta >= 0.0) & (self.theta <= _THETA_MAX)

    def crossings(self, value: float, V_floor: float = 0.0) -> list[tuple[float, float]]:
        """``(θ_l, V)`` where the curve crosses the second-parameter value ``value``.

        Linear interpolation between curve points; for Hopf curves only on the ``kappa > 0``
        part; crossings at a speed below ``V_floor`` are left out.
        """
        out = []
        d = self.value - value
        for i in range(len(self) - 1):
            if not (self.hopf[i] and self.hopf[i + 1]):
                continue
            if d[i] == 0.0 or d[i] * d[i + 1] < 0.0:
                a = 0.0 if d[i] == 0.0 else d[i] / (d[i] - d[i + 1])
                th = float(self.theta[i] + a * (self.theta[i + 1] - self.theta[i]))
                V = float(self.V[i] + a * (self.V[i + 1] - self.V[i]))
                if V >= V_floor:
                    out.append((th, V))
        if len(self) and d[-1] == 0.0 and self.hopf[-1] and self.V[-1] >= V_floor:
            out.append((float(self.theta[-1]), float(self.V[-1])))
        return out

    def to_dict(self, points: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {
            "label": self.label,
            "kind": self.kind,
            "starts": list(self.starts),
            "status": self.status,
            "message": self.message,
            "n_points": len(self),
        }
        if points:
            d.update(
                theta=self.theta.tolist(),
                value=self.value.tolist(),
                V=self.V.tolist(),
                hopf=self.hopf.tolist(),
                l1=self.l1.tolist(),
            )
        return d


@dataclass(frozen=True)
class Codim2Point:
    """A codimension-2 point of a plane (kinds ``CP``, ``BT``, ``GH``, ``ZH``, ``HH``).

    ``theta`` [rad], ``value`` (second parameter), ``V`` [m/s]; ``curves`` the labels of the
    curves it was located on (a BT lies on a fold and a Hopf curve); ``converged`` whether the
    engine's refinement met its tolerance on every one; ``data`` the normal-form coefficients
    (``c``; ``a``, ``b``; ``l2``...) of the first curve.
    """

    kind: str
    label: str
    theta: float
    value: float
    V: float
    curves: tuple[str, ...]
    converged: bool
    data: Mapping[str, Any]

    @property
    def in_range(self) -> bool:
        return 0.0 <= self.theta <= _THETA_MAX

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "label": self.label,
            "theta": self.theta,
            "value": self.value,
            "V": self.V,
            "curves": list(self.curves),
            "converged": self.converged,
            "in_range": self.in_range,
            "data": {
                k: _num(v) for k, v in self.data.items() if isinstance(v, int | float | np.generic)
            },
        }


@dataclass(frozen=True)
class AtlasInterval:
    """A θ_l interval of one atlas row with a uniform verdict.

    ``n_stable``: stable steady turns on the branch at each θ_l of the interval (counted at
    |θ_l|); ``stable_cycle``: a stable limit cycle from a supercritical steering Hopf point
    borders the interval on the side where the steady turn is unstable (its extent is not
    computed: the whole interval up to the next special point is marked); ``stop``: the branch
    was cut there because the speed fell below ``V_floor``.
    """

    theta_lo: float
    theta_hi: float
    n_stable: int
    stable_cycle: bool = False
    stop: bool = False

    @property
    def kind(self) -> str:
        """One of :data:`REGION_KINDS`."""
        if self.stable_cycle and self.n_stable == 0:
            return "cycle"
        if self.n_stable >= 2:
            return "several"
        if self.n_stable == 1:
            return "one"
        return "stop" if self.stop else "none"

    def to_dict(self) -> dict[str, Any]:
        return {
            "theta_lo": self.theta_lo,
            "theta_hi": self.theta_hi,
            "n_stable": self.n_stable,
            "stable_cycle": self.stable_cycle,
            "kind": self.kind,
        }


@dataclass(frozen=True)
class AtlasRow:
    """The one-parameter branch in θ_l at one value of the second parameter.

    ``status``: ``"ok"``, ``"partial"`` (the branch stopped part-way) or ``"failed"`` (no trim
    or no branch), with ``message``. ``points``: the branch's LP and HB points (θ_l signed, as
    continued) as :class:`validation.study.StagePoint`; ``intervals`` cover [0, π/2].
    """

    value: float
    status: str
    message: str
    points: tuple[StagePoint, ...]
    intervals: tuple[AtlasInterval, ...]

    def theta_of(self, kind: str, steering_only: bool = True) -> list[float]:
        """θ_l of the points of one kind (``"LP"`` or ``"HB"``; steering Hopf points only)."""
        return [
            p.theta
            for p in self.points
            if p.kind == kind and (kind != "HB" or not steering_only or p.mode == HopfMode.STEERING)
        ]

    def kind_at(self, theta: float) -> str:
        """Region kind at θ_l (``""`` outside the intervals or when the row failed)."""
        for iv in self.intervals:
            if iv.theta_lo <= theta <= iv.theta_hi:
                return iv.kind
        return ""

    def to_dict(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "status": self.status,
            "message": self.message,
            "points": [
                {
                    "kind": p.kind,
                    "label": p.label,
                    "theta": p.theta,
                    "V": p.V,
                    "l1": p.l1,
                    "mode": p.mode,
                    "unstable_before": p.unstable_before,
                    "unstable_after": p.unstable_after,
                }
                for p in self.points
            ],
            "intervals": [iv.to_dict() for iv in self.intervals],
        }


@dataclass(frozen=True)
class Atlas:
    """Stability atlas of one plane: one :class:`AtlasRow` per second-parameter value."""

    parameter: str
    values: np.ndarray
    rows: tuple[AtlasRow, ...]
    V_floor: float
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", frozen_array(self.values))
        object.__setattr__(self, "rows", tuple(self.rows))

    def kind_grid(self, theta: np.ndarray) -> list[list[str]]:
        """Region kinds on the grid ``rows x theta`` (for shading a plane)."""
        return [[row.kind_at(float(t)) for t in theta] for row in self.rows]

    def values_where(self, predicate: Callable[[AtlasRow], bool]) -> np.ndarray:
        """The second-parameter values whose row satisfies ``predicate``."""
        return np.array([r.value for r in self.rows if r.status != "failed" and predicate(r)])

    def to_dict(self) -> dict[str, Any]:
        return {
            "parameter": self.parameter,
            "V_floor": self.V_floor,
            "wall_time": self.wall_time,
            "rows": [r.to_dict() for r in self.rows],
        }


@dataclass(frozen=True)
class AtlasCheck:
    """Agreement of the atlas's special points with the two-parameter curves.

    ``matched``: ``(value, kind, theta_atlas, theta_curve, curve_label)``; ``atlas_only``:
    atlas points no curve passes through, ``(value, kind, theta, V)``; ``curve_only``: curve
    crossings absent from the atlas branch, ``(value, kind, theta, V, curve_label)``;
    ``max_theta_error`` over the matches [rad].
    """

    matched: tuple[tuple[float, str, float, float, str], ...]
    atlas_only: tuple[tuple[float, str, float, float], ...]
    curve_only: tuple[tuple[float, str, float, float, str], ...]
    max_theta_error: float

    @property
    def agrees(self) -> bool:
        return not self.atlas_only and not self.curve_only

    def to_dict(self) -> dict[str, Any]:
        return {
            "agrees": self.agrees,
            "n_matched": len(self.matched),
            "max_theta_error": self.max_theta_error,
            "atlas_only": [list(a) for a in self.atlas_only],
            "curve_only": [list(c) for c in self.curve_only],
        }


@dataclass(frozen=True)
class Plane:
    """One two-parameter plane (θ_l, ``parameter``).

    ``curves`` (de-duplicated), ``points`` (codimension-2 points merged over the curves),
    ``atlas`` (``None`` if not requested), ``check`` (atlas vs curves), ``sections``
    (one-parameter studies at :data:`SECTION_VALUES`), ``wall_time`` per stage [s].
    """

    parameter: str
    bounds: tuple[float, float]
    base_value: float
    curves: tuple[PlaneCurve, ...]
    points: tuple[Codim2Point, ...]
    atlas: Atlas | None
    check: AtlasCheck | None
    sections: tuple[tuple[float, SteeringStudy], ...] = field(repr=False, default=())
    wall_time: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in ("curves", "points", "sections"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        object.__setattr__(self, "wall_time", dict(self.wall_time))

    def curves_of(self, kind: str) -> tuple[PlaneCurve, ...]:
        return tuple(c for c in self.curves if c.kind == kind)

    def points_of(self, kind: str, in_range: bool = True) -> tuple[Codim2Point, ...]:
        """Codimension-2 points of one kind (by default only those with θ_l ∈ [0, π/2])."""
        return tuple(p for p in self.points if p.kind == kind and (p.in_range or not in_range))

    @property
    def status(self) -> str:
        """``"ok"`` when every curve and atlas row ended normally, else ``"partial"``."""
        bad = [c for c in self.curves if c.status != "ok"]
        if self.atlas is not None:
            bad += [r for r in self.atlas.rows if r.status != "ok"]
        return "partial" if bad else "ok"

    def to_dict(self, points: bool = True) -> dict[str, Any]:
        return {
            "parameter": self.parameter,
            "bounds": list(self.bounds),
            "base_value": self.base_value,
            "status": self.status,
            "curves": [c.to_dict(points) for c in self.curves],
            "codim2_points": [p.to_dict() for p in self.points],
            "atlas": None if self.atlas is None else self.atlas.to_dict(),
            "check": None if self.check is None else self.check.to_dict(),
            "sections": [s for s, _ in self.sections],
            "wall_time": dict(self.wall_time),
        }


@dataclass(frozen=True)
class PlaneStudy:
    """Result of :func:`two_parameter_study` (immutable).

    ``base`` is the one-parameter study at ``V0`` the curves start from; ``planes`` one
    :class:`Plane` per requested second parameter; ``message`` says what could not be done.
    """

    params: AircraftParameters = field(repr=False)
    V0: float
    base: SteeringStudy = field(repr=False)
    planes: tuple[Plane, ...]
    message: str = ""
    wall_time: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "planes", tuple(self.planes))

    def plane(self, parameter: str) -> Plane:
        for p in self.planes:
            if p.parameter == parameter:
                return p
        raise KeyError(f"no plane {parameter!r}; have {[p.parameter for p in self.planes]}")

    @property
    def status(self) -> str:
        if not self.base.success or any(p.status != "ok" for p in self.planes):
            return "partial"
        return "ok"

    def to_dict(self, points: bool = True) -> dict[str, Any]:
        return {
            "V0": self.V0,
            "status": self.status,
            "message": self.message,
            "wall_time": self.wall_time,
            "base_points": [
                {"kind": p.kind, "label": p.label, "theta": p.theta, "V": p.V, "mode": p.mode}
                for p in self.base.special_points
            ],
            "planes": [p.to_dict(points) for p in self.planes],
        }


# -- curves --------------------------------------------------------------------------------------
def _speed(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    return np.hypot(x[..., 0], x[..., 1])


def _plane_curve(label: str, starts: Sequence[str], c: Curve, j: int) -> PlaneCurve:
    if len(c) == 0:
        status = "failed"
    else:
        status = "ok" if c.success else "partial"
    if c.kind == "HB":
        assert c.kappa is not None and c.l1 is not None
        hopf = c.kappa > 0.0
        l1 = np.where(hopf, c.l1, np.nan)
    else:
        hopf = np.ones(len(c), dtype=bool)
        l1 = np.full(len(c), np.nan)
    return PlaneCurve(
        label=label,
        kind=c.kind,
        starts=tuple(starts),
        theta=c.p[:, 0],
        value=c.p[:, j],
        V=_speed(c.x),
        hopf=hopf,
        l1=l1,
        status=status,
        message=f"{c.status.name}: {c.message}",
        curve=c,
    )


def _failed_curve(label: str, kind: str, starts: Sequence[str], message: str) -> PlaneCurve:
    z = np.empty(0)
    return PlaneCurve(label, kind, tuple(starts), z, z, z, np.empty(0, bool), z, "failed", message)


def _on_curve(curve: PlaneCurve, theta: float, value: float, V: float, rtol: float = 2e-3) -> bool:
    """Whether the point (θ_l, value, V) lies on ``curve`` (within the interpolation error)."""
    for th, v in curve.crossings(value):
        if abs(th - theta) <= 1e-4 + rtol * abs(theta) and abs(v - V) <= 0.05 + rtol * V:
            return True
    return False


def _continue_from(
    prob: Problem, sp: SpecialPoint, j: int, bounds: tuple[float, float], theta_margin: float,
    settings: Settings,
) -> Curve | str:  # fmt: skip
    fn = continue_fold if sp.kind == "LP" else continue_hopf
    errors = []
    # An engine exception loses the whole curve (e.g. a singular f_x while a GH point is
    # refined next to a BT point): retry once with smaller steps, which moves the brackets.
    for st in (settings, settings.replace(ds=0.5 * settings.ds, ds_max=0.6 * settings.ds_max)):
        try:
            return fn(
                prob, sp, params=(0, j), bounds=((-theta_margin, _THETA_MAX), bounds),
                settings=st, direction="both",
            )  # fmt: skip
        except (ContinuationError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            errors.append(f"{type(exc).__name__}: {exc}")
            log.warning("curve from %s raised %s", sp.label, errors[-1])
    return f"could not continue from {sp.label}: " + "; retry with smaller steps: ".join(errors)


def _merge_points(curves: Sequence[PlaneCurve], j: int, span: float) -> list[Codim2Point]:
    found: list[dict[str, Any]] = []
    for c in curves:
        if c.curve is None:
            continue
        for sp in c.curve.special_points:
            if sp.kind == "EP":
                continue
            th, val = float(sp.p[0]), float(sp.p[j])
            for f in found:
                if (
                    f["kind"] == sp.kind
                    and abs(f["theta"] - th) <= 1e-5 + 1e-4 * abs(th)
                    and abs(f["value"] - val) <= 1e-4 * span
                ):
                    if c.label not in f["curves"]:
                        f["curves"].append(c.label)
                    f["converged"] = f["converged"] and bool(sp.converged)
                    break
            else:
                found.append(
                    {
                        "kind": sp.kind, "theta": th, "value": val, "V": float(_speed(sp.x)),
                        "curves": [c.label], "converged": bool(sp.converged),
                        "data": dict(sp.data),
                    }
                )  # fmt: skip
    found.sort(key=lambda f: (f["kind"], f["value"]))
    counts: dict[str, int] = {}
    out = []
    for f in found:
        counts[f["kind"]] = counts.get(f["kind"], 0) + 1
        out.append(
            Codim2Point(
                kind=f["kind"],
                label=f"{f['kind']}{counts[f['kind']]}",
                theta=f["theta"],
                value=f["value"],
                V=f["V"],
                curves=tuple(f["curves"]),
                converged=f["converged"],
                data=f["data"],
            )
        )
    return out


# -- atlas ---------------------------------------------------------------------------------------
def row_from_study(value: float, st: SteeringStudy) -> AtlasRow:
    br = st.stage("branch")
    trim = st.stage("trim")
    if trim.status == "failed" or br.status == "failed" or len(st) == 0:
        msg = trim.message if trim.status == "failed" else br.message
        return AtlasRow(float(value), "failed", msg, (), ())
    status = "ok" if br.status == "ok" else "partial"
    message = br.message
    segments = list(st.segments)
    pts_all = [p for p in st.special_points if p.kind in ("LP", "HB")]
    # A branch that retraces itself (a closed curve the engine does not recognise, e.g. in
    # the friction-regularised region near V -> 0) repeats its special points exactly: keep the
    # branch up to the first repeat, so no segment is counted twice.
    stop_index = len(st)
    for k, p in enumerate(pts_all):
        if any(
            q.kind == p.kind and abs(q.theta - p.theta) <= 1e-9 and abs(q.V - p.V) <= 1e-7
            for q in pts_all[:k]
        ):
            stop_index = p.index
            status = "partial"
            message = (
                f"the branch retraces itself from theta = {p.theta:.6g} rad, V = {p.V:.4g} m/s "
                f"({p.label} repeats an earlier point); kept up to there; engine: {br.message}"
            )
            break
    pts = tuple(p for p in pts_all if p.index < stop_index)
    segments = [g for g in segments if g.start < stop_index]
    # Stable coverage at |θ|: each stable segment is monotone in θ between special points.
    # A segment's own points may stop a coarse step short of its bounding special points:
    # extend it to their θ (the segment is monotone in θ between them).
    at = {p.label: p.theta for p in pts}
    pieces: list[tuple[float, float]] = []
    for seg in segments:
        if not seg.stable:
            continue
        ends = [at[lab] for lab in (seg.left, seg.right) if lab in at]
        a = min([seg.theta_range[0], *ends])
        b = max([seg.theta_range[1], *ends])
        if b > 0.0:
            pieces.append((max(a, 0.0), min(b, _THETA_MAX)))
        if a < 0.0:
            pieces.append((max(-b, 0.0), min(-a, _THETA_MAX)))
    # Cycle sides: a supercritical steering HB borders a stable cycle on its unstable side.
    cycle_marks: list[tuple[float, int]] = []  # (|θ_h|, direction in |θ|)
    for p in pts:
        if p.kind != "HB" or p.mode != HopfMode.STEERING or not (p.l1 < 0.0):
            continue
        if p.unstable_before > p.unstable_after:
            seg = next((s for s in segments if s.right == p.label), None)
        else:
            seg = next((s for s in segments if s.left == p.label), None)
        if seg is None:
            continue
        mid = 0.5 * (seg.theta_range[0] + seg.theta_range[1])
        d = 1 if mid > p.theta else -1
        if p.theta < 0.0:
            d = -d
        cycle_marks.append((abs(p.theta), d))
    theta_abs_max = float(np.max(np.abs(st.theta[: max(stop_index, 1)])))
    cut_by_floor = "V_floor" in br.message and stop_index == len(st)
    cuts = {0.0, _THETA_MAX}
    for a, b in pieces:
        cuts.update((a, b))
    for p in pts:
        if abs(p.theta) <= _THETA_MAX:
            cuts.add(abs(p.theta))
    reach = min(theta_abs_max, _THETA_MAX)
    cuts.add(reach)
    grid = sorted(cuts)
    intervals: list[AtlasInterval] = []
    for lo, hi in itertools.pairwise(grid):
        if hi - lo <= 1e-12:
            continue
        mid = 0.5 * (lo + hi)
        n = sum(1 for a, b in pieces if a <= mid <= b)
        cyc = any(
            (d > 0 and abs(lo - th) <= 1e-12) or (d < 0 and abs(hi - th) <= 1e-12)
            for th, d in cycle_marks
        )
        stop = cut_by_floor and mid > reach
        iv = AtlasInterval(float(lo), float(hi), n, cyc, stop)
        if intervals and intervals[-1].kind == iv.kind and intervals[-1].n_stable == n:
            prev = intervals[-1]
            iv = AtlasInterval(prev.theta_lo, float(hi), n, cyc, stop)
            intervals[-1] = iv
        else:
            intervals.append(iv)
    return AtlasRow(float(value), status, message, pts, tuple(intervals))


def stability_atlas(
    params: AircraftParameters,
    parameter: str,
    values: Sequence[float] | np.ndarray,
    V0: float = 77.0,
    settings: Settings | None = None,
    V_floor: float = 0.5,
    progress: ProgressFn | None = None,
) -> Atlas:
    """One-parameter branches in θ_l at each value of ``parameter`` (spec §7.3–7.5 atlas).

    Parameters
    ----------
    params : AircraftParameters
    parameter : {"V0", "rudder_area", "mu"}
        The second parameter; ``V0`` [m/s] re-trims the thrust at each value, ``mu`` too.
    values : sequence of float
        Its values.
    V0 : float
        Straight-run speed [m/s] of the other planes.
    settings : Settings, optional
        Branch step control (default :data:`ATLAS_BRANCH_SETTINGS`).
    V_floor : float
        Branch cut speed [m/s] (see :func:`validation.study.steering_study`).
    progress : callable, optional
        ``progress(f"{parameter} atlas", done, total)``.

    Returns
    -------
    Atlas
        A value whose trim or branch fails is a row with status ``"failed"`` and the reason.
    """
    if parameter not in PLANE_BOUNDS:
        raise ValueError(f"parameter must be one of {tuple(PLANE_BOUNDS)}, got {parameter!r}")
    settings = ATLAS_BRANCH_SETTINGS if settings is None else settings
    vals = np.asarray(values, dtype=float).reshape(-1)
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"atlas values must be a non-empty list of finite numbers, got {values!r}")
    t0 = time.perf_counter()
    rows = []
    for k, c in enumerate(vals):
        rows.append(_atlas_row(params, parameter, float(c), V0, settings, V_floor))
        if progress is not None:
            progress(f"{parameter} atlas", k + 1, vals.size)
    return Atlas(parameter, vals, tuple(rows), float(V_floor), time.perf_counter() - t0)


def _section(
    params: AircraftParameters, parameter: str, value: float, V0: float, settings: Settings,
    V_floor: float,
) -> SteeringStudy:  # fmt: skip
    if parameter == "V0":
        p, v0 = params, value
    else:
        try:
            p, v0 = params.replace(**{parameter: value}), V0
        except ValueError as exc:
            raise ValueError(f"{parameter} = {value!r}: {exc}") from None
    return steering_study(
        p, V0=v0, theta_bounds=(-_THETA_MAX, _THETA_MAX), V_floor=V_floor, cycles=False,
        settings=settings,
    )  # fmt: skip


def _atlas_row(params, parameter, value, V0, settings, V_floor) -> AtlasRow:
    # A straight-run trim that diverges (no trim: the nose lifts off) may overflow on its way
    # to failing; that is a failed row, not a warning (pytest turns warnings into errors).
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            st = _section(params, parameter, value, V0, settings, V_floor)
    except (ValueError, TrimError, ArithmeticError, RuntimeWarning) as exc:
        return AtlasRow(float(value), "failed", str(exc), (), ())
    return row_from_study(value, st)


def compare_atlas(
    plane: Plane, theta_tol: float = 2e-4, rtol: float = 0.02, steering_only: bool = True
) -> AtlasCheck:
    """Compare the atlas's LP/HB points with the crossings of the plane's curves.

    At each atlas value, every fold (steering Hopf) point of the re-continued branch must lie
    on a fold (Hopf) curve: ``|θ_atlas - θ_curve| <= theta_tol + rtol |θ|`` and the speeds
    within ``rtol``; and every crossing of a curve with that value, at θ_l ∈ [-theta_margin,
    π/2] and above the speed floor, must be a point of the branch. Unmatched points on either
    side are listed (a fold born away from the 77 m/s branch's curves is ``atlas_only``; a
    curve crossing on a solution branch not connected to the straight trim is ``curve_only``).

    Returns
    -------
    AtlasCheck
    """
    if plane.atlas is None:
        raise ValueError(f"plane {plane.parameter!r} has no atlas to compare")
    theta_lo = min((float(c.theta.min()) for c in plane.curves if len(c)), default=0.0)
    matched, atlas_only, curve_only = [], [], []
    worst = 0.0
    for row in plane.atlas.rows:
        if row.status == "failed":
            continue
        for kind in ("LP", "HB"):
            cands = [
                (th, V, c.label)
                for c in plane.curves_of(kind)
                for th, V in c.crossings(row.value, plane.atlas.V_floor)
                if theta_lo <= th <= _THETA_MAX
            ]
            used = [False] * len(cands)
            for p in row.points:
                if p.kind != kind:
                    continue
                best, best_k = math.inf, -1
                for k, (th, V, _) in enumerate(cands):
                    if used[k]:
                        continue
                    ok_V = abs(V - p.V) <= 0.05 + rtol * p.V
                    err = abs(th - p.theta)
                    if ok_V and err <= theta_tol + rtol * abs(p.theta) and err < best:
                        best, best_k = err, k
                if best_k >= 0:
                    used[best_k] = True
                    matched.append((row.value, kind, p.theta, cands[best_k][0], cands[best_k][2]))
                    worst = max(worst, best)
                elif theta_lo <= p.theta <= _THETA_MAX and not (
                    kind == "HB" and steering_only and p.mode != HopfMode.STEERING
                ):
                    # Suspension Hopf points start no curve: only a steering one is missing.
                    atlas_only.append((row.value, kind, p.theta, p.V))
            for k, (th, V, lab) in enumerate(cands):
                if not used[k] and th >= 0.0:
                    curve_only.append((row.value, kind, th, V, lab))
    return AtlasCheck(tuple(matched), tuple(atlas_only), tuple(curve_only), worst)


def plane_structure(plane: Plane, V_floor: float = 0.5) -> dict[str, Any]:
    """The structure of a plane as plain data (the content of the stored references).

    Curve counts by kind with their starting labels and statuses; the codimension-2 points
    with θ_l ∈ [0, π/2] and speed V >= ``V_floor`` [m/s] (kind, θ_l, value, V, curves) and
    their counts by kind; the atlas check (agreement, number of matches, largest θ_l
    difference). Points below the speed floor are left out: there the friction
    regularisation decides the solution (model_spec §9.4) and every branch is cut (the
    calibrated set's low-speed Hopf curve crosses a cluster of BT/CP/GH points at V < 0.1 m/s).
    """
    pts = [p for p in plane.points if p.in_range and p.V >= V_floor]
    counts: dict[str, int] = {}
    for p in pts:
        counts[p.kind] = counts.get(p.kind, 0) + 1
    return {
        "parameter": plane.parameter,
        "bounds": list(plane.bounds),
        "curves": {
            kind: [{"starts": list(c.starts), "status": c.status} for c in plane.curves_of(kind)]
            for kind in ("LP", "HB")
        },
        "codim2_counts": counts,
        "codim2": [
            {
                "kind": p.kind,
                "label": p.label,
                "theta": p.theta,
                "value": p.value,
                "V": p.V,
                "curves": list(p.curves),
                "converged": p.converged,
            }
            for p in pts
        ],
        "check": None if plane.check is None else plane.check.to_dict(),
    }


# -- the study -----------------------------------------------------------------------------------
def _starts(base: SteeringStudy) -> list[SpecialPoint]:
    """Engine points of the base branch to start curves from: every LP and steering HB."""
    if base.branch is None:
        return []
    modes = {p.label: p for p in base.special_points}
    out = []
    for sp in base.branch.special_points:
        pt = modes.get(sp.label)
        if pt is None:
            continue  # beyond the speed floor
        if sp.kind == "LP" or (sp.kind == "HB" and pt.mode == HopfMode.STEERING):
            out.append(sp)
    return out


def _plane(
    params: AircraftParameters,
    base: SteeringStudy,
    prob: Problem,
    parameter: str,
    bounds: tuple[float, float],
    theta_margin: float,
    settings: Settings,
    atlas_values: np.ndarray | None,
    atlas_settings: Settings,
    sections: Sequence[float],
    section_settings: Settings,
    seed_from_atlas: int,
    V_floor: float,
    progress: ProgressFn | None,
) -> Plane:
    j = FREE_PARAMETERS.index(parameter)
    base_value = float(prob.p0[j])
    t0 = time.perf_counter()
    curves: list[PlaneCurve] = []
    counter = {"LP": 0, "HB": 0}
    origin: dict[str, tuple[float, float, float]] = {}  # curve label -> its start (θ, p2, V)

    def add(sp: SpecialPoint, start_label: str) -> None:
        V = float(_speed(sp.x))
        th, val = float(sp.p[0]), float(sp.p[j])
        for i, c in enumerate(curves):
            if c.kind == sp.kind and _on_curve(c, th, val, V):
                curves[i] = replace(c, starts=(*c.starts, start_label))
                return
        counter[sp.kind] += 1
        label = ("F" if sp.kind == "LP" else "H") + str(counter[sp.kind])
        origin[label] = (th, val, V)
        res = _continue_from(prob, sp, j, bounds, theta_margin, settings)
        if isinstance(res, str):
            curves.append(_failed_curve(label, sp.kind, (start_label,), res))
        else:
            curves.append(_plane_curve(label, (start_label,), res, j))
        log.info("%s plane: curve %s from %s: %s", parameter, label, start_label,
                 curves[-1].message)  # fmt: skip

    starts = _starts(base)
    for k, sp in enumerate(starts):
        add(_full_point(sp, prob.p0), sp.label)
        if progress is not None:
            progress(f"{parameter} curves", k + 1, len(starts))
    t_curves = time.perf_counter() - t0

    atlas = check = None
    t_atlas = 0.0
    if atlas_values is not None:
        t1 = time.perf_counter()
        atlas = stability_atlas(
            params, parameter, atlas_values, base.V0, atlas_settings, V_floor, progress
        )
        t_atlas = time.perf_counter() - t1
        plane = Plane(parameter, bounds, base_value, curves, (), atlas, None)
        check = compare_atlas(plane)
        # Curves not reachable from the base branch: seed them from unmatched atlas points.
        t2 = time.perf_counter()
        tried: set[tuple[float, str, float]] = set()
        for _ in range(seed_from_atlas):
            cand = [a for a in check.atlas_only if (a[0], a[1], a[2]) not in tried]
            if not cand:
                break
            # The middle of an unmatched run: away from the ends of the parameter range.
            value, kind, theta, _V = cand[len(cand) // 2]
            tried.add((value, kind, theta))
            sp = _atlas_seed(params, parameter, value, base.V0, kind, theta, atlas_settings,
                             V_floor)  # fmt: skip
            if sp is None:
                continue
            p_full = np.array(prob.p0, dtype=float)
            p_full[j] = value
            add(_full_point(sp, p_full), f"{sp.label}@{value:.6g}")
            plane = Plane(parameter, bounds, base_value, curves, (), atlas, None)
            check = compare_atlas(plane)
        t_curves += time.perf_counter() - t2
    secs = []
    t3 = time.perf_counter()
    for v in sections:
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                secs.append((float(v), _section(params, parameter, float(v), base.V0,
                                                section_settings, V_floor)))  # fmt: skip
        except (ValueError, TrimError, ArithmeticError, RuntimeWarning) as exc:
            log.warning("%s section at %g failed: %s", parameter, v, exc)
    t_sections = time.perf_counter() - t3
    merged = _dedupe(curves, origin)
    if len(merged) != len(curves):
        curves = merged
        if atlas is not None:
            check = compare_atlas(Plane(parameter, bounds, base_value, curves, (), atlas, None))
    points = _merge_points(curves, j, bounds[1] - bounds[0])
    return Plane(
        parameter=parameter,
        bounds=bounds,
        base_value=base_value,
        curves=tuple(curves),
        points=tuple(points),
        atlas=atlas,
        check=check,
        sections=tuple(secs),
        wall_time={"curves": t_curves, "atlas": t_atlas, "sections": t_sections},
    )


def _dedupe(
    curves: Sequence[PlaneCurve], origin: Mapping[str, tuple[float, float, float]]
) -> list[PlaneCurve]:
    """Merge curves of which one passes through the other's start: the same curve.

    The check before continuing catches a start on an already computed curve; this catches the
    other order (an earlier curve that stopped short, later covered by a longer one). The
    longer curve is kept, with the starting labels of both.
    """
    out = list(curves)
    changed = True
    while changed:
        changed = False
        for a in out:
            for b in out:
                if a is b or a.kind != b.kind or len(a) == 0 or len(b) == 0:
                    continue
                if a.label in origin and _on_curve(b, *origin[a.label]):
                    keep, drop = (b, a) if len(b) >= len(a) else (a, b)
                    both = replace(keep, starts=tuple(dict.fromkeys(keep.starts + drop.starts)))
                    out = [both if c is keep else c for c in out if c is not drop]
                    changed = True
                    break
            if changed:
                break
    return out


def _atlas_seed(params, parameter, value, V0, kind, theta, settings, V_floor):
    """The engine point at θ_l ≈ ``theta`` of the atlas branch at ``value`` (for a new curve)."""
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            st = _section(params, parameter, value, V0, settings, V_floor)
    except (ValueError, TrimError, ArithmeticError, RuntimeWarning):
        return None
    if st.branch is None:
        return None
    best = None
    for sp in st.branch.special_points:
        if sp.kind == kind and (best is None or abs(sp.p[0] - theta) < abs(best.p[0] - theta)):
            best = sp
    return best


def two_parameter_study(
    params: AircraftParameters,
    V0: float = 77.0,
    planes: Sequence[str] = ("V0", "rudder_area", "mu"),
    *,
    base: SteeringStudy | None = None,
    theta_margin: float = 0.3,
    curve_settings: Mapping[str, Settings] | None = None,
    atlas_points: int | None = 40,
    atlas_settings: Settings | None = None,
    sections: Mapping[str, Sequence[float]] | None = None,
    section_settings: Settings | None = None,
    seed_from_atlas: int = 4,
    V_floor: float = 0.5,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    progress: ProgressFn | None = None,
) -> PlaneStudy:
    """Fold and Hopf curves in (θ_l, p2) for p2 in ``planes``, with CP/BT/GH and the atlas.

    Parameters
    ----------
    params : AircraftParameters
        Parameter set (``V0`` below replaces ``params.V0``).
    V0 : float
        Straight-run speed [m/s] of the base branch the curves start from.
    planes : sequence of {"V0", "rudder_area", "mu"}
        Second parameters, over :data:`PLANE_BOUNDS`.
    base : SteeringStudy, optional
        The one-parameter study at ``V0`` (e.g. with cycles, from the CLI); computed with
        :data:`ATLAS_BRANCH_SETTINGS` and no cycles when not given.
    theta_margin : float
        Curves may run down to θ_l = -theta_margin [rad] (they pass there at high V0).
    curve_settings : mapping, optional
        Per-plane :class:`~continuation.Settings` (default :data:`CURVE_SETTINGS`).
    atlas_points : int or None
        Number of equally spaced second-parameter values of the atlas (``None``: no atlas).
    atlas_settings, section_settings : Settings, optional
        Branch settings of the atlas rows and of the sections.
    sections : mapping, optional
        Values of the one-parameter sections per plane (default :data:`SECTION_VALUES`).
    seed_from_atlas : int
        At most this many extra curves per plane started from atlas points that no curve from
        the base branch passes through (folds or Hopf points born inside the plane).
    V_floor : float
        Speed floor of every branch [m/s].
    bounds : mapping, optional
        Narrower second-parameter intervals than :data:`PLANE_BOUNDS` (each must contain the
        base value: the curves start there).
    progress : callable, optional
        ``progress(stage, done, total)``.

    Returns
    -------
    PlaneStudy
        Never raises on a numerical failure (see the module docstring).

    Raises
    ------
    ValueError
        An unknown plane, a non-positive ``V0``, ``atlas_points < 2``, ``theta_margin`` outside
        [0, π/2].
    """
    if not (isinstance(V0, int | float) and math.isfinite(V0) and V0 > 0.0):
        raise ValueError(f"V0 must be a finite speed > 0 m/s, got {V0!r}")
    for name in planes:
        if name not in PLANE_BOUNDS:
            raise ValueError(f"unknown plane {name!r}; planes are {tuple(PLANE_BOUNDS)}")
    if atlas_points is not None and (int(atlas_points) != atlas_points or atlas_points < 2):
        raise ValueError(f"atlas_points must be an integer >= 2 or None, got {atlas_points!r}")
    if not (0.0 <= theta_margin <= _THETA_MAX):
        raise ValueError(f"theta_margin must be in [0, pi/2] rad, got {theta_margin!r}")
    pb = dict(PLANE_BOUNDS)
    for name, (lo, hi) in (bounds or {}).items():
        if name not in PLANE_BOUNDS:
            raise ValueError(f"bounds: unknown plane {name!r}; planes are {tuple(PLANE_BOUNDS)}")
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"bounds of {name!r} must be finite with lo < hi, got {(lo, hi)!r}")
        pb[name] = (float(lo), float(hi))
    t0 = time.perf_counter()
    cs = dict(CURVE_SETTINGS)
    cs.update(curve_settings or {})
    atlas_settings = ATLAS_BRANCH_SETTINGS if atlas_settings is None else atlas_settings
    section_settings = ATLAS_BRANCH_SETTINGS if section_settings is None else section_settings
    secs = dict(SECTION_VALUES) if sections is None else dict(sections)
    params = params.replace(V0=float(V0)) if params.V0 != V0 else params
    if base is None:
        base = steering_study(params, V0=V0, cycles=False, settings=ATLAS_BRANCH_SETTINGS,
                              V_floor=V_floor)  # fmt: skip
    notes = []
    try:
        prob, _ = plane_problem(params, V0)
    except (TrimError, ValueError) as exc:
        return PlaneStudy(params, float(V0), base, (), f"no straight-run trim at V0: {exc}",
                          time.perf_counter() - t0)  # fmt: skip
    if not _starts(base):
        notes.append("the base branch has no LP or steering HB: no curves")
    out = []
    for name in planes:
        lo, hi = pb[name]
        j = FREE_PARAMETERS.index(name)
        if not lo <= prob.p0[j] <= hi:
            notes.append(f"{name}: base value {prob.p0[j]:g} outside [{lo:g}, {hi:g}]: skipped")
            continue
        values = None if atlas_points is None else np.linspace(lo, hi, int(atlas_points))
        out.append(
            _plane(
                params, base, prob, name, (lo, hi), theta_margin, cs[name], values,
                atlas_settings, secs.get(name, ()), section_settings, seed_from_atlas, V_floor,
                progress,
            )
        )  # fmt: skip
        bad = [c.label for c in out[-1].curves if c.status != "ok"]
        if bad:
            notes.append(f"{name}: curves {', '.join(bad)} did not end normally")
    return PlaneStudy(params, float(V0), base, tuple(out), "; ".join(notes),
                      time.perf_counter() - t0)  # fmt: skip
