"""Figures of the two-parameter study in the style of [Y21] (Figs. 7–11).

* Fig. 7 (θ_l–V0), Fig. 9 (θ_l–S_r), Fig. 10 (θ_l–μ): the fold curves (solid blue) and Hopf
  curves (solid red; the neutral-saddle continuation past a BT point thin dotted grey) with
  the codimension-2 points labelled (CP, BT, GH, ...), over the stability atlas shaded by
  region kind (one stable steady turn, several, a stable limit cycle, none, below the speed
  floor). Each figure has the full θ_l ∈ [0, π/2] panel and a zoom on small θ_l, where the
  folds of the spec's defaults sit.
* Fig. 8 (sections at V0 = 50, 57, 70, 90 m/s), Fig. 11 (μ = 0.005 and 0.06), and the S_r
  sections: V against θ_l of the re-continued branch, stable solid, unstable dashed, LP/HB
  labelled, the θ_l axis shaded by region. A branch part at θ_l < 0 (the turn back through
  the spin solutions) is drawn mirrored at |θ_l|, which by symmetry is a solution at +θ_l.

matplotlib's object-oriented API with the Agg canvas only; every figure as PNG and SVG.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure

from validation.planes import Plane, PlaneStudy, row_from_study
from validation.study import SteeringStudy

__all__ = [
    "FIGURE_NAMES",
    "plot_plane",
    "plot_sections",
    "write_plane_figures",
]

FIGURE_NAMES = {
    "V0": ("fig7_theta_V0", "fig8_sections_V0"),
    "rudder_area": ("fig9_theta_Sr", "fig9_sections_Sr"),
    "mu": ("fig10_theta_mu", "fig11_sections_mu"),
}
"""File stems of the plane figure and of its sections figure, per plane."""

AXIS_LABELS = {
    "V0": "initial rectilinear velocity V0 [m/s]",
    "rudder_area": "rudder area S_r [m²]",
    "mu": "tyre rolling-friction coefficient μ [-]",
}
_SYMBOL = {"V0": "V0", "rudder_area": "S_r", "mu": "μ"}
_UNIT = {"V0": " m/s", "rudder_area": " m²", "mu": ""}

_KIND_ORDER = ("one", "several", "cycle", "none", "stop")
_KIND_COLOURS = {
    "one": "#cfe8cf",
    "several": "#bcd3f0",
    "cycle": "#e4cdef",
    "none": "#f4d6c6",
    "stop": "#e6e6e6",
}
_FAILED_COLOUR = "#fff7bc"
_LEGEND = {
    "one": "one stable steady turn",
    "several": "several stable steady turns",
    "cycle": "stable limit cycle (from a supercritical HB; extent not computed)",
    "none": "no stable steady turn",
    "stop": "V < V_floor (comes to rest)",
}
_POINT_STYLE = {
    "CP": ("v", "#1a9641"),
    "BT": ("s", "#d7191c"),
    "GH": ("D", "#7b3294"),
    "ZH": ("^", "#fdae61"),
    "HH": ("P", "#2c7bb6"),
}


def _save(fig: Figure, stem: Path) -> list[Path]:
    FigureCanvasAgg(fig)
    out = []
    for suffix in (".png", ".svg"):
        p = stem.with_suffix(suffix)
        fig.savefig(p, dpi=130)
        out.append(p)
    return out


def _zoom_theta(plane: Plane) -> float:
    """Right end of the zoom panel [rad]: 3 × the largest small-θ codimension-2 point (or
    1.5 × the base crossings of the curves from the base branch), at least 0.02 rad."""
    marks = [p.theta for p in plane.points if p.in_range and p.theta < 0.3]
    if not marks:
        for c in plane.curves:
            if len(c) and any("@" not in s for s in c.starts):
                i = int(np.argmin(np.abs(c.value - plane.base_value)))
                if 0.0 <= c.theta[i] < 0.5:
                    marks.append(1.5 / 3.0 * float(c.theta[i]))
    return float(min(math.pi / 2, max(0.02, 3.0 * max(marks, default=0.0))))


def _shade_atlas(ax, plane: Plane, theta_max: float) -> None:
    atlas = plane.atlas
    if atlas is None or len(atlas.rows) < 2:
        return
    theta = np.linspace(0.0, theta_max, 400)
    grid = atlas.kind_grid(theta)
    failed = len(_KIND_ORDER)  # rows whose trim or branch failed: their own colour
    code = np.array(
        [
            [failed if r.status == "failed" else _KIND_ORDER.index(k) if k in _KIND_ORDER
             else np.nan for k in row]
            for r, row in zip(atlas.rows, grid, strict=True)
        ]
    )  # fmt: skip
    vals = atlas.values
    # Rows hold the verdict at equally spaced values: one image row per value, cell edges
    # halfway between the values (a raster image keeps the SVG small).
    half = 0.5 * (vals[1] - vals[0])
    cmap = ListedColormap([_KIND_COLOURS[k] for k in _KIND_ORDER] + [_FAILED_COLOUR])
    ax.imshow(np.ma.masked_invalid(code), cmap=cmap, vmin=-0.5, vmax=len(_KIND_ORDER) + 0.5,
              origin="lower", aspect="auto", interpolation="nearest", alpha=0.8, zorder=0,
              extent=(0.0, theta_max, vals[0] - half, vals[-1] + half))  # fmt: skip


def _draw_curves(ax, plane: Plane, theta_max: float, labels: bool) -> None:
    for c in plane.curves:
        if len(c) == 0:
            continue
        colour = "#2c7bb6" if c.kind == "LP" else "#d7191c"
        th, val = c.theta, c.value
        if c.kind == "HB":
            # the Hopf part solid, the neutral-saddle part (kappa < 0) dotted grey
            hopf = c.hopf
            ax.plot(np.where(hopf, th, np.nan), np.where(hopf, val, np.nan), "-", color=colour,
                    lw=1.6, zorder=3)  # fmt: skip
            ax.plot(np.where(~hopf, th, np.nan), np.where(~hopf, val, np.nan), ":", color="0.45",
                    lw=1.0, zorder=2)  # fmt: skip
        else:
            ax.plot(th, val, "-", color=colour, lw=1.6, zorder=3)
        if labels:
            inside = np.flatnonzero((th >= 0) & (th <= theta_max))
            if inside.size:
                k = inside[inside.size // 2]
                note = c.label + ("" if c.status == "ok" else f" [{c.status}]")
                ax.annotate(note, (th[k], val[k]), textcoords="offset points", xytext=(5, 4),
                            fontsize=8, color=colour, zorder=6)  # fmt: skip
    for p in plane.points:
        if not (0.0 <= p.theta <= theta_max):
            continue
        m, colour = _POINT_STYLE.get(p.kind, ("x", "k"))
        ax.plot(p.theta, p.value, m, color=colour, ms=7, zorder=7,
                mfc=colour if p.converged else "none")  # fmt: skip
        if labels:
            ax.annotate(p.label, (p.theta, p.value), textcoords="offset points",
                        xytext=(6, -11), fontsize=9, color=colour, weight="bold",
                        zorder=8)  # fmt: skip


def plot_plane(plane: Plane, stem: str | Path, title: str = "") -> list[Path]:
    """The (θ_l, p2) plane: curves, codimension-2 points, atlas regions; full and zoom panels.

    Parameters
    ----------
    plane : Plane
    stem : path-like
        Output path without suffix (``.png`` and ``.svg`` are written).
    title : str
        Figure title (default: the plane and its status).

    Returns
    -------
    list of Path
    """
    fig = Figure(figsize=(11.0, 5.4), layout="constrained")
    zoom = _zoom_theta(plane)
    lo, hi = plane.bounds
    for k, theta_max in enumerate((math.pi / 2, zoom)):
        ax = fig.add_subplot(1, 2, k + 1)
        _shade_atlas(ax, plane, theta_max)
        _draw_curves(ax, plane, theta_max, labels=True)
        ax.axhline(plane.base_value, color="0.3", lw=0.6, ls="-.", zorder=1)
        ax.set_xlim(0.0, theta_max)
        ax.set_ylim(lo, hi)
        ax.set_xlabel("nose-wheel steering angle θ_l [rad]")
        ax.set_ylabel(AXIS_LABELS[plane.parameter])
        ax.set_title("(a) θ_l ∈ [0, π/2]" if k == 0 else f"(b) zoom θ_l ∈ [0, {zoom:.3g}]",
                     fontsize=10)  # fmt: skip
        ax.grid(True, lw=0.4, alpha=0.5)
    fig.set_size_inches(11.0, 6.4)
    ax = fig.axes[0]
    ax.plot([], [], "-", color="#2c7bb6", lw=1.6, label="fold (saddle-node) curve")
    ax.plot([], [], "-", color="#d7191c", lw=1.6, label="Hopf curve")
    if any(c.kind == "HB" and len(c) and not np.all(c.hopf) for c in plane.curves):
        ax.plot([], [], ":", color="0.45", label="neutral saddle (not a bifurcation)")
    ax.plot([], [], "-.", color="0.3", lw=0.6, label=f"start value {plane.base_value:g}")
    if plane.atlas is not None:
        for kind in _KIND_ORDER:
            ax.fill_between([], [], color=_KIND_COLOURS[kind], label=_LEGEND[kind])
        if any(r.status == "failed" for r in plane.atlas.rows):
            ax.fill_between([], [], color=_FAILED_COLOUR, label="atlas value failed (no trim)")
    fig.legend(loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    head = title or f"Two-parameter plane (θ_l, {_SYMBOL[plane.parameter]})"
    if plane.status != "ok":
        head += f"  [{plane.status}]"
    fig.suptitle(head, fontsize=11)
    return _save(fig, Path(stem))


def _draw_section(ax, st: SteeringStudy, value: float, parameter: str) -> None:
    row = row_from_study(value, st)
    for iv in row.intervals:
        ax.axvspan(iv.theta_lo, iv.theta_hi, color=_KIND_COLOURS[iv.kind], alpha=0.7, lw=0,
                   zorder=0)  # fmt: skip
    if len(st):
        th, V = np.abs(st.theta), st.V
        for seg in st.segments:
            sl = slice(seg.start, min(seg.stop + 1, len(st)))
            ax.plot(th[sl], V[sl], "-" if seg.stable else "--", color="k" if seg.stable else
                    "#2c7bb6", lw=1.6 if seg.stable else 1.1, zorder=3)  # fmt: skip
        for p in row.points:
            colour = "#d7191c" if p.kind == "LP" else "#7b3294"
            ax.plot(abs(p.theta), p.V, "o" if p.kind == "LP" else "s", color=colour, ms=6,
                    zorder=5, mfc=colour if p.converged else "none")  # fmt: skip
            ax.annotate(p.label, (abs(p.theta), p.V), textcoords="offset points",
                        xytext=(5, 4), fontsize=8, color=colour, zorder=6)  # fmt: skip
        ax.set_ylim(0.0, 1.08 * max(float(np.max(V)), 1.0))
    else:
        ax.text(0.5, 0.5, row.message, ha="center", va="center", transform=ax.transAxes,
                fontsize=8, wrap=True)  # fmt: skip
    ax.set_xlim(0.0, math.pi / 2)
    ax.set_title(f"{_SYMBOL[parameter]} = {value:g}{_UNIT[parameter]}"
                 + ("" if row.status == "ok" else f"  [{row.status}]"), fontsize=10)  # fmt: skip
    ax.set_xlabel("θ_l [rad]")
    ax.set_ylabel("V [m/s]")
    ax.grid(True, lw=0.4, alpha=0.5)


def plot_sections(
    sections: Sequence[tuple[float, SteeringStudy]], parameter: str, stem: str | Path,
    title: str = "",
) -> list[Path]:  # fmt: skip
    """One-parameter sections (V against θ_l) at given second-parameter values.

    Each panel has a full-range axis and an inset with a logarithmic θ_l axis (the folds of the
    spec's defaults are at θ_l < 0.02 rad).

    Returns
    -------
    list of Path
        The PNG and SVG files.
    """
    n = max(1, len(sections))
    ncol = 2 if n > 1 else 1
    nrow = math.ceil(n / ncol)
    fig = Figure(figsize=(5.2 * ncol, 3.9 * nrow + 0.9), layout="constrained")
    for k, (value, st) in enumerate(sections):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        _draw_section(ax, st, value, parameter)
        if len(st) and np.any(np.abs(st.theta) > 0):
            ins = ax.inset_axes((0.52, 0.5, 0.45, 0.45))
            th = np.abs(st.theta)
            for seg in st.segments:
                sl = slice(seg.start, min(seg.stop + 1, len(st)))
                ins.plot(np.maximum(th[sl], 1e-5), st.V[sl], "-" if seg.stable else "--",
                         color="k" if seg.stable else "#2c7bb6", lw=1.0)  # fmt: skip
            ins.set_xscale("log")
            ins.set_xlim(1e-4, math.pi / 2)
            ins.tick_params(labelsize=6)
            ins.set_title("log θ_l", fontsize=6)
    ax0 = fig.axes[0] if fig.axes else fig.add_subplot()
    ax0.plot([], [], "k-", lw=1.6, label="stable")
    ax0.plot([], [], "--", color="#2c7bb6", lw=1.1, label="unstable")
    for kind in _KIND_ORDER:
        ax0.fill_between([], [], color=_KIND_COLOURS[kind], label=_LEGEND[kind])
    fig.legend(loc="outside lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(title or f"Steady turns at fixed {_SYMBOL[parameter]}", fontsize=11)
    return _save(fig, Path(stem))


def write_plane_figures(study: PlaneStudy, out: str | Path) -> list[Path]:
    """Figs. 7–11 for every plane of ``study`` into directory ``out``; returns the files."""
    out = Path(out)
    files: list[Path] = []
    for plane in study.planes:
        fig_plane, fig_sec = FIGURE_NAMES[plane.parameter]
        files += plot_plane(plane, out / fig_plane)
        if plane.sections:
            files += plot_sections(plane.sections, plane.parameter, out / fig_sec,
                                   title=f"Sections of the (θ_l, {_SYMBOL[plane.parameter]}) "
                                   f"plane (V0 = {study.V0:g} m/s unless varied)")  # fmt: skip
    return files
