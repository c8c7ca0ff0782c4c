"""The straight-run trim table of model_spec §6 (loads, nose share, strokes, attitude, thrust)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from reduced_model import AircraftParameters, GroundModel, TrimError

__all__ = ["trim_table"]


def trim_table(params: AircraftParameters, speeds: Iterable[float]) -> list[dict[str, Any]]:
    """One row per speed: the straight-run trim of :meth:`GroundModel.trim_straight`.

    Returns
    -------
    list of dict
        Keys ``V0`` [m/s], ``P_n`` [N], ``P_m`` (each main, mean of left and right) [N],
        ``nose_share`` [%] (``P_n / (P_n + P_ml + P_mr)``), ``s_n``, ``s_m`` [m],
        ``theta0_deg`` [deg], ``thrust`` [N], ``residual_norm``, ``status`` (``"converged"``,
        or ``"failed"`` with ``message``; the numbers are then NaN).
    """
    model = GroundModel(params)
    rows: list[dict[str, Any]] = []
    for V in speeds:
        try:
            # a Newton path through a non-physical region may overflow before TrimError
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                tr = model.trim_straight(float(V))
        except TrimError as exc:
            nan = math.nan
            rows.append(
                {
                    "V0": float(V), "P_n": nan, "P_m": nan, "nose_share": nan, "s_n": nan,
                    "s_m": nan, "theta0_deg": nan, "thrust": nan, "residual_norm": nan,
                    "status": "failed", "message": str(exc),
                }
            )  # fmt: skip
            continue
        Pn, Pml, Pmr = (float(x) for x in tr.loads)
        rows.append(
            {
                "V0": float(V),
                "P_n": Pn,
                "P_m": 0.5 * (Pml + Pmr),
                "nose_share": 100.0 * Pn / (Pn + Pml + Pmr),
                "s_n": float(tr.strokes[0]),
                "s_m": 0.5 * float(tr.strokes[1] + tr.strokes[2]),
                "theta0_deg": math.degrees(tr.theta0),
                "thrust": float(tr.thrust),
                "residual_norm": float(tr.residual_norm),
                "status": "converged",
                "message": "",
            }
        )
    return rows
