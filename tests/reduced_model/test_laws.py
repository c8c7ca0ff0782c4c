"""Constitutive laws (model_spec §3.4–§3.7, §3.12) against closed forms and stated properties."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reduced_model import laws, spec_parameters

PARAMS = spec_parameters()
GN = laws.gear_constants(PARAMS, "n")
GM = laws.gear_constants(PARAMS, "m")
DEG = math.pi / 180.0


@pytest.mark.parametrize("gc", [GN, GM], ids=["nose", "main"])
def test_tyre_law_zero_odd_peak_and_90_degree_value(gc: laws.GearConstants) -> None:
    for P in (2.0e3, 8.0e3, 30.0e3):
        assert laws.tyre_lateral_force(0.0, P, gc) == 0.0
        slips = np.linspace(-math.pi / 2, math.pi / 2, 2001)
        F = laws.tyre_lateral_force(slips, P, gc)
        np.testing.assert_allclose(F, -F[::-1], rtol=0, atol=1e-12 * np.abs(F).max())
        # the maximum is f_ymax, reached at beta_sat (closed form of the Rankin law)
        b_sat = laws.tyre_saturation_slip(P, gc)
        f_max = laws.tyre_peak_force(P, gc)
        assert laws.tyre_lateral_force(b_sat, P, gc) == pytest.approx(f_max, rel=1e-14)
        assert F.max() <= f_max * (1 + 1e-14)
        # the value at 90° is 2 beta_sat 90 / (beta_sat² + 8100) of f_ymax (spec §3.6)
        bs_deg = b_sat / DEG
        ratio = laws.tyre_lateral_force(math.pi / 2, P, gc) / f_max
        assert ratio == pytest.approx(2 * bs_deg * 90 / (bs_deg**2 + 8100), rel=1e-13)
    # the spec quotes about 0.30 (nose) and 0.15 (mains) at the 77 m/s loads
    P77 = 8283.0 if gc.gear == "n" else 29467.0
    r90 = laws.tyre_lateral_force(math.pi / 2, P77, gc) / laws.tyre_peak_force(P77, gc)
    assert r90 == pytest.approx(0.30 if gc.gear == "n" else 0.15, abs=0.01)


def test_tyre_peak_values_quoted_in_spec_table() -> None:
    # spec §6: at the 77 m/s loads nose f_ymax 7.07 kN at 14.0°, main 14.4 kN at 7.15°
    assert laws.tyre_peak_force(8283.0, GN) == pytest.approx(7.07e3, rel=5e-3)
    # the spec's "14.0°" drops the d2 P² term (13.8 + 2.8e-5·8283 = 14.03); with the full fit
    # of goghino/aw_model lateral_rankin.m, 3.52e-9·8283² + 2.8e-5·8283 + 13.8 = 14.273°
    assert laws.tyre_saturation_slip(8283.0, GN) / DEG == pytest.approx(14.273, abs=5e-4)
    assert laws.tyre_peak_force(29467.0, GM) == pytest.approx(14.4e3, rel=5e-3)
    assert laws.tyre_saturation_slip(29467.0, GM) / DEG == pytest.approx(7.15, abs=0.05)


def test_side_force_continuous_over_180_degrees_and_opposes_slip() -> None:
    P = 8.0e3
    ang = np.linspace(-math.pi, math.pi, 20001)
    V = 10.0
    fy = laws.tyre_side_force(V * np.cos(ang), V * np.sin(ang), P, GN)
    # opposes the lateral slip velocity everywhere (rolling forward or backward)
    assert np.all(fy * np.sin(ang) <= 0.0)
    # continuity across ±90° (wheel-plane velocity reversal) and ±180°: no jump between
    # neighbouring samples larger than the law's steepest slope allows
    slope = 2 * laws.tyre_peak_force(P, GN) / laws.tyre_saturation_slip(P, GN)
    assert np.abs(np.diff(fy)).max() <= slope * (ang[1] - ang[0]) * 1.01
    # reflection: beta in (90°, 180°] behaves as 180° - beta
    b = 2.5
    np.testing.assert_allclose(
        laws.tyre_side_force(V * math.cos(b), V * math.sin(b), P, GN),
        laws.tyre_side_force(V * math.cos(math.pi - b), V * math.sin(math.pi - b), P, GN),
        rtol=1e-9,
    )


def test_shape_knobs_reduce_to_rankin_and_floor_is_c1_at_peak() -> None:
    p2 = PARAMS.replace(tyre_n_kf=0.67, tyre_n_kb=0.7, tyre_n_nd=1.5, tyre_n_floor=0.52)
    g2 = laws.gear_constants(p2, "n")
    P = 6.0e3
    b_sat = laws.tyre_saturation_slip(P, g2)
    assert b_sat == pytest.approx(0.7 * laws.tyre_saturation_slip(P, GN), rel=1e-14)
    f_peak = laws.tyre_lateral_force(b_sat, P, g2)
    assert f_peak == pytest.approx(0.67 * laws.tyre_peak_force(P, GN), rel=1e-14)
    # below the peak the curve is the scaled Rankin curve
    b = 0.5 * b_sat
    x = 0.5
    assert laws.tyre_lateral_force(b, P, g2) == pytest.approx(f_peak * 2 * x / (1 + x * x))
    # beyond: sgn(g)(fl + (1-fl)|2x/(1+x²)|^nd)
    x = 3.0
    want = f_peak * (0.52 + 0.48 * (2 * x / (1 + x * x)) ** 1.5)
    assert laws.tyre_lateral_force(x * b_sat, P, g2) == pytest.approx(want, rel=1e-13)
    # C¹ at the peak: one-sided slopes both vanish (to O(h))
    h = 1e-6 * b_sat
    left = (f_peak - laws.tyre_lateral_force(b_sat - h, P, g2)) / h
    right = (laws.tyre_lateral_force(b_sat + h, P, g2) - f_peak) / h
    assert abs(left) < 1e-5 * f_peak / b_sat and abs(right) < 1e-5 * f_peak / b_sat


def test_rolling_friction_and_vertical_force() -> None:
    assert laws.rolling_friction_force(0.0, 1e4, GN) == 0.0
    assert laws.rolling_friction_force(10.0, 1e4, GN) == pytest.approx(-PARAMS.mu * 1e4)
    assert laws.rolling_friction_force(-10.0, 1e4, GN) == pytest.approx(PARAMS.mu * 1e4)
    # in contact (well beyond the switch width) the tyre is the linear spring-damper
    d, dd = 0.02, 0.05
    assert laws.tyre_vertical_force(d, dd, GN) == pytest.approx(GN.k_z * d + GN.c_z * dd, rel=1e-14)
    # out of contact it vanishes, even when the damper term is positive
    assert laws.tyre_vertical_force(-0.01, 5.0, GN) < 1e-30
    # pulling apart while in contact: no tension
    assert laws.tyre_vertical_force(0.01, -10.0, GN) < 1e-30
    # smooth and monotone across the switch
    dd_ = np.linspace(-5 * GN.eps_z, 5 * GN.eps_z, 501)
    P = laws.tyre_vertical_force(dd_, 0.0, GN)
    assert np.all(np.diff(P) > 0)


@given(F=st.floats(1.0e3, 1.5e5))
@settings(max_examples=50, deadline=None)
def test_static_air_spring_stroke_inverts_the_force(F: float) -> None:
    for gc in (GN, GM):
        s = laws.air_spring_stroke(F, gc)
        assert laws.air_spring_force(s, gc) == pytest.approx(F, rel=1e-12)


def test_air_spring_at_full_extension_and_static_strokes() -> None:
    for gc in (GN, GM):
        assert laws.air_spring_force(0.0, gc) == pytest.approx(gc.A_a * (gc.P0 - gc.P_atm))
    # closed form: s = V/A (1 - (P0/(F/A + P_atm))^(1/n)) at the spec §6 77 m/s loads
    F = 8283.0
    want = GN.V_gas / GN.A_a * (1 - (GN.P0 / (F / GN.A_a + GN.P_atm)) ** (1 / GN.n_poly))
    assert laws.air_spring_stroke(F, GN) == pytest.approx(want, rel=1e-14)
    assert laws.air_spring_stroke(8283.0, GN) == pytest.approx(0.107, abs=6e-4)
    assert laws.air_spring_stroke(29467.0, GM) == pytest.approx(0.130, abs=6e-4)


def test_end_stops() -> None:
    for gc in (GN, GM):
        inside = 0.5 * gc.s_max
        assert laws.end_stop_force(inside, gc) == 0.0
        d = 50 * gc.eps_z
        assert laws.end_stop_force(-d, gc) == pytest.approx(-gc.K_st * d, rel=1e-12)
        assert laws.end_stop_force(gc.s_max + d, gc) == pytest.approx(gc.K_st * d, rel=1e-12)


@given(
    R0=st.floats(-1e5, 1e5),
    K=st.floats(1e2, 1e5),
    c_o=st.floats(0.0, 1e7),
)
@settings(max_examples=200, deadline=None)
def test_closed_form_stroke_rate_satisfies_the_balance(R0: float, K: float, c_o: float) -> None:
    sd = laws.stroke_rate_closed_form(R0, K, c_o)
    resid = c_o * sd * abs(sd) + K * sd - R0
    assert abs(resid) <= 1e-12 * (abs(R0) + 1.0)
    # the spec's form sgn(R0)(-K + sqrt(K² + 4 c_o |R0|))/(2 c_o) (where well conditioned)
    if c_o > 0 and abs(R0) * c_o > 1e-2 * K * K:
        spec = math.copysign((-K + math.sqrt(K * K + 4 * c_o * abs(R0))) / (2 * c_o), R0)
        assert sd == pytest.approx(spec, rel=1e-12)


def test_oleo_force_terms() -> None:
    s = 0.1
    for sd in (-0.3, 0.0, 0.2):
        F = laws.oleo_force(s, sd, 0.0, GN)
        want = laws.air_spring_force(s, GN) + GN.c_o * sd * abs(sd) + GN.c_lin * sd
        assert F == pytest.approx(want, rel=1e-14)
    # c_o from the two-orifice data (spec §3.5)
    p = PARAMS
    c_o = p.rho_oil * (
        p.A_h_n**3 / (2 * (p.C_d * p.A_d_n) ** 2) + p.A_hs_n**3 / (2 * (p.C_ds * p.A_ret_n) ** 2)
    )
    assert GN.c_o == pytest.approx(c_o, rel=1e-14)
    # friction: mu_c (|N_u| + |N_l|) tanh(sd/eps) with N_u = F_h l_a/l_b, N_l = F_h(l_a+l_b)/l_b
    g2 = laws.gear_constants(PARAMS.replace(mu_c=0.1), "n")
    F_h, sd = 3000.0, 0.01
    l_a, l_b = g2.l_a0 - s, g2.l_b0 + s
    want = 0.1 * (F_h * l_a / l_b + F_h * (l_a + l_b) / l_b) * math.tanh(sd / g2.eps_s)
    assert laws.strut_friction_force(s, sd, F_h, g2) == pytest.approx(want, rel=1e-13)


@given(
    s=st.floats(0.01, 0.19),
    P_lin0=st.floats(0.0, 4e4),
    F_h=st.floats(0.0, 1e4),
)
@settings(max_examples=100, deadline=None)
def test_series_stroke_rate_with_friction_solves_its_equation(
    s: float, P_lin0: float, F_h: float
) -> None:
    g2 = laws.gear_constants(PARAMS.replace(mu_c=0.1), "n")
    c_series = g2.c_z
    sd = laws.series_stroke_rate(s, P_lin0, c_series, F_h, g2)
    resid = laws.oleo_force(s, sd, F_h, g2) - (P_lin0 - c_series * sd)
    assert abs(resid) <= 1e-9 * (P_lin0 + laws.air_spring_force(s, g2))
    # without friction it is the closed form
    sd0 = laws.series_stroke_rate(s, P_lin0, c_series, F_h, GN)
    R0 = P_lin0 - laws.air_spring_force(s, GN) - laws.end_stop_force(s, GN)
    assert sd0 == laws.stroke_rate_closed_form(R0, c_series + GN.c_lin, GN.c_o)


def test_array_and_scalar_paths_agree() -> None:
    rng = np.random.default_rng(1)
    vx = rng.uniform(-20, 80, 50)
    vy = rng.uniform(-20, 20, 50)
    P = rng.uniform(0, 4e4, 50)
    arr = laws.tyre_side_force(vx, vy, P, GM)
    one = [
        laws.tyre_side_force(float(a), float(b), float(c), GM)
        for a, b, c in zip(vx, vy, P, strict=True)
    ]
    np.testing.assert_array_equal(arr, one)
    s = rng.uniform(0, 0.2, 50)
    sd = rng.uniform(-1, 1, 50)
    arr = laws.oleo_force(s, sd, 100.0, GN)
    one = [laws.oleo_force(float(a), float(b), 100.0, GN) for a, b in zip(s, sd, strict=True)]
    np.testing.assert_array_equal(arr, one)
    assert isinstance(laws.oleo_force(0.1, 0.0, 0.0, GN), float)


def test_airframe_loads_straight_run() -> None:
    ac = laws.airframe_constants(PARAMS, 5000.0)
    u, w = 77.0, 0.5
    X, Y, Z, L, M, N = laws.airframe_loads(u, 0.0, w, 0.0, 0.0, 0.0, ac)
    p = PARAMS
    qbar = 0.5 * p.rho * (u * u + w * w)
    a = math.atan2(w, u)
    CL = p.C_L0 + p.C_La * a
    CD = p.C_D0 + p.K_ge * CL * CL
    assert X == pytest.approx(5000.0 - qbar * p.S * (CD * math.cos(a) - CL * math.sin(a)))
    assert Z == pytest.approx(-qbar * p.S * (CD * math.sin(a) + CL * math.cos(a)))
    assert M == pytest.approx(qbar * p.S * p.c_bar * (p.C_m0 + p.C_ma * a), rel=1e-6)
    assert Y == 0.0 and L == 0.0 and N == 0.0
    # the fin sees the yaw-rate sideslip: in a right turn (r > 0) it pushes into the turn (+y)
    _, Yr, _, _, _, Nr = laws.airframe_loads(u, 0.0, 0.0, 0.0, 0.0, 0.1, ac)
    assert Yr > 0.0 and Nr < 0.0
    # regular at rest
    assert np.all(np.isfinite(laws.airframe_loads(0.0, 0.0, 0.0, 0.1, 0.1, 0.1, ac)))


def test_gear_constants_rejects_unknown_gear() -> None:
    with pytest.raises(ValueError, match="gear"):
        laws.gear_constants(PARAMS, "x")  # type: ignore[arg-type]


# -- the regularised atan2 of the aerodynamic angles (alpha, fin sideslip) -------------------
# A Newton trial state of the multibody settle at 77 m/s with candidate_C1.toml: u hugely
# negative, |v_fin| < 1e-8 |u|. The textbook form 2 atan(y / (R + x)) cancelled to 0 / 0 there
# (ZeroDivisionError from the numba kernel, the settle was lost as SOLVER_FAILED).
C1_FILE = Path(__file__).resolve().parents[2] / "validation" / "calibration" / "candidate_C1.toml"
C1_TRIAL_STATE = (
    -3917985281356.9644, -41449.44910072501, 1043763080140.7305,
    -167.3021258680638, -17960.202661340365, -2355.620141054548,
)  # fmt: skip


def _smooth_atan2_ref(y: float, x: float, eps: float) -> float:
    """Closed form of the regularised atan2 through libm's atan2: with Y = sgn(y) sqrt(y² + eps²)
    the point (x, Y) has radius R, so 2 atan(Y / (R + x)) = atan2(Y, x) and the regularised
    angle is 2 atan((y / Y) tan(atan2(Y, x) / 2))."""
    Y = math.copysign(math.sqrt(y * y + eps * eps), y)
    return 2.0 * math.atan(y / Y * math.tan(0.5 * math.atan2(Y, x)))


def test_smooth_atan2_closed_form_on_both_sides_of_the_switch() -> None:
    from reduced_model import _kernels as K

    eps = 0.01
    cases = [(-4.1e4, -3.9e12), (3.0, -1e9), (-2.0, -50.0), (0.7, -1e-3), (5.0, 77.0),
             (1e-3, -20.0), (-1e-3, 0.5), (0.0, -77.0), (0.0, 30.0), (0.0, -1e15)]  # fmt: skip
    for y, x in cases:
        g = K.smooth_atan2(y, x, eps)
        assert math.isfinite(g)
        assert g == pytest.approx(_smooth_atan2_ref(y, x, eps), rel=1e-13, abs=1e-15)
    # on the negative x axis the regularisation passes through 0 (2 atan(0) = 0, exactly)
    for x in (-1e15, -77.0, -1e-6):
        assert K.smooth_atan2(0.0, x, eps) == 0.0
    # across the switch of forms at x = 0 the value is continuous (both equal 2 atan(y / R))
    for y in (1e-4, 0.3, -20.0):
        ref = 2.0 * math.atan(y / math.sqrt(y * y + eps * eps))
        for x in (-1e-300, 0.0, 1e-300):
            assert K.smooth_atan2(y, x, eps) == pytest.approx(ref, rel=1e-15)


@pytest.mark.parametrize("y, x", [(0.3, -40.0), (-2e-3, -77.0), (1.5, 0.02), (-0.8, 60.0)])
def test_smooth_atan2_complex_step_matches_central_difference(y: float, x: float) -> None:
    from reduced_model import _kernels as K

    eps = 0.01
    h = 1e-30
    dy = K.smooth_atan2(complex(y, h), complex(x, 0.0), eps).imag / h
    dx = K.smooth_atan2(complex(y, 0.0), complex(x, h), eps).imag / h

    # Richardson-extrapolated central differences of the float kernel (error ~ d^5 g * k^4)
    def cd(fun, k):
        return (8 * (fun(k) - fun(-k)) - (fun(2 * k) - fun(-2 * k))) / (12 * k)

    ky = 1e-3 * max(abs(y), eps)
    kx = 1e-3 * max(abs(x), eps)
    ref_y = cd(lambda d: K.smooth_atan2(y + d, x, eps), ky)
    ref_x = cd(lambda d: K.smooth_atan2(y, x + d, eps), kx)
    assert dy == pytest.approx(ref_y, rel=1e-8)
    assert dx == pytest.approx(ref_x, rel=1e-8, abs=1e-12 * abs(ref_y))


def test_airframe_loads_finite_at_the_c1_newton_trial_state() -> None:
    from reduced_model import load_parameters

    p = load_parameters(C1_FILE)
    ac = laws.airframe_constants(p, 0.0)  # as the multibody model binds it (thrust separate)
    u, v, w, pr, qr, rr = C1_TRIAL_STATE
    loads = laws.airframe_loads(u, v, w, pr, qr, rr, ac)
    assert np.all(np.isfinite(loads))
    # the lateral force in closed form, the fin's sideslip from the closed form of the guard
    qbar = 0.5 * p.rho * (u * u + v * v + w * w)
    alpha = _smooth_atan2_ref(w, u, p.eps_b)
    beta = math.atan(v / math.sqrt(u * u + w * w + p.eps_b**2))
    beta_r = _smooth_atan2_ref(v - rr * p.l_r + pr * p.z_r, u, p.eps_b)
    CL = p.C_L0 + p.C_La * alpha
    CD = p.C_D0 + p.K_ge * CL * CL
    Pr = -p.k_r * qbar * p.eta_v * p.rudder_area * p.a_v * beta_r
    Y = qbar * p.S * (-CD * math.sin(beta) + p.C_Yb * beta * math.cos(beta)) + Pr
    assert loads[1] == pytest.approx(Y, rel=1e-9)


def test_c1_multibody_settle_at_77_succeeds() -> None:
    pytest.importorskip("exudyn")
    from multibody import simulate
    from reduced_model import load_parameters
    from reduced_model.timeseries import RunStatus, TestPoint

    p = load_parameters(C1_FILE)
    ts = simulate(p, TestPoint(77.0, 77.0, 0.0), 1.0, early_stop=False)
    assert ts.status is RunStatus.COMPLETED, ts.message
    # the settled straight run holds the trim speed (the governor's settle tolerance)
    assert float(ts.metadata["thrust"]) > 0.0
    assert abs(float(ts.V[0]) - 77.0) < 1e-3 * 77.0
