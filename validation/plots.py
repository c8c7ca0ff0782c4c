"""Figures in the style of [Y21]: the ground track (Fig. 5) and the time histories (Fig. 6).

Uses matplotlib's object-oriented API with the Agg canvas only (no pyplot, no display, no global
backend state), so it runs headless and in parallel test workers. Angles are shown in degrees.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from reduced_model.timeseries import TimeSeries

__all__ = ["plot_history", "plot_track"]


def _label(ts: TimeSeries) -> str:
    label = ts.metadata.get("label")
    return f"{ts.source} {label}" if label else ts.source


def _title(runs: Sequence[TimeSeries]) -> str:
    ts = runs[0]
    tp = ts.metadata.get("test_point")
    head = " + ".join(dict.fromkeys(r.source for r in runs)) + " model"
    if isinstance(tp, dict):
        head += (
            f": V0 = {tp['V0']:g} m/s, V_init = {tp['V_init']:g} m/s, "
            f"θ_l = {tp['steer_angle']:g} rad at t = {tp['t_step']:g} s"
        )
    failed = [f"{r.source}: {r.status.label}" for r in runs if not r.success]
    if failed:
        head += "  [" + ", ".join(failed) + "]"
    return head


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


def plot_track(ts: TimeSeries | Sequence[TimeSeries], path: str | Path) -> Path:
    """Ground track ``X``–``Y`` with equal aspect, start and end marked (Fig. 5 style).

    The axes show a view from above: ``X`` along the runway to the right, ``Y`` (positive to
    the right of the runway direction) pointing down the page, so a right turn curves downward.

    Parameters
    ----------
    ts : TimeSeries or sequence of TimeSeries
        One run, or several to overlay (e.g. a run and its multibody counterpart).
    path : path-like
        PNG file to write.

    Returns
    -------
    Path
        The file written.
    """
    runs = [ts] if isinstance(ts, TimeSeries) else list(ts)
    fig = Figure(figsize=(6.4, 6.0), layout="constrained")
    ax = fig.add_subplot()
    for k, run in enumerate(runs):
        (line,) = ax.plot(run.X, run.Y, lw=1.2, label=_label(run))
        ax.plot(
            run.X[0], run.Y[0], "o", color=line.get_color(), ms=7, label="start" if k == 0 else None
        )
        ax.plot(
            run.X[-1], run.Y[-1], "s", color=line.get_color(), ms=5, label="end" if k == 0 else None
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()
    ax.set_xlabel("X [m] (along the runway)")
    ax.set_ylabel("Y [m] (to the right)")
    ax.grid(True, lw=0.4, alpha=0.6)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(_title(runs), fontsize=9)
    return _save(fig, Path(path))


def plot_history(ts: TimeSeries | Sequence[TimeSeries], path: str | Path) -> Path:
    """Speed ``V``, sideslip ``β`` [deg] and yaw rate ``r`` [deg/s] against time (Fig. 6 style).

    Parameters
    ----------
    ts : TimeSeries or sequence of TimeSeries
        One run, or several to overlay.
    path : path-like
        PNG file to write.

    Returns
    -------
    Path
        The file written.
    """
    runs = [ts] if isinstance(ts, TimeSeries) else list(ts)
    fig = Figure(figsize=(7.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    rows = (
        ("V", 1.0, "V [m/s]"),
        ("beta", np.rad2deg(1.0), "β [deg]"),
        ("r", np.rad2deg(1.0), "r [deg/s]"),
    )
    for run in runs:
        for ax, (name, scale, _) in zip(axes, rows, strict=True):
            ax.plot(run.t, scale * run.channel(name), lw=1.0, label=_label(run))
    for ax, (_, _, ylabel) in zip(axes, rows, strict=True):
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.6)
    axes[-1].set_xlabel("t [s]")
    if len(runs) > 1:
        axes[0].legend(loc="best", fontsize=8)
    axes[0].set_title(_title(runs), fontsize=9)
    return _save(fig, Path(path))
