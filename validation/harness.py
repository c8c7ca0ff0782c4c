"""The A–H cross-validation harness (issue 6): predicted attractors against long time runs.

Three witnesses per test point (an initial condition: straight run at ``V_init`` with the
thrust trimmed at ``V0``, then a steering step to θ_l at ``t_step``):

1. the **continuation prediction** from the one-parameter steering study
   (:func:`validation.study.steering_study`): the stable steady turn of a branch segment (its
   equilibrium V, r, β, refined by Newton at the point's θ_l, with the reduced Jacobian's
   eigenvalues), or the stable limit cycle of a Hopf family (min/max of V, β, r and period);
2. a **reduced-model time run** (:func:`reduced_model.simulate_test_point`);
3. a **multibody run** (:func:`multibody.simulate`, several hundred seconds).

Both runs are classified by the same :func:`reduced_model.classify` call (the options of
:func:`classify_options`), and :func:`compare` turns the three into structured
:class:`Check` records with tolerances (steady speed 0.5 %, yaw rate 1 %, sideslip 0.2°; cycle
min/max of V and β 3 %, period 2 %; the kind and branch of the attractor). The dominant-mode
checks (:mod:`validation.modes`) kick steady turns of the diagram in both models, fit the
modes of the responses (multi-channel matrix pencil) and compare them with the rightmost
eigenvalues of the reduced Jacobian (5 %), and check that the fitted growth rate changes sign
at the steering Hopf points; they are the result's ``mode_summary``.

How the attractor of an initial condition is predicted (:func:`predict`): at the point's θ_l
all equilibria of the branch are collected and sorted by speed; equilibria with exactly one
unstable eigenvalue, real (saddles), separate the basins in the (θ_l, V) projection of
[Y21] Fig. 4 ("trajectories never cross the equilibrium curves"). The attractor predicted for
``V_init`` is the single stable equilibrium, or stable cycle around an unstable focus, between
the saddles that bracket ``V_init``. This is a projection heuristic; the reduced run is the
judge, and :func:`choose_test_points` keeps only points where it agrees.

Conventions: SI units, angles in radians (degrees in reports only). Library code: no printing,
no files (``progress`` callbacks and :mod:`logging`); ``validation/report.py`` writes.
"""

from __future__ import annotations

import csv
import logging
import math
import time
import tomllib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from reduced_model import (
    AircraftParameters,
    GroundModel,
    Outcome,
    OutcomeKind,
    RunStatus,
    TestPoint,
    TimeSeries,
    classify,
    simulate_test_point,
)
from validation._arrays import frozen_array
from validation.modes import (
    SLOW_MODE_LIMIT,
    ModeFit,
    dominant_slow_mode,
    fit_modes,
    hopf_sign_check,
    mode_checks,
    run_mode_checks,
    slow_mode,
)

__all__ = [
    "CLASSIFY_OPTIONS",
    "SLOW_MODE_LIMIT",
    "TOLERANCES",
    "Check",
    "Equilibrium",
    "ModeFit",
    "PointResult",
    "PointsFileError",
    "Prediction",
    "ValidationPoint",
    "ValidationResult",
    "choose_test_points",
    "classify_options",
    "compare",
    "dominant_slow_mode",
    "equilibria_at",
    "fit_modes",
    "hopf_sign_check",
    "mode_checks",
    "predict",
    "read_points_file",
    "run_mode_checks",
    "run_point",
    "slow_mode",
    "validate",
]

log = logging.getLogger(__name__)

# ---------------------------------------------------------------------------------------------
# Tolerances and classification
# ---------------------------------------------------------------------------------------------
TOLERANCES: Mapping[str, tuple[float, float]] = MappingProxyType(
    {
        # name: (rtol, atol) with tolerance = rtol * |predicted| + atol, in the quantity's unit
        "V": (5e-3, 0.0),  # steady speed 0.5 %
        "r": (1e-2, 0.0),  # steady yaw rate 1 %
        "beta": (0.0, math.radians(0.2)),  # steady sideslip 0.2 deg
        "cycle": (3e-2, 0.0),  # cycle min and max of V and beta 3 % (see compare)
        "period": (2e-2, 0.0),  # cycle period 2 %
        "mode": (5e-2, 0.0),  # dominant eigenvalue 5 % of |lambda|
    }
)
"""Agreement tolerances of issue 6 (relative, absolute) per checked quantity."""

CLASSIFY_OPTIONS: Mapping[str, Any] = MappingProxyType(
    {
        "window": 50.0,
        # The fast steady turns approach their limit with time constants of ~100 s (the speed
        # mode): a steady verdict at 1e-5 (classify's default) would need ~900 s runs. The
        # verdict below leaves, for an exponential approach with a time constant up to 100 s,
        # an offset of the window mean from the limit of at most ~2x the drift over the 50 s
        # window: 2 * 2e-4 = 4e-4 relative, a tenth of the 0.5 % speed and a 25th of the 1 %
        # yaw-rate tolerance; the sideslip floor 2e-5 rad is a 170th of 0.2 deg.
        "steady_rtol": 2e-4,
        "steady_atol": MappingProxyType({"V": 1e-4, "beta": 2e-5, "r": 1e-6}),
    }
)
"""The classification options shared by every witness of every point (see :func:`classify`)."""

DEFAULT_T_END = 3000.0
"""Longest time run [s]. Runs stop early once settled (the reduced run by its settled test with
:func:`classify_options`; the multibody run by its own, stricter one, and it is given at most
the reduced run's settling time plus a margin, see :func:`multibody_t_end`). The slowest
stable steady turns of the calibrated set (the large-angle fast branch, slowest eigenvalue
-0.001 to -0.005 1/s) need this much from a poorly placed start; the chooser places its
points so that they need far less."""

MULTIBODY_MARGIN = (1.25, 30.0, 4.0)
"""Multibody run length = max(factor * t_red + offset, t_red + tau_factor * tau) [s], capped
at t_end, with t_red the reduced run's settling time and tau the prediction's slowest time
constant 1/|Re lambda_max|. The second term lets the multibody witness close the gap between
its own steady turn and the reduced model's (up to ~1 %, the tolerances) at the slow rate:
e^-4 of 1 % is below the steady test. The run stops earlier once settled (its own test)."""


SETTLE_WINDOW_TAU = 0.5
"""Steady verdict window in slowest time constants (at least ``CLASSIFY_OPTIONS["window"]``).

With a window W = 0.5 tau the steady test (spread and drift over W below 2e-4 relative) bounds
the window mean's offset from the limit of an exponential approach by ~2x the spread (as the
50 s window does for tau <= 100 s, see :data:`CLASSIFY_OPTIONS`): the verdict's distance from
the limit stays a tenth of the speed tolerance whatever the time constant. A fixed 50 s
window on a 250 s approach would accept a mean ~5x the spread away from the limit."""


def slowest_rate(prediction: Prediction | None) -> float:
    """``-max Re(lambda)`` [1/s] of a steady prediction's Jacobian (its slowest decay), or NaN
    (periodic, no eigenvalues, or not stable)."""
    if prediction is None or prediction.kind != "steady" or prediction.eigenvalues.size == 0:
        return math.nan
    s = -float(np.max(prediction.eigenvalues.real))
    return s if s > 0.0 else math.nan


def classify_options(prediction: Prediction | None = None) -> dict[str, Any]:
    """Classification options for a point: :data:`CLASSIFY_OPTIONS`, with a window of at least
    4.6 predicted periods for a periodic prediction (the periodic test needs 4 maxima), and of
    at least :data:`SETTLE_WINDOW_TAU` slowest time constants for a steady one."""
    opts = dict(CLASSIFY_OPTIONS)
    opts["steady_atol"] = dict(CLASSIFY_OPTIONS["steady_atol"])
    if prediction is not None and prediction.kind == "periodic":
        T = prediction.values.get("period", math.nan)
        if math.isfinite(T):
            opts["window"] = max(float(opts["window"]), 4.6 * T)
    sigma = slowest_rate(prediction)
    if math.isfinite(sigma):
        opts["window"] = max(float(opts["window"]), SETTLE_WINDOW_TAU / sigma)
    return opts


def _classify(ts: TimeSeries, prediction: Prediction | None) -> Outcome:
    opts = classify_options(prediction)
    window = opts.pop("window")
    return classify(ts, window, **opts)


# ---------------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Equilibrium:
    """One steady turn of the branch at a steering angle (Newton-refined).

    ``segment`` is the study's segment label (``"L1"``); ``x`` the 12 reduced states;
    ``eigenvalues`` of the reduced Jacobian, by decreasing real part; ``V`` [m/s], ``r``
    [rad/s], ``beta`` [rad]; ``n_unstable`` eigenvalues with positive real part, ``saddle``
    when that is exactly one real eigenvalue (a basin boundary in the V projection).
    """

    segment: str
    theta: float
    x: np.ndarray
    eigenvalues: np.ndarray
    V: float
    r: float
    beta: float
    n_unstable: int
    saddle: bool
    converged: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", frozen_array(self.x))
        object.__setattr__(self, "eigenvalues", frozen_array(self.eigenvalues, complex))

    @property
    def stable(self) -> bool:
        return self.converged and self.n_unstable == 0


@dataclass(frozen=True)
class Prediction:
    """What continuation predicts for a test point.

    ``kind`` is ``"steady"`` or ``"periodic"``; ``region`` the segment (``"L1"``) or cycle
    family (``"C(HB1)"``) label; ``values``: steady ``V`` [m/s], ``r`` [rad/s], ``beta`` [rad];
    periodic ``V_min``, ``V_max`` [m/s], ``beta_min``, ``beta_max`` [rad], ``r_min``, ``r_max``
    [rad/s], ``period`` [s]. ``eigenvalues`` (steady): the reduced Jacobian's, by decreasing
    real part. ``note`` says how it was obtained.
    """

    kind: str
    region: str
    theta: float
    values: Mapping[str, float]
    eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    note: str = ""

    def __post_init__(self) -> None:
        if self.kind not in ("steady", "periodic"):
            raise ValueError(f"Prediction.kind must be 'steady' or 'periodic', got {self.kind!r}")
        object.__setattr__(self, "values", MappingProxyType(dict(self.values)))
        object.__setattr__(self, "eigenvalues", frozen_array(self.eigenvalues, complex))

    def __reduce__(self) -> tuple[Any, ...]:
        # read-only mappings do not pickle; worker processes receive plain copies
        return (
            Prediction,
            (
                self.kind,
                self.region,
                self.theta,
                dict(self.values),
                np.array(self.eigenvalues),
                self.note,
            ),
        )

    def to_dict(self) -> dict[str, Any]:
        ev = self.eigenvalues[:4]
        return {
            "kind": self.kind,
            "region": self.region,
            "theta": self.theta,
            "values": dict(self.values),
            "rightmost_eigenvalues": [[float(e.real), float(e.imag)] for e in ev],
            "note": self.note,
        }


@dataclass(frozen=True)
class ValidationPoint:
    """A test point of the harness: an initial condition with its prediction.

    Attributes
    ----------
    name : str
        ``"A"`` ... ``"H"`` for chosen points, the user's name otherwise.
    steer_angle : float
        θ_l after the step [rad], in [0, π/2].
    V_init : float
        Initial straight-run speed [m/s], > 0.
    V0 : float
        Speed whose straight-run trim sets the constant thrust [m/s].
    t_step : float
        Time of the steering step [s].
    prediction : Prediction or None
        None when continuation gives no unambiguous attractor for it (user points).
    origin : str
        ``"chosen"`` or ``"user"``.
    note : str
        Why it was placed there, or why it has no prediction.
    """

    name: str
    steer_angle: float
    V_init: float
    V0: float = 77.0
    t_step: float = 2.0
    prediction: Prediction | None = None
    origin: str = "chosen"
    note: str = ""

    def __post_init__(self) -> None:
        TestPoint(self.V0, self.V_init, self.steer_angle, self.t_step, self.name)  # validates
        if not 0.0 <= self.steer_angle <= math.pi / 2:
            raise PointsFileError(
                f"point {self.name!r}: steer_angle = {self.steer_angle!r} outside [0, pi/2] rad"
            )

    def test_point(self) -> TestPoint:
        return TestPoint(self.V0, self.V_init, self.steer_angle, self.t_step, self.name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "steer_angle": self.steer_angle,
            "V_init": self.V_init,
            "V0": self.V0,
            "t_step": self.t_step,
            "origin": self.origin,
            "note": self.note,
            "prediction": None if self.prediction is None else self.prediction.to_dict(),
        }


@dataclass(frozen=True)
class Check:
    """One agreement check: predicted value against the reduced and multibody runs.

    ``tolerance = rtol * |predicted| + atol`` in the quantity's ``unit``; ``scaled_error`` is
    the larger of ``|reduced - predicted| / tolerance`` and ``|multibody - predicted| /
    tolerance`` (each also kept); ``passed`` when both are <= 1. Categorical checks (the kind
    and branch of the attractor) hold a descriptive ``predicted``/``reduced``/``multibody``
    text and a scaled error ``d_pred / d_other`` (speed distance to the predicted equilibrium
    over the distance to the nearest other one; < 1 means "nearest is the predicted one"), or
    NaN when the kinds differ.
    """

    name: str
    predicted: float | str
    reduced: float | str
    multibody: float | str
    tolerance: float
    rtol: float
    atol: float
    unit: str
    scaled_error_reduced: float
    scaled_error_multibody: float
    passed: bool
    note: str = ""

    @property
    def scaled_error(self) -> float:
        vals = [self.scaled_error_reduced, self.scaled_error_multibody]
        if any(math.isnan(v) for v in vals):
            return math.nan
        return max(vals)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "predicted": self.predicted,
            "reduced": self.reduced,
            "multibody": self.multibody,
            "tolerance": self.tolerance,
            "rtol": self.rtol,
            "atol": self.atol,
            "unit": self.unit,
            "scaled_error": self.scaled_error,
            "scaled_error_reduced": self.scaled_error_reduced,
            "scaled_error_multibody": self.scaled_error_multibody,
            "passed": self.passed,
            "note": self.note,
        }


@dataclass(frozen=True)
class PointResult:
    """Everything the harness found for one point (immutable; runs kept for the figures)."""

    point: ValidationPoint
    reduced: Outcome | None
    multibody: Outcome | None
    checks: tuple[Check, ...]
    reduced_run: TimeSeries | None = field(default=None, repr=False)
    multibody_run: TimeSeries | None = field(default=None, repr=False)
    mode_fits: tuple[ModeFit, ...] = ()
    status: str = "ok"
    reason: str = ""
    wall_time: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "checks", tuple(self.checks))
        object.__setattr__(self, "mode_fits", tuple(self.mode_fits))
        object.__setattr__(self, "wall_time", MappingProxyType(dict(self.wall_time)))

    @property
    def passed(self) -> bool:
        return self.status == "ok" and bool(self.checks) and all(c.passed for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        p = self.point
        return {
            "name": p.name,
            "theta": p.steer_angle,
            "V_init": p.V_init,
            "V0": p.V0,
            "t_step": p.t_step,
            "origin": p.origin,
            "note": p.note,
            "status": self.status,
            "reason": self.reason,
            "passed": self.passed,
            "predicted": _prediction_outcome(p.prediction),
            "reduced": _outcome_dict(self.reduced, self.reduced_run),
            "multibody": _outcome_dict(self.multibody, self.multibody_run),
            "checks": [c.to_dict() for c in self.checks],
            "mode_fits": [m.to_dict() for m in self.mode_fits],
            "wall_time": dict(self.wall_time),
        }


def _prediction_outcome(pred: Prediction | None) -> dict[str, Any] | None:
    if pred is None:
        return None
    d = pred.to_dict()
    d.update(d.pop("values"))
    return d


def _outcome_dict(o: Outcome | None, ts: TimeSeries | None) -> dict[str, Any] | None:
    if o is None:
        return None
    d: dict[str, Any] = {"kind": str(o.kind), "message": o.message, "status": o.status.label}
    if o.kind == OutcomeKind.STEADY or o.kind == OutcomeKind.TRANSIENT:
        d.update({k: o.mean.get(k, math.nan) for k in ("V", "r", "beta")})
    if o.kind == OutcomeKind.PERIODIC:
        for k in ("V", "beta", "r"):
            d[f"{k}_min"] = o.minimum.get(k, math.nan)
            d[f"{k}_max"] = o.maximum.get(k, math.nan)
        d["period"] = o.period
    if ts is not None:
        d["t_end"] = float(ts.t[-1]) if len(ts) else math.nan
        d["run_status"] = ts.status.label
        d["run_message"] = ts.message
    return d


@dataclass(frozen=True)
class ValidationResult:
    """The whole validation: the study, the points and their results, timings.

    ``mode_summary``: the checks that belong to no point (:mod:`validation.modes`): one
    ``dominant_mode(<segment>, theta=<θ>)`` per kicked steady turn and one
    ``hopf_sign(<HB label>)`` per steering Hopf point.
    """

    study: Any = field(repr=False)
    points: tuple[ValidationPoint, ...]
    results: tuple[PointResult, ...]
    mode_summary: tuple[Check, ...] = ()
    notes: tuple[str, ...] = ()
    timings: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "timings", MappingProxyType(dict(self.timings)))

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results) and all(c.passed for c in self.mode_summary)

    def to_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "points": [r.to_dict() for r in self.results],
            "mode_summary": [c.to_dict() for c in self.mode_summary],
            "notes": list(self.notes),
            "timings": dict(self.timings),
        }


class PointsFileError(ValueError):
    """A bad user points file (one-line message naming the row, field and value)."""


# ---------------------------------------------------------------------------------------------
# The diagram: equilibria and cycles at a steering angle
# ---------------------------------------------------------------------------------------------
def _model(study: Any) -> GroundModel:
    return GroundModel(study.params.replace(V0=float(study.V0)), thrust=float(study.thrust))


def _refine(model: GroundModel, x_guess: np.ndarray, theta: float, segment: str) -> Equilibrium:
    res = model.equilibrium(x_guess, thrust=model.thrust, steer_angle=float(theta))
    ev = np.asarray(res.eigenvalues, dtype=complex)
    pos = ev[ev.real > 1e-10]
    saddle = pos.size == 1 and abs(pos[0].imag) <= 1e-9 * max(1.0, abs(pos[0].real))
    x = np.asarray(res.x, dtype=float)
    return Equilibrium(
        segment=segment,
        theta=float(theta),
        x=x,
        eigenvalues=ev,
        V=float(math.hypot(x[0], x[1])),
        r=float(x[5]),
        beta=float(math.atan2(x[1], x[0])),
        n_unstable=int(pos.size),
        saddle=bool(saddle),
        converged=bool(res.converged),
    )


def _segment_of(study: Any, i: int) -> str:
    for s in study.segments:
        if s.start <= i < s.stop:
            return s.label
    return "?"


def equilibria_at(study: Any, theta: float, model: GroundModel | None = None) -> list[Equilibrium]:
    """All equilibria of the study's branch at steering angle ``theta`` [rad], by speed.

    Every crossing of ``theta`` by the branch is interpolated and refined by Newton at fixed
    thrust (the study's trim); the eigenvalues are the reduced Jacobian's at the refined point.
    """
    model = _model(study) if model is None else model
    th = np.asarray(study.theta)
    d = th - theta
    out: list[Equilibrium] = []
    for i in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
        if d[i] == d[i + 1]:
            continue
        a = d[i] / (d[i] - d[i + 1])
        x = (1 - a) * study.x[i] + a * study.x[i + 1]
        seg = _segment_of(study, int(i) if a < 0.5 else int(i) + 1)
        eq = _refine(model, x, theta, seg)
        if any(abs(eq.V - o.V) < 1e-6 * max(1.0, eq.V) for o in out):
            continue  # the same equilibrium reached from both sides of a branch point
        out.append(eq)
    out.sort(key=lambda e: e.V)
    return out


@dataclass(frozen=True)
class _CycleAt:
    family: str
    hopf: str
    values: dict[str, float]
    V_mean: float


def _cycles_at(study: Any, theta: float) -> list[_CycleAt]:
    """Stable orbits of the study's cycle families at ``theta`` (interpolated in θ)."""
    out = []
    for fam in study.cycles:
        th = np.asarray(fam.theta)
        if th.size < 2:
            continue
        d = th - theta
        for k in np.flatnonzero(d[:-1] * d[1:] <= 0.0):
            if d[k] == d[k + 1] or not (fam.stable[k] and fam.stable[k + 1]):
                continue
            a = float(d[k] / (d[k] - d[k + 1]))

            def lerp(arr: np.ndarray, k: int = int(k), a: float = a) -> float:
                return float((1 - a) * arr[k] + a * arr[k + 1])

            vals = {
                "V_min": lerp(fam.V_min),
                "V_max": lerp(fam.V_max),
                "beta_min": math.radians(lerp(fam.beta_min)),  # the study keeps degrees
                "beta_max": math.radians(lerp(fam.beta_max)),
                "r_min": lerp(fam.r_min),
                "r_max": lerp(fam.r_max),
                "period": lerp(fam.period),
            }
            out.append(_CycleAt(f"C({fam.hopf_label})", fam.hopf_label, vals, lerp(fam.V_mean)))
            break  # first stable crossing from the Hopf point: the family near its birth
    return out


def _hopf_segments(study: Any, hopf: str) -> set[str]:
    return {s.label for s in study.segments if hopf in (s.left, s.right)}


def predict(
    study: Any, theta: float, V_init: float, model: GroundModel | None = None
) -> tuple[Prediction | None, str]:
    """The attractor continuation predicts for the initial condition (θ_l, V_init).

    Returns ``(prediction, reason)``; ``prediction`` is None when the rule of the module
    docstring gives no single attractor (several, or none, between the bracketing saddles).
    """
    model = _model(study) if model is None else model
    eqs = equilibria_at(study, theta, model)
    if not eqs:
        return None, f"the branch does not reach theta = {theta:.6g} rad"
    below = [e for e in eqs if e.saddle and e.V <= V_init]
    above = [e for e in eqs if e.saddle and e.V > V_init]
    lo = below[-1].V if below else -math.inf
    hi = above[0].V if above else math.inf
    inside = [e for e in eqs if lo < e.V < hi]
    attractors: list[Prediction] = []
    for e in inside:
        if e.stable:
            attractors.append(
                Prediction(
                    "steady",
                    e.segment,
                    theta,
                    {"V": e.V, "r": e.r, "beta": e.beta},
                    e.eigenvalues,
                    note=f"stable equilibrium of {e.segment} (Newton-refined at theta)",
                )
            )
    for c in _cycles_at(study, theta):
        foci = [e for e in inside if e.segment in _hopf_segments(study, c.hopf) and not e.stable]
        if foci:
            attractors.append(
                Prediction(
                    "periodic",
                    c.family,
                    theta,
                    c.values,
                    note=f"stable cycle of the family from {c.hopf} (interpolated in theta)",
                )
            )
    span = f"V in ({lo:.4g}, {hi:.4g}) m/s"
    if len(attractors) == 1:
        return attractors[0], f"single attractor for {span}"
    if not attractors:
        return None, f"no stable equilibrium or cycle for {span} at theta = {theta:.6g} rad"
    names = ", ".join(a.region for a in attractors)
    return None, f"several attractors ({names}) for {span} at theta = {theta:.6g} rad"


# ---------------------------------------------------------------------------------------------
# Runs
# ---------------------------------------------------------------------------------------------
def run_reduced(
    params: AircraftParameters,
    point: ValidationPoint,
    t_end: float = DEFAULT_T_END,
    wall_limit: float = 60.0,
) -> TimeSeries:
    """The reduced-model witness: the test point run until settled (or ``t_end`` [s])."""
    opts = classify_options(point.prediction)
    window = opts.pop("window")
    wall0 = time.perf_counter()

    def guard(t: float, _t_end: float) -> None:
        # A run that crawls (tiny steps near a tyre or contact singularity) would stall the
        # whole validation: past the wall-clock budget it is abandoned as a failure.
        if time.perf_counter() - wall0 > wall_limit:
            raise _TooSlow(f"reduced run abandoned at t = {t:.4g} s after {wall_limit:g} s wall")

    try:
        return simulate_test_point(
            params,
            point.test_point(),
            t_end,
            stop_when_settled=True,
            settle_window=window,
            settle_options=opts,
            sample_period=0.05,
            progress=guard,
            metadata={"label": point.name},
        )
    except _TooSlow as exc:
        return _failed_series(str(exc), "reduced")


def pack_series(ts: TimeSeries | None) -> dict[str, Any] | None:
    """Picklable plain form of a TimeSeries (numpy arrays kept), for worker processes."""
    if ts is None:
        return None
    return {
        "t": np.array(ts.t),
        "channels": {k: np.array(v) for k, v in ts.channels.items()},
        "status": ts.status.label,
        "message": ts.message,
        "source": ts.source,
        "metadata": _plain(ts.metadata),
        "work": dict(ts.work),
    }


def unpack_series(d: Mapping[str, Any] | None) -> TimeSeries | None:
    """Inverse of :func:`pack_series`."""
    if d is None:
        return None
    return TimeSeries(
        t=d["t"],
        channels=d["channels"],
        status=RunStatus.from_label(d["status"]),
        message=d["message"],
        source=d["source"],
        metadata=d["metadata"],
        work=d["work"],
    )


def _plain(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


def _run_reduced_packed(
    params: AircraftParameters, point: ValidationPoint, t_end: float
) -> dict[str, Any] | None:
    return pack_series(run_reduced(params, point, t_end))


class _TooSlow(RuntimeError):
    pass


def _failed_series(message: str, source: str) -> TimeSeries:
    """An empty-but-valid series with status SOLVER_FAILED (a run abandoned or that raised)."""
    from reduced_model.timeseries import CHANNELS

    z = np.zeros(1)
    return TimeSeries(
        t=z,
        channels={c: z for c in CHANNELS},
        status=RunStatus.SOLVER_FAILED,
        message=message,
        source=source,
    )


def multibody_t_end(
    reduced_run: TimeSeries | None, t_end: float, prediction: Prediction | None = None
) -> float:
    """Length of the multibody run [s]: the reduced run's settling time with a margin
    (:data:`MULTIBODY_MARGIN`, a steady prediction's slowest time constant included), capped
    at ``t_end``; ``t_end`` without a successful reduced run."""
    if reduced_run is None or not reduced_run.success or len(reduced_run) < 2:
        return t_end
    factor, offset, tau_factor = MULTIBODY_MARGIN
    t_red = float(reduced_run.t[-1])
    sigma = slowest_rate(prediction)
    slow = t_red + tau_factor / sigma if math.isfinite(sigma) else 0.0
    return float(min(t_end, max(factor * t_red + offset, slow)))


def run_multibody(
    params: AircraftParameters,
    point: ValidationPoint,
    t_end: float,
    break_tyres: float | None = None,
) -> TimeSeries:
    """The multibody witness (Exudyn), imported lazily (it costs ~1 s to import).

    ``break_tyres`` scales the lateral tyre curves of the multibody model only (the
    ``tyre_n_kf`` and ``tyre_m_kf`` factors), to show that the checks can fail.
    """
    import multibody

    p = params.replace(V0=point.V0)
    if break_tyres is not None:
        p = p.replace(tyre_n_kf=p.tyre_n_kf * break_tyres, tyre_m_kf=p.tyre_m_kf * break_tyres)
    return multibody.simulate(p, point.test_point(), t_end)


# ---------------------------------------------------------------------------------------------
# Comparison
# ---------------------------------------------------------------------------------------------
_UNITS = {"V": "m/s", "r": "rad/s", "beta": "rad"}


def _numeric_check(
    name: str,
    predicted: float,
    reduced: float,
    multibody: float,
    rtol: float,
    atol: float,
    unit: str,
    note: str = "",
) -> Check:
    tol = rtol * abs(predicted) + atol
    er = abs(reduced - predicted) / tol if math.isfinite(reduced) else math.nan
    em = abs(multibody - predicted) / tol if math.isfinite(multibody) else math.nan
    ok = math.isfinite(er) and math.isfinite(em) and er <= 1.0 and em <= 1.0
    return Check(name, predicted, reduced, multibody, tol, rtol, atol, unit, er, em, ok, note)


def _nearest_ratio(
    study: Any, theta: float, V_run: float, region: str, model: GroundModel | None
) -> tuple[float, str]:
    """(d_pred / d_other, label of the nearest equilibrium) for a steady run's mean speed."""
    if study is None:
        return math.nan, "?"
    eqs = equilibria_at(study, theta, model)
    if not eqs:
        return math.nan, "?"
    dist = [(abs(e.V - V_run), e.segment) for e in eqs]
    d_pred = min((d for d, s in dist if s == region), default=math.inf)
    d_other = min((d for d, s in dist if s != region), default=math.inf)
    nearest = min(dist)[1]
    if math.isinf(d_other):
        return (0.0 if math.isfinite(d_pred) else math.nan), nearest
    return d_pred / d_other if d_other > 0 else math.inf, nearest


def _attractor_text(o: Outcome | None, label: str) -> str:
    if o is None:
        return "not run"
    if o.kind == OutcomeKind.STEADY:
        return f"steady on {label}"
    if o.kind == OutcomeKind.PERIODIC:
        return f"periodic (T = {o.period:.4g} s)"
    return f"{o.kind}: {o.message}"


def compare(
    point: ValidationPoint,
    prediction: Prediction | None,
    reduced_outcome: Outcome | None,
    multibody_outcome: Outcome | None,
    study: Any = None,
) -> tuple[Check, ...]:
    """Structured agreement checks between the three witnesses of one point.

    Parameters
    ----------
    point : ValidationPoint
        The initial condition.
    prediction : Prediction or None
        Continuation's attractor (None: no checks are possible, an empty tuple is returned).
    reduced_outcome, multibody_outcome : Outcome or None
        :func:`reduced_model.classify` verdicts of the two runs (None: not run).
    study : SteeringStudy, optional
        For the branch check of a steady outcome (nearest equilibrium at θ_l).

    Returns
    -------
    tuple of Check
        ``attractor`` (kind and branch); steady: ``V``, ``r``, ``beta``; periodic:
        ``V_min``, ``V_max``, ``beta_min``, ``beta_max`` (3 % of the value, but not less than
        3 % of the predicted peak-to-peak range: a sideslip extreme near 0 has no meaningful
        relative error) and ``period`` (2 %).
    """
    if prediction is None:
        return ()
    model = _model(study) if study is not None else None
    outs = {"reduced": reduced_outcome, "multibody": multibody_outcome}
    checks: list[Check] = []
    # -- the kind and branch of the attractor --------------------------------------------------
    ratios: dict[str, float] = {}
    texts: dict[str, str] = {}
    for src, o in outs.items():
        if o is None or str(o.kind) != prediction.kind:
            ratios[src] = math.nan
            texts[src] = _attractor_text(o, "?")
            continue
        if prediction.kind == "steady":
            ratio, nearest = _nearest_ratio(
                study, point.steer_angle, o.mean.get("V", math.nan), prediction.region, model
            )
            if study is None:  # no diagram to compare with: the kind alone
                ratio, nearest = 0.0, prediction.region
            ratios[src] = ratio
            texts[src] = _attractor_text(o, nearest)
        else:
            ratios[src] = 0.0
            texts[src] = _attractor_text(o, prediction.region)
    ok = all(math.isfinite(v) and v < 1.0 for v in ratios.values())
    pred_text = (
        f"steady on {prediction.region}"
        if prediction.kind == "steady"
        else f"periodic ({prediction.region}, T = {prediction.values['period']:.4g} s)"
    )
    checks.append(
        Check(
            "attractor",
            pred_text,
            texts["reduced"],
            texts["multibody"],
            1.0,
            0.0,
            1.0,
            "",
            ratios["reduced"],
            ratios["multibody"],
            ok,
            "kind must match; steady: the nearest equilibrium at theta (in V) must be on the "
            "predicted segment (scaled error = d_pred / d_other)",
        )
    )

    def val(o: Outcome | None, get: Callable[[Outcome], float]) -> float:
        if o is None or str(o.kind) != prediction.kind:
            return math.nan
        return float(get(o))

    r_o, m_o = reduced_outcome, multibody_outcome
    if prediction.kind == "steady":
        for q in ("V", "r", "beta"):
            rtol, atol = TOLERANCES[q]
            checks.append(
                _numeric_check(
                    q,
                    prediction.values[q],
                    val(r_o, lambda o, q=q: o.mean[q]),
                    val(m_o, lambda o, q=q: o.mean[q]),
                    rtol,
                    atol,
                    _UNITS[q],
                )
            )
    else:
        rtol, _ = TOLERANCES["cycle"]
        for q in ("V", "beta"):
            rng = abs(prediction.values[f"{q}_max"] - prediction.values[f"{q}_min"])
            for ext, attr in (("min", "minimum"), ("max", "maximum")):
                pv = prediction.values[f"{q}_{ext}"]
                floor = rtol * rng
                tol_r = rtol if rtol * abs(pv) >= floor else 0.0
                tol_a = 0.0 if tol_r else floor
                checks.append(
                    _numeric_check(
                        f"{q}_{ext}",
                        pv,
                        val(r_o, lambda o, q=q, attr=attr: getattr(o, attr)[q]),
                        val(m_o, lambda o, q=q, attr=attr: getattr(o, attr)[q]),
                        tol_r,
                        tol_a,
                        _UNITS[q],
                        "" if tol_r else "3 % of the predicted range (the value is near 0)",
                    )
                )
        rtol, atol = TOLERANCES["period"]
        checks.append(
            _numeric_check(
                "period",
                prediction.values["period"],
                val(r_o, lambda o: o.period),
                val(m_o, lambda o: o.period),
                rtol,
                atol,
                "s",
            )
        )
    return tuple(checks)


# ---------------------------------------------------------------------------------------------
# One point
# ---------------------------------------------------------------------------------------------
def run_point(
    params: AircraftParameters,
    point: ValidationPoint,
    *,
    t_end: float = DEFAULT_T_END,
    reduced_run: TimeSeries | None = None,
    multibody: bool = True,
    break_tyres: float | None = None,
    study: Any = None,
) -> PointResult:
    """Run the witnesses of one point, classify them and compare (never raises on a failed run).

    ``reduced_run`` reuses a run already made (the point chooser's check run); ``study`` is
    needed for the branch check of :func:`compare`.
    """
    raw = _witnesses(params, point, t_end, pack_series(reduced_run), multibody, break_tyres)
    return finish(assemble(raw), study)


def _witnesses(
    params: AircraftParameters,
    point: ValidationPoint,
    t_end: float,
    reduced_packed: dict[str, Any] | None,
    multibody: bool,
    break_tyres: float | None,
) -> dict[str, Any]:
    """The runs of one point as plain, picklable data (the worker-process entry point)."""
    wall: dict[str, float] = {}
    t0 = time.perf_counter()
    status, reason = "ok", ""
    red = unpack_series(reduced_packed)
    if red is None:
        try:
            red = run_reduced(params, point, t_end)
        except Exception as exc:  # a failed run is a row of the table, not a lost report
            status, reason = "failed", f"reduced run: {type(exc).__name__}: {exc}"
        wall["reduced"] = time.perf_counter() - t0
    mb = None
    if multibody:
        t1 = time.perf_counter()
        try:
            mb = run_multibody(
                params, point, multibody_t_end(red, t_end, point.prediction), break_tyres
            )
        except Exception as exc:
            status, reason = "failed", f"multibody run: {type(exc).__name__}: {exc}"
        wall["multibody"] = time.perf_counter() - t1
    return {
        "point": point,
        "reduced": pack_series(red),
        "multibody": pack_series(mb),
        "status": status,
        "reason": reason,
        "wall": wall,
    }


def assemble(raw: Mapping[str, Any]) -> PointResult:
    """A :class:`PointResult` (runs classified, no checks yet) from :func:`_witnesses` data."""
    point = raw["point"]
    red, mb = unpack_series(raw["reduced"]), unpack_series(raw["multibody"])
    status, reason = raw["status"], raw["reason"]
    r_o = _classify(red, point.prediction) if red is not None else None
    m_o = _classify(mb, point.prediction) if mb is not None else None
    for name, ts in (("reduced", red), ("multibody", mb)):
        if ts is not None and not ts.success and status == "ok":
            status, reason = "failed", f"{name} run {ts.status.label}: {ts.message}"
    return PointResult(point, r_o, m_o, (), red, mb, (), status, reason, raw["wall"])


def finish(result: PointResult, study: Any) -> PointResult:
    """Add the comparison and the dominant-mode fits to a result (in the parent process)."""
    pred = result.point.prediction
    if pred is None:
        reason = result.reason or f"no prediction: {result.point.note}"
        return replace(result, checks=(), status="no_prediction", reason=reason)
    checks = list(compare(result.point, pred, result.reduced, result.multibody, study))
    # the dominant modes are measured by kicking steady turns (validation.modes, in validate)
    return replace(result, checks=tuple(checks))


# ---------------------------------------------------------------------------------------------
# Choosing the points
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Region:
    label: str
    kind: str
    lo: float
    hi: float
    order: int


def _regions(study: Any) -> list[_Region]:
    out = []
    for k, s in enumerate(study.segments):
        if s.stable and s.uniform and s.stop - s.start >= 3:
            lo, hi = sorted(s.theta_range)
            out.append(_Region(s.label, "steady", lo, hi, k))
    for fam in study.cycles:
        th = np.asarray(fam.theta)
        st = np.asarray(fam.stable)
        if th.size < 3 or not st.any():
            continue
        # the first stable stretch from the Hopf point, where the family is monotone in theta
        k_end = 0
        d0 = np.sign(th[1] - th[0])
        while k_end + 1 < th.size and st[k_end + 1] and np.sign(th[k_end + 1] - th[k_end]) == d0:
            k_end += 1
        if k_end < 2:
            continue
        lo, hi = sorted((float(th[0]), float(th[k_end])))
        seg_order = min(
            (k for k, s in enumerate(study.segments) if fam.hopf_label in (s.left, s.right)),
            default=len(study.segments),
        )
        out.append(_Region(f"C({fam.hopf_label})", "periodic", lo, hi, seg_order))
    out.sort(key=lambda r: (r.order, r.kind != "steady"))
    return out


def settle_time(V_eq: float, offset: float, sigma: float, window: float, t_from: float) -> float:
    """Predicted time [s] at which a run meets the steady test of :func:`classify_options`.

    An exponential approach at rate ``sigma`` [1/s] (the rightmost eigenvalue, < 0) from a
    speed offset ``offset`` [m/s] at time ``t_from`` [s], until the offset is below the
    steady tolerance ``steady_rtol * V_eq``, plus the verdict ``window`` [s]. ``inf`` for
    ``sigma >= 0``. Used to skip hopeless candidates, not to judge a run.
    """
    if not sigma < 0.0:
        return math.inf
    tol = CLASSIFY_OPTIONS["steady_rtol"] * V_eq
    return t_from + max(0.0, math.log(max(offset, 1e-300) / tol)) / -sigma + window


SHORT_RUN = 600.0
"""Run length [s] (the paper's runs are 350-400 s) above which a steady region's angle gets a
quiet start (:func:`quiet_start`) as its first candidate."""

PAPER_B_RATIO = 45.0 / 77.0
"""[Y21]'s point B: V_init = 45 m/s with the thrust trimmed at V0 = 77 m/s (a start far below
the fast branch, reaching it by accelerating); the chooser uses V_init = ratio * V0."""


def _slow_offset(
    params: AircraftParameters, V0: float, theta: float, V_init: float, V_eq: float, t_probe: float
) -> float:
    """V(t_probe) - V_eq [m/s] of a reduced run from (θ, V_init) (NaN if the run fails)."""
    tp = TestPoint(float(V0), float(V_init), float(theta), 2.0)
    ts = simulate_test_point(params, tp, t_probe, sample_period=0.5)
    if not ts.success or ts.t[-1] < t_probe - 1.0:
        return math.nan
    return float(ts.channel("V")[-1]) - V_eq


QUIET_OFFSET = math.e
"""Slow-mode speed offset of a quiet start, in steady tolerances (``steady_rtol * V_eq``, so
~0.05 % of V_eq): the reduced run then creeps to the turn for about one slowest time constant
(its own approach stays visible; the secant's error is ~1e-4 of V_eq), instead of the 4-5
time constants from an A-like start. The multibody run still closes the gap to its own turn
(a few 0.1 %) at its slow rate, see :data:`MULTIBODY_MARGIN`."""


def quiet_start(study: Any, theta: float, eq: Equilibrium) -> tuple[float, float, float] | None:
    """A straight-run speed whose turn-in lands next to the steady turn ``eq`` with a small,
    chosen amplitude of its slowest mode (one angle of :func:`quiet_starts`)."""
    return quiet_starts(study, [(theta, eq)])[0]


def quiet_starts(
    study: Any, items: Sequence[tuple[float, Equilibrium]], map_fn: MapFn | None = None
) -> list[tuple[float, float, float] | None]:
    """Straight-run speeds whose turn-ins land next to the steady turns with a small, chosen
    amplitude of their slowest mode, one per ``(theta, equilibrium)``.

    After the steering step the fast modes decay within seconds and the run then creeps to
    the turn along the slowest mode, at its rate; the amplitude of that mode, measured as the
    speed offset ``V(t_probe) - V_eq`` once the other modes have decayed by e^-9, depends
    smoothly (nearly linearly) on ``V_init``. Two short reduced runs (``V_init = V_eq`` and
    ``0.95 V_eq``) and one secant step find the ``V_init`` whose offset is
    ``-QUIET_OFFSET * steady_rtol * V_eq`` (approached from below, as [Y21]'s A). The run from
    it still has to settle by itself, and the multibody run lands on its own, slightly
    different, turn: nothing is extrapolated, the start only avoids a long creep. The probe
    runs of all angles go through ``map_fn`` together (two rounds).

    Returns
    -------
    list of (V_init [m/s], |offset| at t_probe [m/s], t_probe [s]), None where a probe fails.
    """
    mapper = map_fn or _serial_map
    P, V0 = study.params, float(study.V0)
    setup = []
    for theta, eq in items:
        ev = sorted(eq.eigenvalues.real, reverse=True)
        # the slowest of the other modes (those decaying at least 1.5x faster than the slow one)
        others = [-x for x in ev[1:] if x < 1.5 * ev[0]]
        t_probe = 2.0 + max(30.0, 9.0 / (others[0] if others else 1.0))
        target = -QUIET_OFFSET * CLASSIFY_OPTIONS["steady_rtol"] * eq.V
        setup.append((theta, eq, t_probe, target))
    first = [(th, V) for th, eq, _, _ in setup for V in (eq.V, 0.95 * eq.V)]
    jobs = [(P, V0, th, V, eq.V, tp) for (th, eq, tp, _) in setup for V in (eq.V, 0.95 * eq.V)]
    a_first = list(mapper(_slow_offset, jobs))
    tried = [
        [(first[2 * k][1], a_first[2 * k]), (first[2 * k + 1][1], a_first[2 * k + 1])]
        for k in range(len(setup))
    ]
    second: list[tuple[int, float]] = []
    for k, (_th, eq, _tp, target) in enumerate(setup):
        (V1, a1), (V2, a2) = tried[k]
        if math.isfinite(a1) and math.isfinite(a2) and a1 != a2:
            V3 = V1 + (target - a1) * (V2 - V1) / (a2 - a1)
            if 0.5 * eq.V <= V3 <= 1.5 * eq.V:
                second.append((k, V3))
    jobs = [(P, V0, setup[k][0], V3, setup[k][1].V, setup[k][2]) for k, V3 in second]
    for (k, V3), a3 in zip(second, mapper(_slow_offset, jobs), strict=True):
        tried[k].append((V3, a3))
    out: list[tuple[float, float, float] | None] = []
    for k, (_th, _eq, t_probe, target) in enumerate(setup):
        good = [(V, a) for V, a in tried[k] if math.isfinite(a)]
        if not good:
            out.append(None)
            continue
        V_best, a_best = min(good, key=lambda p: abs(p[1] - target))
        out.append((V_best, abs(a_best), t_probe))
    return out


def _candidates(
    study: Any,
    region: _Region,
    model: GroundModel,
    t_end: float = DEFAULT_T_END,
    map_fn: MapFn | None = None,
) -> list[tuple[float, float]]:
    """(θ, V_init) candidates of a region, most preferred first (not yet screened; the quiet
    starts' probe runs go through ``map_fn``)."""
    width = region.hi - region.lo
    out: list[tuple[float, float]] = []
    if region.kind == "steady":
        seg = next(s for s in study.segments if s.label == region.label)
        hopf = {sp.label: sp.theta for sp in study.special_points if sp.kind == "HB"}
        ends = [t for t in (seg.left, seg.right) if t in hopf]
        if ends:
            # Next to a Hopf point: two points close to it (where the steering mode's decay
            # rate is small, for the growth-rate sign check), then spread out.
            a = hopf[ends[0]]
            b = region.hi if abs(a - region.lo) <= abs(a - region.hi) else region.lo
            thetas = [a + f * (b - a) for f in (0.05, 0.12, 0.3, 0.5, 0.7)]
        elif region.lo > 0:
            thetas = [region.lo + f * width for f in (0.5, 0.3, 0.7, 0.15, 0.8, 0.9)]
        else:
            thetas = [region.lo + f * width for f in (0.5, 0.3, 0.7, 0.15)]
        fast_branch = region.lo == 0.0  # reached from the straight run, as [Y21]'s A and B
        found = []
        for th in thetas:
            eqs = [e for e in equilibria_at(study, th, model) if e.segment == region.label]
            if eqs:
                found.append((th, eqs[0]))
        if not ends and not fast_branch:
            # A region away from the straight run and from a Hopf point (the large-angle fast
            # branch, whose slowest mode decays in 200-1000 s): the angles where that mode
            # decays fastest first (the shortest runs; the points stay within the budget).
            found.sort(key=lambda te: float(np.max(te[1].eigenvalues.real)))

        def window_of(th: float, eq: Equilibrium) -> float:
            pred = Prediction("steady", region.label, th, {"V": eq.V}, eq.eigenvalues)
            return float(classify_options(pred)["window"])

        def rate(eq: Equilibrium) -> float:
            return float(np.max(eq.eigenvalues.real))

        # Slow turns: an A-like start would creep for a long time; they start quietly.
        slow = [
            (th, eq)
            for th, eq in found
            if settle_time(eq.V, 0.035 * eq.V, rate(eq), window_of(th, eq), 2.0) > SHORT_RUN
        ]
        quiet = dict(zip([th for th, _ in slow], quiet_starts(study, slow, map_fn), strict=True))
        per_theta: list[list[tuple[float, float]]] = []
        for th, eq in found:
            Ve, sigma, window = eq.V, rate(eq), window_of(th, eq)
            mine: list[tuple[float, float]] = []
            q = quiet.get(th)
            if q is not None and settle_time(Ve, q[1], sigma, window, q[2]) <= t_end:
                mine.append((th, q[0]))
            # A-like (just below the steady speed), B-like (well below; on the fast branch
            # the paper's 45 m/s of 77), then around it; low starts later (a step at low
            # speed and large angle can bring the aircraft to rest, but a slower turn-in
            # can also avoid that). The offset of a start: its distance plus 1 % of V_eq
            # for the turn-in transient.
            b_like = [PAPER_B_RATIO * float(study.V0)] if fast_branch else [0.75 * Ve]
            grid = [0.975 * Ve, *b_like, 1.03 * Ve, 0.5 * Ve, 0.9 * Ve, 0.35 * Ve, 0.6 * Ve]
            grid += [0.75 * Ve] if fast_branch else []
            grid.append(1.1 * Ve)
            mine += [
                (th, v)
                for v in grid
                if settle_time(Ve, abs(v - Ve) + 0.01 * Ve, sigma, window, 2.0) <= t_end
            ]
            per_theta.append(mine)
        if fast_branch and per_theta and len(per_theta[0]) > 1:
            # A and B at the first angle come first: they share it, as in the paper
            first = per_theta[0]
            out += first[:2]
            per_theta[0] = first[2:]
        # interleaved: every angle's first choice before any angle's second; next to a Hopf
        # point the two angles closest to it first with all their starts (the growth-rate
        # sign check needs both, and there the turn-in brakes to rest from some starts)
        groups = [per_theta[:2], per_theta[2:]] if ends else [per_theta]
        for grp in groups:
            for j in range(max((len(c) for c in grp), default=0)):
                out += [c[j] for c in grp if j < len(c)]
    else:
        # In the half of the stable stretch nearer the Hopf point: toward its other end the
        # family approaches a canard explosion / homoclinic orbit where the period and the
        # extremes are hypersensitive to everything (model_spec §7.6).
        hb = next((sp for sp in study.special_points if f"C({sp.label})" == region.label), None)
        near_hi = hb is None or abs(hb.theta - region.hi) <= abs(hb.theta - region.lo)
        for f in (0.6, 0.8, 0.7, 0.9):
            th = region.lo + (f if near_hi else 1.0 - f) * width
            cyc = [c for c in _cycles_at(study, th) if c.family == region.label]
            if not cyc:
                continue
            v = cyc[0].values
            # Started below the cycle's speed range (the constant thrust then accelerates
            # the aircraft into it): a step at the cycle's own speed tends to lift the inner
            # main wheel in the first seconds of the turn.
            for g in (0.85, 0.6, 0.45, 0.75, 0.95):
                out.append((th, g * v["V_min"]))
            for g in (1.0, 1.1):
                out.append((th, g * 0.5 * (v["V_min"] + v["V_max"])))
    return out


def _robust_prediction(
    study: Any, region: _Region, th: float, V_init: float, model: GroundModel
) -> tuple[Prediction | None, str]:
    """The prediction at (θ, V_init) if it is the region's and stays so when θ moves by 5 % of
    the region width and V_init by 5 % (away from folds and basin boundaries)."""
    pred, why = predict(study, th, V_init, model)
    if pred is None or pred.region != region.label:
        return None, why if pred is None else f"predicted {pred.region}, not {region.label}"
    dth = 0.05 * (region.hi - region.lo)
    for th2, v2 in (
        (th - dth, V_init),
        (th + dth, V_init),
        (th, 0.95 * V_init),
        (th, 1.05 * V_init),
    ):
        if not region.lo <= th2 <= region.hi:
            continue
        p2, _ = predict(study, th2, v2, model)
        if p2 is None or p2.region != region.label:
            return None, f"ambiguous near (theta = {th2:.5g}, V_init = {v2:.4g})"
    return pred, why


def _theta_cap(reg: _Region) -> int:
    """Points per steering angle of a region: two on the fast branch from the straight run
    (A and B), one elsewhere (spread the points)."""
    return 2 if reg.lo == 0.0 else 1


def _per_theta(
    chosen: Sequence[tuple[_Region, ValidationPoint, TimeSeries | None]], reg: _Region
) -> dict[float, int]:
    out: dict[float, int] = {}
    for r, p, _ts in chosen:
        if r.label == reg.label:
            out[round(p.steer_angle, 9)] = out.get(round(p.steer_angle, 9), 0) + 1
    return out


_NAMES = "ABCDEFGH"
MAX_REJECTED = 14
"""Rejected check runs after which a region stops being screened (it is then reported short)."""


def _allocation(regions: Sequence[_Region], n: int) -> dict[str, int]:
    """Points per region: one each (in region order while ``n`` lasts), the rest round robin
    over the steady regions, the fast branch from the straight run first (it holds [Y21]'s A
    and B); cycle regions get more only when there is no steady region (a region left short
    gives its slots to the others later, see :func:`choose_extra`)."""
    alloc = {r.label: 0 for r in regions}
    left = n
    for r in regions:
        if left == 0:
            break
        alloc[r.label] += 1
        left -= 1
    steady = [r for r in regions if r.kind == "steady"]
    steady.sort(key=lambda r: r.lo != 0.0)  # stable sort: the fast branch first
    order = steady or list(regions)
    while left > 0 and order:
        for r in order:
            if left == 0:
                break
            alloc[r.label] += 1
            left -= 1
    return alloc


MapFn = Callable[[Callable[..., Any], Sequence[Any]], Iterable[Any]]


def _serial_map(fn: Callable[..., Any], items: Sequence[Any]) -> list[Any]:
    return [fn(*it) for it in items]


def choose_test_points(
    study: Any,
    *,
    n: int = 8,
    t_end: float = DEFAULT_T_END,
    verify: bool = True,
    map_fn: MapFn | None = None,
    progress: Callable[[str], None] | None = None,
    runs: dict[str, TimeSeries] | None = None,
    rejections: dict[str, list[str]] | None = None,
) -> tuple[ValidationPoint, ...]:
    """Eight points A–H, at least one in every region of the diagram.

    Regions are the stable, uniformly stable steady-turn segments and the first stable
    stretch of every cycle family; each gets one point, the rest go round robin to the steady
    regions, the fast branch first (:func:`_allocation`). Candidates inside each region (θ at
    50 %, 30 %, 70 %, ... of its θ range, next to a Hopf point close to it, and on the slow
    large-angle branch the angles with the fastest slowest mode first; V_init just below the
    steady speed as [Y21]'s A, on the fast branch the paper's B ratio 45/77 of V0 at the same
    angle, then around it; where the slowest mode would make that a creep of more than
    :data:`SHORT_RUN`, a :func:`quiet_start` first; for a cycle below and in its speed range)
    are kept when the prediction is unambiguous (:func:`predict` gives the region's attractor
    there and 5 % away in θ and V_init), when :func:`settle_time` says a run can settle within
    ``t_end``, and, with ``verify``, when a reduced time run from it lands on the prediction
    (the steady or periodic checks of :func:`compare` pass for the reduced run).

    Parameters
    ----------
    study : SteeringStudy
        The one-parameter diagram (:func:`validation.study.steering_study`).
    n : int
        Number of points (8: A–H).
    t_end : float
        Longest check run [s].
    verify : bool
        Screen candidates with reduced time runs.
    map_fn : callable, optional
        ``map_fn(fn, list_of_arg_tuples)`` (e.g. a process pool's map); default serial.
    progress : callable, optional
        Called with one line per screened candidate.
    runs : dict, optional
        Filled with the accepted points' reduced runs by name (reused as the reduced witness).
    rejections : dict, optional
        Filled with, per region label, why its screened candidates were rejected (one text
        per rejected check run, "theta, V_init: reason"); a region without candidates to
        screen gets the reason for that.

    Returns
    -------
    tuple of ValidationPoint
        Named A, B, ... in branch order of their regions. Fewer than ``n`` when the diagram
        does not offer enough unambiguous candidates (each region's shortfall is logged).
    """
    if not 1 <= n <= len(_NAMES):
        raise ValueError(f"n must be in [1, {len(_NAMES)}], got {n!r}")
    model = _model(study)
    regions = _regions(study)
    alloc = _allocation(regions, n)
    mapper = map_fn or _serial_map
    chosen: list[tuple[_Region, ValidationPoint, TimeSeries | None]] = []
    pending: dict[str, list[tuple[float, float, Prediction]]] = {}
    for reg in regions:
        cands = []
        seen = set()
        for th, vi in _candidates(study, reg, model, t_end, mapper):
            key = (round(th, 9), round(vi, 6))
            if key in seen:
                continue
            seen.add(key)
            pred, _ = _robust_prediction(study, reg, th, vi, model)
            if pred is not None:
                cands.append((th, vi, pred))
        pending[reg.label] = cands
        if not cands and rejections is not None:
            rejections[reg.label] = [
                "no candidate with an unambiguous prediction that can settle within "
                f"{t_end:g} s (straight run, then the steering step)"
            ]
    first_candidates = {k: list(v) for k, v in pending.items()}
    need = dict(alloc)
    rejected: dict[str, int] = {}
    rounds = 0
    while any(need[r] > 0 and pending[r] for r in need) and rounds < 6:
        rounds += 1
        batch: list[tuple[_Region, ValidationPoint]] = []
        for reg in regions:
            # two spare candidates per short region and round: most rejections are runs that
            # fail within seconds, and the batch runs in parallel
            k = need[reg.label] + 2 if need[reg.label] > 0 else 0
            take = []
            rest = []
            per_th = _per_theta(chosen, reg)
            for c in pending[reg.label]:
                # Spread the points of a region: no candidate at an angle that already has its
                # points (one, or two on the fast branch from the straight run, where two
                # V_init share a θ as [Y21]'s A at 75 m/s and B at 45 m/s). Several starts at
                # one angle may be screened in the same round; acceptance keeps the cap.
                key = round(c[0], 9)
                if len(take) < k and per_th.get(key, 0) < _theta_cap(reg):
                    take.append(c)
                else:
                    rest.append(c)
            if len(take) < k:  # allow repeated θ when nothing else is left
                extra, rest = rest[: k - len(take)], rest[k - len(take) :]
                take += extra
            pending[reg.label] = rest
            for th, vi, pred in take:
                vp = ValidationPoint(
                    "?",
                    float(th),
                    float(vi),
                    float(study.V0),
                    2.0,
                    pred,
                    "chosen",
                    f"{reg.label}: {pred.note}",
                )
                batch.append((reg, vp))
        if not batch:
            break
        if verify:
            results = [
                unpack_series(d)
                for d in mapper(_run_reduced_packed, [(study.params, vp, t_end) for _, vp in batch])
            ]
        else:
            results = [None] * len(batch)
        for (reg, vp), ts in zip(batch, results, strict=True):
            rejected[reg.label] = rejected.get(reg.label, 0)
            ok, why = True, "not verified"
            if ts is not None:
                o = _classify(ts, vp.prediction)
                cks = compare(vp, vp.prediction, o, o, study)
                ok = bool(cks) and all(c.passed for c in cks)
                why = o.message if not ok else "reduced run lands on the prediction"
                bad = [c.name for c in cks if not c.passed]
                if bad:
                    why = f"{why} (failed: {', '.join(bad)})"
            if progress is not None:
                progress(
                    f"candidate {reg.label} theta = {vp.steer_angle:.5g} rad, V_init = "
                    f"{vp.V_init:.4g} m/s: {'accepted' if ok else 'rejected'} ({why})"
                )
            used = _per_theta(chosen, reg)
            # a repeated angle only when no other angle of the region is left to try
            capped = used.get(round(vp.steer_angle, 9), 0) >= _theta_cap(reg) and any(
                used.get(round(c[0], 9), 0) < _theta_cap(reg) for c in pending[reg.label]
            )
            if ok and need[reg.label] > 0 and not capped:
                chosen.append((reg, vp, ts))
                need[reg.label] -= 1
            elif not ok:
                if rejections is not None:
                    rejections.setdefault(reg.label, []).append(
                        f"theta = {vp.steer_angle:.5g} rad, V_init = {vp.V_init:.4g} m/s: {why}"
                    )
                rejected[reg.label] += 1
                if rejected[reg.label] >= MAX_REJECTED:  # keep the screening within budget
                    pending[reg.label] = []
    short = {r: k for r, k in need.items() if k > 0}
    # A region left short gives its slots to the others (a second pass, same rules).
    if short and rounds < 8:
        spare = sum(short.values())
        donors = [r for r in regions if pending[r.label] and need[r.label] == 0]
        for r in short:
            log.info("region %s: %d point(s) short (no unambiguous candidate left)", r, short[r])
        if donors and spare:
            extra_pts = choose_extra(study, donors, pending, spare, t_end, mapper, progress, chosen)
            chosen += extra_pts
    # Named in branch order; on the fast branch the pair that shares the first angle (the
    # paper's A at 75 and B at 45 m/s) comes first, then the others by angle.
    ab_theta = {
        reg.label: cands[0][0]
        for reg in regions
        if reg.lo == 0.0 and (cands := first_candidates.get(reg.label))
    }

    def order(c: tuple[_Region, ValidationPoint, TimeSeries | None]) -> tuple[Any, ...]:
        reg, vp = c[0], c[1]
        pair = abs(vp.steer_angle - ab_theta.get(reg.label, math.nan)) <= 1e-12
        return (reg.order, reg.kind != "steady", not pair, vp.steer_angle, -vp.V_init)

    chosen.sort(key=order)
    out = []
    for k, (_reg, vp, ts) in enumerate(chosen[:n]):
        named = replace(vp, name=_NAMES[k])
        out.append(named)
        if runs is not None and ts is not None:
            runs[named.name] = ts
    return tuple(out)


def choose_extra(
    study: Any,
    donors: Sequence[_Region],
    pending: dict[str, list[tuple[float, float, Prediction]]],
    spare: int,
    t_end: float,
    mapper: MapFn,
    progress: Callable[[str], None] | None,
    taken: Sequence[tuple[_Region, ValidationPoint, TimeSeries | None]] = (),
) -> list[tuple[_Region, ValidationPoint, TimeSeries | None]]:
    """Fill ``spare`` slots from the donor regions' remaining candidates (screened)."""
    got: list[tuple[_Region, ValidationPoint, TimeSeries | None]] = []
    while spare > 0 and any(pending[d.label] for d in donors):
        batch = []
        for d in donors * 2:  # up to two candidates per donor and batch (parallel runs)
            if pending[d.label] and len(batch) < 2 * spare:
                # the candidate at the least-used steering angle first (spread the points)
                def uses(
                    c: tuple[float, float, Prediction], d: _Region = d, batch: list = batch
                ) -> int:
                    return sum(
                        1
                        for r, p, _ in (*taken, *got)
                        if r.label == d.label and abs(p.steer_angle - c[0]) < 1e-12
                    ) + sum(1 for r, p in batch if r.label == d.label and p.steer_angle == c[0])

                k = min(range(len(pending[d.label])), key=lambda i: uses(pending[d.label][i]))
                th, vi, pred = pending[d.label].pop(k)
                batch.append(
                    (
                        d,
                        ValidationPoint(
                            "?",
                            th,
                            vi,
                            float(study.V0),
                            2.0,
                            pred,
                            "chosen",
                            f"{d.label}: {pred.note}",
                        ),
                    )
                )
        runs = [
            unpack_series(d)
            for d in mapper(_run_reduced_packed, [(study.params, vp, t_end) for _, vp in batch])
        ]
        for (d, vp), ts in zip(batch, runs, strict=True):
            o = _classify(ts, vp.prediction)
            cks = compare(vp, vp.prediction, o, o, study)
            ok = bool(cks) and all(c.passed for c in cks)
            if progress is not None:
                progress(
                    f"extra candidate {d.label} theta = {vp.steer_angle:.5g}, V_init = "
                    f"{vp.V_init:.4g}: {'accepted' if ok else 'rejected'}"
                )
            if ok and spare > 0:
                got.append((d, vp, ts))
                spare -= 1
    return got


# ---------------------------------------------------------------------------------------------
# User points
# ---------------------------------------------------------------------------------------------
_POINT_COLUMNS = ("name", "steer_angle", "V_init", "V0", "t_step")
_REQUIRED = ("name", "steer_angle", "V_init")


def _point_from_row(row: Mapping[str, Any], where: str, V0_default: float) -> ValidationPoint:
    unknown = sorted(set(row) - set(_POINT_COLUMNS))
    if unknown:
        raise PointsFileError(
            f"{where}: unknown column(s) {unknown}; allowed: {list(_POINT_COLUMNS)}"
        )
    missing = [c for c in _REQUIRED if c not in row or row[c] in ("", None)]
    if missing:
        raise PointsFileError(f"{where}: missing column(s) {missing}")
    vals: dict[str, float] = {}
    for c in ("steer_angle", "V_init", "V0", "t_step"):
        if c not in row or row[c] in ("", None):
            continue
        v = row[c]
        try:
            if isinstance(v, bool):
                raise ValueError
            vals[c] = float(v)
        except (TypeError, ValueError):
            raise PointsFileError(f"{where}: {c} = {v!r} is not a number") from None
        if not math.isfinite(vals[c]):
            raise PointsFileError(f"{where}: {c} = {v!r} is not finite")
    th = vals["steer_angle"]
    if not 0.0 <= th <= math.pi / 2:
        raise PointsFileError(f"{where}: steer_angle = {th!r} rad outside [0, pi/2]")
    if not vals["V_init"] > 0.0:
        raise PointsFileError(f"{where}: V_init = {vals['V_init']!r} m/s must be > 0")
    V0 = vals.get("V0", V0_default)
    if not V0 > 0.0:
        raise PointsFileError(f"{where}: V0 = {V0!r} m/s must be > 0")
    t_step = vals.get("t_step", 2.0)
    if not t_step >= 0.0:
        raise PointsFileError(f"{where}: t_step = {t_step!r} s must be >= 0")
    name = str(row["name"]).strip()
    if not name:
        raise PointsFileError(f"{where}: empty name")
    return ValidationPoint(name, th, vals["V_init"], V0, t_step, None, "user", "")


def read_points_file(path: str | Path, V0_default: float = 77.0) -> tuple[ValidationPoint, ...]:
    """User points from a TOML (``[[point]]`` tables) or CSV file (header row).

    Columns: ``name``, ``steer_angle`` [rad, in [0, π/2]], ``V_init`` [m/s, > 0], optional
    ``V0`` [m/s] (default ``V0_default``) and ``t_step`` [s] (default 2). Raises
    :class:`PointsFileError` with a one-line message naming the row, the field and the value.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise PointsFileError(f"points file {str(p)!r}: {exc.strerror or exc}") from None
    rows: list[tuple[str, Mapping[str, Any]]] = []
    if p.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise PointsFileError(f"points file {str(p)!r}: invalid TOML: {exc}") from None
        extra = sorted(set(data) - {"point"})
        if extra:
            raise PointsFileError(
                f"points file {str(p)!r}: unknown key(s) {extra}; expected [[point]] tables"
            )
        tables = data.get("point", [])
        if not isinstance(tables, list):
            raise PointsFileError(f"points file {str(p)!r}: 'point' must be an array of tables")
        rows = [(f"{p.name} point {i + 1}", t) for i, t in enumerate(tables)]
    elif p.suffix.lower() == ".csv":
        lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
        reader = csv.DictReader(lines, skipinitialspace=True)
        if reader.fieldnames is None:
            raise PointsFileError(f"points file {str(p)!r}: no header row")
        fields = [f.strip() for f in reader.fieldnames]
        unknown = sorted(set(fields) - set(_POINT_COLUMNS))
        if unknown:
            raise PointsFileError(
                f"points file {str(p)!r}: unknown column(s) {unknown}; "
                f"allowed: {list(_POINT_COLUMNS)}"
            )
        for i, r in enumerate(reader):
            if None in r:
                raise PointsFileError(f"{p.name} row {i + 2}: more values than columns")
            rows.append(
                (f"{p.name} row {i + 2}", {k.strip(): (v or "").strip() for k, v in r.items()})
            )
    else:
        raise PointsFileError(f"points file {str(p)!r}: must end in .toml or .csv")
    if not rows:
        raise PointsFileError(f"points file {str(p)!r}: no points")
    pts = [_point_from_row(r, where, V0_default) for where, r in rows]
    names = [q.name for q in pts]
    dup = sorted({x for x in names if names.count(x) > 1})
    if dup:
        raise PointsFileError(f"points file {str(p)!r}: duplicate name(s) {dup}")
    return tuple(pts)


def with_predictions(study: Any, points: Sequence[ValidationPoint]) -> tuple[ValidationPoint, ...]:
    """User points with continuation's prediction attached (None with the reason if none).

    Only points at the study's ``V0`` can be predicted from its diagram.
    """
    model = _model(study)
    out = []
    for q in points:
        if abs(q.V0 - float(study.V0)) > 1e-9:
            out.append(
                replace(
                    q,
                    prediction=None,
                    note=f"V0 = {q.V0:g} m/s differs from the diagram's {float(study.V0):g} m/s",
                )
            )
            continue
        pred, why = predict(study, q.steer_angle, q.V_init, model)
        out.append(replace(q, prediction=pred, note=why))
    return tuple(out)


# ---------------------------------------------------------------------------------------------
# The whole validation
# ---------------------------------------------------------------------------------------------
def validate(
    params: AircraftParameters,
    *,
    study: Any = None,
    points: Sequence[ValidationPoint] | None = None,
    V0: float = 77.0,
    t_end: float = DEFAULT_T_END,
    workers: int = 2,
    dask_address: str | None = None,
    break_tyres: float | None = None,
    progress: Callable[[str], None] | None = None,
    mode_checks: bool = True,
) -> ValidationResult:
    """The whole harness: diagram, points, witnesses, checks (no files; see report.py).

    Parameters
    ----------
    params : AircraftParameters
        Parameter set.
    study : SteeringStudy, optional
        A study already computed (default: :func:`validation.study.steering_study` at V0).
    points : sequence of ValidationPoint, optional
        User points (their predictions are computed here); default: :func:`choose_test_points`.
    V0 : float
        Trim speed of the diagram [m/s].
    t_end : float
        Longest run [s].
    workers : int
        Worker processes (``concurrent.futures.ProcessPoolExecutor``, spawn start method: a
        script calling this must guard its entry with ``if __name__ == "__main__":``); 1 runs
        everything in-process.
    dask_address : str, optional
        Run the points on a Dask cluster (``"local"`` starts a local one).
    break_tyres : float, optional
        Scale the multibody model's lateral tyre curves (a deliberately broken witness).
    progress : callable, optional
        One line per event (stage, candidate, point finished).
    mode_checks : bool
        Run the kicked dominant-mode checks (:func:`validation.modes.run_mode_checks`) into
        the mode summary (default); False leaves it empty (the points' checks only).
    """
    from .study import steering_study

    say = progress or (lambda _msg: None)
    timings: dict[str, float] = {}
    notes: list[str] = []
    t0 = time.perf_counter()
    if study is None:
        say(f"continuation: steering branch and cycles at V0 = {V0:g} m/s")
        study = steering_study(params, V0)
    timings["continuation"] = time.perf_counter() - t0
    for s in study.stages:
        say(f"  stage {s.name}: {s.status} ({s.wall_time:.1f} s) {s.message}")
        if s.status not in ("ok", "skipped"):
            notes.append(f"study stage {s.name}: {s.status}: {s.message}")
    with _Executor(workers, dask_address) as ex:
        t1 = time.perf_counter()
        runs: dict[str, TimeSeries] = {}
        if points is None:
            say("choosing A-H (reduced check runs)")
            why: dict[str, list[str]] = {}
            pts = choose_test_points(
                study, t_end=t_end, map_fn=ex.map, progress=say, runs=runs, rejections=why
            )
            if len(pts) < 8:
                notes.append(f"only {len(pts)} unambiguous points found (8 wanted)")
            covered = {q.prediction.region for q in pts if q.prediction is not None}
            for reg in _regions(study):
                if reg.label not in covered:
                    reasons = why.get(reg.label, ["no candidate screened"])
                    n_run = sum(1 for x in reasons if x.startswith("theta = "))
                    head = (
                        f"none of {n_run} screened candidates' reduced runs landed on it "
                        f"(straight run, then the steering step); first: {reasons[0]}"
                        if n_run
                        else reasons[0]
                    )
                    notes.append(
                        f"region {reg.label} (theta {reg.lo:.4g}..{reg.hi:.4g} rad) has no "
                        f"point: {head}"
                    )
        else:
            pts = with_predictions(study, points)
        timings["reduced_runs"] = time.perf_counter() - t1
        t2 = time.perf_counter()
        jobs = [(params, q, t_end, pack_series(runs.get(q.name)), True, break_tyres) for q in pts]
        results_by_name: dict[str, PointResult] = {}
        for raw in ex.imap_unordered(_witnesses, jobs):
            res = finish(assemble(raw), study)
            results_by_name[res.point.name] = res
            verdict = "pass" if res.passed else ("FAIL" if res.status == "ok" else res.status)
            say(f"point {res.point.name}: {verdict} {res.reason}".rstrip())
        timings["multibody_runs"] = time.perf_counter() - t2
        t3 = time.perf_counter()
        mode_summary: Sequence[Check] = ()
        if mode_checks:
            say("dominant modes: kicking steady turns (both models)")
            mode_summary, _ = run_mode_checks(study, map_fn=ex.map, break_tyres=break_tyres)
            for c in mode_summary:
                say(f"  {c.name}: {'pass' if c.passed else 'FAIL'}")
        timings["mode_checks"] = time.perf_counter() - t3
    results = tuple(results_by_name[q.name] for q in pts)
    timings["reduced_runs"] += sum(r.wall_time.get("reduced", 0.0) for r in results) / max(
        1, workers
    )
    summary = list(mode_summary)
    n_modes = sum(1 for c in summary if c.name.startswith("dominant_mode"))
    if mode_checks and n_modes < 3:
        notes.append(f"dominant-mode check at {n_modes} steady turns (3 wanted)")
    timings["total"] = time.perf_counter() - t0
    return ValidationResult(study, tuple(pts), results, tuple(summary), tuple(notes), timings)


class DaskMissing(RuntimeError):
    """``--dask`` was asked for but the optional ``dask`` extra is not installed."""


class _Executor:
    """Process pool (default), in-process (workers=1) or Dask, behind one small interface."""

    def __init__(self, workers: int, dask_address: str | None) -> None:
        self.workers = max(1, int(workers))
        self.dask_address = dask_address
        self._pool: Any = None
        self._client: Any = None
        self._cluster: Any = None

    def __enter__(self) -> _Executor:
        if self.dask_address is not None:
            try:
                from dask.distributed import Client, LocalCluster
            except ImportError:
                raise DaskMissing(
                    "--dask needs the optional extra: pip install 'uavbif[dask]'"
                ) from None
            if self.dask_address == "local":
                self._cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True
                )
                self._client = Client(self._cluster)
            else:
                self._client = Client(self.dask_address)
        elif self.workers > 1:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor

            # spawn, not fork: a forked child can inherit a lock held by another thread of the
            # parent (seen: workers idle forever after the continuation ran); the compiled
            # kernels come from numba's disk cache, so a fresh interpreter costs ~2 s.
            ctx = multiprocessing.get_context("spawn")
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        if self._client is not None:
            self._client.close()
        if self._cluster is not None:
            self._cluster.close()

    def map(self, fn: Callable[..., Any], items: Sequence[Any]) -> list[Any]:
        """Results in input order."""
        if self._client is not None:
            futs = [self._client.submit(fn, *it, pure=False) for it in items]
            return self._client.gather(futs)
        if self._pool is not None:
            futs = [self._pool.submit(fn, *it) for it in items]
            return [f.result() for f in futs]
        return [fn(*it) for it in items]

    def imap_unordered(self, fn: Callable[..., Any], items: Sequence[Any]) -> Iterable[Any]:
        """Results as they complete."""
        if self._client is not None:
            from dask.distributed import as_completed

            futs = [self._client.submit(fn, *it, pure=False) for it in items]
            for f in as_completed(futs):
                yield f.result()
            return
        if self._pool is not None:
            from concurrent.futures import as_completed as cf_completed

            futs = [self._pool.submit(fn, *it) for it in items]
            for f in cf_completed(futs):
                yield f.result()
            return
        for it in items:
            yield fn(*it)
