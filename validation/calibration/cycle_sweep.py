"""Round F (issue 5 item 4, issue 6): where the stable cycle born at the steering Hopf lives.

For each candidate (a named set of run_calibration.py with ``--set``/``--sweep`` changes on
top) the 77 m/s steering study is run with cycles (validation.study.steering_study) and one
line is printed: θ and V of LP1..LP4 and HB, l1, θ_LP4 − θ_HB, and the cycle family's stable
window (the θ range of orbits with no Floquet multiplier outside the unit circle), its largest
stable orbit (V, β, r range, period) and where/why the family ended. Examples::

    python validation/calibration/cycle_sweep.py E2 --sweep tyre_n_floor=0.52,0.56
    python validation/calibration/cycle_sweep.py --base E2 --set z_T=-0.3 --json F_zt.json

At most 2 worker processes (the machine is shared). Results (one JSON line per candidate) are
appended to ``validation/calibration/results/cycle_sweep.jsonl`` (not committed).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from continuation import Settings

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from run_calibration import CANDIDATES, candidate_params  # noqa: E402

from validation.study import steering_study  # noqa: E402

RESULTS = HERE / "results"


def cycle_summary(
    changes: dict[str, float],
    V0: float = 77.0,
    period_bound_factor: float = 3.0,
    max_steps: int = 80,
    ntst: int = 40,
) -> dict[str, Any]:
    """The special points and the Hopf cycle family of one candidate at ``V0`` as plain data."""
    t0 = time.perf_counter()
    p = candidate_params(changes)
    s = steering_study(
        p,
        V0,
        cycle_settings=Settings(ds=0.05, ds_max=2.0, max_steps=max_steps),
        period_bound_factor=period_bound_factor,
        ntst=ntst,
    )
    out: dict[str, Any] = {"V0": V0, "points": [], "cycles": [], "stages": []}
    out["stages"] = [(st.name, st.status, st.message[:200]) for st in s.stages]
    for pt in s.special_points:
        d = {"kind": pt.kind, "label": pt.label, "theta": pt.theta, "V": pt.V,
             "unstable": [pt.unstable_before, pt.unstable_after]}  # fmt: skip
        if pt.kind == "HB":
            d["l1"] = pt.l1
            d["omega"] = pt.omega
            d["mode"] = str(pt.mode)
        out["points"].append(d)
    out["segments"] = "".join("S" if seg.n_unstable == 0 else "U" for seg in s.segments)
    for f in s.cycles:
        c: dict[str, Any] = {"hopf": f.hopf_label, "n": len(f), "status": f.status,
                             "message": f.message[:200]}  # fmt: skip
        if len(f):
            st = np.asarray(f.stable)
            c["theta_range"] = [float(f.theta.min()), float(f.theta.max())]
            c["theta_end"] = float(f.theta[-1])
            c["period_end"] = float(f.period[-1])
            c["V_end"] = [float(f.V_min[-1]), float(f.V_max[-1])]
            c["beta_end"] = [float(f.beta_min[-1]), float(f.beta_max[-1])]
            c["n_stable"] = int(st.sum())
            c["n_unknown"] = int((np.asarray(f.n_unstable) < 0).sum())
            if st.any() and st[0]:  # a family starting unstable (subcritical) has no window
                # the stable run from the Hopf point: orbits 0..k while stable
                k_last = int(np.argmin(st)) - 1 if not st.all() else len(st) - 1
                sel = slice(0, k_last + 1)
                c["stable_from_hopf"] = k_last + 1
                c["stable_theta"] = [float(f.theta[sel].min()), float(f.theta[sel].max())]
                k = k_last
                c["stable_last"] = {"theta": float(f.theta[k]), "period": float(f.period[k]),
                                    "V": [float(f.V_min[k]), float(f.V_max[k])],
                                    "beta": [float(f.beta_min[k]), float(f.beta_max[k])],
                                    "r": [float(f.r_min[k]), float(f.r_max[k])]}  # fmt: skip
                allst = np.nonzero(st)[0]
                c["stable_theta_all"] = [float(f.theta[allst].min()), float(f.theta[allst].max())]
        if f.branch is not None:
            c["specials"] = [(sp.kind, float(sp.p[0])) for sp in f.branch.special_points]
        out["cycles"].append(c)
    out["wall_time"] = time.perf_counter() - t0
    return out


def _task(args: tuple[str, dict[str, float], dict[str, Any]]) -> tuple[str, dict[str, Any]]:
    name, changes, kw = args
    try:
        return name, cycle_summary(changes, **kw)
    except Exception as exc:  # a bad candidate is a result, not a lost run
        return name, {"status": "error", "message": f"{type(exc).__name__}: {exc}"}


def fmt(name: str, r: dict[str, Any]) -> str:
    """One line per candidate."""
    if r.get("status") == "error":
        return f"{name}: ERROR {r['message']}"
    pts = {d["label"]: d for d in r["points"]}
    parts = [f"[{r['segments']}]"]
    for d in r["points"]:
        tag = f"{d['label']} {d['theta']:.4f}@{d['V']:.2f}"
        if d["kind"] == "HB":
            tag += f" l1={d['l1']:+.3g}"
        parts.append(tag)
    hb = next((d for d in r["points"] if d["kind"] == "HB" and d["V"] < 15), None)
    if hb and "LP4" in pts:
        parts.append(f"dLP4-HB={pts['LP4']['theta'] - hb['theta']:+.4f}")
    for c in r["cycles"]:
        s = f"| {c['hopf']} n={c['n']} {c['status']}"
        if "stable_theta" in c:
            lo, hi = c["stable_theta"]
            sl = c["stable_last"]
            s += (
                f" stable {lo:.4f}-{hi:.4f} (w={hi - lo:.4f}) last V[{sl['V'][0]:.2f},"
                f"{sl['V'][1]:.2f}] b[{sl['beta'][0]:.1f},{sl['beta'][1]:.1f}] T={sl['period']:.1f}"
            )
        if "theta_end" in c:
            s += (
                f" end th={c['theta_end']:.4f} T={c['period_end']:.1f} V[{c['V_end'][0]:.2f},"
                f"{c['V_end'][1]:.2f}] b[{c['beta_end'][0]:.1f},{c['beta_end'][1]:.1f}]"
                f" unk={c['n_unknown']}"
            )
        parts.append(s)
    return f"{name}: " + " ".join(parts) + f" ({r['wall_time']:.0f}s)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*")
    ap.add_argument("--base", default="E2")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--sweep", action="append", default=[])
    ap.add_argument("--V0", type=float, default=77.0)
    ap.add_argument("--pbf", type=float, default=3.0, help="period bound factor")
    ap.add_argument("--steps", type=int, default=80)
    ap.add_argument("--ntst", type=int, default=40)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    cands = {n: CANDIDATES[n] for n in args.names}
    base = dict(CANDIDATES[args.base])
    for item in args.set:
        k, v = item.split("=")
        base[k] = float(v)
    tag = args.base + ("+" + "+".join(args.set) if args.set else "")
    if args.set and not args.sweep:
        cands[tag] = base
    for item in args.sweep:
        k, vals = item.split("=")
        for v in vals.split(","):
            cands[f"{tag}:{k}={v}"] = {**base, k: float(v)}
    kw = {"V0": args.V0, "period_bound_factor": args.pbf, "max_steps": args.steps,
          "ntst": args.ntst}  # fmt: skip
    tasks = [(n, c, kw) for n, c in cands.items()]
    jobs = max(1, min(2, args.jobs))
    RESULTS.mkdir(exist_ok=True)
    with ProcessPoolExecutor(max_workers=jobs) as ex:
        for n, r in ex.map(_task, tasks):
            print(fmt(n, r), flush=True)
            with open(RESULTS / "cycle_sweep.jsonl", "a", encoding="utf-8") as fh:
                fh.write(json.dumps({"name": n, "changes": cands[n], **r}, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
