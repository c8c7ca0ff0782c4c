"""Status of a continuation run: a value with its own human message, never a silent stop."""

from __future__ import annotations

import enum


class Status(enum.Enum):
    """Why a continuation run ended.

    Each member carries a default message; results store a specific message alongside it.
    """

    CONVERGED = "the run completed its requested work"
    REACHED_BOUND = "the continuation parameter reached a bound of the requested interval"
    REACHED_STATE_BOUND = "a state left the requested state bounds"
    MAX_STEPS = "the maximum number of continuation steps was reached"
    NEWTON_FAILED = "the corrector did not converge at the minimum step size"
    CLOSED_LOOP = "the branch closed on itself"
    PERIOD_BOUND = "the period exceeded its bound (approach to a homoclinic orbit or bound)"
    FAILED = "the run failed"

    @property
    def success(self) -> bool:
        """True for the ordinary ends of a run (anything but a numerical failure)."""
        return self not in (Status.NEWTON_FAILED, Status.FAILED)

    @property
    def message(self) -> str:
        return self.value


class ContinuationError(ValueError):
    """Bad input to the engine (shapes, non-finite values, bounds, settings)."""
