"""The one-parameter steering study (issue 5, model_spec §5, §7.1, §8): steady turns in θ_l.

The UAV's reduced model is wrapped as a continuation :class:`~continuation.Problem` and the
branch of steady turns is continued in the nose-wheel steering angle ``steer_angle`` (θ_l) from
the straight-run trim at ``V0`` to the end of the branch: the steering bound, or the speed
``V = sqrt(u² + v²)`` falling below ``V_floor`` (model_spec §9.4: near V → 0 the friction
regularisation decides the solution, so the diagram is cut there). Every fold (LP) and Hopf
point (HB) is located by the engine; each Hopf point is classified by its critical eigenvector
(steering versus suspension mode, see :func:`steering_share`) and by the sign of its first
Lyapunov coefficient; the periodic orbits born at each steering Hopf point are continued with
their Floquet multipliers. The branch is cut into segments L1, L2, ... between special points,
each with its stability.

Failure is a value: each stage (trim, branch, cycles) has a :class:`StageReport` with a status
and a message, and a study whose continuation stops part-way keeps everything computed up to
there. Library code: no printing, plotting or files (``progress`` callback and ``logging``).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from continuation import (
    Branch,
    ContinuationError,
    CycleBranch,
    Event,
    Problem,
    Settings,
    SpecialPoint,
    Status,
    continue_cycles,
    continue_equilibria,
)
from reduced_model import REDUCED_STATES, AircraftParameters, GroundModel, TrimError, state_index
from validation._arrays import freeze_fields

__all__ = [
    "DEFAULT_BRANCH_SETTINGS",
    "DEFAULT_CYCLE_NTST",
    "DEFAULT_CYCLE_SETTINGS",
    "DEFAULT_PERIOD_BOUND_FACTOR",
    "NOT_SETTLED",
    "OFF_BRANCH",
    "STEERING_SHARE_THRESHOLD",
    "AttractorRun",
    "Confirmation",
    "CycleFamily",
    "HopfMode",
    "Segment",
    "StagePoint",
    "StageReport",
    "SteeringStudy",
    "attractor_map",
    "confirm_cycle",
    "confirm_equilibrium",
    "steering_problem",
    "steering_share",
    "steering_study",
]

log = logging.getLogger(__name__)

ProgressFn = Callable[[str, int, float, float], None]
"""``progress(stage, points_computed, theta, V)``: stage name, count so far, current θ_l [rad]
and current speed V [m/s] (NaN when unknown)."""

DEFAULT_BRANCH_SETTINGS = Settings(ds=1e-3, ds_max=0.05, max_steps=4000)
"""Step control of the equilibrium branch. Arclength is measured in SI units of the states and
θ_l, so it is dominated by the speed: ds_max = 0.05 means at most ~0.05 m/s of speed change per
step, which resolves the flat folds at θ_l ≈ 0.0035–0.0094 rad (see docs of the study tests)."""

DEFAULT_CYCLE_SETTINGS = Settings(ds=0.05, ds_max=2.0, max_steps=110)
"""Step control of the periodic-orbit families (first orbit amplitude 0.05 in L2 norm), used
with :data:`DEFAULT_CYCLE_NTST` intervals. Shipped set F4 at 77 m/s: the stable family from
HB1 (θ 0.578) grows into a relaxation-like orbit (sharp fronts; the corrector converges only
for steps up to ~0.2-0.3). With the engine's step control by corrector work (session 3),
110 orbits reach θ ≈ 0.41 (period ≈ 24 s, V ≈ 1.1–7.7 m/s; 97 orbits to 0.45, 125 to 0.35),
the stable window the time runs confirm; before, the step stayed at 0.04 past θ 0.538 and
110 orbits reached only θ 0.519. With 60 intervals the family stalls at θ ≈ 0.338 (spurious
folds: the mesh no longer resolves the orbit as its speed minimum approaches 0.5 m/s); 120
intervals pass there (T 26.81 s, V 0.466–8.568 m/s at θ 0.3347, as the time runs) at ~3× the
cost. With the spec set the family from its steering Hopf point is a canard-like explosion at
almost fixed θ_l ≈ 0.1748 rad whose period grows by only ~0.05 s per orbit."""

DEFAULT_CYCLE_NTST = 60
"""Mesh intervals of the cycle collocation (degree ``ncol`` = 4, adaptive mesh). With the
earlier step control 40 intervals failed at the minimum step at θ ≈ 0.5385 (T ≈ 15.4 s) on
the F4 family's relaxation orbits; with the current one (step by corrector work, adaptations
that break the orbit undone) 40 intervals pass and reach θ 0.40 in 131 orbits, but leave more
orbits with untrusted multipliers; 60 intervals reach θ 0.40 in 114 orbits (measured
2026-12-15)."""

DEFAULT_PERIOD_BOUND_FACTOR = 3.0
"""A family stops when its period exceeds this factor times the Hopf period (F4: 25.7 s,
reached at θ ≈ 0.361 after ~140 orbits, beyond the ~24 s of :data:`DEFAULT_CYCLE_SETTINGS`'
110 orbits; the bound catches a family heading for a homoclinic orbit)."""

STEERING_SHARE_THRESHOLD = 0.5
"""A Hopf point is a *steering* Hopf when :func:`steering_share` of its eigenvector is at least
this value, otherwise a *suspension* Hopf."""

_STEERING_STATES = ("u", "v", "r")
_U_BOUND_FACTOR = 0.1


def steering_problem(
    params: AircraftParameters, V0: float | None = None
) -> tuple[Problem, GroundModel, Any]:
    """The UAV as a continuation problem in ``steer_angle``, started at the straight trim.

    Parameters
    ----------
    params : AircraftParameters
        The parameter set; ``V0`` (if given) replaces ``params.V0``.
    V0 : float, optional
        Straight-run speed [m/s] whose trim fixes the constant thrust (model_spec §5.2).

    Returns
    -------
    problem : Problem
        ``f(x, p)`` with ``x`` the 12 reduced states (``REDUCED_STATES``) and ``p = (θ_l,)``.
    model : GroundModel
        The model (thrust trimmed at V0).
    trim : TrimResult
        The straight-run trim (the start point, θ_l = 0).

    Raises
    ------
    TrimError
        No straight-run trim at V0.
    """
    if V0 is not None and float(V0) != params.V0:
        params = params.replace(V0=float(V0))
    model = GroundModel(params)
    trim = model.trim_straight()
    vf = model.vector_field(free=("steer_angle",))
    p0 = np.array([0.0])
    prob = Problem(vf.f, trim.x, p0, jac=vf.jac, dfdp=vf.dfdp, names=vf.names,
                   vectorized=True, vectorized_derivatives=True)  # fmt: skip
    return prob, model, trim


def _state_weights(params: AircraftParameters, omega: float) -> np.ndarray:
    """Per-state scales that turn an eigenvector into comparable velocity-like entries [m/s].

    Velocities (u, v, w) as they are; body rates (p, q, r) times the wheelbase
    ``a_n + a_m`` (the speed they give at the gear); angles (φ, θ) times ``ω`` (their rate)
    times the wheelbase; heights and strokes (Z_g, s_*) times ``ω`` (their rate).
    """
    L = params.a_n + params.a_m
    w = np.ones(len(REDUCED_STATES))
    for name in ("p", "q", "r"):
        w[state_index(name)] = L
    for name in ("phi", "theta"):
        w[state_index(name)] = omega * L
    for name in ("Z_g", "s_n", "s_ml", "s_mr"):
        w[state_index(name)] = omega
    return w


def steering_share(q: np.ndarray, params: AircraftParameters, omega: float) -> float:
    """Share of the Hopf eigenvector's energy in the steering states (u, v, r), in [0, 1].

    The complex eigenvector ``q`` (``A q = iω q``) is first made dimensionally comparable by
    :func:`_state_weights` (every entry becomes a velocity-like amplitude in m/s: linear
    velocities as they are, rates times the wheelbase, angles and displacements times ω), then
    ``share = Σ_{u,v,r} |w_i q_i|² / Σ_i |w_i q_i|²``. The slow speed–sideslip–yaw mode of
    [Y21]'s cycle gives a share near 1; a heave/pitch/roll suspension mode (w, q, p, Z_g,
    strokes) a share near 0. The measure is invariant to the eigenvector's complex scaling.
    """
    qa = np.asarray(q, dtype=complex).reshape(-1)
    if qa.size != len(REDUCED_STATES) or not np.all(np.isfinite(qa)):
        return math.nan
    e = np.abs(_state_weights(params, omega) * qa) ** 2
    total = float(e.sum())
    if total <= 0.0:
        return math.nan
    idx = [state_index(n) for n in _STEERING_STATES]
    return float(e[idx].sum() / total)


class HopfMode:
    """Names of the Hopf classifications (plain strings, for export)."""

    STEERING = "steering"
    SUSPENSION = "suspension"
    SUPERCRITICAL = "supercritical"
    SUBCRITICAL = "subcritical"
    UNDETERMINED = "undetermined"


@dataclass(frozen=True)
class StageReport:
    """What one stage of the study did.

    ``status`` is ``"ok"`` (finished normally: a bound, the speed floor, the period bound),
    ``"partial"`` (stopped part-way by a numerical failure: results up to there are kept),
    ``"failed"`` (nothing usable) or ``"skipped"``; ``message`` says where and why;
    ``wall_time`` in seconds.
    """

    name: str
    status: str
    message: str
    wall_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "status": self.status,
            "message": self.message,
            "wall_time": self.wall_time,
        }


@dataclass(frozen=True)
class StagePoint:
    """One special point of the steering branch, with the study's classification.

    Attributes
    ----------
    kind, label : str
        Engine kind (``"LP"``, ``"HB"``, ``"BP"``) and running label (``"LP1"``, ``"HB1"``).
    index : int
        Branch index just before the point.
    theta : float
        Steering angle θ_l [rad]. ``parameters`` holds it by name (``steer_angle``) with ``V0``.
    V, beta, r : float
        Speed sqrt(u² + v²) [m/s], sideslip atan2(v, u) [rad], yaw rate [rad/s] at the point.
    x : ndarray (12,)
        State.
    converged : bool
        Whether the engine's refinement met its tolerance.
    unstable_before, unstable_after : int
        Unstable-eigenvalue counts of the segments on either side (taken away from the point;
        the engine's own ``unstable_change`` is kept in ``engine_unstable_change``).
    omega, l1 : float
        Hopf frequency [rad/s] and first Lyapunov coefficient (NaN for other kinds).
    criticality : str
        ``supercritical`` (l1 < 0), ``subcritical`` (l1 > 0) or ``undetermined`` (Hopf only).
    mode : str
        ``steering`` or ``suspension`` (Hopf only, see :func:`steering_share`).
    steering_share : float
        The measure behind ``mode`` (NaN for other kinds).
    """

    kind: str
    label: str
    index: int
    theta: float
    V: float
    beta: float
    r: float
    x: np.ndarray
    converged: bool
    parameters: Mapping[str, float]
    unstable_before: int = -1
    unstable_after: int = -1
    engine_unstable_change: tuple[int, int] = (-1, -1)
    omega: float = math.nan
    l1: float = math.nan
    criticality: str = ""
    mode: str = ""
    steering_share: float = math.nan

    def __post_init__(self) -> None:
        freeze_fields(self, ("x",))
        object.__setattr__(self, "parameters", MappingProxyType(dict(self.parameters)))

    def to_dict(self) -> dict[str, Any]:
        """The ``special_points.json`` object of this point (plain data; NaN stays NaN)."""
        d: dict[str, Any] = {
            "kind": self.kind,
            "label": self.label,
            "parameters": dict(self.parameters),
            "V": self.V,
            "beta_deg": math.degrees(self.beta),
            "r": self.r,
            "converged": self.converged,
            "unstable_before": self.unstable_before,
            "unstable_after": self.unstable_after,
            "engine_unstable_change": list(self.engine_unstable_change),
            "state": dict(zip(REDUCED_STATES, self.x.tolist(), strict=True)),
        }
        if self.kind == "HB":
            d.update(
                omega=self.omega,
                period=2.0 * math.pi / self.omega if self.omega > 0 else math.nan,
                l1=self.l1,
                criticality=self.criticality,
                mode=self.mode,
                steering_share=self.steering_share,
            )
        return d


@dataclass(frozen=True)
class Segment:
    """A piece of the branch between two special points (or an end), labelled L1, L2, ...

    ``start``/``stop`` are branch indices (``stop`` exclusive); ``n_unstable`` is the most
    common unstable count over the segment's points away from its ends, ``uniform`` whether
    all those points agree. θ and V ranges in rad and m/s, over the segment's branch points
    *and* its bounding special points (which lie between branch points), so that neighbouring
    segments' θ ranges meet exactly at the θ of the point between them.
    """

    label: str
    start: int
    stop: int
    stable: bool
    n_unstable: int
    uniform: bool
    theta_range: tuple[float, float]
    V_range: tuple[float, float]
    left: str
    right: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "label": self.label,
            "start": self.start,
            "stop": self.stop,
            "stable": self.stable,
            "n_unstable": self.n_unstable,
            "uniform": self.uniform,
            "theta_range": list(self.theta_range),
            "V_range": list(self.V_range),
            "left": self.left,
            "right": self.right,
        }


@dataclass(frozen=True)
class CycleFamily:
    """The periodic orbits born at one steering Hopf point.

    Per orbit ``k`` (arrays of the family's length): ``theta`` [rad], ``period`` [s],
    ``n_unstable`` (nontrivial Floquet multipliers outside the unit circle; -1 when the engine
    does not trust its multipliers, i.e. the trivial one is off 1 by more than 1e-3, which
    happens on the long near-canard orbits), ``stable`` (``n_unstable == 0``; false when
    unknown, see :attr:`stability_known`), and min/max/mean over the orbit (time averages) of
    ``V`` [m/s], ``beta`` [deg] and ``r`` [rad/s]. ``branch`` is the engine's
    :class:`CycleBranch` (orbit states through ``branch.orbit(k)``); ``status``/``message`` say
    why the family ended.
    """

    hopf_label: str
    branch: CycleBranch | None
    theta: np.ndarray
    period: np.ndarray
    n_unstable: np.ndarray
    stable: np.ndarray
    V_min: np.ndarray
    V_max: np.ndarray
    V_mean: np.ndarray
    beta_min: np.ndarray
    beta_max: np.ndarray
    beta_mean: np.ndarray
    r_min: np.ndarray
    r_max: np.ndarray
    r_mean: np.ndarray
    status: str
    message: str

    def __post_init__(self) -> None:
        freeze_fields(self, (
            "theta", "period", "V_min", "V_max", "V_mean", "beta_min", "beta_max",
            "beta_mean", "r_min", "r_max", "r_mean",
        ))  # fmt: skip
        freeze_fields(self, ("stable",), bool)
        freeze_fields(self, ("n_unstable",), int)

    def __len__(self) -> int:
        return self.theta.size

    @property
    def stability_known(self) -> np.ndarray:
        """Per orbit, whether the Floquet multipliers were trusted (``n_unstable >= 0``)."""
        return self.n_unstable >= 0

    def stability_label(self, k: int) -> str:
        """``"stable"``, ``"unstable"`` or ``"unknown"`` for orbit ``k``."""
        n = int(self.n_unstable[k])
        return "unknown" if n < 0 else ("stable" if n == 0 else "unstable")

    def to_rows(self) -> list[dict[str, Any]]:
        """One plain row per orbit: the statistics, ``stability`` (``"stable"``,
        ``"unstable"`` or ``"unknown"``), ``n_unstable`` (-1 when unknown) and ``stable``
        (true/false, ``None`` when unknown)."""
        keys = (
            "theta", "period", "V_min", "V_max", "V_mean", "beta_min", "beta_max",
            "beta_mean", "r_min", "r_max", "r_mean",
        )  # fmt: skip
        rows = []
        for k in range(len(self)):
            row: dict[str, Any] = {"hopf": self.hopf_label}
            row.update({key: float(getattr(self, key)[k]) for key in keys})
            # None (JSON null) when the multipliers are untrusted: not "unstable"
            row["stable"] = bool(self.stable[k]) if self.stability_known[k] else None
            row["n_unstable"] = int(self.n_unstable[k])
            row["stability"] = self.stability_label(k)
            rows.append(row)
        return rows

    def to_dict(self) -> dict[str, Any]:
        return {
            "hopf": self.hopf_label,
            "status": self.status,
            "message": self.message,
            "orbits": self.to_rows(),
        }


@dataclass(frozen=True)
class SteeringStudy:
    """Result of :func:`steering_study` (immutable; arrays read-only).

    Attributes
    ----------
    V0 : float
        Straight-run speed of the thrust trim [m/s].
    thrust : float
        Trimmed thrust [N] (NaN if the trim failed).
    theta, V, beta, r : ndarray (k,)
        The branch cut at the speed floor: θ_l [rad], V [m/s], β [rad], r [rad/s].
    x : ndarray (k, 12)
        States along the branch (``REDUCED_STATES``).
    stable, n_unstable : ndarray (k,)
        Stability of each branch point (engine counts).
    special_points : tuple of StagePoint
        LP/HB/BP points on the cut branch, in branch order.
    segments : tuple of Segment
        L1, L2, ... between them.
    cycles : tuple of CycleFamily
        One family per steering Hopf point (when ``cycles`` was requested).
    stages : tuple of StageReport
        ``trim``, ``branch``, ``cycles`` (in that order).
    branch : Branch or None
        The engine's branch (uncut), for restarts (two-parameter curves).
    V_floor : float
        Speed floor of the cut [m/s].
    """

    params: AircraftParameters = field(repr=False)
    V0: float
    thrust: float
    theta: np.ndarray
    V: np.ndarray
    beta: np.ndarray
    r: np.ndarray
    x: np.ndarray
    stable: np.ndarray
    n_unstable: np.ndarray
    special_points: tuple[StagePoint, ...]
    segments: tuple[Segment, ...]
    cycles: tuple[CycleFamily, ...]
    stages: tuple[StageReport, ...]
    branch: Branch | None = field(repr=False, default=None)
    V_floor: float = 0.5

    def __post_init__(self) -> None:
        freeze_fields(self, ("theta", "V", "beta", "r", "x"))
        freeze_fields(self, ("stable",), bool)
        freeze_fields(self, ("n_unstable",), int)
        for name in ("special_points", "segments", "cycles", "stages"):
            object.__setattr__(self, name, tuple(getattr(self, name)))

    # -- queries ----------------------------------------------------------------------------
    def __len__(self) -> int:
        return self.theta.size

    @property
    def success(self) -> bool:
        """True when no stage failed or stopped part-way."""
        return all(s.status in ("ok", "skipped") for s in self.stages)

    def stage(self, name: str) -> StageReport:
        """The report of stage ``name`` (``trim``, ``branch``, ``cycles``)."""
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(f"no stage {name!r}; stages are {[s.name for s in self.stages]}")

    def points(self, kind: str) -> tuple[StagePoint, ...]:
        """Special points of one kind (``"LP"``, ``"HB"``, ``"BP"``)."""
        return tuple(sp for sp in self.special_points if sp.kind == kind)

    def point(self, label: str) -> StagePoint:
        """The special point labelled ``label`` (e.g. ``"LP2"``)."""
        for sp in self.special_points:
            if sp.label == label:
                return sp
        raise KeyError(f"no special point {label!r}; have {[s.label for s in self.special_points]}")

    def segment(self, label: str) -> Segment:
        """The segment labelled ``label`` (e.g. ``"L1"``)."""
        for s in self.segments:
            if s.label == label:
                return s
        raise KeyError(f"no segment {label!r}; have {[s.label for s in self.segments]}")

    def theta_at_speed(self, V: float, near: float) -> float:
        """θ_l where the branch passes speed ``V``, on the crossing nearest to θ ``near``.

        Linear interpolation between branch points; NaN if the branch never reaches ``V``.
        """
        return _nearest_crossing(self.V, V, self.theta, near)

    def speed_at_theta(self, theta: float, near_V: float) -> float:
        """Speed where the branch passes θ_l = ``theta``, on the crossing nearest ``near_V``."""
        return _nearest_crossing(self.theta, theta, self.V, near_V)

    # -- export -----------------------------------------------------------------------------
    def to_rows(self) -> list[dict[str, Any]]:
        """One plain row per branch point: steering angle, V, β, then every state, stability.

        Keys: ``steer_angle`` [rad], ``V`` [m/s], ``beta_deg`` [deg], the 12 states by name
        (``REDUCED_STATES``; ``r`` is the yaw rate [rad/s], ``theta`` the *pitch* angle [rad]),
        ``stable`` and ``n_unstable``.
        """
        rows = []
        for i in range(len(self)):
            row: dict[str, Any] = {
                "steer_angle": float(self.theta[i]),
                "V": float(self.V[i]),
                "beta_deg": math.degrees(float(self.beta[i])),
            }
            row.update(zip(REDUCED_STATES, self.x[i].tolist(), strict=True))
            row["stable"] = bool(self.stable[i])
            row["n_unstable"] = int(self.n_unstable[i])
            rows.append(row)
        return rows

    def special_points_json(self) -> dict[str, Any]:
        """The content of ``special_points.json``: points, segments, cycles and stage reports."""
        return {
            "V0": self.V0,
            "thrust": self.thrust,
            "V_floor": self.V_floor,
            "points": [sp.to_dict() for sp in self.special_points],
            "segments": [s.to_dict() for s in self.segments],
            "cycles": [c.to_dict() for c in self.cycles],
            "stages": [s.to_dict() for s in self.stages],
        }


# ---------------------------------------------------------------------------------------------
class _Tracker:
    """Remembers the last state the engine evaluated (for progress lines with the speed)."""

    def __init__(self, f: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> None:
        self._f = f
        self.x: np.ndarray | None = None

    def __call__(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        self.x = x
        return self._f(x, p)

    @property
    def V(self) -> float:
        return math.nan if self.x is None else float(math.hypot(self.x[0], self.x[1]))


def _cut_index(V: np.ndarray, V_floor: float) -> int:
    """Number of leading branch points kept: up to (excluding) the first with V < V_floor."""
    below = np.flatnonzero(V < V_floor)
    return int(below[0]) if below.size else V.size


def _interior_mode(counts: np.ndarray, start: int, stop: int) -> tuple[int, bool]:
    """Most common count over [start, stop) away from the ends (2 points trimmed each side
    when the segment is long enough: the engine's counts right next to a special point can be
    off by one when the crossing eigenvalue is still below its stability tolerance)."""
    seg = counts[start:stop]
    if seg.size >= 7:
        seg = seg[2:-2]
    elif seg.size >= 3:
        seg = seg[1:-1]
    if seg.size == 0:
        return -1, False
    values, freq = np.unique(seg, return_counts=True)
    mode = int(values[np.argmax(freq)])
    return mode, bool(values.size == 1)


def _segments(
    theta: np.ndarray, V: np.ndarray, counts: np.ndarray, specials: list[SpecialPoint]
) -> list[Segment]:
    k = theta.size
    cuts = [(sp.index + 1, sp.label) for sp in specials]
    # the special points lie between branch points (index, index + 1): their own θ and V
    # close the ranges of the segments on both sides, so that the θ ranges of neighbouring
    # segments meet exactly at the point (the figure's regions start and end there)
    ends = {sp.label: (float(sp.p[0]), float(math.hypot(sp.x[0], sp.x[1]))) for sp in specials}
    bounds = [(0, "start"), *cuts, (k, "end")]
    out = []
    for j in range(len(bounds) - 1):
        a, left = bounds[j]
        b, right = bounds[j + 1]
        if b <= a:
            continue
        n_u, uniform = _interior_mode(counts, a, b)
        extra = [ends[lab] for lab in (left, right) if lab in ends]
        th = np.concatenate([theta[a:b], [e[0] for e in extra]])
        vv = np.concatenate([V[a:b], [e[1] for e in extra]])
        out.append(
            Segment(
                label=f"L{len(out) + 1}",
                start=a,
                stop=b,
                stable=n_u == 0,
                n_unstable=n_u,
                uniform=uniform,
                theta_range=(float(th.min()), float(th.max())),
                V_range=(float(vv.min()), float(vv.max())),
                left=left,
                right=right,
            )
        )
    return out


def _stage_point(
    sp: SpecialPoint, params: AircraftParameters, V0: float, segs: list[Segment]
) -> StagePoint:
    x = np.array(sp.x)
    theta = float(sp.p[0])
    before = next((s.n_unstable for s in segs if s.right == sp.label), -1)
    after = next((s.n_unstable for s in segs if s.left == sp.label), -1)
    kw: dict[str, Any] = {}
    if sp.kind == "HB":
        omega = float(sp.data.get("omega", math.nan))
        l1 = float(sp.data.get("l1", math.nan))
        share = steering_share(np.asarray(sp.data.get("q", np.full(12, np.nan))), params, omega)
        if not math.isfinite(l1) or l1 == 0.0:
            crit = HopfMode.UNDETERMINED
        else:
            crit = HopfMode.SUPERCRITICAL if l1 < 0.0 else HopfMode.SUBCRITICAL
        mode = (
            HopfMode.STEERING
            if math.isfinite(share) and share >= STEERING_SHARE_THRESHOLD
            else HopfMode.SUSPENSION
        )
        kw = dict(omega=omega, l1=l1, criticality=crit, mode=mode, steering_share=share)
    return StagePoint(
        kind=sp.kind,
        label=sp.label,
        index=int(sp.index),
        theta=theta,
        V=float(math.hypot(x[0], x[1])),
        beta=float(math.atan2(x[1], x[0])),
        r=float(x[state_index("r")]),
        x=x,
        converged=bool(sp.converged),
        parameters={"steer_angle": theta, "V0": float(V0)},
        unstable_before=before,
        unstable_after=after,
        engine_unstable_change=tuple(int(c) for c in sp.unstable_change),
        **kw,
    )


def _orbit_stats(cb: CycleBranch, k: int, n_points: int = 401) -> tuple[float, ...]:
    _, X = cb.orbit(k, n_points)
    X = X[:-1]  # uniform in time: drop the repeated end point, then plain means are time means
    V = np.hypot(X[:, 0], X[:, 1])
    beta = np.degrees(np.arctan2(X[:, 1], X[:, 0]))
    r = X[:, state_index("r")]
    return (V.min(), V.max(), V.mean(), beta.min(), beta.max(), beta.mean(),
            r.min(), r.max(), r.mean())  # fmt: skip


def _family(label: str, cb: CycleBranch | None, status: str, message: str) -> CycleFamily:
    stats = [_orbit_stats(cb, k) for k in range(len(cb))] if cb is not None else []
    cols = np.array(stats, dtype=float).reshape(-1, 9)
    return CycleFamily(
        hopf_label=label,
        branch=cb,
        theta=cb.param_values if cb is not None else np.empty(0),
        period=cb.period if cb is not None else np.empty(0),
        n_unstable=cb.n_unstable_multipliers if cb is not None else np.empty(0, dtype=int),
        stable=(cb.n_unstable_multipliers == 0) if cb is not None else np.empty(0, dtype=bool),
        V_min=cols[:, 0],
        V_max=cols[:, 1],
        V_mean=cols[:, 2],
        beta_min=cols[:, 3],
        beta_max=cols[:, 4],
        beta_mean=cols[:, 5],
        r_min=cols[:, 6],
        r_max=cols[:, 7],
        r_mean=cols[:, 8],
        status=status,
        message=message,
    )


def _engine_stage(status: Status, message: str, what: str) -> tuple[str, str]:
    if status.success:
        return "ok", message
    return "partial", f"{what} stopped part-way: {status.name}: {message}"


def steering_study(
    params: AircraftParameters,
    V0: float = 77.0,
    theta_bounds: tuple[float, float] = (0.0, math.pi / 2),
    V_floor: float = 0.5,
    cycles: bool = True,
    settings: Settings | None = None,
    progress: ProgressFn | None = None,
    *,
    cycle_settings: Settings | None = None,
    period_bound_factor: float = DEFAULT_PERIOD_BOUND_FACTOR,
    ntst: int = DEFAULT_CYCLE_NTST,
    ncol: int = 4,
) -> SteeringStudy:
    """One-parameter study of steady turns in θ_l at ``V0`` (issue 5 item 1, [Y21] Fig. 4).

    Parameters
    ----------
    params : AircraftParameters
        Parameter set (``V0`` below replaces ``params.V0``).
    V0 : float
        Straight-run speed [m/s] that fixes the constant thrust by trim (model_spec §5.2).
    theta_bounds : (float, float)
        Steering interval [rad]; the branch starts at θ_l = 0 and must stay inside it.
    V_floor : float
        The diagram is cut where the speed first drops below this value [m/s] (the run itself is
        stopped by a state bound u >= V_floor/10, loose enough for sideslips up to 84°; below
        the floor the friction regularisation decides the solution, model_spec §9.4).
    cycles : bool
        Continue the periodic orbits from every steering Hopf point.
    settings : Settings, optional
        Equilibrium continuation settings (default :data:`DEFAULT_BRANCH_SETTINGS`).
    progress : callable, optional
        ``progress(stage, points, theta, V)`` after every step of every stage.
    cycle_settings : Settings, optional
        Settings of the cycle continuation (default :data:`DEFAULT_CYCLE_SETTINGS`).
    period_bound_factor : float
        Cycle families stop when the period exceeds this factor times the Hopf period.
    ntst, ncol : int
        Collocation mesh of the cycles.

    Returns
    -------
    SteeringStudy
        Never raises on a numerical failure: a failed trim gives an empty study with the trim
        stage ``failed``; a continuation that stops part-way keeps its points and says where.

    Raises
    ------
    ValueError
        Bad input (non-positive ``V0``, bad bounds or floor), naming the value.
    """
    if not (isinstance(V0, int | float) and math.isfinite(V0) and V0 > 0.0):
        raise ValueError(f"V0 must be a finite speed > 0 m/s, got {V0!r}")
    lo, hi = (float(b) for b in theta_bounds)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= 0.0 < hi <= math.pi / 2):
        raise ValueError(
            f"theta_bounds must satisfy lo <= 0 < hi <= pi/2 (the branch starts at 0), "
            f"got {theta_bounds!r}"
        )
    if not (math.isfinite(V_floor) and 0.0 <= V_floor < V0):
        raise ValueError(f"V_floor must be in [0, V0 = {V0:g}) m/s, got {V_floor!r}")
    settings = DEFAULT_BRANCH_SETTINGS if settings is None else settings
    cycle_settings = DEFAULT_CYCLE_SETTINGS if cycle_settings is None else cycle_settings
    params = params.replace(V0=float(V0)) if params.V0 != V0 else params
    stages: list[StageReport] = []

    def empty(thrust: float) -> SteeringStudy:
        z = np.empty(0)
        return SteeringStudy(
            params=params, V0=float(V0), thrust=thrust, theta=z, V=z, beta=z, r=z,
            x=np.empty((0, len(REDUCED_STATES))), stable=np.empty(0, dtype=bool),
            n_unstable=np.empty(0, dtype=int), special_points=(), segments=(), cycles=(),
            stages=tuple(stages), V_floor=float(V_floor),
        )  # fmt: skip

    # -- stage 1: trim ------------------------------------------------------------------------
    t0 = time.perf_counter()
    try:
        prob, _model, trim = steering_problem(params)
    except (TrimError, ContinuationError, ValueError, ArithmeticError) as exc:
        stages.append(StageReport("trim", "failed", f"straight-run trim at V0 = {V0:g} m/s: {exc}",
                                  time.perf_counter() - t0))  # fmt: skip
        stages.append(StageReport("branch", "skipped", "no trim to start from"))
        stages.append(StageReport("cycles", "skipped", "no branch"))
        return empty(math.nan)
    stages.append(
        StageReport(
            "trim",
            "ok",
            f"thrust {trim.thrust:.6g} N, residual {trim.residual_norm:.2g}, "
            f"{trim.iterations} Newton iterations",
            time.perf_counter() - t0,
        )
    )

    # -- stage 2: the branch -----------------------------------------------------------------
    t0 = time.perf_counter()
    tracker = _Tracker(prob.f)
    tracked = Problem(tracker, prob.x0, prob.p0, jac=prob.jac, dfdp=prob.dfdp, names=prob.names)

    def branch_progress(step: int, value: float) -> None:
        if progress is not None:
            progress("branch", int(step), float(value), tracker.V)

    n_state = len(REDUCED_STATES)
    state_bounds = [(-math.inf, math.inf)] * n_state
    # a bound on u (not on V, which is no state): 0.1 V_floor keeps the run going down to the
    # floor for CG sideslips up to acos(0.1) = 84 deg; the diagram is then cut at V_floor
    state_bounds[state_index("u")] = (_U_BOUND_FACTOR * V_floor, math.inf)
    events = (Event(lambda x, p: math.hypot(x[0], x[1]) - V_floor, "Vfloor"),) if V_floor else ()
    try:
        br = continue_equilibria(
            tracked, 0, (lo, hi), settings, direction="forward",
            state_bounds=state_bounds if V_floor > 0 else None, events=events,
            progress=branch_progress,
        )  # fmt: skip
    except (ContinuationError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        stages.append(StageReport("branch", "failed", f"equilibrium continuation from the trim: "
                                  f"{exc}", time.perf_counter() - t0))  # fmt: skip
        stages.append(StageReport("cycles", "skipped", "no branch"))
        return empty(trim.thrust)
    X = np.array(br.x)
    Vb = np.hypot(X[:, 0], X[:, 1])
    cut = _cut_index(Vb, V_floor) if V_floor > 0 else len(br)
    theta = np.array(br.param_values)[:cut]
    counts = np.array(br.n_unstable)[:cut]
    specials = [
        sp for sp in br.special_points if sp.kind in ("LP", "HB", "BP") and sp.index + 1 < cut
    ]
    segs = _segments(theta, Vb[:cut], counts, specials)
    points = [_stage_point(sp, params, V0, segs) for sp in specials]
    status, message = _engine_stage(br.status, br.message, "the branch")
    if status == "partial":
        where = f"at theta = {theta[-1]:.6g} rad, V = {Vb[cut - 1]:.4g} m/s" if cut else ""
        message = f"{message} (last point {where}, {cut} points kept)"
    elif cut < len(br):
        th_cut = float(br.param_values[cut])
        message = (f"speed fell below V_floor = {V_floor:g} m/s at theta = {th_cut:.6g} rad "
                   f"(diagram cut there; engine: {br.message})")  # fmt: skip
    stages.append(StageReport("branch", status, message, time.perf_counter() - t0))
    log.info("steering branch: %d points, %s", cut, message)

    # -- stage 3: cycles ----------------------------------------------------------------------
    families: list[CycleFamily] = []
    t0 = time.perf_counter()
    if not cycles:
        stages.append(StageReport("cycles", "skipped", "cycles not requested"))
    else:
        steering_hb = [
            (sp, pt) for sp, pt in zip(specials, points, strict=True)
            if pt.kind == "HB" and pt.mode == HopfMode.STEERING
        ]  # fmt: skip
        notes = []
        worst = "ok"
        for sp, pt in steering_hb:
            T_h = 2.0 * math.pi / pt.omega

            def cyc_progress(k: int, value: float, _lab: str = pt.label) -> None:
                if progress is not None:
                    progress(f"cycles {_lab}", int(k), float(value), math.nan)

            try:
                cb = continue_cycles(
                    prob, sp, 0, (lo, hi), ntst=ntst, ncol=ncol, settings=cycle_settings,
                    period_bound=period_bound_factor * T_h, progress=cyc_progress,
                )  # fmt: skip
            except (ContinuationError, ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
                families.append(_family(pt.label, None, "failed", str(exc)))
                notes.append(f"{pt.label}: failed to start: {exc}")
                worst = "partial"
                continue
            st, msg = _engine_stage(cb.status, cb.message, f"cycles from {pt.label}")
            if st != "ok":
                worst = "partial"
            families.append(_family(pt.label, cb, st, msg))
            notes.append(f"{pt.label}: {len(cb)} orbits, {cb.status.name}: {cb.message}")
        if not steering_hb:
            stages.append(StageReport("cycles", "ok", "no steering Hopf point on the branch",
                                      time.perf_counter() - t0))  # fmt: skip
        else:
            stages.append(StageReport("cycles", worst, "; ".join(notes), time.perf_counter() - t0))

    return SteeringStudy(
        params=params,
        V0=float(V0),
        thrust=float(trim.thrust),
        theta=theta,
        V=Vb[:cut],
        beta=np.arctan2(X[:cut, 1], X[:cut, 0]),
        r=X[:cut, state_index("r")],
        x=X[:cut],
        stable=counts == 0,
        n_unstable=counts,
        special_points=tuple(points),
        segments=tuple(segs),
        cycles=tuple(families),
        stages=tuple(stages),
        branch=br,
        V_floor=float(V_floor),
    )


# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Confirmation:
    """A reduced-model time run that checks a stability claim of the study.

    ``confirmed`` is true when the run completed and stayed near the object and (for an
    equilibrium) came back toward it, or (for a cycle) reproduced its speed range. Values in SI
    (``deviation_*`` in m/s of speed; ``V_range_*`` in m/s).
    """

    what: str
    theta: float
    confirmed: bool
    message: str
    run_status: str
    t_end: float
    deviation_initial: float = math.nan
    deviation_max: float = math.nan
    deviation_final: float = math.nan
    V_range_run: tuple[float, float] = (math.nan, math.nan)
    V_range_orbit: tuple[float, float] = (math.nan, math.nan)
    wall_time: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def confirm_equilibrium(
    study: SteeringStudy,
    index: int,
    perturbation: float = 0.01,
    t_end: float = 200.0,
    stay_factor: float = 5.0,
    converge_factor: float = 0.5,
) -> Confirmation:
    """Start a time run near branch point ``index`` (held at its θ_l) and check that it stays.

    The equilibrium state is perturbed by ``perturbation`` × V in ``u`` and by
    ``perturbation`` × V × 0.1 in ``v``; the full 15-state model is integrated at the constant
    steering angle of the point. Confirmed when the run completes, the speed never departs by
    more than ``stay_factor`` × the initial deviation and ends within ``converge_factor`` × it.
    A stable equilibrium passes; an unstable one departs (a saddle along its unstable
    direction, an oscillatory instability by growing oscillations).
    """
    from reduced_model.simulate import simulate  # time runs only where asked for

    if not 0 <= index < len(study):
        raise IndexError(f"branch index {index} outside the study's {len(study)} points")
    t0 = time.perf_counter()
    theta = float(study.theta[index])
    V_eq = float(study.V[index])
    x = np.array(study.x[index])
    x[0] += perturbation * V_eq
    x[1] += 0.1 * perturbation * V_eq
    model = GroundModel(study.params)
    ts = simulate(model, x, t_end, steer=theta, sample_period=0.1)
    dev = np.abs(ts.channel("V") - V_eq)
    d0 = float(abs(math.hypot(x[0], x[1]) - V_eq))
    dmax = float(dev.max())
    dfin = float(dev[-1])
    ok = ts.success and dmax <= stay_factor * d0 and dfin <= converge_factor * d0
    msg = (
        f"equilibrium at theta = {theta:.6g} rad, V = {V_eq:.6g} m/s: run {ts.status.label} at "
        f"t = {ts.t[-1]:.4g} s; |V - V_eq| from {d0:.3g} (max {dmax:.3g}) to {dfin:.3g} m/s"
    )
    return Confirmation(
        what="equilibrium",
        theta=theta,
        confirmed=bool(ok),
        message=msg,
        run_status=ts.status.label,
        t_end=float(ts.t[-1]),
        deviation_initial=d0,
        deviation_max=dmax,
        deviation_final=dfin,
        V_range_run=(float(ts.channel("V").min()), float(ts.channel("V").max())),
        wall_time=time.perf_counter() - t0,
    )


def confirm_cycle(
    study: SteeringStudy,
    family: CycleFamily,
    k: int,
    n_periods: float = 5.0,
    rtol: float = 0.02,
) -> Confirmation:
    """Start a time run on orbit ``k`` of a cycle family and check that it keeps the orbit.

    The run starts at the orbit's first collocation point at the orbit's θ_l and lasts
    ``n_periods`` periods; the speed range over its last period must match the orbit's
    ``[V_min, V_max]`` within ``rtol`` × (V_max − V_min) + 1e-3 m/s at both ends. A stable
    cycle passes; an unstable one drifts away (to another attractor).
    """
    from reduced_model.simulate import simulate

    if family.branch is None or not 0 <= k < len(family):
        raise IndexError(f"orbit {k} not in the family of {len(family)} orbits")
    t0 = time.perf_counter()
    cb = family.branch
    theta = float(family.theta[k])
    T = float(family.period[k])
    _, X = cb.orbit(k, 2)
    model = GroundModel(study.params)
    t_end = n_periods * T
    ts = simulate(model, X[0], t_end, steer=theta, sample_period=min(0.05, T / 200.0))
    last = ts.t >= ts.t[-1] - T
    V = ts.channel("V")[last]
    lo_o, hi_o = float(family.V_min[k]), float(family.V_max[k])
    tol = rtol * (hi_o - lo_o) + 1e-3
    lo_r, hi_r = float(V.min()), float(V.max())
    ok = ts.success and abs(lo_r - lo_o) <= tol and abs(hi_r - hi_o) <= tol
    msg = (
        f"cycle {family.hopf_label}[{k}] at theta = {theta:.6g} rad, period {T:.4g} s: run "
        f"{ts.status.label}; last-period V in [{lo_r:.4f}, {hi_r:.4f}] vs orbit "
        f"[{lo_o:.4f}, {hi_o:.4f}] m/s (tolerance {tol:.3g})"
    )
    return Confirmation(
        what="cycle",
        theta=theta,
        confirmed=bool(ok),
        message=msg,
        run_status=ts.status.label,
        t_end=float(ts.t[-1]),
        V_range_run=(lo_r, hi_r),
        V_range_orbit=(lo_o, hi_o),
        wall_time=time.perf_counter() - t0,
    )


NOT_SETTLED = "not settled"
"""Attractor class of a run that was still moving at its last time (neither steady nor
periodic over the settle window): it is *not* attributed to any segment."""

OFF_BRANCH = "steady off branch"
"""Attractor class of a run that settled to a steady turn not on any stable segment (within
2 % + 0.2 m/s in speed): a steady state the computed branch does not contain."""


@dataclass(frozen=True)
class AttractorRun:
    """Where one steering manoeuvre ends (for the regions of Fig. 4).

    A straight run at ``V_init`` (thrust trimmed at the study's V0) steered to ``theta`` [rad]
    at ``t_step``; ``attractor`` is the label of the stable segment whose steady turn it ends
    on (``"L1"``...; only for a run classified steady), ``"periodic"`` (a limit cycle),
    :data:`NOT_SETTLED` (still moving at ``t_final``), :data:`OFF_BRANCH` (steady, but on no
    stable segment), or the failed run's status (``"liftoff"``, ``"rollover"``, ``"stopped"``,
    ...). ``V_final`` [m/s] is the last speed, ``t_final`` [s] the time the run ended (early
    once settled), ``outcome`` the classifier's kind (``steady``, ``periodic``, ``transient``,
    ``failed``) and ``message`` its verdict.
    """

    theta: float
    V_init: float
    attractor: str
    V_final: float
    message: str
    t_final: float = math.nan
    outcome: str = ""

    @property
    def settled(self) -> bool:
        """True when the run ended steady or periodic (not failed, not still moving)."""
        return self.outcome in ("steady", "periodic")

    def to_dict(self) -> dict[str, Any]:
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["settled"] = self.settled
        return d


def _speeds_at(study: SteeringStudy, seg: Segment, theta: float) -> float:
    th = study.theta[seg.start : seg.stop]
    V = study.V[seg.start : seg.stop]
    order = np.argsort(th)
    return float(np.interp(theta, th[order], V[order]))


def _attractor_task(
    args: tuple[AircraftParameters, float, float, float, float, float, float],
) -> tuple[bool, str, str, str, float, float]:
    """One manoeuvre of :func:`attractor_map` (module level: runs in a worker process).

    Returns ``(success, run status, outcome kind, outcome message, V_final, t_final)``.
    """
    from reduced_model import TestPoint, classify
    from reduced_model.simulate import simulate_test_point

    params, V0, V_init, theta, t_step, t_end, window = args
    tp = TestPoint(V0=V0, V_init=V_init, steer_angle=theta, t_step=t_step)
    ts = simulate_test_point(params, tp, t_end=t_end, sample_period=0.1,
                             stop_when_settled=True, settle_window=window)  # fmt: skip
    oc = classify(ts, window=min(window, max(ts.duration - t_step, 1e-3)))
    return (bool(ts.success), ts.status.label, str(oc.kind), oc.message,
            float(ts.final("V")), float(ts.t[-1]))  # fmt: skip


def _attractor_label(study: SteeringStudy, theta: float, result: tuple) -> str:
    """The attractor class of one finished run (see :class:`AttractorRun`)."""
    success, status, kind, _msg, V_fin, _t = result
    if not success:
        return status
    if kind == "periodic":
        return "periodic"
    if kind != "steady":
        return NOT_SETTLED
    label, best = OFF_BRANCH, math.inf
    for seg in study.segments:
        a, b = seg.theta_range
        if not seg.stable or not a <= theta <= b:
            continue
        d = abs(_speeds_at(study, seg, theta) - V_fin)
        if d < best and d <= 0.02 * V_fin + 0.2:
            best, label = d, seg.label
    return label


def attractor_map(
    study: SteeringStudy,
    thetas: np.ndarray | list[float],
    V_inits: np.ndarray | list[float] | None = None,
    t_end: float = 3000.0,
    t_step: float = 1.0,
    window: float = 60.0,
    progress: ProgressFn | None = None,
    workers: int = 2,
) -> tuple[AttractorRun, ...]:
    """Final motion of steering manoeuvres over a grid of (θ_l, V_init) ([Y21] Fig. 4 regions).

    Each run is a reduced-model :class:`~reduced_model.TestPoint` (straight run at ``V_init``,
    step to θ_l at ``t_step``, thrust of the study's V0), stopped as soon as it has been
    settled (steady or periodic) for ``window`` seconds, at the latest at ``t_end`` [s]: the
    default 3000 s covers the long decelerating transients from 77 m/s into the slow turns and
    cycles (1500–3000 s near the cycle window of the shipped set). A run classified *steady* is
    attributed to the stable segment whose speed at that θ_l is nearest to the final speed, if
    within 2 % + 0.2 m/s; a run still moving at ``t_end`` is :data:`NOT_SETTLED`, never a
    segment. ``V_inits`` defaults to ``[V0]`` (the paper's "starting from high speed").

    ``workers`` > 1 runs the manoeuvres in that many processes (spawn start method: a script
    calling this must guard its entry with ``if __name__ == "__main__":``); the result order is
    the grid order (V_init outer, θ inner) either way.
    """
    if not (math.isfinite(t_end) and t_end > t_step):
        raise ValueError(f"t_end must be finite and > t_step = {t_step:g} s, got {t_end!r}")
    if int(workers) < 1:
        raise ValueError(f"workers must be >= 1, got {workers!r}")
    V_inits = [study.V0] if V_inits is None else list(V_inits)
    grid = [(float(V), float(th)) for V in V_inits for th in thetas]
    tasks = [(study.params, study.V0, V, th, t_step, t_end, window) for V, th in grid]
    results: list[tuple] = []

    def done(res: tuple, k: int) -> None:
        results.append(res)
        if progress is not None:
            progress("attractors", len(results), grid[k][1], res[4])

    n_proc = min(int(workers), len(tasks))
    if n_proc > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        # spawn, not fork (as validation.harness): a forked child can inherit a lock held by
        # another thread of the parent; numba's disk cache keeps a fresh worker cheap
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=n_proc, mp_context=ctx) as pool:
            for k, res in enumerate(pool.map(_attractor_task, tasks)):
                done(res, k)
    else:
        for k, task in enumerate(tasks):
            done(_attractor_task(task), k)
    out = []
    for (V_init, theta), res in zip(grid, results, strict=True):
        label = _attractor_label(study, theta, res)
        out.append(AttractorRun(theta, V_init, label, res[4], res[3], t_final=res[5],
                                outcome=res[2]))  # fmt: skip
    return tuple(out)


def _nearest_crossing(along: np.ndarray, level: float, other: np.ndarray, near: float) -> float:
    """Value of ``other`` where ``along`` crosses ``level`` (linear interpolation between
    points), on the crossing whose value is nearest ``near``; NaN if there is none."""
    best, best_d = math.nan, math.inf
    d = along - level
    for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
        if d[i] == d[i + 1]:
            continue
        a = d[i] / (d[i] - d[i + 1])
        value = float(other[i] + a * (other[i + 1] - other[i]))
        if abs(value - near) < best_d:
            best, best_d = value, abs(value - near)
    return best
