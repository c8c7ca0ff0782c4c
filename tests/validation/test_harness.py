"""Unit tests of the A–H harness: the mode fit, the checks, the prediction rule, points files
and the CLI's bad-input path (one line, exit 2, before any long run)."""

from __future__ import annotations

import math
import sys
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


def _approach(tau: float, V_lim: float, a0: float, t_end: float) -> TimeSeries:
    """A closed-form exponential approach to a steady turn (V, and r and beta in proportion)."""
    t = np.arange(0.0, t_end, 0.5)
    e = np.exp(-t / tau)
    return _series(t, V=V_lim + a0 * e, r=0.05 * (1.0 + 0.01 * e), beta=-0.01 + 1e-4 * e)


def _first_steady(ts: TimeSeries, opts: dict, step: int) -> tuple[float, Outcome]:
    """Time and verdict of the first prefix (every ``step`` samples) classified steady."""
    from reduced_model import classify

    opts = dict(opts)
    window = opts.pop("window")
    for k in range(int(window / 0.5) + 10, len(ts), step):
        part = TimeSeries(t=ts.t[:k], channels={c: ts.channel(c)[:k] for c in CHANNELS})
        o = classify(part, window, **opts)
        if o.kind == OutcomeKind.STEADY:
            return float(ts.t[k - 1]), o
    raise AssertionError("never steady")


@pytest.mark.parametrize("tau", [80.0, 250.0, 900.0])
def test_steady_verdict_stays_a_tenth_of_the_speed_tolerance_from_the_limit(tau) -> None:
    """The steady window grows with the slowest time constant (0.5 tau, at least 50 s): on a
    closed-form exponential approach the first steady verdict's mean is within a tenth of the
    0.5 % speed tolerance of the limit, for slow as for fast turns; the fixed 50 s window on a
    slow approach accepts a mean several times farther away."""
    V_lim = 30.0
    pred = H.Prediction(
        "steady", "L6", 1.0, {"V": V_lim}, np.array([-1.0 / tau, -0.6 + 1.5j, -0.6 - 1.5j])
    )
    opts = H.classify_options(pred)
    assert opts["window"] == pytest.approx(max(50.0, 0.5 * tau))
    ts = _approach(tau, V_lim, 0.3, 12.0 * tau)
    step = max(2, int(tau / 50.0))  # samples of 0.5 s: a resolution of tau / 100
    t_s, o = _first_steady(ts, opts, step)
    tol_V = H.TOLERANCES["V"][0] * V_lim
    assert abs(o.mean["V"] - V_lim) <= 0.1 * tol_V
    # settle_time is a conservative estimate of that moment (by at most ~1 tau)
    est = H.settle_time(V_lim, 0.3, -1.0 / tau, opts["window"], 0.0)
    assert t_s <= est <= t_s + 1.2 * tau + 2.0
    if tau >= 250.0:
        fixed = dict(opts, window=H.CLASSIFY_OPTIONS["window"])
        _, o50 = _first_steady(ts, fixed, step)
        assert abs(o50.mean["V"] - V_lim) > 2.0 * abs(o.mean["V"] - V_lim)


def test_multibody_run_length_covers_the_slow_mode() -> None:
    t = np.arange(0.0, 400.0, 0.5)
    red = _series(t, V=np.full_like(t, 30.0))
    fast = H.Prediction("steady", "L1", 0.02, {"V": 70.0}, np.array([-0.05, -1.0]))
    slow = H.Prediction("steady", "L6", 1.3, {"V": 30.0}, np.array([-0.004, -0.6]))
    f, off, k = H.MULTIBODY_MARGIN
    t_red = float(t[-1])
    assert H.multibody_t_end(red, 3000.0, fast) == pytest.approx(
        max(f * t_red + off, t_red + k / 0.05)
    )
    assert H.multibody_t_end(red, 3000.0, slow) == pytest.approx(t_red + k / 0.004)
    assert H.multibody_t_end(red, 900.0, slow) == 900.0  # capped
    assert H.multibody_t_end(None, 900.0, slow) == 900.0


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


def test_cli_missing_dask_exit_2(tmp_path, capsys, monkeypatch) -> None:
    # as if the optional extra were not installed (None in sys.modules: import raises)
    monkeypatch.setitem(sys.modules, "dask", None)
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    code = validate_main(["--dask", "local", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "uavbif[dask]" in err


# ---------------------------------------------------------------------------------------------
# A stable cycle region gets a point whose runs land on the cycle
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow
def test_cycle_region_gets_a_point_whose_runs_land_on_the_cycle() -> None:
    """The spec's uncalibrated set has a ~0.01 rad wide stable cycle stretch next to its HB1
    (a parameter set independent of the shipped default, whose cycle region the A-H suite
    covers): the chooser puts a point on it, and both the reduced and the multibody run end
    on the cycle that the cycle continuation predicts (min/max of V and beta 3 %, period
    2 %)."""
    from validation.study import steering_study

    params = spec_parameters()
    study = steering_study(params, 77.0)
    cyc = [r for r in H._regions(study) if r.kind == "periodic"]
    assert cyc, "the spec set's diagram has no stable cycle stretch"
    runs: dict[str, TimeSeries] = {}
    # n = 3: one point per region (steady regions first, then the cycle region)
    pts = H.choose_test_points(study, n=len(H._regions(study)), runs=runs)
    on_cycle = [q for q in pts if q.prediction.region == cyc[0].label]
    assert on_cycle, [(q.name, q.prediction.region) for q in pts]
    q = on_cycle[0]
    assert cyc[0].lo <= q.steer_angle <= cyc[0].hi
    assert q.prediction.kind == "periodic"
    res = H.run_point(params, q, reduced_run=runs[q.name], study=study)
    assert res.status == "ok", res.reason
    assert str(res.reduced.kind) == str(res.multibody.kind) == "periodic"
    names = {c.name for c in res.checks}
    assert {"attractor", "V_min", "V_max", "beta_min", "beta_max", "period"} <= names
    failed = [(c.name, c.predicted, c.reduced, c.multibody) for c in res.checks if not c.passed]
    assert not failed, failed


# ---------------------------------------------------------------------------------------------
# Quiet starts on the default set's slowest steady region
# ---------------------------------------------------------------------------------------------
@pytest.mark.slow  # ~15 s alone, ~50 s on the loaded machine; the A-H suite uses quiet starts
def test_quiet_start_sets_the_slow_mode_offset_and_the_run_settles_in_time() -> None:
    """On the default diagram's slowest stable steady region (the large-angle branch of the
    calibrated set, tau of 200-1000 s), the quiet start's reduced run is at the chosen
    slow-mode offset once the fast modes have decayed, and it then settles on the predicted
    turn no later than settle_time says, far sooner than an A-like start would."""
    from reduced_model import TestPoint, default_parameters, simulate_test_point
    from validation.study import steering_study

    study = steering_study(default_parameters(), 77.0, cycles=False)
    model = H._model(study)
    best = None
    for reg in H._regions(study):
        if reg.kind != "steady":
            continue
        th = reg.lo + 0.8 * (reg.hi - reg.lo)
        eqs = [e for e in H.equilibria_at(study, th, model) if e.segment == reg.label]
        if eqs and (best is None or eqs[0].eigenvalues.real.max() > best[1].eigenvalues.real.max()):
            best = (th, eqs[0])
    assert best is not None
    th, eq = best
    sigma = float(eq.eigenvalues.real.max())
    if -1.0 / sigma < 100.0:
        pytest.skip(f"no slow steady region on the default diagram (tau = {-1 / sigma:.0f} s)")
    q = H.quiet_start(study, th, eq)
    assert q is not None
    V_init, offset, t_probe = q
    target = H.QUIET_OFFSET * H.CLASSIFY_OPTIONS["steady_rtol"] * eq.V
    assert offset == pytest.approx(target, rel=0.2)
    pred, _ = H.predict(study, th, V_init, model)
    assert pred is not None and pred.region == eq.segment
    vp = H.ValidationPoint("Q", th, V_init, float(study.V0), 2.0, pred)
    ts = H.run_reduced(study.params, vp)
    o = H._classify(ts, pred)
    assert str(o.kind) == "steady", o.message
    window = H.classify_options(pred)["window"]
    assert ts.t[-1] <= H.settle_time(eq.V, offset, sigma, window, t_probe) + 10.0
    assert abs(o.mean["V"] - eq.V) <= 0.1 * H.TOLERANCES["V"][0] * eq.V
    # an A-like start (2.5 % below) would need much longer
    a_like = H.settle_time(eq.V, 0.035 * eq.V, sigma, window, 2.0)
    assert a_like > ts.t[-1] + 2.0 / -sigma
    # the probe itself: V(t_probe) - V_eq is the chosen offset (approached from below)
    probe = simulate_test_point(
        study.params, TestPoint(float(study.V0), V_init, th, 2.0), t_probe, sample_period=0.5
    )
    assert float(probe.channel("V")[-1]) - eq.V == pytest.approx(-offset, rel=1e-6)
