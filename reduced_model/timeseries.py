"""The time-series record both models return, the test-point definition, and its classification.

A :class:`TimeSeries` is the contract between the reduced model (``source="reduced"``) and the
Exudyn multibody model (``source="multibody"``): the same named channels, in the same units and
the same conventions, so that ``validation/`` can compare them by name.

Conventions (model_spec.md §1)
------------------------------
* Ground frame: ``X`` along the runway, ``Y`` to the right, ``Z`` down (flat runway).
* Body frame (reduced model): origin at the CG, ``x`` forward, ``y`` right, ``z`` down.
  Velocities ``u, v`` and the yaw rate ``r`` are body-axis components. A positive steering
  angle turns the nose wheel toward ``+y`` and the aircraft turns right (``r > 0``, ``ψ``
  growing, the track bending toward ``+Y``).
* SI units, angles in radians (degrees only in plots and reports).

Channels (:data:`CHANNELS`, all required; arrays of shape ``(k,)`` aligned with ``t``)
--------------------------------------------------------------------------------------
========  ======  ===============================================================
name      unit    meaning
========  ======  ===============================================================
V         m/s     speed of the CG, ``sqrt(u² + v²)`` (the paper's "steering velocity"; it is
                  the ground speed up to O(θ²): the horizontal speed of a straight run is u/cos θ)
u         m/s     CG velocity along body x
v         m/s     CG velocity along body y
r         rad/s   body yaw rate
beta      rad     CG sideslip, ``atan2(v, u)``
psi       rad     heading (yaw angle), unwrapped (continuous, may exceed 2π)
X         m       CG ground track along the runway
Y         m       CG ground track across the runway, positive to the right
phi       rad     roll angle
theta     rad     pitch angle (positive nose up)
P_n       N       nose tyre vertical load (≥ 0)
P_ml      N       left main tyre vertical load
P_mr      N       right main tyre vertical load
slip_n    rad     nose tyre slip angle (contact-point velocity against the wheel plane)
slip_ml   rad     left main tyre slip angle
slip_mr   rad     right main tyre slip angle
s_n       m       nose strut stroke (positive in compression)
s_ml      m       left main strut stroke
s_mr      m       right main strut stroke
========  ======  ===============================================================

Optional channels (:data:`OPTIONAL_CHANNELS`) may be present as well; other extra channels are
allowed, but only the names above carry a documented meaning.
"""

from __future__ import annotations

import copy
import enum
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import numpy as np

from .parameters import ParameterError

__all__ = [
    "CHANNELS",
    "CHANNEL_UNITS",
    "OPTIONAL_CHANNELS",
    "Outcome",
    "OutcomeKind",
    "RunStatus",
    "TestPoint",
    "TimeSeries",
    "channel_unit",
    "classify",
    "settled",
]

CHANNEL_UNITS: Mapping[str, tuple[str, str]] = MappingProxyType(
    {
        "V": ("m/s", "ground speed of the CG, sqrt(u^2 + v^2)"),
        "u": ("m/s", "CG velocity along body x (forward)"),
        "v": ("m/s", "CG velocity along body y (right)"),
        "r": ("rad/s", "body yaw rate"),
        "beta": ("rad", "CG sideslip atan2(v, u)"),
        "psi": ("rad", "heading, unwrapped"),
        "X": ("m", "ground track along the runway"),
        "Y": ("m", "ground track across the runway, positive right"),
        "phi": ("rad", "roll angle"),
        "theta": ("rad", "pitch angle, positive nose up"),
        "P_n": ("N", "nose tyre vertical load"),
        "P_ml": ("N", "left main tyre vertical load"),
        "P_mr": ("N", "right main tyre vertical load"),
        "slip_n": ("rad", "nose tyre slip angle"),
        "slip_ml": ("rad", "left main tyre slip angle"),
        "slip_mr": ("rad", "right main tyre slip angle"),
        "s_n": ("m", "nose strut stroke, positive in compression"),
        "s_ml": ("m", "left main strut stroke"),
        "s_mr": ("m", "right main strut stroke"),
    }
)
"""Unit and meaning of every required channel."""

CHANNELS: tuple[str, ...] = tuple(CHANNEL_UNITS)
"""Names of the required channels, in a fixed order (also the CSV column order)."""

OPTIONAL_CHANNELS: Mapping[str, tuple[str, str]] = MappingProxyType(
    {
        "w": ("m/s", "CG velocity along body z (down)"),
        "p": ("rad/s", "body roll rate"),
        "q": ("rad/s", "body pitch rate"),
        "Z": ("m", "CG height coordinate Z_g (down positive, so about -h)"),
        "psi_dot": ("rad/s", "heading rate dpsi/dt"),
        "steer": ("rad", "nose-wheel steering angle theta_l(t)"),
    }
)
"""Channels a model may add; units and meaning as listed."""


def channel_unit(name: str) -> str:
    """Unit of a documented channel (required or optional); ``""`` for an undocumented one."""
    if name in CHANNEL_UNITS:
        return CHANNEL_UNITS[name][0]
    if name in OPTIONAL_CHANNELS:
        return OPTIONAL_CHANNELS[name][0]
    return ""


class RunStatus(enum.Enum):
    """How a time-domain run ended. Each member carries a human-readable default message."""

    COMPLETED = ("completed", "the run reached its end time")
    DIVERGED = ("diverged", "the state left the physically meaningful range")
    LIFTOFF = ("liftoff", "a wheel left the ground (tyre load <= 0 for longer than allowed)")
    ROLLOVER = ("rollover", "the roll angle exceeded its limit")
    STOPPED = ("stopped", "the aircraft came to rest (speed below the floor)")
    SOLVER_FAILED = ("solver_failed", "the integrator failed")

    def __init__(self, label: str, text: str) -> None:
        self.label = label
        self.text = text

    @property
    def message(self) -> str:
        """The default message of this status."""
        return self.text

    @property
    def ended_early(self) -> bool:
        """True unless the run completed (or was stopped early because it had settled)."""
        return self is not RunStatus.COMPLETED

    @classmethod
    def from_label(cls, label: str) -> RunStatus:
        """Member whose label is ``label`` (as written by :meth:`TimeSeries.to_dict`)."""
        for member in cls:
            if member.label == label:
                return member
        raise ValueError(f"unknown run status {label!r}; known: {[m.label for m in cls]}")


def _readonly(a: Any, name: str, n: int | None = None) -> np.ndarray:
    arr = np.array(a, dtype=float, copy=True)
    if arr.ndim != 1:
        raise ValueError(f"channel {name!r} must be one-dimensional, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise ValueError(f"channel {name!r} has {arr.shape[0]} samples, t has {n}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)  # arrays: equality and hash by identity
class TimeSeries:
    """A sampled time-domain run with named channels (see the module docstring).

    Attributes
    ----------
    t : ndarray, shape (k,)
        Sample times [s], strictly increasing.
    channels : Mapping[str, ndarray]
        Read-only arrays of shape (k,), one per channel name; all of :data:`CHANNELS` present.
        Channel values may be accessed as attributes too (``ts.V``).
    status : RunStatus
        How the run ended.
    message : str
        Details (for a failure: what failed and when). Defaults to the status message.
    source : str
        ``"reduced"`` or ``"multibody"``.
    metadata : Mapping[str, Any]
        Plain data: the test point, the parameters used (a dict), solver settings.
    work : Mapping[str, float]
        Work counters (``nfev``, ``njev``, ``nlu``, ``wall_time`` [s], ...).
    """

    t: np.ndarray
    channels: Mapping[str, np.ndarray]
    status: RunStatus = RunStatus.COMPLETED
    message: str = ""
    source: str = "reduced"
    metadata: Mapping[str, Any] = field(default_factory=dict)
    work: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = _readonly(self.t, "t")
        if t.size and not np.all(np.isfinite(t)):
            raise ValueError("time samples must be finite")
        if t.size > 1 and not np.all(np.diff(t) > 0):
            raise ValueError("time samples must be strictly increasing")
        missing = [c for c in CHANNELS if c not in self.channels]
        if missing:
            raise ValueError(f"TimeSeries lacks required channels {missing}")
        chans = {name: _readonly(a, name, t.shape[0]) for name, a in self.channels.items()}
        if not isinstance(self.status, RunStatus):
            raise TypeError(f"status must be a RunStatus, got {self.status!r}")
        if self.source not in ("reduced", "multibody"):
            raise ValueError(f"source must be 'reduced' or 'multibody', got {self.source!r}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "channels", MappingProxyType(chans))
        object.__setattr__(self, "message", self.message or self.status.message)
        # A private deep copy: the caller's (possibly nested) dicts cannot change the record.
        object.__setattr__(self, "metadata", MappingProxyType(copy.deepcopy(dict(self.metadata))))
        object.__setattr__(self, "work", MappingProxyType(dict(self.work)))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Mapping proxies cannot be pickled: rebuild from plain dicts (process pools, deepcopy).
        return (
            TimeSeries,
            (
                self.t,
                dict(self.channels),
                self.status,
                self.message,
                self.source,
                dict(self.metadata),
                dict(self.work),
            ),
        )

    def __getattr__(self, name: str) -> np.ndarray:
        # Only called when normal lookup fails: expose channels as attributes (ts.V, ts.beta).
        chans = self.__dict__.get("channels")
        if chans is not None and name in chans:
            return chans[name]
        raise AttributeError(f"{type(self).__name__} has no attribute or channel {name!r}")

    # -- access -------------------------------------------------------------------------------
    def channel(self, name: str) -> np.ndarray:
        """The read-only samples of channel ``name`` (KeyError listing the known names)."""
        try:
            return self.channels[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels: {sorted(self.channels)}") from None

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names: the required ones in :data:`CHANNELS` order, then any extras."""
        extra = sorted(set(self.channels) - set(CHANNELS))
        return CHANNELS + tuple(extra)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Time span covered by the samples [s] (0 for fewer than two samples)."""
        return float(self.t[-1] - self.t[0]) if self.t.size > 1 else 0.0

    @property
    def success(self) -> bool:
        """True if the run completed."""
        return self.status is RunStatus.COMPLETED

    def final(self, name: str) -> float:
        """Last sample of channel ``name``."""
        return float(self.channel(name)[-1])

    def window(self, t0: float, t1: float) -> TimeSeries:
        """The samples with ``t0 <= t <= t1`` (same status, message, metadata)."""
        if not t1 >= t0:
            raise ValueError(f"window needs t0 <= t1, got t0 = {t0!r}, t1 = {t1!r}")
        mask = (self.t >= t0) & (self.t <= t1)
        return TimeSeries(
            t=self.t[mask],
            channels={k: a[mask] for k, a in self.channels.items()},
            status=self.status,
            message=self.message,
            source=self.source,
            metadata=self.metadata,
            work=self.work,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data export (lists and floats), e.g. for JSON."""
        return {
            "t": self.t.tolist(),
            "channels": {k: self.channels[k].tolist() for k in self.names},
            "status": self.status.label,
            "message": self.message,
            "source": self.source,
            "metadata": _plain(self.metadata),
            "work": dict(self.work),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TimeSeries:
        """Inverse of :meth:`to_dict`."""
        return cls(
            t=np.asarray(d["t"], dtype=float),
            channels={k: np.asarray(v, dtype=float) for k, v in d["channels"].items()},
            status=RunStatus.from_label(d["status"]),
            message=d.get("message", ""),
            source=d.get("source", "reduced"),
            metadata=d.get("metadata", {}),
            work=d.get("work", {}),
        )


def _plain(obj: Any) -> Any:
    """Recursively turn mappings, tuples and numpy scalars/arrays into JSON-ready data."""
    if isinstance(obj, Mapping):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


# ---------------------------------------------------------------------------------------------
# Test points
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TestPoint:
    """A steering manoeuvre as in [Y21] Fig. 6: a straight run, then a steering step.

    The thrust is the straight-run trim thrust at ``V0`` (held constant for the whole run); the
    run starts on the straight-run trim at speed ``V_init`` (which equals ``V0`` unless the
    aircraft is released faster or slower than its thrust can hold); at ``t_step`` the nose wheel
    steps from 0 to ``steer_angle``.

    Attributes
    ----------
    V0 : float
        Speed whose straight-run trim fixes the thrust [m/s], > 0.
    V_init : float
        Initial straight-run speed [m/s], > 0.
    steer_angle : float
        Nose-wheel steering angle after the step [rad], in [-π/2, π/2]; positive turns right.
    t_step : float
        Time of the steering step [s], >= 0.
    label : str
        Optional name (e.g. ``"A"``).
    """

    __test__ = False  # not a pytest test class despite the name

    V0: float
    V_init: float
    steer_angle: float
    t_step: float = 2.0
    label: str = ""

    def __post_init__(self) -> None:
        for name in ("V0", "V_init", "steer_angle", "t_step"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
                raise ParameterError(name, value, "must be a number")
            if not math.isfinite(value):
                raise ParameterError(name, value, "must be finite")
            object.__setattr__(self, name, float(value))
        if not self.V0 > 0.0:
            raise ParameterError("V0", self.V0, "allowed range (0, inf) m/s")
        if not self.V_init > 0.0:
            raise ParameterError("V_init", self.V_init, "allowed range (0, inf) m/s")
        if not abs(self.steer_angle) <= math.pi / 2:
            raise ParameterError("steer_angle", self.steer_angle, "allowed range [-pi/2, pi/2] rad")
        if not self.t_step >= 0.0:
            raise ParameterError("t_step", self.t_step, "allowed range [0, inf) s")

    def steer(self, t: float) -> float:
        """Steering angle θ_l(t) [rad]: 0 before ``t_step``, ``steer_angle`` from it on."""
        return self.steer_angle if t >= self.t_step else 0.0

    def mirrored(self) -> TestPoint:
        """The mirror-image manoeuvre (steering ``-steer_angle``)."""
        label = f"{self.label}-mirror" if self.label else ""
        return TestPoint(self.V0, self.V_init, -self.steer_angle, self.t_step, label)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data export."""
        return {
            "V0": self.V0,
            "V_init": self.V_init,
            "steer_angle": self.steer_angle,
            "t_step": self.t_step,
            "label": self.label,
        }


# ---------------------------------------------------------------------------------------------
# Classification of long runs (exudyn_notes.md §6)
# ---------------------------------------------------------------------------------------------
class OutcomeKind(enum.StrEnum):
    """Verdict on the end of a run."""

    STEADY = "steady"
    PERIODIC = "periodic"
    TRANSIENT = "transient"
    FAILED = "failed"


DEFAULT_CLASSIFY_CHANNELS: tuple[str, ...] = ("V", "beta", "r")
DEFAULT_ATOL: Mapping[str, float] = MappingProxyType({"V": 1e-5, "beta": 1e-7, "r": 1e-7})
"""Absolute floors of the steady test per channel (for quantities whose value is ~0)."""


@dataclass(frozen=True)
class Outcome:
    """Immutable verdict of :func:`classify`.

    Attributes
    ----------
    kind : OutcomeKind
        ``steady``, ``periodic``, ``transient`` or ``failed``.
    message : str
        A one-line human explanation (what settled, what drifts by how much, or why it failed).
    window : tuple[float, float]
        The time interval examined [s].
    mean, minimum, maximum : Mapping[str, float]
        Per classified channel: the mean over the window (steady) or over an integer number of
        periods (periodic), and the extremes (for periodic: over the last period). Empty for
        ``failed``.
    drift : Mapping[str, float]
        Per channel, the change implied by a linear fit over the window (slope × window length),
        in the channel's unit.
    spread : Mapping[str, float]
        Per channel, the peak-to-peak value over the window.
    period : float
        Period of the limit cycle [s] (periodic only; NaN otherwise).
    psi_dot : float
        Mean heading rate over the window [rad/s] (for ``transient`` the current, still
        drifting estimate; NaN for ``failed`` or if undetermined).
    turn_radius : float
        ``mean V / |psi_dot|`` [m]; ``inf`` for a straight run, NaN if undetermined.
    n_cycles : int
        Number of complete cycles used (periodic only).
    status : RunStatus
        The run's status.
    """

    kind: OutcomeKind
    message: str
    window: tuple[float, float] = (math.nan, math.nan)
    mean: Mapping[str, float] = field(default_factory=dict)
    minimum: Mapping[str, float] = field(default_factory=dict)
    maximum: Mapping[str, float] = field(default_factory=dict)
    drift: Mapping[str, float] = field(default_factory=dict)
    spread: Mapping[str, float] = field(default_factory=dict)
    period: float = math.nan
    psi_dot: float = math.nan
    turn_radius: float = math.nan
    n_cycles: int = 0
    status: RunStatus = RunStatus.COMPLETED

    def __post_init__(self) -> None:
        for name in ("mean", "minimum", "maximum", "drift", "spread"):
            value = {k: float(v) for k, v in getattr(self, name).items()}
            object.__setattr__(self, name, MappingProxyType(value))
        object.__setattr__(self, "kind", OutcomeKind(self.kind))

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        # Mapping proxies cannot be pickled: rebuild from plain dicts.
        return (
            Outcome,
            (
                self.kind,
                self.message,
                self.window,
                dict(self.mean),
                dict(self.minimum),
                dict(self.maximum),
                dict(self.drift),
                dict(self.spread),
                self.period,
                self.psi_dot,
                self.turn_radius,
                self.n_cycles,
                self.status,
            ),
        )

    @property
    def settled(self) -> bool:
        """True for a steady or periodic verdict."""
        return self.kind in (OutcomeKind.STEADY, OutcomeKind.PERIODIC)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data export (NaN and inf kept as floats; JSON writers must allow them)."""
        return {
            "kind": str(self.kind),
            "message": self.message,
            "window": list(self.window),
            "mean": dict(self.mean),
            "minimum": dict(self.minimum),
            "maximum": dict(self.maximum),
            "drift": dict(self.drift),
            "spread": dict(self.spread),
            "period": self.period,
            "psi_dot": self.psi_dot,
            "turn_radius": self.turn_radius,
            "n_cycles": self.n_cycles,
            "status": self.status.label,
        }


def _linear_drift(t: np.ndarray, y: np.ndarray) -> float:
    """Slope of the least-squares line through (t, y) times the window length."""
    tc = t - t.mean()
    denom = float(np.dot(tc, tc))
    if denom == 0.0:
        return 0.0
    slope = float(np.dot(tc, y - y.mean())) / denom
    return slope * float(t[-1] - t[0])


def _refine_extremum(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Time and value of the extremum near sample i, by a parabola through i-1, i, i+1.

    Sampling puts the true extremum between samples; the parabola recovers it to O(h³), which
    keeps the cycle-to-cycle spread test meaningful at 20 samples per period.
    """
    if i <= 0 or i >= y.size - 1:
        return float(t[i]), float(y[i])
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    t0, t1, t2 = t[i - 1], t[i], t[i + 1]
    # Parabola through three (possibly unevenly spaced) points, in the local variable s = t - t1.
    a0, a2 = t0 - t1, t2 - t1
    d0, d2 = (y0 - y1) / a0, (y2 - y1) / a2  # divided differences
    c2 = (d2 - d0) / (a2 - a0)
    c1 = d0 - c2 * a0
    if c2 == 0.0:
        return float(t1), float(y1)
    s = -c1 / (2.0 * c2)
    if not (a0 <= s <= a2):
        return float(t1), float(y1)
    return float(t1 + s), float(y1 + c1 * s + c2 * s * s)


def _heading_rate(t: np.ndarray, psi: np.ndarray) -> float:
    if t.size < 2 or not np.all(np.isfinite(psi)):
        return math.nan
    return float((psi[-1] - psi[0]) / (t[-1] - t[0]))


def _turn_radius(V: float, psi_dot: float) -> float:
    if not (math.isfinite(V) and math.isfinite(psi_dot)):
        return math.nan
    return math.inf if psi_dot == 0.0 else abs(V) / abs(psi_dot)


def classify(
    ts: TimeSeries,
    window: float = 50.0,
    *,
    channels: tuple[str, ...] = DEFAULT_CLASSIFY_CHANNELS,
    steady_rtol: float = 1e-5,
    steady_atol: Mapping[str, float] | None = None,
    cycle_channel: str = "V",
    cycle_rtol: float = 1e-3,
    period_rtol: float = 0.02,
    n_cycles: int = 3,
    min_samples_per_period: int = 20,
    min_prominence: float = 0.05,
    drop_last: bool = True,
) -> Outcome:
    """Classify the end of a run as steady, periodic, transient or failed (exudyn_notes §6).

    Parameters
    ----------
    ts : TimeSeries
        The run. A run whose status is not COMPLETED is ``failed`` (its status and message).
    window : float
        Length of the final window examined [s] (default 50 s).
    channels : tuple of str
        Channels that must settle (default V, beta, r).
    steady_rtol : float
        Steady test: both the peak-to-peak value and the linear-fit drift over the window of
        every channel must be below ``steady_rtol * |mean| + steady_atol[channel]``.
    steady_atol : mapping, optional
        Absolute floors per channel, in the channel's unit (default :data:`DEFAULT_ATOL`:
        1e-5 m/s, 1e-7 rad, 1e-7 rad/s); a channel not listed gets 0.
    cycle_channel : str
        Channel whose maxima and minima define the cycle (default V).
    cycle_rtol : float
        Periodic test: the last ``n_cycles`` maxima (and minima) of every classified channel must
        agree to ``cycle_rtol`` × that channel's range over the window.
    period_rtol : float
        Periodic test: the last ``n_cycles`` periods (maximum to maximum and minimum to minimum)
        must agree within this relative spread (default 2 %).
    n_cycles : int
        Number of complete cycles examined (default 3).
    min_samples_per_period : int
        Fewer samples per period than this make the periodic test fail (aliasing).
    min_prominence : float
        Peaks count only if their prominence exceeds this fraction of the window's range
        (ignores ripples on relaxation oscillations).
    drop_last : bool
        Ignore the last sample (an Exudyn artefact: the final sample may repeat or be partial).

    Returns
    -------
    Outcome
        ``steady``: means of the channels, drift and spread, heading rate and turn radius.
        ``periodic``: min/max over the last period, mean over the last ``n_cycles`` periods, the
        period. ``transient``: the drift figures and what failed the tests. ``failed``: the
        run's status and message, or the channel that holds non-finite values.
    """
    if not window > 0.0:
        raise ValueError(f"window must be > 0 s, got {window!r}")
    if n_cycles < 2:
        raise ValueError(f"n_cycles must be >= 2, got {n_cycles!r}")
    atol = dict(DEFAULT_ATOL if steady_atol is None else steady_atol)
    if ts.status is not RunStatus.COMPLETED:
        return Outcome(
            OutcomeKind.FAILED,
            f"run ended early ({ts.status.label}): {ts.message}",
            status=ts.status,
        )
    names = tuple(dict.fromkeys((*channels, cycle_channel)))
    t_all = ts.t[:-1] if drop_last else ts.t
    if t_all.size < 3:
        return Outcome(OutcomeKind.TRANSIENT, f"too few samples ({t_all.size}) to classify")
    t1 = float(t_all[-1])
    t0 = t1 - window
    have_full_window = float(t_all[0]) <= t0 + 1e-9 * max(1.0, abs(t0))
    mask = t_all >= t0
    t = t_all[mask]
    data = {c: np.asarray(ts.channel(c)[: t_all.size][mask]) for c in names}
    for c, y in data.items():
        if not np.all(np.isfinite(y)):
            return Outcome(
                OutcomeKind.FAILED,
                f"channel {c!r} holds non-finite values in the final window",
                window=(float(t[0]), t1),
                status=ts.status,
            )
    psi = ts.channel("psi")[: t_all.size][mask]
    win = (float(t[0]), t1)
    if not have_full_window or t.size < 10:
        return Outcome(
            OutcomeKind.TRANSIENT,
            f"run too short to classify: {t_all[-1] - t_all[0]:.4g} s of data "
            f"({t.size} samples) for a {window:g} s window",
            window=win,
        )

    spread = {c: float(np.ptp(y)) for c, y in data.items()}
    drift = {c: _linear_drift(t, y) for c, y in data.items()}
    means = {c: float(np.mean(y)) for c, y in data.items()}

    # ---- steady ------------------------------------------------------------------------------
    worst = ""
    worst_ratio = 0.0
    for c in channels:
        tol = steady_rtol * abs(means[c]) + atol.get(c, 0.0)
        ratio = max(spread[c], abs(drift[c])) / tol if tol > 0 else math.inf
        if ratio > worst_ratio:
            worst, worst_ratio = c, ratio
    if worst_ratio <= 1.0:
        psi_dot = _heading_rate(t, psi)
        return Outcome(
            OutcomeKind.STEADY,
            f"steady over the last {window:g} s: V = {means.get('V', math.nan):.6g} m/s",
            window=win,
            mean={c: means[c] for c in channels},
            minimum={c: float(np.min(data[c])) for c in channels},
            maximum={c: float(np.max(data[c])) for c in channels},
            drift={c: drift[c] for c in channels},
            spread={c: spread[c] for c in channels},
            psi_dot=psi_dot,
            turn_radius=_turn_radius(means.get("V", float(np.mean(ts.channel("V")))), psi_dot),
        )

    # ---- periodic ------------------------------------------------------------------------------
    reason = _periodic(
        t,
        data,
        channels,
        cycle_channel,
        cycle_rtol,
        period_rtol,
        n_cycles,
        min_samples_per_period,
        min_prominence,
    )
    if isinstance(reason, dict):
        i0, i1 = reason["i0"], reason["i1"]
        tt = t[i0 : i1 + 1]
        psi_dot = _heading_rate(tt, psi[i0 : i1 + 1])
        mean_c = {c: float(np.trapezoid(data[c][i0 : i1 + 1], tt) / (tt[-1] - tt[0])) for c in data}
        V_mean = mean_c.get("V", math.nan)
        return Outcome(
            OutcomeKind.PERIODIC,
            f"periodic over the last {reason['n']} cycles: period {reason['period']:.6g} s, "
            f"{cycle_channel} in [{reason['min'][cycle_channel]:.6g}, "
            f"{reason['max'][cycle_channel]:.6g}]",
            window=win,
            mean={c: mean_c[c] for c in channels},
            minimum={c: reason["min"][c] for c in channels},
            maximum={c: reason["max"][c] for c in channels},
            drift={c: drift[c] for c in channels},
            spread={c: spread[c] for c in channels},
            period=reason["period"],
            psi_dot=psi_dot,
            turn_radius=_turn_radius(V_mean, psi_dot),
            n_cycles=reason["n"],
        )

    # ---- transient -----------------------------------------------------------------------------
    unit = channel_unit(worst)
    psi_dot = _heading_rate(t, psi)  # the current estimate, still drifting
    return Outcome(
        OutcomeKind.TRANSIENT,
        f"not settled by t = {t1:.6g} s: {worst} drifts by {drift[worst]:.3g} {unit} and spans "
        f"{spread[worst]:.3g} {unit} over the last {window:g} s (steady tolerance "
        f"{steady_rtol * abs(means[worst]) + atol.get(worst, 0.0):.3g} {unit}); not periodic: "
        f"{reason}",
        window=win,
        mean={c: means[c] for c in channels},
        minimum={c: float(np.min(data[c])) for c in channels},
        maximum={c: float(np.max(data[c])) for c in channels},
        drift={c: drift[c] for c in channels},
        spread={c: spread[c] for c in channels},
        psi_dot=psi_dot,
        turn_radius=_turn_radius(means.get("V", math.nan), psi_dot),
    )


def _periodic(
    t: np.ndarray,
    data: Mapping[str, np.ndarray],
    channels: tuple[str, ...],
    cycle_channel: str,
    cycle_rtol: float,
    period_rtol: float,
    n_cycles: int,
    min_samples_per_period: int,
    min_prominence: float,
) -> dict[str, Any] | str:
    """Limit-cycle test; returns the cycle figures, or a string saying why it is not one."""
    # Imported here: scipy.signal costs ~0.7 s to import, which every CLI start would pay.
    from scipy.signal import find_peaks

    y = data[cycle_channel]
    rng = float(np.ptp(y))
    if rng == 0.0:
        return f"{cycle_channel} is constant"
    prom = min_prominence * rng
    imax, _ = find_peaks(y, prominence=prom)
    imin, _ = find_peaks(-y, prominence=prom)
    if imax.size < n_cycles + 1 or imin.size < n_cycles + 1:
        return (
            f"{imax.size} maxima and {imin.size} minima of {cycle_channel} in the window, "
            f"need {n_cycles + 1} of each"
        )
    ext_max = [_refine_extremum(t, y, i) for i in imax[-(n_cycles + 1) :]]
    ext_min = [_refine_extremum(t, -y, i) for i in imin[-(n_cycles + 1) :]]
    periods = np.concatenate([np.diff([e[0] for e in ext_max]), np.diff([e[0] for e in ext_min])])
    period = float(np.mean(periods))
    p_spread = float(np.ptp(periods) / period)
    if p_spread > period_rtol:
        return f"periods {np.round(periods, 6).tolist()} s differ by {100 * p_spread:.3g} %"
    dt = float(np.median(np.diff(t)))
    if period / dt < min_samples_per_period:
        return f"only {period / dt:.3g} samples per period (need {min_samples_per_period})"
    # The last n_cycles complete cycles run from maximum i0 to maximum i1 (used for the means).
    i1 = int(imax[-1])
    i0 = int(imax[-(n_cycles + 1)])
    mins: dict[str, float] = {}
    maxs: dict[str, float] = {}
    for c in dict.fromkeys((*channels, cycle_channel)):
        yc = data[c]
        rc = float(np.ptp(yc))
        # Extremes of this channel in each of the last n_cycles cycles must repeat.
        per_max, per_min = [], []
        bounds = imax[-(n_cycles + 1) :]
        for a, b in itertools.pairwise(bounds):
            seg = yc[a : b + 1]
            per_max.append(_refine_extremum(t, yc, a + int(np.argmax(seg)))[1])
            per_min.append(-_refine_extremum(t, -yc, a + int(np.argmin(seg)))[1])
        tol = cycle_rtol * rc
        if np.ptp(per_max) > tol or np.ptp(per_min) > tol:
            return (
                f"the extremes of {c} change from cycle to cycle by "
                f"{max(np.ptp(per_max), np.ptp(per_min)):.3g} (tolerance {tol:.3g})"
            )
        maxs[c] = per_max[-1]
        mins[c] = per_min[-1]
    return {"i0": i0, "i1": i1, "period": period, "n": n_cycles, "min": mins, "max": maxs}


def settled(
    ts: TimeSeries,
    window: float = 50.0,
    **classify_options: Any,
) -> bool:
    """True if the last ``window`` seconds of ``ts`` are steady or periodic.

    Usable as an early-stop test on a growing series: it needs at least ``window`` seconds of
    data, so a run is stopped only after it has been steady (or periodic) for that long.
    Options are those of :func:`classify`.
    """
    if ts.status is not RunStatus.COMPLETED or len(ts) < 3:
        return False
    return classify(ts, window, **classify_options).settled


SettledTest = Callable[[TimeSeries], bool]
"""Signature of an early-stop test on a growing series (e.g. ``functools.partial(settled)``)."""
