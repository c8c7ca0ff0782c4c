"""Writing results: CSV of time series, strict JSON, and checked output directories."""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from reduced_model.timeseries import TimeSeries, channel_unit

__all__ = ["json_ready", "prepare_out_dir", "write_json", "write_timeseries_csv"]


def prepare_out_dir(path: str | Path) -> Path:
    """Create ``path`` (with parents) and check that a file can be written there.

    Raises
    ------
    OSError
        With a message naming the directory, if it cannot be created or written.
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        # An existing but read-only directory passes mkdir; probe with a real file.
        fd, probe = tempfile.mkstemp(prefix=".uavbif-probe-", dir=out)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OSError(f"output directory {str(out)!r} is not writable ({reason})") from None
    return out


def json_ready(obj: Any) -> Any:
    """Plain JSON data: mappings/sequences recursed, numpy values unboxed, NaN/±inf → None.

    Strict JSON has no NaN or infinity; ``None`` (``null``) marks an undefined value (e.g. the
    turn radius of a straight run, or the period of a steady one).
    """
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, list | tuple):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(obj: Any, path: str | Path) -> Path:
    """Write ``obj`` as strict, indented JSON."""
    path = Path(path)
    path.write_text(json.dumps(json_ready(obj), indent=2, allow_nan=False) + "\n", "utf-8")
    return path


def write_timeseries_csv(ts: TimeSeries, path: str | Path) -> Path:
    """One row per sample: ``t`` then every channel (required ones first); units in the header.

    The header row holds ``name [unit]`` so the file is self-describing.
    """
    path = Path(path)
    names: Sequence[str] = ts.names
    header = ["t [s]"] + [f"{n} [{channel_unit(n)}]" if channel_unit(n) else n for n in names]
    data = np.column_stack([ts.t] + [ts.channel(n) for n in names])
    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows([f"{v:.10g}" for v in row] for row in data)
    return path
