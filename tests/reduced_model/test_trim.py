"""Straight-run trim (model_spec §5.2) against the spec's prototype numbers (§6 table, §8)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from reduced_model import GroundModel, TrimError, laws, spec_parameters

PARAMS = spec_parameters()
MODEL = GroundModel(PARAMS)


def test_trim_at_77_matches_independent_prototype() -> None:
    # spec §8 prototype (exact geometry, massless wheel, mu_c = 0): thrust 4844.6 N,
    # nose load 8283 N, each main 29467 N; required agreement 1e-3 relative
    tr = MODEL.trim_straight(77.0)
    assert tr.thrust == pytest.approx(4844.6, rel=1e-3)
    assert tr.loads[0] == pytest.approx(8283.0, rel=1e-3)
    assert tr.loads[1] == pytest.approx(29467.0, rel=1e-3)
    assert tr.loads[2] == pytest.approx(29467.0, rel=1e-3)
    # the model's default thrust is this trim (params.V0 = 77)
    assert MODEL.thrust == tr.thrust


@pytest.mark.parametrize(
    ("V0", "thrust_kN"),
    [(20, 1.79), (45, 2.69), (60, 3.56), (77, 4.84), (82, 5.28), (100, 7.09), (110, 8.24),
     (125, 10.18)],
)  # fmt: skip
def test_thrust_column_of_spec_table(V0: float, thrust_kN: float) -> None:
    # the §6 thrust column, at its printed precision (half a unit of the last digit)
    assert MODEL.trim_straight(V0).thrust / 1e3 == pytest.approx(thrust_kN, abs=0.005)


# spec §6 trim table: V0, P_n [kN], P_m [kN], nose share [%], s_n [m], s_m [m], theta0 [deg]
TABLE = [
    (0.0, 9.00, 34.7, 11.5, 0.116, 0.151, 0.51),
    (45.0, 9.13, 32.7, 12.2, 0.118, 0.144, 0.40),
    (77.0, 8.28, 29.5, 12.3, 0.107, 0.130, 0.36),
    (110.0, 6.99, 24.5, 12.5, 0.085, 0.104, 0.29),
    (125.0, 6.27, 21.9, 12.5, 0.070, 0.086, 0.24),
]


@pytest.mark.parametrize(("V0", "Pn", "Pm", "share", "sn", "sm", "th"), TABLE)
def test_trim_table_at_printed_precision(
    V0: float, Pn: float, Pm: float, share: float, sn: float, sm: float, th: float
) -> None:
    # within one unit of the last printed digit: two entries sit on a rounding boundary
    # (theta0 at 45 m/s is 0.3948°, printed 0.40; P_n at 110 m/s is 6.9848 kN, printed 6.99),
    # every other entry rounds to the printed value
    tr = MODEL.trim_straight(V0)
    P = tr.loads / 1e3
    assert P[0] == pytest.approx(Pn, abs=0.01)
    assert P[1] == pytest.approx(Pm, abs=0.1)
    assert 100 * P[0] / P.sum() == pytest.approx(share, abs=0.1)
    assert tr.strokes[0] == pytest.approx(sn, abs=1e-3)
    assert tr.strokes[1] == pytest.approx(sm, abs=1e-3)
    assert math.degrees(tr.theta0) == pytest.approx(th, abs=0.01)


@pytest.mark.parametrize("V0", [0.0, 20.0, 45.0, 77.0, 110.0, 125.0])
def test_trim_is_symmetric_equilibrium_and_loads_carry_the_weight(V0: float) -> None:
    tr = MODEL.trim_straight(V0)
    assert tr.converged and tr.residual_norm <= 1e-10
    x = tr.x
    assert x[1] == 0.0 and x[3] == 0.0 and x[5] == 0.0 and x[6] == 0.0
    assert x[10] == x[11]
    assert tr.loads[1] == tr.loads[2]
    # an independent evaluation of the right-hand side at the returned state
    f = MODEL.rhs(x, steer_angle=0.0, thrust=tr.thrust)
    assert np.linalg.norm(f) <= 1e-10
    assert math.hypot(x[0], x[1]) == V0
    # vertical balance in the ground frame: the velocity is horizontal (Z_g rate 0), so lift is
    # vertical and drag horizontal; the thrust, tilted by theta0, adds F_t sin(theta0)
    out = MODEL.outputs(x, thrust=tr.thrust, steer_angle=0.0)
    W = PARAMS.mass * PARAMS.g
    want = W - float(out["lift"]) - tr.thrust * math.sin(tr.theta0)
    assert tr.loads.sum() == pytest.approx(want, rel=1e-9)
    if V0 == 0.0:
        assert tr.loads.sum() == pytest.approx(W, rel=1e-9)
        assert tr.thrust == pytest.approx(0.0, abs=1e-6)


def test_trim_strokes_follow_the_air_spring_inverse() -> None:
    # at a trim the strut carries the tyre load through the air spring alone (sdot = 0)
    tr = MODEL.trim_straight(77.0)
    for i, g in enumerate("nmm"):
        gc = laws.gear_constants(PARAMS, g)
        assert tr.strokes[i] == pytest.approx(laws.air_spring_stroke(tr.loads[i], gc), rel=1e-9)


def test_trim_result_is_immutable_and_exportable() -> None:
    tr = MODEL.trim_straight(45.0)
    with pytest.raises(ValueError):
        tr.x[0] = 1.0
    d = tr.to_dict()
    assert d["V0"] == 45.0 and d["x"]["u"] == 45.0 and len(d["loads"]) == 3


def test_no_trim_raises_naming_the_speed() -> None:
    # a strong nose-up pitching moment lifts the nose at high speed: no straight-run trim
    model = GroundModel(PARAMS.replace(C_m0=0.5), thrust=0.0)
    with pytest.raises(TrimError, match=r"V0 = 125 m/s") as info:
        model.trim_straight(125.0)
    assert isinstance(info.value, ValueError) and info.value.V0 == 125.0
    with pytest.raises(TrimError, match="V0 = -1"):
        MODEL.trim_straight(-1.0)


def test_trim_does_not_move_when_the_smoothing_is_halved() -> None:
    # model_spec §3.12: equilibria must not depend on the regularisation widths
    half = GroundModel(
        PARAMS.replace(
            eps_v=PARAMS.eps_v / 2, eps_b=PARAMS.eps_b / 2, eps_s=PARAMS.eps_s / 2,
            eps_z=PARAMS.eps_z / 2,
        )
    )  # fmt: skip
    for V0 in (20.0, 77.0, 125.0):
        a, b = MODEL.trim_straight(V0), half.trim_straight(V0)
        # eps_b enters alpha as O(eps_b²/V²); tanh(V/eps_v) = 1 to round-off; softplus/stops
        # are exponentially small at these deflections and strokes
        # measured: at most 1.3e-10 (w at 125 m/s) in SI units, thrust 1e-12 relative
        assert np.abs(a.x - b.x).max() <= 1e-9
        assert b.thrust == pytest.approx(a.thrust, rel=1e-10)


def test_trim_near_the_nose_extension_stop_by_speed_homotopy() -> None:
    # With the calibrated default set the nose strut reaches its extension stop above ~115 m/s
    # (lift and a nose-up C_m0 unload the nose). Newton from the hand guess, which clips the
    # strokes to the stops, fails there; the trim falls back to a homotopy in speed. The
    # reference is the definition of a trim: every reduced rate vanishes on the symmetric
    # subspace, and the loads balance the weight less lift and thrust uplift.
    from reduced_model import default_parameters

    p = default_parameters()
    model = GroundModel(p)
    tr = model.trim_straight(125.0)
    f = model.rhs(tr.x, steer_angle=0.0, thrust=tr.thrust)
    assert np.linalg.norm(f) <= 1e-10
    x = tr.x
    assert x[1] == x[3] == x[5] == x[6] == 0.0 and x[10] == x[11]
    assert tr.loads[0] > 0.0 and tr.strokes[0] < 0.01  # nose nearly topped out
    # continuity with the direct Newton solution just below
    tr2 = model.trim_straight(100.0)
    assert np.linalg.norm(model.rhs(tr2.x, steer_angle=0.0, thrust=tr2.thrust)) <= 1e-10
    assert tr2.thrust < tr.thrust
