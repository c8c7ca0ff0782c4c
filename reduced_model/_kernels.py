"""Every compiled (numba) kernel of the reduced model, in ONE file (private).

Why one file: numba's on-disk cache (``cache=True``) is invalidated only when the source file
of the cached function itself changes, not when a function it calls from another module does.
Keeping every jitted function, and the packing order of the parameter vector they index, in
this single file makes a stale cache impossible. :mod:`reduced_model.laws` and
:mod:`reduced_model.model` are plain-Python facades over these kernels. The threaded batch
loops (``parallel=True``, see "batches of states" below) are cached the same way (checked: a
fresh process loads them without compiling); they must not call ``numba.get_num_threads``,
which is a dynamic global that silently disables caching.

Every scalar kernel is *type generic*: the same source compiles for ``float64`` and for
``complex128``. The complex version is what the model uses for complex-step derivatives, so the
kernels obey the complex-step rules:

* only analytic operations (``+ - * /``, ``**``, ``np.sqrt``, ``np.exp``, ``np.log``,
  ``np.arctan``, ``np.sin``, ``np.cos``, and the overflow-safe :func:`tanh` below);
* a branch is chosen on the *real part* only (``y.real > 0``), and every branch is analytic;
* no ``abs``, ``max``, ``sign``, ``atan2`` on values that carry a derivative.

Non-smooth textbook terms are regularised as in model_spec §3.12: ``sgn(x) -> tanh(x/eps)``,
``max(0, x) -> softplus``, ``|x|`` in slips ``-> sqrt(x^2 + eps^2)``. The orifice term
``sdot |sdot|`` is kept exact (it is C¹, the spec prototype's form) and evaluated as
``sdot² sgn(Re sdot)``, which is analytic on each side.

Units: SI, angles in rad except the Rankin tyre law, whose saturation slip is in degrees by its
published fit (the conversion is done here; the public API takes radians).

State layout (mirrored by ``model.REDUCED_STATES`` / ``model.FULL_STATES``)::

    0 u  1 v  2 w  3 p  4 q  5 r  6 phi  7 theta  8 Z_g  9 s_n  10 s_ml  11 s_mr
    12 psi  13 X_g  14 Y_g                                     (full system only)

Parameter vector ``pv``: the fields of ``KERNEL_FIELDS`` in that fixed order (frozen here, not
taken from the declaration order of AircraftParameters, so an added field can never shift an
index inside a cached kernel; ``V0`` is absent: it enters only through the thrust trim), then
the thrust F_t [N] in slot ``THRUST``.
"""

from __future__ import annotations

import math
import os
import time

import numba
import numpy as np
from numba import njit, prange, vectorize

RAD2DEG = 180.0 / math.pi

# -- packing order of the parameter vector --------------------------------------------------
KERNEL_FIELDS: tuple[str, ...] = (
    "steer_angle", "mu", "rudder_area",
    "mass", "Ix", "Iy", "Iz", "g",
    "a_n", "a_m", "b_w", "z_n0", "z_m0", "R_n", "R_m",
    "k_zn", "c_zn", "k_zm", "c_zm",
    "tyre_n_c2", "tyre_n_c1", "tyre_n_d2", "tyre_n_d1", "tyre_n_d0",
    "tyre_m_c2", "tyre_m_c1", "tyre_m_d2", "tyre_m_d1", "tyre_m_d0",
    "tyre_n_kf", "tyre_n_kb", "tyre_n_nd", "tyre_n_floor",
    "tyre_m_kf", "tyre_m_kb", "tyre_m_nd", "tyre_m_floor",
    "n_poly", "P_atm", "rho_oil",
    "A_a_n", "P0_n", "V_gas_n", "s_max_n",
    "A_a_m", "P0_m", "V_gas_m", "s_max_m",
    "A_h_n", "A_h_m", "C_d", "A_d_n", "A_d_m",
    "A_hs_n", "A_hs_m", "C_ds", "A_ret_n", "A_ret_m",
    "c_lin_n", "c_lin_m", "mu_c", "l_a0_n", "l_a0_m", "l_b0_n", "l_b0_m", "K_st",
    "rho", "S", "b", "c_bar", "C_L0", "C_La", "C_D0", "K_ge", "C_Yb",
    "C_lb", "C_lp", "C_lr", "C_m0", "C_ma", "C_mq", "C_nb", "C_nr", "x_a", "z_a",
    "a_v", "eta_v", "l_r", "z_r", "k_r",
    "S_t", "a_t", "i_t", "c_t", "eta_t",
    "chute_CDS", "chute_height", "z_T",
    "eps_v", "eps_b", "eps_s", "eps_z",
)  # fmt: skip

INDEX: dict[str, int] = {name: i for i, name in enumerate(KERNEL_FIELDS)}
THRUST = len(KERNEL_FIELDS)
"""Slot of the thrust F_t [N] in the packed vector."""
N_PACKED = THRUST + 1

# Per-gear index tuples (nose set, main set), in the order the gear kernel unpacks them.
_GEAR_KEYS = (
    "k_z{}", "c_z{}",
    "tyre_{}_c2", "tyre_{}_c1", "tyre_{}_d2", "tyre_{}_d1", "tyre_{}_d0",
    "tyre_{}_kf", "tyre_{}_kb", "tyre_{}_nd", "tyre_{}_floor",
    "A_a_{}", "P0_{}", "V_gas_{}", "s_max_{}",
    "A_h_{}", "A_d_{}", "A_hs_{}", "A_ret_{}", "c_lin_{}", "l_a0_{}", "l_b0_{}",
    "z_{}0", "R_{}",
)  # fmt: skip
GEAR_N = tuple(INDEX[k.format("n")] for k in _GEAR_KEYS)
GEAR_M = tuple(INDEX[k.format("m")] for k in _GEAR_KEYS)


def pack(params, thrust: float) -> np.ndarray:
    """Flat float vector of the kernel fields (fixed order) plus the thrust [N] in the last slot."""
    pv = np.empty(N_PACKED)
    for i, name in enumerate(KERNEL_FIELDS):
        pv[i] = getattr(params, name)
    pv[THRUST] = thrust
    return pv


# -- scalar laws ----------------------------------------------------------------------
@njit(cache=True)
def tanh(y):
    """Overflow-safe tanh for real and complex arguments (numba's complex tanh overflows)."""
    if y.real >= 0.0:
        e = np.exp(-2.0 * y)
        return (1.0 - e) / (1.0 + e)
    e = np.exp(2.0 * y)
    return (e - 1.0) / (e + 1.0)


@njit(cache=True)
def softplus(y, w):
    """Smooth ``max(0, y)`` of width ``w`` (same units as ``y``); error below ``w ln 2``."""
    if y.real > 0.0:
        return y + w * np.log(1.0 + np.exp(-y / w))
    return w * np.log(1.0 + np.exp(y / w))


@njit(cache=True)
def sigmoid(y, w):
    """Derivative of :func:`softplus` with respect to ``y``: a smooth unit step."""
    if y.real > 0.0:
        return 1.0 / (1.0 + np.exp(-y / w))
    e = np.exp(y / w)
    return e / (1.0 + e)


@njit(cache=True)
def smooth_step(y, w):
    """Smooth Heaviside ``0.5 (1 + tanh(y/w))``."""
    return 0.5 * (1.0 + tanh(y / w))


@njit(cache=True)
def signed_square(y):
    """``y |y|`` evaluated analytically on each side of 0 (C¹ across 0)."""
    if y.real >= 0.0:
        return y * y
    return -y * y


@njit(cache=True)
def smooth_atan2(y, x, eps):
    """``atan2(y, x)`` regularised: ``2 atan(y / (sqrt(x² + y² + eps²) + x))``.

    Equal to atan2 to O(eps²/V²) for x > 0, smooth everywhere except a steep (width ~eps)
    transition on the negative x axis; ``eps`` in the units of x and y.

    For ``Re x <= 0`` the same function is evaluated as ``2 atan(y (R - x) / (y² + eps²))``,
    R = sqrt(x² + y² + eps²) (multiply by (R - x)/(R - x) and use R² - x² = y² + eps²). The
    textbook form cancels there: with |y| < 1e-8 |x|, R + x rounds to exactly 0 and the kernel
    raised ZeroDivisionError (a Newton trial state of the multibody settle with u = -3.9e12,
    v_fin = -4e4 m/s). The rewritten denominator is >= eps² > 0. Both forms are the same
    analytic function, so the value is unchanged (bit for bit for x > 0) and complex-step
    derivatives stay exact on both sides of the switch.
    """
    R = np.sqrt(x * x + y * y + eps * eps)
    if x.real > 0.0:
        return 2.0 * np.arctan(y / (R + x))
    return 2.0 * np.arctan(y * (R - x) / (y * y + eps * eps))


# -- oleo-pneumatic strut (model_spec §3.5) ---------------------------------------------------
@njit(cache=True)
def air_spring_force(s, A_a, P0, V_gas, n_poly, P_atm):
    """Polytropic air spring ``A_a [P0 (V/(V - A_a s))^n - P_atm]`` [N]; s stroke [m]."""
    return A_a * (P0 * (V_gas / (V_gas - A_a * s)) ** n_poly - P_atm)


@njit(cache=True)
def air_spring_stroke(F, A_a, P0, V_gas, n_poly, P_atm):
    """Closed-form inverse of :func:`air_spring_force`: the stroke [m] carrying force F [N]."""
    return V_gas / A_a * (1.0 - (P0 / (F / A_a + P_atm)) ** (1.0 / n_poly))


@njit(cache=True)
def end_stop_force(s, s_max, K_st, eps_z):
    """Smooth penalty stops at s = 0 and s = s_max: ``K_st [sp(s - s_max) - sp(-s)]`` [N]."""
    return K_st * (softplus(s - s_max, eps_z) - softplus(-s, eps_z))


@njit(cache=True)
def oil_coefficient(rho_oil, A_h, C_d, A_d, A_hs, C_ds, A_ret):
    """Quadratic orifice coefficient c_o of both orifices [N s²/m²] (model_spec §3.5)."""
    return rho_oil * (A_h**3 / (2.0 * (C_d * A_d) ** 2) + A_hs**3 / (2.0 * (C_ds * A_ret) ** 2))


@njit(cache=True)
def bearing_factor(s, l_a0, l_b0):
    """``(|N_u| + |N_l|) / F_h`` for the bearing reactions, with l_a = l_a0 - s, l_b = l_b0 + s.

    N_u = F_h l_a/l_b and N_l = F_h (l_a + l_b)/l_b are both non-negative for l_a, l_b > 0
    (guaranteed for 0 <= s <= s_max by the parameter checks), so the absolute values are
    written without kinks.
    """
    l_a = l_a0 - s
    l_b = l_b0 + s
    return (2.0 * l_a + l_b) / l_b


@njit(cache=True)
def strut_friction_force(s, sdot, F_h, mu_c, l_a0, l_b0, eps_s):
    """Bearing Coulomb friction ``mu_c (|N_u| + |N_l|) tanh(sdot/eps_s)`` [N]."""
    return mu_c * F_h * bearing_factor(s, l_a0, l_b0) * tanh(sdot / eps_s)


@njit(cache=True)
def oleo_force(
    s,
    sdot,
    F_h,
    A_a,
    P0,
    V_gas,
    n_poly,
    P_atm,
    c_o,
    c_lin,
    mu_c,
    l_a0,
    l_b0,
    s_max,
    K_st,
    eps_s,
    eps_z,
):
    """Total strut force F_s = F_air + F_oil + F_f + F_st [N], positive compressing the tyre."""
    return (
        air_spring_force(s, A_a, P0, V_gas, n_poly, P_atm)
        + c_o * signed_square(sdot)
        + c_lin * sdot
        + strut_friction_force(s, sdot, F_h, mu_c, l_a0, l_b0, eps_s)
        + end_stop_force(s, s_max, K_st, eps_z)
    )


@njit(cache=True)
def stroke_rate_closed_form(R0, K, c_o):
    """Root of ``c_o sdot|sdot| + K sdot = R0`` (model_spec §3.5), analytic on each side of 0.

    Written as ``2 R0 / (K + sqrt(K² + 4 c_o |R0|))``, the cancellation-free form of
    ``sgn(R0)(-K + sqrt(K² + 4 c_o |R0|)) / (2 c_o)``; valid also for c_o = 0.
    """
    if R0.real >= 0.0:
        return 2.0 * R0 / (K + np.sqrt(K * K + 4.0 * c_o * R0))
    return 2.0 * R0 / (K + np.sqrt(K * K - 4.0 * c_o * R0))


# -- tyre (model_spec §3.4, §3.6, §3.7, §11, §12) ---------------------------------------------
@njit(cache=True)
def tyre_vertical_force(delta, delta_dot, k_z, c_z, eps_z):
    """Smooth ``max(0, k_z δ + c_z δ̇)`` with contact switch (δ ≤ 0 -> 0) [N].

    softplus of width ``k_z eps_z`` (force units) times ``smooth_step(δ, eps_z)``.
    """
    return softplus(k_z * delta + c_z * delta_dot, k_z * eps_z) * smooth_step(delta, eps_z)


@njit(cache=True)
def tyre_vertical_force_ddot(delta, delta_dot, k_z, c_z, eps_z):
    """Partial derivative of :func:`tyre_vertical_force` with respect to δ̇ [N s/m]."""
    return c_z * sigmoid(k_z * delta + c_z * delta_dot, k_z * eps_z) * smooth_step(delta, eps_z)


@njit(cache=True)
def effective_slip(v_x, v_y, eps_b):
    """Slip reflected about ±90°: ``atan(v_y / sqrt(v_x² + eps_b²))`` [rad]."""
    return np.arctan(v_y / np.sqrt(v_x * v_x + eps_b * eps_b))


@njit(cache=True)
def tyre_peak_force(P, c2, c1):
    """Rankin peak lateral force ``f_ymax = c2 P² + c1 P`` [N]."""
    return (c2 * P + c1) * P


@njit(cache=True)
def tyre_saturation_slip(P, d2, d1, d0):
    """Rankin saturation slip ``beta_sat = d2 P² + d1 P + d0`` [deg]."""
    return (d2 * P + d1) * P + d0


@njit(cache=True)
def tyre_shape(x, nd, floor):
    """Normalised lateral curve g(x), x = slip / (k_b beta_sat) (model_spec §11, §12).

    ``2x/(1+x²)`` up to the peak |x| = 1; beyond it ``sgn(x)(fl + (1-fl)|2x/(1+x²)|^nd)``.
    C¹ at the peak (the slope of 2x/(1+x²) vanishes there); Rankin's curve for nd=1, fl=0.
    """
    r = 2.0 * x / (1.0 + x * x)
    if x.real > 1.0:
        return floor + (1.0 - floor) * r**nd
    if x.real < -1.0:
        return -(floor + (1.0 - floor) * (-r) ** nd)
    return r


@njit(cache=True)
def tyre_lateral_law(slip, P, c2, c1, d2, d1, d0, kf, kb, nd, floor):
    """Lateral-force law ``F_y(slip; P) = k_f f_ymax(P) g(slip/(k_b beta_sat(P)))`` [N].

    ``slip`` is the (reflected) slip angle in rad; odd in ``slip``. The force *on the wheel*
    along its lateral axis is ``-F_y`` (it opposes the lateral slip).
    """
    beta_sat = kb * tyre_saturation_slip(P, d2, d1, d0)
    return kf * tyre_peak_force(P, c2, c1) * tyre_shape(slip * RAD2DEG / beta_sat, nd, floor)


@njit(cache=True)
def rolling_friction_force(v_x, P, mu, eps_v):
    """Rolling friction on the wheel along its heading ``-mu P tanh(v_x/eps_v)`` [N]."""
    return -mu * P * tanh(v_x / eps_v)


_F8 = "float64"


def _sig(n: int) -> list[str]:
    return [f"{_F8}({', '.join([_F8] * n)})"]


# -- array ufuncs (broadcasting) ----------------------------------------------------------------
@vectorize(_sig(6), cache=True)
def _u_air(s, A_a, P0, V_gas, n_poly, P_atm):
    return air_spring_force(s, A_a, P0, V_gas, n_poly, P_atm)


@vectorize(_sig(6), cache=True)
def _u_air_inv(F, A_a, P0, V_gas, n_poly, P_atm):
    return air_spring_stroke(F, A_a, P0, V_gas, n_poly, P_atm)


@vectorize(_sig(4), cache=True)
def _u_stop(s, s_max, K_st, eps_z):
    return end_stop_force(s, s_max, K_st, eps_z)


@vectorize(_sig(7), cache=True)
def _u_fric(s, sdot, F_h, mu_c, l_a0, l_b0, eps_s):
    return strut_friction_force(s, sdot, F_h, mu_c, l_a0, l_b0, eps_s)


@vectorize(_sig(17), cache=True)
def _u_oleo(s, sdot, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o, c_lin, mu_c, l_a0, l_b0, s_max,
            K_st, eps_s, eps_z):  # fmt: skip
    return oleo_force(s, sdot, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o, c_lin, mu_c, l_a0,
                         l_b0, s_max, K_st, eps_s, eps_z)  # fmt: skip


@vectorize(_sig(3), cache=True)
def _u_closed(R0, K, c_o):
    return stroke_rate_closed_form(R0, K, c_o)


@vectorize(_sig(5), cache=True)
def _u_vert(delta, delta_dot, k_z, c_z, eps_z):
    return tyre_vertical_force(delta, delta_dot, k_z, c_z, eps_z)


@vectorize(_sig(3), cache=True)
def _u_slip(v_x, v_y, eps_b):
    return effective_slip(v_x, v_y, eps_b)


@vectorize(_sig(11), cache=True)
def _u_lat(slip, P, c2, c1, d2, d1, d0, kf, kb, nd, floor):
    return tyre_lateral_law(slip, P, c2, c1, d2, d1, d0, kf, kb, nd, floor)


@njit(cache=True)
def _side_force_scalar(v_x, v_y, P, eps_b, c2, c1, d2, d1, d0, kf, kb, nd, floor):
    slip = effective_slip(v_x, v_y, eps_b)
    return -tyre_lateral_law(slip, P, c2, c1, d2, d1, d0, kf, kb, nd, floor)


@vectorize(_sig(13), cache=True)
def _u_side(v_x, v_y, P, eps_b, c2, c1, d2, d1, d0, kf, kb, nd, floor):
    return _side_force_scalar(v_x, v_y, P, eps_b, c2, c1, d2, d1, d0, kf, kb, nd, floor)


@vectorize(_sig(4), cache=True)
def _u_roll(v_x, P, mu, eps_v):
    return rolling_friction_force(v_x, P, mu, eps_v)


@njit(cache=True)
def _series_residual(sdot, s, P_lin0, c_series, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o, c_lin,
                     mu_c, l_a0, l_b0, s_max, K_st, eps_s, eps_z):  # fmt: skip
    return (
        oleo_force(s, sdot, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o, c_lin, mu_c, l_a0, l_b0,
                      s_max, K_st, eps_s, eps_z)
        - P_lin0 + c_series * sdot
    )  # fmt: skip


@njit(cache=True)
def _series_rate(s, P_lin0, c_series, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o, c_lin, mu_c,
                 l_a0, l_b0, s_max, K_st, eps_s, eps_z):  # fmt: skip
    # float-only helper of laws.series_stroke_rate (uses abs/min/max: never complex-stepped).
    # Closed form without friction, then bracketed Newton (the residual increases strictly).
    R0 = (
        P_lin0
        - air_spring_force(s, A_a, P0, V_gas, n_poly, P_atm)
        - end_stop_force(s, s_max, K_st, eps_z)
    )
    x = stroke_rate_closed_form(R0, c_series + c_lin, c_o)
    if mu_c == 0.0 or F_h == 0.0:
        return x
    # friction has the sign of sdot, so the root lies between 0 and the friction-free root
    lo, hi = min(0.0, x), max(0.0, x)
    for _ in range(100):
        r = _series_residual(x, s, P_lin0, c_series, F_h, A_a, P0, V_gas, n_poly, P_atm, c_o,
                             c_lin, mu_c, l_a0, l_b0, s_max, K_st, eps_s, eps_z)  # fmt: skip
        if r > 0.0:
            hi = x
        else:
            lo = x
        d = (2.0 * c_o * abs(x) + c_lin + c_series
             + mu_c * F_h * bearing_factor(s, l_a0, l_b0) / eps_s
             / math.cosh(x / eps_s) ** 2)  # fmt: skip
        xn = x - r / d
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-15 * (1.0 + abs(x)) or hi - lo <= 1e-16 * (1.0 + abs(x)):
            return xn
        x = xn
    return x


# -- the model right-hand side ------------------------------------------------------------
N_RED = 12
N_FULL = 15

# per gear: P, f_x, f_y, v_x, v_y, sdot, delta, slip_eff  (gears n, ml, mr)
_GEAR_AUX = ("P", "fx", "fy", "vx", "vy", "sdot", "delta", "slip_eff")
AUX_NAMES: tuple[str, ...] = (
    *(f"{q}_{g}" for g in ("n", "ml", "mr") for q in _GEAR_AUX),
    *("alpha", "beta_aero", "P_r", "lift", "drag", "psi_dot"),
)
N_AUX = len(AUX_NAMES)
_NG = len(_GEAR_AUX)

# scalar slots read by the kernel (numba freezes these module globals at compile time)
_STEER = INDEX["steer_angle"]
_MU = INDEX["mu"]
_SR = INDEX["rudder_area"]
_MASS = INDEX["mass"]
_IX = INDEX["Ix"]
_IY = INDEX["Iy"]
_IZ = INDEX["Iz"]
_G = INDEX["g"]
_AN = INDEX["a_n"]
_AM = INDEX["a_m"]
_BW = INDEX["b_w"]
_NPOLY = INDEX["n_poly"]
_PATM = INDEX["P_atm"]
_RHOOIL = INDEX["rho_oil"]
_CD = INDEX["C_d"]
_CDS = INDEX["C_ds"]
_MUC = INDEX["mu_c"]
_KST = INDEX["K_st"]
_RHO = INDEX["rho"]
_S = INDEX["S"]
_B = INDEX["b"]
_CBAR = INDEX["c_bar"]
_CL0 = INDEX["C_L0"]
_CLA = INDEX["C_La"]
_CD0 = INDEX["C_D0"]
_KGE = INDEX["K_ge"]
_CYB = INDEX["C_Yb"]
_CLB = INDEX["C_lb"]
_CLP = INDEX["C_lp"]
_CLR = INDEX["C_lr"]
_CM0 = INDEX["C_m0"]
_CMA = INDEX["C_ma"]
_CMQ = INDEX["C_mq"]
_CNB = INDEX["C_nb"]
_CNR = INDEX["C_nr"]
_XA = INDEX["x_a"]
_ZA = INDEX["z_a"]
_AV = INDEX["a_v"]
_ETAV = INDEX["eta_v"]
_LR = INDEX["l_r"]
_ZR = INDEX["z_r"]
_KR = INDEX["k_r"]
_ST = INDEX["S_t"]
_AT = INDEX["a_t"]
_IT = INDEX["i_t"]
_CT = INDEX["c_t"]
_ETAT = INDEX["eta_t"]
_CHUTE = INDEX["chute_CDS"]
_CHH = INDEX["chute_height"]
_ZT = INDEX["z_T"]
_EPSV = INDEX["eps_v"]
_EPSB = INDEX["eps_b"]
_EPSS = INDEX["eps_s"]
_EPSZ = INDEX["eps_z"]
_FT = THRUST


@njit(cache=True)
def _airframe(u, v, w, p, q, r, pv, aux):
    """Non-gear, non-gravity loads (X, Y, Z, L, M, N) about the CG; writes 5 aux slots."""
    rho = pv[_RHO]
    S = pv[_S]
    b = pv[_B]
    cb = pv[_CBAR]
    eps = pv[_EPSB]
    V2 = u * u + v * v + w * w
    qbar = 0.5 * rho * V2
    Va = np.sqrt(V2 + eps * eps)  # regular speed for the damping terms (exact to O(eps²/V²))
    alpha = smooth_atan2(w, u, eps)
    beta = np.arctan(v / np.sqrt(u * u + w * w + eps * eps))  # asin(v/V_a), regularised
    CL = pv[_CL0] + pv[_CLA] * alpha
    CD = pv[_CD0] + pv[_KGE] * CL * CL
    CY = pv[_CYB] * beta
    Lf = qbar * S * CL
    Df = qbar * S * CD
    Yf = qbar * S * CY
    ca = np.cos(alpha)
    sa = np.sin(alpha)
    cbt = np.cos(beta)
    sbt = np.sin(beta)
    X = -Df * ca * cbt - Yf * ca * sbt + Lf * sa
    Y = -Df * sbt + Yf * cbt
    Z = -Df * sa * cbt - Yf * sa * sbt - Lf * ca
    quarter = 0.25 * rho * Va * S
    Lm = qbar * S * b * pv[_CLB] * beta + quarter * b * b * (pv[_CLP] * p + pv[_CLR] * r)
    Mm = qbar * S * cb * (pv[_CM0] + pv[_CMA] * alpha) + quarter * cb * cb * pv[_CMQ] * q
    Nm = qbar * S * b * pv[_CNB] * beta + quarter * b * b * pv[_CNR] * r
    # aerodynamic forces act at r_a = (x_a, 0, z_a)
    xa = pv[_XA]
    za = pv[_ZA]
    Lm += -za * Y
    Mm += za * X - xa * Z
    Nm += xa * Y
    # fin / rudder side force with the fin's local sideslip (yaw- and roll-rate terms)
    lr = pv[_LR]
    zr = pv[_ZR]
    v_fin = v - r * lr + p * zr
    beta_r = smooth_atan2(v_fin, u, eps)
    Pr = -pv[_KR] * qbar * pv[_ETAV] * pv[_SR] * pv[_AV] * beta_r
    Y += Pr
    Lm += zr * Pr
    Nm += -lr * Pr
    # tail lift: q̄ η S_t a_t (α + i_t) + ½ ρ V_a η S_t a_t c_t q (the q c_t/V_a term, regular)
    ct = pv[_CT]
    kt = pv[_ETAT] * pv[_ST] * pv[_AT]
    Lt = qbar * kt * (alpha + pv[_IT]) + 0.5 * rho * Va * kt * ct * q
    Z += -Lt
    Mm += -ct * Lt
    # drag chute (along -x, attached chute_height above the CG) and thrust (z_T below the CG)
    Fc = qbar * pv[_CHUTE]
    X += -Fc + pv[_FT]
    Mm += pv[_CHH] * Fc + pv[_ZT] * pv[_FT]
    aux[0] = alpha
    aux[1] = beta
    aux[2] = Pr
    aux[3] = Lf
    aux[4] = Df
    return X, Y, Z, Lm, Mm, Nm


@njit(cache=True)
def airframe_loads_kernel(u, v, w, p, q, r, pv):
    """Float entry point of :func:`_airframe` for the public laws (no aux)."""
    aux = np.empty(5)
    return _airframe(u, v, w, p, q, r, pv, aux)


@njit(cache=True)
def _balance(sd, s, delta, dd0, cc, vx, slip, pv, G, co):
    """Series residual F_s(s, sd, F_h) - P(sd) of the massless wheel (model_spec §3.5).

    P(sd) is the smooth tyre law at the deflection rate ``dd0 - sd cc``; the bearing friction
    sees the horizontal tyre force at that load, F_h = sqrt(f_x² + f_y² + F_e²) - F_e with
    F_e = k_z eps_z (a smooth |f|, exact to F_e; skipped when mu_c = 0).
    """
    kz = pv[G[0]]
    ez = pv[_EPSZ]
    muc = pv[_MUC]
    P = tyre_vertical_force(delta, dd0 - sd * cc, kz, pv[G[1]], ez)
    Fh = 0.0 * P
    if muc.real != 0.0:
        fx = rolling_friction_force(vx, P, pv[_MU], pv[_EPSV])
        fy = tyre_lateral_law(slip, P, pv[G[2]], pv[G[3]], pv[G[4]], pv[G[5]], pv[G[6]],
                                 pv[G[7]], pv[G[8]], pv[G[9]], pv[G[10]])  # fmt: skip
        Fe = kz * ez
        Fh = np.sqrt(fx * fx + fy * fy + Fe * Fe) - Fe
    Fs = oleo_force(s, sd, Fh, pv[G[11]], pv[G[12]], pv[G[13]], pv[_NPOLY], pv[_PATM], co,
                       pv[G[19]], muc, pv[G[20]], pv[G[21]], pv[G[14]], pv[_KST], pv[_EPSS],
                       ez)  # fmt: skip
    return Fs - P


@njit(cache=True)
def _stroke_rate(s, delta, dd0, cc, vx, slip, pv, G, co, memo, gi, mode):
    """Stroke rate from the series balance F_s(s, sdot) = P (model_spec §3.5).

    Real root: the closed form of §3.5 (exact for mu_c = 0 in full contact, where the softplus
    is the identity to round-off), refined, if its residual is not at round-off, by bracketed
    Newton on the exact smooth balance (unique root: the residual increases strictly). Then
    one Newton step in the arguments' type: a polish for floats; for complex arguments it
    carries the exact implicit-function derivative while the real part stays the root. The
    residual's derivative in sdot is itself a complex step, so Newton is quadratic.

    ``memo`` (float, 6) holds the real root and the residual's slope of gear ``gi`` at slots
    ``gi`` and ``3 + gi``: ``mode`` 1 stores them, 2 reuses them, 0 ignores ``memo``. The
    complex-step Jacobian steps one state at a time, and the real parts of every direction are
    the same state, so its root and slope are found once per state (mode 1 for the first
    direction, 2 for the others) instead of once per direction; only the last Newton step,
    which carries the derivative, is taken in each direction.
    """
    if mode == 2:
        x = memo[gi]
        dres = memo[3 + gi]
        if dres <= 0.0:
            return x + 0.0 * s
        rT = _balance(x + 0.0 * s, s, delta, dd0, cc, vx, slip, pv, G, co)
        return x - rT / dres
    pr = pv.real
    sr = s.real
    dr = delta.real
    d0r = dd0.real
    ccr = cc.real
    vxr = vx.real
    slr = slip.real
    cor = co.real
    kz = pr[G[0]]
    cz = pr[G[1]]
    ez = pr[_EPSZ]
    raw0 = kz * dr + cz * d0r
    R0 = (raw0 - air_spring_force(sr, pr[G[11]], pr[G[12]], pr[G[13]], pr[_NPOLY], pr[_PATM])
          - end_stop_force(sr, pr[G[14]], pr[_KST], ez))  # fmt: skip
    x = stroke_rate_closed_form(R0, cz * ccr + pr[G[19]], cor)
    h = 1e-30
    r = _balance(x, sr, dr, d0r, ccr, vxr, slr, pr, G, cor)
    tol = 1e-14 * (1.0 + abs(raw0))
    if abs(r) > tol:
        step = max(abs(x), 1e-3)
        if r > 0.0:
            hi = x
            lo = x - step
            for _ in range(200):
                if _balance(lo, sr, dr, d0r, ccr, vxr, slr, pr, G, cor) < 0.0:
                    break
                hi = lo
                step *= 2.0
                lo = lo - step
        else:
            lo = x
            hi = x + step
            for _ in range(200):
                if _balance(hi, sr, dr, d0r, ccr, vxr, slr, pr, G, cor) > 0.0:
                    break
                lo = hi
                step *= 2.0
                hi = hi + step
        for _ in range(200):
            rc = _balance(x + 1j * h, sr, dr, d0r, ccr, vxr, slr, pr, G, cor)
            r = rc.real
            if abs(r) <= tol:
                break
            if r > 0.0:
                hi = x
            else:
                lo = x
            d = rc.imag / h
            xn = x - r / d if d > 0.0 else 0.5 * (lo + hi)
            if not (lo < xn < hi):
                xn = 0.5 * (lo + hi)
            if hi - lo <= 1e-15 * (1.0 + abs(x)):
                x = xn
                break
            x = xn
    rc = _balance(x + 1j * h, sr, dr, d0r, ccr, vxr, slr, pr, G, cor)
    dres = rc.imag / h
    if mode == 1:
        memo[gi] = x
        memo[3 + gi] = dres
    if dres <= 0.0:  # degenerate (no damping at all): keep the root, no derivative
        return x + 0.0 * s
    rT = _balance(x + 0.0 * s, s, delta, dd0, cc, vx, slip, pv, G, co)
    return x - rT / dres


@njit(cache=True)
def _eval(x, pv, out, aux, full):
    """Right-hand side at state x (length 12, or 15 when ``full``) into ``out``; fills ``aux``."""
    _eval_memo(x, pv, out, aux, full, np.empty(6), 0)


@njit(cache=True)
def _eval_memo(x, pv, out, aux, full, memo, mode):
    """:func:`_eval` with the stroke-rate roots memo of :func:`_stroke_rate` (``mode`` 0-2)."""
    u = x[0]
    v = x[1]
    w = x[2]
    p = x[3]
    q = x[4]
    r = x[5]
    phi = x[6]
    th = x[7]
    Zg = x[8]
    sph = np.sin(phi)
    cph = np.cos(phi)
    sth = np.sin(th)
    cth = np.cos(th)
    # C_gb with psi = 0 (psi is cyclic): rows R0 = (cth, sph sth, cph sth), R1 = (0, cph, -sph),
    # R2 = (-sth, sph cth, cph cth)
    phid = p + (q * sph + r * cph) * sth / cth
    thd = q * cph - r * sph
    psid = (q * sph + r * cph) / cth
    Zgd = -sth * u + sph * cth * v + cph * cth * w
    cc = cph * cth
    mass = pv[_MASS]
    grav = mass * pv[_G]
    Fx = -grav * sth
    Fy = grav * sph * cth
    Fz = grav * cph * cth
    Lm = 0.0 * u
    Mm = 0.0 * u
    Nm = 0.0 * u
    mu = pv[_MU]
    epsv = pv[_EPSV]
    epsb = pv[_EPSB]
    epsz = pv[_EPSZ]
    steer = pv[_STEER]
    half = 0.5 * pv[_BW]
    for gi in range(3):
        if gi == 0:
            G = GEAR_N
            xi = pv[_AN]
            yi = 0.0 * u
            cl = np.cos(steer)
            sl = np.sin(steer)
        else:
            G = GEAR_M
            xi = -pv[_AM]
            yi = -half if gi == 1 else half
            cl = 1.0 + 0.0 * u
            sl = 0.0 * u
        kz = pv[G[0]]
        cz = pv[G[1]]
        c2 = pv[G[2]]
        c1 = pv[G[3]]
        d2 = pv[G[4]]
        d1 = pv[G[5]]
        d0 = pv[G[6]]
        kf = pv[G[7]]
        kb = pv[G[8]]
        nd = pv[G[9]]
        fl = pv[G[10]]
        co = oil_coefficient(pv[_RHOOIL], pv[G[15]], pv[_CD], pv[G[16]], pv[G[17]], pv[_CDS],
                                pv[G[18]])  # fmt: skip
        z0 = pv[G[22]]
        Rt = pv[G[23]]
        s = x[9 + gi]
        zs = z0 - s
        # tyre deflection, exact geometry (model_spec §3.4), and its rate at sdot = 0
        delta = Rt + Zg - xi * sth + yi * sph * cth + zs * cph * cth
        dd0 = (Zgd - xi * cth * thd + yi * (cph * cth * phid - sph * sth * thd)
               - zs * (sph * cth * phid + cph * sth * thd))  # fmt: skip
        # contact point in body axes and its velocity in the ground frame (horizontal part)
        h = zs + Rt - delta
        vb0 = u + q * h - r * yi
        vb1 = v + r * xi - p * h
        vb2 = w + p * yi - q * xi
        vg0 = cth * vb0 + sph * sth * vb1 + cph * sth * vb2
        vg1 = cph * vb1 - sph * vb2
        # wheel heading projected on the ground plane, normalised; lateral axis 90° right
        e0 = cth * cl + sph * sth * sl
        e1 = cph * sl
        ne = np.sqrt(e0 * e0 + e1 * e1)
        ex0 = e0 / ne
        ex1 = e1 / ne
        vx = vg0 * ex0 + vg1 * ex1
        vy = -vg0 * ex1 + vg1 * ex0
        slip = effective_slip(vx, vy, epsb)
        sd = _stroke_rate(s, delta, dd0, cc, vx, slip, pv, G, co, memo, gi, mode)
        P = tyre_vertical_force(delta, dd0 - sd * cc, kz, cz, epsz)
        fx = rolling_friction_force(vx, P, mu, epsv)
        fy = -tyre_lateral_law(slip, P, c2, c1, d2, d1, d0, kf, kb, nd, fl)
        # gear force: ground frame (fx ex + fy ey - P e_Z), rotated to body axes by C_gb^T
        Fg0 = fx * ex0 - fy * ex1
        Fg1 = fx * ex1 + fy * ex0
        Fg2 = -P
        Fb0 = cth * Fg0 - sth * Fg2
        Fb1 = sph * sth * Fg0 + cph * Fg1 + sph * cth * Fg2
        Fb2 = cph * sth * Fg0 - sph * Fg1 + cph * cth * Fg2
        Fx += Fb0
        Fy += Fb1
        Fz += Fb2
        Lm += yi * Fb2 - h * Fb1
        Mm += h * Fb0 - xi * Fb2
        Nm += xi * Fb1 - yi * Fb0
        out[9 + gi] = sd
        k = gi * _NG
        aux[k] = P
        aux[k + 1] = fx
        aux[k + 2] = fy
        aux[k + 3] = vx
        aux[k + 4] = vy
        aux[k + 5] = sd
        aux[k + 6] = delta
        aux[k + 7] = slip
    X, Y, Z, La, Ma, Na = _airframe(u, v, w, p, q, r, pv, aux[3 * _NG :])
    Fx += X
    Fy += Y
    Fz += Z
    Lm += La
    Mm += Ma
    Nm += Na
    Ix = pv[_IX]
    Iy = pv[_IY]
    Iz = pv[_IZ]
    out[0] = r * v - q * w + Fx / mass
    out[1] = p * w - r * u + Fy / mass
    out[2] = q * u - p * v + Fz / mass
    out[3] = (Lm - (Iz - Iy) * q * r) / Ix
    out[4] = (Mm - (Ix - Iz) * r * p) / Iy
    out[5] = (Nm - (Iy - Ix) * p * q) / Iz
    out[6] = phid
    out[7] = thd
    out[8] = Zgd
    aux[3 * _NG + 5] = psid
    if full:
        psi = x[12]
        cps = np.cos(psi)
        sps = np.sin(psi)
        out[12] = psid
        out[13] = (cth * cps * u + (sph * sth * cps - cph * sps) * v
                   + (cph * sth * cps + sph * sps) * w)  # fmt: skip
        out[14] = (cth * sps * u + (sph * sth * sps + cph * cps) * v
                   + (cph * sth * sps - sph * cps) * w)  # fmt: skip


# -- batches of states: serial row loops, and the same loops split over threads ------------
# A batch of m rows is cut into interleaved chunks (chunk c: rows c, c + nch, c + 2 nch, ...:
# the rows of a collocated orbit are its phases, and the cost per row varies along it, from
# 22 to 36 us for a Jacobian on the map's orbits; the two contiguous halves of an orbit
# differed by up to 7 % in cost, two interleaved sets by 1 %); each chunk runs the *serial*
# row loop with its own work buffers, so a row's arithmetic is the same compiled code
# whichever path (and thread) evaluates it, and the results are bit-for-bit those of the
# serial loop. The public
# entry points are plain Python, so that the choice can depend on run-time state:
#
# * batches below _PAR_MIN_* rows run serially. A 1-row call (the time integrators call the
#   right-hand side one state at a time, and the brute-force map runs such simulations in
#   several processes at once) never touches the thread pool: no launch overhead, no
#   oversubscription. The Python test costs ~0.17 us per call (2.0 us for the kernel alone;
#   not measurable in a 100 s simulate run, 0.59 s either way).
# * numba's thread count (``numba.set_num_threads`` / NUMBA_NUM_THREADS) is honoured: with
#   one thread everything runs serially, without the pool.
# * in a process created by fork() the serial path is always taken: numba's ``omp`` layer
#   (GNU OpenMP, what numba picks here when TBB is absent) kills a forked child that launches
#   a parallel region once the parent had used it, and fork-based worker pools are process-
#   level parallel already.
# * otherwise each kernel picks the path that is faster *now* (:class:`_PathChooser`): on an
#   idle 2-core machine the threaded loop is ~2x faster, but when another process holds the
#   second core a fork-join loop waits for its descheduled worker - measured on the shared
#   development machine (omp layer): the 4058 160-row rhs batches of the map's cycle family
#   took 17.5 s instead of 0.8 s, its jac batches 6.7 s instead of 3.0 s.
#
# Costs on the 2-core development machine (omp layer, idle): a launch costs ~1-2 us while
# the pool's threads still spin after a previous parallel call, ~0.1-1 ms once they sleep (a
# virtual machine's wake-up); a row ~1.7 us (rhs), ~5 us (dfdpv, 3 slots), ~24 us (jac).
# Back-to-back 160-row calls run ~1.9-2x faster threaded; inside the map's cycle family,
# where calls are ms apart, the chooser ran the jac batches threaded (13-17 us per row) and
# most rhs batches serially.
_PAR_MIN_ROWS = 32
_PAR_MIN_ROWS_CS = 4  # complex-step kernels (jac, dfdpv): ~12x the work per row
_MAX_CHUNKS = 16
_FORKED = [False]


def _mark_forked() -> None:
    _FORKED[0] = True


os.register_at_fork(after_in_child=_mark_forked)


def _threads_usable() -> bool:
    """Whether the parallel loops may be used in this process (see the note above)."""
    return not _FORKED[0] and numba.get_num_threads() > 1


_PROBE_INTERVAL = 0.5  # [s] shortest wall time between probes of the path not in use
_MAX_PROBE_INTERVAL = 8.0  # [s] longest
_EMA_WEIGHT = 0.25  # weight of a new measurement in the running time per row


class _PathChooser:
    """Serial or threaded loop for one kernel, from the measured wall time per row of each.

    Both paths give the same bits, so the choice only affects speed. The path with the lower
    time per row is used; the other one is run once more ("probed") when it has not run for
    ``interval`` seconds, so a change of load (another process taking or releasing the second
    core) is followed. A probe that confirms the choice doubles the interval (up to
    ``_MAX_PROBE_INTERVAL``: under a steady load a losing threaded probe, which can cost ~20
    serial calls, stays rare); one that changes it resets the interval to
    ``_PROBE_INTERVAL``. A measurement replaces an estimate older than ``_PROBE_INTERVAL``
    (stale: the load may have changed; the first threaded call also starts the pool) and is
    averaged (weight ``_EMA_WEIGHT``) into a recent one. The threaded path is measured first.
    ``now`` is ``time.perf_counter()``.
    """

    __slots__ = ("interval", "last", "per_row")

    def __init__(self) -> None:
        self.per_row = [math.nan, math.nan]  # [s per row] serial, threaded
        self.last = [-math.inf, -math.inf]  # when each path last ran
        self.interval = _PROBE_INTERVAL

    def _best(self) -> int:
        """Index of the path in use (1: threaded); measure the unmeasured one first."""
        serial, threaded = self.per_row
        if math.isnan(threaded):
            return 1
        if math.isnan(serial):
            return 0
        return int(threaded < serial)

    def threaded(self, now: float) -> bool:
        """Whether the next call should take the threaded path."""
        best = self._best()
        other = 1 - best
        if not math.isnan(self.per_row[other]) and now - self.last[other] > self.interval:
            return bool(other)
        return bool(best)

    def record(self, threaded: bool, per_row: float, now: float) -> None:
        """Account one call of the given path that took ``per_row`` seconds per row."""
        i = int(threaded)
        probe = not math.isnan(self.per_row[1 - i]) and i != self._best()
        if now - self.last[i] > _PROBE_INTERVAL:  # stale (or none): replace
            self.per_row[i] = per_row
        else:
            self.per_row[i] += _EMA_WEIGHT * (per_row - self.per_row[i])
        self.last[i] = now
        if probe:
            won = self._best() == i
            self.interval = _PROBE_INTERVAL if won else min(2 * self.interval, _MAX_PROBE_INTERVAL)


_CHOOSERS = {name: _PathChooser() for name in ("rhs", "jac", "dfdpv")}


def _batched(name: str, serial, threaded, X: np.ndarray, *args) -> np.ndarray:
    """Run ``serial(X, *args)`` or ``threaded(X, *args)`` as kernel ``name``'s chooser says."""
    chooser = _CHOOSERS[name]
    t0 = time.perf_counter()
    use = chooser.threaded(t0)
    out = threaded(X, *args) if use else serial(X, *args)
    t1 = time.perf_counter()
    chooser.record(use, (t1 - t0) / X.shape[0], t1)
    return out


@njit(cache=True)
def _n_chunks(m):
    """Chunks for ``m`` rows: at most ``_MAX_CHUNKS``, each allocating its buffers once.

    A fixed count, not one per thread: numba's ``get_num_threads`` inside a kernel is a
    dynamic global that disables the on-disk cache.
    """
    return min(m, _MAX_CHUNKS)


@njit(cache=True)
def _rhs_rows(X, pv, full, out, first, step):
    aux = np.empty(N_AUX)
    for i in range(first, X.shape[0], step):
        _eval(X[i], pv, out[i], aux, full)


@njit(cache=True, parallel=True)
def _rhs_par(X, pv, full, out):
    m = X.shape[0]
    nch = _n_chunks(m)
    for c in prange(nch):
        _rhs_rows(X, pv, full, out, c, nch)


@njit(cache=True)
def _rhs_serial(X, pv, full):
    m, n = X.shape
    out = np.empty((m, n))
    _rhs_rows(X, pv, full, out, 0, 1)
    return out


def rhs_batch(X: np.ndarray, pv: np.ndarray, full: bool) -> np.ndarray:
    """Right-hand sides of the rows of X (m, n) -> (m, n); the single state is a 1-row batch.

    Batches of at least ``_PAR_MIN_ROWS`` rows are split over numba's threads when that is
    currently the faster path (:class:`_PathChooser`; identical results either way); smaller
    ones, the 1-row calls of the time integrators included, always run serially.
    """
    if X.shape[0] >= _PAR_MIN_ROWS and _threads_usable():
        return _batched("rhs", _rhs_serial, _rhs_threaded, X, pv, full)
    return _rhs_serial(X, pv, full)


def _rhs_threaded(X, pv, full):
    out = np.empty(X.shape)
    _rhs_par(X, pv, full, out)
    return out


@njit(cache=True)
def aux_batch(X, pv, full):
    """Auxiliary outputs (AUX_NAMES) of the rows of X (m, n) -> (m, N_AUX).

    Serial on purpose: its batches are the samples of a simulation (``simulate`` computes
    its output channels with it), and the brute-force map runs simulations in several
    processes at once, so threads here would only oversubscribe the cores.
    """
    m, n = X.shape
    out = np.empty(n)
    aux = np.empty((m, N_AUX))
    for i in range(m):
        _eval(X[i], pv, out, aux[i], full)
    return aux


_H = 1e-20


@njit(cache=True)
def _jac_rows(X, pv, full, J, first, step):
    n = X.shape[1]
    xc = np.empty(n, dtype=np.complex128)
    outc = np.empty(n, dtype=np.complex128)
    aux = np.empty(N_AUX, dtype=np.complex128)
    memo = np.empty(6)
    for i in range(first, X.shape[0], step):
        for j in range(n):
            for k in range(n):
                xc[k] = X[i, k]
            xc[j] += 1j * _H
            _eval_memo(xc, pv, outc, aux, full, memo, 1 if j == 0 else 2)
            for k in range(n):
                J[i, k, j] = outc[k].imag / _H


@njit(cache=True, parallel=True)
def _jac_par(X, pv, full, J):
    m = X.shape[0]
    nch = _n_chunks(m)
    for c in prange(nch):
        _jac_rows(X, pv, full, J, c, nch)


@njit(cache=True)
def _jac_serial(X, pv, full):
    m, n = X.shape
    J = np.empty((m, n, n))
    _jac_rows(X, pv, full, J, 0, 1)
    return J


def jac_batch(X: np.ndarray, pv: np.ndarray, full: bool) -> np.ndarray:
    """Complex-step Jacobians d f/d x of the rows of X (m, n) -> (m, n, n) (exact to round-off).

    Per state, the real stroke-rate roots are found once for all directions (the memo of
    :func:`_stroke_rate`), and the parameter vector stays real (a real factor times a complex
    number has the same real and imaginary parts as with a zero imaginary part), so only the
    state-dependent work is done in complex arithmetic: about 40 % less time per state than a
    complex evaluation of everything per direction, with the same values to round-off.
    Batches of at least ``_PAR_MIN_ROWS_CS`` rows are split over numba's threads when that is
    currently faster (identical results, see the note above :func:`rhs_batch`).
    """
    if X.shape[0] >= _PAR_MIN_ROWS_CS and _threads_usable():
        return _batched("jac", _jac_serial, _jac_threaded, X, pv, full)
    return _jac_serial(X, pv, full)


def _jac_threaded(X, pv, full):
    m, n = X.shape
    J = np.empty((m, n, n))
    _jac_par(X, pv, full, J)
    return J


@njit(cache=True)
def dfdpv(x, pv, slots, full):
    """Complex-step derivatives d f/d pv[slot] at state x -> (n, len(slots))."""
    n = x.shape[0]
    D = np.empty((n, slots.shape[0]))
    xc = x.astype(np.complex128)
    outc = np.empty(n, dtype=np.complex128)
    aux = np.empty(N_AUX, dtype=np.complex128)
    for jj in range(slots.shape[0]):
        pc = pv.astype(np.complex128)
        pc[slots[jj]] += 1j * _H
        _eval(xc, pc, outc, aux, full)
        for k in range(n):
            D[k, jj] = outc[k].imag / _H
    return D


@njit(cache=True)
def _dfdpv_rows(X, pv, slots, full, D, first, step):
    n = X.shape[1]
    xc = np.empty(n, dtype=np.complex128)
    pc = pv.astype(np.complex128)
    outc = np.empty(n, dtype=np.complex128)
    aux = np.empty(N_AUX, dtype=np.complex128)
    memo = np.empty(6)
    for i in range(first, X.shape[0], step):
        for k in range(n):
            xc[k] = X[i, k]
        for jj in range(slots.shape[0]):
            s = slots[jj]
            pc[s] += 1j * _H
            _eval_memo(xc, pc, outc, aux, full, memo, 1 if jj == 0 else 2)
            pc[s] = pv[s]
            for k in range(n):
                D[i, k, jj] = outc[k].imag / _H


@njit(cache=True, parallel=True)
def _dfdpv_par(X, pv, slots, full, D):
    m = X.shape[0]
    nch = _n_chunks(m)
    for c in prange(nch):
        _dfdpv_rows(X, pv, slots, full, D, c, nch)


@njit(cache=True)
def _dfdpv_serial(X, pv, slots, full):
    m, n = X.shape
    D = np.empty((m, n, slots.shape[0]))
    _dfdpv_rows(X, pv, slots, full, D, 0, 1)
    return D


def dfdpv_batch(X: np.ndarray, pv: np.ndarray, slots: np.ndarray, full: bool) -> np.ndarray:
    """:func:`dfdpv` at the rows of X (m, n) -> (m, n, len(slots)), one parameter vector.

    The same complex steps as :func:`dfdpv`: the stepped slot is restored to its real value
    after each direction instead of re-copying the whole vector, and the stroke-rate roots of
    each state are found once for all slots (the memo of :func:`_stroke_rate`). Threads as
    :func:`jac_batch`.
    """
    if X.shape[0] >= _PAR_MIN_ROWS_CS and _threads_usable():
        return _batched("dfdpv", _dfdpv_serial, _dfdpv_threaded, X, pv, slots, full)
    return _dfdpv_serial(X, pv, slots, full)


def _dfdpv_threaded(X, pv, slots, full):
    D = np.empty((X.shape[0], X.shape[1], slots.shape[0]))
    _dfdpv_par(X, pv, slots, full, D)
    return D
