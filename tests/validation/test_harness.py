"""Unit tests of the A–H harness: the mode fit, the checks, the prediction rule, points files
and the CLI's bad-input path (one line, exit 2, before any long run)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from reduced_model import CHANNELS, Outcome, OutcomeKind, TimeSeries, spec_parameters
from validation import harness as H
from validation.cmd_validate import main as validate_main


# ---------------------------------------------------------------------------------------------
# The mode fit against closed-form signals
# ---------------------------------------------------------------------------------------------
def _series(t: np.ndarray, **chans: np.ndarray) -> TimeSeries:
    base = {c: np.zeros_like(t) for c in CHANNELS}
    base.update(chans)
    return TimeSeries(t=t, channels=base, metadata={"test_point": {"t_step": 0.0}})


def test_fit_modes_recovers_a_damped_pair_and_a_real_mode() -> None:
    # Closed form: r = c + e^{σ t}(a cos ωt + b sin ωt) + d e^{s t}, shared by V and β.
    t = np.arange(0.0, 120.0, 0.05)
    sig, om, s_real = -0.08, 0.55, -0.02
    osc = np.exp(sig * t) * (0.3 * np.cos(om * t) + 0.1 * np.sin(om * t))
    slow = np.exp(s_real * t)
    ts = _series(
        t,
        V=40.0 + 2.0 * osc - 1.5 * slow,
        r=0.2 + 0.01 * osc + 0.004 * slow,
        beta=-0.03 + 0.002 * osc,
    )
    fit = H.fit_modes(ts, 5.0, 115.0, order=3)
    assert fit.ok, fit.message
    lam = fit.eigenvalues
    pair = lam[np.argmin(np.abs(lam - complex(sig, om)))]
    real = lam[np.argmin(np.abs(lam - s_real))]
    assert abs(pair - complex(sig, om)) <= 1e-4 * abs(complex(sig, om))
    assert abs(real - s_real) <= 1e-4 * abs(s_real)
    assert fit.residual < 1e-6


def test_fit_modes_reports_too_short_window() -> None:
    t = np.arange(0.0, 2.0, 0.5)
    fit = H.fit_modes(_series(t, V=np.ones_like(t)), 0.0, 1.0, order=2)
    assert not fit.ok and "too few samples" in fit.message


# ---------------------------------------------------------------------------------------------
# compare(): tolerances, scaled errors, kinds
# ---------------------------------------------------------------------------------------------
def _steady(V: float, r: float, beta: float) -> Outcome:
    vals = {"V": V, "r": r, "beta": beta}
    return Outcome(OutcomeKind.STEADY, "steady", mean=vals, minimum=vals, maximum=vals)


def _point(pred: H.Prediction) -> H.ValidationPoint:
    return H.ValidationPoint("X", 0.01, 70.0, 77.0, 2.0, pred)


PRED = H.Prediction("steady", "L1", 0.01, {"V": 70.0, "r": 0.02, "beta": -0.01})


def test_compare_steady_scaled_errors_and_pass() -> None:
    red = _steady(70.2, 0.0201, -0.01 + math.radians(0.1))
    mb = _steady(69.9, 0.0199, -0.01)
    checks = {c.name: c for c in H.compare(_point(PRED), PRED, red, mb)}
    assert set(checks) == {"attractor", "V", "r", "beta"}
    # V: tolerance 0.5 % of 70 = 0.35 m/s; errors 0.2 and 0.1 m/s
    assert checks["V"].tolerance == pytest.approx(0.35)
    assert checks["V"].scaled_error_reduced == pytest.approx(0.2 / 0.35)
    assert checks["V"].scaled_error_multibody == pytest.approx(0.1 / 0.35)
    assert checks["V"].scaled_error == pytest.approx(0.2 / 0.35)
    # beta: absolute 0.2 deg; error 0.1 deg -> 0.5
    assert checks["beta"].scaled_error_reduced == pytest.approx(0.5)
    assert all(c.passed for c in checks.values())


def test_compare_fails_beyond_tolerance_and_on_wrong_kind() -> None:
    red = _steady(70.0 * 1.006, 0.02, -0.01)  # 0.6 % > 0.5 %
    periodic = Outcome(
        OutcomeKind.PERIODIC,
        "cycle",
        minimum={"V": 60.0, "beta": 0, "r": 0},
        maximum={"V": 80.0, "beta": 0, "r": 0},
        period=12.0,
    )
    checks = {c.name: c for c in H.compare(_point(PRED), PRED, red, periodic)}
    assert not checks["V"].passed
    assert checks["V"].scaled_error_reduced == pytest.approx(1.2)
    assert not checks["attractor"].passed
    assert math.isnan(checks["attractor"].scaled_error_multibody)
    assert math.isnan(checks["V"].scaled_error_multibody)  # no steady value to compare


def test_compare_cycle_uses_range_floor_for_extremes_near_zero() -> None:
    vals = {
        "V_min": 9.0,
        "V_max": 11.0,
        "beta_min": -0.2,
        "beta_max": 0.001,
        "r_min": 0.3,
        "r_max": 0.5,
        "period": 15.0,
    }
    pred = H.Prediction("periodic", "C(HB1)", 0.18, vals)
    run = Outcome(
        OutcomeKind.PERIODIC,
        "cycle",
        minimum={"V": 9.1, "beta": -0.198, "r": 0.3},
        maximum={"V": 11.0, "beta": 0.004, "r": 0.5},
        period=15.2,
    )
    checks = {c.name: c for c in H.compare(_point(pred), pred, run, run)}
    assert checks["V_min"].tolerance == pytest.approx(0.27)  # 3 % of 9
    # beta_max ~ 0: 3 % of the range 0.201 rad
    assert checks["beta_max"].tolerance == pytest.approx(0.03 * 0.201)
    assert checks["beta_max"].passed  # 0.003 rad < 0.00603
    assert checks["period"].tolerance == pytest.approx(0.3)
    assert checks["period"].scaled_error == pytest.approx(0.2 / 0.3)


def test_classify_options_window_covers_four_periods() -> None:
    pred = H.Prediction("periodic", "C", 0.2, {"period": 20.0})
    assert H.classify_options(pred)["window"] == pytest.approx(92.0)
    assert H.classify_options(PRED)["window"] == H.CLASSIFY_OPTIONS["window"]


# ---------------------------------------------------------------------------------------------
# The prediction rule on the uncalibrated spec diagram (L1 stable up to LP1 = 0.0094 rad)
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def spec_study():
    from validation.study import steering_study

    return steering_study(spec_parameters(), 77.0, cycles=False)


def test_equilibria_at_are_equilibria(spec_study) -> None:
    from reduced_model import GroundModel

    eqs = H.equilibria_at(spec_study, 0.005)
    # three turns at 0.005 rad: L3 (repelling node), L2 (saddle), L1 (stable), by speed
    assert [e.segment for e in eqs] == ["L3", "L2", "L1"]
    assert [e.saddle for e in eqs] == [False, True, False]
    assert eqs[-1].stable and eqs[-1].V == pytest.approx(75.77, abs=0.05)
    model = GroundModel(spec_study.params, thrust=spec_study.thrust)
    for e in eqs:
        f = model.rhs(e.x, steer_angle=0.005)
        assert np.linalg.norm(f) < 1e-8
        # against the study's own branch, interpolated
        V_branch = spec_study.speed_at_theta(0.005, e.V)
        assert e.V == pytest.approx(V_branch, rel=1e-3)


def test_predict_uses_saddles_as_basin_boundaries(spec_study) -> None:
    pred, why = H.predict(spec_study, 0.005, 74.0)
    assert pred is not None and pred.kind == "steady" and pred.region == "L1", why
    # below the L2 saddle only the repelling L3 node remains (no cycle computed): no prediction
    pred, why = H.predict(spec_study, 0.005, 45.0)
    assert pred is None and "no stable" in why
    pred, _ = H.predict(spec_study, 0.3, 6.0)
    assert pred is not None and pred.region == "L4"


# ---------------------------------------------------------------------------------------------
# Points files and the CLI's bad-input path
# ---------------------------------------------------------------------------------------------
def test_read_points_file_toml_and_csv(tmp_path) -> None:
    toml = tmp_path / "p.toml"
    toml.write_text(
        '[[point]]\nname = "P1"\nsteer_angle = 0.3\nV_init = 6.0\n'
        '[[point]]\nname = "P2"\nsteer_angle = 0.005\nV_init = 74\nV0 = 77\n'
        "t_step = 1.5\n"
    )
    pts = H.read_points_file(toml)
    assert [p.name for p in pts] == ["P1", "P2"]
    assert pts[1].t_step == 1.5 and pts[0].V0 == 77.0 and pts[0].origin == "user"
    csvf = tmp_path / "p.csv"
    csvf.write_text("name, steer_angle, V_init\nQ, 0.2, 10\n")
    assert H.read_points_file(csvf)[0].steer_angle == 0.2


@pytest.mark.parametrize(
    ("text", "suffix", "needle"),
    [
        ("name,steer_angle,V_init\nA,1.7,10\n", ".csv", "steer_angle = 1.7"),
        ("name,steer_angle,V_init\nA,-0.1,10\n", ".csv", "outside [0, pi/2]"),
        ("name,steer_angle,V_init\nA,0.1,0\n", ".csv", "V_init = 0.0"),
        ("name,steer_angle,V_init,speed\nA,0.1,5,3\n", ".csv", "unknown column(s) ['speed']"),
        ('[[point]]\nname="A"\nsteer_angle=0.1\nV_init=-3\n', ".toml", "must be > 0"),
        ('[[point]]\nname="A"\nsteer_angle=0.1\nV_init=3\ncolour=1\n', ".toml", "colour"),
        ("name,steer_angle,V_init\nA,abc,3\n", ".csv", "not a number"),
    ],
)
def test_bad_points_file(tmp_path, text: str, suffix: str, needle: str) -> None:
    f = tmp_path / f"bad{suffix}"
    f.write_text(text)
    with pytest.raises(H.PointsFileError, match=None) as info:
        H.read_points_file(f)
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "content",
    [
        "name,steer_angle,V_init\nA,2.0,10\n",
        "name,steer_angle,V_init\nA,0.1,-1\n",
        "name,steer_angle,V_init,foo\nA,0.1,1,2\n",
    ],
)
def test_cli_bad_points_exit_2_fast(tmp_path, capsys, content: str) -> None:
    f = tmp_path / "pts.csv"
    f.write_text(content)
    t0 = time.perf_counter()
    code = validate_main(["--points", str(f), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert time.perf_counter() - t0 < 10.0  # before any continuation or run
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("uavbif validate: error:")
    assert not (tmp_path / "o").exists()


def test_cli_unwritable_out_exit_2(tmp_path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = validate_main(["--out", str(blocker / "sub"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "not writable" in err


def test_cli_missing_dask_exit_2(tmp_path, capsys) -> None:
    try:
        import dask.distributed  # noqa: F401

        pytest.skip("dask is installed")
    except ImportError:
        pass
    code = validate_main(["--dask", "local", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "uavbif[dask]" in err
