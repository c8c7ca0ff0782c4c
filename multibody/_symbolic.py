"""Optional symbolic (C++) user functions: the same laws written against a maths namespace.

Exudyn can record a Python user function once with symbolic arguments and evaluate the recorded
expression tree in C++ (exudyn_notes §3). Recording needs the laws written with the namespace's
functions (``exu.symbolic.sin`` ...) instead of the compiled kernels of
:mod:`reduced_model.laws`, so this module restates those laws as formulas over a namespace ``M``:

* :class:`MathNamespace` evaluates the formulas on Python floats; ``tests/multibody`` checks them
  against ``reduced_model.laws`` at random inputs, so they are the same laws;
* :class:`SymbolicNamespace` records them for Exudyn; the tests compare the recorded functions
  (``Evaluate``) with the Python user functions and a symbolic run with a Python run.

Branches on constants (``if floor == 0``) are resolved at recording time (allowed); branches on
state-dependent values go through ``M.ifelse`` (``IfThenElse``), and ``max``/``abs`` through the
namespace, because Python's ``if``, ``max`` and ``abs`` would silently freeze one branch.

The bearing friction of the oleo needs the tyre force of another connector, which a recorded
function cannot read; the symbolic path therefore requires ``mu_c = 0`` (checked).
"""

from __future__ import annotations

import math
from typing import Any

from reduced_model import laws as L

RAD2DEG = 180.0 / math.pi


class MathNamespace:
    """Float evaluation of the formulas (Python ``math``)."""

    sin = staticmethod(math.sin)
    cos = staticmethod(math.cos)
    sqrt = staticmethod(math.sqrt)
    atan = staticmethod(math.atan)
    exp = staticmethod(math.exp)
    log = staticmethod(math.log)
    tanh = staticmethod(math.tanh)
    abs = staticmethod(abs)

    @staticmethod
    def pow(x: float, y: float) -> float:
        return x**y

    @staticmethod
    def max0(x: float) -> float:
        return max(x, 0.0)

    @staticmethod
    def ifelse(cond: bool, a: float, b: float) -> float:
        return a if cond else b

    @staticmethod
    def gt(x: float, c: float) -> bool:
        return x > c

    @staticmethod
    def ge(x: float, c: float) -> bool:
        return x >= c


class SymbolicNamespace:
    """Recording namespace (``exudyn.symbolic``); constants are wrapped where Exudyn needs it."""

    def __init__(self) -> None:
        import exudyn as exu

        es = exu.symbolic
        self._es = es
        self.sin, self.cos, self.sqrt, self.atan = es.sin, es.cos, es.sqrt, es.atan
        self.exp, self.log, self.tanh, self.abs, self.pow = es.exp, es.log, es.tanh, es.abs, es.pow

    def _real(self, x: Any) -> Any:
        return x if isinstance(x, self._es.Real) else self._es.Real(float(x))

    def max0(self, x: Any) -> Any:
        return self._es.max(self._real(x), self._es.Real(0.0))

    def ifelse(self, cond: Any, a: Any, b: Any) -> Any:
        return self._es.IfThenElse(cond, self._real(a), self._real(b))

    def gt(self, x: Any, c: float) -> Any:
        return self._real(x) > self._es.Real(float(c))

    def ge(self, x: Any, c: float) -> Any:
        return self._real(x) >= self._es.Real(float(c))


# -- the laws (mirroring reduced_model._kernels; checked against reduced_model.laws) ----------
def softplus(M: Any, y: Any, w: float) -> Any:
    """Smooth max(0, y) of width w, overflow-free: max(y, 0) + w log(1 + exp(-|y|/w))."""
    return M.max0(y) + w * M.log(1.0 + M.exp(-M.abs(y) / w))


def smooth_step(M: Any, y: Any, w: float) -> Any:
    return 0.5 * (1.0 + M.tanh(y / w))


def smooth_atan2(M: Any, y: Any, x: Any, eps: float) -> Any:
    return 2.0 * M.atan(y / (M.sqrt(x * x + y * y + eps * eps) + x))


def tyre_vertical(M: Any, delta: Any, delta_dot: Any, gc: L.GearConstants) -> Any:
    return softplus(M, gc.k_z * delta + gc.c_z * delta_dot, gc.k_z * gc.eps_z) * smooth_step(
        M, delta, gc.eps_z
    )


def tyre_side(M: Any, v_x: Any, v_y: Any, P: Any, gc: L.GearConstants) -> Any:
    """Lateral force on the wheel along its +y axis (reduced convention) [N]."""
    slip = M.atan(v_y / M.sqrt(v_x * v_x + gc.eps_b * gc.eps_b))
    beta_sat = gc.kb * ((gc.d2 * P + gc.d1) * P + gc.d0)
    x = slip * RAD2DEG / beta_sat
    r = 2.0 * x / (1.0 + x * x)
    if gc.nd == 1.0 and gc.floor == 0.0:
        g = r  # Rankin's curve: both branches of tyre_shape coincide
    else:
        hi = gc.floor + (1.0 - gc.floor) * M.pow(M.abs(r), gc.nd)
        g = M.ifelse(M.gt(x, 1.0), hi, M.ifelse(M.gt(-x, 1.0), -hi, r))
    return -gc.kf * (gc.c2 * P + gc.c1) * P * g


def rolling(M: Any, v_x: Any, P: Any, gc: L.GearConstants) -> Any:
    return -gc.mu * P * M.tanh(v_x / gc.eps_v)


def oleo(M: Any, s: Any, sdot: Any, gc: L.GearConstants) -> Any:
    """Strut force without bearing friction (mu_c = 0), positive in compression [N]."""
    air = gc.A_a * (gc.P0 * M.pow(gc.V_gas / (gc.V_gas - gc.A_a * s), gc.n_poly) - gc.P_atm)
    stop = gc.K_st * (softplus(M, s - gc.s_max, gc.eps_z) - softplus(M, -s, gc.eps_z))
    return air + gc.c_o * sdot * M.abs(sdot) + gc.c_lin * sdot + stop


def airframe(
    M: Any, u: Any, v: Any, w: Any, p: Any, q: Any, r: Any, params: Any, thrust: float
) -> tuple:
    """Aerodynamics, fin, tail, chute and thrust loads (reduced body axes) about the CG."""

    def c(name: str) -> float:
        return float(getattr(params, name))

    eps = c("eps_b")
    rho, S, b, cb = c("rho"), c("S"), c("b"), c("c_bar")
    V2 = u * u + v * v + w * w
    qbar = 0.5 * rho * V2
    Va = M.sqrt(V2 + eps * eps)
    alpha = smooth_atan2(M, w, u, eps)
    beta = M.atan(v / M.sqrt(u * u + w * w + eps * eps))
    CL = c("C_L0") + c("C_La") * alpha
    CD = c("C_D0") + c("K_ge") * CL * CL
    Lf = qbar * S * CL
    Df = qbar * S * CD
    Yf = qbar * S * (c("C_Yb") * beta)
    ca, sa, cbt, sbt = M.cos(alpha), M.sin(alpha), M.cos(beta), M.sin(beta)
    X = -Df * ca * cbt - Yf * ca * sbt + Lf * sa
    Y = -Df * sbt + Yf * cbt
    Z = -Df * sa * cbt - Yf * sa * sbt - Lf * ca
    quarter = 0.25 * rho * Va * S
    Lm = qbar * S * b * c("C_lb") * beta + quarter * b * b * (c("C_lp") * p + c("C_lr") * r)
    Mm = qbar * S * cb * (c("C_m0") + c("C_ma") * alpha) + quarter * cb * cb * c("C_mq") * q
    Nm = qbar * S * b * c("C_nb") * beta + quarter * b * b * c("C_nr") * r
    xa, za = c("x_a"), c("z_a")
    Lm = Lm - za * Y
    Mm = Mm + za * X - xa * Z
    Nm = Nm + xa * Y
    lr, zr = c("l_r"), c("z_r")
    beta_r = smooth_atan2(M, v - r * lr + p * zr, u, eps)
    Pr = -c("k_r") * qbar * c("eta_v") * c("rudder_area") * c("a_v") * beta_r
    Y = Y + Pr
    Lm = Lm + zr * Pr
    Nm = Nm - lr * Pr
    ct = c("c_t")
    kt = c("eta_t") * c("S_t") * c("a_t")
    Lt = qbar * kt * (alpha + c("i_t")) + 0.5 * rho * Va * kt * ct * q
    Z = Z - Lt
    Mm = Mm - ct * Lt
    Fc = qbar * c("chute_CDS")
    X = X - Fc + thrust
    Mm = Mm + c("chute_height") * Fc + c("z_T") * thrust
    return X, Y, Z, Lm, Mm, Nm


# -- recorded user functions ---------------------------------------------------------------------
def _record(mbs: Any, function: Any, name: str, item_type: str) -> Any:
    from exudyn.advancedUtilities import CreateSymbolicUserFunction

    return CreateSymbolicUserFunction(mbs, function, name, itemTypeName=item_type)


class SteeringVariables:
    """Named symbolic variables carrying the steering schedule into recorded functions.

    ``exu.symbolic.variables`` is process-wide, so the names carry a per-model suffix.
    """

    def __init__(self, key: str) -> None:
        import exudyn as exu

        self._vars = exu.symbolic.variables
        self.names = (f"steer_cos_{key}", f"steer_sin_{key}", f"steer_t_{key}")
        self.set(1.0, 0.0, 0.0)

    def set(self, cos_a: float, sin_a: float, t_step: float) -> None:
        for name, value in zip(self.names, (cos_a, sin_a, t_step), strict=True):
            self._vars.Set(name, float(value))

    def get(self) -> tuple[Any, Any, Any]:
        return tuple(self._vars.Get(n) for n in self.names)


def oleo_function(mbs: Any, gc: L.GearConstants, guard: float) -> Any:
    """Recorded spring-damper user function of one oleo (see ``_model._oleo_function``)."""
    if gc.mu_c != 0.0:
        raise ValueError(
            f"symbolic user functions need mu_c = 0 (got mu_c = {gc.mu_c!r}): the bearing "
            "friction reads the tyre force of another connector; use symbolic=False"
        )
    M = SymbolicNamespace()
    f_guard = oleo(MathNamespace(), guard, 0.0, gc)

    def springForceUserFunction(mbs, t, itemNumber, deltaL, deltaL_t, stiffness, damping, force):
        s, sdot = -deltaL, -deltaL_t
        damp = gc.c_o * sdot * M.abs(sdot) + gc.c_lin * sdot
        beyond = f_guard + gc.K_st * (s - guard) + damp
        return -M.ifelse(M.gt(s, guard), beyond, oleo(M, s, sdot, gc))

    return _record(mbs, springForceUserFunction, "springForceUserFunction",
                   "ObjectConnectorSpringDamper")  # fmt: skip


def tyre_function(mbs: Any, gc: L.GearConstants, radius: float, steering: Any) -> Any:
    """Recorded tyre connector user function (see ``_model._tyre_function``)."""
    import exudyn as exu

    from . import _contact

    M = SymbolicNamespace()
    zero = exu.symbolic.Real(0.0)

    def springForceTorqueUserFunction(
        mbs: Any, t: Any, itemNumber: Any, displacement: Any, rotation: Any, velocity: Any,
        angularVelocity: Any, stiffness: Any, damping: Any, rotJ0: Any, rotJ1: Any, offset: Any,
    ) -> list[Any]:  # fmt: skip
        if steering is None:
            cs, sn = 1.0, 0.0
        else:
            c_var, s_var, t_var = steering.get()
            on = t > t_var  # t_var is the switch time t_on of _model._Steering
            cs = M.ifelse(on, c_var, 1.0)
            sn = M.ifelse(on, s_var, 0.0)
        c = _contact.contact(M, displacement, rotation, velocity, angularVelocity, radius, cs, sn)
        P = tyre_vertical(M, c.delta, c.delta_rate, gc)
        f_lat = tyre_side(M, c.v_long, c.v_lat, P, gc)
        f_long = rolling(M, c.v_long, P, gc)
        n, ex, ey = c.n, c.e_long, c.e_left
        f0 = f_long * ex[0] - f_lat * ey[0] + P * n[0]
        f1 = f_long * ex[1] - f_lat * ey[1] + P * n[1]
        f2 = f_long * ex[2] - f_lat * ey[2] + P * n[2]
        d = c.delta
        return [f0, f1, f2, -d * f1, d * f0, zero]

    return _record(mbs, springForceTorqueUserFunction, "springForceTorqueUserFunction",
                   "ObjectConnectorRigidBodySpringDamper")  # fmt: skip


def aero_function(mbs: Any, params: Any) -> Any:
    """Recorded airframe-load connector user function (see ``_model._aero_function``)."""
    M = SymbolicNamespace()

    def springForceTorqueUserFunction(
        mbs: Any, t: Any, itemNumber: Any, displacement: Any, rotation: Any, velocity: Any,
        angularVelocity: Any, stiffness: Any, damping: Any, rotJ0: Any, rotJ1: Any, offset: Any,
    ) -> list[Any]:  # fmt: skip
        X, Y, Z, Lm, Mm, Nm = airframe(
            M, -velocity[0], velocity[1], velocity[2],
            -angularVelocity[0], angularVelocity[1], angularVelocity[2], params, 0.0,
        )  # fmt: skip
        return [X, -Y, -Z, Lm, -Mm, -Nm]

    return _record(mbs, springForceTorqueUserFunction, "springForceTorqueUserFunction",
                   "ObjectConnectorRigidBodySpringDamper")  # fmt: skip
