"""Constitutive laws of the UAV ground model (model_spec §3.4–§3.12), shared by both models.

One source for every force law: the reduced model (:mod:`reduced_model.model`) and the Exudyn
multibody model call these same functions. Each law

* takes its coefficients from a small frozen struct built once from the parameter set
  (:func:`gear_constants` for a gear, :func:`airframe_constants` for aerodynamics, fin, tail,
  chute and thrust), so no parameter value is repeated in code;
* accepts numpy arrays (broadcast, returns an array) **and** is cheap on Python floats: a
  float call goes straight to a compiled numba kernel (about 0.5–1.1 µs per call, see
  ``benchmarks/bench_model.py``), an array call through a numba ufunc.

Sign conventions (model_spec §1): strokes ``s`` positive in compression [m], ``sdot`` its rate
[m/s]; strut force positive when it pushes the axle down (compresses the tyre); tyre deflection
``delta`` positive in contact [m]; wheel-axis velocities ``v_x`` (along the heading), ``v_y``
(90° to its right) of the contact point [m/s]; slip angles in rad. Lateral and rolling forces
returned here are the forces *on the wheel* along its own axes (they oppose the slip).

All non-smooth terms are regularised (§3.12): ``sgn -> tanh``, ``max(0, .) -> softplus``,
``|v_x|`` in the slip ``-> sqrt(v_x² + eps_b²)``; the orifice term ``c_o sdot|sdot|`` is kept
exact (C¹), as in the spec prototype.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

from . import _kernels as _k
from .parameters import AircraftParameters

__all__ = [
    "AirframeConstants",
    "GearConstants",
    "air_spring_force",
    "air_spring_stroke",
    "airframe_constants",
    "airframe_loads",
    "effective_slip",
    "end_stop_force",
    "gear_constants",
    "oil_coefficient",
    "oleo_force",
    "rolling_friction_force",
    "series_stroke_rate",
    "stroke_rate_closed_form",
    "strut_friction_force",
    "tyre_lateral_force",
    "tyre_peak_force",
    "tyre_saturation_slip",
    "tyre_side_force",
    "tyre_vertical_force",
]


def _is_scalar(*xs: Any) -> bool:
    """True when every argument is a plain Python/numpy float scalar (the fast path)."""
    for x in xs:
        t = type(x)
        if t is not float and t is not int and t is not np.float64:
            return False
    return True


# -- per-gear constants -----------------------------------------------------------------------
@dataclass(frozen=True)
class GearConstants:
    """Coefficients of one gear's strut and tyre laws, taken from :class:`AircraftParameters`.

    Build with :func:`gear_constants`. Units as the parameter fields (SI; the Rankin slip
    coefficients d2, d1, d0 in degrees per their published fit).
    """

    gear: str
    k_z: float
    c_z: float
    c2: float
    c1: float
    d2: float
    d1: float
    d0: float
    kf: float
    kb: float
    nd: float
    floor: float
    A_a: float
    P0: float
    V_gas: float
    s_max: float
    n_poly: float
    P_atm: float
    c_o: float
    """Quadratic orifice coefficient of both orifices [N s²/m²]."""
    c_lin: float
    mu_c: float
    l_a0: float
    l_b0: float
    K_st: float
    mu: float
    eps_v: float
    eps_b: float
    eps_s: float
    eps_z: float
    z0: float
    R: float

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of the coefficients."""
        return asdict(self)


def gear_constants(params: AircraftParameters, gear: Literal["n", "m"]) -> GearConstants:
    """Coefficients of the nose (``"n"``) or of one main (``"m"``) gear.

    Raises
    ------
    ValueError
        If ``gear`` is not ``"n"`` or ``"m"``.
    """
    if gear not in ("n", "m"):
        raise ValueError(f"gear = {gear!r}: must be 'n' (nose) or 'm' (main)")
    p = params

    def f(key: str) -> float:
        return float(getattr(p, key.format(gear)))

    c_o = float(
        _k.oil_coefficient(
            p.rho_oil, f("A_h_{}"), p.C_d, f("A_d_{}"), f("A_hs_{}"), p.C_ds, f("A_ret_{}")
        )
    )
    return GearConstants(
        gear=gear,
        k_z=f("k_z{}"),
        c_z=f("c_z{}"),
        c2=f("tyre_{}_c2"),
        c1=f("tyre_{}_c1"),
        d2=f("tyre_{}_d2"),
        d1=f("tyre_{}_d1"),
        d0=f("tyre_{}_d0"),
        kf=f("tyre_{}_kf"),
        kb=f("tyre_{}_kb"),
        nd=f("tyre_{}_nd"),
        floor=f("tyre_{}_floor"),
        A_a=f("A_a_{}"),
        P0=f("P0_{}"),
        V_gas=f("V_gas_{}"),
        s_max=f("s_max_{}"),
        n_poly=p.n_poly,
        P_atm=p.P_atm,
        c_o=c_o,
        c_lin=f("c_lin_{}"),
        mu_c=p.mu_c,
        l_a0=f("l_a0_{}"),
        l_b0=f("l_b0_{}"),
        K_st=p.K_st,
        mu=p.mu,
        eps_v=p.eps_v,
        eps_b=p.eps_b,
        eps_s=p.eps_s,
        eps_z=p.eps_z,
        z0=f("z_{}0"),
        R=f("R_{}"),
    )


def _out(y: Any) -> Any:
    """Return a Python float for 0-d results, the array otherwise."""
    return float(y) if np.ndim(y) == 0 else y


# -- oleo ---------------------------------------------------------------------------------------
def air_spring_force(s: Any, gc: GearConstants) -> Any:
    """Polytropic air-spring force ``A_a [P0 (V0/(V0 - A_a s))^n - P_atm]`` [N] at stroke s [m]."""
    if _is_scalar(s):
        return _k.air_spring_force(float(s), gc.A_a, gc.P0, gc.V_gas, gc.n_poly, gc.P_atm)
    return _out(_k._u_air(s, gc.A_a, gc.P0, gc.V_gas, gc.n_poly, gc.P_atm))


def air_spring_stroke(F: Any, gc: GearConstants) -> Any:
    """Closed-form inverse of :func:`air_spring_force`: stroke [m] carrying the force F [N]."""
    if _is_scalar(F):
        return _k.air_spring_stroke(float(F), gc.A_a, gc.P0, gc.V_gas, gc.n_poly, gc.P_atm)
    return _out(_k._u_air_inv(F, gc.A_a, gc.P0, gc.V_gas, gc.n_poly, gc.P_atm))


def end_stop_force(s: Any, gc: GearConstants) -> Any:
    """Smooth end-stop penalty [N]: about ``K_st s`` below 0, ``K_st (s - s_max)`` above s_max."""
    if _is_scalar(s):
        return _k.end_stop_force(float(s), gc.s_max, gc.K_st, gc.eps_z)
    return _out(_k._u_stop(s, gc.s_max, gc.K_st, gc.eps_z))


def strut_friction_force(s: Any, sdot: Any, F_h: Any, gc: GearConstants) -> Any:
    """Bearing friction ``mu_c (|N_u| + |N_l|) tanh(sdot/eps_s)`` [N].

    ``F_h`` is the horizontal tyre force magnitude [N]; N_u = F_h l_a/l_b, N_l = F_h(l_a+l_b)/l_b
    with l_a = l_a0 - s, l_b = l_b0 + s.
    """
    if _is_scalar(s, sdot, F_h):
        return _k.strut_friction_force(
            float(s), float(sdot), float(F_h), gc.mu_c, gc.l_a0, gc.l_b0, gc.eps_s
        )
    return _out(_k._u_fric(s, sdot, F_h, gc.mu_c, gc.l_a0, gc.l_b0, gc.eps_s))


def oil_coefficient(gc: GearConstants) -> float:
    """Quadratic damping coefficient c_o of both orifices [N s²/m²]."""
    return gc.c_o


def oleo_force(s: Any, sdot: Any, F_h: Any, gc: GearConstants) -> Any:
    """Strut force F_s(s, sdot, F_h) = air spring + orifices + linear + friction + stops [N].

    Parameters
    ----------
    s, sdot
        Stroke [m] (positive in compression) and its rate [m/s].
    F_h
        Horizontal tyre force magnitude at the gear [N] (loads the bearings).
    gc
        Gear coefficients from :func:`gear_constants`.
    """
    if _is_scalar(s, sdot, F_h):
        return _k.oleo_force(float(s), float(sdot), float(F_h), gc.A_a, gc.P0, gc.V_gas,
                             gc.n_poly, gc.P_atm, gc.c_o, gc.c_lin, gc.mu_c, gc.l_a0, gc.l_b0,
                             gc.s_max, gc.K_st, gc.eps_s, gc.eps_z)  # fmt: skip
    return _out(_k._u_oleo(s, sdot, F_h, gc.A_a, gc.P0, gc.V_gas, gc.n_poly, gc.P_atm, gc.c_o,
                        gc.c_lin, gc.mu_c, gc.l_a0, gc.l_b0, gc.s_max, gc.K_st, gc.eps_s,
                        gc.eps_z))  # fmt: skip


def stroke_rate_closed_form(R0: Any, K: Any, c_o: Any) -> Any:
    """Root sdot of ``c_o sdot|sdot| + K sdot = R0`` (massless wheel, μ_c = 0; spec §3.5) [m/s].

    ``R0`` [N] is the tyre force at sdot = 0 minus the air-spring and stop forces,
    ``K = c_z cos(phi) cos(theta) + c_lin`` [N s/m].
    """
    if _is_scalar(R0, K, c_o):
        return _k.stroke_rate_closed_form(float(R0), float(K), float(c_o))
    return _out(_k._u_closed(R0, K, c_o))


def series_stroke_rate(
    s: float, P_lin0: float, c_series: float, F_h: float, gc: GearConstants
) -> float:
    """Stroke rate of a strut in series with a massless wheel on a linear tyre [m/s].

    Solves ``F_s(s, sdot, F_h) = P_lin0 - c_series sdot`` where ``P_lin0 = k_z δ + c_z δ̇|sdot=0``
    [N] is the tyre force at zero stroke rate and ``c_series = c_z cos(phi) cos(theta)``
    [N s/m] its sensitivity. Closed form for μ_c = 0 or F_h = 0, bracketed Newton from it
    otherwise (unique root: the residual increases strictly with sdot).
    """
    return _k._series_rate(float(s), float(P_lin0), float(c_series), float(F_h), gc.A_a, gc.P0,
                        gc.V_gas, gc.n_poly, gc.P_atm, gc.c_o, gc.c_lin, gc.mu_c, gc.l_a0,
                        gc.l_b0, gc.s_max, gc.K_st, gc.eps_s, gc.eps_z)  # fmt: skip


# -- tyre -----------------------------------------------------------------------------------------
def tyre_vertical_force(delta: Any, delta_dot: Any, gc: GearConstants) -> Any:
    """Tyre normal load ``P = smooth max(0, k_z δ + c_z δ̇)``, zero out of contact [N].

    ``delta`` deflection [m] (≤ 0: no contact), ``delta_dot`` its rate [m/s]; smoothing width
    ``eps_z`` (softplus of width k_z eps_z on the force, smooth step of width eps_z on δ).
    """
    if _is_scalar(delta, delta_dot):
        return _k.tyre_vertical_force(float(delta), float(delta_dot), gc.k_z, gc.c_z, gc.eps_z)
    return _out(_k._u_vert(delta, delta_dot, gc.k_z, gc.c_z, gc.eps_z))


def effective_slip(v_x: Any, v_y: Any, eps_b: float) -> Any:
    """Slip angle reflected about ±90°, ``atan(v_y / sqrt(v_x² + eps_b²))`` [rad] (spec §3.6)."""
    if _is_scalar(v_x, v_y):
        return _k.effective_slip(float(v_x), float(v_y), float(eps_b))
    return _out(_k._u_slip(v_x, v_y, eps_b))


def tyre_peak_force(P: Any, gc: GearConstants) -> Any:
    """Peak lateral force of the law, ``k_f (c2 P² + c1 P)`` [N] at normal load P [N]."""
    return (
        gc.kf * (gc.c2 * np.asarray(P) + gc.c1) * np.asarray(P)
        if not _is_scalar(P)
        else (gc.kf * (gc.c2 * P + gc.c1) * P)
    )


def tyre_saturation_slip(P: Any, gc: GearConstants) -> Any:
    """Slip angle of the peak, ``k_b (d2 P² + d1 P + d0)`` [rad] at normal load P [N]."""
    Pa = P if _is_scalar(P) else np.asarray(P)
    return gc.kb * ((gc.d2 * Pa + gc.d1) * Pa + gc.d0) * (math.pi / 180.0)


def tyre_lateral_force(slip: Any, P: Any, gc: GearConstants) -> Any:
    """Lateral-force law F_y(slip; P) [N], odd in ``slip`` [rad], peak at the saturation slip.

    Rankin's law ``2 f_ymax beta_sat b / (beta_sat² + b²)`` with the shape knobs of
    model_spec §11–§12 (k_f, k_b, n_d, floor). The force on the wheel is ``-F_y``.
    """
    if _is_scalar(slip, P):
        return _k.tyre_lateral_law(float(slip), float(P), gc.c2, gc.c1, gc.d2, gc.d1, gc.d0,
                                   gc.kf, gc.kb, gc.nd, gc.floor)  # fmt: skip
    return _out(_k._u_lat(slip, P, gc.c2, gc.c1, gc.d2, gc.d1, gc.d0, gc.kf, gc.kb, gc.nd,
                       gc.floor))  # fmt: skip


def tyre_side_force(v_x: Any, v_y: Any, P: Any, gc: GearConstants) -> Any:
    """Lateral force on the wheel along its +y axis, ``-F_y(atan(v_y/sqrt(v_x²+eps_b²)); P)`` [N].

    ``v_x``, ``v_y``: contact-point velocity along the wheel heading and 90° to its right
    [m/s]; ``P`` normal load [N].
    """
    if _is_scalar(v_x, v_y, P):
        return _k._side_force_scalar(float(v_x), float(v_y), float(P), gc.eps_b, gc.c2, gc.c1,
                                  gc.d2, gc.d1, gc.d0, gc.kf, gc.kb, gc.nd, gc.floor)  # fmt: skip
    return _out(_k._u_side(v_x, v_y, P, gc.eps_b, gc.c2, gc.c1, gc.d2, gc.d1, gc.d0, gc.kf, gc.kb,
                        gc.nd, gc.floor))  # fmt: skip


def rolling_friction_force(v_x: Any, P: Any, gc: GearConstants) -> Any:
    """Rolling friction on the wheel along its heading, ``-mu P tanh(v_x/eps_v)`` [N]."""
    if _is_scalar(v_x, P):
        return _k.rolling_friction_force(float(v_x), float(P), gc.mu, gc.eps_v)
    return _out(_k._u_roll(v_x, P, gc.mu, gc.eps_v))


# -- airframe: aerodynamics, fin, tail, chute, thrust -------------------------------------------
@dataclass(frozen=True)
class AirframeConstants:
    """Packed coefficients of the non-gear loads (build with :func:`airframe_constants`)."""

    vec: np.ndarray
    thrust: float

    def __post_init__(self) -> None:
        self.vec.setflags(write=False)


def airframe_constants(params: AircraftParameters, thrust: float) -> AirframeConstants:
    """Coefficients of aerodynamics, fin, tail, chute and the thrust ``thrust`` [N]."""
    return AirframeConstants(vec=_k.pack(params, thrust), thrust=float(thrust))


def airframe_loads(
    u: float, v: float, w: float, p: float, q: float, r: float, ac: AirframeConstants
) -> tuple[float, float, float, float, float, float]:
    """Body-axis force (X, Y, Z) [N] and moment (L, M, N) [N m] about the CG of all non-gear,
    non-gravity loads: aerodynamics with ground effect (§3.9), fin/rudder side force with the
    fin's local sideslip (§3.10), tail lift, drag chute and thrust (§3.11).

    ``u, v, w`` body velocity [m/s], ``p, q, r`` body rates [rad/s] (no wind). Damping terms are
    written as ``¼ ρ V S b² C_lp p`` etc., so they stay regular as V -> 0.
    """
    return _k.airframe_loads_kernel(float(u), float(v), float(w), float(p), float(q), float(r),
                                 ac.vec)  # fmt: skip
