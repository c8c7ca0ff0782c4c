"""Round F time runs: do turn-ins near the steering Hopf point end on a limit cycle?

For a candidate of run_calibration.py (``--base``/``--set``) at V0 = 77 m/s:

* ``--theta`` list: steering angles [rad] (absolute, or relative to the Hopf point with
  ``--rel``, e.g. ``-0.002,-0.01``);
* ``--vinit`` list: straight-run release speeds [m/s] of the test points (thrust trimmed at V0,
  steering step at t = 1 s, reduced_model.simulate_test_point); ``hb`` in the list starts from
  the located Hopf state instead (v + 0.02 m/s).

Each run lasts ``--tend`` seconds; printed per run: status, end time, and over the last 150 s
the speed, sideslip and yaw-rate ranges and the period (mean spacing of the speed maxima).
Results are appended to ``validation/calibration/results/cycle_time.jsonl``.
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

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from run_calibration import CANDIDATES, candidate_params  # noqa: E402

from reduced_model import GroundModel, TestPoint  # noqa: E402
from reduced_model.simulate import simulate, simulate_test_point  # noqa: E402
from validation.calibration import structure_at  # noqa: E402

RESULTS = HERE / "results"
TAIL = 150.0  # s, the window over which the final motion is summarised


def tail_summary(t: np.ndarray, V: np.ndarray, beta: np.ndarray, r: np.ndarray) -> dict[str, Any]:
    """Ranges over the last TAIL seconds and the period from the speed maxima there."""
    sel = t >= t[-1] - TAIL
    tt, VV = t[sel], V[sel]
    d = {"V": [float(VV.min()), float(VV.max())],
         "beta_deg": [float(np.degrees(beta[sel]).min()), float(np.degrees(beta[sel]).max())],
         "r": [float(r[sel].min()), float(r[sel].max())]}  # fmt: skip
    # local maxima of V well above the mean (a cycle) give the period
    mid = 0.5 * (VV.min() + VV.max())
    k = np.nonzero((VV[1:-1] > VV[:-2]) & (VV[1:-1] >= VV[2:]) & (VV[1:-1] > mid))[0] + 1
    d["period"] = float(np.mean(np.diff(tt[k]))) if len(k) >= 2 else math.nan
    d["n_max"] = len(k)
    return d


def _run(args: tuple[dict[str, float], float, Any, float, dict[str, Any]]) -> dict[str, Any]:
    changes, theta, vinit, t_end, hb = args
    p = candidate_params(changes).replace(V0=77.0)
    t0 = time.perf_counter()
    if vinit == "hb":
        model = GroundModel(p)
        x0 = np.array(hb["x"])
        x0[1] += 0.02
        ts = simulate(model, x0, t_end, theta, sample_period=0.1)
    else:
        tp = TestPoint(V0=77.0, V_init=float(vinit), steer_angle=float(theta), t_step=1.0)
        ts = simulate_test_point(p, tp, t_end=t_end, sample_period=0.1)
    t = np.asarray(ts.t)
    row = {"theta": theta, "V_init": vinit, "status": ts.status.label, "t_end": float(t[-1]),
           "wall": time.perf_counter() - t0}  # fmt: skip
    row.update(tail_summary(t, np.asarray(ts.channel("V")), np.asarray(ts.channel("beta")),
                            np.asarray(ts.channel("r"))))  # fmt: skip
    return row


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="E2")
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--theta", required=True)
    ap.add_argument("--rel", action="store_true", help="theta relative to the Hopf point")
    ap.add_argument("--vinit", default="hb")
    ap.add_argument("--tend", type=float, default=600.0)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    changes = dict(CANDIDATES[args.base])
    for item in args.set:
        k, v = item.split("=")
        changes[k] = float(v)
    st = structure_at(candidate_params(changes), 77.0)
    hb = next((d for d in st["points"] if d["kind"] == "HB" and d["V"] < 15.0), None)
    if hb is None and (args.rel or "hb" in args.vinit):
        print("no low-speed Hopf point")
        return 1
    th0 = hb["theta"] if args.rel else 0.0
    print(f"HB at {hb['theta']:.5f} @ {hb['V']:.3f} m/s" if hb else "no HB")
    thetas = [th0 + float(v) for v in args.theta.split(",")]
    vinits = [v if v == "hb" else float(v) for v in args.vinit.split(",")]
    tasks = [(changes, th, vi, args.tend, hb) for th in thetas for vi in vinits]
    tag = args.base + ("+" + "+".join(args.set) if args.set else "")
    RESULTS.mkdir(exist_ok=True)
    with ProcessPoolExecutor(max_workers=max(1, min(2, args.jobs))) as ex:
        for row in ex.map(_run, tasks):
            print(f"th={row['theta']:.4f} Vi={row['V_init']} {row['status']} t={row['t_end']:.0f}"
                  f" V[{row['V'][0]:.2f},{row['V'][1]:.2f}] b[{row['beta_deg'][0]:.1f},"
                  f"{row['beta_deg'][1]:.1f}] r[{row['r'][0]:.3f},{row['r'][1]:.3f}]"
                  f" T={row['period']:.2f} ({row['wall']:.0f}s)", flush=True)  # fmt: skip
            with open(RESULTS / "cycle_time.jsonl", "a", encoding="utf-8") as fh:
                fh.write(json.dumps({"candidate": tag, "changes": changes, **row}) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
