"""Dominant-mode checks (issue 6, item 4): kick a steady turn, fit its modes, compare them with
the reduced Jacobian's rightmost eigenvalues.

The experiment (:func:`run_mode_experiment`), at a steady turn of the continuation diagram
(:func:`choose_mode_turns`):

1. both models start **on the turn**: the reduced model at its Newton equilibrium, the
   multibody model assembled in the same state (``multibody.simulate(initial_state=...)``) with
   its own straight-run thrust trim F_t(V0);
2. each model runs twice from that start, once with a yaw-moment **kick**
   (:class:`reduced_model.Pulse`, a 1-s half-sine) and once without; the **response** is the
   difference of the two runs (V, β, r). To first order it is the free response of the
   linearised system about the turn: the undisturbed run removes what is not the kick's (the
   multibody model's own equilibrium differs from the reduced one by the models' difference,
   ~1e-3, and its run drifts there along the same slow modes; near a Hopf point the unstable
   turn's own departure);
3. after the pulse, a multi-channel **matrix-pencil** fit (:func:`fit_response`) of damped
   exponentials gives the eigenvalues; each target mode gets its own window (from the time the
   modes decaying more than 1.5 times faster than it have died out by e^-6, e^-3 for the
   lateral oscillation, over up to four of its time constants) and order (its mode and every
   slower or comparable one) (:func:`mode_targets`).

Checked against the reduced Jacobian at the same equilibrium (:func:`mode_checks`): the
rightmost mode (``dominant_mode``) within 5 % (:data:`validation.harness.TOLERANCES`
``"mode"``): scaled error = max(|Δσ| / (0.05 |σ|), |Δω| / (0.05 |ω|)) (the max norm of the two
relative errors over the tolerance; ω only for complex modes). Where the rightmost mode is
real, the slowest oscillatory mode of the speed-sideslip-yaw dynamics (``lateral_mode``,
|λ| < :data:`LATERAL_MODE_LIMIT`) is fitted too and stated in the check's note.

Near each Hopf point a turn on either side (:func:`hopf_sign_check`): the fitted growth rate
must change sign between them, and the zero of the line through the two fitted rates must lie
within one bracket width of the continuation's θ_HB.

The lateral oscillation is not a 5 % check: measured on the default set, the multibody
model's is 6 % (L1) to 9 % (L6) more damped than the reduced Jacobian's and 2.5-4 % slower,
while its rightmost modes agree to < 1.5 %; with the multibody piston masses scaled by 0.1 its
L1 lateral mode comes to within 1.1 % (σ) and 0.9 % (ω), and its rightmost mode from 0.48 % to
0.14 %: the difference is the unsprung mass that the reduced model (massless wheels) leaves out.

The multibody integrator's own damping (generalised-α, h = 0.04 s, ρ∞ = 0.8) shifts a mode by
:func:`generalized_alpha_eigenvalue` - at these modes' ω h < 0.1 under 0.2 % of σ and 0.05 %
of ω; the check notes state it per mode, and it is not corrected for. Measured: halving the
step to 0.02 s moved the fitted multibody eigenvalues by < 1e-5 (L1's rightmost), 1.2e-4
(L4's σ) and 1e-3 (L1's lateral σ), relative.

Library code: no printing, no files.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from reduced_model import GroundModel, Pulse, TestPoint, TimeSeries
from reduced_model.simulate import simulate as simulate_reduced
from validation._arrays import frozen_array

if TYPE_CHECKING:  # harness imports this module; the records are only annotations here
    from .harness import Check

__all__ = [
    "KICK_DURATION",
    "KICK_YAW_ACCEL",
    "LATERAL_MODE_LIMIT",
    "SLOW_MODE_LIMIT",
    "ModeExperiment",
    "ModeFit",
    "ModeTarget",
    "ModeTurn",
    "choose_mode_turns",
    "dominant_slow_mode",
    "fit_experiment",
    "fit_modes",
    "fit_response",
    "generalized_alpha_eigenvalue",
    "hopf_sign_check",
    "kick_pulse",
    "mode_checks",
    "mode_targets",
    "response_length",
    "run_mode_checks",
    "run_mode_experiment",
    "slow_mode",
]

CHANNELS_FIT: tuple[str, ...] = ("V", "r", "beta")
"""The channels whose responses share the fitted poles."""

SLOW_MODE_LIMIT = 2.0
"""|λ| [1/s] below which a Jacobian eigenvalue belongs to the slow speed-sideslip-yaw dynamics
for :func:`slow_mode` (the steering modes: |λ| ~ 0.01-1 1/s)."""

LATERAL_MODE_LIMIT = 4.0
"""|λ| [1/s] below which a mode is one of the speed-sideslip-yaw (steering) modes that the
kick check compares; the roll, heave, strut and tyre modes of the shipped sets are faster
(|λ| > 5 1/s: the ~7 rad/s roll pair, where the multibody model's piston masses, absent from
the reduced model, make the two differ by more than the tolerance)."""

KICK_DURATION = 1.0
"""Length of the kick [s] (a half-sine: smooth for the stiff integrators, short against the
slow modes' periods of > 2.5 s)."""

KICK_YAW_ACCEL = 0.01
"""Peak yaw moment of the kick divided by I_z [rad/s²] (a yaw-rate impulse of 2/π of it per
second of pulse): measured on the default set, the response then stays linear (the fitted
rates of the reduced model agree with its Jacobian to < 1 %) and well above the multibody
Newton tolerance."""

KICK_START = 1.0
"""Start of the kick [s] (run time)."""

WINDOW_DECAY = 6.0
"""A fit window of the rightmost mode starts once the modes excluded from the fit have decayed
by e^-this relative to it."""

WINDOW_DECAY_LATERAL = 3.0
"""The same for the lateral oscillation (a faster mode: waiting longer leaves too little of it
above the multibody model's Newton tolerance)."""

WINDOW_TAUS = 4.0
"""A fit window lasts up to this many of the target's time constants (a growing mode: one
e-folding, so that the response stays small)."""

MAX_WINDOW = 100.0
"""Longest fit window [s]. The slowest turns of the shipped sets have τ ≈ 250-330 s, but once
the faster modes have died out the response is a single clean exponential whose rate a
fraction of τ determines: measured on the default set, the reduced model's fitted rate is
within 0.01 % of its Jacobian's over 100 s as over 200 s (which would double the runs)."""

MAX_SAMPLES = 400
"""Samples per channel in a fit (decimated)."""

PENCIL_COLUMNS = 60
"""Largest pencil parameter L (columns of the Hankel matrices - 1). The usual choice is k/2
for k samples; a smaller L keeps the SVD small - measured on this shared 2-core machine, a
(1089 x 363) SVD took 6 s with two OpenBLAS threads competing against other jobs, a (900 x 61)
one 0.04 s - and, with the low noise of these responses, fits as well (the rank truncation
still averages over all rows)."""


# ---------------------------------------------------------------------------------------------
# Records
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ModeFit:
    """Damped exponentials fitted to a run or a kick response.

    ``eigenvalues`` [1/s] (complex, one per conjugate pair with ω >= 0, by decreasing real
    part) fitted on ``window`` [s]; ``residual`` the relative rms misfit; ``message`` when the
    fit was not possible (``ok`` False) or how it was made.
    """

    source: str
    window: tuple[float, float]
    eigenvalues: np.ndarray
    residual: float
    ok: bool
    message: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "eigenvalues", frozen_array(self.eigenvalues, complex))

    def to_dict(self) -> dict[str, Any]:
        return {
            "source": self.source,
            "window": list(self.window),
            "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
            "residual": self.residual,
            "ok": self.ok,
            "message": self.message,
        }


@dataclass(frozen=True)
class ModeTurn:
    """A steady turn of the diagram at which the modes are measured.

    ``x``: the 12 reduced states of the Newton equilibrium; ``eigenvalues`` of the reduced
    Jacobian there (by decreasing real part); ``role`` ``"check"`` (a 5 % comparison) or
    ``"hopf"`` (one side of the Hopf point ``hopf``, for the sign check).
    """

    segment: str
    theta: float
    x: np.ndarray
    eigenvalues: np.ndarray
    V: float
    role: str = "check"
    hopf: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", frozen_array(self.x))
        object.__setattr__(self, "eigenvalues", frozen_array(self.eigenvalues, complex))

    @property
    def label(self) -> str:
        return f"{self.segment}, theta={self.theta:.4g}"

    def __reduce__(self) -> tuple[Any, ...]:
        # read-only arrays pickle as plain copies (worker processes)
        args = (self.segment, self.theta, np.array(self.x), np.array(self.eigenvalues))
        return (ModeTurn, (*args, self.V, self.role, self.hopf))


@dataclass(frozen=True)
class ModeTarget:
    """One Jacobian mode to be fitted: its eigenvalue, kind and fit window and order."""

    name: str  # "dominant_mode" or "lateral_mode"
    eigenvalue: complex
    t0: float
    t1: float
    order: int
    dt_max: float


@dataclass(frozen=True)
class ModeExperiment:
    """The kick responses of both models at one turn (plain arrays; picklable).

    ``responses[source]`` maps ``"t"`` and each of :data:`CHANNELS_FIT` to the kicked-minus-
    undisturbed difference (from the end of the pulse on); ``status[source]`` is ``"ok"`` or
    the failure message of a run; ``wall_time`` per source [s]; ``solver`` the multibody
    integrator settings (``step`` [s], ``spectral_radius``) for the bias estimate.
    """

    turn: ModeTurn
    pulse: Pulse
    responses: Mapping[str, Mapping[str, np.ndarray]]
    status: Mapping[str, str]
    wall_time: Mapping[str, float]
    solver: Mapping[str, float] = field(default_factory=dict)


# ---------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------
def _pencil(Y: Sequence[np.ndarray], order: int, constant: bool) -> tuple[np.ndarray, np.ndarray]:
    """Discrete poles shared by the channels ``Y`` (equally spaced samples) and the singular
    values of the stacked Hankel matrix (matrix pencil; with ``constant`` one more pole, near
    z = 1, is fitted and dropped)."""
    k = Y[0].size
    L = min(k // 2, PENCIL_COLUMNS)
    H = np.vstack([np.lib.stride_tricks.sliding_window_view(y, L + 1) for y in Y])
    _, s, Vh = np.linalg.svd(H, full_matrices=False)
    m = min(order + (1 if constant else 0), Vh.shape[0] - 1)
    Vm = Vh[:m].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(Vm[:-1]) @ Vm[1:])
    if constant:
        z = np.delete(z, int(np.argmin(np.abs(z - 1.0))))
    return z, s


def _poles_to_modes(
    z: np.ndarray, Y: Sequence[np.ndarray], dt: float, constant: bool
) -> tuple[np.ndarray, float]:
    """Continuous eigenvalues (Im >= 0, by decreasing real part) and the relative rms misfit
    of the least-squares amplitudes with the poles ``z``."""
    n = np.arange(Y[0].size)
    zz = np.concatenate([z, [1.0]]) if constant else z
    B = zz[None, :] ** n[:, None]
    resid = 0.0
    for y in Y:
        coef, *_ = np.linalg.lstsq(B, y.astype(complex), rcond=None)
        resid += float(np.sum(np.abs(B @ coef - y) ** 2))
    resid = math.sqrt(resid / max(sum(float(np.sum(y**2)) for y in Y), 1e-300))
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.log(z.astype(complex)) / dt
    lam = lam[np.isfinite(lam)]
    lam = np.array([v for v in lam if v.imag >= -1e-12 * max(1.0, abs(v))], dtype=complex)
    return lam[np.argsort(-lam.real)], resid


def _fit(
    source: str,
    t: np.ndarray,
    channels: Mapping[str, np.ndarray],
    names: Sequence[str],
    t0: float,
    t1: float,
    order: int,
    max_samples: int,
    dt_max: float | None,
    constant: bool,
) -> ModeFit:
    """The matrix-pencil fit behind :func:`fit_modes` (``constant``: centred channels, each
    scaled over the window) and :func:`fit_response` (each channel scaled by its largest
    magnitude over the whole record, so that a channel with little content in the window, such
    as the yaw rate in a slow speed mode, does not have its round-off amplified)."""
    t = np.asarray(t, dtype=float)
    sel = (t >= t0) & (t <= t1)
    if order < 1 or np.count_nonzero(sel) < 4 * (order + 2):
        return ModeFit(
            source, (t0, t1), np.zeros(0, complex), math.nan, False,
            f"too few samples in [{t0:.4g}, {t1:.4g}] s for order {order}",
        )  # fmt: skip
    tt = t[sel]
    dt0 = float(np.median(np.diff(tt)))
    step = max(1, math.ceil(tt.size / max_samples))
    if dt_max is not None:
        step = max(1, min(step, math.floor(dt_max / dt0)))
    idx = np.arange(0, tt.size, step)
    dt = dt0 * step
    Y = []
    for c in names:
        full = np.asarray(channels[c], dtype=float)
        y = full[sel][idx]
        if not np.all(np.isfinite(y)):
            continue
        y = y - y.mean() if constant else y
        scale = float(np.max(np.abs(y))) if constant else float(np.max(np.abs(full)))
        if scale > 0:
            Y.append(y / scale)
    if not Y:
        return ModeFit(
            source, (t0, t1), np.zeros(0, complex), math.nan, False,
            "no varying channel in the window",
        )  # fmt: skip
    z, s = _pencil(Y, order, constant)
    lam, resid = _poles_to_modes(z, Y, dt, constant)
    return ModeFit(
        source,
        (float(tt[idx[0]]), float(tt[idx[-1]])),
        lam,
        resid,
        True,
        f"{order} poles{' + constant' if constant else ''}, dt = {dt:.3g} s, {idx.size} "
        f"samples, singular values {np.array2string(s[: order + 2] / s[0], precision=3)}",
    )


def fit_modes(
    ts: TimeSeries,
    t0: float,
    t1: float,
    order: int,
    channels: Sequence[str] = CHANNELS_FIT,
    max_samples: int = 400,
    dt_max: float | None = None,
) -> ModeFit:
    """Fit ``order`` damped exponentials plus a constant to a run ``ts`` on ``[t0, t1]`` [s].

    A multi-channel matrix-pencil fit: the channels (each centred and scaled by its largest
    deviation over the window) share their poles; the samples are decimated to at most
    ``max_samples`` (and a spacing of at most ``dt_max`` [s]); the pencil of the stacked
    Hankel matrices, truncated to rank ``order + 1`` by SVD, gives the discrete poles ``z``,
    and ``λ = log(z) / dt``. The pole nearest ``z = 1`` is the constant (the run's limit) and
    is dropped.

    Returns
    -------
    ModeFit
        Eigenvalues [1/s] with ``Im >= 0`` (one per conjugate pair), by decreasing real part.
    """
    chans = {c: np.asarray(ts.channel(c)) for c in channels}
    return _fit(ts.source, ts.t, chans, channels, t0, t1, order, max_samples, dt_max, True)


def fit_response(
    source: str,
    t: np.ndarray,
    channels: Mapping[str, np.ndarray],
    t0: float,
    t1: float,
    order: int,
    max_samples: int = MAX_SAMPLES,
    dt_max: float | None = None,
) -> ModeFit:
    """Fit ``order`` damped exponentials (no constant) to a free response on ``[t0, t1]`` [s].

    As :func:`fit_modes`, for signals that decay to zero (a kicked run minus the undisturbed
    one): the channels (``channels``: name -> samples at times ``t``) are not centred but
    scaled by their largest magnitude over the whole record, and all ``order`` poles are kept.
    """
    names = tuple(channels)
    return _fit(source, t, channels, names, t0, t1, order, max_samples, dt_max, False)


def _mode_groups(ev: np.ndarray) -> list[complex]:
    """One eigenvalue per mode (Im >= 0), by decreasing real part."""
    out = [complex(e) for e in np.asarray(ev) if e.imag >= 0.0]
    out.sort(key=lambda e: -e.real)
    return out


def slow_mode(eigenvalues: np.ndarray) -> complex | None:
    """The rightmost eigenvalue of the slow (lateral/speed) dynamics, one per pair (Im >= 0)."""
    slow = [e for e in _mode_groups(eigenvalues) if abs(e) < SLOW_MODE_LIMIT]
    return slow[0] if slow else None


def dominant_slow_mode(eigenvalues: np.ndarray, separation: float = 1.5) -> complex | None:
    """:func:`slow_mode` if it dominates: every other slow mode decays at least
    ``separation`` times faster (otherwise two slow modes mix in the response and no single
    rate can be read from it)."""
    target = slow_mode(eigenvalues)
    if target is None:
        return None
    others = [
        abs(e.real)
        for e in _mode_groups(eigenvalues)
        if abs(e) < SLOW_MODE_LIMIT and abs(e - target) > 1e-12
    ]
    if others and min(others) < separation * abs(target.real):
        return None
    return target


def generalized_alpha_eigenvalue(lam: complex, h: float, rho_inf: float) -> complex:
    """The eigenvalue that the generalised-α integrator reproduces for a mode ``lam`` [1/s].

    Linear analysis of the Chung-Hulbert scheme (α_m = (2ρ∞ - 1)/(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1),
    γ = 1/2 - α_m + α_f, β = (1 - α_m + α_f)²/4, Exudyn's parameter choice) on the one-degree-
    of-freedom oscillator whose roots are ``lam`` and its conjugate: the principal root z of
    the step's amplification matrix, returned as log(z)/h. A real ``lam`` is the overdamped
    oscillator with roots ``lam`` and ``lam``'s double (an approximation: the actual partner
    root is another mode's).
    """
    lam = complex(lam)
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    g = 0.5 - am + af
    b = 0.25 * (1.0 - am + af) ** 2
    partner = lam.conjugate() if abs(lam.imag) > 0 else 2.0 * lam
    c = -(lam + partner).real
    k = (lam * partner).real
    # state (d, v, a): A1 y_{n+1} = A0 y_n (Newmark updates and the α-weighted balance)
    A1 = np.array(
        [[1.0, 0.0, -b * h * h], [0.0, 1.0, -g * h], [(1 - af) * k, (1 - af) * c, 1 - am]]
    )
    A0 = np.array([[1.0, h, (0.5 - b) * h * h], [0.0, 1.0, (1 - g) * h], [-af * k, -af * c, -am]])
    z = np.linalg.eigvals(np.linalg.solve(A1, A0)).astype(complex)
    s = np.log(z) / h
    return complex(s[int(np.argmin(np.abs(s - lam)))])


# ---------------------------------------------------------------------------------------------
# Where and what to measure
# ---------------------------------------------------------------------------------------------
def kick_pulse(Iz: float) -> Pulse:
    """The standard kick: a yaw-moment half-sine of :data:`KICK_DURATION` s from
    :data:`KICK_START` s with peak ``KICK_YAW_ACCEL * Iz`` [N·m] (``Iz`` [kg m²])."""
    return Pulse(t_start=KICK_START, duration=KICK_DURATION, yaw_moment=KICK_YAW_ACCEL * Iz)


def mode_targets(eigenvalues: np.ndarray, t_from: float) -> list[ModeTarget]:
    """The modes to fit at a turn with these Jacobian eigenvalues, and their fit windows.

    ``dominant_mode``: the rightmost mode; ``lateral_mode``: if that is real, the slowest
    decaying oscillatory mode with |λ| < :data:`LATERAL_MODE_LIMIT`. A target's fit includes
    every mode decaying no faster than 1.5 times it (order: their count, a pair counting 2),
    starts at ``t_from`` + :data:`WINDOW_DECAY` (:data:`WINDOW_DECAY_LATERAL`) over the gap
    in decay rate to the next faster mode, and lasts :data:`WINDOW_TAUS` time constants (a
    growing mode: one e-folding), at most :data:`MAX_WINDOW`; samples resolve the fastest
    included frequency (0.3 / |λ| spacing).
    """
    modes = _mode_groups(eigenvalues)
    if not modes:
        return []
    picks = [("dominant_mode", modes[0])]
    if abs(modes[0].imag) == 0.0:
        osc = [m for m in modes[1:] if abs(m.imag) > 0 and abs(m) < LATERAL_MODE_LIMIT]
        if osc:
            picks.append(("lateral_mode", osc[0]))
    out = []
    for name, lam in picks:
        s = abs(lam.real)
        inc = [m for m in modes if abs(m.real) <= 1.5 * s or m == lam]
        exc = [abs(m.real) for m in modes if m not in inc]
        gap = (min(exc) - s) if exc else 10.0 * s
        decay = WINDOW_DECAY if name == "dominant_mode" else WINDOW_DECAY_LATERAL
        t0 = t_from + decay / max(gap, 1e-6)
        span = (WINDOW_TAUS if lam.real < 0 else 1.0) / max(s, 1e-6)
        t1 = t0 + min(MAX_WINDOW, span)
        order = sum(2 if abs(m.imag) > 0 else 1 for m in inc)
        dt_max = 0.3 / max(max(abs(m) for m in inc), 1e-9)
        out.append(ModeTarget(name, lam, t0, t1, order, dt_max))
    return out


def choose_mode_turns(study: Any, hopf_offset: float = 0.01) -> tuple[ModeTurn, ...]:
    """The turns of the mode check: the middle of every stable steady segment of the diagram
    (role ``"check"``), and on both sides of every steering Hopf point at ``θ_HB ∓
    hopf_offset`` [rad] the equilibrium nearest in speed to the Hopf point (role ``"hopf"``),
    kept when the Jacobian's rightmost real parts have opposite signs there."""
    from .harness import _model, _regions, equilibria_at

    model = _model(study)
    out: list[ModeTurn] = []
    for reg in _regions(study):
        if reg.kind != "steady":
            continue
        th = 0.5 * (reg.lo + reg.hi)
        eqs = [e for e in equilibria_at(study, th, model) if e.segment == reg.label and e.stable]
        if eqs:
            e = eqs[0]
            out.append(ModeTurn(e.segment, th, e.x, e.eigenvalues, e.V, "check"))
    for hb in [sp for sp in study.special_points if sp.kind == "HB"]:
        V_hb = _special_speed(study, hb)
        side = []
        for th in (hb.theta - hopf_offset, hb.theta + hopf_offset):
            eqs = [e for e in equilibria_at(study, th, model) if e.converged]
            if not eqs:
                break
            e = min(eqs, key=lambda q: abs(q.V - V_hb))
            side.append(ModeTurn(e.segment, th, e.x, e.eigenvalues, e.V, "hopf", hb.label))
        if len(side) == 2:
            rates = [float(np.max(t.eigenvalues.real)) for t in side]
            if rates[0] * rates[1] < 0:
                out.extend(side)
    return tuple(out)


def _special_speed(study: Any, sp: Any) -> float:
    """Speed V [m/s] of the branch at a special point (the nearest branch sample)."""
    i = int(getattr(sp, "index", -1))
    x = np.asarray(study.x)
    if not 0 <= i < len(x):
        i = int(np.argmin(np.abs(np.asarray(study.theta) - sp.theta)))
    return float(math.hypot(x[i][0], x[i][1]))


# ---------------------------------------------------------------------------------------------
# The experiment
# ---------------------------------------------------------------------------------------------
def response_length(turn: ModeTurn, pulse: Pulse) -> float:
    """Run length [s] of an experiment: the end of its latest fit window."""
    return max([pulse.t_end + 5.0] + [t.t1 for t in mode_targets(turn.eigenvalues, pulse.t_end)])


def _difference(kicked: TimeSeries, ref: TimeSeries, t_from: float) -> dict[str, np.ndarray]:
    n = min(len(kicked), len(ref))
    t = kicked.t[:n]
    if n and np.max(np.abs(t - ref.t[:n])) > 1e-6:
        raise ValueError("kicked and undisturbed runs are not sampled at the same times")
    sel = t >= t_from
    out = {"t": t[sel]}
    for c in CHANNELS_FIT:
        out[c] = (np.asarray(kicked.channel(c))[:n] - np.asarray(ref.channel(c))[:n])[sel]
    return out


def run_mode_experiment(
    params: Any,
    V0: float,
    thrust: float,
    turn: ModeTurn,
    *,
    multibody: bool = True,
    break_tyres: float | None = None,
    pulse: Pulse | None = None,
) -> ModeExperiment:
    """Kick both models on ``turn`` and return their responses (never raises on a failed run).

    ``params`` is the parameter set (``V0`` [m/s] replaces its trim speed), ``thrust`` [N] the
    reduced model's trim thrust at V0 (the study's). ``break_tyres`` scales the multibody
    model's lateral tyre curves only (a deliberately broken witness). The pulse defaults to
    :func:`kick_pulse`; both models sample every 0.04 s (the multibody step).
    """
    p = params.replace(V0=float(V0))
    pulse = kick_pulse(p.Iz) if pulse is None else pulse
    t_end = response_length(turn, pulse)
    responses: dict[str, dict[str, np.ndarray]] = {}
    solver: dict[str, float] = {}
    status: dict[str, str] = {}
    wall: dict[str, float] = {}
    x0 = np.concatenate([np.asarray(turn.x, dtype=float), np.zeros(3)])
    t0 = time.perf_counter()
    try:
        model = GroundModel(p, thrust=float(thrust))
        runs = [
            simulate_reduced(model, x0, t_end, turn.theta, disturbance=d, sample_period=0.04)
            for d in (pulse, None)
        ]
        status["reduced"] = _status(runs)
        if status["reduced"] == "ok":
            responses["reduced"] = _difference(runs[0], runs[1], pulse.t_end)
    except Exception as exc:  # a failed experiment is a result, not a lost report
        status["reduced"] = f"{type(exc).__name__}: {exc}"
    wall["reduced"] = time.perf_counter() - t0
    if multibody:
        import multibody as mb

        t0 = time.perf_counter()
        q = p
        if break_tyres is not None:
            q = q.replace(tyre_n_kf=q.tyre_n_kf * break_tyres, tyre_m_kf=q.tyre_m_kf * break_tyres)
        tp = TestPoint(V0=float(V0), V_init=float(turn.V), steer_angle=float(turn.theta))
        try:
            runs = [
                mb.simulate(q, tp, t_end, early_stop=False, initial_state=turn.x, disturbance=d)
                for d in (pulse, None)
            ]
            status["multibody"] = _status(runs)
            solver = dict(runs[0].metadata.get("solver", {}))
            if status["multibody"] == "ok":
                responses["multibody"] = _difference(runs[0], runs[1], pulse.t_end)
        except Exception as exc:
            status["multibody"] = f"{type(exc).__name__}: {exc}"
        wall["multibody"] = time.perf_counter() - t0
    return ModeExperiment(turn, pulse, responses, status, wall, solver)


def _status(runs: Sequence[TimeSeries]) -> str:
    bad = [f"{r.status.label}: {r.message}" for r in runs if not r.success]
    return "; ".join(bad) if bad else "ok"


# ---------------------------------------------------------------------------------------------
# The checks
# ---------------------------------------------------------------------------------------------
def _fmt(z: complex | None) -> str:
    if z is None:
        return "not fitted"
    return f"{z.real:.5g}" if z.imag == 0 else f"{z.real:.5g}{z.imag:+.5g}j"


def _nearest(fit: ModeFit, lam: complex) -> complex | None:
    if not fit.ok or fit.eigenvalues.size == 0:
        return None
    z = complex(fit.eigenvalues[int(np.argmin(np.abs(fit.eigenvalues - lam)))])
    return complex(z.real, 0.0) if lam.imag == 0 and abs(z.imag) < 1e-9 else z


def _scaled(z: complex | None, lam: complex, rtol: float) -> float:
    """max(|Δσ| / (rtol |σ|), |Δω| / (rtol |ω|)) (ω only for a complex ``lam``)."""
    if z is None:
        return math.nan
    e = abs(z.real - lam.real) / (rtol * abs(lam.real))
    if lam.imag != 0:
        e = max(e, abs(z.imag - lam.imag) / (rtol * abs(lam.imag)))
    elif abs(z.imag) > 0:
        e = max(e, abs(z.imag) / (rtol * abs(lam.real)))  # a real mode fitted as a pair
    return float(e)


def fit_experiment(exp: ModeExperiment) -> dict[str, dict[str, ModeFit]]:
    """``{target name: {source: ModeFit}}`` for the experiment's responses."""
    out: dict[str, dict[str, ModeFit]] = {}
    for tg in mode_targets(exp.turn.eigenvalues, exp.pulse.t_end):
        out[tg.name] = {}
        for src, resp in exp.responses.items():
            chans = {c: resp[c] for c in CHANNELS_FIT}
            out[tg.name][src] = fit_response(
                src, resp["t"], chans, tg.t0, tg.t1, tg.order, dt_max=tg.dt_max
            )
    return out


def mode_checks(experiments: Sequence[ModeExperiment]) -> list[Check]:
    """The 5 % checks of the rightmost mode at the ``"check"`` turns (module docstring).

    One ``dominant_mode(<segment>, theta=<θ>)`` check per turn: the Jacobian's rightmost
    eigenvalue against the nearest eigenvalue fitted to each model's kick response. The
    lateral oscillation (``lateral_mode`` target, where the rightmost mode is real) is fitted
    and stated in the note, not checked: the issue's check is on the rightmost eigenvalues.
    The integrator bias in the note uses the experiment's multibody step and spectral
    radius.
    """
    from .harness import TOLERANCES, Check

    rtol = TOLERANCES["mode"][0]
    checks: list[Check] = []
    for exp in experiments:
        if exp.turn.role != "check":
            continue
        fits = fit_experiment(exp)
        h = float(exp.solver.get("step", math.nan))
        rho_inf = float(exp.solver.get("spectral_radius", math.nan))
        found: dict[str, dict[str, complex | None]] = {}
        notes = []
        targets = mode_targets(exp.turn.eigenvalues, exp.pulse.t_end)
        for tg in targets:
            lam = tg.eigenvalue
            found[tg.name] = {src: _nearest(f, lam) for src, f in fits[tg.name].items()}
            ga = generalized_alpha_eigenvalue(lam, h, rho_inf) if math.isfinite(h) else None
            errs = ", ".join(
                f"{src} {_fmt(z)} (scaled error {_scaled(z, lam, rtol):.3g})"
                for src, z in found[tg.name].items()
            )
            windows = ", ".join(
                f"{src} {f.window[0]:.4g}-{f.window[1]:.4g} s ({f.message})"
                for src, f in fits[tg.name].items()
            )
            bias = (
                f"; generalised-alpha (h = {h:g} s, rho = {rho_inf:g}) reproduces it as {_fmt(ga)}"
                if ga is not None
                else ""
            )
            notes.append(f"{tg.name} {_fmt(lam)}: fitted {errs}{bias}; windows {windows}")
        lam = targets[0].eigenvalue
        dom = found[targets[0].name]
        er = _scaled(dom.get("reduced"), lam, rtol)
        em = _scaled(dom.get("multibody"), lam, rtol)
        ok = math.isfinite(er) and math.isfinite(em) and er <= 1.0 and em <= 1.0
        failed = "; ".join(f"{s} run: {m}" for s, m in exp.status.items() if m != "ok")
        checks.append(
            Check(
                f"dominant_mode({exp.turn.label})",
                _fmt(lam),
                _fmt(dom.get("reduced")),
                _fmt(dom.get("multibody")),
                rtol,
                rtol,
                0.0,
                "relative",
                er,
                em,
                ok,
                f"rightmost Jacobian eigenvalue [1/s] at the steady turn (V = "
                f"{exp.turn.V:.5g} m/s) vs the nearest one fitted to each model's response to "
                f"a yaw kick ({_pulse_text(exp.pulse)}; kicked minus undisturbed run); scaled "
                f"error = max(|dsigma|/|sigma|, |domega|/|omega|) / {rtol:g}"
                + (f"; FAILED RUNS: {failed}" if failed else "")
                + "; "
                + "; ".join(notes),
            )
        )
    return checks


def _pulse_text(p: Pulse) -> str:
    return f"half-sine {p.yaw_moment:.4g} N m, {p.duration:g} s from t = {p.t_start:g} s" + (
        f", side force {p.side_force:.4g} N" if p.side_force else ""
    )


def hopf_sign_check(study: Any, experiments: Sequence[ModeExperiment]) -> list[Check]:
    """Per steering Hopf point with a turn on each side: the fitted growth rate changes sign
    where continuation says it does.

    ``predicted`` is θ_HB [rad]; ``reduced``/``multibody`` the zero of the line through the
    two fitted rightmost real parts (against θ). Passed when, for both witnesses, the fitted
    rates have the signs of the Jacobian's (negative on the stable side, positive on the
    unstable one) and the zero lies within the bracket width |θ_b - θ_a| of θ_HB (the
    tolerance).
    """
    from .harness import Check

    out: list[Check] = []
    for hb in [sp for sp in study.special_points if sp.kind == "HB"]:
        side = sorted(
            (e for e in experiments if e.turn.role == "hopf" and e.turn.hopf == hb.label),
            key=lambda e: e.turn.theta,
        )
        if len(side) != 2:
            continue
        rates: dict[str, list[float]] = {"reduced": [], "multibody": []}
        predicted_rates = []
        for exp in side:
            tg = mode_targets(exp.turn.eigenvalues, exp.pulse.t_end)[0]
            predicted_rates.append(tg.eigenvalue.real)
            fits = fit_experiment(exp)[tg.name]
            for src in rates:
                z = _nearest(fits[src], tg.eigenvalue) if src in fits else None
                rates[src].append(z.real if z is not None else math.nan)
        th = [e.turn.theta for e in side]
        tol = abs(th[1] - th[0])
        zeros, errs, signs_ok = {}, {}, True
        for src, (s1, s2) in rates.items():
            ok_sign = all(
                math.isfinite(s) and s * sp > 0
                for s, sp in zip((s1, s2), predicted_rates, strict=True)
            )
            signs_ok = signs_ok and ok_sign
            zeros[src] = th[0] - s1 * (th[1] - th[0]) / (s2 - s1) if ok_sign else math.nan
            errs[src] = abs(zeros[src] - hb.theta) / tol if ok_sign else math.nan
        passed = signs_ok and all(e <= 1.0 for e in errs.values())
        text = "; ".join(
            f"{src}: " + ", ".join(f"{s:.4g} at {t:.4g}" for s, t in zip(r, th, strict=True))
            for src, r in rates.items()
        )
        out.append(
            Check(
                f"hopf_sign({hb.label})",
                float(hb.theta),
                zeros["reduced"],
                zeros["multibody"],
                tol,
                0.0,
                tol,
                "rad (theta_l)",
                errs["reduced"],
                errs["multibody"],
                passed,
                f"theta_l where the line through the growth rates fitted to the kick responses "
                f"on either side of {hb.label} crosses 0, against theta_HB; tolerance the "
                f"bracket width; Jacobian rates [1/s]: "
                + ", ".join(f"{s:.4g} at {t:.4g}" for s, t in zip(predicted_rates, th, strict=True))
                + f"; fitted: {text}",
            )
        )
    return out


def run_mode_checks(
    study: Any,
    *,
    map_fn: Callable[..., list[Any]] | None = None,
    break_tyres: float | None = None,
    turns: Sequence[ModeTurn] | None = None,
) -> tuple[list[Check], tuple[ModeExperiment, ...]]:
    """Choose the turns, run the experiments (``map_fn(fn, items)``, e.g. a process pool's
    map, called with argument tuples of :func:`_experiment_job`) and make the checks."""
    turns = choose_mode_turns(study) if turns is None else tuple(turns)
    jobs = [(study.params, float(study.V0), float(study.thrust), t, break_tyres) for t in turns]
    fn = map_fn or (lambda f, items: [f(*it) for it in items])
    exps = tuple(fn(_experiment_job, jobs))
    return [*mode_checks(exps), *hopf_sign_check(study, exps)], exps


def _experiment_job(
    params: Any, V0: float, thrust: float, turn: ModeTurn, break_tyres: float | None
) -> ModeExperiment:
    """Picklable entry point of one experiment (a worker process)."""
    return run_mode_experiment(params, V0, thrust, turn, break_tyres=break_tyres)
