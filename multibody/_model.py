"""Build the Exudyn multibody model of the UAV: bodies, joints and force elements.

Structure (exudyn_notes §1; frames in ``_frames``):

* **Bodies** (Euler-parameter nodes): the fuselage and three pistons (piston + wheel, CG at the
  axle). Masses and inertias from :func:`._mass.split_mass`, so that the five bodies carry exactly
  the parameter set's mass, CG and inertia in the fully extended reference pose.
* **Struts**: an ``ObjectJointGeneric`` per gear that leaves only the translation along the strut
  axis (fuselage body z) free.
* **Steering**: the nose tyre's wheel frame is turned about the strut axis by the scheduled
  angle inside its user function (exudyn_notes §1.7, option A; see ``_tyre_function``).
* **Oleo**: an ``ObjectConnectorSpringDamper`` from the strut top (fuselage) to the axle
  (piston) whose ``springForceUserFunction`` evaluates the reduced model's oleo law at the
  stroke s = -ΔL and stroke rate -ΔL̇.
* **Tyres**: an ``ObjectConnectorRigidBodySpringDamper`` from a contact marker on each piston (R
  below the axle) to the ground origin, whose user function computes the deflection and slip of
  that point from the connector's own kinematics (``_contact``) and the reduced model's tyre laws.
  The force is shifted (by a moment) to the reduced model's contact point, R - δ below the axle.
* **Aerodynamics, fin and tail**: one more rigid-body connector from the fuselage CG to ground,
  returning body-axis force and moment from the reduced model's aerodynamic law.
* **Thrust**: a body-fixed ``LoadForceVector`` on the thrust line; its magnitude is set by
  :meth:`MultibodyModel.set_thrust` (the trim lives in ``_simulate``).
* Gravity on every body.
* **User functions** call :mod:`reduced_model.laws` from Python, or, per kind (oleo, airframe,
  tyre), are recorded as Exudyn symbolic C++ expressions of the same laws (``_symbolic``).

Nothing in here holds a parameter value: all numbers come from :class:`AircraftParameters`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np
from exudyn.itemInterface import (
    LoadForceVector,
    LoadTorqueVector,
    MarkerBodyPosition,
    MarkerBodyRigid,
    ObjectConnectorRigidBodySpringDamper,
    ObjectConnectorSpringDamper,
    ObjectGround,
    ObjectJointGeneric,
    SensorBody,
    SensorObject,
)
from exudyn.rigidBodyUtilities import RigidBodyInertia

from reduced_model import AircraftParameters, Pulse

from . import _contact
from ._frames import FLIP, reduced_rotation, rotation_to_exudyn, steer_to_exudyn
from ._laws import GearLaws, Laws
from ._mass import GEARS, MassSplit, split_mass, tyre_radius

_ZERO6 = [[0.0] * 6 for _ in range(6)]

SYMBOLIC_KINDS: tuple[str, ...] = ("oleo", "aero", "tyre")
"""User-function groups that can be recorded as symbolic (C++) expressions."""


def symbolic_kinds(symbolic: bool | str | Iterable[str], params: Any = None) -> frozenset[str]:
    """Normalise the ``symbolic`` switch: False (none), True (all), a subset of the kinds, or
    ``"auto"``: the kinds whose recorded form was measured faster than Python, i.e. only the
    oleo (when ``mu_c = 0``). Measured CPU time of a 230-s run at h = 0.04 s: Python 1.35 s,
    recorded oleo 1.16 s, recorded airframe 1.51 s (its 13 k-character tree is slower than the
    compiled law), recorded tyres about 5× slower (160 k characters: Exudyn's expression trees
    have no common-subexpression elimination)."""
    if isinstance(symbolic, str):
        if symbolic != "auto":
            raise ValueError(f"symbolic = {symbolic!r}: allowed True, False, 'auto' or kinds")
        friction = params is not None and params.mu_c != 0.0
        return frozenset() if friction else frozenset({"oleo"})
    if symbolic is True:
        return frozenset(SYMBOLIC_KINDS)
    if symbolic is False or symbolic is None:
        return frozenset()
    kinds = frozenset(symbolic)
    unknown = kinds - set(SYMBOLIC_KINDS)
    if unknown:
        raise ValueError(f"symbolic = {symbolic!r}: unknown kinds {sorted(unknown)}; "
                         f"allowed True, False or a subset of {SYMBOLIC_KINDS}")  # fmt: skip
    return kinds


@dataclass(frozen=True)
class Pose:
    """An initial pose in the reduced model's variables (SI units, rad; body axes x forward,
    y right, z down).

    ``height`` is the CG height above the runway (= -Z_g), ``strokes`` the strut strokes
    (positive in compression), ``u, v, w`` the CG velocity and ``p, q, r`` the rates in body
    axes, ``phi, theta, psi`` the 3-2-1 angles, ``X, Y`` the ground position of the CG. The
    defaults (zero) make a straight-run pose; the stroke rates are zero (the pistons move with
    the fuselage).
    """

    height: float
    theta: float
    strokes: tuple[float, float, float]
    u: float
    v: float = 0.0
    w: float = 0.0
    p: float = 0.0
    q: float = 0.0
    r: float = 0.0
    phi: float = 0.0
    psi: float = 0.0
    X: float = 0.0
    Y: float = 0.0


class _Steering:
    """Steering schedule read by the nose tyre: 0 up to ``t_step``, then ``angle`` (reduced
    sign). For recorded (symbolic) functions it also feeds Exudyn's symbolic variables.

    The implicit integrator evaluates forces at the end of each step, so the force acting over
    a step [t_k, t_k + h] is the one at t_k + h: the switch is ``t > t_step`` (plus a round-off
    margin on the accumulated time), which makes the first steered step the one starting at
    t_step, as for the reduced model's step. With ``>=`` it came one step early.
    """

    __slots__ = ("angle", "symbolic", "t_on", "t_step")

    def __init__(self) -> None:
        self.angle = 0.0
        self.t_step = 0.0
        self.t_on = 0.0
        self.symbolic: Any = None

    def set(self, angle: float, t_step: float) -> None:
        self.angle, self.t_step = float(angle), float(t_step)
        self.t_on = self.t_step + 1e-9 * (1.0 + abs(self.t_step))
        if self.symbolic is not None:
            a = steer_to_exudyn(self.angle)
            self.symbolic.set(math.cos(a), math.sin(a), self.t_on)

    def on(self, t: Any) -> Any:
        """True (elementwise for arrays) where the steering is applied."""
        return t > self.t_on

    def exudyn_angle(self, t: float) -> float:
        return steer_to_exudyn(self.angle) if t > self.t_on else 0.0


class _Disturbance:
    """The load pulse read by the disturbance loads' user functions (reduced-model frame).

    ``armed`` is False while :mod:`._simulate` settles the trim (its passes restart the clock
    at 0); the run phase arms it, and the pulse then acts on the run's time axis. Like the
    steering, the loads are evaluated at the implicit step's end time.
    """

    __slots__ = ("armed", "pulse")

    def __init__(self, pulse: Pulse) -> None:
        self.pulse = pulse
        self.armed = False

    def loads(self, t: float) -> tuple[float, float]:
        """(side force [N], yaw moment [N·m]) at run time t, zero unless armed."""
        return self.pulse.loads(t) if self.armed else (0.0, 0.0)


class MultibodyModel:
    """The assembled Exudyn system of one aircraft. Create with :func:`build_model`.

    Exudyn objects are private; the public methods read and write the model in the reduced
    model's conventions.
    """

    def __init__(
        self,
        params: AircraftParameters,
        pose: Pose,
        symbolic: bool | str | Iterable[str] = False,
        disturbance: Pulse | None = None,
    ) -> None:
        self.params = params
        self.mass: MassSplit = split_mass(params)
        self.laws = Laws(params)
        self.steering = _Steering()
        self.symbolic = symbolic_kinds(symbolic, params)
        if disturbance is not None and not isinstance(disturbance, Pulse):
            raise TypeError(f"disturbance must be a Pulse, got {type(disturbance).__name__}")
        self.disturbance = None if disturbance is None else _Disturbance(disturbance)
        self._recorded: list[Any] = []  # recorded functions must outlive the system
        self._build(pose)

    # ------------------------------------------------------------------------------------------
    def _build(self, pose: Pose) -> None:
        p = self.params
        ms = self.mass
        self._SC = exu.SystemContainer()
        mbs = self._SC.AddSystem()
        self._mbs = mbs
        gravity = [0.0, 0.0, -p.g]

        A, cg, v0, w0 = self._pose_frame(pose)
        r_f = ms.fuselage_cg

        def velocity_of(local: np.ndarray) -> list[float]:
            """Global velocity of a body-fixed point (Exudyn body coordinates from the CG)."""
            return list(v0 + np.cross(w0, A @ np.asarray(local, dtype=float)))

        self._fus = mbs.CreateRigidBody(
            referencePosition=list(cg + A @ r_f),
            referenceRotationMatrix=A.tolist(),
            initialVelocity=velocity_of(r_f),
            initialAngularVelocity=list(w0),
            inertia=RigidBodyInertia(ms.fuselage_mass, ms.fuselage_inertia),
            gravity=gravity,
            show=False,
        )
        ground = mbs.AddObject(ObjectGround())
        m_ground = mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=[0.0] * 3))

        def on_fuselage(point: np.ndarray) -> list[float]:
            """Fuselage-local position of a point given relative to the aircraft CG."""
            return list(np.asarray(point, dtype=float) - r_f)

        self._m_cg = mbs.AddMarker(
            MarkerBodyRigid(bodyNumber=self._fus, localPosition=on_fuselage([0, 0, 0]))
        )
        m_thrust = mbs.AddMarker(
            MarkerBodyRigid(
                bodyNumber=self._fus, localPosition=on_fuselage(FLIP * [0.0, 0.0, p.z_T])
            )
        )
        self._thrust = mbs.AddLoad(
            LoadForceVector(markerNumber=m_thrust, loadVector=[0.0, 0.0, 0.0], bodyFixed=True)
        )

        if self.disturbance is not None:
            self._add_disturbance_loads(self.disturbance)

        self._pistons: dict[str, Any] = {}
        self._oleos: dict[str, Any] = {}
        self._tyres: dict[str, Any] = {}
        self._strut_length: dict[str, float] = {}
        for i, g in enumerate(GEARS):
            axle0 = ms.axle[g]
            s = pose.strokes[i]
            axle = axle0 + np.array([0.0, 0.0, s])
            piston = mbs.CreateRigidBody(
                referencePosition=list(cg + A @ axle),
                referenceRotationMatrix=A.tolist(),
                initialVelocity=velocity_of(axle),
                initialAngularVelocity=list(w0),
                inertia=RigidBodyInertia(ms.piston_mass[g], ms.piston_inertia[g]),
                gravity=gravity,
                show=False,
            )
            self._pistons[g] = piston
            m_joint_f = mbs.AddMarker(
                MarkerBodyRigid(bodyNumber=self._fus, localPosition=on_fuselage(axle0))
            )
            m_joint_p = mbs.AddMarker(MarkerBodyRigid(bodyNumber=piston, localPosition=[0.0] * 3))
            joint = ObjectJointGeneric(
                markerNumbers=[m_joint_f, m_joint_p], constrainedAxes=[1, 1, 0, 1, 1, 1]
            )
            mbs.AddObject(joint)

            # Oleo: strut top on the fuselage one strut length above the extended axle position.
            L = -float(axle0[2])  # = z_i0; keeps the two spring points well apart
            self._strut_length[g] = L
            m_top = mbs.AddMarker(
                MarkerBodyPosition(
                    bodyNumber=self._fus, localPosition=on_fuselage(axle0 + np.array([0.0, 0.0, L]))
                )
            )
            m_axle = mbs.AddMarker(MarkerBodyPosition(bodyNumber=piston, localPosition=[0.0] * 3))
            self._oleos[g] = mbs.AddObject(
                ObjectConnectorSpringDamper(
                    markerNumbers=[m_top, m_axle],
                    referenceLength=L,
                    stiffness=0.0,
                    damping=0.0,
                    springForceUserFunction=self._user_function("oleo", g),
                )
            )

            # Tyre: contact marker R below the axle on the strut axis, connector to ground.
            R = tyre_radius(p, g)
            m_contact = mbs.AddMarker(
                MarkerBodyRigid(bodyNumber=piston, localPosition=[0.0, 0.0, -R])
            )
            self._tyres[g] = mbs.AddObject(
                ObjectConnectorRigidBodySpringDamper(
                    markerNumbers=[m_contact, m_ground],
                    stiffness=_ZERO6,
                    damping=_ZERO6,
                    useIntrinsicFormulation=False,
                    springForceTorqueUserFunction=self._user_function("tyre", g),
                )
            )

        self._aero = mbs.AddObject(
            ObjectConnectorRigidBodySpringDamper(
                markerNumbers=[self._m_cg, m_ground],
                stiffness=_ZERO6,
                damping=_ZERO6,
                useIntrinsicFormulation=False,
                springForceTorqueUserFunction=self._user_function("aero", ""),
            )
        )
        self._add_sensors()
        mbs.Assemble()

    def _add_disturbance_loads(self, dist: _Disturbance) -> None:
        """Body-fixed side force and yaw moment at the aircraft CG (the pulse of ``dist``).

        Exudyn's body axes are the reduced ones turned by π about x (y left, z up): a side
        force Y (right) is -Y on Exudyn's y, a yaw moment N (about z down) is -N on its z.
        """

        def force(mbs: Any, t: float, loadVector: Any) -> list[float]:
            return [0.0, -dist.loads(t)[0], 0.0]

        def torque(mbs: Any, t: float, loadVector: Any) -> list[float]:
            return [0.0, 0.0, -dist.loads(t)[1]]

        mbs = self._mbs
        mbs.AddLoad(
            LoadForceVector(
                markerNumber=self._m_cg,
                loadVector=[0.0, 0.0, 0.0],
                bodyFixed=True,
                loadVectorUserFunction=force,
            )
        )
        mbs.AddLoad(
            LoadTorqueVector(
                markerNumber=self._m_cg,
                loadVector=[0.0, 0.0, 0.0],
                bodyFixed=True,
                loadVectorUserFunction=torque,
            )
        )

    def _user_function(self, kind: str, g: str) -> Any:
        """Python user function, or its recorded (C++) counterpart when ``symbolic``."""
        p = self.params
        if kind not in self.symbolic:
            if kind == "oleo":
                law = self.laws.gear(g)
                horizontal = self._horizontal_tyre_force(g) if law.has_friction else None
                return _oleo_function(law, self._stroke_guard(g), p.K_st, horizontal)
            if kind == "tyre":
                steer = self.steering if g == "n" else None
                return _tyre_function(self.laws.gear(g), tyre_radius(p, g), steer)
            return _aero_function(self.laws)
        from . import _symbolic

        mbs = self._mbs
        if self.steering.symbolic is None:
            self.steering.symbolic = _symbolic.SteeringVariables(str(id(self)))
        if kind == "oleo":
            fn = _symbolic.oleo_function(mbs, self.laws.gear(g).constants, self._stroke_guard(g))
        elif kind == "tyre":
            steer = self.steering.symbolic if g == "n" else None
            fn = _symbolic.tyre_function(mbs, self.laws.gear(g).constants, tyre_radius(p, g), steer)
        else:
            fn = _symbolic.aero_function(mbs, p)
        self._recorded.append(fn)
        return fn

    def _horizontal_tyre_force(self, g: str) -> Any:
        """F_h(mbs) of gear g for the bearing friction (used only when mu_c > 0).

        The tyre force component perpendicular to the strut (the piston's x-y plane, where the
        bearings take it), smoothed like the reduced model's |f| (sqrt(f² + F_e²) - F_e with
        F_e = k_z eps_z). It is read from the tyre connector in the current Newton state.
        """
        force_local = exu.OutputVariableType.ForceLocal
        Fe = self.laws.gear(g).constants.k_z * self.params.eps_z
        tyres = self._tyres

        def horizontal(mbs: Any) -> float:
            f = mbs.GetObjectOutput(tyres[g], force_local)
            return math.sqrt(f[0] * f[0] + f[1] * f[1] + Fe * Fe) - Fe

        return horizontal

    def _stroke_guard(self, g: str) -> float:
        """Stroke beyond which the oleo law is continued linearly (see ``_oleo_function``)."""
        gear = "n" if g == "n" else "m"
        p = self.params
        s_max = getattr(p, f"s_max_{gear}")
        column = getattr(p, f"V_gas_{gear}") / getattr(p, f"A_a_{gear}")
        return s_max + 0.5 * (column - s_max)

    def _pose_frame(self, pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exudyn rotation matrix, CG position, CG velocity and angular velocity (global) of a
        pose (Exudyn axes: the reduced ones with y and z reversed)."""
        A = rotation_to_exudyn(reduced_rotation(pose.phi, pose.theta, pose.psi))
        cg = np.array([pose.X, -pose.Y, pose.height])
        v0 = A @ (FLIP * np.array([pose.u, pose.v, pose.w]))
        w0 = A @ (FLIP * np.array([pose.p, pose.q, pose.r]))
        return A, cg, v0, w0

    def _add_sensors(self) -> None:
        mbs = self._mbs
        r_cg = list(-self.mass.fuselage_cg)

        def body(otype: Any, local: list[float] | None = None) -> Any:
            return mbs.AddSensor(
                SensorBody(
                    bodyNumber=self._fus,
                    localPosition=local if local is not None else [0.0] * 3,
                    outputVariableType=otype,
                    storeInternal=True,
                    writeToFile=False,
                )
            )

        def obj(item: Any, otype: Any) -> Any:
            return mbs.AddSensor(
                SensorObject(
                    objectNumber=item,
                    outputVariableType=otype,
                    storeInternal=True,
                    writeToFile=False,
                )
            )

        OV = exu.OutputVariableType
        self._s_pos = body(OV.Position, r_cg)
        self._s_vel = body(OV.VelocityLocal, r_cg)
        self._s_omega = body(OV.AngularVelocityLocal)
        self._s_rot = body(OV.RotationMatrix)
        self._s_oleo = {g: obj(self._oleos[g], OV.Distance) for g in GEARS}
        self._s_tyre = {
            g: tuple(
                obj(self._tyres[g], t)
                for t in (
                    OV.DisplacementLocal,
                    OV.Rotation,
                    OV.VelocityLocal,
                    OV.AngularVelocityLocal,
                )
            )
            for g in GEARS
        }

    # -- reading and writing in reduced-model terms -------------------------------------------
    def _position_nodes(self) -> list[Any]:
        """Node numbers of all five bodies (for shifting the state along the runway)."""
        bodies = [self._fus, *self._pistons.values()]
        return [self._mbs.GetObject(b)["nodeNumber"] for b in bodies]

    def set_thrust(self, thrust: float) -> None:
        """Set the thrust magnitude F_t [N] (along body x, on the thrust line)."""
        self._mbs.SetLoadParameter(self._thrust, "loadVector", [float(thrust), 0.0, 0.0])


def _oleo_function(
    law: GearLaws, guard: float, stiffness: float, horizontal: Callable[[Any], float] | None
) -> Any:
    """Spring-damper user function: the oleo law at s = -ΔL, ṡ = -ΔL̇, returned as a tension.

    Beyond ``guard`` (between s_max and the gas-column length, where the polytropic law is
    singular) the force is continued linearly with the end-stop stiffness. Only Newton trial
    iterates get there: the stop penalty keeps physical states below s_max. ``horizontal``
    gives the horizontal tyre force loading the bearings (None when mu_c = 0).
    """
    oleo = law.oleo
    f_guard = oleo(guard, 0.0, 0.0)

    def springForce(mbs: Any, t: float, itemNumber: int, deltaL: float, deltaL_t: float,
                    stiffness_: float, damping: float, force: float) -> float:  # fmt: skip
        s, sdot = -deltaL, -deltaL_t
        F_h = 0.0 if horizontal is None else horizontal(mbs)
        if s > guard:
            damp = oleo(guard, sdot, F_h) - f_guard
            return -(f_guard + stiffness * (s - guard) + damp)
        return -oleo(s, sdot, F_h)

    return springForce


def _tyre_function(law: GearLaws, radius: float, steering: _Steering | None) -> Any:
    """Rigid-body connector user function of one tyre (body form, exudyn_notes §1.5).

    For the nose (``steering`` given) the wheel frame is turned about the strut axis by the
    scheduled steering angle (exudyn_notes §1.7, option A): a step in the angle is then a step
    in a force law, which Newton handles at any size, whereas a prescribed joint rotation
    (option B) made Newton fail for a 0.4 rad step at 8 m/s. The two options gave identical
    trajectories in the notes; the nose piston's rotation inertia about its axis is negligible.
    """
    vertical, side, rolling = law.vertical, law.side, law.rolling
    contact = _contact.contact
    cos, sin = math.cos, math.sin

    def tyreForce(mbs: Any, t: float, itemNumber: int, displacement: Any, rotation: Any,
                  velocity: Any, angularVelocity: Any, stiffness: Any, damping: Any, rotJ0: Any,
                  rotJ1: Any, offset: Any) -> list[float]:  # fmt: skip
        if steering is None:
            c = contact(math, displacement, rotation, velocity, angularVelocity, radius)
        else:
            a = steering.exudyn_angle(t)
            c = contact(
                math, displacement, rotation, velocity, angularVelocity, radius, cos(a), sin(a)
            )
        P = vertical(c.delta, c.delta_rate)
        f_lat = side(c.v_long, c.v_lat, P)  # along the wheel's right-hand axis
        f_long = rolling(c.v_long, P)
        n, ex, ey = c.n, c.e_long, c.e_left
        f0 = f_long * ex[0] - f_lat * ey[0] + P * n[0]
        f1 = f_long * ex[1] - f_lat * ey[1] + P * n[1]
        f2 = f_long * ex[2] - f_lat * ey[2] + P * n[2]
        # The force acts at the reduced model's contact point, δ above the marker on the strut
        # axis (R - δ below the axle): shift it there with the moment (δ e_z) × f.
        d = c.delta
        return [f0, f1, f2, -d * f1, d * f0, 0.0]

    return tyreForce


def _aero_function(laws: Laws) -> Any:
    """Rigid-body connector user function of the airframe loads (aero, fin, tail, chute)."""
    airframe = laws.airframe

    def aeroForce(mbs: Any, t: float, itemNumber: int, displacement: Any, rotation: Any,
                  velocity: Any, angularVelocity: Any, stiffness: Any, damping: Any, rotJ0: Any,
                  rotJ1: Any, offset: Any) -> list[float]:  # fmt: skip
        # velocity = -v_body, angularVelocity = -ω_body (Exudyn axes) -> reduced u, v, w, p, q, r
        X, Y, Z, Lm, Mm, Nm = airframe(
            -velocity[0], velocity[1], velocity[2],
            -angularVelocity[0], angularVelocity[1], angularVelocity[2],
        )  # fmt: skip
        return [X, -Y, -Z, Lm, -Mm, -Nm]

    return aeroForce
