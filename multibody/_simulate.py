"""Settle, trim and run the multibody model; return a :class:`TimeSeries` in reduced-model terms.

A run (:func:`simulate`) has three phases on one assembled system:

1. **Trim at V0.** Start from a hand static estimate (:func:`hand_pose`: moment balance for the
   gear loads, inverted oleo law for the strokes, load/k for the tyre deflections) moving straight
   at V0, with the steering at 0. A speed governor (a PI law on the thrust, a numerical device of
   the trim only) holds the forward speed at V0 until the straight run is steady; the thrust it
   converges to is the multibody model's own straight-run trim thrust F_t(V0).
2. **Initial state.** If V_init = V0 the settled state is the initial state. Otherwise the same
   settling is repeated with the governor holding V_init; its end state (at V_init, its own heave
   and pitch) is the initial state, and its thrust is discarded.
3. **Run.** From that state, with the thrust frozen at F_t(V0), the steering steps from 0 to θ at
   t_step. A pre-step monitor ends the run on a failure (non-finite state, rollover, wheel
   lift-off, standstill) or, once the last ``settle_window`` seconds are steady or periodic
   (``reduced_model.settled``), early.

With ``initial_state`` (a reduced-model state, e.g. a steady turn) phase 2 is replaced by a
second system assembled in that pose (:func:`state_pose`), run with the steering on from t = 0.
A ``disturbance`` (:class:`reduced_model.Pulse`) acts in phase 3 only, as body-fixed loads at
the aircraft CG, on the run's time axis.

Every failure (including a Newton failure that Exudyn raises as an exception) becomes a
:class:`RunStatus` with the data up to that point.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import exudyn as exu
import numpy as np
from scipy.optimize import brentq

from reduced_model import AircraftParameters, Pulse
from reduced_model.simulate import SimulationLimits
from reduced_model.timeseries import RunStatus, TestPoint, TimeSeries, settled

from . import _contact
from ._frames import euler_from_exudyn, steer_to_exudyn
from ._laws import Laws
from ._mass import GEARS, tyre_radius
from ._model import MultibodyModel, Pose

log = logging.getLogger(__name__)

_GEAR_NAMES = {"n": "nose", "ml": "left main", "mr": "right main"}


# ---------------------------------------------------------------------------------------------
# Settings
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SolverSettings:
    """Integrator settings (exudyn_notes §1.10), validated on construction.

    Attributes
    ----------
    step : float
        Fixed step of the generalised-α integrator [s] (Exudyn halves it on Newton failure).
        Default 0.04 s, twice the notes' 0.02 s: measured here, the steady turns of the three
        branch test points moved by at most 2.3e-5 (relative r) and 1e-6 (V) against 0.02 s,
        and the ground-loop transient of a 0.05 rad step at 20 m/s stays within the
        multibody/reduced difference, at half the cost. The wheel-hop modes (ω h ≈ 5) are damped
        by ρ∞ < 1. For limit cycles use 0.01 s and confirm with half of it (notes §4).
    spectral_radius : float
        Generalised-α ρ∞ in [0, 1]: 0.8 damps the wheel-hop modes without touching the 1 Hz
        dynamics.
    newton_rtol, newton_atol : float
        Newton tolerances. The absolute one must not be tiny: at standstill the relative test
        cannot be met (notes §5, item 10).
    contractivity : float
        Modified-Newton Jacobian-update threshold (0.2: 4.3 instead of 6.3 iterations/step).
    sample_period : float
        Output sampling period [s]; a multiple of ``step`` gives evenly spaced samples.
    """

    step: float = 0.04
    spectral_radius: float = 0.8
    newton_rtol: float = 1e-6
    newton_atol: float = 1e-4
    contractivity: float = 0.2
    sample_period: float = 0.04

    def __post_init__(self) -> None:
        checks = {
            "step": (self.step, 0.0, 0.1),
            "spectral_radius": (self.spectral_radius, 0.0, 1.0),
            "newton_rtol": (self.newton_rtol, 0.0, 1e-2),
            "newton_atol": (self.newton_atol, 0.0, 1.0),
            "contractivity": (self.contractivity, 0.0, 1.0),
            "sample_period": (self.sample_period, 0.0, 10.0),
        }
        for name, (value, lo, hi) in checks.items():
            if not (math.isfinite(value) and lo < value <= hi):
                raise ValueError(f"SolverSettings.{name} = {value!r}: allowed range ({lo}, {hi}]")
        if self.sample_period < self.step * (1.0 - 1e-9):
            raise ValueError(
                f"SolverSettings.sample_period = {self.sample_period!r} must be >= step = "
                f"{self.step!r}"
            )

    def exudyn(self, t_end: float) -> Any:
        """Exudyn SimulationSettings for a run from 0 to ``t_end``."""
        ss = exu.SimulationSettings()
        ti = ss.timeIntegration
        ti.endTime = float(t_end)
        ti.numberOfSteps = max(1, round(t_end / self.step))
        ti.generalizedAlpha.spectralRadius = self.spectral_radius
        ti.newton.useModifiedNewton = True
        ti.newton.modifiedNewtonContractivity = self.contractivity
        ti.newton.relativeTolerance = self.newton_rtol
        ti.newton.absoluteTolerance = self.newton_atol
        ti.verboseMode = 0
        ss.solution.file.write = False
        ss.solution.sensors.writePeriod = self.sample_period
        ss.show.computationTime = False
        ss.show.statistics = False
        return ss


@dataclass(frozen=True)
class TrimSettings:
    """Settling of the straight run with the thrust governor (phase 1/2 of :func:`simulate`).

    Attributes
    ----------
    governor_omega : float
        Bandwidth of the PI speed governor [rad/s]; the gains are 2 M ω (proportional, N s/m) and
        M ω² (integral, N/m), a critically damped speed loop of about 1/ω seconds.
    duration : float
        Length of one settling pass [s].
    max_passes : int
        Passes before the trim is declared not converged.
    speed_rtol : float
        Convergence: over the last quarter of a pass, |u - V_target| / V_target and the
        relative thrust spread must both be below this.
    """

    governor_omega: float = 1.0
    duration: float = 30.0
    max_passes: int = 4
    speed_rtol: float = 1e-7

    def __post_init__(self) -> None:
        for name, lo in (("governor_omega", 0.0), ("duration", 0.0), ("speed_rtol", 0.0)):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > lo):
                raise ValueError(f"TrimSettings.{name} = {value!r}: allowed range ({lo}, inf)")
        if self.max_passes < 1:
            raise ValueError(f"TrimSettings.max_passes = {self.max_passes!r}: must be >= 1")


# ---------------------------------------------------------------------------------------------
# Hand static estimate
# ---------------------------------------------------------------------------------------------
def hand_pose(params: AircraftParameters, V: float) -> Pose:
    """Static straight-run estimate at speed V [m/s] (the settling corrects what it neglects).

    Gear loads from the pitch-moment balance of weight minus lift at α = 0 (pitching moment and
    thrust moment neglected), strokes from the oleo law at rest, tyre deflections load/k; height
    and pitch from the nose and main deflection equations (model_spec §3.4, small angles).
    """
    p = params
    laws = Laws(p)
    _, _, Fz, _, _, _ = laws.airframe(V, 0.0, 0.0, 0.0, 0.0, 0.0)
    W = p.mass * p.g + Fz  # Fz < 0 is lift (z down)
    span = p.a_n + p.a_m
    P = {"n": W * p.a_m / span, "ml": 0.5 * W * p.a_n / span, "mr": 0.5 * W * p.a_n / span}
    strokes = []
    deflection = {}
    for g in GEARS:
        gl = laws.gear(g)
        gear = "n" if g == "n" else "m"
        s_max = getattr(p, f"s_max_{gear}")
        column = getattr(p, f"V_gas_{gear}") / getattr(p, f"A_a_{gear}")  # > s_max (validated)
        k = getattr(p, f"k_z{gear}")
        # Bracket beyond both stops (the stop penalties make the static oleo force monotone),
        # but short of the gas column length where the air law is singular.
        hi = s_max + 0.5 * (column - s_max)
        strokes.append(brentq(lambda s, gl=gl, g=g: gl.oleo(s, 0.0, 0.0) - P[g], -0.5 * s_max, hi))
        deflection[g] = P[g] / k
    s_n, s_m = strokes[0], strokes[1]
    # h + a_n θ = R_n - δ_n + z_n0 - s_n ;  h - a_m θ = R_m - δ_m + z_m0 - s_m
    rn = p.R_n - deflection["n"] + p.z_n0 - s_n
    rm = p.R_m - deflection["ml"] + p.z_m0 - s_m
    theta = (rn - rm) / span
    height = rm + p.a_m * theta
    return Pose(height=height, theta=theta, strokes=(strokes[0], strokes[1], strokes[2]), u=V)


# ---------------------------------------------------------------------------------------------
# Running phases on one system
# ---------------------------------------------------------------------------------------------
@dataclass
class _Phase:
    """Mutable state of a phase, shared with the pre-step function."""

    kind: str  # "settle" or "run"
    target: float = 0.0
    integral: float = 0.0
    feedforward: float = 0.0
    kp: float = 0.0
    ki: float = 0.0
    thrust: float = 0.0
    history: list[tuple[float, float, float]] = field(default_factory=list)
    next_check: float = 0.0
    next_settle_check: float = 0.0
    status: RunStatus = RunStatus.COMPLETED
    message: str = ""
    stopped_settled: bool = False
    airborne_since: dict[str, float] = field(default_factory=dict)


class _Runner:
    """Drives one :class:`MultibodyModel` through settle and run phases."""

    def __init__(
        self,
        model: MultibodyModel,
        test_point: TestPoint,
        solver: SolverSettings,
        limits: SimulationLimits,
        *,
        check_interval: float,
        early_stop: bool,
        settle_window: float,
        settle_check_interval: float,
    ) -> None:
        self.model = model
        self.test_point = test_point
        self.solver = solver
        self.limits = limits
        self.check_interval = check_interval
        self.early_stop = early_stop
        self.settle_window = settle_window
        self.settle_check_interval = settle_check_interval
        # the last scheduled input (steering step or end of a pulse) before the settled test
        dist = model.disturbance
        self.t_quiet = max(test_point.t_step, dist.pulse.t_end if dist is not None else -math.inf)
        mbs = model._mbs
        self.mbs = mbs
        initial = exu.ConfigurationType.Initial
        self.q_ref = np.array(mbs.systemData.GetODE2Coordinates(configuration=initial))
        self.qt_ref = np.array(mbs.systemData.GetODE2Coordinates_t(configuration=initial))
        self.pose_speed = test_point.V0  # build_model's reference pose moves at V0
        self.phase = _Phase("settle")
        mbs.SetPreStepUserFunction(self._pre_step)
        self.steps = 0
        self.wall = 0.0
        self.settle_time = 0.0

    # -- state handling ---------------------------------------------------------------------
    def set_initial(self, q: np.ndarray, qt: np.ndarray) -> None:
        sd = self.mbs.systemData
        sd.SetODE2Coordinates(list(q), configuration=exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(list(qt), configuration=exu.ConfigurationType.Initial)

    def current(self) -> tuple[np.ndarray, np.ndarray]:
        sd = self.mbs.systemData
        return np.array(sd.GetODE2Coordinates()), np.array(sd.GetODE2Coordinates_t())

    def shift_horizontal(self, q: np.ndarray) -> np.ndarray:
        """Translate all bodies so the CG is above the ground origin (the runway is uniform)."""
        pos = np.array(self.mbs.GetSensorValues(self.model._s_pos))
        q = q.copy()
        for node in self.model._position_nodes():
            i = self.mbs.GetNodeODE2Index(node)
            q[i] -= pos[0]
            q[i + 1] -= pos[1]
        return q

    # -- the pre-step monitor ----------------------------------------------------------------
    def _pre_step(self, mbs: Any, t: float) -> bool:
        ph = self.phase
        self.steps += 1
        if ph.kind == "settle":
            u = mbs.GetSensorValues(self.model._s_vel)[0]
            err = ph.target - u
            ph.integral += err * self.solver.step
            ph.thrust = ph.feedforward + ph.kp * err + ph.ki * ph.integral
            self.model.set_thrust(ph.thrust)
            ph.history.append((t, u, ph.thrust))
            return True
        if t < ph.next_check:
            return True
        ph.next_check = t + self.check_interval
        try:
            return self._monitor(mbs, t)
        except Exception as exc:  # an exception must not escape into Exudyn's C++ loop
            ph.status = RunStatus.DIVERGED
            ph.message = f"monitor failed at t = {t:.6g} s: {type(exc).__name__}: {exc}"
            log.debug("monitor exception", exc_info=True)
            return False

    def _monitor(self, mbs: Any, t: float) -> bool:
        ph = self.phase
        m = self.model
        vel = mbs.GetSensorValues(m._s_vel)
        omega = mbs.GetSensorValues(m._s_omega)
        if not (np.all(np.isfinite(vel)) and np.all(np.isfinite(omega))):
            ph.status, ph.message = RunStatus.DIVERGED, f"non-finite state at t = {t:.6g} s"
            return False
        A = np.reshape(mbs.GetSensorValues(m._s_rot), (3, 3))
        phi, _, _ = euler_from_exudyn(A)
        lim = self.limits
        if abs(phi) > lim.roll_limit:
            ph.status = RunStatus.ROLLOVER
            ph.message = f"|phi| = {abs(phi):.4g} rad > {lim.roll_limit:g} rad at t = {t:.6g} s"
            return False
        speed = math.hypot(vel[0], vel[1])
        if speed < lim.stop_speed:
            ph.status = RunStatus.STOPPED
            ph.message = f"speed {speed:.4g} m/s < {lim.stop_speed:g} m/s at t = {t:.6g} s"
            return False
        if speed > lim.speed_limit:
            ph.status = RunStatus.DIVERGED
            ph.message = f"speed {speed:.4g} m/s > {lim.speed_limit:g} m/s at t = {t:.6g} s"
            return False
        for g in GEARS:
            args = [mbs.GetSensorValues(s) for s in m._s_tyre[g]]
            a = m.steering.exudyn_angle(t) if g == "n" else 0.0
            c = _contact.contact(math, *args, tyre_radius(m.params, g), math.cos(a), math.sin(a))
            load = m.laws.gear(g).vertical(c.delta, c.delta_rate)
            if load >= lim.liftoff_load:
                ph.airborne_since.pop(g, None)
                continue
            since = ph.airborne_since.setdefault(g, t)
            if t - since >= lim.liftoff_time:
                ph.status = RunStatus.LIFTOFF
                ph.message = (
                    f"{_GEAR_NAMES[g]} tyre off the ground (load < {lim.liftoff_load:g} N) from "
                    f"t = {since:.6g} s to {t:.6g} s"
                )
                return False
        if self.early_stop and t >= ph.next_settle_check:
            ph.next_settle_check = t + self.settle_check_interval
            if t >= self.t_quiet + self.settle_window:
                ts = self.timeseries(RunStatus.COMPLETED, "")
                if settled(ts, self.settle_window):
                    ph.stopped_settled = True
                    return False
        return True

    # -- phases -------------------------------------------------------------------------------
    def solve(self, t_end: float) -> tuple[bool, str]:
        ss = self.solver.exudyn(t_end)
        t0 = time.perf_counter()
        console = exu.config.printToConsole
        exu.config.printToConsole = False  # library code does not print (Exudyn's failure banner)
        try:
            self.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        except Exception as exc:  # Exudyn raises SolverError (or an internal error)
            log.debug("solver exception: %s", exc)
            return False, f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        finally:
            exu.config.printToConsole = console
            self.wall += time.perf_counter() - t0
        return True, ""

    def settle(self, V: float, trim: TrimSettings) -> tuple[float, bool, str]:
        """Governor-held straight run at V from the reference pose; returns (thrust, ok, msg)."""
        p = self.model.params
        self.model.steering.set(0.0, 0.0)
        self.set_initial(self.q_ref, self.qt_ref * (V / self.pose_speed))
        Fx, _, Fz, _, _, _ = self.model.laws.airframe(V, 0.0, 0.0, 0.0, 0.0, 0.0)
        ff = -Fx + p.mu * (p.mass * p.g + Fz)
        w = trim.governor_omega
        ph = _Phase(
            "settle", target=V, feedforward=ff, kp=2.0 * p.mass * w, ki=p.mass * w * w, thrust=ff
        )
        self.phase = ph
        self.model.set_thrust(ff)
        for k in range(trim.max_passes):
            ph.history.clear()
            ok, msg = self.solve(trim.duration)
            self.settle_time += trim.duration
            if not ok:
                return ph.thrust, False, f"settling at {V:g} m/s failed: {msg}"
            h = np.array(ph.history)
            tail = h[h[:, 0] >= h[-1, 0] - 0.25 * trim.duration]
            speed_err = float(np.max(np.abs(tail[:, 1] - V))) / V
            thrust_spread = float(np.ptp(tail[:, 2])) / max(abs(float(tail[-1, 2])), 1.0)
            log.debug(
                "settle %g m/s pass %d: speed err %.3g, thrust spread %.3g",
                V,
                k,
                speed_err,
                thrust_spread,
            )
            if speed_err < trim.speed_rtol and thrust_spread < trim.speed_rtol:
                return ph.thrust, True, ""
            q, qt = self.current()
            self.set_initial(self.shift_horizontal(q), qt)
        return (
            ph.thrust,
            False,
            (
                f"settling at {V:g} m/s not converged after {trim.max_passes} passes of "
                f"{trim.duration:g} s (speed error {speed_err:.3g}, "
                f"thrust spread {thrust_spread:.3g})"
            ),
        )

    # -- output ---------------------------------------------------------------------------------
    def timeseries(
        self, status: RunStatus, message: str, metadata: dict[str, Any] | None = None
    ) -> TimeSeries:
        """The recorded run as a TimeSeries (reduced-model channels and frame)."""
        return recorded_timeseries(self.model, status, message, metadata or {}, dict(self.work()))

    def work(self) -> dict[str, float]:
        return {"steps": float(self.steps), "wall_time": self.wall}


def recorded_timeseries(
    model: MultibodyModel,
    status: RunStatus,
    message: str,
    metadata: dict[str, Any],
    work: dict[str, float],
) -> TimeSeries:
    """Map the stored sensor data of the last solve to the reduced model's channels."""
    mbs = model._mbs
    pos = np.asarray(mbs.GetSensorStoredData(model._s_pos))
    n = pos.shape[0]
    vel = np.asarray(mbs.GetSensorStoredData(model._s_vel))[:n]
    omg = np.asarray(mbs.GetSensorStoredData(model._s_omega))[:n]
    rot = np.asarray(mbs.GetSensorStoredData(model._s_rot))[:n]
    t = pos[:, 0]
    # Exudyn stores a sample at the start and possibly a repeated one at the end: keep increasing t.
    keep = np.concatenate([[True], np.diff(t) > 0]) if n else np.zeros(0, bool)
    u, v, w = vel[:, 1], -vel[:, 2], -vel[:, 3]
    p_, q_, r = omg[:, 1], -omg[:, 2], -omg[:, 3]
    phi, theta, psi = euler_from_exudyn(rot[:, 1:].reshape(-1, 3, 3))
    ch: dict[str, np.ndarray] = {
        "V": np.hypot(u, v),
        "u": u,
        "v": v,
        "r": r,
        "beta": np.arctan2(v, u),
        "psi": np.unwrap(psi) if n else psi,
        "X": pos[:, 1],
        "Y": -pos[:, 2],
        "phi": phi,
        "theta": theta,
        "w": w,
        "p": p_,
        "q": q_,
        "Z": -pos[:, 3],
    }
    steer = model.steering
    for g in GEARS:
        dist = np.asarray(mbs.GetSensorStoredData(model._s_oleo[g]))[:n, 1]
        ch[f"s_{g}"] = model._strut_length[g] - dist
        args = [np.asarray(mbs.GetSensorStoredData(s))[:n, 1:].T for s in model._s_tyre[g]]
        a = np.where(steer.on(t), steer_to_exudyn(steer.angle), 0.0) if g == "n" else 0.0
        c = _contact.contact(np, *args, tyre_radius(model.params, g), np.cos(a), np.sin(a))
        ch[f"P_{g}"] = np.asarray(model.laws.gear(g).vertical(c.delta, c.delta_rate), dtype=float)
        ch[f"slip_{g}"] = np.arctan2(c.v_lat, c.v_long)
    ch["steer"] = np.where(steer.on(t), steer.angle, 0.0)
    return TimeSeries(
        t=t[keep],
        channels={k: a[keep] for k, a in ch.items()},
        status=status,
        message=message,
        source="multibody",
        metadata=metadata,
        work=work,
    )


# ---------------------------------------------------------------------------------------------
# Public entry points
# ---------------------------------------------------------------------------------------------
def reduced_state(ts: TimeSeries, index: int = -2) -> np.ndarray:
    """The reduced model's 12-state vector (``REDUCED_STATES`` order) at one sample of a run.

    For seeding ``GroundModel.equilibrium`` from a multibody end state. The default index -2
    skips Exudyn's possibly partial last sample (exudyn_notes §5, item 11).
    """
    from reduced_model.model import REDUCED_STATES

    names = {"Z_g": "Z"}  # the one state whose channel name differs
    return np.array([float(ts.channel(names.get(n, n))[index]) for n in REDUCED_STATES])


def state_pose(x: np.ndarray) -> Pose:
    """The :class:`Pose` of a reduced-model state (12 reduced states, or all 15).

    Raises ValueError for a wrong length or a non-finite entry.
    """
    from reduced_model.model import REDUCED_STATES, state_index

    x = np.asarray(x, dtype=float).reshape(-1)
    n = len(REDUCED_STATES)
    if x.size not in (n, n + 3) or not np.all(np.isfinite(x)):
        raise ValueError(f"initial_state must hold {n} or {n + 3} finite values, got {x.size}")
    full = np.concatenate([x, np.zeros(3)]) if x.size == n else x

    def get(name: str) -> float:
        return float(full[state_index(name, full=True)])

    return Pose(
        height=-get("Z_g"),
        theta=get("theta"),
        strokes=(get("s_n"), get("s_ml"), get("s_mr")),
        u=get("u"),
        v=get("v"),
        w=get("w"),
        p=get("p"),
        q=get("q"),
        r=get("r"),
        phi=get("phi"),
        psi=get("psi"),
        X=get("X_g"),
        Y=get("Y_g"),
    )


def build_model(
    params: AircraftParameters,
    test_point: TestPoint,
    *,
    symbolic: bool | str | Iterable[str] = "auto",
    disturbance: Pulse | None = None,
) -> MultibodyModel:
    """Assemble the Exudyn model in the hand static estimate of the straight run at ``V0``.

    Parameters
    ----------
    params : AircraftParameters
        The aircraft (``m_piston_n``, ``m_piston_m`` set the unsprung masses).
    test_point : TestPoint
        Its ``V0`` sets the reference pose; the steering schedule is stored on the model.
    symbolic : bool, "auto" or iterable of {"oleo", "aero", "tyre"}
        Which user functions are recorded as Exudyn symbolic (C++) expressions instead of
        calling Python (same laws and trajectories, see ``multibody._symbolic``; the oleo needs
        ``mu_c = 0``). ``"auto"`` (default): the oleo only, the one measured faster.
    disturbance : Pulse, optional
        A load pulse, applied as body-fixed loads on the fuselage at the aircraft CG (only in
        the run phase, on the run's time axis).

    Returns
    -------
    MultibodyModel
        The assembled system (not yet settled; :func:`simulate` settles and runs it).
    """
    if not isinstance(params, AircraftParameters):
        raise TypeError(f"params must be AircraftParameters, got {type(params).__name__}")
    if not isinstance(test_point, TestPoint):
        raise TypeError(f"test_point must be a TestPoint, got {type(test_point).__name__}")
    model = MultibodyModel(
        params, hand_pose(params, test_point.V0), symbolic=symbolic, disturbance=disturbance
    )
    model.steering.set(test_point.steer_angle, test_point.t_step)
    return model


def simulate(
    params: AircraftParameters,
    test_point: TestPoint,
    t_end: float = 400.0,
    *,
    solver: SolverSettings | None = None,
    trim: TrimSettings | None = None,
    limits: SimulationLimits | None = None,
    check_interval: float = 0.1,
    early_stop: bool = True,
    settle_window: float = 50.0,
    settle_check_interval: float = 10.0,
    symbolic: bool | str | Iterable[str] = "auto",
    progress: Callable[[str], None] | None = None,
    disturbance: Pulse | None = None,
    initial_state: np.ndarray | None = None,
) -> TimeSeries:
    """Run one test point on the multibody model (see the module docstring for the phases).

    Parameters
    ----------
    params : AircraftParameters
        The aircraft. ``params.V0`` and ``params.steer_angle`` are not used: the test point sets
        the trim speed and the steering.
    test_point : TestPoint
        V0 (thrust trim), V_init (initial straight speed), steering angle and step time.
    t_end : float
        End time of the run [s] (t = 0 is the start of the run, after settling).
    solver, trim : optional
        Integrator settings and trim settling (defaults: the classes' defaults).
    limits : SimulationLimits, optional
        Failure thresholds, the reduced model's own class and defaults (lift-off, roll, stop).
    symbolic : bool, "auto" or iterable of str
        User functions recorded as C++ expressions (see :func:`build_model`).
    check_interval : float
        Period of the failure monitor [s].
    early_stop : bool
        Stop once the last ``settle_window`` seconds are steady or periodic
        (``reduced_model.settled``), checked every ``settle_check_interval`` seconds.
    progress : callable, optional
        Called with a short text after each phase.
    disturbance : Pulse, optional
        A body-axis load pulse (side force, yaw moment) on the run's time axis: the same
        object and semantics as ``reduced_model.simulate.simulate``'s. It acts in the run
        phase only, as body-fixed loads on the fuselage at the aircraft CG.
    initial_state : array, shape (12,) or (15,), optional
        Start the run from this reduced-model state (``REDUCED_STATES`` order, optionally
        followed by ψ, X_g, Y_g), e.g. a reduced steady turn, instead of the straight run at
        ``V_init``: phase 1 still trims the thrust F_t(V0) on the straight run, then a second
        system is assembled in that pose (:func:`state_pose`: attitude, height, strokes, body
        velocities and rates of all five bodies) and run with the steering at
        ``test_point.steer_angle`` from t = 0 (``V_init`` and ``t_step`` are not used). The
        tyre deflections follow from the geometry; a state that is an equilibrium of the
        reduced model is one of the multibody model to within the models' difference, from
        which the run drifts along the slow modes (a perturbation experiment subtracts an
        undisturbed run from the same start).

    Returns
    -------
    TimeSeries
        ``source="multibody"``; channels in the reduced model's frame. ``status`` is COMPLETED
        (also after an early stop; ``metadata["stopped_settled"]`` says so), or the failure with
        the data up to it. ``metadata["thrust"]`` is the trimmed thrust [N]. Work counters:
        ``steps`` (pre-step calls), ``wall_time`` [s].
    """
    if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end > 0.0):
        raise ValueError(f"t_end = {t_end!r}: allowed range (0, inf) s")
    if not (math.isfinite(settle_window) and settle_window > 0.0):
        raise ValueError(f"settle_window = {settle_window!r}: allowed range (0, inf) s")
    pose = None if initial_state is None else state_pose(initial_state)
    solver = solver or SolverSettings()
    trim = trim or TrimSettings()
    limits = limits or SimulationLimits()
    wall0 = time.perf_counter()
    model = build_model(
        params, test_point, symbolic=symbolic, disturbance=None if pose is not None else disturbance
    )

    def new_runner(m: Any) -> _Runner:
        return _Runner(
            m,
            test_point,
            solver,
            limits,
            check_interval=check_interval,
            early_stop=early_stop,
            settle_window=settle_window,
            settle_check_interval=settle_check_interval,
        )

    runner = new_runner(model)
    meta: dict[str, Any] = {
        "test_point": {
            "V0": test_point.V0,
            "V_init": test_point.V_init,
            "steer_angle": test_point.steer_angle,
            "t_step": test_point.t_step,
            "label": test_point.label,
        },
        "params": params.to_dict(),
        "solver": {k: getattr(solver, k) for k in solver.__dataclass_fields__},
        "model": "exudyn",
        "disturbance": None if disturbance is None else disturbance.to_dict(),
        "initial_state": None if initial_state is None else [float(v) for v in initial_state],
    }
    steer, t_step = test_point.steer_angle, test_point.t_step

    thrust, ok, msg = runner.settle(test_point.V0, trim)
    meta["thrust"] = thrust
    meta["symbolic"] = sorted(model.symbolic)
    if progress:
        progress(f"trimmed thrust {thrust:.6g} N at V0 = {test_point.V0:g} m/s")
    if ok and pose is None and test_point.V_init != test_point.V0:
        _, ok, msg = runner.settle(test_point.V_init, trim)
    if not ok:
        return runner.timeseries(RunStatus.SOLVER_FAILED, msg, meta)
    if pose is None:
        q, qt = runner.current()
        runner.set_initial(runner.shift_horizontal(q), qt)
    else:
        # A second system assembled in the given pose; it inherits the trimmed thrust.
        settle_time, wall = runner.settle_time, runner.wall
        model = MultibodyModel(params, pose, symbolic=symbolic, disturbance=disturbance)
        runner = new_runner(model)
        runner.settle_time, runner.wall = settle_time, wall
        t_step = -1.0  # steering on from the first step (the switch is t > t_step)
        runner.t_quiet = disturbance.t_end if disturbance is not None else 0.0

    model.steering.set(steer, t_step)
    model.set_thrust(thrust)
    if model.disturbance is not None:
        model.disturbance.armed = True
    runner.phase = _Phase("run")
    ok, msg = runner.solve(t_end)
    ph = runner.phase
    meta["stopped_settled"] = ph.stopped_settled
    meta["settle_time"] = runner.settle_time
    meta["total_wall_time"] = time.perf_counter() - wall0
    if not ok:
        status, message = RunStatus.SOLVER_FAILED, msg
    elif ph.status is not RunStatus.COMPLETED:
        status, message = ph.status, ph.message
    elif ph.stopped_settled:
        status, message = RunStatus.COMPLETED, "stopped early: steady or periodic"
    else:
        status, message = RunStatus.COMPLETED, ""
    if progress:
        progress(f"run finished: {status.label} {message}")
    return runner.timeseries(status, message, meta)
