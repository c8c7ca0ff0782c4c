"""Time-domain runs of the full 15-state reduced model (with heading and ground track).

The full system is ``x = (u, v, w, p, q, r, φ, θ, Z_g, s_n, s_ml, s_mr, ψ, X_g, Y_g)``
(``FULL_STATES`` of :mod:`reduced_model.model`): the 12 reduced states plus the three cyclic
ones, integrated together so that the ground track comes out of the same solve. The strut modes
make the system stiff (eigenvalues near -300 1/s), so an implicit integrator (Radau by default,
BDF or LSODA on request) is used with the model's Jacobian.

A run never raises on a numerical failure: it ends with a :class:`~reduced_model.timeseries.
RunStatus` and returns the samples up to the failure. Library code: no printing; an optional
``progress(t, t_end)`` callback and :mod:`logging` report on long runs.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.integrate import BDF, LSODA, Radau

from .parameters import AircraftParameters, ParameterError
from .timeseries import CHANNELS, RunStatus, TestPoint, TimeSeries, settled

__all__ = [
    "Pulse",
    "SimulationLimits",
    "SteerStep",
    "simulate",
    "simulate_test_point",
    "straight_run_initial_state",
]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SteerStep:
    """Piecewise-constant steering: ``before`` until ``t_step``, ``angle`` from then on [rad].

    The integrator is restarted at ``t_step`` so that it never steps across the discontinuity.
    """

    angle: float
    t_step: float
    before: float = 0.0

    def __post_init__(self) -> None:
        for name in ("angle", "before"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and abs(v) <= math.pi / 2):
                raise ParameterError(name, v, "steering angle: allowed range [-pi/2, pi/2] rad")
        if not (isinstance(self.t_step, int | float) and math.isfinite(self.t_step)):
            raise ParameterError("t_step", self.t_step, "must be a finite time [s]")

    def __call__(self, t: float) -> float:
        return float(self.angle if t >= self.t_step else self.before)

    @property
    def breakpoints(self) -> tuple[float, ...]:
        return (float(self.t_step),)


@dataclass(frozen=True)
class Pulse:
    """A smooth body-axis load pulse (a "kick") on the aircraft, for exciting its modes.

    A side force along body y (right) through the CG and a yaw moment about body z (down), both
    with the half-sine shape ``sin(π (t - t_start) / duration)`` on ``[t_start, t_start +
    duration]`` and zero elsewhere, in the reduced model's body frame (x forward, y right,
    z down): a positive ``yaw_moment`` yaws the nose to the right. Both simulators read the same
    object (``reduced_model.simulate.simulate`` adds it to the rigid-body equations,
    ``multibody.simulate`` applies it as body-fixed loads on the fuselage at the CG), on the
    run's own time axis. The half-sine is continuous, so the stiff integrators see no jump
    (they are restarted at both ends, where its slope jumps).

    Attributes
    ----------
    t_start : float
        Start of the pulse [s] (run time), finite.
    duration : float
        Length [s], in (0, 1000].
    yaw_moment : float
        Peak yaw moment N [N·m], finite.
    side_force : float
        Peak side force Y [N], finite.
    """

    t_start: float
    duration: float
    yaw_moment: float = 0.0
    side_force: float = 0.0

    def __post_init__(self) -> None:
        for name in ("t_start", "duration", "yaw_moment", "side_force"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ParameterError(name, v, "must be a finite number (SI units)")
        if not 0.0 < self.duration <= 1000.0:
            raise ParameterError("duration", self.duration, "allowed range (0, 1000] s")

    @property
    def t_end(self) -> float:
        """End of the pulse [s]."""
        return float(self.t_start + self.duration)

    @property
    def breakpoints(self) -> tuple[float, float]:
        """Where the shape's slope jumps (the integrators restart there) [s]."""
        return (float(self.t_start), self.t_end)

    def shape(self, t: Any) -> Any:
        """The half-sine in [0, 1] at time(s) ``t`` [s] (float for a float, array for an array)."""
        tt = np.asarray(t, dtype=float)
        x = (tt - self.t_start) / self.duration
        out = np.where((x > 0.0) & (x < 1.0), np.sin(math.pi * np.clip(x, 0.0, 1.0)), 0.0)
        return float(out) if out.ndim == 0 else out

    def loads(self, t: float) -> tuple[float, float]:
        """``(side force [N], yaw moment [N·m])`` at time ``t`` [s]."""
        a = self.shape(float(t))
        return a * self.side_force, a * self.yaw_moment

    @property
    def impulse(self) -> tuple[float, float]:
        """Time integrals of the side force [N·s] and of the yaw moment [N·m·s] (2 d / π each)."""
        k = 2.0 * self.duration / math.pi
        return k * self.side_force, k * self.yaw_moment

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "half_sine",
            "t_start": float(self.t_start),
            "duration": float(self.duration),
            "yaw_moment": float(self.yaw_moment),
            "side_force": float(self.side_force),
        }


Steer = float | Callable[[float], float] | SteerStep | TestPoint | None
"""Accepted steering specifications (see :func:`simulate`)."""


@dataclass(frozen=True)
class SimulationLimits:
    """When a run is declared failed (all thresholds documented, SI units).

    Attributes
    ----------
    liftoff_load : float
        A tyre whose vertical load stays below this value [N] counts as off the ground. The smooth
        contact law (width ``eps_z``) never gives exactly 0, so the default is 1 N: a tyre 1 mm
        above the runway carries ~1e-2 N with the defaults.
    liftoff_time : float
        How long a tyre may stay off the ground before the run ends with LIFTOFF [s]
        (default 0.5 s: longer than a bounce at the ~5 Hz heave mode).
    roll_limit : float
        ``|φ|`` beyond this ends the run with ROLLOVER [rad] (default 0.3 rad ≈ 17°: the inner
        main wheel has then long left the ground; the geometric tip-over angle with the default
        track and CG height is ≈ 35°).
    stop_speed : float
        ``V`` below this ends the run with STOPPED [m/s] (default 0.5 m/s).
    speed_limit : float
        ``V`` above this ends the run with DIVERGED [m/s] (default 400 m/s, far beyond the
        model's range).
    """

    liftoff_load: float = 1.0
    liftoff_time: float = 0.5
    roll_limit: float = 0.3
    stop_speed: float = 0.5
    speed_limit: float = 400.0

    def __post_init__(self) -> None:
        if not (isinstance(self.liftoff_load, int | float) and math.isfinite(self.liftoff_load)):
            raise ValueError(
                f"SimulationLimits.liftoff_load must be finite, got {self.liftoff_load!r}"
            )
        for name in ("liftoff_time", "roll_limit", "stop_speed", "speed_limit"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SimulationLimits.{name} must be finite and > 0, got {v!r}")


def _steer_function(
    steer: Any, default: float
) -> tuple[Callable[[float], float], tuple[float, ...], dict[str, Any]]:
    """(θ_l(t), discontinuity times, plain description) for any accepted steering spec."""
    if steer is None:
        a = float(default)
        return (lambda _t: a), (), {"kind": "constant", "angle": a}
    if isinstance(steer, TestPoint):
        steer = SteerStep(steer.steer_angle, steer.t_step)
    if isinstance(steer, SteerStep):
        return (
            steer,
            steer.breakpoints,
            {"kind": "step", "angle": steer.angle, "t_step": steer.t_step, "before": steer.before},
        )
    if isinstance(steer, bool):
        raise ParameterError("steer", steer, "must be a number, a callable or a SteerStep")
    if isinstance(steer, int | float | np.floating):
        a = float(steer)
        if not abs(a) <= math.pi / 2:
            raise ParameterError("steer", a, "steering angle: allowed range [-pi/2, pi/2] rad")
        return (lambda _t: a), (), {"kind": "constant", "angle": a}
    if callable(steer):
        bps = tuple(float(b) for b in getattr(steer, "breakpoints", ()))
        return steer, bps, {"kind": "callable", "repr": repr(steer)}
    raise ParameterError("steer", steer, "must be a number, a callable t -> angle or a SteerStep")


# ---------------------------------------------------------------------------------------------
# Binding to the model (the only place that knows GroundModel's method names)
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Bound:
    n: int
    f: Callable[[float, np.ndarray, float], np.ndarray]
    jac: Callable[[float, np.ndarray, float], np.ndarray] | None
    outputs: Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]
    params: AircraftParameters


# Channel name -> model output name (model.OUTPUT_NAMES and state names).
_CHANNEL_SOURCE: dict[str, str] = {
    "V": "V",
    "u": "u",
    "v": "v",
    "r": "r",
    "beta": "beta",
    "psi": "psi",
    "X": "X_g",
    "Y": "Y_g",
    "phi": "phi",
    "theta": "theta",
    **{f"{q}_{g}": f"{q}_{g}" for q in ("P", "slip", "s") for g in ("n", "ml", "mr")},
    "w": "w",
    "p": "p",
    "q": "q",
    "Z": "Z_g",
    "psi_dot": "yaw_rate",
}


def _bind(model: Any) -> _Bound:
    """Wrap a :class:`~reduced_model.model.GroundModel` for the integrator and the channels."""
    from .model import FULL_STATES

    n = len(FULL_STATES)
    sources = tuple(dict.fromkeys(_CHANNEL_SOURCE.values()))

    def f(_t: float, x: np.ndarray, theta_l: float) -> np.ndarray:
        return model.rhs_full(x, steer_angle=theta_l)

    def jac(_t: float, x: np.ndarray, theta_l: float) -> np.ndarray:
        return model.jacobian_full(x, steer_angle=theta_l)

    def outputs(X: np.ndarray, theta_l: np.ndarray) -> dict[str, np.ndarray]:
        k = X.shape[1]
        res = {c: np.empty(k) for c in _CHANNEL_SOURCE}
        # The outputs depend on the steering angle: evaluate per distinct angle (a steering
        # step has two), each as one batch.
        for angle in np.unique(theta_l):
            sel = theta_l == angle
            out = model.outputs(X[:, sel].T, names=sources, steer_angle=float(angle))
            for c, src in _CHANNEL_SOURCE.items():
                res[c][sel] = out[src]
        return res

    # Force the thrust trim now, so a missing trim is reported before the run starts.
    _ = model.thrust
    return _Bound(n=n, f=f, jac=jac, outputs=outputs, params=model.params)


def _with_pulse(bound: _Bound, pulse: Pulse) -> _Bound:
    """The binding with the pulse's loads added to v̇ and ṙ (the Jacobian does not change)."""
    from .model import state_index

    iv, ir = state_index("v", full=True), state_index("r", full=True)
    mass, Iz = float(bound.params.mass), float(bound.params.Iz)
    f0 = bound.f

    def f(t: float, x: np.ndarray, theta_l: float) -> np.ndarray:
        dx = f0(t, x, theta_l)
        Y, N = pulse.loads(t)
        if Y or N:
            dx = np.array(dx, dtype=float)
            dx[iv] += Y / mass
            dx[ir] += N / Iz
        return dx

    return _Bound(n=bound.n, f=f, jac=bound.jac, outputs=bound.outputs, params=bound.params)


# ---------------------------------------------------------------------------------------------
# The run
# ---------------------------------------------------------------------------------------------
def simulate(
    model: Any,
    x_init: np.ndarray,
    t_end: float,
    steer: Steer = None,
    *,
    t_start: float = 0.0,
    method: str = "Radau",
    rtol: float = 1e-8,
    atol: float | np.ndarray | None = None,
    max_step: float = math.inf,
    sample_period: float = 0.05,
    t_eval: np.ndarray | None = None,
    chunk: float = 10.0,
    limits: SimulationLimits | None = None,
    stop_when_settled: bool = False,
    settle_window: float = 50.0,
    settle_options: Mapping[str, Any] | None = None,
    progress: Callable[[float, float], None] | None = None,
    metadata: Mapping[str, Any] | None = None,
    disturbance: Pulse | None = None,
) -> TimeSeries:
    """Integrate the full 15-state model from ``x_init`` and sample its named channels.

    Parameters
    ----------
    model : GroundModel
        The reduced model (its parameter set gives the thrust, trimmed at ``params.V0``).
    x_init : array, shape (15,) or (12,)
        Initial full state in ``FULL_STATES`` order; a 12-state reduced vector is extended with
        ``ψ = X_g = Y_g = 0``.
    t_end : float
        End time [s], > ``t_start``.
    steer : float, callable, SteerStep, TestPoint or None
        Nose-wheel steering angle θ_l [rad]: a constant, a function ``t -> θ_l(t)`` (with an
        optional ``breakpoints`` attribute listing its discontinuities), a :class:`SteerStep`,
        or a :class:`TestPoint` (its step). ``None`` = ``model.params.steer_angle``.
    t_start : float
        Initial time [s].
    method : {"Radau", "BDF", "LSODA"}
        Stiff scipy integrator.
    rtol, atol : float
        Integrator tolerances; ``atol`` defaults to ``1e-10`` on every state (states are O(1e-3)
        to O(1e2) in SI units, strokes O(0.1 m)).
    max_step : float
        Largest step [s].
    sample_period : float
        Output sample spacing [s] (ignored if ``t_eval`` is given). At least 20 samples per
        period of any cycle of interest are needed by the classifier (the paper's cycles are
        slower than 1 s).
    t_eval : array, optional
        Explicit, increasing output times within ``[t_start, t_end]``.
    chunk : float
        The run is integrated in pieces of this length [s]; the failure tests, the settled test
        and ``progress`` run between pieces.
    limits : SimulationLimits, optional
        Lift-off, rollover, stop and divergence thresholds.
    stop_when_settled : bool
        End the run (status COMPLETED, ``metadata["stopped_settled"] = True``) as soon as the last
        ``settle_window`` seconds after the last steering change (or the end of the
        ``disturbance``) are steady or periodic
        (:func:`~reduced_model.timeseries.settled`).
    settle_window : float
        Window of the settled test [s].
    settle_options : mapping, optional
        Extra keyword arguments of :func:`~reduced_model.timeseries.classify`.
    progress : callable, optional
        Called as ``progress(t, t_end)`` after each piece.
    metadata : mapping, optional
        Extra plain data stored in the result's metadata.
    disturbance : Pulse, optional
        A body-axis load pulse (times on this run's axis): its side force and yaw moment are
        added to the rigid-body equations (``v̇ += Y/m``, ``ṙ += N/I_z``; the inertia tensor is
        diagonal in the model). The integrator restarts at both ends of the pulse and takes at
        most ``duration / 8`` per step inside it.

    Returns
    -------
    TimeSeries
        ``source="reduced"``. Status COMPLETED, or: SOLVER_FAILED (integrator failure or an
        exception in the model, with its message), DIVERGED (non-finite state or
        ``V > speed_limit``), LIFTOFF, ROLLOVER, STOPPED; the samples run up to the failure.
        Work counters: ``nfev``, ``njev``, ``nlu``, ``wall_time`` [s]. Metadata (plain data,
        same keys as the multibody model where they overlap): ``params`` (the parameter set as
        a dict), ``steer`` (the steering spec), ``method``, ``rtol``, ``atol``, ``t_start``,
        ``t_end``, ``stopped_settled``, ``limits``, ``disturbance`` (the pulse as a dict, or
        None), plus ``metadata`` (``simulate_test_point``
        adds ``test_point`` and ``label``).
    """
    wall0 = time.perf_counter()
    bound = _bind(model)
    limits = SimulationLimits() if limits is None else limits
    x0 = np.asarray(x_init, dtype=float).reshape(-1)
    if x0.size == bound.n - 3:
        x0 = np.concatenate([x0, np.zeros(3)])
    if x0.size != bound.n:
        raise ValueError(f"x_init must have {bound.n} (or {bound.n - 3}) entries, got {x0.size}")
    if not np.all(np.isfinite(x0)):
        raise ValueError("x_init must be finite")
    if not (math.isfinite(t_end) and t_end > t_start):
        raise ValueError(f"t_end must be finite and > t_start = {t_start}, got {t_end!r}")
    if not (math.isfinite(chunk) and chunk > 0):
        raise ValueError(f"chunk must be finite and > 0 s, got {chunk!r}")
    if not (math.isfinite(settle_window) and settle_window > 0):
        raise ValueError(f"settle_window must be finite and > 0 s, got {settle_window!r}")
    if method not in ("Radau", "BDF", "LSODA"):
        raise ValueError(f"method must be 'Radau', 'BDF' or 'LSODA' (stiff), got {method!r}")
    steer_fn, breaks, steer_desc = _steer_function(steer, bound.params.steer_angle)
    pulse_breaks: tuple[float, ...] = ()
    if disturbance is not None:
        if not isinstance(disturbance, Pulse):
            raise ParameterError("disturbance", disturbance, "must be a Pulse or None")
        bound = _with_pulse(bound, disturbance)
        pulse_breaks = disturbance.breakpoints
    if atol is None:
        atol = 1e-10
    if t_eval is None:
        if not sample_period > 0:
            raise ValueError(f"sample_period must be > 0, got {sample_period!r}")
        n_samp = math.floor((t_end - t_start) / sample_period + 1e-9)
        grid = t_start + sample_period * np.arange(n_samp + 1)
        if t_end - grid[-1] > 1e-9 * sample_period:
            grid = np.append(grid, t_end)
    else:
        grid = np.asarray(t_eval, dtype=float)
        if grid.ndim != 1 or grid.size < 2 or np.any(np.diff(grid) <= 0):
            raise ValueError("t_eval must be a 1-D increasing array with at least two times")
        if grid[0] < t_start or grid[-1] > t_end:
            raise ValueError("t_eval must lie within [t_start, t_end]")
    # Piece boundaries: regular chunks plus every steering discontinuity.
    cuts = set(np.arange(t_start, t_end, chunk).tolist()) | {t_end}
    cuts |= {b for b in (*breaks, *pulse_breaks) if t_start < b < t_end}
    cuts = sorted(c for c in cuts if c > t_start)

    times: list[np.ndarray] = [np.array([t_start])] if grid[0] == t_start else []
    states: list[np.ndarray] = [x0[:, None]] if grid[0] == t_start else []
    work = {"nfev": 0, "njev": 0, "nlu": 0}
    status, message = RunStatus.COMPLETED, ""
    stopped_settled = False
    # the settled test only looks after the last input change (steering step or pulse end)
    t_last_change = max([t_start, *[b for b in (*breaks, *pulse_breaks) if b < t_end]])
    off_since = np.full(3, math.nan)  # when each tyre (n, ml, mr) last left the ground
    t_a, x_a = t_start, x0
    breakset = set(breaks)
    for t_b in cuts:
        te = grid[(grid > t_a) & (grid <= t_b)]
        # Inside a piece the steering is evaluated at t, but never beyond a discontinuity at
        # the piece's end (the implicit stages sample t_b itself).
        t_hi = float(np.nextafter(t_b, -math.inf)) if t_b in breakset else t_b
        h_max = max_step
        if disturbance is not None and t_a < disturbance.t_end and t_b > disturbance.t_start:
            # a step must not jump over the pulse (the initial step guess sees zero load)
            h_max = min(max_step, disturbance.duration / 8.0)
        ts_p, xs_p, x_end, fail_msg, counts = _integrate_piece(
            bound, steer_fn, t_a, t_hi, t_b, x_a, te, method, rtol, atol, h_max
        )
        for k in work:
            work[k] += counts[k]
        # Failure tests on this piece, sample by sample; cut the data at the first failure.
        n_keep, fail = _check_piece(bound, ts_p, xs_p, steer_fn, limits, off_since)
        if n_keep is not None:
            ts_p, xs_p = ts_p[:n_keep], xs_p[:, :n_keep]
            status, message = fail
        times.append(ts_p)
        states.append(xs_p)
        if status is not RunStatus.COMPLETED:
            break
        if fail_msg:
            status, message = RunStatus.SOLVER_FAILED, fail_msg
            log.info(message)
            break
        if not np.all(np.isfinite(x_end)):
            status, message = RunStatus.DIVERGED, f"non-finite state at t = {t_b:.6g} s"
            break
        t_a, x_a = t_b, x_end
        if progress is not None:
            progress(t_b, t_end)
        if stop_when_settled and t_b - t_last_change >= settle_window and t_b < t_end:
            # Only the final window (plus a margin for the dropped last sample) is evaluated,
            # so the test costs O(window), not O(run), per piece.
            t_all = np.concatenate(times)
            t_from = max(t_last_change, t_b - settle_window - 0.1 * settle_window)
            sel = t_all >= t_from
            recent = _series(
                bound,
                [t_all[sel]],
                [np.concatenate(states, axis=1)[:, sel]],
                steer_fn,
                RunStatus.COMPLETED,
                "",
                {},
                {},
            )
            if len(recent) > 2 and settled(recent, settle_window, **dict(settle_options or {})):
                stopped_settled = True
                message = (
                    f"ended early at t = {t_b:.6g} s: steady or periodic over the last "
                    f"{settle_window:g} s"
                )
                break

    work_out: dict[str, float] = {k: float(v) for k, v in work.items()}
    work_out["wall_time"] = time.perf_counter() - wall0
    meta: dict[str, Any] = {
        "params": bound.params.to_dict(),
        "steer": steer_desc,
        "method": method,
        "rtol": rtol,
        "atol": float(np.max(atol)),
        "t_start": t_start,
        "t_end": t_end,
        "stopped_settled": stopped_settled,
        "disturbance": None if disturbance is None else disturbance.to_dict(),
        "limits": {
            "liftoff_load": limits.liftoff_load,
            "liftoff_time": limits.liftoff_time,
            "roll_limit": limits.roll_limit,
            "stop_speed": limits.stop_speed,
            "speed_limit": limits.speed_limit,
        },
    }
    meta.update(dict(metadata or {}))
    return _series(bound, times, states, steer_fn, status, message, meta, work_out)


_SOLVERS = {"Radau": Radau, "BDF": BDF, "LSODA": LSODA}


def _integrate_piece(
    bound: _Bound,
    steer_fn: Callable[[float], float],
    t_a: float,
    t_hi: float,
    t_b: float,
    x_a: np.ndarray,
    te: np.ndarray,
    method: str,
    rtol: float,
    atol: float | np.ndarray,
    max_step: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, dict[str, int]]:
    """Integrate from ``t_a`` to ``t_b``, sampling at ``te`` from each step's dense output.

    Stepping the scipy solver object directly (rather than ``solve_ivp``) keeps every sample
    reached before a failure, including an exception raised inside the model. Returns the
    sample times and states, the end state, a failure message ("" on success) and the counters.
    """

    def fun(t: float, x: np.ndarray) -> np.ndarray:
        return bound.f(t, x, float(steer_fn(min(max(t, t_a), t_hi))))

    jac = None
    if bound.jac is not None:

        def jac(t: float, x: np.ndarray) -> np.ndarray:
            return bound.jac(t, x, float(steer_fn(min(max(t, t_a), t_hi))))

    out_t: list[float] = []
    out_x: list[np.ndarray] = []
    x_end = np.asarray(x_a, dtype=float)
    msg = ""
    solver = None
    j = 0  # next sample of te
    # A diverging run overflows inside numpy/scipy; that is reported as the run's status.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        try:
            solver = _SOLVERS[method](
                fun, t_a, x_end, t_b, rtol=rtol, atol=atol, max_step=max_step, jac=jac
            )
            while solver.status == "running":
                t_old = solver.t
                step_msg = solver.step()
                if solver.status == "failed":
                    msg = f"integrator ({method}) failed after t = {t_old:.6g} s: {step_msg}"
                    break
                t_new = solver.t
                k = j
                while k < te.size and te[k] <= t_new:
                    k += 1
                if k > j:
                    dense = solver.dense_output()
                    for tk in te[j:k]:
                        out_t.append(float(tk))
                        out_x.append(solver.y.copy() if tk == t_new else dense(tk))
                    j = k
                x_end = solver.y.copy()
        except Exception as exc:  # a failure inside the model is a result, not a lost run
            t_fail = solver.t if solver is not None else t_a
            msg = f"{type(exc).__name__} in the model after t = {t_fail:.6g} s: {exc}"
    counts = {"nfev": 0, "njev": 0, "nlu": 0}
    if solver is not None:
        counts = {
            "nfev": int(solver.nfev),
            "njev": int(getattr(solver, "njev", 0)),
            "nlu": int(getattr(solver, "nlu", 0)),
        }
    X = np.array(out_x).T if out_x else np.zeros((x_end.size, 0))
    return np.array(out_t), X, x_end, msg, counts


def _channels(
    bound: _Bound, t: np.ndarray, X: np.ndarray, steer_fn: Callable[[float], float]
) -> dict[str, np.ndarray]:
    theta_l = np.array([float(steer_fn(ti)) for ti in t])
    return bound.outputs(X, theta_l) | {"steer": theta_l}


def _check_piece(
    bound: _Bound,
    t: np.ndarray,
    X: np.ndarray,
    steer_fn: Callable[[float], float],
    limits: SimulationLimits,
    off_since: np.ndarray,
) -> tuple[int | None, tuple[RunStatus, str]]:
    """Failure tests on the samples of one piece.

    Returns ``(n_keep, (status, message))``: ``n_keep`` is None if the piece passes, else the
    number of leading samples to keep (the failing sample itself is kept when finite, so the
    data show the violation). ``off_since`` carries the lift-off clocks across pieces.
    """
    ok = (None, (RunStatus.COMPLETED, ""))
    if t.size == 0:
        return ok
    finite = np.all(np.isfinite(X), axis=0)
    if not np.all(finite):
        i = int(np.argmin(finite))
        return i, (RunStatus.DIVERGED, f"non-finite state at t = {t[i]:.6g} s")
    ch = _channels(bound, t, X, steer_fn)
    V, phi = ch["V"], ch["phi"]
    loads = np.vstack([ch["P_n"], ch["P_ml"], ch["P_mr"]])
    for i in range(t.size):
        when = f"at t = {t[i]:.6g} s"
        if not np.isfinite(V[i]) or V[i] > limits.speed_limit:
            msg = f"speed {V[i]:.4g} m/s beyond {limits.speed_limit:g} m/s {when}"
            return i + 1, (RunStatus.DIVERGED, msg)
        if abs(phi[i]) > limits.roll_limit:
            msg = f"|phi| = {abs(phi[i]):.4g} rad > {limits.roll_limit:g} rad {when}"
            return i + 1, (RunStatus.ROLLOVER, msg)
        if V[i] < limits.stop_speed:
            msg = f"speed {V[i]:.4g} m/s < {limits.stop_speed:g} m/s {when}"
            return i + 1, (RunStatus.STOPPED, msg)
        for k, name in enumerate(("nose", "left main", "right main")):
            if not loads[k, i] >= limits.liftoff_load:
                if math.isnan(off_since[k]):
                    off_since[k] = t[i]
                elif t[i] - off_since[k] >= limits.liftoff_time:
                    msg = (
                        f"{name} tyre off the ground (load < {limits.liftoff_load:g} N) from "
                        f"t = {off_since[k]:.6g} s to {t[i]:.6g} s"
                    )
                    return i + 1, (RunStatus.LIFTOFF, msg)
            else:
                off_since[k] = math.nan
    return ok


def _series(
    bound: _Bound,
    times: list[np.ndarray],
    states: list[np.ndarray],
    steer_fn: Callable[[float], float],
    status: RunStatus,
    message: str,
    metadata: Mapping[str, Any],
    work: Mapping[str, float],
) -> TimeSeries:
    t = np.concatenate(times) if times else np.zeros(0)
    X = np.concatenate(states, axis=1) if states else np.zeros((bound.n, 0))
    chans = _channels(bound, t, X, steer_fn)
    missing = [c for c in CHANNELS if c not in chans]
    if missing:  # a programming error in the binding, not a run failure
        raise RuntimeError(f"model outputs lack channels {missing}")
    return TimeSeries(
        t=t,
        channels=chans,
        status=status,
        message=message,
        source="reduced",
        metadata=metadata,
        work=work,
    )


# ---------------------------------------------------------------------------------------------
# Test points
# ---------------------------------------------------------------------------------------------
def straight_run_initial_state(model: Any, V_init: float) -> np.ndarray:
    """Full 15-state vector of the straight-run trim at speed ``V_init`` (``ψ = X = Y = 0``).

    The state is the straight-run equilibrium *at* ``V_init`` (pitch, heave and strokes balanced
    for that speed); the run itself keeps the thrust of ``model.params.V0``, so for
    ``V_init != V0`` the aircraft then speeds up or slows down.

    Raises
    ------
    TrimError
        If no straight-run trim exists at ``V_init``.
    """
    if not (math.isfinite(V_init) and V_init > 0.0):
        raise ParameterError("V_init", V_init, "allowed range (0, inf) m/s")
    trim = model.trim_straight(V_init)
    return np.concatenate([np.asarray(trim.x, dtype=float), np.zeros(3)])


def simulate_test_point(
    params: AircraftParameters | Any,
    test_point: TestPoint,
    t_end: float = 400.0,
    **options: Any,
) -> TimeSeries:
    """Run a :class:`TestPoint`: straight run at ``V_init`` (thrust of ``V0``), steering step.

    Parameters
    ----------
    params : AircraftParameters or GroundModel
        The parameter set (``V0`` is replaced by ``test_point.V0``) or a model built on it.
    test_point : TestPoint
        The manoeuvre.
    t_end : float
        End time [s].
    **options
        Keyword arguments of :func:`simulate`.
    """
    from .model import GroundModel

    if isinstance(params, AircraftParameters):
        p = params if params.V0 == test_point.V0 else params.replace(V0=test_point.V0)
        model = GroundModel(p)
    else:
        model = params
        if model.params.V0 != test_point.V0:
            model = GroundModel(model.params.replace(V0=test_point.V0))
    x0 = straight_run_initial_state(model, test_point.V_init)
    meta = dict(options.pop("metadata", {}) or {})
    meta.setdefault("test_point", test_point.to_dict())
    if test_point.label:
        meta.setdefault("label", test_point.label)
    return simulate(
        model,
        x0,
        t_end,
        SteerStep(test_point.steer_angle, test_point.t_step),
        metadata=meta,
        **options,
    )
