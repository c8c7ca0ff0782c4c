"""Tyre contact kinematics from the arguments of a rigid-body connector to ground ("body form").

The tyre is an ``ObjectConnectorRigidBodySpringDamper`` whose marker 0 is a body-fixed point on the
piston, a tyre radius R below the axle along the strut axis, and whose marker 1 is the ground
origin (exudyn_notes §1.5). Exudyn hands its user function, in marker-0 (piston) axes:

* ``displacement`` d = p_ground - p_c (the vector from the contact marker to the ground origin),
* ``rotation`` (a, b, c): Tait–Bryan angles of the ground frame relative to the piston frame,
* ``velocity`` = -v_c, the negative velocity of the (body-fixed) contact marker,
* ``angularVelocity`` = -ω, the negative angular velocity of the piston.

From these alone this module derives the quantities the reduced model uses (model_spec §3.4):
the **vertical** tyre deflection of the axle ``δ = R - h_axle`` and its rate, the horizontal wheel
axes (the piston's body x, which carries the steering, projected into the ground plane) and the
contact-point slip velocity in those axes. It is written against a maths namespace ``M``
(``math`` for the per-call user functions, ``numpy`` for whole recorded arrays), so both the
simulation and the recorded channels come from one formula.

All vectors are Exudyn-frame (y left, z up) components in piston axes; the slip velocity is
returned in the reduced model's sign convention (lateral positive to the right).
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Contact(NamedTuple):
    """Contact geometry and slip of one tyre (floats, or arrays when evaluated with numpy)."""

    delta: Any
    """Vertical tyre deflection δ = R - (axle height) [m] (reduced model's definition)."""
    delta_rate: Any
    """dδ/dt = -(vertical velocity of the axle) [m/s]."""
    v_long: Any
    """Contact-point velocity along the horizontal wheel heading [m/s]."""
    v_lat: Any
    """Contact-point velocity along the horizontal wheel lateral axis, positive right [m/s]."""
    n: tuple[Any, Any, Any]
    """Upward ground normal in piston axes (Exudyn frame)."""
    e_long: tuple[Any, Any, Any]
    """Horizontal wheel heading in piston axes (Exudyn frame)."""
    e_left: tuple[Any, Any, Any]
    """Horizontal wheel lateral axis, pointing left, in piston axes (Exudyn frame)."""


def contact(
    M: Any,
    d: Any,
    rot: Any,
    vel: Any,
    angvel: Any,
    radius: float,
    steer_cos: Any = 1.0,
    steer_sin: Any = 0.0,
) -> Contact:
    """Evaluate the contact kinematics (see the module docstring for the argument meanings).

    Parameters
    ----------
    M : module
        ``math`` (scalars) or ``numpy`` (arrays): provides sin, cos, sqrt.
    d, rot, vel, angvel : sequences of 3
        Connector displacement, relative rotation (Tait–Bryan xyz), relative velocity and
        relative angular velocity in marker-0 axes, as Exudyn supplies them.
    radius : float
        Unloaded tyre radius R [m]: the contact marker sits R below the axle on the strut axis.
    steer_cos, steer_sin : float
        Cosine and sine of the wheel's rotation about the strut axis (piston z) relative to the
        piston x axis, Exudyn sense (a right turn is a negative angle); 1, 0 for an unsteered
        wheel.
    """
    a, b = rot[0], rot[1]
    # Ground z-axis in piston axes: third row of the piston rotation matrix = relative rotation
    # Rx(a) Ry(b) Rz(c) applied to e_z, expressed back in marker-0 axes.
    sb, cb = M.sin(b), M.cos(b)
    sa, ca = M.sin(a), M.cos(a)
    n0, n1, n2 = sb, -sa * cb, ca * cb
    # Height of the contact marker above the runway is -(d·n); the axle is R higher along the
    # strut axis e_z, i.e. R n2 higher vertically. δ = R - h_axle (model_spec §3.4, exact form).
    pen = d[0] * n0 + d[1] * n1 + d[2] * n2
    delta = radius * (1.0 - n2) + pen
    # Contact-marker velocity v_c = -vel; axle velocity v_a = v_c + ω × (R e_z).
    wx, wy = -angvel[0], -angvel[1]
    vcx, vcy, vcz = -vel[0], -vel[1], -vel[2]
    vax = vcx + wy * radius
    vay = vcy - wx * radius
    delta_rate = -(vax * n0 + vay * n1 + vcz * n2)
    # Slip is taken at the reduced model's contact point, δ above the marker on the strut axis:
    # v = v_c + ω × (δ e_z).
    vcx = vcx + wy * delta
    vcy = vcy - wx * delta
    # Wheel heading: piston x rotated by the steering angle about the strut axis, projected
    # into the ground plane; lateral axis n × heading (points left, Exudyn frame).
    en = steer_cos * n0 + steer_sin * n1
    k = M.sqrt(1.0 - en * en)
    ex0, ex1, ex2 = (steer_cos - en * n0) / k, (steer_sin - en * n1) / k, -en * n2 / k
    ey0 = n1 * ex2 - n2 * ex1
    ey1 = n2 * ex0 - n0 * ex2
    ey2 = n0 * ex1 - n1 * ex0
    v_long = vcx * ex0 + vcy * ex1 + vcz * ex2
    v_left = vcx * ey0 + vcy * ey1 + vcz * ey2
    return Contact(
        delta, delta_rate, v_long, -v_left, (n0, n1, n2), (ex0, ex1, ex2), (ey0, ey1, ey2)
    )
