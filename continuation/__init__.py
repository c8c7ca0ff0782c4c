"""A general numerical-continuation engine for ODE vector fields ``f(x, p)``.

Knows nothing about any application: equilibrium branches, folds, Hopf and branch points,
two-parameter fold and Hopf curves with codimension-2 points, and periodic orbits by
orthogonal collocation. Imports only the standard library, numpy and scipy.

The public API is exactly what this module re-exports. Each module adds one import line and
one ``__all__ +=`` line below (append yours at the end).
"""

from ._problem import Problem
from ._results import SpecialPoint
from ._settings import Settings
from ._status import ContinuationError, Status

__all__ = ["ContinuationError", "Problem", "Settings", "SpecialPoint", "Status"]

from ._branch import Branch
from ._codim2 import Curve, continue_fold, continue_hopf
from ._cycles import CycleBranch, continue_cycles, multipliers_trusted
from ._equilibria import continue_equilibria, switch_branch
from ._events import Event
from ._normal_forms import first_lyapunov_coefficient
from .testing import assert_branch_consistent

__all__ += ["Branch", "Event", "assert_branch_consistent", "continue_equilibria", "switch_branch"]

__all__ += ["Curve", "continue_fold", "continue_hopf", "first_lyapunov_coefficient"]

__all__ += ["CycleBranch", "continue_cycles", "multipliers_trusted"]
