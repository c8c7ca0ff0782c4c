"""Before/after figures of the calibration (docs/figures/calibration_*.png).

Reads the JSON files written by ``run_calibration.py`` (``results/<name>.json``, which hold the
whole branch of every speed) and draws, in the style of [Y21] Fig. 4 (stable solid, unstable
dashed, special points labelled):

* ``calibration_fig4_<name>.png``: V against θ_l at V0 = 77 m/s, one file per candidate;
* ``calibration_trend_<name>.png``: the branches at every V0 of the run, one panel each.

Usage::

    python validation/calibration/plot_calibration.py spec C1 [--out docs/figures]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def _draw_branch(ax: Any, st: dict[str, Any], label_points: bool = True) -> None:
    c = st.get("curve") or {}
    th, V, nu = (np.asarray(c.get(k, []), dtype=float) for k in ("theta", "V", "n_unstable"))
    if th.size == 0:
        ax.text(0.5, 0.5, f"{st['status']}\n{st['message'][:60]}", ha="center",
                va="center", transform=ax.transAxes, fontsize=7)  # fmt: skip
        return
    stable = nu == 0
    # split into runs of equal stability; each run drawn solid (stable) or dashed (unstable)
    cuts = np.flatnonzero(np.diff(stable.astype(int))) + 1
    for seg in np.split(np.arange(th.size), cuts):
        j = np.r_[seg, min(seg[-1] + 1, th.size - 1)]
        ax.plot(th[j], V[j], "k-" if stable[seg[0]] else "r--", lw=1.4 if stable[seg[0]] else 1.1)
    if not label_points:
        return
    for d in st["points"]:
        if d["artefact"]:
            continue
        mk = "s" if d["kind"] == "HB" else "o"
        col = "tab:purple" if d["kind"] == "HB" else "tab:blue"
        ax.plot(d["theta"], d["V"], mk, color=col, ms=5)
        ax.annotate(d["label"], (d["theta"], d["V"]), textcoords="offset points",
                    xytext=(4, 4), fontsize=7, color=col)  # fmt: skip


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=120)
    return path


def plot_fig4(res: dict[str, Any], path: Path) -> Path:
    """V–θ_l branch at 77 m/s of one candidate."""
    st = res["structures"]["77.0"]
    fig = Figure(figsize=(6.4, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    _draw_branch(ax, st)
    ax.set_xlim(0, np.pi / 2)
    ax.set_xlabel("nose-wheel steering angle θ_l [rad]")
    ax.set_ylabel("steering velocity V [m/s]")
    ax.set_title(f"{res['name']}: V0 = 77 m/s  ({st['order'] or st['status']})", fontsize=8)
    ax.grid(alpha=0.3)
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "r--", label="unstable")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    return _save(fig, path)


def plot_trend(res: dict[str, Any], path: Path) -> Path:
    """One panel per V0 of the run."""
    sts = res["structures"]
    keys = sorted(sts, key=float)
    n = len(keys)
    cols = 3
    rows = (n + cols - 1) // cols
    fig = Figure(figsize=(3.3 * cols, 2.6 * rows))
    for k, key in enumerate(keys):
        ax = fig.add_subplot(rows, cols, k + 1)
        _draw_branch(ax, sts[key])
        ax.set_xlim(0, np.pi / 2)
        ax.set_title(f"V0 = {float(key):g} m/s", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if k % cols == 0:
            ax.set_ylabel("V [m/s]", fontsize=7)
        if k >= n - cols:
            ax.set_xlabel("θ_l [rad]", fontsize=7)
    fig.suptitle(f"{res['name']}: steady-turn branches across V0", fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="+", help="result names (results/<name>.json)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names:
        with open(HERE / "results" / f"{name}.json", encoding="utf-8") as fh:
            res = json.load(fh)
        safe = name.replace(":", "_").replace("=", "")
        if "77.0" in res["structures"]:
            print(plot_fig4(res, out / f"calibration_fig4_{safe}.png"))
        print(plot_trend(res, out / f"calibration_trend_{safe}.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
