"""Write the A–H validation: report.html (self-contained), report.md, agreement.csv/json, figures.

Figures (matplotlib object API, Agg canvas, PNG and SVG):

* ``fig4_points``: the steady-turn branch at V0 (stable solid, unstable dashed, special points,
  cycle envelopes, θ_l shaded by what is stable there) with the points A–H at their start
  (θ_l, V_init) and arrows to where the multibody run ended (its final mean speed; the reduced
  run's end as a small mark); a second panel with a logarithmic θ_l axis for small angles.
* ``point_<name>``: V, β [deg], r against time, the reduced and multibody runs overlaid, the
  predicted value (or cycle extremes) as horizontal lines.
* ``tracks``: the ground tracks of every point, reduced and multibody overlaid ([Y21] Fig. 5).

Angles in degrees in tables and plots (radians for θ_l, as the paper).
"""

from __future__ import annotations

import base64
import csv
import html
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ._io import json_ready, write_json
from .figures import _place_labels
from .harness import Check, PointResult, ValidationResult

__all__ = ["write_report"]

_RED, _MB, _PRED = "#2c7bb6", "#d7191c", "0.25"


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    for suffix in (".png", ".svg"):
        fig.savefig(path.with_suffix(suffix), dpi=110)
    return path.with_suffix(".png")


def _final_V(r: PointResult, which: str) -> float:
    o = r.reduced if which == "reduced" else r.multibody
    ts = r.reduced_run if which == "reduced" else r.multibody_run
    if o is not None and o.mean.get("V") is not None and math.isfinite(o.mean.get("V", math.nan)):
        return float(o.mean["V"])
    if ts is not None and len(ts) > 1:
        return float(ts.channel("V")[-1])
    return math.nan


def plot_diagram(result: ValidationResult, path: Path) -> Path:
    """Fig. 4 with the points A–H and arrows to where their runs ended."""
    study = result.study
    fig = Figure(figsize=(13.0, 5.4), layout="constrained")
    axes = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1.0]})
    try:
        from .figures import _REGION_COLOURS, stability_regions

        regions = stability_regions(study)
    except Exception:  # the shading is decoration; the figure stands without it
        regions, _REGION_COLOURS = [], {}
    th, V = np.asarray(study.theta), np.asarray(study.V)
    for k, ax in enumerate(axes):
        # Labels of special points and segments are placed after the axes are final, by the
        # same overlap-avoiding placement as the study's Fig. 4 (figures._place_labels).
        point_labels: list[tuple[str, float, float, str]] = []
        seg_labels: list[tuple[str, np.ndarray, np.ndarray]] = []
        obstacles: list[np.ndarray] = [np.column_stack([th, V])]
        for lo, hi, kind in regions:
            ax.axvspan(
                max(lo, 1e-6) if k else lo,
                hi,
                color=_REGION_COLOURS.get(kind, "0.9"),
                alpha=0.5,
                lw=0,
                zorder=0,
            )
        for seg in study.segments:
            sl = slice(seg.start, min(seg.stop + 1, len(th)))
            ax.plot(
                th[sl],
                V[sl],
                "k-" if seg.stable else "k--",
                lw=1.5 if seg.stable else 1.0,
                zorder=3,
            )
            seg_labels.append((seg.label, th[sl], V[sl]))
        for fam in study.cycles:
            if len(fam):
                for ys in (fam.V_min, fam.V_max):
                    ax.plot(fam.theta, ys, "-", color="#7b3294", lw=1.0, zorder=2)
                    obstacles.append(np.column_stack([fam.theta, ys]))
        for sp in study.special_points:
            ax.plot(
                sp.theta,
                sp.V,
                "o" if sp.kind == "LP" else "s",
                ms=6,
                zorder=6,
                color="#d7191c" if sp.kind == "LP" else "#2c7bb6",
            )
            point_labels.append((sp.label, float(sp.theta), float(sp.V), "k"))
        for r in result.results:
            p = r.point
            x0 = p.steer_angle if (k == 0 or p.steer_angle > 0) else math.nan
            ok = r.passed
            colour = "#1a9641" if ok else "#d7191c"
            ax.plot(x0, p.V_init, "o", ms=6, mfc="#ffd92f", mec="k", zorder=9)
            obstacles.append(np.array([[x0, p.V_init]]))
            ax.annotate(
                p.name,
                (x0, p.V_init),
                xytext=(-11, 4),
                textcoords="offset points",
                fontsize=10,
                weight="bold",
                zorder=10,
            )
            vm, vr = _final_V(r, "multibody"), _final_V(r, "reduced")
            if math.isfinite(vr):
                ax.plot(x0, vr, "_", ms=16, mew=2, color=_RED, zorder=9)
            if math.isfinite(vm):
                # A visible arrow even when the run ends close to where it started: drawn from
                # the start to the end, with the end marked as a star.
                ax.annotate(
                    "",
                    xy=(x0, vm),
                    xytext=(x0, p.V_init),
                    zorder=8,
                    arrowprops={
                        "arrowstyle": "-|>",
                        "color": colour,
                        "lw": 1.6,
                        "shrinkA": 3,
                        "shrinkB": 0,
                        "mutation_scale": 12,
                    },
                )
                ax.plot(x0, vm, "*", ms=9, color=colour, mec="k", mew=0.5, zorder=10)
        if k == 1:
            pos = th[th > 0]
            ax.set_xscale("log")
            if pos.size:
                ax.set_xlim(max(pos.min(), 1e-4), th.max())
            ax.set_title("logarithmic θ_l axis", fontsize=9)
        else:
            ax.set_xlim(0.0, th.max() if th.size else 1.6)
            ax.set_title(
                f"Steady turns at V0 = {study.V0:g} m/s with the test points: ● start "
                "(θ_l, V_init), ★ multibody end (green agrees, red not), bar: reduced end",
                fontsize=9,
            )
        ax.set_ylim(0.0, 1.08 * max(float(study.V0), float(V.max()) if V.size else 1.0))
        ax.set_xlabel("nose-wheel steering angle θ_l [rad]")
        ax.set_ylabel("V [m/s]")
        ax.grid(True, lw=0.4, alpha=0.5)
        _place_labels(fig, ax, point_labels, seg_labels, obstacles)
    return _save(fig, path)


def plot_point(r: PointResult, path: Path) -> Path:
    """V, β, r against time: reduced and multibody overlaid, prediction as lines."""
    fig = Figure(figsize=(9.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    pred = r.point.prediction
    chans = (("V", "V [m/s]", 1.0), ("beta", "β [deg]", 180.0 / math.pi), ("r", "r [rad/s]", 1.0))
    for ax, (c, label, scale) in zip(axes, chans, strict=True):
        for ts, colour, name in (
            (r.reduced_run, _RED, "reduced"),
            (r.multibody_run, _MB, "multibody"),
        ):
            if ts is not None and len(ts) > 1:
                ax.plot(
                    ts.t,
                    np.asarray(ts.channel(c)) * scale,
                    "-",
                    color=colour,
                    lw=1.0,
                    label=f"{name} ({ts.status.label})",
                    alpha=0.85,
                )
        if pred is not None:
            if pred.kind == "steady":
                ax.axhline(
                    pred.values[c] * scale,
                    color=_PRED,
                    ls="--",
                    lw=1.0,
                    label="predicted (continuation)",
                )
            else:
                for ext in ("min", "max"):
                    ax.axhline(
                        pred.values[f"{c}_{ext}"] * scale,
                        color=_PRED,
                        ls="--",
                        lw=1.0,
                        label="predicted cycle min/max" if ext == "min" else None,
                    )
        ax.set_ylabel(label)
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t [s]")
    p = r.point
    fig.suptitle(
        f"Point {p.name}: θ_l = {p.steer_angle:.5g} rad, V_init = {p.V_init:.4g} m/s, "
        f"V0 = {p.V0:g} m/s — {'agrees' if r.passed else 'does NOT agree: ' + _why(r)}",
        fontsize=10,
    )
    return _save(fig, path)


def plot_tracks(results: Sequence[PointResult], path: Path) -> Path:
    """Ground tracks of every point, reduced (solid) and multibody (dashed), [Y21] Fig. 5."""
    n = len(results)
    cols = min(4, max(1, n))
    rows = max(1, math.ceil(n / cols))
    fig = Figure(figsize=(3.4 * cols, 3.3 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, r in zip(axes, results, strict=False):
        for ts, colour, ls in ((r.reduced_run, _RED, "-"), (r.multibody_run, _MB, "--")):
            if ts is not None and len(ts) > 1:
                ax.plot(ts.channel("Y") / 1e3, ts.channel("X") / 1e3, ls, color=colour, lw=0.9)
        ax.set_aspect("equal", adjustable="datalim")
        p = r.point
        ax.set_title(f"{p.name}: θ_l = {p.steer_angle:.4g}, V_init = {p.V_init:.3g}", fontsize=8)
        ax.set_xlabel("Y [km]", fontsize=8)
        ax.set_ylabel("X [km]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3, alpha=0.5)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle("Ground tracks (blue: reduced model, red dashed: multibody)", fontsize=10)
    return _save(fig, path)


def _why(r: PointResult) -> str:
    if r.status != "ok":
        return r.reason
    bad = [c.name for c in r.checks if not c.passed]
    return "failed " + ", ".join(bad) if bad else "no checks"


def _fmt(v: Any, unit: str = "") -> str:
    if isinstance(v, str):
        return v
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    if unit == "rad":
        return f"{math.degrees(v):.4g}°"
    return f"{v:.6g}"


def _check_rows(result: ValidationResult) -> list[dict[str, Any]]:
    rows = []
    for r in result.results:
        p = r.point
        base = {
            "point": p.name,
            "theta": p.steer_angle,
            "V_init": p.V_init,
            "V0": p.V0,
            "status": r.status,
            "reason": r.reason,
        }
        if not r.checks:
            rows.append(
                base
                | {
                    "check": "",
                    "predicted": "",
                    "reduced": "",
                    "multibody": "",
                    "tolerance": "",
                    "unit": "",
                    "scaled_error": "",
                    "passed": False,
                }
            )
        for c in r.checks:
            rows.append(base | _check_cells(c))
    for c in result.mode_summary:
        rows.append(
            {"point": "*", "theta": "", "V_init": "", "V0": "", "status": "ok", "reason": ""}
            | _check_cells(c)
        )
    return rows


def _check_cells(c: Check) -> dict[str, Any]:
    return {
        "check": c.name,
        "predicted": c.predicted,
        "reduced": c.reduced,
        "multibody": c.multibody,
        "tolerance": c.tolerance,
        "unit": c.unit,
        "scaled_error": c.scaled_error,
        "passed": c.passed,
    }


def write_csv(result: ValidationResult, path: Path) -> Path:
    """agreement.csv: one row per check (a failed point without checks: one row, its reason)."""
    rows = _check_rows(result)
    keys = [
        "point",
        "theta",
        "V_init",
        "V0",
        "status",
        "reason",
        "check",
        "predicted",
        "reduced",
        "multibody",
        "tolerance",
        "unit",
        "scaled_error",
        "passed",
    ]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for row in rows:
            w.writerow({k: _csv_cell(row.get(k, "")) for k in keys})
    return path


def _csv_cell(v: Any) -> Any:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else f"{v:.10g}"
    return v


def _study_summary(study: Any) -> dict[str, Any]:
    return {
        "V0": float(study.V0),
        "thrust": float(study.thrust),
        "special_points": [
            {
                "label": s.label,
                "kind": s.kind,
                "theta": s.theta,
                "V": s.V,
                "l1": s.l1,
                "mode": s.mode,
            }
            for s in study.special_points
        ],
        "segments": [
            {
                "label": s.label,
                "stable": s.stable,
                "theta_range": list(s.theta_range),
                "V_range": list(s.V_range),
            }
            for s in study.segments
        ],
        "stages": [s.to_dict() for s in study.stages],
    }


def _markdown(result: ValidationResult, figures: dict[str, Path], rel: Path) -> str:
    L: list[str] = []
    verdict = "ALL CHECKS PASS" if result.passed else "SOME CHECKS FAIL"
    L.append("# uavbif validation: predicted attractors against time runs\n")
    L.append(
        f"**{verdict}** — {sum(r.passed for r in result.results)} of "
        f"{len(result.results)} points agree.\n"
    )
    st = result.study
    L.append(
        f"Diagram at V0 = {st.V0:g} m/s (thrust {st.thrust:.6g} N): "
        + ", ".join(
            f"{s.label} θ_l = {s.theta:.5g} rad, V = {s.V:.4g} m/s" for s in st.special_points
        )
        + ".\n"
    )
    for n in result.notes:
        L.append(f"- note: {n}")
    L.append(
        "\nEach run starts straight at V_init (thrust trimmed at V0), steps the steering at "
        "t = 2 s and stops once settled. A run is steady when V, β and r vary (spread and "
        "linear drift) by less than 2e-4 of their value over the last max(50 s, τ/2), τ being "
        "the slowest time constant of the predicted turn (the mean is then within a tenth of "
        "the speed tolerance of the limit); periodic when its last cycles repeat. The "
        "multibody run may run to the larger of 1.25 × the reduced run's length + 30 s and "
        "that length + 4 τ (it closes the gap to its own turn at the slow rate).\n"
    )
    L.append("\n## Points\n")
    L.append(
        "| point | θ_l [rad] | V_init [m/s] | predicted | reduced run | multibody run | agrees |"
    )
    L.append("|---|---|---|---|---|---|---|")
    for r in result.results:
        p = r.point
        pred = "none" if p.prediction is None else _pred_text(p.prediction)
        L.append(
            f"| {p.name} | {p.steer_angle:.5g} | {p.V_init:.4g} | {pred} | "
            f"{_out_text(r.reduced, r.reduced_run)} | "
            f"{_out_text(r.multibody, r.multibody_run)} | "
            f"{'yes' if r.passed else 'NO: ' + _why(r)} |"
        )
    L.append("\n## Checks\n")
    L.append(
        "| point | check | predicted | reduced | multibody | tolerance | scaled error | passed |"
    )
    L.append("|---|---|---|---|---|---|---|---|")
    for row in _check_rows(result):
        unit = row.get("unit", "")
        tol = row["tolerance"]
        tol_s = _fmt(tol, unit) + ("" if unit in ("rad", "") else f" {unit}") if tol != "" else ""
        L.append(
            f"| {row['point']} | {row['check'] or row['reason']} | "
            f"{_fmt(row['predicted'], unit)} | {_fmt(row['reduced'], unit)} | "
            f"{_fmt(row['multibody'], unit)} | {tol_s} | "
            f"{_fmt(row['scaled_error']) if row['scaled_error'] != '' else ''} | "
            f"{'yes' if row['passed'] else 'NO'} |"
        )
    L.append("\n## Timings\n")
    for k, v in result.timings.items():
        L.append(f"- {k}: {v:.1f} s")
    L.append("\n## Figures\n")
    for name, pth in figures.items():
        L.append(f"![{name}]({pth.relative_to(rel).as_posix()})\n")
    return "\n".join(L) + "\n"


def _pred_text(pr: Any) -> str:
    v = pr.values
    if pr.kind == "steady":
        return (
            f"steady {pr.region}: V = {v['V']:.5g} m/s, r = {v['r']:.5g} rad/s, "
            f"β = {math.degrees(v['beta']):.4g}°"
        )
    return (
        f"cycle {pr.region}: V {v['V_min']:.4g}–{v['V_max']:.4g} m/s, β "
        f"{math.degrees(v['beta_min']):.4g}–{math.degrees(v['beta_max']):.4g}°, "
        f"T = {v['period']:.4g} s"
    )


def _out_text(o: Any, ts: Any) -> str:
    if o is None:
        return "not run"
    t_end = f" (t = {ts.t[-1]:.0f} s)" if ts is not None and len(ts) else ""
    if str(o.kind) == "steady":
        return (
            f"steady V = {o.mean['V']:.5g}, r = {o.mean['r']:.5g}, "
            f"β = {math.degrees(o.mean['beta']):.4g}°{t_end}"
        )
    if str(o.kind) == "periodic":
        return f"periodic V {o.minimum['V']:.4g}–{o.maximum['V']:.4g}, T = {o.period:.4g} s{t_end}"
    return f"{o.kind}: {html.escape(o.message)[:160]}{t_end}"


def _html(md_text: str, figures: dict[str, Path]) -> str:
    """A self-contained HTML page: the markdown tables rendered, figures as base64 PNG."""
    body: list[str] = []
    in_table = False
    for line in md_text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            if all(set(c) <= {"-"} for c in cells):
                continue
            tag = "th" if not in_table else "td"
            if not in_table:
                body.append("<table>")
                in_table = True
            cls = ' class="fail"' if any(c.startswith("NO") for c in cells) else ""
            body.append(
                f"<tr{cls}>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in cells) + "</tr>"
            )
            continue
        if in_table:
            body.append("</table>")
            in_table = False
        if line.startswith("!["):
            continue
        if line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("- "):
            body.append(f"<p>• {html.escape(line[2:])}</p>")
        elif line.strip():
            text = html.escape(line).replace("**", "")
            body.append(f"<p>{text}</p>")
    if in_table:
        body.append("</table>")
    for name, p in figures.items():
        data = base64.b64encode(p.read_bytes()).decode("ascii")
        body.append(
            f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(name)}</figcaption></figure>"
        )
    style = (
        "body{font-family:sans-serif;max-width:1300px;margin:1em auto;}"
        "table{border-collapse:collapse;font-size:12px;margin:1em 0;}"
        "td,th{border:1px solid #bbb;padding:2px 6px;}tr.fail{background:#fde0dd;}"
        "img{max-width:100%;}"
    )
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>uavbif validation"
        f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n"
    )


def write_report(result: ValidationResult, out: str | Path) -> dict[str, Path]:
    """Write every output of ``uavbif validate`` into ``out`` (which must exist and be writable).

    Returns the paths by name (``report.html``, ``report.md``, ``agreement.csv``,
    ``agreement.json`` and the figures).
    """
    out = Path(out)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    figures: dict[str, Path] = {}
    figures["diagram with A-H"] = plot_diagram(result, figdir / "fig4_points")
    for r in result.results:
        figures[f"point {r.point.name}"] = plot_point(r, figdir / f"point_{r.point.name}")
    if result.results:
        figures["ground tracks"] = plot_tracks(result.results, figdir / "tracks")
    paths: dict[str, Path] = {}
    payload = result.to_dict()
    payload["study"] = _study_summary(result.study)
    paths["agreement.json"] = write_json(json_ready(payload), out / "agreement.json")
    paths["agreement.csv"] = write_csv(result, out / "agreement.csv")
    md = _markdown(result, figures, out)
    (out / "report.md").write_text(md, encoding="utf-8")
    paths["report.md"] = out / "report.md"
    (out / "report.html").write_text(_html(md, figures), encoding="utf-8")
    paths["report.html"] = out / "report.html"
    paths.update({f"figure {k}": v for k, v in figures.items()})
    return paths
