"""Time-domain runs of the full model: straight run, steady turn against Newton, mirror symmetry,
failures returned with their status and the data up to the failure.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from reduced_model import (
    CHANNELS,
    REDUCED_STATES,
    GroundModel,
    OutcomeKind,
    RunStatus,
    TestPoint,
    classify,
    spec_parameters,
)
from reduced_model.simulate import (
    SimulationLimits,
    SteerStep,
    simulate,
    simulate_test_point,
    straight_run_initial_state,
)

# channel name -> reduced-state name, for comparing a run's end with an equilibrium
STATE_CHANNEL = {s: ("Z" if s == "Z_g" else s) for s in REDUCED_STATES}


@pytest.fixture(scope="module")
def model60() -> GroundModel:
    return GroundModel(spec_parameters().replace(V0=60.0))


def end_state(ts) -> np.ndarray:
    return np.array([ts.channel(STATE_CHANNEL[s])[-1] for s in REDUCED_STATES])


def test_straight_run_stays_straight():
    model = GroundModel(spec_parameters())  # V0 = 77 m/s
    V0 = model.params.V0
    x0 = straight_run_initial_state(model, V0)
    calls = []
    ts = simulate(model, x0, 200.0, 0.0, progress=lambda t, t_end: calls.append((t, t_end)))
    assert [c[0] for c in calls] == pytest.approx(np.arange(10.0, 201.0, 10.0))  # 10 s pieces
    assert all(c[1] == 200.0 for c in calls)
    trim = model.trim_straight(V0)
    np.testing.assert_allclose([ts.P_n[0], ts.P_ml[0], ts.P_mr[0]], trim.loads, rtol=1e-12)
    np.testing.assert_allclose([ts.s_n[0], ts.s_ml[0], ts.s_mr[0]], trim.strokes, rtol=1e-12)
    assert ts.status is RunStatus.COMPLETED and ts.source == "reduced"
    assert ts.t[-1] == pytest.approx(200.0) and len(ts) == 4001  # 0.05 s sampling
    assert np.max(np.abs(ts.Y)) < 1e-6
    assert np.max(np.abs(ts.V - V0)) < 1e-6 * V0
    assert np.max(np.abs(ts.psi)) < 1e-9
    # Along the runway X = (u cos θ0 + w sin θ0) t: the body-axis speed V = sqrt(u² + v²) is
    # tilted by the trim pitch θ0 (w = u tan θ0 keeps the CG height constant).
    u, w, theta0 = x0[0], x0[2], x0[7]
    assert u * math.sin(theta0) == pytest.approx(w * math.cos(theta0), rel=1e-8)
    np.testing.assert_allclose(
        ts.X, (u * math.cos(theta0) + w * math.sin(theta0)) * ts.t, rtol=1e-8
    )
    for c in CHANNELS:
        assert np.all(np.isfinite(ts.channel(c))), c
    assert ts.metadata["params"]["V0"] == V0 and ts.work["nfev"] > 0


def test_steady_turn_matches_newton_equilibrium(model60):
    # θ_l = 0.005 rad at V0 = 60 m/s: a stable fast turn (below the first Hopf point of the
    # spec §8 prototype at 0.0101 rad). The slowest eigenvalue is about -0.008 1/s (the speed
    # mode, τ ≈ 125 s), so 2000 s bring the state within ~1e-8 of the equilibrium.
    theta = 0.005
    tp = TestPoint(60.0, 60.0, theta, 2.0)
    ts = simulate_test_point(model60, tp, t_end=2000.0, sample_period=0.25)
    assert ts.status is RunStatus.COMPLETED
    x_end = end_state(ts)
    eq = model60.equilibrium(x_end, steer_angle=theta)
    assert eq.converged and eq.stable
    scale = np.abs(eq.x) + np.array([1.0] * 3 + [1e-2] * 3 + [1e-2] * 2 + [1.0] + [0.1] * 3)
    assert np.max(np.abs(x_end - eq.x) / scale) < 1e-6
    # the classifier agrees, and its turn radius is the equilibrium's V/|ψ̇|
    out = classify(ts, window=50.0)
    assert out.kind is OutcomeKind.STEADY, out.message
    V_star = math.hypot(eq.x[0], eq.x[1])
    psi_dot = model60.outputs(eq.x, names=["yaw_rate"], steer_angle=theta)["yaw_rate"]
    assert out.mean["V"] == pytest.approx(V_star, rel=1e-6)
    assert out.mean["r"] == pytest.approx(eq.x[5], rel=1e-5)
    assert out.mean["beta"] == pytest.approx(math.atan2(eq.x[1], eq.x[0]), rel=1e-5)
    assert out.turn_radius == pytest.approx(V_star / abs(float(psi_dot)), rel=1e-5)
    assert ts.Y[-1] != 0.0 and out.mean["r"] > 0.0  # positive steering turns right


def test_slow_turn_at_0p1_rad_matches_newton_equilibrium(model60):
    # The brief's θ_l = 0.1 rad at V0 = 60 m/s. Released from the 60 m/s straight run the inner
    # wheel lifts (test below); released at 12 m/s the run settles on the slow, small-radius
    # branch (least-damped eigenvalues -0.24 ± 0.20i 1/s), within 1e-6 in 200 s.
    theta = 0.1
    ts = simulate_test_point(model60, TestPoint(60.0, 12.0, theta, 2.0), t_end=200.0)
    assert ts.status is RunStatus.COMPLETED
    x_end = end_state(ts)
    eq = model60.equilibrium(x_end, steer_angle=theta)
    assert eq.converged and eq.stable
    scale = np.abs(eq.x) + np.array([1.0] * 3 + [1e-2] * 3 + [1e-2] * 2 + [1.0] + [0.1] * 3)
    assert np.max(np.abs(x_end - eq.x) / scale) < 1e-6
    out = classify(ts)
    assert out.kind is OutcomeKind.STEADY, out.message
    V_star = math.hypot(eq.x[0], eq.x[1])
    assert out.mean["V"] == pytest.approx(V_star, rel=1e-6)
    assert 5.0 < V_star < 20.0 and out.turn_radius < 200.0  # slow and tight


def test_stop_when_settled_ends_early_on_the_same_turn(model60):
    tp = TestPoint(60.0, 60.0, 0.005, 2.0)
    full = simulate_test_point(model60, tp, t_end=2000.0, sample_period=0.25)
    short = simulate_test_point(
        model60, tp, t_end=2000.0, sample_period=0.25, stop_when_settled=True, settle_window=50.0
    )
    assert short.status is RunStatus.COMPLETED and short.metadata["stopped_settled"]
    assert short.t[-1] < full.t[-1]
    # it stopped only once steady to 1e-5 (the classifier's tolerance) over 50 s
    assert short.V[-1] == pytest.approx(full.V[-1], rel=1e-4)
    k = len(short)
    np.testing.assert_allclose(short.V, full.V[:k], rtol=1e-9)


def test_mirror_runs_are_mirror_images(model60):
    # f(S x; -θ_l) = S f(x; θ_l) holds exactly, but the two runs take slightly different steps
    # (the error control sees different round-off), so they agree to the integrator's accuracy
    # (rtol = 1e-8): 1e-7 of each channel's scale.
    a = simulate_test_point(model60, TestPoint(60.0, 60.0, 0.005, 1.0), t_end=100.0)
    b = simulate_test_point(model60, TestPoint(60.0, 60.0, -0.005, 1.0), t_end=100.0)
    assert a.status is b.status is RunStatus.COMPLETED
    flip = ("v", "r", "beta", "psi", "Y", "phi", "slip_n")
    same = ("V", "u", "X", "theta", "P_n", "s_n")
    swap = (("P_ml", "P_mr"), ("s_ml", "s_mr"))
    for c in flip:
        scale = np.max(np.abs(a.channel(c)))
        assert scale > 0, c
        np.testing.assert_allclose(b.channel(c), -a.channel(c), rtol=0, atol=1e-7 * scale)
    for c in same:
        scale = np.max(np.abs(a.channel(c)))
        np.testing.assert_allclose(b.channel(c), a.channel(c), rtol=0, atol=1e-7 * scale)
    for left, right in swap:
        scale = np.max(np.abs(a.channel(right)))
        np.testing.assert_allclose(b.channel(left), a.channel(right), rtol=0, atol=1e-7 * scale)
    np.testing.assert_allclose(b.slip_ml, -a.slip_mr, atol=1e-7 * np.max(np.abs(a.slip_mr)))
    assert a.Y[-1] > 0 > b.Y[-1]


def test_large_steering_step_lifts_the_inner_wheel(model60):
    # 0.1 rad at 60 m/s: the lateral load transfer of the short track and high CG unloads the
    # inner (right) main wheel about 1 s after the step.
    tp = TestPoint(60.0, 60.0, 0.1, 2.0)
    ts = simulate_test_point(model60, tp, t_end=400.0)
    assert ts.status is RunStatus.LIFTOFF
    assert "right main" in ts.message
    assert 2.0 < ts.t[-1] < 10.0 and len(ts) > 40  # the data up to the failure are kept
    assert ts.P_mr[-1] < 1.0 and np.all(ts.P_mr[ts.t <= 2.0] > 2e4)
    out = classify(ts)
    assert out.kind is OutcomeKind.FAILED and out.status is RunStatus.LIFTOFF
    # without the lift-off test the same run rolls beyond the roll limit or stops
    ts2 = simulate_test_point(model60, tp, t_end=60.0, limits=SimulationLimits(liftoff_time=1e3))
    assert ts2.status in (RunStatus.ROLLOVER, RunStatus.STOPPED)


def test_rollover_status():
    model = GroundModel(spec_parameters().replace(V0=45.0))
    ts = simulate_test_point(
        model, TestPoint(45.0, 45.0, 0.3, 2.0), t_end=60.0,
        limits=SimulationLimits(liftoff_time=1e3, roll_limit=0.3),
    )  # fmt: skip
    assert ts.status is RunStatus.ROLLOVER
    assert abs(ts.phi[-1]) > 0.3 and np.all(np.abs(ts.phi[:-1]) <= 0.3)


def test_stopped_status():
    # No thrust from 5 m/s: rolling friction μ g ≈ 0.2 m/s² stops the aircraft in ≈ 25 s.
    p = spec_parameters()
    model = GroundModel(p, thrust=0.0)
    ts = simulate(model, straight_run_initial_state(model, 5.0), 100.0, 0.0)
    assert ts.status is RunStatus.STOPPED
    t_stop = (5.0 - 0.5) / (p.mu * p.g)  # deceleration bound ignoring the small drag
    assert ts.t[-1] == pytest.approx(t_stop, rel=0.1)
    assert ts.V[-1] < 0.5 <= ts.V[-2]


def test_speed_limit_diverged():
    model = GroundModel(spec_parameters(), thrust=1e5)  # 1.3 g of thrust
    ts = simulate(
        model,
        straight_run_initial_state(model, 77.0),
        100.0,
        0.0,
        limits=SimulationLimits(speed_limit=100.0),
    )
    assert ts.status is RunStatus.DIVERGED and "speed" in ts.message
    assert ts.V[-1] > 100.0 and ts.t[-1] < 5.0


class NaNModel(GroundModel):
    """The default model whose right-hand side turns NaN once X_g passes 500 m."""

    def rhs_full(self, x, steer_angle=None, thrust=None):
        f = super().rhs_full(x, steer_angle, thrust)
        return f * np.nan if x[13] > 500.0 else f


class RaisingModel(GroundModel):
    def rhs_full(self, x, steer_angle=None, thrust=None):
        if x[13] > 300.0:
            raise FloatingPointError("overflow in the oleo law")
        return super().rhs_full(x, steer_angle, thrust)


@pytest.mark.parametrize("cls", [NaNModel, RaisingModel])
def test_model_failure_returns_partial_data(cls):
    model = cls(spec_parameters())
    ts = simulate(model, straight_run_initial_state(model, 77.0), 50.0, 0.0)
    assert ts.status in (RunStatus.SOLVER_FAILED, RunStatus.DIVERGED)
    assert ts.status is RunStatus.SOLVER_FAILED or "non-finite" in ts.message
    if cls is RaisingModel:
        assert "FloatingPointError" in ts.message and "overflow" in ts.message
    assert 0.0 < ts.t[-1] < 10.0  # X_g = 77 t passes 300/500 m before 7 s
    assert np.all(np.isfinite(ts.V)) and len(ts) >= 2
    assert classify(ts).kind is OutcomeKind.FAILED


def test_steering_specs_and_bad_input():
    model = GroundModel(spec_parameters())
    x0 = straight_run_initial_state(model, 77.0)
    step = simulate(model, x0, 4.0, SteerStep(0.002, 1.0))
    fun = simulate(model, x0, 4.0, lambda t: 0.002 if t >= 1.0 else 0.0, sample_period=0.05)
    # the callable has no breakpoint: the integrator steps across the jump, still within tol
    np.testing.assert_allclose(fun.r, step.r, atol=1e-6 * np.max(np.abs(step.r)))
    assert np.all(step.steer[step.t < 1.0] == 0.0) and np.all(step.steer[step.t >= 1.0] == 0.002)
    const = simulate(model, x0[:12], 2.0, 0.002, t_eval=np.linspace(0.0, 2.0, 5))
    assert len(const) == 5 and const.psi[0] == 0.0
    for bad in (
        {"t_end": -1.0},
        {"method": "RK45"},
        {"sample_period": 0.0},
    ):
        kwargs = {"t_end": 2.0} | bad
        with pytest.raises(ValueError):
            simulate(model, x0, steer=0.0, **kwargs)
    with pytest.raises(ValueError):
        simulate(model, x0[:5], 2.0)
    with pytest.raises(ValueError, match="steer"):
        simulate(model, x0, 2.0, 2.0)


def test_wall_time_of_a_400_s_run():
    model = GroundModel(spec_parameters())
    tp = TestPoint(77.0, 75.0, 0.005, 2.0)
    t0 = time.perf_counter()
    ts = simulate_test_point(model, tp, t_end=400.0)
    wall = time.perf_counter() - t0
    assert ts.status is RunStatus.COMPLETED and len(ts) == 8001
    # Cost regression bound (measured ≈ 1–2 s on the 2-core CI machine, unloaded).
    assert wall < 30.0
    assert ts.work["nfev"] < 60_000


# ---------------------------------------------------------------------------------------------
# The kick hook (reduced_model.Pulse)
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"t_start": math.nan, "duration": 1.0}, "t_start"),
        ({"t_start": 1.0, "duration": 0.0}, "duration"),
        ({"t_start": 1.0, "duration": 2000.0}, "duration"),
        ({"t_start": 1.0, "duration": 1.0, "yaw_moment": math.inf}, "yaw_moment"),
        ({"t_start": 1.0, "duration": 1.0, "side_force": "5"}, "side_force"),
        ({"t_start": True, "duration": 1.0}, "t_start"),
    ],
)
def test_pulse_rejects_bad_fields(kwargs, field):
    from reduced_model import ParameterError, Pulse

    with pytest.raises(ParameterError, match=field) as err:
        Pulse(**kwargs)
    assert err.value.field == field


def test_pulse_shape_and_impulse_closed_form():
    from scipy.integrate import quad

    from reduced_model import Pulse

    p = Pulse(t_start=2.0, duration=0.8, yaw_moment=1500.0, side_force=-300.0)
    assert p.breakpoints == (2.0, 2.8) and p.t_end == pytest.approx(2.8)
    assert p.loads(1.99) == (0.0, 0.0) and p.loads(2.81) == (0.0, 0.0)
    assert p.loads(2.4) == pytest.approx((-300.0, 1500.0))  # the half-sine's peak
    # the impulse is the time integral of the loads: 2 d / pi times the peak
    for k, peak in enumerate((-300.0, 1500.0)):
        integral, _ = quad(lambda t, k=k: p.loads(t)[k], 0.0, 5.0, points=[2.0, 2.8])
        assert p.impulse[k] == pytest.approx(integral, rel=1e-10)
        assert p.impulse[k] == pytest.approx(2.0 * 0.8 / math.pi * peak, rel=1e-14)
    np.testing.assert_allclose(p.shape(np.array([2.0, 2.2, 2.8])), [0.0, math.sqrt(0.5), 0.0],
                               atol=1e-14)  # fmt: skip
    assert p.to_dict()["kind"] == "half_sine"


def test_kick_response_is_the_linear_response():
    """A small kick on the straight-run equilibrium: kicked minus undisturbed run equals the
    response of the linearised system x' = J x + b(t) (b = Y(t)/m on v', N(t)/I_z on r'),
    integrated independently with the exact Jacobian; 1e-3 of the peak (the kick is small
    enough that the quadratic terms stay below that)."""
    from scipy.integrate import solve_ivp

    from reduced_model import Pulse
    from reduced_model.model import state_index

    model = GroundModel(spec_parameters())  # V0 = 77 m/s: the straight run is an equilibrium
    p = model.params
    x0 = straight_run_initial_state(model, p.V0)
    pulse = Pulse(t_start=0.5, duration=1.0, yaw_moment=1e-3 * p.Iz, side_force=5e-4 * p.mass)
    te = np.linspace(0.0, 12.0, 241)
    kicked = simulate(model, x0, 12.0, 0.0, disturbance=pulse, t_eval=te, rtol=1e-10)
    ref = simulate(model, x0, 12.0, 0.0, t_eval=te, rtol=1e-10)
    assert kicked.metadata["disturbance"] == pulse.to_dict() and ref.metadata["disturbance"] is None
    J = model.jacobian_full(x0)
    iv, ir = state_index("v", full=True), state_index("r", full=True)

    def lin(t, dx):
        Y, N = pulse.loads(t)
        out = J @ dx
        out[iv] += Y / p.mass
        out[ir] += N / p.Iz
        return out

    sol = solve_ivp(lin, (0.0, 12.0), np.zeros(15), t_eval=te, rtol=1e-10, atol=1e-14,
                    method="Radau", jac=lambda t, dx: J, max_step=0.05)  # fmt: skip
    for name in ("v", "r", "psi", "Y"):
        d = kicked.channel(name) - ref.channel(name)
        dl = sol.y[state_index({"Y": "Y_g"}.get(name, name), full=True)]
        assert np.max(np.abs(d)) > 0
        np.testing.assert_allclose(d, dl, atol=1e-3 * np.max(np.abs(dl)))
    # nothing happens before the pulse (the runs differ only by where the integrator restarts)
    before = te < pulse.t_start
    np.testing.assert_allclose(kicked.r[before], ref.r[before], rtol=0.0, atol=1e-15)


def test_settled_stop_waits_for_the_pulse():
    """A run on an equilibrium is settled at once; with a pulse pending, the settled test
    looks only after the pulse has ended (the kick is never skipped)."""
    from reduced_model import Pulse

    model = GroundModel(spec_parameters())
    x0 = straight_run_initial_state(model, model.params.V0)
    opts = {"stop_when_settled": True, "settle_window": 20.0, "sample_period": 0.5}
    quiet = simulate(model, x0, 200.0, 0.0, **opts)
    assert quiet.metadata["stopped_settled"] and quiet.t[-1] <= 40.0
    pulse = Pulse(t_start=60.0, duration=1.0, yaw_moment=1e-3 * model.params.Iz)
    kicked = simulate(model, x0, 200.0, 0.0, disturbance=pulse, **opts)
    assert kicked.t[-1] >= pulse.t_end + 20.0
    assert np.max(np.abs(kicked.r)) > 1e-4  # the kick happened
