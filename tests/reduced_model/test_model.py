"""GroundModel: state layout, batch evaluation, symmetry, exact Jacobians, series stroke balance,
outputs, equilibria and the vector field handed to the continuation engine."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from reduced_model import (
    FULL_STATES,
    REDUCED_STATES,
    GroundModel,
    laws,
    mirror_state,
    spec_parameters,
    state_index,
)

PARAMS = spec_parameters()
MODEL = GroundModel(PARAMS)
TRIM = MODEL.trim_straight(77.0)

# Declared sampling box for property tests: offsets from the 77 m/s trim (SI units). It keeps
# every tyre in contact (deflection > 1 mm) and every strut off its stops, where the model is
# smooth on the scale of the finite-difference steps.
BOX = {
    "u": (-70.0, 40.0), "v": (-5.0, 5.0), "w": (-0.5, 0.5), "p": (-0.2, 0.2), "q": (-0.1, 0.1),
    "r": (-0.3, 0.3), "phi": (-0.01, 0.01), "theta": (-0.002, 0.002), "Z_g": (-0.004, 0.004),
    "s_n": (-0.05, 0.05), "s_ml": (-0.05, 0.05), "s_mr": (-0.05, 0.05),
}  # fmt: skip


@st.composite
def states(draw: st.DrawFn) -> np.ndarray:
    x = np.array(TRIM.x)
    for i, name in enumerate(REDUCED_STATES):
        lo, hi = BOX[name]
        x[i] += draw(st.floats(lo, hi))
    return x


def random_states(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.array([BOX[k][0] for k in REDUCED_STATES])
    hi = np.array([BOX[k][1] for k in REDUCED_STATES])
    return TRIM.x + lo + (hi - lo) * rng.random((n, len(REDUCED_STATES)))


def central_jacobian(f, x: np.ndarray) -> np.ndarray:
    """4th-order central differences, step scaled per state."""
    n = x.size
    J = np.empty((f(x).size, n))
    for j in range(n):
        h = 1e-6 * max(abs(x[j]), 1.0) if j < 2 else 1e-7 * max(abs(x[j]), 0.1)
        e = np.zeros(n)
        e[j] = h
        J[:, j] = (8 * (f(x + e) - f(x - e)) - (f(x + 2 * e) - f(x - 2 * e))) / (12 * h)
    return J


def test_state_layout() -> None:
    assert len(REDUCED_STATES) == 12 and FULL_STATES[:12] == REDUCED_STATES
    assert FULL_STATES[12:] == ("psi", "X_g", "Y_g")
    assert state_index("Z_g") == 8 and state_index("Y_g", full=True) == 14
    with pytest.raises(ValueError, match="psi"):
        state_index("psi")


def test_batch_equals_loop_exactly() -> None:
    X = random_states(40)
    th = 0.3
    B = MODEL.rhs(X, steer_angle=th)
    L = np.array([MODEL.rhs(x, steer_angle=th) for x in X])
    np.testing.assert_array_equal(B, L)
    JB = MODEL.jacobian(X[:5], steer_angle=th)
    JL = np.array([MODEL.jacobian(x, steer_angle=th) for x in X[:5]])
    np.testing.assert_array_equal(JB, JL)
    # arbitrary leading shape
    assert MODEL.rhs(X.reshape(4, 10, 12)).shape == (4, 10, 12)
    np.testing.assert_array_equal(MODEL.rhs(X.reshape(4, 10, 12)).reshape(40, 12), MODEL.rhs(X))
    with pytest.raises(ValueError, match=r"\(\.\.\., 12\)"):
        MODEL.rhs(np.zeros(11))


def test_full_system_extends_the_reduced_one() -> None:
    X = random_states(10, seed=3)
    rng = np.random.default_rng(4)
    XF = np.concatenate([X, rng.uniform(-3, 3, (10, 1)), rng.uniform(-1e3, 1e3, (10, 2))], 1)
    F = MODEL.rhs_full(XF, steer_angle=0.2)
    np.testing.assert_array_equal(F[:, :12], MODEL.rhs(X, steer_angle=0.2))
    u, v, w, _, q, r, phi, th = X[:, :8].T
    psi = XF[:, 12]
    np.testing.assert_allclose(F[:, 12], (q * np.sin(phi) + r * np.cos(phi)) / np.cos(th))
    # ground-track rates: first two rows of C_gb(phi, theta, psi) times (u, v, w)
    for k in range(10):
        c, s = np.cos, np.sin
        C = np.array(
            [
                [c(th[k]) * c(psi[k]),
                 s(phi[k]) * s(th[k]) * c(psi[k]) - c(phi[k]) * s(psi[k]),
                 c(phi[k]) * s(th[k]) * c(psi[k]) + s(phi[k]) * s(psi[k])],
                [c(th[k]) * s(psi[k]),
                 s(phi[k]) * s(th[k]) * s(psi[k]) + c(phi[k]) * c(psi[k]),
                 c(phi[k]) * s(th[k]) * s(psi[k]) - s(phi[k]) * c(psi[k])],
            ]
        )  # fmt: skip
        np.testing.assert_allclose(F[k, 13:15], C @ np.array([u[k], v[k], w[k]]), rtol=1e-13)


def test_mirror_symmetry() -> None:
    # model_spec §5.4: f(S x, -theta_l) = S f(x, theta_l)
    X = random_states(30, seed=5)
    for th in (0.0, 0.1, 1.2):
        a = MODEL.rhs(mirror_state(X), steer_angle=-th)
        b = mirror_state(MODEL.rhs(X, steer_angle=th))
        scale = np.abs(MODEL.rhs(X, steer_angle=th)).max(axis=0) + 1.0
        assert np.all(np.abs(a - b) <= 1e-12 * scale)
    rng = np.random.default_rng(6)
    XF = np.concatenate([X, rng.uniform(-3, 3, (30, 3))], 1)
    a = MODEL.rhs_full(mirror_state(XF), steer_angle=-0.4)
    b = mirror_state(MODEL.rhs_full(XF, steer_angle=0.4))
    scale = np.abs(b).max(axis=0) + 1.0
    assert np.all(np.abs(a - b) <= 1e-12 * scale)


@given(x=states(), th=st.floats(0.0, math.pi / 2))
@settings(max_examples=25, deadline=None)
def test_jacobian_against_central_differences(x: np.ndarray, th: float) -> None:
    # Declared bound besides BOX: every stroke rate |sdot| >= 1e-3 m/s. The spec's orifice
    # term c_o sdot|sdot| is only C¹ at sdot = 0 (equilibria), where central differences have
    # an O(h) error; the complex-step Jacobian is exact on both sides (checked below).
    sd = np.array([MODEL.outputs(x, [f"sdot_{g}"], th)[f"sdot_{g}"] for g in ("n", "ml", "mr")])
    assume(np.abs(sd).min() >= 1e-3)
    J = MODEL.jacobian(x, steer_angle=th)
    Jfd = central_jacobian(lambda z: MODEL.rhs(z, steer_angle=th), x)
    # relative to the size of each row (the rows mix units)
    scale = np.abs(J).max(axis=1, keepdims=True)
    assert np.all(np.abs(J - Jfd) <= 1e-6 * scale)


def test_jacobian_at_equilibrium_converges_with_finite_differences() -> None:
    # at sdot = 0 central differences converge only at O(h) (the sdot|sdot| kink of the
    # second derivative): their error must fall tenfold with the step, toward J
    J = MODEL.jacobian(TRIM.x, steer_angle=0.0)

    def fd(h: float) -> np.ndarray:
        out = np.empty((12, 12))
        for j in range(12):
            e = np.zeros(12)
            e[j] = h * max(abs(TRIM.x[j]), 0.1)
            out[:, j] = (MODEL.rhs(TRIM.x + e, 0.0) - MODEL.rhs(TRIM.x - e, 0.0)) / (2 * e[j])
        return out

    e1 = np.abs(fd(1e-5) - J).max()
    e2 = np.abs(fd(1e-6) - J).max()
    assert e2 < 0.2 * e1 and e2 <= 1e-4 * np.abs(J).max()


def test_jacobian_full_against_central_differences() -> None:
    x = np.concatenate([random_states(1, seed=8)[0], [0.7, 10.0, -3.0]])
    J = MODEL.jacobian_full(x, steer_angle=0.3)
    Jfd = central_jacobian(lambda z: MODEL.rhs_full(z, steer_angle=0.3), x)
    scale = np.abs(J).max(axis=1, keepdims=True)
    assert np.all(np.abs(J - Jfd) <= 1e-6 * scale)
    # X_g, Y_g are cyclic everywhere; psi only enters the ground-track rates
    assert np.all(J[:, 13:] == 0.0) and np.all(J[:13, 12] == 0.0)


@pytest.mark.parametrize("mu_c", [0.0, 0.1])
def test_stroke_rates_satisfy_the_series_balance(mu_c: float) -> None:
    # massless wheel (model_spec §3.5): F_s(s, sdot, F_h) = P at every state
    params = PARAMS.replace(mu_c=mu_c)
    model = GroundModel(params, thrust=TRIM.thrust)
    X = random_states(20, seed=9)
    out = model.outputs(X, steer_angle=0.2)
    for g, gear in (("n", "n"), ("ml", "m"), ("mr", "m")):
        gc = laws.gear_constants(params, gear)
        fx, fy = out[f"fx_{g}"], out[f"fy_{g}"]
        Fe = gc.k_z * gc.eps_z
        F_h = np.sqrt(fx * fx + fy * fy + Fe * Fe) - Fe
        Fs = laws.oleo_force(out[f"s_{g}"], out[f"sdot_{g}"], F_h, gc)
        np.testing.assert_allclose(Fs, out[f"P_{g}"], rtol=1e-11, atol=1e-7)
        np.testing.assert_array_equal(
            out[f"sdot_{g}"], model.rhs(X, steer_angle=0.2)[:, 9 + "n ml mr".split().index(g)]
        )


def test_outputs() -> None:
    X = random_states(7, seed=10)
    out = MODEL.outputs(X, steer_angle=0.1)
    np.testing.assert_allclose(out["V"], np.hypot(X[:, 0], X[:, 1]))
    np.testing.assert_allclose(out["beta"], np.arctan2(X[:, 1], X[:, 0]))
    np.testing.assert_allclose(out["turn_radius"], out["V"] / np.abs(out["yaw_rate"]))
    for g in ("n", "ml", "mr"):
        np.testing.assert_allclose(out[f"slip_{g}"], np.arctan2(out[f"vy_{g}"], out[f"vx_{g}"]))
    # the trim's outputs: straight, no slip, the trim loads
    o = MODEL.outputs(TRIM.x, steer_angle=0.0)
    assert float(o["turn_radius"]) == math.inf and float(o["slip_n"]) == 0.0
    np.testing.assert_allclose([o["P_n"], o["P_ml"], o["P_mr"]], TRIM.loads, rtol=1e-14)
    assert set(MODEL.outputs(TRIM.x, names=["V", "P_n"])) == {"V", "P_n"}
    with pytest.raises(ValueError, match="unknown output"):
        MODEL.outputs(TRIM.x, names=["nope"])


def test_nose_slip_follows_the_steering_angle() -> None:
    # straight (horizontal) motion at the trim, nose steered by theta_l: the wheel heading
    # projected on the ground, at pitch theta0, is atan(tan(theta_l)/cos(theta0)) off the track,
    # so the contact point slips at minus that angle
    o = MODEL.outputs(TRIM.x, steer_angle=0.3)
    want = -math.atan(math.tan(0.3) / math.cos(TRIM.theta0))
    assert float(o["slip_n"]) == pytest.approx(want, abs=1e-13)
    assert float(o["fy_n"]) > 0.0  # pushes the nose to the right: the aircraft turns right


def test_equilibrium_straight_and_turning() -> None:
    x0 = np.array(TRIM.x)
    x0[[0, 2, 9]] += (1.0, 0.01, 0.003)
    eq = MODEL.equilibrium(x0)
    assert eq.converged and eq.residual_norm <= 1e-10
    np.testing.assert_allclose(eq.x, TRIM.x, atol=1e-9)
    # L1 of spec §8 is stable at theta_l = 0
    assert eq.stable
    # a gentle right turn on the fast branch: yaw rate > 0, speed below V0
    turn = MODEL.equilibrium(TRIM.x, steer_angle=0.005)
    assert turn.converged
    o = MODEL.outputs(turn.x, steer_angle=0.005)
    assert float(o["yaw_rate"]) > 0 and float(o["V"]) < 77.0
    np.testing.assert_allclose(
        MODEL.rhs(turn.x, steer_angle=0.005, thrust=turn.thrust), 0.0, atol=1e-10
    )
    # the same equilibrium with the smoothing widths halved does not move (model_spec §3.12)
    half = GroundModel(
        PARAMS.replace(eps_v=0.025, eps_b=0.005, eps_s=5e-4, eps_z=5e-5), thrust=turn.thrust
    )
    t2 = half.equilibrium(turn.x, steer_angle=0.005, thrust=turn.thrust)
    assert t2.converged
    assert np.abs(t2.x - turn.x).max() <= 1e-7
    d = turn.to_dict()
    assert d["status"] == "converged" and len(d["eigenvalues"]) == 12


def test_equilibrium_failure_is_a_result() -> None:
    bad = np.array(TRIM.x)
    bad[8] = 5.0  # far above the runway: no contact, no equilibrium
    eq = MODEL.equilibrium(bad, max_iter=5)
    assert not eq.converged and eq.status == "failed" and eq.message


def test_vector_field_in_steering_angle() -> None:
    vf = MODEL.vector_field(free=("steer_angle",))
    assert vf.names == ("steer_angle",) and vf.p0.tolist() == [0.0]
    x = random_states(1, seed=11)[0]
    p = np.array([0.25])
    np.testing.assert_array_equal(vf.f(x, p), MODEL.rhs(x, steer_angle=0.25))
    np.testing.assert_array_equal(vf.jac(x, p), MODEL.jacobian(x, steer_angle=0.25))
    h = 1e-6
    fd = (vf.f(x, p + h) - vf.f(x, p - h)) / (2 * h)
    np.testing.assert_allclose(vf.dfdp(x, p)[:, 0], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    np.testing.assert_allclose(vf.f(TRIM.x, vf.p0), 0.0, atol=1e-10)


def test_vector_field_retrims_thrust_in_V0_and_mu() -> None:
    vf = MODEL.vector_field(free=("steer_angle", "V0", "mu"))
    assert vf.retrim
    for V0, mu in ((60.0, 0.02), (90.0, 0.05)):
        tr = GroundModel(PARAMS.replace(V0=V0, mu=mu)).trim_straight()
        p = np.array([0.0, V0, mu])
        # the re-trimmed straight run is an equilibrium of f at (0, V0, mu)
        np.testing.assert_allclose(vf.f(tr.x, p), 0.0, atol=1e-10)
    # smooth in V0 and mu to finite-difference precision; dfdp includes dF_t/dp of the trim
    x = random_states(1, seed=12)[0]
    p = np.array([0.1, 77.0, 0.02])
    D = vf.dfdp(x, p)
    for j, h in ((1, 1e-3), (2, 1e-5)):
        e = np.zeros(3)
        e[j] = h
        fd = (vf.f(x, p + e) - vf.f(x, p - e)) / (2 * h)
        np.testing.assert_allclose(D[:, j], fd, rtol=1e-6, atol=1e-7 * np.abs(fd).max())
    # u-dot carries the thrust change: dF_t/dV0 > 0
    assert D[0, 1] > 0


def test_vector_field_thrust_free_and_bad_names() -> None:
    vf = MODEL.vector_field(free=("steer_angle", "thrust"))
    assert not vf.retrim and vf.p0[1] == MODEL.thrust
    x = TRIM.x
    np.testing.assert_array_equal(vf.f(x, [0.1, 3000.0]), MODEL.rhs(x, 0.1, 3000.0))
    assert vf.dfdp(x, [0.1, 3000.0])[0, 1] == pytest.approx(1 / PARAMS.mass, rel=1e-12)
    with pytest.raises(ValueError, match="nonsense"):
        MODEL.vector_field(free=("nonsense",))
    with pytest.raises(ValueError, match="m_piston_n"):
        MODEL.vector_field(free=("m_piston_n",))


def test_simulate_delegates_and_the_trim_stays_put() -> None:
    # the straight-run trim is an equilibrium of the full system: a run from it does not move
    x0 = np.concatenate([TRIM.x, [0.0, 0.0, 0.0]])
    ts = MODEL.simulate(x0, 2.0, 0.0)
    assert ts.t[-1] == pytest.approx(2.0)
    assert np.abs(ts.channels["V"] - 77.0).max() <= 1e-7
    assert np.abs(ts.channels["P_n"] - TRIM.loads[0]).max() <= 1e-5 * TRIM.loads[0]
    # horizontal ground speed: (u, 0, u tan(theta0)) rotated by C_gb gives u / cos(theta0)
    np.testing.assert_allclose(ts.channels["X"][-1], 2.0 * 77.0 / math.cos(TRIM.theta0), rtol=1e-8)


def test_jacobian_with_strut_friction_against_central_differences() -> None:
    # mu_c > 0: the stroke rates come from a Newton solve; its complex-step derivative is the
    # implicit-function derivative. Declared bound: |sdot| >= 20 eps_s, off the steep tanh.
    model = GroundModel(PARAMS.replace(mu_c=0.1), thrust=TRIM.thrust)
    checked = 0
    for x in random_states(20, seed=21):
        out = model.outputs(x, [f"sdot_{g}" for g in ("n", "ml", "mr")], 0.2)
        if min(abs(float(v)) for v in out.values()) < 20 * PARAMS.eps_s:
            continue
        J = model.jacobian(x, 0.2)
        Jfd = central_jacobian(lambda z: model.rhs(z, 0.2), x)
        scale = np.abs(J).max(axis=1, keepdims=True)
        assert np.all(np.abs(J - Jfd) <= 1e-6 * scale)
        checked += 1
    assert checked >= 5


def test_equilibrium_retrims_when_V0_changes() -> None:
    # equilibrium(..., V0=45) solves at the thrust trimmed for 45 m/s: the 45 m/s trim
    tr45 = MODEL.trim_straight(45.0)
    guess = np.array(tr45.x)
    guess[[0, 9]] += (0.5, 0.002)
    eq = MODEL.equilibrium(guess, V0=45.0)
    assert eq.converged and eq.thrust == tr45.thrust
    np.testing.assert_allclose(eq.x, tr45.x, atol=1e-9)


def test_wheel_off_the_ground_extends_its_strut() -> None:
    # lift the aircraft 0.3 m: no tyre touches (P = 0) and each strut extends toward its stop
    # at the rate set by the air spring against the linear and orifice damping (no tyre term)
    x = np.array(TRIM.x)
    x[8] -= 0.3
    out = MODEL.outputs(x, steer_angle=0.0)
    for g, gear in (("n", "n"), ("ml", "m"), ("mr", "m")):
        gc = laws.gear_constants(PARAMS, gear)
        assert float(out[f"P_{g}"]) < 1e-12
        R0 = -laws.air_spring_force(float(out[f"s_{g}"]), gc)
        want = laws.stroke_rate_closed_form(R0, gc.c_lin, gc.c_o)
        assert float(out[f"sdot_{g}"]) == pytest.approx(want, rel=1e-9)
        assert want < 0.0
