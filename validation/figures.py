"""Figures of the one-parameter steering study in the style of [Y21] (Fig. 4 and Fig. 5).

Fig. 4: the speed V of the steady turns against the steering angle θ_l at V0, stable parts
solid, unstable parts dashed, special points labelled (LP1, HB1, ...), segments labelled
(L1, L2, ...), limit cycles drawn as their V_min/V_max envelope, and the θ_l axis shaded by
what a run can end in there: one stable steady turn, several, a stable limit cycle, or none.
Fig. 5: ground tracks of the three kinds of final motion (fast large circle, slow small circle,
periodic), from reduced-model time runs.

matplotlib's object-oriented API with the Agg canvas only (no pyplot, no global state); every
figure is written as PNG and SVG. Angles in degrees on the axes except θ_l (rad, as the paper).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from reduced_model import GroundModel, TestPoint, TimeSeries, classify
from reduced_model.simulate import simulate, simulate_test_point
from validation.study import (
    NOT_SETTLED,
    OFF_BRANCH,
    AttractorRun,
    CycleFamily,
    SteeringStudy,
)

__all__ = [
    "FinalMotion",
    "final_motion_runs",
    "plot_fig4",
    "plot_fig5",
    "stability_regions",
    "stable_cycle_window",
]

_REGION_COLOURS = {
    "one stable turn": "#cfe8cf",
    "several stable turns": "#bcd3f0",
    "stable limit cycle": "#e4cdef",
    "no stable turn": "#f4d6c6",
}


def _save(fig: Figure, path: Path) -> list[Path]:
    """Write ``path`` with suffix .png and .svg; returns both paths."""
    FigureCanvasAgg(fig)
    out = []
    for suffix in (".png", ".svg"):
        p = path.with_suffix(suffix)
        fig.savefig(p, dpi=130)
        out.append(p)
    return out


def stable_cycle_window(study: SteeringStudy, fam: CycleFamily) -> tuple[float, float] | None:
    """θ_l interval [rad] covered by the stable orbits of a family next to its Hopf point.

    The window is the run of orbits from the Hopf point on that has no trusted-unstable orbit
    (orbits with untrusted multipliers between stable ones are bridged), up to the last
    trusted-stable orbit of that run. When the family starts stable the window is closed at
    the Hopf point's own θ (the first orbit is one continuation step away from it), so that
    the cycle region meets the steady-turn region exactly there. ``None`` if no orbit of that
    run is trusted-stable.
    """
    n_u = np.asarray(fam.n_unstable)
    if n_u.size == 0:
        return None
    bad = np.flatnonzero(n_u > 0)
    run = n_u[: bad[0]] if bad.size else n_u
    ok = np.flatnonzero(run == 0)
    if ok.size == 0:
        return None
    th = fam.theta[: ok[-1] + 1]
    ends = [float(th.min()), float(th.max())]
    if n_u[0] == 0:
        try:
            ends.append(study.point(fam.hopf_label).theta)
        except KeyError:
            pass
    return min(ends), max(ends)


def stability_regions(study: SteeringStudy) -> list[tuple[float, float, str]]:
    """Intervals of θ_l labelled by what is stable there: ``(theta_lo, theta_hi, kind)``.

    ``kind`` is ``"one stable turn"``, ``"several stable turns"``, ``"stable limit cycle"``
    (no stable turn, but θ_l inside :func:`stable_cycle_window` of a computed family) or
    ``"no stable turn"``. Each stable segment is monotone in θ_l (segments end at every fold),
    so the number of stable turns at θ_l is the number of stable segments whose θ range holds
    it. The intervals are contiguous: their ends are the θ ends of the segments (and of the
    stable parts of the cycle families), and each is labelled by its midpoint.
    """
    if len(study) == 0:
        return []
    lo, hi = float(study.theta.min()), float(study.theta.max())
    # segment θ ranges end at the θ of their bounding special points (Segment.theta_range)
    stable_ranges = [s.theta_range for s in study.segments if s.stable]
    cycle_ranges = [r for fam in study.cycles if (r := stable_cycle_window(study, fam))]
    cuts = {lo, hi}
    for a, b in (*stable_ranges, *cycle_ranges):
        cuts.update((min(max(a, lo), hi), min(max(b, lo), hi)))
    edges = sorted(cuts)

    def kind_at(t: float) -> str:
        n = sum(a <= t <= b for a, b in stable_ranges)
        if n >= 2:
            return "several stable turns"
        if n == 1:
            return "one stable turn"
        if any(a <= t <= b for a, b in cycle_ranges):
            return "stable limit cycle"
        return "no stable turn"

    out: list[tuple[float, float, str]] = []
    for a, b in itertools.pairwise(edges):
        if b <= a:
            continue
        k = kind_at(0.5 * (a + b))
        if out and out[-1][2] == k:
            out[-1] = (out[-1][0], b, k)
        else:
            out.append((a, b, k))
    return out


_ATTRACTOR_STYLE = {
    "periodic": ("D", "#7b3294"),
    "liftoff": ("x", "#d7191c"),
    "rollover": ("x", "#67001f"),
    "stopped": ("v", "0.35"),
    NOT_SETTLED: ("o", "0.45"),
    OFF_BRANCH: ("P", "#fdae61"),
}
_SEGMENT_COLOURS = ("#1a9641", "#2c7bb6", "#a6611a", "#018571", "#5e3c99", "#e66101")


def _attractor_style(kind: str) -> tuple[str, str]:
    if kind in _ATTRACTOR_STYLE:
        return _ATTRACTOR_STYLE[kind]
    if kind.startswith("L") and kind[1:].isdigit():
        return "o", _SEGMENT_COLOURS[(int(kind[1:]) - 1) % len(_SEGMENT_COLOURS)]
    return "*", "k"


def plot_fig4(
    study: SteeringStudy,
    path: str | Path,
    theta_max: float | None = None,
    log_theta: bool = False,
    attractors: Sequence[AttractorRun] = (),
) -> list[Path]:
    """Fig. 4: V against θ_l at V0 with stability, special points, cycles and regions.

    The θ_l axis is shaded by :func:`stability_regions`. When ``attractors`` (from
    :func:`validation.study.attractor_map`) are given, each manoeuvre is drawn as a marker at
    its start (θ_l, V_init), coloured by where it ended (a segment label such as L1, a limit
    cycle, or a failure such as a wheel lift-off), joined by a thin line to its final speed
    (solid when the run settled, dotted and with a hollow grey marker when it had not settled
    by its last time: :data:`~validation.study.NOT_SETTLED` runs are never given a segment).

    Parameters
    ----------
    study : SteeringStudy
        The one-parameter study.
    path : path-like
        Output file (its suffix is replaced by .png and .svg).
    theta_max : float, optional
        Right end of the θ_l axis [rad] (default: the end of the branch).
    log_theta : bool
        Logarithmic θ_l axis (the folds of the spec's defaults sit at θ_l < 0.01 rad).

    Returns
    -------
    list of Path
        The PNG and SVG files.
    """
    fig = Figure(figsize=(11.5, 6.0), layout="constrained")
    windows = [w for fam in study.cycles if (w := stable_cycle_window(study, fam))]
    zax = None
    if windows and len(study):
        # a zoom on the stable cycle window (narrow in θ, at low speed) below the legend
        gs = fig.add_gridspec(2, 2, width_ratios=(2.3, 1.0), height_ratios=(1.25, 1.0))
        ax = fig.add_subplot(gs[:, 0])
        lax = fig.add_subplot(gs[0, 1])
        lax.set_axis_off()
        zax = fig.add_subplot(gs[1, 1])
    else:
        ax = fig.add_subplot()
        lax = None
    if len(study) == 0:
        ax.text(0.5, 0.5, "no branch: " + study.stage("trim").message, ha="center",
                transform=ax.transAxes, wrap=True)  # fmt: skip
        return _save(fig, Path(path))
    th, V = study.theta, study.V
    regions = stability_regions(study)
    for lo, hi, kind in regions:
        ax.axvspan(lo, hi, color=_REGION_COLOURS[kind], alpha=0.6, lw=0, zorder=0)
    seg_labels: list[tuple[str, np.ndarray, np.ndarray]] = []
    point_labels: list[tuple[str, float, float, str]] = []
    obstacles: list[np.ndarray] = [np.column_stack([th, V])]
    for seg in study.segments:
        sl = slice(seg.start, min(seg.stop + 1, len(study)))
        ax.plot(th[sl], V[sl], "k-" if seg.stable else "k--", lw=1.6 if seg.stable else 1.1,
                zorder=3)  # fmt: skip
        seg_labels.append((seg.label, th[sl], V[sl]))
    for fam in study.cycles:
        if len(fam) == 0:
            continue
        unstable = fam.stability_known & ~fam.stable
        unknown = ~fam.stability_known
        # the band between V_min and V_max, so the (narrow in θ) family stays visible
        ax.fill_between(fam.theta, fam.V_min, fam.V_max, color="#7b3294", alpha=0.25, lw=0,
                        zorder=2)  # fmt: skip
        for ys in (fam.V_min, fam.V_max):
            obstacles.append(np.column_stack([fam.theta, ys]))
            ax.plot(fam.theta, ys, "-", color="#7b3294", lw=1.0, zorder=2)
            ax.scatter(fam.theta[fam.stable], ys[fam.stable], s=6, color="#7b3294", zorder=2)
            ax.scatter(fam.theta[unknown], ys[unknown], s=6, marker="x", color="0.5", zorder=2)
            ax.scatter(fam.theta[unstable], ys[unstable], s=6, facecolors="none",
                       edgecolors="#7b3294", zorder=2)  # fmt: skip
    marker = {"LP": ("o", "#d7191c"), "HB": ("s", "#2c7bb6"), "BP": ("^", "#1a9641")}
    for sp in study.special_points:
        m, c = marker.get(sp.kind, ("x", "k"))
        ax.plot(sp.theta, sp.V, m, color=c, ms=7, zorder=6, mfc=c if sp.converged else "none")
        # the plot carries the short label; a Hopf point's classification goes to the legend
        # (a long label next to the point collides with its neighbours LP3/LP4/L4)
        point_labels.append((sp.label, sp.theta, sp.V, c))
        if sp.kind == "HB":
            ax.plot([], [], m, color=c, ms=7,
                    label=f"{sp.label}: {sp.mode} mode, {sp.criticality}"
                    + (f" (l1 = {sp.l1:.3g})" if np.isfinite(sp.l1) else ""))  # fmt: skip
    seen: set[str] = set()
    for run in attractors:
        m, c = _attractor_style(run.attractor)
        # a run that settled is joined to its end by a thin solid line; one still moving at
        # its last time (its own class, never a segment) by a dotted line to where it was
        moving = run.attractor == NOT_SETTLED
        ax.plot([run.theta, run.theta], [run.V_init, run.V_final], ":" if moving else "-",
                color=c, lw=0.8, zorder=4)  # fmt: skip
        obstacles.append(
            np.column_stack([np.full(40, run.theta), np.linspace(run.V_init, run.V_final, 40)])
        )
        what = (f"not settled by t = {run.t_final:.0f} s" if moving and np.isfinite(run.t_final)
                else run.attractor)  # fmt: skip
        ax.plot(
            run.theta,
            run.V_init,
            m,
            color=c,
            ms=8,
            mew=2,
            mfc="none" if moving else c,
            zorder=8,
            label=None if run.attractor in seen else f"start at V_init → {what}",
        )
        ax.plot(run.theta, run.V_final, ".", color=c, ms=5, zorder=8)  # fmt: skip
        seen.add(run.attractor)
    # legend entries for the conventions
    ax.plot([], [], "k-", lw=1.6, label="stable steady turn")
    ax.plot([], [], "k--", lw=1.1, label="unstable steady turn")
    if any(len(f) for f in study.cycles):
        cyc_label = "limit cycle V min/max\n(• stable, ○ unstable, × untrusted multipliers)"
        ax.plot([], [], "-", color="#7b3294", label=cyc_label)
    present = {kind for _, _, kind in regions}
    for kind, colour in _REGION_COLOURS.items():
        if kind in present:
            ax.fill_between([], [], color=colour, alpha=0.6, label=f"θ_l with {kind}")
    if log_theta:
        ax.set_xscale("log")
        ax.set_xlim(max(th[th > 0].min(), 1e-5), theta_max or th.max())
    else:
        ax.set_xlim(0.0, theta_max or th.max())
    ax.set_ylim(0.0, 1.08 * max(study.V0, V.max()))
    ax.set_xlabel("nose-wheel steering angle θ_l [rad]")
    ax.set_ylabel("steering velocity V = √(u² + v²) [m/s]")
    title = f"Steady turns at V0 = {study.V0:g} m/s (F_t = {study.thrust / 1e3:.3f} kN)"
    bad = [s for s in study.stages if s.status in ("partial", "failed")]
    if bad:
        title += f"  [{bad[0].name}: {bad[0].status}]"
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.4, alpha=0.5)
    if lax is not None:
        lax.legend(*ax.get_legend_handles_labels(), loc="upper left", fontsize=7.5,
                   framealpha=0.9, borderaxespad=0.0)  # fmt: skip
    else:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, framealpha=0.9)
    if zax is not None:
        _draw_zoom(zax, study, regions, windows[0])
    _place_labels(fig, ax, point_labels, seg_labels, obstacles)
    return _save(fig, Path(path))


def _draw_zoom(zax: Any, study: SteeringStudy, regions: list, window: tuple[float, float]) -> None:
    """The stable cycle window of Fig. 4 enlarged: regions, branch, cycle band, points."""
    lo, hi = window
    w = max(hi - lo, 1e-4)
    t0, t1 = lo - 0.3 * w, hi + 0.3 * w
    for a, b, kind in regions:
        zax.axvspan(a, b, color=_REGION_COLOURS[kind], alpha=0.6, lw=0, zorder=0)
    th, V = study.theta, study.V
    vis = (th >= t0) & (th <= t1)
    for seg in study.segments:
        sl = slice(seg.start, min(seg.stop + 1, len(study)))
        zax.plot(th[sl], V[sl], "k-" if seg.stable else "k--", lw=1.4 if seg.stable else 1.0,
                 zorder=3)  # fmt: skip
    v_lo, v_hi = [], []
    for fam in study.cycles:
        if len(fam) == 0:
            continue
        zax.fill_between(fam.theta, fam.V_min, fam.V_max, color="#7b3294", alpha=0.25, lw=0,
                         zorder=2)  # fmt: skip
        for ys in (fam.V_min, fam.V_max):
            zax.plot(fam.theta, ys, "-", color="#7b3294", lw=1.0, zorder=2)
        sel = (fam.theta >= t0) & (fam.theta <= t1)
        if sel.any():
            v_lo.append(float(fam.V_min[sel].min()))
            v_hi.append(float(fam.V_max[sel].max()))
    if vis.any():
        v_lo.append(float(V[vis].min()))
        v_hi.append(float(V[vis].max()))
    marker = {"LP": ("o", "#d7191c"), "HB": ("s", "#2c7bb6"), "BP": ("^", "#1a9641")}
    for sp in study.special_points:
        if t0 <= sp.theta <= t1:
            m, c = marker.get(sp.kind, ("x", "k"))
            zax.plot(sp.theta, sp.V, m, color=c, ms=6, zorder=6)
            zax.annotate(sp.label, (sp.theta, sp.V), textcoords="offset points", xytext=(5, 5),
                         fontsize=8, color=c, zorder=7)  # fmt: skip
    zax.set_xlim(t0, t1)
    if v_lo:
        span = max(max(v_hi) - min(v_lo), 0.5)
        zax.set_ylim(max(min(v_lo) - 0.25 * span, 0.0), max(v_hi) + 0.25 * span)
    zax.set_xlabel("θ_l [rad]", fontsize=8)
    zax.set_ylabel("V [m/s]", fontsize=8)
    zax.tick_params(labelsize=7)
    zax.grid(True, lw=0.4, alpha=0.5)
    zax.set_title("zoom: stable limit-cycle window (V min..max band)", fontsize=8)


# candidate label offsets [points] from the anchor, tried in this order (first wins ties)
_OFFSETS = (
    (7, -12),
    (7, 5),
    (-7, 5),
    (-7, -12),
    (10, -24),
    (10, 16),
    (-10, 16),
    (-10, -24),
    (16, -4),
    (-16, -4),
    (0, 26),
    (0, -34),
    (24, 26),
    (24, -34),
    (-24, 26),
    (-24, -34),
)


def _overlap(a: Any, b: Any) -> float:
    """Overlap area of two display-space boxes [px²]."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return w * h if w > 0 and h > 0 else 0.0


def _place_labels(
    fig: Figure,
    ax: Any,
    points: Sequence[tuple[str, float, float, str]],
    segments: Sequence[tuple[str, np.ndarray, np.ndarray]],
    obstacles: Sequence[np.ndarray],
) -> None:
    """Annotate special points and segments without overlaps (greedy, in display space).

    The figure is drawn once so that the (constrained) layout fixes the transforms. Each label
    then takes the first of :data:`_OFFSETS` with the least cost: overlap with the labels
    already placed (heavily), data points of the curves, cycles and runs under the text
    (``obstacles``, in data coordinates), special-point markers, and leaving the axes. Special
    points are placed first (they anchor at the point); a segment label anchors at the middle
    (in display arc length) of its visible part, or is left out if the segment is not visible.
    """
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    tr = ax.transData.transform
    frame = ax.get_window_extent(renderer)
    obs = [tr(o[np.all(np.isfinite(o), axis=1)]) for o in obstacles if len(o)]
    cloud = np.vstack(obs) if obs else np.empty((0, 2))
    markers = tr(np.array([[x, y] for _, x, y, _ in points])) if points else np.empty((0, 2))
    items: list[tuple[str, float, float, str, int]] = [(t, x, y, c, 9) for t, x, y, c in points]
    for label, x, y in segments:
        xy = tr(np.column_stack([x, y]))
        inside = (
            (xy[:, 0] >= frame.x0) & (xy[:, 0] <= frame.x1)
            & (xy[:, 1] >= frame.y0) & (xy[:, 1] <= frame.y1)
        )  # fmt: skip
        if not inside.any():
            continue
        xy_in = xy[inside]
        arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy_in, axis=0).T))])
        j = int(np.searchsorted(arc, 0.5 * arc[-1]))
        idx = np.flatnonzero(inside)[min(j, inside.sum() - 1)]
        items.append((label, float(x[idx]), float(y[idx]), "0.2", 9))
    placed: list[Any] = []
    for i, (text, x, y, colour, size) in enumerate(items):
        ann = ax.annotate(text, (x, y), textcoords="offset points", xytext=(0, 0),
                          fontsize=size, color=colour, zorder=7)  # fmt: skip
        best: tuple[float, tuple[int, int], str] | None = None
        for dx, dy in _OFFSETS:
            ann.set_position((dx, dy))
            ann.set_horizontalalignment("left" if dx >= 0 else "right")
            bb = ann.get_window_extent(renderer)
            cost = 50.0 * sum(_overlap(bb, other) for other in placed)
            pad = bb.expanded(1.0, 1.0)
            if len(cloud):
                hit = ((cloud[:, 0] >= pad.x0) & (cloud[:, 0] <= pad.x1)
                       & (cloud[:, 1] >= pad.y0) & (cloud[:, 1] <= pad.y1))  # fmt: skip
                cost += 20.0 * float(hit.sum())
            if len(markers):
                near = (
                    (markers[:, 0] >= pad.x0 - 5)
                    & (markers[:, 0] <= pad.x1 + 5)
                    & (markers[:, 1] >= pad.y0 - 5)
                    & (markers[:, 1] <= pad.y1 + 5)
                )
                if i < len(markers):
                    near[i] = False  # its own marker: every offset is next to it
                cost += 2000.0 * float(near.sum())
            outside = bb.width * bb.height - _overlap(bb, frame)
            cost += 50.0 * outside
            if best is None or cost < best[0]:
                best = (cost, (dx, dy), "left" if dx >= 0 else "right")
        assert best is not None
        ann.set_position(best[1])
        ann.set_horizontalalignment(best[2])
        if abs(best[1][0]) + abs(best[1][1]) > 25:  # far from its anchor: a leader line
            ann.remove()
            ann = ax.annotate(text, (x, y), textcoords="offset points", xytext=best[1],
                              ha=best[2], fontsize=size, color=colour, zorder=7,
                              arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.6,
                                          "shrinkA": 0, "shrinkB": 4})  # fmt: skip
        placed.append(ann.get_window_extent(renderer))


@dataclass(frozen=True)
class FinalMotion:
    """One Fig. 5 run: the kind of final motion it illustrates, how it started, its result.

    ``test_point`` is the straight-run-and-step manoeuvre, or ``None`` for a run started on a
    computed orbit (the fallback when no tried turn-in reaches the cycle; ``start`` says
    which); ``theta`` is the steering angle held [rad]; ``final_window`` the time interval [s]
    the classifier found settled (NaN when it did not settle).
    """

    kind: str
    theta: float
    start: str
    test_point: TestPoint | None
    run: TimeSeries
    outcome_kind: str
    outcome_message: str
    turn_radius: float
    final_window: tuple[float, float] = (float("nan"), float("nan"))


def _turn_in(
    study: SteeringStudy, kind: str, theta: float, V_init: float, t_end: float, t_step: float,
    window: float,
) -> FinalMotion:  # fmt: skip
    """A straight run at ``V_init`` steered to ``theta``, stopped once settled for ``window``."""
    tp = TestPoint(V0=study.V0, V_init=V_init, steer_angle=theta, t_step=t_step)
    ts = simulate_test_point(study.params, tp, t_end=t_end, sample_period=0.1,
                             stop_when_settled=True, settle_window=window)  # fmt: skip
    oc = classify(ts, window=min(window, max(ts.duration - t_step, 1e-3)))
    start = f"straight run at {V_init:.3g} m/s, step to {theta:.4g} rad at {t_step:g} s"
    fw = oc.window if oc.settled else (float("nan"), float("nan"))
    return FinalMotion(kind, theta, start, tp, ts, str(oc.kind), oc.message, oc.turn_radius,
                       (float(fw[0]), float(fw[1])))  # fmt: skip


def final_motion_runs(
    study: SteeringStudy, t_end: float = 1500.0, t_step: float = 2.0
) -> list[FinalMotion]:
    """Reduced-model runs for Fig. 5: one per kind of final motion the study predicts.

    Every run is a turn-in (straight run, steering step at ``t_step``), stopped as soon as it
    has settled, at the latest at ``t_end`` [s]:

    * ``fast large circle``: the fastest stable segment; straight run at V0, steering step to
      40 % of its θ range (nearer its fold the turn converges very slowly: a real eigenvalue
      tends to 0 there).
    * ``slow small circle``: the slowest stable segment (if different); straight run at 1.05 ×
      the segment's speed at the middle of its θ range, step to that θ.
    * ``periodic``: θ in the middle of the first family's :func:`stable_cycle_window`; the
      straight-run speed is the first of 1.5 × and 1.2 × the orbit's V_max and V0 from which
      the run is classified periodic (a near speed keeps the step small: a large step at high
      speed can lift the inner main wheel). If none is, the run starts on the computed orbit
      nearest that θ instead, and says so.

    Kinds the study does not have are left out.
    """
    stable = [s for s in study.segments if s.stable]
    runs: list[FinalMotion] = []
    picks: list[tuple[str, float, float]] = []
    if stable:
        fast = max(stable, key=lambda s: s.V_range[1])
        th_fast = fast.theta_range[0] + 0.4 * (fast.theta_range[1] - fast.theta_range[0])
        picks.append(("fast large circle", th_fast, study.V0))
        slow = min(stable, key=lambda s: s.V_range[1])
        if slow is not fast:
            th_mid = 0.5 * (slow.theta_range[0] + slow.theta_range[1])
            j = slow.start + int(np.argmin(np.abs(study.theta[slow.start : slow.stop] - th_mid)))
            picks.append(("slow small circle", float(study.theta[j]), float(study.V[j]) * 1.05))
    window = min(60.0, 0.3 * t_end)
    for kind, theta, V_init in picks:
        runs.append(_turn_in(study, kind, theta, V_init, t_end, t_step, window))
    for fam in study.cycles:
        win = stable_cycle_window(study, fam)
        if win is None or fam.branch is None:
            continue
        theta = 0.5 * (win[0] + win[1])
        k = int(np.argmin(np.abs(fam.theta - theta) + 1e3 * ~fam.stable))
        T = float(fam.period[k])
        w = max(window, 5.0 * T)
        V_top = float(fam.V_max[k])
        for V_init in dict.fromkeys((round(1.5 * V_top, 1), round(1.2 * V_top, 1), study.V0)):
            fm = _turn_in(study, "periodic", theta, float(V_init), t_end, t_step, w)
            if fm.outcome_kind == "periodic":
                runs.append(fm)
                break
        else:
            # no turn-in reached the cycle: show the orbit itself, labelled as such
            theta = float(fam.theta[k])
            _, X = fam.branch.orbit(k, 2)
            ts = simulate(GroundModel(study.params), X[0], t_end, steer=theta, sample_period=0.1)
            oc = classify(ts, window=w)
            start = f"on orbit {k} of the {fam.hopf_label} family (period {T:.3g} s)"
            fw = oc.window if oc.settled else (float("nan"), float("nan"))
            runs.append(
                FinalMotion("periodic", theta, start, None, ts, str(oc.kind), oc.message,
                            oc.turn_radius, (float(fw[0]), float(fw[1])))
            )  # fmt: skip
        break
    return runs


def plot_fig5(runs: Sequence[FinalMotion], path: str | Path) -> list[Path]:
    """Fig. 5: ground tracks of the final motions, one panel per run (equal axes).

    Each panel shows the track X–Y (Y to the right, drawn downward as seen from above): light
    the transient, dark the final motion (the window the classifier found settled, or the last
    100 s of a run that did not settle), the start (dot) and the end (square), with the kind,
    the start and the classified final motion; a legend names the two parts.
    """
    n = max(len(runs), 1)
    fig = Figure(figsize=(4.2 * n, 4.6), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    for ax, fm in zip(axes, runs, strict=False):
        ts = fm.run
        # the whole track light, the final (settled) motion dark
        t_fin = fm.final_window[0] if np.isfinite(fm.final_window[0]) else ts.t[-1] - 100.0
        late = ts.t >= t_fin
        ax.plot(ts.X, ts.Y, lw=0.7, color="#9ecae1", label="transient (whole run)")
        ax.plot(ts.X[late], ts.Y[late], lw=1.4, color="#08519c",
                label=f"final motion (last {ts.t[-1] - t_fin:.0f} s)")  # fmt: skip
        ax.plot(ts.X[0], ts.Y[0], "o", color="k", ms=5, label="start")
        ax.plot(ts.X[-1], ts.Y[-1], "s", color="#d7191c", ms=5, label="end")
        ax.legend(loc="best", fontsize=7, framealpha=0.85)
        ax.set_aspect("equal", adjustable="datalim")
        ax.invert_yaxis()
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.set_xlabel("X [m]")
        ax.set_ylabel("Y [m]")
        how = (
            f"V_init = {fm.test_point.V_init:.3g} m/s, step at {fm.test_point.t_step:g} s"
            if fm.test_point is not None
            else "started on the computed orbit (no turn-in reached it)"
        )
        ax.set_title(
            f"{fm.kind}: θ_l = {fm.theta:.4g} rad\n{how}\n"
            f"final: {fm.outcome_kind}, V = {ts.final('V'):.3g} m/s, R ≈ {fm.turn_radius:.3g} m",
            fontsize=8,
        )
    if not runs:
        axes[0].text(0.5, 0.5, "no stable final motion", ha="center", transform=axes[0].transAxes)
    return _save(fig, Path(path))
