"""Evaluate calibration candidates against [Y21]'s structure (validation/calibration.py).

Candidates are sets of changes applied to the spec's uncalibrated defaults
(``reduced_model/spec_uav.toml``); the named ones below are the spec's sets I1 (§12), Z3 and
Y2 (§13) written in our knobs, and the candidates derived from them here. Examples::

    python validation/calibration/run_calibration.py spec I1 Z3 Y2
    python validation/calibration/run_calibration.py I1 --speeds 77
    python validation/calibration/run_calibration.py --base Z3 --sweep k_r=1,1.5,2 --speeds 77
    python validation/calibration/run_calibration.py C1 --write-toml candidate_C1.toml

Each run writes one JSON file per candidate under ``validation/calibration/results/`` and
prints a table of the special points. At most 2 worker processes (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from reduced_model import AircraftParameters, GroundModel, TrimError, spec_parameters
from reduced_model.parameters import SPEC_PARAMETER_FILE
from validation.calibration import (
    TREND_TARGETS,
    classify_structure,
    score_structure,
    score_trend,
    structure_at,
    trim_by_continuation,
)

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

_SPEC = spec_parameters()
_M_SCALE = 6500.0 / _SPEC.mass  # §12: inertias scaled with the mass

# Spec §12 set I1 in our knobs (every other value as spec §6)
I1: dict[str, float] = {
    "tyre_n_kf": 0.67,
    "tyre_n_kb": 0.70,
    "tyre_n_floor": 0.52,
    "tyre_m_kb": 0.75,
    "k_r": 2.5,
    "mass": 6500.0,
    "Ix": _SPEC.Ix * _M_SCALE,
    "Iy": _SPEC.Iy * _M_SCALE,
    "Iz": _SPEC.Iz * _M_SCALE,
    "C_m0": 0.045,
    "C_nb": 0.0,
}
# Spec §13 sets: Z3 = I1 + changes; Y2 = I1 + changes
Z3 = {**I1, "C_m0": 0.12, "P0_n": 0.6e6, "k_r": 1.0, "C_nb": -0.07, "tyre_n_floor": 0.47}
Y2 = {**I1, "C_m0": 0.10, "P0_n": 0.7e6, "tyre_n_floor": 0.45, "k_r": 1.0, "C_nb": -0.05}

# Candidates of this calibration (validation/calibration, issue 5), measured in docs/calibration.md
# B1: Z3 with a weaker elevator moment and a larger fin and drag (widens the V0 window upward)
B1 = {**Z3, "C_m0": 0.06, "k_r": 1.75, "C_D0": 0.052}
# B2: B1 with main tyres peaking at a slightly larger slip (LP4 into 0.55-0.6, l1 < 0 at 77)
B2 = {**B1, "tyre_m_kb": 0.8}
# B3: B2 with slightly more drag (moves the V0 window of the Fig. 4 structure down to 72-82)
B3 = {**B2, "C_D0": 0.054}
# C1: B3 with a slightly higher nose sliding floor (LP4 into 0.55-0.6 at 77 m/s)
C1 = {**B3, "tyre_n_floor": 0.51}
# C2*: C1 with a weaker elevator moment (nose loaded up to 125 m/s), compensated by the fin and
# a more destabilising wing-body yaw moment (BT below 72 m/s)
# D*: C1 at the spec's mass 8000 kg (inertias as spec) with more drag to bring the window back
D0 = {**C1, "mass": 8000.0, "Ix": _SPEC.Ix, "Iy": _SPEC.Iy, "Iz": _SPEC.Iz}
# E1: D0 with more drag (window back to 72-82), the largest plausible fin factor and a nose
# floor that puts LP4 into 0.55-0.6 (nose loaded to 125 m/s, spec mass kept)
E1 = {**D0, "C_D0": 0.068, "k_r": 2.5, "tyre_n_floor": 0.52}
# E2: E1 with a firmer nose pre-charge (static nose stroke 0.17 of 0.20 m instead of 0.19)
E2 = {**E1, "P0_n": 0.8e6}
# Round F (docs/calibration.md): a sliding floor on the main tyres (Rankin's curve decays to
# ~0.1 of the peak at 90 deg slip; dry concrete keeps 0.3-0.6) arrests the skid of the slow turn,
# so the steering Hopf opens a stable limit-cycle family instead of a spin to rest.
# F1: E2 + main floor 0.5
F1 = {**E2, "tyre_m_floor": 0.5}
# F2: F1 with the main peak at a slightly larger slip: HB left of LP4 by 0.07 rad
F2 = {**F1, "tyre_m_kb": 0.85}
# F3: F2 with the main floor 0.6 (wider stable cycle window)
F3 = {**F2, "tyre_m_floor": 0.6}
# F4: F1 with a higher nose floor: LP4 0.06 rad right of the Hopf, the V0 trend of E2 kept
F4 = {**F1, "tyre_n_floor": 0.56}
# F5: F4 with the main gear 0.05 m closer to the CG (LP1 right), the nose floor at the top of
# its range (keeps LP4 right of the Hopf) and a firmer main floor (keeps l1 well below 0)
F5 = {**F4, "a_m": 0.55, "tyre_n_floor": 0.6, "tyre_m_floor": 0.6}
C2a = {**C1, "C_m0": 0.045, "k_r": 2.0, "C_nb": -0.1}
C2b = {**C2a, "C_D0": 0.055}
C2c = {**C1, "C_m0": 0.05, "k_r": 2.0, "C_nb": -0.09}

CANDIDATES: dict[str, dict[str, float]] = {
    "spec": {}, "I1": I1, "Z3": Z3, "Y2": Y2, "B1": B1, "B2": B2, "B3": B3, "C1": C1,
    "D0": D0, "E1": E1, "E2": E2, "C2a": C2a, "C2b": C2b, "C2c": C2c,
    "F1": F1, "F2": F2, "F3": F3, "F4": F4, "F5": F5,
}  # fmt: skip


def candidate_params(changes: dict[str, float]) -> AircraftParameters:
    """The spec defaults with ``changes`` applied (validated)."""
    return _SPEC.replace(**changes)


def _task(args: tuple[str, dict[str, float], float]) -> tuple[str, float, dict[str, Any]]:
    name, changes, V0 = args
    try:
        st = structure_at(candidate_params(changes), V0)
    except Exception as exc:  # a bad candidate is a result, not a lost run
        st = {"V0": V0, "status": "error", "message": f"{type(exc).__name__}: {exc}",
              "points": [], "segments": [], "order": "", "wall_time": math.nan}  # fmt: skip
    return name, V0, st


def run(
    cands: dict[str, dict[str, float]], speeds: list[float], jobs: int = 2
) -> dict[str, dict[str, Any]]:
    """Structures of every candidate at every speed, in at most ``jobs`` (<= 2) processes."""
    tasks = [(n, c, V0) for n, c in cands.items() for V0 in speeds]
    res: dict[str, dict[float, Any]] = {n: {} for n in cands}
    jobs = max(1, min(2, jobs))
    if jobs == 1:
        outs = map(_task, tasks)
    else:
        ex = ProcessPoolExecutor(max_workers=jobs)
        outs = ex.map(_task, tasks)
    for n, V0, st in outs:
        res[n][V0] = st
    if jobs != 1:
        ex.shutdown()
    out: dict[str, dict[str, Any]] = {}
    for n, sts in res.items():
        st77 = sts.get(77.0)
        out[n] = {
            "changes": cands[n],
            "structures": sts,
            "score77": score_structure(st77) if st77 and st77["status"] != "error" else None,
            "trend": score_trend({v: s for v, s in sts.items() if s["status"] != "error"}),
            "trim": trim_check(cands[n]),
        }
    return out


TRIM_SPEEDS = (20.0, 45.0, 77.0, 90.0, 110.0, 125.0)


def trim_check(changes: dict[str, float]) -> list[dict[str, Any]]:
    """Straight-run trim (with the thrust-continuation fallback) across the paper's V0 range."""
    p = candidate_params(changes)
    rows = []
    for V0 in TRIM_SPEEDS:
        try:
            try:
                tr = GroundModel(p).trim_straight(V0)
                x, T = tr.x, tr.thrust
            except TrimError:
                x, T, _ = trim_by_continuation(p.replace(V0=V0), V0)
            out = GroundModel(p.replace(V0=V0), thrust=T).outputs(x, ("P_n", "P_ml"))
            rows.append({"V0": V0, "ok": True, "thrust": float(T), "P_n": float(out["P_n"]),
                         "P_m": float(out["P_ml"]), "s_n": float(x[9])})  # fmt: skip
        except TrimError as exc:
            rows.append({"V0": V0, "ok": False, "message": str(exc)})
    return rows


def _fmt_points(st: dict[str, Any]) -> str:
    if st["status"] in ("trim_failed", "error"):
        return f"{st['status']}: {st['message']}"
    parts = []
    for d in st["points"]:
        if d["artefact"]:
            continue
        tag = f"{d['label']} {d['theta']:.4f}@{d['V']:.2f} {d['unstable'][0]}>{d['unstable'][1]}"
        if d["kind"] == "HB":
            tag += f" {d['mode'][:4]} w={d['omega']:.3f} l1={d['l1']:+.3g}"
        parts.append(tag)
    segs = "".join({"stable": "S", "unstable": "U"}.get(s["stability"], "M")
                   for s in st["segments"])  # fmt: skip
    end = f"end θ={st['theta_end']:.3f} V={st['V_end']:.2f} Vmin={st['V_min']:.2f}"
    return f"[{segs}] " + ", ".join(parts) + f"  ({end}, {st['wall_time']:.1f} s)"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help=f"named candidates ({', '.join(CANDIDATES)})")
    ap.add_argument("--speeds", default=",".join(f"{v:g}" for v in TREND_TARGETS))
    ap.add_argument("--base", default="spec", help="base of --sweep and --set")
    ap.add_argument("--set", action="append", default=[], help="name=value on top of --base")
    ap.add_argument("--sweep", action="append", default=[], help="name=v1,v2,... on --base")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tag", default="", help="prefix of the result file names")
    args = ap.parse_args(argv)
    speeds = sorted(float(v) for v in args.speeds.split(","))
    cands: dict[str, dict[str, float]] = {n: CANDIDATES[n] for n in args.names}
    base = dict(CANDIDATES[args.base])
    for item in args.set:
        k, v = item.split("=")
        base[k] = float(v)
    if args.set and not args.sweep:
        cands[args.tag or f"{args.base}+" + "+".join(args.set)] = base
    for item in args.sweep:
        k, vals = item.split("=")
        for v in vals.split(","):
            cands[f"{args.tag or args.base}:{k}={v}"] = {**base, k: float(v)}
    if not cands:
        ap.error("no candidate given")
    t0 = time.perf_counter()
    out = run(cands, speeds, args.jobs)
    RESULTS.mkdir(exist_ok=True)
    for n, r in out.items():
        print(f"== {n}   score77={r['score77'] and round(r['score77']['total'], 2)} "
              f"trend={r['trend']['total']:.1f}")  # fmt: skip
        tr = ", ".join(
            f"{t['V0']:g}:{t['P_n'] / 1e3:.2f}kN" if t["ok"] else f"{t['V0']:g}:FAIL"
            for t in r["trim"]
        )
        print(f"  trim nose load {tr}")
        for V0 in speeds:
            st = r["structures"][V0]
            cls = classify_structure(st) if st["status"] != "error" else "error"
            print(f"  {V0:5.1f} {cls:28s} {_fmt_points(st)}")
        safe = n.replace(":", "_").replace("=", "").replace("+", "_").replace("/", "_")
        if args.tag and not safe.startswith(args.tag):
            safe = f"{args.tag}_{safe}"  # a tagged run never overwrites an untagged result
        with open(RESULTS / f"{safe}.json", "w", encoding="utf-8") as fh:
            json.dump({"name": n, "base_file": SPEC_PARAMETER_FILE, **r}, fh, indent=1,
                      default=str)  # fmt: skip
    print(f"total {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
