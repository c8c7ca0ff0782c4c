"""The dominant-mode check (validation.modes): the fitter against closed-form signals, the
generalised-α bias against the trapezoidal rule's closed form, the window rules, the Hopf
sign check's logic, and the kick experiment on the default set (passes; fails with the
multibody tyres broken on purpose)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from reduced_model import Pulse, default_parameters
from validation import modes as M


# ---------------------------------------------------------------------------------------------
# The fit against closed-form signals
# ---------------------------------------------------------------------------------------------
def test_fit_response_recovers_a_noisy_damped_pair_and_a_real_mode() -> None:
    """Three channels sharing e^{σt}(a cos ωt + b sin ωt) and e^{st}, with 1e-4 (of the peak)
    Gaussian noise: σ, ω and s within 1e-3 relative (measured ~1e-5 to 2e-4)."""
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 30.0, 0.04)
    sig, om, s = -0.3, 1.7, -0.02
    chans = {}
    for k, (a, b, c) in enumerate(((1.0, 0.3, 0.5), (-0.4, 0.8, 0.1), (0.2, -0.5, -0.7))):
        y = np.exp(sig * t) * (a * np.cos(om * t) + b * np.sin(om * t)) + c * np.exp(s * t)
        chans[f"y{k}"] = y + 1e-4 * np.max(np.abs(y)) * rng.standard_normal(t.size)
    fit = M.fit_response("synthetic", t, chans, 1.0, 29.0, order=3)
    assert fit.ok, fit.message
    pair = fit.eigenvalues[np.argmin(np.abs(fit.eigenvalues - complex(sig, om)))]
    real = fit.eigenvalues[np.argmin(np.abs(fit.eigenvalues - s))]
    assert abs(pair.real - sig) <= 1e-3 * abs(sig)
    assert abs(pair.imag - om) <= 1e-3 * om
    assert abs(real - s) <= 1e-3 * abs(s)
    assert fit.residual < 1e-3


def test_fit_response_too_short_window() -> None:
    t = np.arange(0.0, 1.0, 0.1)
    fit = M.fit_response("x", t, {"y": np.exp(-t)}, 0.0, 0.5, order=2)
    assert not fit.ok and "too few samples" in fit.message


# ---------------------------------------------------------------------------------------------
# The integrator's own damping
# ---------------------------------------------------------------------------------------------
def test_generalized_alpha_bias_closed_forms() -> None:
    """rho_inf = 1 is the trapezoidal (average-acceleration) rule: an undamped mode keeps
    |z| = 1 and its frequency becomes (2/h) atan(ωh/2). With rho_inf = 0.8 the bias is second
    order in h (halving h divides it by ~4) and below 0.2 % at the multibody step."""
    h, om = 0.04, 2.2
    z = M.generalized_alpha_eigenvalue(complex(0.0, om), h, 1.0)
    assert abs(z.real) < 1e-12
    assert z.imag == pytest.approx(2.0 / h * math.atan(om * h / 2.0), rel=1e-12)
    lam = complex(-0.69, 2.19)
    e1 = abs(M.generalized_alpha_eigenvalue(lam, h, 0.8) - lam)
    e2 = abs(M.generalized_alpha_eigenvalue(lam, h / 2, 0.8) - lam)
    assert 3.5 < e1 / e2 < 4.5
    assert e1 < 2e-3 * abs(lam)
    real = M.generalized_alpha_eigenvalue(complex(-0.01, 0.0), h, 0.8)
    assert real.real == pytest.approx(-0.01, rel=1e-5)


# ---------------------------------------------------------------------------------------------
# Window rules
# ---------------------------------------------------------------------------------------------
def test_mode_targets_windows_and_orders() -> None:
    ev = np.array([-0.01, -0.6 + 2j, -0.6 - 2j, -0.7 + 5j, -0.7 - 5j, -1.6 + 8j, -1.6 - 8j])
    dom, lat = M.mode_targets(ev, t_from=2.0)
    assert dom.name == "dominant_mode" and dom.eigenvalue == -0.01 and dom.order == 1
    assert dom.t0 == pytest.approx(2.0 + M.WINDOW_DECAY / (0.6 - 0.01))
    assert dom.t1 == pytest.approx(dom.t0 + min(M.MAX_WINDOW, M.WINDOW_TAUS / 0.01))
    # the pair at |λ| = 2.1 (< LATERAL_MODE_LIMIT) with every mode decaying within 1.5x of it
    assert lat.name == "lateral_mode" and lat.eigenvalue == complex(-0.6, 2.0)
    assert lat.order == 5
    assert lat.t0 == pytest.approx(2.0 + M.WINDOW_DECAY_LATERAL / (1.6 - 0.6))
    assert lat.dt_max == pytest.approx(0.3 / abs(complex(-0.7, 5.0)))
    # a growing pair is fitted over one e-folding
    (grow,) = M.mode_targets(np.array([0.02 + 0.7j, 0.02 - 0.7j, -0.5 + 7j, -0.5 - 7j]), 2.0)
    assert grow.order == 2 and grow.t1 - grow.t0 == pytest.approx(1.0 / 0.02)


# ---------------------------------------------------------------------------------------------
# The Hopf sign check's logic on synthetic responses
# ---------------------------------------------------------------------------------------------
def _synthetic_experiment(theta: float, sigma: float, fitted: dict[str, float]) -> M.ModeExperiment:
    """An experiment whose responses are e^{σ_src t} cos(0.7 t) (three channels)."""
    ev = np.array([complex(sigma, 0.7), complex(sigma, -0.7), -0.5 + 7j, -0.5 - 7j])
    turn = M.ModeTurn("L", theta, np.zeros(12), ev, 6.0, "hopf", "HB1")
    pulse = Pulse(1.0, 1.0, yaw_moment=1.0)
    t = np.arange(pulse.t_end, 200.0, 0.04)
    resp = {}
    for src, s in fitted.items():
        y = np.exp(s * (t - t[0])) * np.cos(0.7 * t)
        resp[src] = {"t": t, "V": y, "r": 0.5 * y, "beta": -0.2 * y}
    return M.ModeExperiment(turn, pulse, resp, dict.fromkeys(fitted, "ok"), {})


def test_hopf_sign_check_brackets_the_hopf_angle() -> None:
    study = SimpleNamespace(special_points=[SimpleNamespace(kind="HB", label="HB1", theta=0.5)])
    # unstable below, stable above theta_HB = 0.5; linear in theta with its zero at 0.5
    exps = [
        _synthetic_experiment(0.49, 0.02, {"reduced": 0.02, "multibody": 0.021}),
        _synthetic_experiment(0.51, -0.02, {"reduced": -0.02, "multibody": -0.019}),
    ]
    (c,) = M.hopf_sign_check(study, exps)
    assert c.name == "hopf_sign(HB1)" and c.passed, c.note
    assert c.reduced == pytest.approx(0.5, abs=1e-5)
    zero = 0.49 + 0.021 * 0.02 / (0.021 + 0.019)  # the line through the multibody rates
    assert c.multibody == pytest.approx(zero, abs=1e-5)
    assert c.tolerance == pytest.approx(0.02)
    # a multibody witness whose rate does not change sign fails the check
    exps[1] = _synthetic_experiment(0.51, -0.02, {"reduced": -0.02, "multibody": 0.01})
    (c,) = M.hopf_sign_check(study, exps)
    assert not c.passed and math.isnan(c.multibody)


# ---------------------------------------------------------------------------------------------
# The experiment on the default set
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def default_study():
    from validation.study import steering_study

    return steering_study(default_parameters(), 77.0, cycles=False)


@pytest.fixture(scope="module")
def turns(default_study):
    return M.choose_mode_turns(default_study)


def test_choose_mode_turns_cover_segments_and_hopf(default_study, turns) -> None:
    from validation.harness import _regions

    steady = {r.label for r in _regions(default_study) if r.kind == "steady"}
    checked = {t.segment for t in turns if t.role == "check"}
    assert checked == steady and len(checked) >= 3
    for t in turns:
        if t.role == "check":
            assert np.max(t.eigenvalues.real) < 0.0  # stable turns
    for hb in [sp for sp in default_study.special_points if sp.kind == "HB"]:
        side = [t for t in turns if t.hopf == hb.label]
        assert len(side) == 2
        assert side[0].theta < hb.theta < side[1].theta
        rates = [np.max(t.eigenvalues.real) for t in side]
        assert rates[0] * rates[1] < 0.0


def _check_turn(turns, segment: str) -> M.ModeTurn:
    return next(t for t in turns if t.role == "check" and t.segment == segment)


def test_kick_check_passes_and_fails_with_broken_tyres(default_study, turns) -> None:
    """On the fast branch (L1) and the slow steady branch (L4): the fitted dominant mode of
    both models is within 5 % of the Jacobian's; the reduced model's own fit, an independent
    check of the fitter on a system whose eigenvalues are known, within 0.5 %. With the
    multibody model's lateral tyre curves halved the check fails (on L1 the multibody mode is
    then ~20 % off)."""
    sel = [_check_turn(turns, "L1"), _check_turn(turns, "L4")]
    checks, exps = M.run_mode_checks(default_study, turns=sel)
    assert [e.status for e in exps] == [{"reduced": "ok", "multibody": "ok"}] * 2
    assert len(checks) == 2
    for c in checks:
        assert c.name.startswith("dominant_mode(") and c.passed, (c.name, c.note)
        assert c.scaled_error_reduced < 0.1
    broken, _ = M.run_mode_checks(default_study, turns=sel[:1], break_tyres=0.5)
    assert len(broken) == 1 and not broken[0].passed
    assert broken[0].scaled_error_reduced < 0.1  # the reduced witness is untouched


@pytest.mark.slow
def test_all_mode_turns_and_the_hopf_bracket(default_study) -> None:
    """Every turn of :func:`choose_mode_turns` (both sides of HB1 included; ~1 min)."""
    checks, exps = M.run_mode_checks(default_study)
    assert all(s == "ok" for e in exps for s in e.status.values()), [e.status for e in exps]
    dom = [c for c in checks if c.name.startswith("dominant_mode")]
    assert len(dom) >= 3 and all(c.passed for c in dom), [(c.name, c.multibody) for c in dom]
    hs = [c for c in checks if c.name.startswith("hopf_sign")]
    assert hs and all(c.passed for c in hs), [c.note for c in hs]


def test_mode_check_scaled_error_is_the_max_of_relative_sigma_and_omega() -> None:
    """Synthetic responses e^{σt} cos(ωt): scaled error = max(|Δσ|/|σ|, |Δω|/|ω|) / 0.05."""
    ev = np.array([complex(-0.2, 0.7), complex(-0.2, -0.7), -0.9 + 7j, -0.9 - 7j])
    turn = M.ModeTurn("L", 0.3, np.zeros(12), ev, 6.0, "check")
    pulse = Pulse(1.0, 1.0, yaw_moment=1.0)
    t = np.arange(pulse.t_end, 60.0, 0.04)

    def resp(sig: float, om: float) -> dict[str, np.ndarray]:
        y = np.exp(sig * (t - t[0])) * np.cos(om * t)
        return {"t": t, "V": y, "r": 0.5 * y, "beta": -0.2 * y}

    solver = {"step": 0.04, "spectral_radius": 0.8}
    for (sig, om), expected in (((-0.2 * 1.06, 0.7), 1.2), ((-0.2, 0.7 * 1.03), 0.6)):
        exp = M.ModeExperiment(
            turn, pulse, {"reduced": resp(-0.2, 0.7), "multibody": resp(sig, om)},
            {"reduced": "ok", "multibody": "ok"}, {}, solver,
        )  # fmt: skip
        (c,) = M.mode_checks([exp])
        assert c.name == "dominant_mode(L, theta=0.3)"
        assert c.scaled_error_reduced < 1e-8
        assert c.scaled_error_multibody == pytest.approx(expected, rel=1e-6)
        assert c.passed == (expected <= 1.0)
        assert "generalised-alpha (h = 0.04 s" in c.note
