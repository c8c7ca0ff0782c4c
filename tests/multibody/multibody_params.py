"""The pinned parameter set of the multibody tests (see data/multibody_uav.toml).

Import with ``from multibody_params import pinned_parameters`` (pytest puts this directory on
the path, as for ``tests/continuation/benchmark_problems.py``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from reduced_model import AircraftParameters, default_parameters

PINNED = Path(__file__).with_name("data") / "multibody_uav.toml"


def pinned_parameters() -> AircraftParameters:
    """The shipped defaults overridden by every value of the pinned file (validated)."""
    values = tomllib.loads(PINNED.read_text(encoding="utf-8"))
    known = set(AircraftParameters.names())
    return default_parameters().replace(**{k: v for k, v in values.items() if k in known})
