"""TimeSeries container, TestPoint, and the steady/periodic/transient/failed classifier.

Every classifier test uses a synthetic signal whose answer is known in closed form.
"""

from __future__ import annotations

import copy
import json
import math
import pickle

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from reduced_model import ParameterError
from reduced_model.timeseries import (
    CHANNELS,
    Outcome,
    OutcomeKind,
    RunStatus,
    TestPoint,
    TimeSeries,
    classify,
    settled,
)


def make_ts(t: np.ndarray, status: RunStatus = RunStatus.COMPLETED, **signals: np.ndarray):
    """A TimeSeries whose unspecified channels are zero (psi defaults to a straight heading)."""
    chans = {c: np.zeros_like(t) for c in CHANNELS}
    chans.update(signals)
    return TimeSeries(t=t, channels=chans, status=status, metadata={"case": "synthetic"})


# ---- container -------------------------------------------------------------------------------
def test_channels_read_only_and_attribute_access():
    t = np.linspace(0.0, 1.0, 11)
    V = 70.0 + t
    ts = make_ts(t, V=V)
    assert ts.channel("V") is ts.V
    np.testing.assert_array_equal(ts.V, V)
    with pytest.raises(ValueError):
        ts.V[0] = 1.0
    with pytest.raises(ValueError):
        ts.t[0] = 1.0
    V[0] = -5.0  # the series holds a copy
    assert ts.V[0] == 70.0
    with pytest.raises(KeyError, match="no channel 'nope'"):
        ts.channel("nope")
    with pytest.raises(AttributeError):
        _ = ts.nope
    with pytest.raises(TypeError):
        ts.channels["V"] = V  # mapping proxy


def test_required_channels_and_shapes_checked():
    t = np.linspace(0.0, 1.0, 5)
    chans = {c: np.zeros(5) for c in CHANNELS if c != "beta"}
    with pytest.raises(ValueError, match="beta"):
        TimeSeries(t=t, channels=chans)
    chans["beta"] = np.zeros(4)
    with pytest.raises(ValueError, match="4 samples"):
        TimeSeries(t=t, channels=chans)
    chans["beta"] = np.zeros(5)
    with pytest.raises(ValueError, match="increasing"):
        TimeSeries(t=t[::-1], channels=chans)
    with pytest.raises(ValueError, match="source"):
        TimeSeries(t=t, channels=chans, source="lms")


def test_window_and_dict_round_trip():
    t = np.linspace(0.0, 10.0, 101)
    ts = make_ts(t, V=2.0 * t, P_n=np.full_like(t, 9000.0))
    w = ts.window(2.0, 4.0)
    assert w.t[0] == pytest.approx(2.0) and w.t[-1] == pytest.approx(4.0)
    np.testing.assert_allclose(w.V, 2.0 * w.t)
    assert len(w) == 21
    d = ts.to_dict()
    text = json.dumps(d)  # plain data only
    back = TimeSeries.from_dict(json.loads(text))
    np.testing.assert_array_equal(back.t, ts.t)
    for c in CHANNELS:
        np.testing.assert_array_equal(back.channel(c), ts.channel(c))
    assert back.status is RunStatus.COMPLETED and back.metadata["case"] == "synthetic"
    meta = {"test_point": {"V0": 77.0}}
    ts2 = TimeSeries(t=t, channels=ts.channels, metadata=meta)
    meta["test_point"]["V0"] = 1.0  # the record holds its own copy
    assert ts2.metadata["test_point"]["V0"] == 77.0


def test_pickle_and_deepcopy_round_trip():
    # Process pools (parallel test points) pickle results.
    t = np.linspace(0.0, 100.0, 1001)
    ts = make_ts(t, V=70.0 + 0.0 * t, status=RunStatus.COMPLETED)
    for back in (pickle.loads(pickle.dumps(ts)), copy.deepcopy(ts)):
        assert isinstance(back, TimeSeries) and back.metadata == ts.metadata
        np.testing.assert_array_equal(back.V, ts.V)
        assert not back.V.flags.writeable and back.status is ts.status
    out = classify(ts)
    back = pickle.loads(pickle.dumps(out))
    assert json.dumps(back.to_dict()) == json.dumps(out.to_dict())  # NaN-aware equality
    assert back.kind is OutcomeKind.STEADY and back.mean["V"] == 70.0


def test_status_messages():
    for s in RunStatus:
        assert s.message and RunStatus.from_label(s.label) is s
    t = np.linspace(0.0, 1.0, 3)
    ts = make_ts(t, status=RunStatus.LIFTOFF)
    assert ts.message == RunStatus.LIFTOFF.message and not ts.success


# ---- TestPoint -------------------------------------------------------------------------------
def test_test_point_validates_and_steps():
    tp = TestPoint(77.0, 75.0, 0.3, 2.0, "A")
    assert tp.steer(1.999) == 0.0 and tp.steer(2.0) == 0.3
    assert tp.mirrored().steer_angle == -0.3
    assert tp.to_dict()["V_init"] == 75.0
    for kwargs, name in [
        ({"V0": 0.0}, "V0"),
        ({"V_init": -1.0}, "V_init"),
        ({"steer_angle": 1.6}, "steer_angle"),
        ({"t_step": -1.0}, "t_step"),
        ({"V_init": math.nan}, "V_init"),
        ({"steer_angle": True}, "steer_angle"),
    ]:
        args = {"V0": 77.0, "V_init": 75.0, "steer_angle": 0.3, "t_step": 2.0} | kwargs
        with pytest.raises(ParameterError) as err:
            TestPoint(**args)
        assert err.value.field == name


# ---- classify: steady ------------------------------------------------------------------------
def test_decaying_to_constant_is_steady_with_exact_mean():
    t = np.arange(0.0, 400.0 + 1e-9, 0.1)
    V = 70.0 + 5.0 * np.exp(-t / 5.0)
    r = 0.05 * (1.0 - np.exp(-t / 3.0))
    beta = -0.02 + 0.01 * np.exp(-t / 4.0) * np.cos(t)
    psi = 0.05 * t  # heading rate 0.05 rad/s once settled (closed form would integrate r)
    out = classify(make_ts(t, V=V, r=r, beta=beta, psi=psi))
    assert out.kind is OutcomeKind.STEADY and out.settled
    assert abs(out.mean["V"] - 70.0) < 1e-9
    assert abs(out.mean["r"] - 0.05) < 1e-12
    assert abs(out.mean["beta"] + 0.02) < 1e-12
    assert out.psi_dot == pytest.approx(0.05, rel=1e-12)
    assert out.turn_radius == pytest.approx(70.0 / 0.05, rel=1e-9)
    assert out.window == (pytest.approx(349.9), pytest.approx(399.9))  # last sample dropped
    json.dumps(out.to_dict())


def test_straight_run_has_infinite_radius():
    t = np.arange(0.0, 100.0, 0.05)
    out = classify(make_ts(t, V=np.full_like(t, 77.0), X=77.0 * t))
    assert out.kind is OutcomeKind.STEADY
    assert out.turn_radius == math.inf and out.psi_dot == 0.0


# ---- classify: periodic ----------------------------------------------------------------------
def test_sinusoid_plus_offset_is_periodic():
    # V = 5.54 + 1.02 sin(2π t / T), period T = 13.1 s (not commensurate with the 0.05 s sampling).
    T, A, c = 13.1, 1.02, 5.54
    t = np.arange(0.0, 400.0, 0.05)
    V = c + A * np.sin(2 * np.pi * t / T)
    beta = np.deg2rad(-8.92 + 13.45 * np.sin(2 * np.pi * t / T - 1.0))
    r = 0.1 + 0.04 * np.cos(2 * np.pi * t / T)
    out = classify(make_ts(t, V=V, beta=beta, r=r, psi=0.1 * t), window=60.0)
    assert out.kind is OutcomeKind.PERIODIC, out.message
    # The sampled peaks are refined by a parabola: error ~ A (π h / T)^4 ≪ 1e-4 A here.
    assert out.period == pytest.approx(T, rel=1e-4)
    assert out.maximum["V"] == pytest.approx(c + A, abs=1e-4 * A)
    assert out.minimum["V"] == pytest.approx(c - A, abs=1e-4 * A)
    assert out.mean["V"] == pytest.approx(c, abs=2e-4 * A)  # trapezoid over 3 whole periods
    assert np.rad2deg(out.maximum["beta"]) == pytest.approx(-8.92 + 13.45, abs=2e-3)
    assert np.rad2deg(out.minimum["beta"]) == pytest.approx(-8.92 - 13.45, abs=2e-3)
    assert out.n_cycles == 3
    assert out.psi_dot == pytest.approx(0.1, rel=1e-9)
    assert settled(make_ts(t, V=V, beta=beta, r=r), window=60.0)


def test_relaxation_oscillation_is_periodic():
    # Van der Pol at mu = 5 (period ≈ 11.6 s, strongly relaxation-type); the limit cycle's
    # period and amplitude (max |x| ≈ 2.02) are known; we check the classifier's values against
    # an independent measurement: the zero up-crossing times of the same solution.
    from scipy.integrate import solve_ivp

    mu = 5.0

    def f(_t, y):
        return [y[1], mu * (1 - y[0] ** 2) * y[1] - y[0]]

    t = np.arange(0.0, 300.0, 0.01)

    def top(_t, y):  # x' = 0 going down: a maximum of x
        return y[1]

    def bottom(_t, y):  # x' = 0 going up: a minimum of x
        return y[1]

    top.direction = -1.0
    bottom.direction = 1.0
    sol = solve_ivp(
        f,
        (0, 300),
        [2.0, 0.0],
        t_eval=t,
        events=(top, bottom),
        rtol=1e-11,
        atol=1e-11,
        method="DOP853",
    )
    x = sol.y[0]
    t_top = sol.t_events[0]
    x_top = sol.y_events[0][:, 0]
    x_bottom = sol.y_events[1][:, 0]
    T_ref = float(np.mean(np.diff(t_top[-4:])))
    ts = make_ts(t, V=10.0 + x, beta=0.01 * sol.y[1])
    out = classify(ts, window=60.0)
    assert out.kind is OutcomeKind.PERIODIC, out.message
    assert out.period == pytest.approx(T_ref, rel=1e-5)
    assert out.period == pytest.approx(11.61, rel=2e-3)  # published vdP period at mu = 5
    # Extremes from the event locations (independent of the sampling); the parabolic refinement
    # of sampled extremes is accurate to ~|x'''| h^3 ~ 1e-5 at h = 0.01 s.
    assert out.maximum["V"] == pytest.approx(10.0 + x_top[-1], abs=1e-5)
    assert out.minimum["V"] == pytest.approx(10.0 + x_bottom[-1], abs=1e-5)


def test_damped_oscillation_is_transient():
    t = np.arange(0.0, 400.0, 0.05)
    V = 60.0 + 2.0 * np.exp(-t / 200.0) * np.sin(2 * np.pi * t / 10.0)
    out = classify(make_ts(t, V=V))
    assert out.kind is OutcomeKind.TRANSIENT
    assert "extremes of V change" in out.message


def test_aliased_cycle_is_not_periodic():
    t = np.arange(0.0, 400.0, 0.5)  # 8 samples per 4 s period: too coarse to trust
    V = 60.0 + np.sin(2 * np.pi * t / 4.0 + 0.3)
    out = classify(make_ts(t, V=V))
    assert out.kind is OutcomeKind.TRANSIENT


# ---- classify: transient, failed, edge cases -------------------------------------------------
def test_slow_drift_is_transient_with_its_drift():
    t = np.arange(0.0, 400.0, 0.1)
    V = 77.0 - 0.002 * t  # 0.1 m/s per 50 s, far above 1e-5 * 77
    out = classify(make_ts(t, V=V, psi=0.01 * t))
    assert out.kind is OutcomeKind.TRANSIENT and not out.settled
    assert out.drift["V"] == pytest.approx(-0.002 * 50.0, rel=1e-6)  # last sample dropped
    assert out.psi_dot == pytest.approx(0.01, rel=1e-9)  # current estimate, reported too
    assert out.turn_radius == pytest.approx(out.mean["V"] / 0.01, rel=1e-9)
    assert "V drifts by -0.1 m/s" in out.message
    assert not settled(make_ts(t, V=V))


def test_failed_run_reports_status():
    t = np.linspace(0.0, 30.0, 301)
    ts = TimeSeries(
        t=t,
        channels={c: np.zeros_like(t) for c in CHANNELS},
        status=RunStatus.ROLLOVER,
        message="|phi| = 0.61 rad > 0.5 rad at t = 29.9 s",
    )
    out = classify(ts)
    assert out.kind is OutcomeKind.FAILED and out.status is RunStatus.ROLLOVER
    assert "rollover" in out.message and "0.61 rad" in out.message
    assert not settled(ts)


def test_too_short_and_nan():
    t = np.linspace(0.0, 20.0, 201)
    out = classify(make_ts(t, V=np.full_like(t, 70.0)), window=50.0)
    assert out.kind is OutcomeKind.TRANSIENT and "too short" in out.message
    out = classify(make_ts(np.array([0.0, 1.0]), V=np.ones(2)))
    assert out.kind is OutcomeKind.TRANSIENT and "too few samples" in out.message
    t = np.linspace(0.0, 100.0, 1001)
    V = np.full_like(t, 70.0)
    V[-20] = np.nan
    out = classify(make_ts(t, V=V))
    assert out.kind is OutcomeKind.FAILED and "non-finite" in out.message
    # a NaN only in the dropped last sample is ignored
    V = np.full_like(t, 70.0)
    V[-1] = np.nan
    assert classify(make_ts(t, V=V)).kind is OutcomeKind.STEADY
    with pytest.raises(ValueError):
        classify(make_ts(t), window=0.0)


def test_outcome_is_immutable():
    out = Outcome(OutcomeKind.STEADY, "x", mean={"V": 1.0})
    with pytest.raises(AttributeError):
        out.kind = OutcomeKind.FAILED  # type: ignore[misc]
    with pytest.raises(TypeError):
        out.mean["V"] = 2.0  # type: ignore[index]


@settings(max_examples=30, deadline=None)
@given(
    period=st.floats(2.0, 25.0),
    amplitude=st.floats(0.05, 5.0),
    offset=st.floats(5.0, 100.0),
    phase=st.floats(0.0, 2 * math.pi),
)
def test_any_sinusoid_is_periodic_with_its_period(period, amplitude, offset, phase):
    t = np.arange(0.0, 6.0 * period + 10.0, period / 40.0)
    V = offset + amplitude * np.sin(2 * np.pi * t / period + phase)
    window = 4.5 * period  # room for the 4 maxima and minima of 3 cycles
    out = classify(make_ts(t, V=V, beta=np.zeros_like(t) + 0.01), window=window)
    assert out.kind is OutcomeKind.PERIODIC, out.message
    assert out.period == pytest.approx(period, rel=1e-4)
    assert out.maximum["V"] == pytest.approx(offset + amplitude, abs=1e-3 * amplitude)
    assert out.minimum["V"] == pytest.approx(offset - amplitude, abs=1e-3 * amplitude)
