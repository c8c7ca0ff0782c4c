"""Read-only numpy arrays for the immutable result records of ``validation``."""

from __future__ import annotations

from typing import Any

import numpy as np


def frozen_array(a: Any, dtype: Any = float) -> np.ndarray:
    """A copy of ``a`` as a numpy array of ``dtype`` with the write flag cleared."""
    arr = np.array(a, dtype=dtype)
    arr.setflags(write=False)
    return arr


def freeze_fields(obj: Any, names: tuple[str, ...], dtype: Any = float) -> None:
    """Replace the fields ``names`` of a frozen dataclass ``obj`` by read-only arrays."""
    for name in names:
        object.__setattr__(obj, name, frozen_array(getattr(obj, name), dtype))
