"""Reduced nonlinear ground-dynamics model of a high-speed UAV.

Owns the physics: the parameter set, the constitutive laws (oleo strut, tyres, aerodynamics,
fin, thrust), the equations of motion, the straight-run trim and a time-domain simulator.
Imports numpy and scipy only (numba as an accelerator); hands out plain callables to the
continuation engine.
"""

from .parameters import (
    AircraftParameters,
    ParameterError,
    default_parameter_path,
    default_parameters,
    load_parameters,
    spec_parameters,
)

__all__ = [
    "AircraftParameters",
    "ParameterError",
    "default_parameter_path",
    "default_parameters",
    "load_parameters",
    "spec_parameters",
]

# -- time series, test points and run classification (reduced_model/timeseries.py) ------------
from .timeseries import (
    CHANNELS,
    Outcome,
    OutcomeKind,
    RunStatus,
    TestPoint,
    TimeSeries,
    classify,
    settled,
)

__all__ += [
    "CHANNELS",
    "Outcome",
    "OutcomeKind",
    "RunStatus",
    "TestPoint",
    "TimeSeries",
    "classify",
    "settled",
]

# -- constitutive laws and the ground model (reduced_model/laws.py, reduced_model/model.py) -----
from . import laws  # noqa: E402
from .model import (  # noqa: E402
    FULL_STATES,
    OUTPUT_NAMES,
    REDUCED_STATES,
    EquilibriumResult,
    GroundModel,
    TrimError,
    TrimResult,
    VectorField,
    mirror_state,
    state_index,
)

__all__ += [
    "FULL_STATES",
    "OUTPUT_NAMES",
    "REDUCED_STATES",
    "EquilibriumResult",
    "GroundModel",
    "TrimError",
    "TrimResult",
    "VectorField",
    "laws",
    "mirror_state",
    "state_index",
]

# -- time-domain runs (reduced_model/simulate.py); the function itself stays
# reduced_model.simulate.simulate so that the submodule name is not shadowed -----------------
from .simulate import (  # noqa: E402
    Pulse,
    SimulationLimits,
    SteerStep,
    simulate_test_point,
    straight_run_initial_state,
)

__all__ += [
    "Pulse",
    "SimulationLimits",
    "SteerStep",
    "simulate_test_point",
    "straight_run_initial_state",
]
