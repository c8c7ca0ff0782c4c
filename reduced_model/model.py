"""The reduced nonlinear ground model of the UAV (model_spec §1–§5): right-hand side, exact
Jacobian, derived outputs, straight-run trim, equilibria, and the vector field handed to the
continuation engine.

State layout (the only place it is defined; use :func:`state_index` elsewhere)
-------------------------------------------------------------------------------
Reduced system, 12 states, for continuation (``REDUCED_STATES``)::

    u, v, w     CG velocity in body axes [m/s] (x forward, y right, z down)
    p, q, r     body rates [rad/s]
    phi, theta  roll and pitch [rad] (3-2-1 Euler angles)
    Z_g         CG position along the downward ground axis [m] (-height above the runway)
    s_n, s_ml, s_mr   strut strokes, nose / left main / right main [m], positive in compression

Full system, 15 states, for time runs (``FULL_STATES``): the reduced states followed by the
cyclic ones ``psi`` (heading [rad]), ``X_g``, ``Y_g`` (ground track [m]). The right-hand side of
the first 12 components never depends on the last three.

Physics (model_spec §3): exact contact geometry (§3.4), massless-wheel strokes from the series
balance F_s(s, ṡ) = P (§3.5), the laws of :mod:`reduced_model.laws`, exact gear forces (§3.8),
aerodynamics, fin, tail, chute and thrust (§3.9–§3.11), rigid body (§3.1–§3.2). The thrust is
constant, fixed by the straight-run trim at ``params.V0`` (§5.2) unless given explicitly.

Derivatives are exact to round-off: the compiled kernel is type generic and differentiated by
complex steps (``f(x + i h e_j)``, h = 1e-20).

Known limitation (a property of the spec's law, kept on purpose): the orifice term
``c_o ṡ|ṡ|`` is C¹ but not C² at ṡ = 0, i.e. at every equilibrium. The Jacobian is exact and
continuous; central differences converge there only at O(h); second and third derivatives
(normal-form coefficients such as l1) have a strut contribution that is not defined in the
classical sense. At the default Hopf point the critical eigenvector's stroke-rate content is
below 4e-3 of its u component, and l1 is insensitive to the smoothing widths.
"""

from __future__ import annotations

import logging
import math
from collections import OrderedDict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _kernels as _k
from .parameters import AircraftParameters, ParameterError, default_parameters

__all__ = [
    "FULL_STATES",
    "OUTPUT_NAMES",
    "REDUCED_STATES",
    "EquilibriumResult",
    "GroundModel",
    "TrimError",
    "TrimResult",
    "VectorField",
    "mirror_state",
    "state_index",
]

log = logging.getLogger(__name__)

REDUCED_STATES: tuple[str, ...] = (
    "u", "v", "w", "p", "q", "r", "phi", "theta", "Z_g", "s_n", "s_ml", "s_mr",
)  # fmt: skip
"""Names of the 12 reduced states, in vector order."""
FULL_STATES: tuple[str, ...] = (*REDUCED_STATES, "psi", "X_g", "Y_g")
"""Names of the 15 full states: the reduced ones, then heading and ground track."""

_GEARS = ("n", "ml", "mr")
OUTPUT_NAMES: tuple[str, ...] = (
    *(f"{q}_{g}" for q in ("P", "slip", "slip_eff", "fx", "fy", "vx", "vy", "sdot", "delta")
      for g in _GEARS),
    "V", "beta", "yaw_rate", "psi_dot", "turn_radius", "alpha", "beta_aero", "P_r", "lift", "drag",
    "thrust",
)  # fmt: skip
"""Derived quantities available from :meth:`GroundModel.outputs` (plus every state name).

``P_*`` tyre loads [N]; ``slip_*`` tyre slip angles atan2(v_y, v_x) of the contact point in wheel
axes [rad], in (-π, π]; ``slip_eff_*`` the reflected slip fed to the lateral law [rad];
``fx_*``, ``fy_*`` rolling and lateral tyre forces on the wheel along its own axes [N];
``vx_*``, ``vy_*`` contact-point velocity in wheel axes [m/s]; ``sdot_*`` stroke rates [m/s];
``delta_*`` tyre deflections [m]; ``V = sqrt(u² + v²)`` [m/s]; ``beta = atan2(v, u)`` [rad];
``yaw_rate`` (alias ``psi_dot``) the heading rate ψ̇ [rad/s]; ``turn_radius = V/|ψ̇|`` [m]
(inf when ψ̇ = 0); ``alpha``, ``beta_aero`` aerodynamic angles [rad]; ``P_r`` fin side force
[N]; ``lift``, ``drag`` [N]; ``thrust`` [N].
"""

# Fields that cannot change the symmetric straight-run trim (lateral-only terms): when they are
# free in a vector field the thrust is not re-trimmed. Every other field re-trims.
_TRIM_INDEPENDENT = frozenset(
    {
        "steer_angle", "rudder_area", "a_v", "eta_v", "l_r", "z_r", "k_r",
        "C_Yb", "C_lb", "C_lp", "C_lr", "C_nb", "C_nr",
        *(f"tyre_{g}_{c}" for g in "nm"
          for c in ("c2", "c1", "d2", "d1", "d0", "kf", "kb", "nd", "floor")),
    }
)  # fmt: skip

_RESIDUAL_TOL = 1e-10


def state_index(name: str, full: bool = False) -> int:
    """Index of state ``name`` in the reduced (or, with ``full``, the full) state vector."""
    names = FULL_STATES if full else REDUCED_STATES
    try:
        return names.index(name)
    except ValueError:
        raise ValueError(f"unknown state {name!r}; states are {names}") from None


def mirror_state(x: np.ndarray) -> np.ndarray:
    """Mirror map S of model_spec §5.4: (v, p, r, φ [, ψ, Y_g]) -> -(.), s_ml <-> s_mr.

    Works for reduced (..., 12) and full (..., 15) states; ``f(S x; -θ_l) = S f(x; θ_l)``.
    """
    y = np.array(x, dtype=float, copy=True)
    for i in (1, 3, 5, 6):
        y[..., i] = -y[..., i]
    y[..., 10], y[..., 11] = x[..., 11], x[..., 10]
    if y.shape[-1] == len(FULL_STATES):
        y[..., 12] = -y[..., 12]
        y[..., 14] = -y[..., 14]
    return y


def _frozen(a: Any) -> np.ndarray:
    arr = np.array(a, dtype=float if np.isrealobj(a) else complex, copy=True)
    arr.setflags(write=False)
    return arr


class TrimError(ValueError):
    """No straight-run trim exists at the requested speed (the message names the speed)."""

    def __init__(self, V0: float, reason: str) -> None:
        self.V0 = float(V0)
        self.reason = reason
        super().__init__(f"no straight-run trim at V0 = {V0:g} m/s: {reason}")


@dataclass(frozen=True)
class TrimResult:
    """Straight-run trim (model_spec §5.2): θ_l = 0, sqrt(u² + v²) = V0, all rates zero.

    Attributes
    ----------
    V0 : float
        Speed [m/s].
    x : ndarray (12,)
        Reduced equilibrium state (v = p = r = φ = 0, s_ml = s_mr).
    thrust : float
        Thrust F_t [N] holding V0.
    loads : ndarray (3,)
        Tyre loads P_n, P_ml, P_mr [N].
    strokes : ndarray (3,)
        Strokes s_n, s_ml, s_mr [m].
    theta0 : float
        Pitch attitude [rad].
    residual_norm : float
        Euclidean norm of the 12 right-hand-side components at the solution (SI units).
    converged : bool
    iterations : int
        Newton iterations (the work counter).
    status : str
        Always ``"converged"``: a failed trim raises :class:`TrimError` instead.
    """

    V0: float
    x: np.ndarray
    thrust: float
    loads: np.ndarray
    strokes: np.ndarray
    theta0: float
    residual_norm: float
    converged: bool
    iterations: int
    status: str = "converged"

    def __post_init__(self) -> None:
        for name in ("x", "loads", "strokes"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        """Plain-type mapping (lists for arrays)."""
        return {
            "V0": self.V0,
            "x": dict(zip(REDUCED_STATES, self.x.tolist(), strict=True)),
            "thrust": self.thrust,
            "loads": self.loads.tolist(),
            "strokes": self.strokes.tolist(),
            "theta0": self.theta0,
            "residual_norm": self.residual_norm,
            "converged": self.converged,
            "iterations": self.iterations,
            "status": self.status,
        }


@dataclass(frozen=True)
class EquilibriumResult:
    """Newton solution of f_red(x) = 0 at given parameters and thrust.

    ``status`` is ``"converged"`` or ``"failed"`` (then ``message`` says why); ``eigenvalues``
    are those of the 12x12 Jacobian at ``x`` (sorted by decreasing real part).
    """

    x: np.ndarray
    residual_norm: float
    converged: bool
    iterations: int
    eigenvalues: np.ndarray
    thrust: float
    status: str
    message: str
    params: AircraftParameters = field(repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", _frozen(self.x))
        object.__setattr__(self, "eigenvalues", _frozen(self.eigenvalues))

    @property
    def stable(self) -> bool:
        """All eigenvalues in the open left half-plane."""
        return bool(np.all(self.eigenvalues.real < 0.0))

    def to_dict(self) -> dict[str, Any]:
        """Plain-type mapping (complex eigenvalues as [re, im] pairs)."""
        return {
            "x": dict(zip(REDUCED_STATES, self.x.tolist(), strict=True)),
            "residual_norm": self.residual_norm,
            "converged": self.converged,
            "iterations": self.iterations,
            "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
            "thrust": self.thrust,
            "status": self.status,
            "message": self.message,
        }


@dataclass(frozen=True)
class VectorField:
    """Plain callables for the continuation engine (no aircraft knowledge needed there).

    ``f(x, p) -> dx/dt`` with ``x`` the state (12 reduced, or 15 with ``full``) and ``p`` the
    values of the fields named in ``names`` (order kept); ``jac(x, p)`` is ∂f/∂x, ``dfdp(x, p)``
    is ∂f/∂p (n, len(names)), both exact to round-off (complex step, plus the implicit
    derivative of the thrust trim where the thrust is re-trimmed). ``p0`` holds the values of the
    named fields in the model's parameter set.
    """

    f: Callable[[np.ndarray, np.ndarray], np.ndarray]
    jac: Callable[[np.ndarray, np.ndarray], np.ndarray]
    dfdp: Callable[[np.ndarray, np.ndarray], np.ndarray]
    p0: np.ndarray
    names: tuple[str, ...]
    state_names: tuple[str, ...]
    retrim: bool

    def __post_init__(self) -> None:
        object.__setattr__(self, "p0", _frozen(self.p0))


# ---------------------------------------------------------------------------------------------
class GroundModel:
    """The reduced ground model for one parameter set.

    Parameters
    ----------
    params : AircraftParameters, optional
        The parameter set (default: the shipped one).
    thrust : float, optional
        Constant thrust F_t [N]. Default: trimmed for a straight run at ``params.V0`` (computed
        on first use; :class:`TrimError` if no trim exists there).
    """

    def __init__(self, params: AircraftParameters | None = None, thrust: float | None = None):
        self.params = default_parameters() if params is None else params
        if not isinstance(self.params, AircraftParameters):
            raise TypeError(f"params must be AircraftParameters, not {type(self.params).__name__}")
        if thrust is not None and not math.isfinite(float(thrust)):
            raise ParameterError("thrust", thrust, "must be a finite force [N]")
        self._thrust = None if thrust is None else float(thrust)
        self._pv0 = _k.pack(self.params, 0.0 if thrust is None else float(thrust))
        self._trim_cache: OrderedDict[tuple, TrimResult] = OrderedDict()

    # -- basic evaluation ------------------------------------------------------------------
    @property
    def thrust(self) -> float:
        """Constant thrust F_t [N] used by :meth:`rhs` (trimmed at ``params.V0`` by default)."""
        if self._thrust is None:
            self._thrust = self.trim_straight().thrust
            self._pv0[_k.THRUST] = self._thrust
        return self._thrust

    def packed(self, steer_angle: float | None = None, thrust: float | None = None) -> np.ndarray:
        """Packed parameter vector of the kernels (see ``reduced_model._kernels``)."""
        pv = self._pv0.copy()
        pv[_k.THRUST] = self.thrust if thrust is None else float(thrust)
        if steer_angle is not None:
            pv[_k.INDEX["steer_angle"]] = float(steer_angle)
        return pv

    @staticmethod
    def _as_batch(x: Any, n: int, what: str) -> tuple[np.ndarray, tuple[int, ...]]:
        X = np.asarray(x, dtype=float)
        if X.ndim == 0 or X.shape[-1] != n:
            raise ValueError(f"{what}: state must have shape (..., {n}), got {X.shape}")
        lead = X.shape[:-1]
        return np.ascontiguousarray(X.reshape(-1, n)), lead

    def _eval(self, x: Any, full: bool, steer, thrust) -> np.ndarray:
        n = len(FULL_STATES) if full else len(REDUCED_STATES)
        X, lead = self._as_batch(x, n, "rhs_full" if full else "rhs")
        out = _k.rhs_batch(X, self.packed(steer, thrust), full)
        return out.reshape(*lead, n)

    def rhs(
        self, x: Any, steer_angle: float | None = None, thrust: float | None = None
    ) -> np.ndarray:
        """Reduced right-hand side dx/dt for one state (12,) or a batch (..., 12).

        ``steer_angle`` [rad] and ``thrust`` [N] override the model's values. A batch is
        evaluated row by row by the same compiled code, so it equals the loop exactly.
        """
        return self._eval(x, False, steer_angle, thrust)

    def rhs_full(
        self, x: Any, steer_angle: float | None = None, thrust: float | None = None
    ) -> np.ndarray:
        """Full 15-state right-hand side (reduced one, then ψ̇, Ẋ_g, Ẏ_g) for (15,) or (..., 15)."""
        return self._eval(x, True, steer_angle, thrust)

    def _jac(self, x: Any, full: bool, steer, thrust) -> np.ndarray:
        n = len(FULL_STATES) if full else len(REDUCED_STATES)
        X, lead = self._as_batch(x, n, "jacobian")
        J = _k.jac_batch(X, self.packed(steer, thrust), full)
        return J.reshape(*lead, n, n)

    def jacobian(
        self, x: Any, steer_angle: float | None = None, thrust: float | None = None
    ) -> np.ndarray:
        """∂f/∂x of the reduced system, (12, 12) or (..., 12, 12), exact to round-off."""
        return self._jac(x, False, steer_angle, thrust)

    def jacobian_full(
        self, x: Any, steer_angle: float | None = None, thrust: float | None = None
    ) -> np.ndarray:
        """∂f/∂x of the full 15-state system, (15, 15) or (..., 15, 15)."""
        return self._jac(x, True, steer_angle, thrust)

    def outputs(
        self,
        x: Any,
        names: Iterable[str] | None = None,
        steer_angle: float | None = None,
        thrust: float | None = None,
    ) -> dict[str, np.ndarray]:
        """Derived quantities (``OUTPUT_NAMES``, and any state name) for a state or a batch.

        ``x`` is (..., 12) or (..., 15); each value has the leading shape of ``x``.
        """
        X = np.asarray(x, dtype=float)
        full = X.shape[-1] == len(FULL_STATES) if X.ndim else False
        n = len(FULL_STATES) if full else len(REDUCED_STATES)
        Xb, lead = self._as_batch(X, n, "outputs")
        pv = self.packed(steer_angle, thrust)
        A = _k.aux_batch(Xb, pv, full)
        aux = {name: A[:, i] for i, name in enumerate(_k.AUX_NAMES)}
        res: dict[str, np.ndarray] = {}
        for i, name in enumerate(FULL_STATES if full else REDUCED_STATES):
            res[name] = Xb[:, i]
        u, v = Xb[:, 0], Xb[:, 1]
        res["V"] = np.hypot(u, v)
        res["beta"] = np.arctan2(v, u)
        psid = aux["psi_dot"]
        res["yaw_rate"] = psid
        res["psi_dot"] = psid
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            res["turn_radius"] = np.where(psid != 0.0, res["V"] / np.abs(psid), np.inf)
        for g in _GEARS:
            for q in ("P", "fx", "fy", "vx", "vy", "sdot", "delta", "slip_eff"):
                res[f"{q}_{g}"] = aux[f"{q}_{g}"]
            res[f"slip_{g}"] = np.arctan2(aux[f"vy_{g}"], aux[f"vx_{g}"])
        for q in ("alpha", "beta_aero", "P_r", "lift", "drag"):
            res[q] = aux[q]
        res["thrust"] = np.full(Xb.shape[0], pv[_k.THRUST])
        wanted = list(res) if names is None else list(names)
        out = {}
        for name in wanted:
            if name not in res:
                raise ValueError(f"unknown output {name!r}; available: {sorted(res)}")
            out[name] = res[name].reshape(lead)
        return out

    # -- trim -----------------------------------------------------------------------------------
    # unknowns y = (w, q, theta, Z_g, s_n, s_m, F_t) with u = V0, v = p = r = phi = 0,
    # s_ml = s_mr = s_m; equations: the u, w, q, theta, Z_g, s_n, s_ml rates
    _TRIM_ROWS = np.array([0, 2, 4, 7, 8, 9, 10])

    @staticmethod
    def _trim_state(V0: float, y: np.ndarray) -> np.ndarray:
        x = np.zeros(12)
        x[0] = V0
        x[2], x[4], x[7], x[8], x[9] = y[0], y[1], y[2], y[3], y[4]
        x[10] = x[11] = y[5]
        return x

    @staticmethod
    def _trim_jac(x: np.ndarray, pv: np.ndarray) -> np.ndarray:
        J = _k.jac_batch(x[None, :], pv, False)[0]
        dT = _k.dfdpv(x, pv, np.array([_k.THRUST]), False)[:, 0]
        return np.column_stack(
            [J[:, 2], J[:, 4], J[:, 7], J[:, 8], J[:, 9], J[:, 10] + J[:, 11], dT]
        )

    @staticmethod
    def _trim_guess(p: AircraftParameters, V0: float) -> np.ndarray:
        gn, gm = _laws().gear_constants(p, "n"), _laws().gear_constants(p, "m")
        W = p.mass * p.g
        lift = 0.5 * p.rho * V0 * V0 * p.S * p.C_L0
        Weff = max(W - lift, 0.05 * W)
        span = p.a_n + p.a_m
        Pn = Weff * p.a_m / span
        Pm = 0.5 * Weff * p.a_n / span
        sn = min(max(_laws().air_spring_stroke(Pn, gn), 0.0), p.s_max_n)
        sm = min(max(_laws().air_spring_stroke(Pm, gm), 0.0), p.s_max_m)
        dn, dm = Pn / p.k_zn, Pm / p.k_zm
        sth = ((p.R_n - dn + p.z_n0 - sn) - (p.R_m - dm + p.z_m0 - sm)) / span
        th = math.asin(max(min(sth, 0.5), -0.5))
        Zg = dn - p.R_n + p.a_n * math.sin(th) - (p.z_n0 - sn) * math.cos(th)
        drag = 0.5 * p.rho * V0 * V0 * p.S * (p.C_D0 + p.K_ge * p.C_L0**2)
        return np.array([V0 * math.tan(th), 0.0, th, Zg, sn, sm, drag + p.mu * Weff])

    def trim_straight(
        self,
        V0: float | None = None,
        params: AircraftParameters | None = None,
        *,
        V: float | None = None,
    ) -> TrimResult:
        """Straight-run trim at speed ``V0`` (default ``params.V0``) (model_spec §5.2).

        ``V`` is accepted as an alias of ``V0`` (the spelling of architecture.md).

        Solves the 12 reduced equations with θ_l = 0 and sqrt(u² + v²) = V0 for the states and
        the thrust, on the symmetric subspace (v = p = r = φ = 0, s_ml = s_mr, where the other
        five equations vanish identically), by Newton with exact Jacobians, to a residual norm
        ≤ 1e-10 (SI units). Results are cached per (V0, parameter values).

        Raises
        ------
        TrimError
            If Newton does not converge or a tyre leaves the ground (no trim exists).
        """
        if V is not None:
            if V0 is not None:
                raise ValueError("give the trim speed as V0 or as V, not both")
            V0 = V
        p = self.params if params is None else params
        V = float(p.V0 if V0 is None else V0)
        if not (math.isfinite(V) and V >= 0.0):
            raise TrimError(V, "V0 must be a finite speed >= 0 [m/s]")
        key = (V, *_k.pack(p, 0.0).tolist())
        hit = self._trim_cache.get(key)
        if hit is not None:
            self._trim_cache.move_to_end(key)
            return hit
        res = self._solve_trim(p, V)
        self._trim_cache[key] = res
        if len(self._trim_cache) > 256:
            self._trim_cache.popitem(last=False)
        return res

    def _newton_trim(
        self, pv: np.ndarray, V: float, y: np.ndarray
    ) -> tuple[np.ndarray, float, int, str]:
        """Damped Newton on the symmetric trim equations from ``y``; (y, norm, iterations, why)."""
        rows = self._TRIM_ROWS
        norm = math.inf
        it = 0
        for _ in range(60):
            it += 1
            pv[_k.THRUST] = y[6]
            x = self._trim_state(V, y)
            f = _k.rhs_batch(x[None, :], pv, False)[0]
            # check finiteness before the norm: an overflowing iterate is a failed trim, not a
            # RuntimeWarning from the norm
            if not np.all(np.isfinite(f)):
                return y, math.inf, it, "the right-hand side is not finite along the Newton path"
            with np.errstate(over="ignore"):
                norm = float(np.linalg.norm(f))
            if not math.isfinite(norm):
                return y, math.inf, it, "the right-hand side overflows along the Newton path"
            if norm <= 0.01 * _RESIDUAL_TOL:
                break
            G = self._trim_jac(x, pv)[rows]
            try:
                dy = np.linalg.solve(G, -f[rows])
            except np.linalg.LinAlgError:
                return y, math.inf, it, "singular trim Jacobian"
            # damp large steps in attitude and strokes (keeps the air spring away from its pole)
            scale = max(1.0, abs(dy[2]) / 0.05, abs(dy[4]) / 0.05, abs(dy[5]) / 0.05)
            y = y + dy / scale
            if scale == 1.0 and np.all(np.abs(dy[:6]) <= 1e-15 * (1.0 + np.abs(y[:6]))):
                pv[_k.THRUST] = y[6]
                x = self._trim_state(V, y)
                norm = float(np.linalg.norm(_k.rhs_batch(x[None, :], pv, False)[0]))
                break
        why = (
            ""
            if norm <= _RESIDUAL_TOL
            else (f"Newton did not converge (residual {norm:.3g} after {it} steps)")
        )
        return y, norm, it, why

    def _trim_by_homotopy(
        self, pv: np.ndarray, p: AircraftParameters, V: float
    ) -> tuple[np.ndarray, float, int, str]:
        """Trim at ``V`` by marching in speed from a low speed where the hand guess converges.

        The hand guess clips the strokes to their stops; near a stop (e.g. a nose strut close to
        full extension at high speed, where lift and a nose-up C_m0 unload the nose) Newton from
        that guess can fail although the trim exists. Each speed step starts from the previous
        trim extrapolated linearly (secant); a failed step is halved.
        """
        V_lo = min(V, 20.0)
        y, norm, total, why = self._newton_trim(pv, V_lo, self._trim_guess(p, V_lo))
        if why:
            return y, norm, total, why
        V_prev, y_prev, slope = V_lo, y, np.zeros_like(y)
        h = min(10.0, max(V - V_lo, 0.0))
        while V_prev < V:
            V_next = min(V, V_prev + h)
            guess = y_prev + slope * (V_next - V_prev)
            y, norm, it, why = self._newton_trim(pv, V_next, guess)
            total += it
            if why:
                h *= 0.5
                if h < 1e-3:
                    return y, norm, total, why + f" (speed homotopy stalled at {V_prev:.4g} m/s)"
                continue
            slope = (y - y_prev) / (V_next - V_prev)
            V_prev, y_prev = V_next, y
            h = min(2.0 * h, 20.0)
        return y_prev, norm, total, ""

    def _solve_trim(self, p: AircraftParameters, V: float) -> TrimResult:
        pv = _k.pack(p, 0.0)
        pv[_k.INDEX["steer_angle"]] = 0.0
        y, norm, it, why = self._newton_trim(pv, V, self._trim_guess(p, V))
        if why and V > 20.0:
            y, norm, it_h, why = self._trim_by_homotopy(pv, p, V)
            it += it_h
        if why:
            raise TrimError(V, why)
        pv[_k.THRUST] = y[6]
        x = self._trim_state(V, y)
        aux = dict(zip(_k.AUX_NAMES, _k.aux_batch(x[None, :], pv, False)[0], strict=True))
        loads = np.array([aux["P_n"], aux["P_ml"], aux["P_mr"]])
        deltas = np.array([aux["delta_n"], aux["delta_ml"], aux["delta_mr"]])
        if np.any(deltas <= 10.0 * p.eps_z):
            which = ["nose", "left main", "right main"][int(np.argmin(deltas))]
            raise TrimError(V, f"the {which} tyre leaves the ground (loads {loads.round(1)} N)")
        return TrimResult(
            V0=V,
            x=x,
            thrust=float(y[6]),
            loads=loads,
            strokes=x[9:12].copy(),
            theta0=float(x[7]),
            residual_norm=norm,
            converged=True,
            iterations=it,
        )

    def _trim_sensitivity(self, tr: TrimResult, p: AircraftParameters, names: Sequence[str]):
        """d F_t / d(field) along the trim manifold, by the implicit-function theorem."""
        pv = _k.pack(p, tr.thrust)
        pv[_k.INDEX["steer_angle"]] = 0.0
        x = np.array(tr.x)
        rows = self._TRIM_ROWS
        G = self._trim_jac(x, pv)[rows]
        out = np.zeros(len(names))
        slots = [_k.INDEX[n] for n in names if n in _k.INDEX]
        D = _k.dfdpv(x, pv, np.array(slots, dtype=np.int64), False) if slots else None
        J = None
        k = 0
        for j, n in enumerate(names):
            if n == "V0":
                if J is None:
                    J = _k.jac_batch(x[None, :], pv, False)[0]
                Gp = J[rows, 0]  # u = V0 on the trim manifold
            else:
                Gp = D[rows, k]
                k += 1
            out[j] = -np.linalg.solve(G, Gp)[6]
        return out

    # -- equilibria -------------------------------------------------------------------------
    def equilibrium(
        self,
        x_guess: Any,
        thrust: float | None = None,
        max_iter: int = 50,
        tol: float = _RESIDUAL_TOL,
        **param_changes: Any,
    ) -> EquilibriumResult:
        """Newton solve of f_red(x) = 0 from ``x_guess`` at changed parameters.

        ``param_changes`` are fields of :class:`AircraftParameters` (e.g. ``steer_angle=0.1``);
        the thrust is ``thrust`` if given, else the straight-run trim at the (changed) ``V0``
        (re-trimmed when a trim-relevant field changed, as :meth:`vector_field` does). Damped
        Newton with exact Jacobian and backtracking on the residual norm. Never raises on a
        failed solve: the result says ``status = "failed"`` and why.
        """
        p = self.params.replace(**param_changes) if param_changes else self.params
        if thrust is None:
            relevant = any(k not in _TRIM_INDEPENDENT for k in param_changes)
            thrust = self.trim_straight(params=p).thrust if relevant else self.thrust
        pv = _k.pack(p, float(thrust))
        x = np.array(x_guess, dtype=float).reshape(12).copy()

        def fn(z: np.ndarray) -> np.ndarray:
            return _k.rhs_batch(z[None, :], pv, False)[0]

        f = fn(x)
        norm = float(np.linalg.norm(f))
        it = 0
        message = ""
        while norm > tol and it < max_iter:
            it += 1
            J = _k.jac_batch(x[None, :], pv, False)[0]
            try:
                dx = np.linalg.solve(J, -f)
            except np.linalg.LinAlgError:
                message = "singular Jacobian"
                break
            lam = 1.0
            while lam > 1e-6:
                xn = x + lam * dx
                fnew = fn(xn)
                nn = float(np.linalg.norm(fnew))
                if np.isfinite(nn) and nn < norm * (1.0 - 1e-4 * lam):
                    break
                lam *= 0.5
            else:
                message = "line search failed"
                break
            x, f, norm = xn, fnew, nn
            if np.all(np.abs(lam * dx) <= 1e-15 * (1.0 + np.abs(x))):
                break
        converged = norm <= tol
        if not converged and not message:
            message = f"residual {norm:.3g} > {tol:g} after {it} iterations"
        J = _k.jac_batch(x[None, :], pv, False)[0]
        ev = np.linalg.eigvals(J) if np.all(np.isfinite(J)) else np.full(12, np.nan + 0j)
        ev = ev[np.argsort(-ev.real)]
        return EquilibriumResult(
            x=x,
            residual_norm=norm,
            converged=converged,
            iterations=it,
            eigenvalues=ev,
            thrust=float(thrust),
            status="converged" if converged else "failed",
            message=message,
            params=p,
        )

    # -- vector field for continuation -------------------------------------------------------
    def vector_field(
        self, free: Sequence[str] = ("steer_angle",), full: bool = False, retrim: bool = True
    ) -> VectorField:
        """Plain callables ``f(x, p)``, ``jac(x, p)``, ``dfdp(x, p)`` with free fields ``free``.

        Parameters
        ----------
        free
            Names of AircraftParameters fields whose values make up ``p`` (in this order), or
            ``"thrust"`` (the constant thrust F_t [N] itself).
        full
            Use the 15-state system (default: the 12-state reduced one).
        retrim
            When a free field other than the lateral-only ones (steering angle, rudder area,
            fin, lateral tyre and aerodynamic coefficients) changes, the thrust is re-trimmed
            for a straight run at ``V0`` with the new values (model_spec §5.2: ``V0`` and
            ``mu`` set the thrust). Trims are cached by the free values. With ``retrim=False``
            the thrust stays at the model's value. Ignored when ``"thrust"`` is free.

        Notes
        -----
        The callables are vectorised (``Problem(..., vectorized=True,
        vectorized_derivatives=True)``): besides one state ``x`` ``(n,)`` with ``p`` ``(m,)``
        (-> ``(n,)``, ``(n, n)``, ``(n, m)``), they take a batch ``x`` ``(k, n)`` with ``p``
        ``(m,)`` or ``(k, m)`` (-> ``(k, n)``, ``(k, n, n)``, ``(k, n, m)``). Rows sharing one
        parameter vector are evaluated by one kernel call with one (cached) trim, so a batch
        equals the stacked single-point results to round-off (bit for bit, in fact).
        """
        names = tuple(free)
        if len(set(names)) != len(names):
            raise ValueError(f"free fields repeated: {names}")
        known = set(AircraftParameters.names())
        for n in names:
            if n == "thrust":
                continue
            if n not in known:
                raise ParameterError(n, None, "unknown parameter (cannot be free)")
            if n != "V0" and n not in _k.INDEX:
                raise ParameterError(n, None, "does not enter the reduced model")
        thrust_free = "thrust" in names
        kernel = [(j, _k.INDEX[n]) for j, n in enumerate(names) if n in _k.INDEX]
        k_pos = np.array([j for j, _ in kernel], dtype=np.int64)
        k_slot = np.array([s for _, s in kernel], dtype=np.int64)
        trim_names = tuple(n for n in names if n != "thrust" and n not in _TRIM_INDEPENDENT)
        trim_pos = np.array([names.index(n) for n in trim_names], dtype=np.int64)
        do_trim = retrim and not thrust_free and len(trim_names) > 0
        base = self.packed()  # also fixes the model's thrust
        p0 = np.array([self.thrust if n == "thrust" else getattr(self.params, n) for n in names])
        tpos = names.index("thrust") if thrust_free else -1
        n_state = len(FULL_STATES) if full else len(REDUCED_STATES)
        cache: OrderedDict[bytes, tuple[float, TrimResult | None]] = OrderedDict()

        def trim_at(p: np.ndarray) -> tuple[float, TrimResult | None]:
            key = p[trim_pos].tobytes()
            hit = cache.get(key)
            if hit is not None:
                return hit
            changes = {n: float(p[names.index(n)]) for n in trim_names}
            tr = self.trim_straight(params=self.params.replace(**changes))
            val = (tr.thrust, tr)
            cache[key] = val
            if len(cache) > 64:
                cache.popitem(last=False)
            return val

        def pv_of(p: Any) -> tuple[np.ndarray, TrimResult | None]:
            p = np.asarray(p, dtype=float).reshape(len(names))
            pv = base.copy()
            pv[k_slot] = p[k_pos]
            tr = None
            if thrust_free:
                pv[_k.THRUST] = p[tpos]
            elif do_trim:
                pv[_k.THRUST], tr = trim_at(p)
            return pv, tr

        m_free = len(names)
        slots = np.array(
            [_k.THRUST if n == "thrust" else _k.INDEX.get(n, _k.THRUST) for n in names]
            + [_k.THRUST],  # last column: d f / d F_t, for the trim sensitivity
            dtype=np.int64,
        )
        v0_cols = np.array([j for j, n in enumerate(names) if n == "V0"], dtype=np.int64)
        trim_cols = np.array([names.index(n) for n in trim_names], dtype=np.int64)

        def groups(x: Any, p: Any) -> tuple[np.ndarray, bool, list[tuple[Any, np.ndarray]]]:
            """States as a contiguous ``(k, n)`` batch, whether one state was given, and the
            row sets sharing one parameter vector (each gets one kernel call and one trim)."""
            X = np.asarray(x, dtype=float)
            if X.shape == (n_state,):
                return np.ascontiguousarray(X[None, :]), True, [(slice(None), p)]
            if X.ndim != 2 or X.shape[1] != n_state:
                raise ValueError(
                    f"state must have shape ({n_state},) or (k, {n_state}), got {X.shape}"
                )
            X = np.ascontiguousarray(X)
            P = np.asarray(p, dtype=float)
            if P.shape == (m_free,):
                return X, False, [(slice(None), P)]
            if P.shape != (X.shape[0], m_free):
                raise ValueError(
                    f"p must have shape ({m_free},) or ({X.shape[0]}, {m_free}) for states of "
                    f"shape {X.shape}, got {P.shape}"
                )
            if np.all(P == P[0]):  # the usual case (a collocation sweep): one call
                return X, False, [(slice(None), P[0])]
            uniq, inverse = np.unique(P, axis=0, return_inverse=True)
            inverse = inverse.reshape(-1)
            return X, False, [(np.flatnonzero(inverse == g), row) for g, row in enumerate(uniq)]

        def f(x: Any, p: Any) -> np.ndarray:
            X, single, parts = groups(x, p)
            if single or len(parts) == 1:
                pv, _ = pv_of(parts[0][1])
                out = _k.rhs_batch(X, pv, full)
                return out[0] if single else out
            out = np.empty_like(X)
            for rows, prow in parts:
                pv, _ = pv_of(prow)
                out[rows] = _k.rhs_batch(X[rows], pv, full)
            return out

        def jac(x: Any, p: Any) -> np.ndarray:
            X, single, parts = groups(x, p)
            if single or len(parts) == 1:
                pv, _ = pv_of(parts[0][1])
                J = _k.jac_batch(X, pv, full)
                return J[0] if single else J
            J = np.empty((X.shape[0], n_state, n_state))
            for rows, prow in parts:
                pv, _ = pv_of(prow)
                J[rows] = _k.jac_batch(X[rows], pv, full)
            return J

        def dfdp_rows(X: np.ndarray, p: Any) -> np.ndarray:
            """``(k, n, m)`` for states ``X`` sharing the parameter values ``p``."""
            pv, tr = pv_of(p)
            D = _k.dfdpv_batch(X, pv, slots, full)
            out = D[:, :, :-1].copy()
            out[:, :, v0_cols] = 0.0  # V0 enters only through the trimmed thrust
            if do_trim and tr is not None:
                pp = np.asarray(p, dtype=float).reshape(m_free)
                changes = {n: float(pp[names.index(n)]) for n in trim_names}
                sens = self._trim_sensitivity(tr, self.params.replace(**changes), trim_names)
                out[:, :, trim_cols] += D[:, :, -1:] * sens[None, None, :]
            return out

        def dfdp(x: Any, p: Any) -> np.ndarray:
            X, single, parts = groups(x, p)
            if single or len(parts) == 1:
                out = dfdp_rows(X, parts[0][1])
                return out[0] if single else out
            out = np.empty((X.shape[0], n_state, m_free))
            for rows, prow in parts:
                out[rows] = dfdp_rows(X[rows], prow)
            return out

        return VectorField(
            f=f,
            jac=jac,
            dfdp=dfdp,
            p0=p0,
            names=names,
            state_names=FULL_STATES if full else REDUCED_STATES,
            retrim=do_trim,
        )

    # -- time domain ------------------------------------------------------------------------
    def simulate(self, x_init: Any, t_end: float, steer: Any = None, **kw: Any) -> Any:
        """Time-domain run of the full 15-state system: delegates to
        :func:`reduced_model.simulate.simulate` (``simulate(self, x_init, t_end, steer, **kw)``)
        and returns its :class:`~reduced_model.timeseries.TimeSeries`.
        """
        from .simulate import simulate as _simulate

        return _simulate(self, x_init, t_end, steer, **kw)

    # -- symmetry ---------------------------------------------------------------------------
    @staticmethod
    def mirror(x: Any) -> np.ndarray:
        """The mirror map of model_spec §5.4 (see :func:`mirror_state`)."""
        return mirror_state(np.asarray(x, dtype=float))


def _laws():
    from . import laws

    return laws
