"""Frame mapping, mass split and tyre-contact kinematics of the multibody model.

The contact test builds a one-body Exudyn system in a known pose and checks that the connector
arguments Exudyn hands to a user function, run through ``multibody._contact``, give the vertical
axle deflection and the horizontal slip velocities computed directly from the pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

exu = pytest.importorskip("exudyn")

from multibody import _contact  # noqa: E402
from multibody._frames import (  # noqa: E402
    euler_from_exudyn,
    flip,
    reduced_rotation,
    rotation_to_exudyn,
    steer_to_exudyn,
)
from multibody._mass import GEARS, split_mass  # noqa: E402
from reduced_model import default_parameters  # noqa: E402


def _rng() -> np.random.Generator:
    return np.random.default_rng(20261215)


def test_frame_mapping_round_trip_of_euler_angles() -> None:
    rng = _rng()
    for _ in range(50):
        phi, theta = rng.uniform(-0.5, 0.5, 2)
        psi = rng.uniform(-3.1, 3.1)
        A = rotation_to_exudyn(reduced_rotation(phi, theta, psi))
        assert np.allclose(A @ A.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(A) == pytest.approx(1.0, abs=1e-14)
        got = euler_from_exudyn(A)
        assert np.allclose(got, (phi, theta, psi), atol=1e-12)


def test_frame_mapping_physical_meaning() -> None:
    # Nose up by 0.1 rad in the reduced frame: the Exudyn body x axis points up (+z_exu).
    A = rotation_to_exudyn(reduced_rotation(0.0, 0.1, 0.0))
    assert A[2, 0] == pytest.approx(math.sin(0.1))
    # Heading 0.2 rad to the right: the Exudyn body x axis points to -y_exu (right).
    A = rotation_to_exudyn(reduced_rotation(0.0, 0.0, 0.2))
    assert A[1, 0] == pytest.approx(-math.sin(0.2))
    # Right wing down (phi > 0): the Exudyn body y axis (left) points up.
    A = rotation_to_exudyn(reduced_rotation(0.1, 0.0, 0.0))
    assert A[2, 1] == pytest.approx(math.sin(0.1))
    # Vectors: y and z flip, x stays; steering about the strut axis flips sign.
    assert np.array_equal(flip([1.0, 2.0, 3.0]), [1.0, -2.0, -3.0])
    assert steer_to_exudyn(0.3) == -0.3


def test_mass_split_reassembles_the_aircraft() -> None:
    p = default_parameters()
    ms = split_mass(p)
    total = ms.fuselage_mass + sum(ms.piston_mass.values())
    assert total == pytest.approx(p.mass, rel=1e-14)
    moment = ms.fuselage_mass * ms.fuselage_cg + sum(ms.piston_mass[g] * ms.axle[g] for g in GEARS)
    assert np.allclose(moment, 0.0, atol=1e-10)

    def about_cg(m: float, r: np.ndarray, inertia: np.ndarray) -> np.ndarray:
        return inertia + m * (float(r @ r) * np.eye(3) - np.outer(r, r))

    inertia = about_cg(ms.fuselage_mass, ms.fuselage_cg, ms.fuselage_inertia)
    for g in GEARS:
        inertia = inertia + about_cg(ms.piston_mass[g], ms.axle[g], ms.piston_inertia[g])
    assert np.allclose(inertia, np.diag([p.Ix, p.Iy, p.Iz]), rtol=0, atol=1e-8 * p.Iz)
    assert np.all(np.linalg.eigvalsh(ms.fuselage_inertia) > 0)
    # Mains sit left (+y Exudyn) and right; the nose on the centre line ahead of the CG.
    assert ms.axle["ml"][1] > 0 > ms.axle["mr"][1]
    assert ms.axle["n"][0] == p.a_n and ms.axle["n"][2] == -p.z_n0


def test_mass_split_rejects_heavy_pistons() -> None:
    p = default_parameters().replace(m_piston_m=1500.0, m_piston_n=500.0, Ix=1.0e3)
    with pytest.raises(ValueError, match="positive definite"):
        split_mass(p)


def _connector_arguments(
    A: np.ndarray, position: np.ndarray, velocity: np.ndarray, omega: np.ndarray
) -> tuple[list[float], ...]:
    """Arguments Exudyn passes to a body-to-ground rigid-body connector user function."""
    from exudyn.itemInterface import (
        MarkerBodyRigid,
        ObjectConnectorRigidBodySpringDamper,
        ObjectGround,
    )
    from exudyn.rigidBodyUtilities import RigidBodyInertia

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
    seen: list[tuple[list[float], ...]] = []

    def uf(mbs, t, i, disp, rot, vel, angvel, *rest):
        seen.append((list(disp), list(rot), list(vel), list(angvel)))
        return [0.0] * 6

    zero = [[0.0] * 6 for _ in range(6)]
    conn = mbs.AddObject(
        ObjectConnectorRigidBodySpringDamper(
            markerNumbers=[m0, m1], stiffness=zero, damping=zero,
            useIntrinsicFormulation=False, springForceTorqueUserFunction=uf,
        )
    )  # fmt: skip
    mbs.Assemble()
    mbs.GetObjectOutput(conn, exu.OutputVariableType.ForceLocal)
    assert seen, "the user function was not called"
    return seen[-1]


def test_contact_kinematics_against_direct_geometry() -> None:
    rng = _rng()
    R = 0.3
    for _ in range(6):
        phi, theta = rng.uniform(-0.15, 0.15, 2)
        psi = rng.uniform(-3.0, 3.0)
        steer = rng.uniform(-1.2, 1.2)
        # piston frame = fuselage attitude, then steered about its own z axis (Exudyn frame)
        c, s = math.cos(steer), math.sin(steer)
        A = rotation_to_exudyn(reduced_rotation(phi, theta, psi)) @ np.array(
            [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
        )
        p_c = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-0.05, 0.05)])
        v_c = rng.uniform(-20, 20, 3)
        omega = rng.uniform(-1, 1, 3)
        args = _connector_arguments(A, p_c, v_c, omega)
        got = _contact.contact(math, *args, R)
        # the same wheel, unsteered piston, steering applied inside the contact frame
        A0 = rotation_to_exudyn(reduced_rotation(phi, theta, psi))
        args0 = _connector_arguments(A0, p_c, v_c, omega)
        steered = _contact.contact(math, *args0, R, math.cos(steer), math.sin(steer))
        for name in ("delta", "delta_rate", "v_long", "v_lat"):
            assert getattr(steered, name) == pytest.approx(getattr(got, name), abs=1e-10)
        assert np.allclose(A0 @ np.array(steered.e_long), A @ np.array(got.e_long), atol=1e-12)
        # direct: axle R above the contact marker along the body z axis
        e3 = A[:, 2]
        axle = p_c + R * e3
        assert got.delta == pytest.approx(R - axle[2], abs=1e-12)
        v_axle = v_c + np.cross(omega, R * e3)
        assert got.delta_rate == pytest.approx(-v_axle[2], abs=1e-10)
        # slip velocity at the point delta above the marker, in horizontal wheel axes
        point_v = v_c + np.cross(omega, got.delta * e3)
        heading = A[:, 0].copy()
        heading[2] = 0.0
        heading /= np.linalg.norm(heading)
        right = np.array([heading[1], -heading[0], 0.0])  # 90° right of the heading, z up
        assert got.v_long == pytest.approx(point_v @ heading, abs=1e-10)
        assert got.v_lat == pytest.approx(point_v @ right, abs=1e-10)
        assert np.allclose(A @ np.array(got.n), [0.0, 0.0, 1.0], atol=1e-12)
