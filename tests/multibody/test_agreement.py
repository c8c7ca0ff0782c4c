"""Steady turns of the multibody model against the reduced model's equilibria.

Each test point is run on the Exudyn model; its end state, mapped to the 12 reduced states, seeds
``GroundModel.equilibrium`` at the same steering angle (the reduced model's own trim thrust at
V0). The two formulations differ on purpose in the unsprung piston masses (``m_piston_n``,
``m_piston_m``; the reduced wheels are massless): a piston's weight and inertia load the tyre but
not the strut, so the strokes, the ride height and the roll stiffness differ slightly. The last
test shows that the differences shrink when those masses are made small.

Points (the frozen spec set, ``reduced_model.spec_parameters()``):

* ``slow``: V0 = 60 m/s, θ = 0.1 rad, released at 12 m/s: settles on the slow, small-radius branch.
  Released at 60 m/s the same step spins both models into a ground loop (no steady turn).
* ``fast``: V0 = 77 m/s, θ = 0.005 rad (below the first fold): stays on the fast branch.
* ``large``: V0 = 60 m/s, θ = 0.4 rad, released at 6.5 m/s: a tight slow circle (R ≈ 12 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("exudyn")

from multibody import reduced_state, simulate
from reduced_model import spec_parameters as pinned_parameters
from reduced_model.model import REDUCED_STATES, GroundModel
from reduced_model.timeseries import TestPoint, classify

POINTS = {
    "slow": TestPoint(60.0, 12.0, 0.1, 2.0, label="slow"),
    "fast": TestPoint(77.0, 75.8, 0.005, 2.0, label="fast"),
    "large": TestPoint(60.0, 6.5, 0.4, 2.0, label="large"),
}


def _compare(params, point: TestPoint):
    ts = simulate(params, point, 400.0)
    outcome = classify(ts)
    gm = GroundModel(params.replace(V0=point.V0))
    eq = gm.equilibrium(reduced_state(ts), steer_angle=point.steer_angle)
    out = gm.outputs(eq.x, steer_angle=point.steer_angle)
    return ts, outcome, eq, out


@pytest.fixture(scope="module")
def results():
    params = pinned_parameters()
    return {name: _compare(params, point) for name, point in POINTS.items()}


@pytest.mark.parametrize("name", list(POINTS))
def test_steady_turn_matches_reduced_equilibrium(results, name):
    ts, outcome, eq, out = results[name]
    assert ts.status.label == "completed", ts.message
    assert outcome.kind.value == "steady", outcome.message
    assert eq.converged and eq.stable
    V, r, beta = outcome.mean["V"], outcome.mean["r"], outcome.mean["beta"]
    assert V == pytest.approx(float(out["V"]), rel=2e-3)
    assert r == pytest.approx(float(eq.x[5]), rel=5e-3)
    assert abs(beta - float(out["beta"])) < math.radians(0.1)
    # and the turn is a turn of the intended kind
    assert r > 0
    if name == "fast":
        assert V > 70.0
    else:
        assert V < 15.0


def test_released_fast_the_step_ends_in_a_ground_loop():
    # The brief's V0 = 60 m/s, 0.1 rad step from the 60 m/s straight run: the inner main wheel
    # lifts within about a second (the reduced model does the same), so no steady turn exists
    # on that path; the run is a LIFTOFF failure with the data up to it.
    ts = simulate(pinned_parameters(), TestPoint(60.0, 60.0, 0.1, 2.0), 400.0)
    assert ts.status.label == "liftoff"
    assert ts.P_mr[-1] < 1.0 and ts.t[-1] < 5.0


def test_differences_come_from_the_piston_masses():
    # Ten times lighter pistons: the multibody turn moves toward the reduced equilibrium.
    base = pinned_parameters()
    light = base.replace(m_piston_n=0.1 * base.m_piston_n, m_piston_m=0.1 * base.m_piston_m)
    point = POINTS["slow"]
    errors = {}
    for key, p in (("base", base), ("light", light)):
        ts = simulate(p, point, 400.0)
        gm = GroundModel(base.replace(V0=point.V0))
        eq = gm.equilibrium(reduced_state(ts), steer_angle=point.steer_angle)
        out = gm.outputs(eq.x, steer_angle=point.steer_angle)
        errors[key] = (
            abs(ts.V[-2] / float(out["V"]) - 1.0),
            abs(ts.r[-2] / float(eq.x[5]) - 1.0),
            abs(ts.beta[-2] - float(out["beta"])),
        )
    for k in range(3):
        assert errors["light"][k] < 0.6 * errors["base"][k], errors


def test_transient_follows_the_reduced_model():
    # A gentle 0.02 rad step at 20 m/s, 60 s: the two models' time histories, not only their end
    # states, agree. Bounds are about twice the measured differences, which come from (i) the
    # step's discretisation (the implicit step responds h/2 late: r differs by ~0.0016 rad/s in
    # the first step at h = 0.04 s) and (ii) the piston masses (roll 2.5e-3 rad; 5.5e-4 rad with
    # ten times lighter pistons).
    from reduced_model.simulate import simulate_test_point

    p = pinned_parameters()
    tp = TestPoint(20.0, 20.0, 0.02, 2.0)
    red = simulate_test_point(p, tp, 60.0)
    mb = simulate(p, tp, 60.0, early_stop=False)
    assert red.status.label == "completed" and mb.status.label == "completed"
    t = mb.t[mb.t <= red.t[-1]]
    bounds = {"V": 1e-3, "r": 4e-3, "beta": 6e-4, "phi": 5e-3, "psi": 3e-3, "P_ml": 400.0,
              "P_mr": 400.0, "s_ml": 5e-3}  # fmt: skip
    for c, bound in bounds.items():
        diff = np.interp(t, red.t, red.channel(c)) - mb.channel(c)[: t.size]
        assert np.max(np.abs(diff)) < bound, (c, np.max(np.abs(diff)))


def test_reduced_state_maps_the_channels():
    ts = simulate(pinned_parameters(), TestPoint(30.0, 30.0, 0.0), 3.0, early_stop=False)
    x = reduced_state(ts, index=0)
    assert x.shape == (len(REDUCED_STATES),)
    assert x[REDUCED_STATES.index("u")] == pytest.approx(30.0, rel=1e-9)
    assert x[REDUCED_STATES.index("Z_g")] == pytest.approx(-1.73, abs=0.03)  # CG height ~1.7 m
    assert x[REDUCED_STATES.index("s_ml")] == pytest.approx(ts.s_ml[0])
