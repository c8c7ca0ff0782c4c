"""The reduced model's constitutive laws, bound to one parameter set for the user functions.

Every force law of the multibody model is a call into :mod:`reduced_model.laws` (one source for
the oleo, tyre and aerodynamic laws); this module only binds the coefficients once, so that a
user function makes one cheap float call per law. Conventions are the laws' own (reduced-model
frame, model_spec §1): strokes positive in compression, lateral wheel forces positive to the
right of the wheel heading, body axes x forward, y right, z down.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from reduced_model import AircraftParameters
from reduced_model import laws as L


class GearLaws:
    """Strut and tyre laws of one gear as float callables.

    Attributes
    ----------
    oleo : callable (s, sdot, F_h) -> F [N]
        Strut force, positive in compression; F_h is the horizontal tyre force at the gear
        (bearing friction; irrelevant when ``mu_c = 0``).
    vertical : callable (delta, delta_dot) -> P [N]
        Tyre normal load.
    side : callable (v_x, v_y, P) -> f_y [N]
        Lateral force on the wheel along its +y (right) axis.
    rolling : callable (v_x, P) -> f_x [N]
        Rolling friction along the wheel heading.
    constants : GearConstants
        The bound coefficients (for array evaluation).
    """

    def __init__(self, params: AircraftParameters, gear: str) -> None:
        gc = L.gear_constants(params, "n" if gear == "n" else "m")
        self.constants = gc
        oleo_force, vert = L.oleo_force, L.tyre_vertical_force
        side, roll = L.tyre_side_force, L.rolling_friction_force
        self.oleo: Callable[[float, float, float], float] = lambda s, sd, fh: oleo_force(
            s, sd, fh, gc
        )
        self.vertical: Callable[[Any, Any], Any] = lambda d, dd: vert(d, dd, gc)
        self.side: Callable[[float, float, float], float] = lambda vx, vy, P: side(vx, vy, P, gc)
        self.rolling: Callable[[float, float], float] = lambda vx, P: roll(vx, P, gc)
        self.has_friction = gc.mu_c != 0.0


class Laws:
    """All laws of one aircraft: three gears and the airframe (aero, fin, tail, chute)."""

    def __init__(self, params: AircraftParameters) -> None:
        self.params = params
        self._gears = {g: GearLaws(params, g) for g in ("n", "ml", "mr")}
        # Thrust is a separate body-fixed load in the multibody model: bind the airframe law
        # with zero thrust so that it returns aerodynamics, fin, tail and chute only.
        ac = L.airframe_constants(params, 0.0)
        loads = L.airframe_loads
        self.airframe: Callable[..., tuple[float, ...]] = lambda u, v, w, p, q, r: loads(
            u, v, w, p, q, r, ac
        )

    def gear(self, g: str) -> GearLaws:
        """Laws of gear ``g`` in ("n", "ml", "mr")."""
        return self._gears[g]
