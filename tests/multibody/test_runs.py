"""Physics checks of the multibody model on short runs (exudyn_notes §7 b).

* static settle: the tyre loads carry the weight less the upward aerodynamic and thrust forces;
* the straight run with zero steering stays straight, at the trimmed speed;
* steering ±θ gives mirror-image runs, and the signs of the mapped channels are physical;
* failures come back as a status with the data up to the failure; a settled run stops early.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from multibody import simulate
from multibody._laws import Laws
from reduced_model import spec_parameters as pinned_parameters
from reduced_model.model import GroundModel
from reduced_model.simulate import SimulationLimits
from reduced_model.timeseries import RunStatus, TestPoint, classify


@pytest.fixture(scope="module")
def params():
    return pinned_parameters()


@pytest.fixture(scope="module")
def straight(params):
    return simulate(params, TestPoint(60.0, 60.0, 0.0, 2.0), 200.0, early_stop=False)


@pytest.fixture(scope="module")
def mirror_pair(params):
    runs = {}
    for sign in (1.0, -1.0):
        runs[sign] = simulate(params, TestPoint(20.0, 20.0, sign * 0.02, 1.0), 40.0)
    return runs


def test_static_loads_carry_the_weight(params, straight):
    ts = straight
    assert ts.status is RunStatus.COMPLETED
    laws = Laws(params)
    i = 0  # the settled initial state
    u, v, w, p, q, r = (float(ts.channel(c)[i]) for c in ("u", "v", "w", "p", "q", "r"))
    X, _, Z, _, _, _ = laws.airframe(u, v, w, p, q, r)
    X += ts.metadata["thrust"]
    th = float(ts.theta[i])
    upward = -(-math.sin(th) * X + math.cos(th) * Z)  # body force -> up component (phi = 0)
    loads = ts.P_n[i] + ts.P_ml[i] + ts.P_mr[i]
    # The piston masses are part of M, so the three tyres carry the whole weight.
    assert loads == pytest.approx(params.mass * params.g - upward, rel=1e-6)
    assert ts.P_ml[i] == pytest.approx(ts.P_mr[i], rel=1e-9)
    # Nose/main split as the reduced model's own straight-run trim at the same speed (0.5 %);
    # both also carry the same weight less lift to 0.2 % (the pitch attitudes differ by 0.02°
    # because the piston weights shorten the multibody strokes, which changes the lift).
    trim = GroundModel(params.replace(V0=60.0)).trim_straight()
    share = ts.P_n[i] / loads
    assert share == pytest.approx(trim.loads[0] / trim.loads.sum(), rel=5e-3)
    assert loads == pytest.approx(trim.loads.sum(), rel=2e-3)
    assert ts.metadata["thrust"] == pytest.approx(trim.thrust, rel=2e-3)


def test_straight_run_stays_straight_at_the_trimmed_speed(straight):
    ts = straight
    assert ts.t[-1] >= 200.0 - 0.1
    assert np.max(np.abs(ts.Y)) < 1e-6
    assert np.max(np.abs(ts.psi)) < 1e-9
    assert np.max(np.abs(ts.r)) < 1e-9
    assert np.max(np.abs(ts.V - 60.0)) < 1e-5 * 60.0  # the multibody trim holds V0
    assert classify(ts).kind.value == "steady"


def test_mirror_image_runs(mirror_pair):
    a, b = mirror_pair[1.0], mirror_pair[-1.0]
    assert a.status is RunStatus.COMPLETED and b.status is RunStatus.COMPLETED
    n = min(len(a), len(b))
    scale = {"V": 20.0, "u": 20.0, "X": 800.0, "theta": 0.01, "s_n": 0.1, "P_n": 1e4}
    for c, s in scale.items():
        assert np.allclose(a.channel(c)[:n], b.channel(c)[:n], rtol=0, atol=1e-7 * s), c
    odd = {"v": 1.0, "r": 0.1, "beta": 0.05, "psi": 1.0, "Y": 50.0, "phi": 0.01, "slip_n": 0.05}
    for c, s in odd.items():
        assert np.allclose(a.channel(c)[:n], -b.channel(c)[:n], rtol=0, atol=1e-7 * s), c
    for x, y in (("P_ml", "P_mr"), ("s_ml", "s_mr")):
        assert np.allclose(a.channel(x)[:n], b.channel(y)[:n], rtol=1e-7, atol=1e-6), x
    assert np.allclose(a.slip_ml[:n], -b.slip_mr[:n], rtol=0, atol=1e-8)


def test_signs_of_a_right_turn(mirror_pair):
    ts = mirror_pair[1.0]  # positive steering turns right (model_spec §1)
    end = slice(-40, None)
    assert np.all(ts.r[end] > 0)
    assert ts.psi[-1] > 0.5 and ts.Y[-1] > 0  # heading and track bend to the right
    assert np.all(ts.P_ml[end] > ts.P_mr[end])  # the outer (left) main carries more
    assert np.all(ts.phi[end] < 0)  # rolls outward: left wing down
    assert np.all(ts.s_ml[end] > ts.s_mr[end])
    # Near-kinematic turn at 20 m/s: radius within 20 % of wheelbase / tan(steer).
    radius = ts.V[-2] / ts.r[-2]
    p = pinned_parameters()
    assert radius == pytest.approx((p.a_n + p.a_m) / math.tan(0.02), rel=0.2)


def test_failure_is_a_status_with_data(params):
    # At 60 m/s a 0.1 rad step lifts the inner (right) main wheel within about a second.
    ts = simulate(params, TestPoint(60.0, 60.0, 0.1, 2.0), 400.0)
    assert ts.status is RunStatus.LIFTOFF
    assert "right main" in ts.message
    assert 2.0 < ts.t[-1] < 10.0 and len(ts) > 40
    assert np.all(np.isfinite(ts.V))
    assert classify(ts).kind.value == "failed"


def test_settled_run_stops_early(params):
    ts = simulate(params, TestPoint(45.0, 45.0, 0.0, 2.0), 400.0, settle_window=20.0)
    assert ts.status is RunStatus.COMPLETED and ts.metadata["stopped_settled"]
    assert ts.t[-1] < 100.0
    assert classify(ts, window=20.0).kind.value == "steady"


def test_limits_are_the_reduced_models(params):
    # a generous lift-off allowance lets the same manoeuvre run on into a ground loop
    ts = simulate(
        params, TestPoint(60.0, 60.0, 0.1, 2.0), 60.0, limits=SimulationLimits(liftoff_time=60.0)
    )
    assert ts.status in (RunStatus.STOPPED, RunStatus.ROLLOVER, RunStatus.COMPLETED)
    assert np.max(np.abs(ts.beta)) > 0.5  # the sideslip grows far beyond the tyre peak


def test_bearing_friction_reads_the_tyre_force():
    # mu_c > 0: the oleo user function adds mu_c F_h (2 l_a + l_b)/l_b tanh(sdot/eps_s) with F_h
    # the tyre force across the strut, read from the tyre connector of the same gear.
    from multibody import build_model
    from multibody._model import _oleo_function
    from reduced_model import laws as L

    p = pinned_parameters().replace(mu_c=0.1)
    model = build_model(p, TestPoint(30.0, 30.0, 0.2), symbolic=False)
    mbs = model._mbs
    g = "ml"
    law = model.laws.gear(g)
    guard = model._stroke_guard(g)
    with_friction = _oleo_function(law, guard, p.K_st, model._horizontal_tyre_force(g))
    f = mbs.GetObjectOutput(model._tyres[g], exu_output().ForceLocal)
    Fe = law.constants.k_z * p.eps_z
    F_h = math.sqrt(f[0] ** 2 + f[1] ** 2 + Fe**2) - Fe
    for s, sdot in ((0.12, 0.01), (0.14, -0.002), (0.05, 0.3)):
        got = -with_friction(mbs, 0.0, 0, -s, -sdot, 0.0, 0.0, 0.0)
        want = L.oleo_force(s, sdot, F_h, law.constants)
        assert got == pytest.approx(want, rel=1e-12)
        friction = L.strut_friction_force(s, sdot, F_h, law.constants)
        assert got - L.oleo_force(s, sdot, 0.0, law.constants) == pytest.approx(friction, rel=1e-9)


def exu_output():
    import exudyn

    return exudyn.OutputVariableType


def test_solver_failure_is_a_status_with_data(params):
    # Newton tolerances far below round-off cannot be met: Exudyn raises SolverError during the
    # settling; simulate returns it as SOLVER_FAILED with the samples recorded up to then.
    from multibody import SolverSettings

    ts = simulate(
        params,
        TestPoint(60.0, 60.0, 0.0, 1.0),
        20.0,
        solver=SolverSettings(newton_rtol=1e-12, newton_atol=1e-14),
    )
    assert ts.status is RunStatus.SOLVER_FAILED
    assert "SolverError" in ts.message and "settling" in ts.message
    assert len(ts) > 10 and np.all(np.isfinite(ts.V))


# ---------------------------------------------------------------------------------------------
# The kick hook (reduced_model.Pulse) and the start on a reduced state
# ---------------------------------------------------------------------------------------------
def test_pulse_impulse_free_flight_like(params):
    """Lateral tyre curves scaled by 1e-4 at 10 m/s (nothing resists a lateral kick but the
    small aerodynamic damping): a 0.2-s half-sine yaw moment changes r by impulse / I_z and a
    side force changes v by impulse / m. Both models agree to 1e-3 at the end of the pulse
    (measured 5.3e-4 and 5.4e-4 at h = 5 ms), and each is within 5e-3 of the closed form (the
    aerodynamic yaw damping and the yaw-sideslip coupling over the pulse: measured 1.3e-3 /
    0.9e-3 reduced, 1.8e-3 / 1.4e-3 multibody). The loads are off while the trim settles: the
    kicked and the undisturbed runs start from the same state."""
    from multibody import SolverSettings, TrimSettings
    from reduced_model import Pulse
    from reduced_model.simulate import simulate_test_point

    free = {"tyre_n_kf": 1e-4 * params.tyre_n_kf, "tyre_m_kf": 1e-4 * params.tyre_m_kf}
    p = params.replace(V0=10.0, **free)
    tp = TestPoint(10.0, 10.0, 0.0, 0.0)
    solver = SolverSettings(step=0.005, sample_period=0.005)
    trim = TrimSettings(duration=10.0)  # a short straight trim: it only sets the thrust
    for pulse, chan, ref_change in (
        (Pulse(0.5, 0.2, yaw_moment=0.05 * p.Iz), "r", 0.05 * 0.4 / math.pi),
        (Pulse(0.5, 0.2, side_force=0.05 * p.mass), "v", 0.05 * 0.4 / math.pi),
    ):
        opts = {"solver": solver, "trim": trim, "early_stop": False}
        kicked = simulate(p, tp, 0.8, disturbance=pulse, **opts)
        ref = simulate(p, tp, 0.8, **opts)
        assert kicked.metadata["disturbance"] == pulse.to_dict()
        i = int(np.argmin(np.abs(kicked.t - pulse.t_end)))
        assert kicked.t[i] == pytest.approx(pulse.t_end, abs=1e-9)
        for c in ("u", "v", "r", "phi", "s_n"):
            assert kicked.channel(c)[0] == ref.channel(c)[0]
        d_mb = kicked.channel(chan)[i] - ref.channel(chan)[i]
        te = np.array([0.0, pulse.t_start, pulse.t_end, 0.8])
        kr = simulate_test_point(p, tp, 0.8, disturbance=pulse, t_eval=te)
        rr = simulate_test_point(p, tp, 0.8, t_eval=te)
        d_red = kr.channel(chan)[2] - rr.channel(chan)[2]
        assert d_mb == pytest.approx(d_red, rel=1e-3)
        assert d_red == pytest.approx(ref_change, rel=5e-3)
        assert d_mb == pytest.approx(ref_change, rel=5e-3)


def test_start_on_a_reduced_turn_and_kick_it(params):
    """``initial_state`` assembles the multibody model in a reduced equilibrium (the first
    sample is that state to round-off) and it stays there to within the models' difference;
    a yaw kick on that turn gives the same response in both models: kicked minus undisturbed
    runs agree, relative to the response's peak, to 5e-3 in r, 1e-2 in V and 3e-2 in β
    (measured 2.0e-3, 6.2e-3, 2.2e-2: the models' lateral dynamics differ by that much, see
    the dominant-mode check's lateral mode; a wrong sign or size of the load would be O(1))."""
    from reduced_model import REDUCED_STATES, Pulse
    from reduced_model.simulate import simulate as simulate_reduced
    from reduced_model.simulate import straight_run_initial_state

    model = GroundModel(params.replace(V0=20.0))
    theta = 0.02
    eq = model.equilibrium(straight_run_initial_state(model, 20.0)[:12], steer_angle=theta)
    assert eq.converged
    x = np.asarray(eq.x)
    tp = TestPoint(20.0, 20.0, theta, 1.0)
    pulse = Pulse(1.0, 1.0, yaw_moment=0.01 * params.Iz)
    km = simulate(params, tp, 15.0, early_stop=False, initial_state=x, disturbance=pulse)
    rm = simulate(params, tp, 15.0, early_stop=False, initial_state=x)
    chan = {"Z_g": "Z"}
    start = np.array([rm.channel(chan.get(n, n))[0] for n in REDUCED_STATES])
    np.testing.assert_allclose(start, x, rtol=1e-12, atol=1e-12)
    assert np.all(rm.steer == theta)
    assert rm.V[-1] == pytest.approx(math.hypot(x[0], x[1]), rel=5e-3)
    x0 = np.concatenate([x, np.zeros(3)])
    kr = simulate_reduced(model, x0, 15.0, theta, disturbance=pulse, sample_period=0.04)
    rr = simulate_reduced(model, x0, 15.0, theta, sample_period=0.04)
    n = min(len(kr), len(km))
    np.testing.assert_allclose(km.t[:n], kr.t[:n], atol=1e-9)
    for c, tol in (("r", 5e-3), ("V", 1e-2), ("beta", 3e-2)):
        d_red = (kr.channel(c) - rr.channel(c))[:n]
        d_mb = (km.channel(c) - rm.channel(c))[:n]
        assert np.max(np.abs(d_mb - d_red)) <= tol * np.max(np.abs(d_red)), c
