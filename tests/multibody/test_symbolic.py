"""The optional symbolic (C++) user functions give the same forces and trajectories as Python.

Three layers: the formulas of ``multibody._symbolic`` (evaluated on floats) equal the compiled
laws of ``reduced_model.laws``; the recorded Exudyn functions (``Evaluate``) equal the Python user
functions at random connector arguments; a short run gives the same trajectory either way.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

exu = pytest.importorskip("exudyn")

from multibody import _symbolic as S  # noqa: E402
from multibody import simulate  # noqa: E402
from multibody._laws import Laws  # noqa: E402
from multibody._model import _aero_function, _oleo_function, _Steering, _tyre_function  # noqa: E402
from reduced_model import default_parameters  # noqa: E402
from reduced_model import laws as L  # noqa: E402
from reduced_model.timeseries import TestPoint  # noqa: E402

M = S.MathNamespace()


def _rel(a: float, b: float) -> float:
    return abs(a - b) / (1.0 + abs(b))


@pytest.fixture(scope="module")
def shaped():
    # non-default shape knobs so that the past-the-peak branches are exercised
    return default_parameters().replace(tyre_n_floor=0.4, tyre_n_nd=1.3, C_m0=0.05, S_t=2.0)


def test_formulas_equal_the_compiled_laws(shaped):
    rng = np.random.default_rng(7)
    for g in ("n", "m"):
        gc = L.gear_constants(shaped, g)
        for _ in range(500):
            d, dd = rng.uniform(-2e-3, 0.05), rng.uniform(-1.0, 1.0)
            assert _rel(S.tyre_vertical(M, d, dd, gc), L.tyre_vertical_force(d, dd, gc)) < 1e-12
            vx, vy, P = rng.uniform(-80, 80), rng.uniform(-30, 30), rng.uniform(0.0, 8e4)
            assert _rel(S.tyre_side(M, vx, vy, P, gc), L.tyre_side_force(vx, vy, P, gc)) < 1e-12
            vx = rng.uniform(-0.2, 0.2)
            assert _rel(S.rolling(M, vx, P, gc), L.rolling_friction_force(vx, P, gc)) < 1e-12
            s, sd = rng.uniform(-0.01, gc.s_max + 0.01), rng.uniform(-1.0, 1.0)
            assert _rel(S.oleo(M, s, sd, gc), L.oleo_force(s, sd, 0.0, gc)) < 1e-12
    ac = L.airframe_constants(shaped, 1500.0)
    for _ in range(500):
        x = rng.uniform(-1.0, 1.0, 6) * [80.0, 10.0, 3.0, 0.5, 0.5, 0.8]
        x[0] = abs(x[0])
        want = L.airframe_loads(*x, ac)
        got = S.airframe(M, *x, shaped, 1500.0)
        assert all(_rel(a, b) < 1e-12 for a, b in zip(got, want, strict=True))


def _connector_outputs(pose, py_function, sym_function) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque of two identical body-to-ground connectors, Python and recorded UF.

    ``Evaluate`` does not accept the 6x6 matrix arguments of this connector type, so both user
    functions are evaluated by Exudyn itself on a body in a random pose (at t = 0).
    """
    from exudyn.itemInterface import (
        MarkerBodyRigid,
        ObjectConnectorRigidBodySpringDamper,
        ObjectGround,
    )
    from exudyn.rigidBodyUtilities import RigidBodyInertia

    A, position, velocity, omega = pose
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    body = mbs.CreateRigidBody(
        referencePosition=list(position),
        referenceRotationMatrix=A.tolist(),
        initialVelocity=list(velocity),
        initialAngularVelocity=list(omega),
        inertia=RigidBodyInertia(1.0, np.eye(3)),
        show=False,
    )
    ground = mbs.AddObject(ObjectGround())
    m0 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
    m1 = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0, 0.0, 0.0]))
    zero = [[0.0] * 6 for _ in range(6)]
    items = []
    for uf in (py_function, sym_function(mbs)):
        items.append(
            mbs.AddObject(
                ObjectConnectorRigidBodySpringDamper(
                    markerNumbers=[m0, m1], stiffness=zero, damping=zero,
                    useIntrinsicFormulation=False, springForceTorqueUserFunction=uf,
                )
            )
        )  # fmt: skip
        items.append(uf)  # keep the recorded function alive
    mbs.Assemble()
    OV = exu.OutputVariableType
    out = []
    for item in items[::2]:
        f = mbs.GetObjectOutput(item, OV.ForceLocal)
        m = mbs.GetObjectOutput(item, OV.TorqueLocal)
        out.append(np.concatenate([f, m]))
    return out[0], out[1]


def _random_pose(rng: np.random.Generator):
    from multibody._frames import reduced_rotation, rotation_to_exudyn

    phi, theta = rng.uniform(-0.1, 0.1, 2)
    A = rotation_to_exudyn(reduced_rotation(phi, theta, rng.uniform(-3.0, 3.0)))
    position = np.array([rng.uniform(-9, 9), rng.uniform(-9, 9), rng.uniform(-0.04, 0.01)])
    velocity = A @ np.array([rng.uniform(1.0, 70.0), rng.uniform(-8, 8), rng.uniform(-0.3, 0.3)])
    return A, position, velocity, rng.uniform(-0.8, 0.8, 3)


def test_recorded_functions_equal_python(shaped):
    rng = np.random.default_rng(11)
    laws = Laws(shaped)
    for g, R in (("n", shaped.R_n), ("ml", shaped.R_m)):
        law = laws.gear(g)
        loaded = 0
        for k in range(12):
            after = k % 2 == 1  # the output is taken at t = 0: put the step before or after it
            steering = _Steering()
            if g == "n":
                steering.symbolic = S.SteeringVariables(f"test{k}")
            steering.set(0.3, -1.0 if after else 1.0)
            py = _tyre_function(law, R, steering if g == "n" else None)

            def sym(mbs, law=law, R=R, steering=steering, g=g):
                var = steering.symbolic if g == "n" else None
                return S.tyre_function(mbs, law.constants, R, var)

            want, got = _connector_outputs(_random_pose(rng), py, sym)
            assert np.allclose(got, want, rtol=1e-10, atol=1e-6), (g, k)
            loaded += bool(np.linalg.norm(want[:3]) > 1e3)
        assert loaded >= 6  # most random poses press the tyre into the runway
    py = _aero_function(laws)
    for _ in range(12):
        want, got = _connector_outputs(_random_pose(rng), py, lambda m: S.aero_function(m, shaped))
        assert np.allclose(got, want, rtol=1e-10, atol=1e-8)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    gc = laws.gear("mr").constants
    guard = gc.s_max + 0.5 * (gc.V_gas / gc.A_a - gc.s_max)
    py = _oleo_function(laws.gear("mr"), guard, gc.K_st, None)
    sym = S.oleo_function(mbs, gc, guard)
    for _ in range(100):
        dl, dlt = -rng.uniform(-0.01, guard + 0.02), rng.uniform(-1.0, 1.0)
        want = py(mbs, 0.0, 0, dl, dlt, 0.0, 0.0, 0.0)
        got = sym.Evaluate(mbs, 0.0, 0, dl, dlt, 0.0, 0.0, 0.0)
        assert got == pytest.approx(want, rel=1e-10, abs=1e-6)


def test_symbolic_run_equals_python_run():
    p = default_parameters()
    tp = TestPoint(60.0, 12.0, 0.1, 2.0)
    runs = {k: simulate(p, tp, 12.0, early_stop=False, symbolic=k) for k in (False, True, "auto")}
    base = runs[False]
    assert base.metadata["symbolic"] == [] and runs["auto"].metadata["symbolic"] == ["oleo"]
    for key in (True, "auto"):
        ts = runs[key]
        assert ts.status is base.status and len(ts) == len(base)
        for c, scale in (("V", 10.0), ("r", 0.3), ("beta", 0.1), ("P_mr", 1e4), ("s_ml", 0.1)):
            assert np.max(np.abs(ts.channel(c) - base.channel(c))) < 1e-8 * scale, (key, c)
        assert ts.metadata["thrust"] == pytest.approx(base.metadata["thrust"], rel=1e-9)


def test_symbolic_oleo_refuses_bearing_friction():
    p = default_parameters().replace(mu_c=0.1)
    with pytest.raises(ValueError, match="mu_c"):
        simulate(p, TestPoint(20.0, 20.0, 0.0), 1.0, symbolic=True)
    assert math.isfinite(p.mu_c)
