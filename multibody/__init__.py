"""Independent Exudyn multibody model of the UAV (fuselage, struts, tyres as user force elements).

Every Exudyn name stays inside this package; the public facade is :func:`build_model` and
:func:`simulate`, which return data in the reduced model's body-frame convention (x forward,
y right, z down; the mapping from Exudyn's z-up, y-left frame is ``multibody._frames``).

>>> from reduced_model import default_parameters
>>> from reduced_model.timeseries import TestPoint
>>> ts = simulate(default_parameters(), TestPoint(V0=60.0, V_init=60.0, steer_angle=0.1))
"""

from ._model import MultibodyModel, Pose
from ._simulate import (
    SolverSettings,
    TrimSettings,
    build_model,
    hand_pose,
    reduced_state,
    simulate,
)

__all__ = [
    "MultibodyModel",
    "Pose",
    "SolverSettings",
    "TrimSettings",
    "build_model",
    "hand_pose",
    "reduced_state",
    "simulate",
]
