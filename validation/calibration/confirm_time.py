"""Time-domain confirmation of the calibrated set's 77 m/s structure (reduced model).

* Each stable segment: start at its middle equilibrium with a kick (v + 0.3 m/s, r + 0.005
  rad/s), run 120 s at the same steering angle, and check the run returns to the equilibrium
  speed (|ΔV| < 2 % + 0.1 m/s over the last 10 s).
* The Hopf point: start on the unstable side (θ_l = θ_HB − 0.002 and − 0.01 rad, where l1 < 0
  puts the stable cycle) from the located Hopf state with v + 0.02 m/s, run 400 s, and
  report the speed and sideslip range over the last 100 s against [Y21] Fig. 6
  (4.52–6.56 m/s, −22.37° … +4.53°).

Usage::

    python validation/calibration/confirm_time.py reduced_model/default_uav.toml
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from reduced_model import GroundModel, load_parameters
from reduced_model.simulate import simulate
from validation.calibration import structure_at


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0])
    V0 = float(args[1]) if len(args) > 1 else 77.0
    params = load_parameters(path).replace(V0=V0)
    st = structure_at(params, V0)
    model = GroundModel(params, thrust=st["thrust"])
    report: dict = {"file": str(path), "V0": V0, "segments": [], "hopf": []}
    for seg in st["segments"]:
        if seg["stability"] != "stable":
            continue
        x = np.array(seg["x_mid"])
        V_eq = math.hypot(x[0], x[1])
        x0 = x.copy()
        x0[1] += 0.3
        x0[5] += 0.005
        t0 = time.perf_counter()
        ts = simulate(model, x0, 120.0, seg["theta_mid"])
        Vt = np.asarray(ts.channels["V"])
        tail = Vt[np.asarray(ts.t) >= ts.t[-1] - 10.0]
        dev = float(np.max(np.abs(tail - V_eq))) if tail.size else math.nan
        ok = ts.status.label == "completed" and dev < 0.02 * V_eq + 0.1
        row = {"segment": seg["label"], "theta": seg["theta_mid"], "V_eq": V_eq,
               "status": ts.status.label, "max_dev_last10s": dev, "stays": bool(ok),
               "wall_time": time.perf_counter() - t0}  # fmt: skip
        report["segments"].append(row)
        print(row)
    for d in st["points"]:
        if d["kind"] != "HB" or d["artefact"]:
            continue
        for dth in (0.002, 0.01):
            th = d["theta"] - dth
            x0 = np.array(d["x"])
            x0[1] += 0.02
            t0 = time.perf_counter()
            ts = simulate(model, x0, 400.0, th)
            t = np.asarray(ts.t)
            sel = t >= t[-1] - 100.0
            Vt = np.asarray(ts.channels["V"])[sel]
            bt = np.degrees(np.asarray(ts.channels["beta"])[sel])
            row = {"label": d["label"], "theta": th, "dtheta": dth, "status": ts.status.label,
                   "V_range": [float(Vt.min()), float(Vt.max())],
                   "beta_deg_range": [float(bt.min()), float(bt.max())],
                   "t_end": float(t[-1]), "wall_time": time.perf_counter() - t0}  # fmt: skip
            report["hopf"].append(row)
            print(row)
    out = Path(__file__).resolve().parent / "results" / f"confirm_{path.stem}.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
